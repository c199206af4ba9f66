"""The WGSL backend: golden files that naga accepts and that make a render pipeline on lavapipe,
explicit bindings, reserved names, refusals and counts."""
from __future__ import annotations

import re

import pytest

import dsl
from backends.common import BackendError, ValidationError
from backends.wgsl import BACKEND, uniform_layout
from dsl import (Effect, clamp, dFdx, dFdy, dot, fract, max_, min_, mix, normalize, pow_, reflect, saturate, select,
                 smoothstep, step, texture, texture_bias, texture_lod, vec2, vec3, vec4, mat4)
from dsl.pipeline import build
from dsl.types import FLOAT, MAT3, MAT4, VEC2, VEC3, VEC4


# ----- effects small enough to read whole; their input names are their own, so that no node
# (nor the name of its temporary) is shared with another effect traced in the same process

def _quad_vertex(v, scene):
    corner = v.attribute("corner", vec2)
    v.position(v.uniform("clip_from_quad", mat4) * vec4(corner, 0.0, 1.0))
    v.out("quad_uv", corner * 0.5 + 0.5)


def _textured_fragment(f, scene):
    f.out("color", texture(f.texture("base_map"), f.varying("quad_uv", vec2)) * f.uniform("tint", vec4))


TEXTURED = Effect("textured", _quad_vertex, _textured_fragment)


def _assorted_fragment(f, scene):
    uv = f.varying("quad_uv", vec2)
    edge = f.uniform("edge", float)
    tex = f.texture("detail_map")
    a = texture(tex, uv)
    b = texture_bias(tex, uv * 2.0, edge)
    c = texture_lod(tex, uv, 1.5)
    n = normalize(a.xyz * 2.0 - 1.0)
    r = reflect(-n, vec3(0.0, 0.0, 1.0))
    wave = smoothstep(0.2, 0.8, fract(uv.x * 4.0)) * pow_(saturate(r.z), edge + 1.0)
    ramp = step(edge, b.y) - min_(c.x, 0.5) / (b.w + 1.0)
    picked = select(a.xyz > vec3(0.5, 0.5, 0.5), mix(b.xyz, c.xyz, wave), clamp(c.xyz, 0.0, edge))
    slope = dFdx(uv.x) - dFdy(uv.y)
    chosen = select(edge < slope, max_(picked, ramp), picked - (ramp - slope))
    f.out("color", vec4(chosen, dot(chosen, vec3(0.25, 0.5, 0.25))))


ASSORTED = Effect("assorted", _quad_vertex, _assorted_fragment)


def _reserved_vertex(v, scene):
    sample = v.attribute("sample", vec3)
    point = v.attribute("point", vec2)
    input_ = v.attribute("input", vec4)
    var = v.uniform("var", mat4)
    v.position(var * vec4(sample, 1.0))
    v.out("output", point * input_.w)
    v.out("line", input_.xyz)


def _reserved_fragment(f, scene):
    texture_ = f.texture("texture")
    value = texture(texture_, f.varying("output", vec2)).xyz * f.varying("line", vec3) * f.uniform("mix", float)
    f.out("fragment", vec4(dsl.named("dot", normalize(value)), 1.0))


RESERVED = Effect("reserved", _reserved_vertex, _reserved_fragment)


def _vertex_bias_vertex(v, scene):
    corner = v.attribute("corner", vec2)
    height = texture_bias(v.texture("lift_map"), corner, 1.0).x
    v.position(vec4(corner, height, 1.0))
    v.out("quad_uv", corner)


def _plain_fragment(f, scene):
    f.out("color", vec4(f.varying("quad_uv", vec2), 0.0, 1.0))


VERTEX_BIAS = Effect("vertex_bias", _vertex_bias_vertex, _plain_fragment)


PLAIN = dsl.Scene(name="plain", constants=())  # the small effects have no uniform for a scene to fix


def _emit_checked(program):
    emitted = BACKEND.emit(program)
    BACKEND.validate(emitted, program.name)
    return emitted


def test_flagship_golden(golden, flagship):
    emitted = _emit_checked(build(flagship, dsl.DEFAULT_SCENE))
    assert set(emitted.files) == {".wgsl"}
    golden("wgsl/view_dependent_bump.wgsl", emitted.files[".wgsl"])


def test_textured_golden(golden):
    golden("wgsl/textured.wgsl", _emit_checked(build(TEXTURED, PLAIN)).files[".wgsl"])


def test_assorted_golden(golden):
    text = _emit_checked(build(ASSORTED, PLAIN)).files[".wgsl"]
    for spelled in ("mix(", "smoothstep(", "pow(", "reflect(", "dpdx(", "dpdy(", "fract(", "select(",
                    "textureSampleBias(", "textureSampleLevel(", "vec3<bool>("):
        assert spelled in text, spelled
    golden("wgsl/assorted.wgsl", text)


def test_output_is_deterministic(flagship):
    assert BACKEND.emit(build(flagship, dsl.DEFAULT_SCENE)).files == BACKEND.emit(build(flagship, dsl.DEFAULT_SCENE)).files


def test_flagship_interface(flagship):
    emitted = BACKEND.emit(build(flagship, dsl.DEFAULT_SCENE))
    text = emitted.files[".wgsl"]
    assert "@vertex\nfn vs_main(so_in: so_VertexInput) -> so_Varyings {" in text
    assert "@fragment\nfn fs_main(so_in: so_Varyings) -> so_FragmentOutput {" in text
    assert "@group(0) @binding(0) var<uniform> so_vertex_uniforms: so_VertexUniforms;" in text
    assert "@group(0) @binding(1) var<uniform> so_fragment_uniforms: so_FragmentUniforms;" in text
    attributes = [(d["name"], d["binding"]) for d in emitted.stages["vertex"].bindings["inputs"]]
    assert attributes == [("position", "@location(0)"), ("normal", "@location(1)"), ("tangent", "@location(2)"),
                          ("uv", "@location(3)")]
    for t in emitted.stages["fragment"].bindings["textures"]:
        assert f"@group(0) @binding({t['binding']}) var {t['final_name']}: texture_2d<f32>;" in text
        assert f"@group(0) @binding({t['sampler_binding']}) var {t['sampler']}: sampler;" in text
    uniforms = emitted.stages["vertex"].bindings["uniforms"]
    assert [(u["name"], u["offset"]) for u in uniforms] == [("model", 0), ("normal_matrix", 64), ("view_proj", 112),
                                                            ("eye_pos", 176), ("light_pos", 192)]


def test_uniform_layout_rules():
    assert uniform_layout([FLOAT, VEC3, FLOAT, VEC2, MAT3, VEC4, MAT4]) == [0, 16, 28, 32, 48, 96, 112]


def test_reserved_names_are_mangled():
    emitted = _emit_checked(build(RESERVED, PLAIN))
    text = emitted.files[".wgsl"]
    finals = {d["name"]: d["final_name"] for s in emitted.stages.values()
              for group in ("inputs", "uniforms", "textures", "outputs") for d in s.bindings[group]}
    for name in ("var", "mix"):
        assert finals[name] == "so_" + name, name
        assert not re.search(rf"\b{name}:", text), name
    for name in ("sample", "point", "input", "texture", "fragment"):  # not WGSL words
        assert finals[name] == name
    assert "let so_dot = " in text


def test_op_without_spelling_is_refused():
    with pytest.raises(BackendError) as err:
        BACKEND.emit(build(VERTEX_BIAS, PLAIN))
    message = str(err.value)
    assert "'sample_bias'" in message and "wgsl" in message and re.search(r"test_backend_wgsl\.py:\d+", message)


def test_naga_error_names_file_and_line(flagship):
    emitted = BACKEND.emit(build(flagship, dsl.DEFAULT_SCENE))
    lines = emitted.files[".wgsl"].splitlines()
    broken = next(i for i, line in enumerate(lines) if "let n = " in line)
    lines[broken] = lines[broken].replace("=", "= undeclared_thing +", 1)
    emitted.files[".wgsl"] = "\n".join(lines) + "\n"
    with pytest.raises(ValidationError) as err:
        BACKEND.validate(emitted, "broken")
    assert str(err.value).startswith(f"broken.wgsl:{broken + 1}:") and "undeclared_thing" in str(err.value)


def test_render_pipeline_checks_the_interface(flagship):
    """A module naga accepts can still disagree with the pipeline: here a vertex buffer is missing."""
    emitted = BACKEND.emit(build(flagship, dsl.DEFAULT_SCENE))
    emitted.stages["vertex"].bindings["inputs"].pop()
    with pytest.raises(ValidationError) as err:
        BACKEND.validate(emitted, "short")
    assert str(err.value).startswith("short.wgsl: wgpu render pipeline:") and "Location[3]" in str(err.value)


def test_flagship_counts(flagship):
    emitted = BACKEND.emit(build(flagship, dsl.DEFAULT_SCENE, guards=False))
    frag = emitted.stages["fragment"].counts
    assert (frag.alu, frag.tex) == (17, 2)
    assert frag.tex == emitted.files[".wgsl"].count("textureSample(")
    assert frag.temporaries == len(re.findall(r"^    let ", emitted.files[".wgsl"].split("fn fs_main")[1], re.M))
    assert emitted.files[".wgsl"].rstrip().endswith(
        f"// fs_main: approximately {frag.total} instruction slots used ({frag.tex} texture, {frag.alu} arithmetic), "
        f"{frag.temporaries} temporaries")
