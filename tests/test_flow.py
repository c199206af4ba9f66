"""Control flow and functions in the C-like targets: every target's validator accepts the small
flow effects (tests/flow_effects.py), their text read back and run with NumPy equals the
interpreter, llvmpipe (GLSL) and lavapipe (WGSL) compute what the interpreter computes, the
shared scheduler keeps guarded values in their branch and loop invariants out of their loop,
and the text reads like the effect: loops as loops, the effect's names kept."""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from backends import get_backend, run_gl, run_wgpu
from backends.common import schedule
from backends.readback import evaluate_stage_text, text_counts
from dsl import Effect, cond, dot, fori_loop, normalize, texture, vec2, vec3, vec4
from dsl.host import prepare_inputs, user_inputs
from dsl.interp import evaluate
from dsl.pipeline import build
from flow_effects import BRANCHES, FUNCTIONS, LOOPS, NESTED, SHARED
from small_effects import PLAIN, quad_vertex

EFFECTS = {"branches": BRANCHES, "loops": LOOPS, "functions": FUNCTIONS, "nested": NESTED}
CLIKE = ("glsl", "glsl_es", "glsl_vk", "hlsl", "wgsl")
GOLDEN = {"glsl": ".frag", "hlsl": ".hlsl", "wgsl": ".wgsl"}
N = 256  # a multiple of 4: implicit levels of detail are taken over 2x2 quads


@pytest.fixture(scope="module")
def programs():
    return {name: build(effect, PLAIN) for name, effect in EFFECTS.items()}


@pytest.fixture(scope="module")
def emitted(programs):
    return {(name, t): get_backend(t).emit(p, spirv_counts=False) for name, p in programs.items() for t in CLIKE}


def fragment_inputs(program, n: int = N, seed: int = 5) -> dict:
    rng = np.random.default_rng(seed)
    given = {}
    for node in user_inputs(program, "fragment"):
        role, name = node.attr
        if role == "varying":
            given[name] = rng.uniform(0.0, 1.0, (n, node.type.size))
        elif role == "texture":
            given[name] = rng.uniform(0.0, 1.0, (8, 8, 4))
        else:
            given[name] = rng.uniform(0.2, 0.9, node.type.shape) if node.type.shape else np.float64(rng.uniform(0.2, 0.9))
    return prepare_inputs(program, "fragment", given)


def shown(emitted_, kind="fragment") -> str:
    return emitted_.stages[kind].text


@pytest.mark.parametrize("target", CLIKE)
@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_validators_accept_the_flow(emitted, name, target):
    get_backend(target).validate(emitted[name, target], name)


@pytest.mark.parametrize("target", sorted(GOLDEN))
@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_flow_golden(golden, emitted, name, target):
    text = emitted[name, target].files[GOLDEN[target]]
    golden(f"{target}/{name}{GOLDEN[target]}", text)


@pytest.mark.parametrize("target", ("glsl", "hlsl", "wgsl"))
@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_text_agrees_with_the_interpreter(programs, emitted, name, target):
    program = programs[name]
    inputs = fragment_inputs(program)
    want = evaluate(program.fragment, inputs, "fp32")
    got = evaluate_stage_text(target, emitted[name, target], "fragment", inputs)
    assert got.keys() == want.keys()
    for key in want:
        assert np.array_equal(got[key].astype(np.float64), want[key].astype(np.float64)), key
    if "discard" in want:  # the inputs reach both sides of the discard
        assert 0 < want["discard"].sum() < N


@pytest.mark.parametrize("name,target,old,new", [
    ("loops", "glsl", "scale = scale * 0.5;", "scale = scale * 0.25;"),  # a loop's update
    ("loops", "hlsl", "depth = depth + 0.125;", "depth = depth + 0.25;"),  # the march's step
    ("loops", "wgsl", "i < 4; i++", "i < 3; i++"),  # a loop's trip count
    ("branches", "wgsl", "so_in.quad_uv.x > so_fragment_uniforms.edge", "so_in.quad_uv.x < so_fragment_uniforms.edge"),
    ("branches", "glsl", "discard;", "so_cond_1 = 0.0;"),  # a discard that no longer happens
    ("functions", "hlsl", "return max(dot(normal, light), 0.0);", "return max(dot(light, light), 0.0);"),
])
def test_reader_reports_a_wrong_loop_branch_or_function(programs, emitted, name, target, old, new):
    code = emitted[name, target]
    text = code.stages["fragment"].text
    assert old in text
    broken = dataclasses.replace(code.stages["fragment"], text=text.replace(old, new, 1))
    files = {k: (v.replace(old, new, 1) if v == text else v) for k, v in code.files.items()}
    wrong = dataclasses.replace(code, stages={**code.stages, "fragment": broken}, files=files)
    inputs = fragment_inputs(programs[name])
    got = evaluate_stage_text(target, wrong, "fragment", inputs)
    want = evaluate(programs[name].fragment, inputs, "fp32")
    assert got.keys() != want.keys() or any(not np.array_equal(got[k].astype(float), want[k].astype(float))
                                            for k in want)


# ----- on the drivers -------------------------------------------------------------------------------

def expected_pixels(program, inputs) -> np.ndarray:
    """The interpreter's colour, with a discarded fragment left at the cleared (0, 0, 0, 0)."""
    out = evaluate(program.fragment, inputs, "fp64")
    color = out["color"].astype(np.float64)
    if "discard" in out:
        color[out["discard"][:, 0].astype(bool)] = 0.0
    return color


def mipmapped(program) -> set[str]:
    return {n.args[0].attr[1] for n in program.fragment.nodes() if n.op in ("sample_bias", "sample_lod")}


@pytest.mark.parametrize("target", ("glsl", "wgsl"))
@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_drivers_agree_with_the_interpreter(programs, emitted, name, target):
    program = programs[name]
    inputs = fragment_inputs(program, n=1024, seed=9)
    code = emitted[name, target].stages["fragment"]
    if target == "glsl":
        got = run_gl.run_glsl_fragment(code.text, code.bindings, inputs, 1024, mipmapped(program))
    else:
        got = run_wgpu.run_wgsl_fragment(code.text, code.bindings, inputs, 1024, mipmapped(program))
    want = expected_pixels(program, inputs)
    # fp32 on the driver against fp64 here; a texel lookup off by a filter weight would be ~1e-2
    assert np.abs(got - want).max() < 2e-4


# ----- where the scheduler puts things, and how the text reads ------------------------------------------

def _guarded_fragment(f, scene):
    uv = f.varying("quad_uv", vec2)
    light = f.uniform("light", vec3)
    tex = f.texture("detail_map")
    picked = texture(tex, uv).xyz  # an implicit level of detail: computed outside the branch

    def near(x):
        return normalize(picked * 2.0 - 1.0) * x

    def far(x):
        return vec3(x, x, x)

    (shade,) = cond(uv.x > 0.5, lambda x: (near(x),), lambda x: (far(x),), uv.y)

    def step(i, total):
        return total + dot(normalize(light), shade) * 0.25  # normalize(light) is loop invariant

    total = fori_loop(0, 4, step, 0.0)
    f.out("color", vec4(shade, total))


GUARDED = Effect("guarded", quad_vertex, _guarded_fragment)


def _between(text: str, start: str, stop: str) -> str:
    return text[text.index(start):text.index(stop, text.index(start))]


def test_scheduler_keeps_guarded_values_in_their_branch():
    text = get_backend("glsl").emit(build(GUARDED, PLAIN), spirv_counts=False).stages["fragment"].text
    branch = _between(text, "if (quad_uv.x > 0.5)", "} else {")
    assert "inversesqrt" in branch  # the normalize only the near side computes
    head = text[:text.index("if (quad_uv.x > 0.5)")]
    assert "texture(detail_map, quad_uv)" in head  # the quad op goes as far out as it can
    loop = _between(text, "for (int i = 0; i < 4; ++i)", "}")
    assert "light" not in loop and "inversesqrt" not in loop  # what does not depend on i is computed before
    assert "dot(light * inversesqrt(" in text[:text.index("for (int i")]


def test_scheduler_places_every_node_once():
    program = build(GUARDED, PLAIN)
    sched = schedule([o.node for o in program.fragment.outputs])
    placed = [n for b in [sched.top, *sched.regions.values()] for n in b.nodes]
    assert len(placed) == len(set(placed)) == len(sched.order)
    for node in sched.order:  # every operand is computed in the block of its user or around it
        for a in node.args:
            block = sched.block_of[node]
            while block is not None and block is not sched.block_of[a]:
                block = block.parent
            assert block is sched.block_of[a], (node, a)


def test_the_text_keeps_the_effects_names(emitted):
    glsl = shown(emitted["loops", "glsl"])
    assert "for (int i = 0; i < 4; ++i) {" in glsl
    assert "vec3 total = vec3(0.0, 0.0, 0.0);" in glsl and "float scale = 1.0;" in glsl
    assert "while (depth < height) {" in glsl
    wgsl = shown(emitted["loops", "wgsl"])
    assert "for (var i: i32 = 0; i < 4; i++) {" in wgsl and "var total: vec3<f32>" in wgsl
    functions = shown(emitted["functions", "glsl"])
    assert "float lambert(vec3 normal, vec3 light)" in functions
    assert "vec3 shade(vec3 normal, vec3 light, vec3 albedo)" in functions
    assert len(re.findall(r"^vec3 shade\(", functions, re.M)) == 1  # written once, called twice
    assert functions.count("shade(") == 3
    hlsl = emitted["functions", "hlsl"].files[".hlsl"]
    assert len(re.findall(r"^float3 shade\(", hlsl, re.M)) == 1
    branches = shown(emitted["branches", "glsl"])
    assert "vec3 tint;" in branches and "discard;" in branches


def test_scheduler_puts_in_each_loop_what_its_iterations_count(programs):
    """dsl/loops.py counts an iteration's ops from the parameters they depend on; the scheduler
    places nodes from the uses: the two agree on what each loop of LOOPS runs per iteration."""
    from dsl.loops import loop_counts
    stage = programs["loops"].fragment
    sched = schedule([o.node for o in stage.outputs])
    placed = {}
    for node in sched.order:
        block = sched.block_of[node]
        while block is not None:
            if block.owner is not None and block.owner.op in ("for", "while"):
                placed.setdefault(block.owner, []).append(node)
                break
            block = block.parent
    figures = loop_counts(stage)
    loops = [n for n in sched.order if n.op in ("for", "while")]
    assert [row["loop"] for row in figures] == [n.op for n in loops] == ["for", "while"]
    for row, loop in zip(figures, loops):
        costly = [n for n in placed[loop] if n.op not in ("param", "get", "swizzle", "construct", "const")]
        tex = sum(1 for n in costly if n.op.startswith("sample"))
        assert (row["alu_per_iteration"], row["tex_per_iteration"]) == (len(costly) - tex, tex)
    assert figures[0]["trip_count"] == 4 and figures[1]["trip_count"] is None


@pytest.mark.parametrize("target", ("glsl", "hlsl", "wgsl"))
def test_parsed_counts_equal_the_writers_counts(emitted, target):
    for name in EFFECTS:
        for kind, code in emitted[name, target].stages.items():
            own = {k: code.counts.as_dict()[k] for k in ("total", "alu", "tex", "temporaries")}
            assert text_counts(target, emitted[name, target], kind) == own, (name, kind)


@pytest.mark.parametrize("target", ("glsl", "hlsl", "wgsl"))
def test_a_function_both_stages_call(target):
    program = build(SHARED, PLAIN)
    emitted_ = get_backend(target).emit(program, spirv_counts=False)
    get_backend(target).validate(emitted_, "shared")
    texts = list(dict.fromkeys(code.text for code in emitted_.stages.values()))
    definitions = sum(len(re.findall(r"^(fn |\w+ )squash\(", t, re.M)) for t in texts)
    assert definitions == (2 if target == "glsl" else 1)  # one file: written once
    assert all("k_2" not in t for t in texts)  # its parameter keeps its name beside the uniform k
    rng = np.random.default_rng(3)
    vertex_inputs = {"corner": rng.uniform(-1, 1, (N, 2)), "clip_from_quad": np.eye(4)}
    for kind, inputs in (("vertex", vertex_inputs), ("fragment", fragment_inputs(program))):
        want = evaluate(program.stage(kind), inputs, "fp32")
        got = evaluate_stage_text(target, emitted_, kind, inputs)
        assert all(np.array_equal(got[k], want[k]) for k in want), kind


def test_no_line_is_longer_than_120_characters(emitted, flagship):
    from small_effects import ASSORTED
    files = [text for e in emitted.values() for text in e.files.values()]
    for program in (build(flagship, flagship.default_scene), build(ASSORTED, PLAIN)):
        files += [text for t in CLIKE for text in get_backend(t).emit(program, spirv_counts=False).files.values()]
    widest = max((line for text in files for line in text.splitlines()), key=len)
    assert len(widest) <= 120, widest


def test_output_is_deterministic(programs):
    for name, program in programs.items():
        for target in ("glsl", "hlsl", "wgsl"):
            a = get_backend(target).emit(program, spirv_counts=False).files
            b = get_backend(target).emit(build(EFFECTS[name], PLAIN), spirv_counts=False).files
            assert a == b


def test_wgsl_samples_at_the_base_level_inside_a_branch_and_refuses_a_mipmapped_one():
    """WGSL takes an implicit level of detail in uniform control flow only (Tint rejected the
    parallax port's ray march): a texture with no mipmaps is read at level 0 inside a loop, which
    is the same sample; a mipmapped one is refused in one line naming the line."""
    import pytest
    from backends import get_backend
    from backends.common import BackendError
    from dsl import Effect, fori_loop, texture, texture_lod, to_float, vec2, vec3, vec4
    from dsl.pipeline import build
    from dsl.scene import Scene

    def vertex(v, scene):
        p = v.attribute("position", vec3)
        v.position(vec4(p, 1.0))
        v.out("uv", p.xy)

    def fragment_of(mipmapped):
        def fragment(f, scene):
            uv, t = f.varying("uv", vec2), f.texture("t")
            # the coordinate depends on the counter: the sample cannot leave the loop
            picked = fori_loop(0, 3, lambda i, acc: acc + texture(t, uv * to_float(i)), vec4(0.0))
            extra = texture_lod(t, uv, 1.0) if mipmapped else vec4(0.0)
            f.out("color", picked + extra)
        return fragment

    plain = get_backend("wgsl").emit(build(Effect("plain", vertex, fragment_of(False)), Scene()),
                                     spirv_counts=False)
    assert "textureSampleLevel(" in plain.files[".wgsl"] and "textureSample(" not in plain.files[".wgsl"]
    with pytest.raises(BackendError, match="uniform control flow only") as err:
        get_backend("wgsl").emit(build(Effect("levels", vertex, fragment_of(True)), Scene()), spirv_counts=False)
    assert "test_flow.py:" in str(err.value) and "\n" not in str(err.value)
