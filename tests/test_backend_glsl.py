"""The GLSL backend: golden files that glslangValidator accepts (each stage and the linked pair),
reserved names, refusals, counts with their SPIR-V column, and the shared C-like writer's rules."""
from __future__ import annotations

import re

import pytest

from backends import clike
from backends.common import BackendError, ValidationError
from backends.glsl import BACKEND, DIALECT
from dsl import Effect
from dsl.ops import LEAVES, OPS, TEXTURE_OPS
from dsl.pipeline import build
from small_effects import VERTEX_BIAS_LINE, ASSORTED, PLAIN, RESERVED, TEXTURED, VERTEX_BIAS, quad_vertex


def _emit_checked(program):
    emitted = BACKEND.emit(program)
    BACKEND.validate(emitted, program.name)
    return emitted


def _golden_files(golden, emitted, name):
    for suffix, text in emitted.files.items():
        golden(f"glsl/{name}{suffix}", text)


# ----- golden files, each accepted by glslangValidator -----------------------------------------

def test_flagship_golden(golden, flagship):
    emitted = _emit_checked(build(flagship, flagship.default_scene))
    assert set(emitted.files) == {".vert", ".frag"}
    _golden_files(golden, emitted, "view_dependent_bump")


def test_textured_golden(golden):
    _golden_files(golden, _emit_checked(build(TEXTURED, PLAIN)), "textured")


def test_assorted_golden(golden):
    emitted = _emit_checked(build(ASSORTED, PLAIN))
    frag = emitted.files[".frag"]
    for spelled in ("mix(", "smoothstep(", "pow(", "reflect(", "dFdx(", "dFdy(", "greaterThan(", "textureLod(",
                    "step(", "fract("):
        assert spelled in frag, spelled
    _golden_files(golden, emitted, "assorted")


def test_output_is_deterministic(flagship):
    first = BACKEND.emit(build(flagship, flagship.default_scene), spirv_counts=False)
    second = BACKEND.emit(build(flagship, flagship.default_scene), spirv_counts=False)
    assert first.files == second.files


# ----- interface and reflection -------------------------------------------------------------

def test_flagship_layout_and_reflection(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene), spirv_counts=False)
    vert, frag = emitted.files[".vert"], emitted.files[".frag"]
    assert vert.startswith("#version 330 core\n") and frag.startswith("#version 330 core\n")
    locations = re.findall(r"layout\(location = (\d+)\) in \w+ (\w+);", vert)
    assert locations == [("0", "position"), ("1", "normal"), ("2", "tangent"), ("3", "so_attribute_uv")]
    assert "layout(location = 0) out vec4 color;" in frag
    # the attribute uv yields its name to the varying uv, which both files spell alike
    assert "out vec2 uv;" in vert and "in vec2 uv;" in frag
    textures = emitted.stages["fragment"].bindings["textures"]
    assert [(t["name"], t["binding"]) for t in textures] == [("normal_map", "texture unit 0"),
                                                              ("albedo_map", "texture unit 1")]
    inputs = emitted.stages["vertex"].bindings["inputs"]
    assert {"name": "uv", "final_name": "so_attribute_uv", "binding": "location 3"}.items() <= inputs[3].items()


def test_reserved_names_are_mangled():
    emitted = _emit_checked(build(RESERVED, PLAIN))
    code = emitted.files[".vert"] + emitted.files[".frag"]
    bindings = {d["name"]: d["final_name"] for s in emitted.stages.values() for group in ("inputs", "uniforms",
                "textures", "outputs") for d in s.bindings[group]}
    for name in ("sample", "input", "texture", "output", "mix"):
        assert bindings[name] == "so_" + name
        assert not re.search(rf"\b{name} (=|;)", code), name  # never declared under its own name
    assert bindings["point"] == "point" and bindings["var"] == "var"  # not reserved in GLSL
    assert "vec3 so_dot = " in emitted.files[".frag"]  # a temporary's name is mangled the same way


# ----- refusals and validation errors ------------------------------------------------------

def test_op_without_spelling_is_refused():
    with pytest.raises(BackendError) as err:
        BACKEND.emit(build(VERTEX_BIAS, PLAIN), spirv_counts=False)
    message = str(err.value)
    assert "'sample_bias'" in message and "glsl" in message and "vertex" in message
    assert re.match(rf"(.*/)?small_effects\.py:{VERTEX_BIAS_LINE}: ", message)


def test_every_op_is_spelled_for_every_c_like_dialect():
    from backends.hlsl import DIALECT as HLSL
    from backends.wgsl import DIALECT as WGSL
    from dsl.passes.expand import lacking

    for dialect in (DIALECT, HLSL, WGSL):
        for name, row in OPS.items():
            if name in LEAVES or name in clike.FREE_OPS:
                continue
            spelled = (name in TEXTURE_OPS and dialect.texture_call is not None or dialect.name in row.spell
                       or row.infix is not None or "c" in row.spell or name in lacking(dialect.name))  # else expanded
            assert spelled, f"{name} has no spelling for {dialect.name}"


def test_validation_error_names_file_and_line(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene), spirv_counts=False)
    lines = emitted.files[".frag"].splitlines()
    broken = next(i for i, line in enumerate(lines) if "vec3 view =" in line or "vec3 n =" in line)
    lines[broken] = lines[broken].replace("=", "= undeclared_thing +", 1)
    emitted.files[".frag"] = "\n".join(lines) + "\n"
    with pytest.raises(ValidationError) as err:
        BACKEND.validate(emitted, "broken")
    assert str(err.value).startswith(f"broken.frag:{broken + 1}: glslangValidator:")
    assert "undeclared_thing" in str(err.value)


def test_link_mismatch_is_caught(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene), spirv_counts=False)
    emitted.files[".frag"] = emitted.files[".frag"].replace("in vec3 view_ts;", "in vec4 view_ts;").replace(
        "normalize(view_ts)", "normalize(view_ts.xyz)").replace("view_ts * ", "view_ts.xyz * ").replace(
        "dot(view_ts, view_ts)", "dot(view_ts.xyz, view_ts.xyz)")
    with pytest.raises(ValidationError) as err:
        BACKEND.validate(emitted, "mismatch")
    assert "mismatch.vert + mismatch.frag" in str(err.value)


# ----- counts ---------------------------------------------------------------------------------

def test_flagship_counts_and_spirv_target(flagship):
    """Issue 3's target: the fragment shader's SPIR-V after spirv-opt -O has at most 17 ALU and 2
    texture ops, for the effect as the note writes it (no domain guards)."""
    emitted = BACKEND.emit(build(flagship, flagship.default_scene, guards=False))
    frag = emitted.stages["fragment"].counts
    assert frag.extra["spirv_tex"] == 2 and frag.extra["spirv_alu"] <= 17, frag.as_dict()
    assert frag.tex == emitted.files[".frag"].count("texture(") == 2
    assert frag.total == frag.alu + frag.tex
    declared = re.findall(r"^    (?:float|vec[234]|mat[34]) (\w+) =", emitted.files[".frag"], re.M)
    assert frag.temporaries == len(declared)
    assert emitted.files[".frag"].rstrip().endswith(
        f"// main: approximately {frag.total} instruction slots used ({frag.tex} texture, {frag.alu} arithmetic), "
        f"{frag.temporaries} temporaries")


def test_default_build_counts_have_spirv_column(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene))
    for kind, code in emitted.stages.items():
        counts = code.counts.as_dict()
        assert {"total", "alu", "tex", "temporaries", "spirv_alu", "spirv_tex"} <= counts.keys()
        # spirv-opt may fuse or split ops, never drop texture fetches the code makes
        assert counts["spirv_tex"] == counts["tex"], kind


# ----- the shared writer: precedence, literals, temporaries -----------------------------------

def _fragment_text(fragment) -> str:
    effect = Effect("writer_probe", quad_vertex, fragment)
    emitted = BACKEND.emit(build(effect, PLAIN), spirv_counts=False)
    BACKEND.validate(emitted, "writer_probe")
    return emitted.files[".frag"]


def _write_unoptimized(outputs: dict, dialect=DIALECT) -> list[str]:
    """The writer alone on hand-built IR, so that no pass rewrites what the test means to write."""
    from dsl.ir import Output, Stage

    inputs = sorted({n for node in outputs.values() for n in ir_nodes(node) if n.is_input}, key=lambda n: n.attr)
    stage = Stage("fragment", tuple(inputs), tuple(Output(k, "color", v) for k, v in outputs.items()))
    interface = clike.StageInterface({n.attr[1]: n.attr[1] for n in inputs}, {}, {k: k for k in outputs})
    return clike.write_body(dialect, stage, interface, clike.Names(dialect), dialect.name).statements


def ir_nodes(node):
    from dsl.ir import topological

    return topological([node])


def test_parentheses_are_minimal_and_keep_the_tree():
    from dsl.ir import Node, input_node
    from dsl.types import FLOAT

    a, b, c = (input_node("uniform", n, FLOAT) for n in ("pa", "pb", "pc"))
    op = lambda name, *args: Node.make(name, args)  # noqa: E731
    value = op("construct", op("sub", a, op("sub", b, c)), op("div", a, op("mul", b, c)),
               op("mul", op("add", a, c), b), op("neg", op("sub", c, op("mul", a, b))))
    assert _write_unoptimized({"color": value}) == [
        "color = vec4(pa - (pb - pc), pa / (pb * pc), (pa + pc) * pb, -(pc - pa * pb));"]
    left = op("sub", op("sub", a, b), c)  # left association needs no parentheses
    assert _write_unoptimized({"color": op("construct", left, a, b, c)}) == ["color = vec4(pa - pb - pc, pa, pb, pc);"]


def test_scalars_are_widened_where_the_dialect_needs_it():
    from backends.wgsl import DIALECT as WGSL
    from dsl.ir import Node, input_node
    from dsl.types import FLOAT, VEC4

    v, s = input_node("uniform", "v", VEC4), input_node("uniform", "s", FLOAT)
    value = Node.make("select", (Node.make("lt", (v, s)), Node.make("add", (v, s)), Node.make("max", (v, s))))
    assert _write_unoptimized({"color": value}) == ["color = mix(max(v, vec4(s)), v + s, lessThan(v, vec4(s)));"]
    assert _write_unoptimized({"color": value}, WGSL) == [
        "color = select(max(v, vec4<f32>(s)), v + s, v < vec4<f32>(s));"]


def test_literals_always_have_a_decimal_point():
    assert clike.float_literal(1e-05, "x") == "1.0e-05"
    assert clike.float_literal(2.0, "x") == "2.0"
    assert clike.float_literal(-0.5, "x") == "-0.5"
    with pytest.raises(BackendError):
        clike.float_literal(float("inf"), "effect.py:3")


def test_value_used_through_a_free_constructor_twice_gets_one_temporary():
    from dsl.ir import Node, input_node
    from dsl.types import FLOAT, VEC2

    uv, gain = input_node("varying", "uv", VEC2), input_node("uniform", "gain", FLOAT)
    unit = Node.make("normalize", (uv,))  # one use, by a constructor that is itself used twice
    both = Node.make("construct", (unit, gain))
    lines = _write_unoptimized({"color": Node.make("construct", (both, gain)),
                                "glow": Node.make("construct", (gain, both))})
    assert lines == ["vec2 so_normalize_0 = normalize(uv);",
                     "color = vec4(vec3(so_normalize_0, gain), gain);",
                     "glow = vec4(gain, vec3(so_normalize_0, gain));"]


def bool_select_effect():
    from dsl import Effect, select, texture, vec2, vec4

    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec2), 0.0, 1.0))
        v.out("uv", v.attribute("uv", vec2))

    def fragment(f, scene):
        uv = f.varying("uv", vec2, kind="texcoord")
        c = texture(f.texture("image"), uv)
        either = select(uv.x < 0.5, c.x < 0.25, c.y > 0.75)  # a select of scalar bools
        per_component = select(c < vec4(0.5), uv.xyxy > vec4(0.5), c.wzyx > vec4(0.25))  # of bvec4
        f.out("color", select(per_component, select(either, c, vec4(1.0, 0.0, 0.0, 1.0)), c.wzyx))

    return Effect("bool_select", vertex, fragment)


def test_a_select_of_bools_is_written_in_core_glsl_and_runs(tmp_path):
    """Issue 11: GLSL's mix() on bools needs GL_EXT_shader_integer_mix; every GLSL profile gets a
    form glslang accepts without it, and it computes what the interpreter does."""
    from backends import get_backend
    from dsl import Scene
    from shadeonce.testing import assert_backends_agree

    effect = bool_select_effect()
    program = build(effect, Scene())
    for target in ("glsl", "glsl_es", "glsl_vk"):
        backend = get_backend(target)
        emitted = backend.emit(program, spirv_counts=False)
        backend.validate(emitted, "bool_select")
        fragment = emitted.stages["fragment"].text
        assert "GL_EXT_shader_integer_mix" not in fragment and "notEqual" in fragment or "!= 0.0" in fragment
    assert_backends_agree(effect, Scene(), samples=2048, targets=["glsl", "glsl_es", "glsl_vk", "wgsl", "hlsl"])
