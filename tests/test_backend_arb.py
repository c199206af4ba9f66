"""The ARB backend: lowering rules checked by interpretation, counts against the targets and
against Mesa's own, golden files assembled by Mesa, and Mesa runs compared with the interpreter."""
from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from backends import arb_lower as L
from backends import mesa, run_gl
from backends.arb import ArbBackend, BACKEND, fill_locals
from backends.common import BackendError, ValidationError
from dsl import (Effect, abs_, clamp, dFdx, dot, length, mix, normalize, reflect, saturate, select, sign,
                 smoothstep, sqrt, texture, texture_lod, vec2, vec3, vec4)
from dsl.interp import TextureData, evaluate, mipmapped_textures
from dsl.ir import Output, Stage, input_node
from dsl.passes.rewrite import Rewriter
from dsl.pipeline import build
from dsl.scene import Scene
from dsl.trace import Value
from dsl.types import FLOAT, VEC3

RNG_SEED = 5
BARE = Scene(constants=())  # for the small effects, which have no threshold to fix


# ----- lowering rules, each checked by interpreting the IR before and after it ------------------

A = input_node("varying", "a", VEC3)
B = input_node("varying", "b", VEC3)
C = input_node("varying", "c", VEC3)
S = input_node("varying", "s", FLOAT)
U = input_node("uniform", "u", VEC3)
W = input_node("uniform", "w", VEC3)
K = input_node("uniform", "k", FLOAT)
INPUTS = (A, B, C, S, U, W, K)


def _stage(expr: Value, kind: str = "fragment") -> Stage:
    node = expr.node
    if node.type.size != 4:
        node = vec4(Value(node), 1.0).node if node.type.size == 3 else vec4(Value(node)).node
    return Stage(kind, INPUTS, (Output("color", "color", node),))


def _random_inputs(n: int = 64):
    rng = np.random.default_rng(RNG_SEED)
    return {"a": rng.normal(size=(n, 3)), "b": rng.normal(size=(n, 3)), "c": rng.uniform(0.2, 2, size=(n, 3)),
            "s": rng.normal(size=n), "u": rng.normal(size=3), "w": rng.normal(size=3), "k": np.float64(rng.normal())}


def _fired(before: Stage, after: Stage) -> None:
    assert after.outputs[0].node is not before.outputs[0].node, "the rule did not apply"


def _same(before: Stage, after: Stage) -> None:
    inputs = _random_inputs()
    want = evaluate(before, inputs, "fp64")["color"]
    got = evaluate(after, inputs, "fp64")["color"]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


a, b, c, s, u, w, k = (Value(n) for n in INPUTS)

MATH_CASES = {
    "normalize": (lambda: normalize(a), {"normalize": [L.lower_normalize]}),
    "div": (lambda: a / c, {"div": [L.lower_div]}),
    "length": (lambda: vec3(length(a)), {"length": [L.lower_length]}),
    "sqrt": (lambda: sqrt(c), {"sqrt": [L.lower_sqrt]}),
    "dot2": (lambda: vec3(dot(a.xy, b.yz)), {"dot": [L.lower_dot2]}),
    "clamp": (lambda: clamp(a, -0.5, b.x), {"clamp": [L.lower_clamp]}),
    "reflect": (lambda: reflect(a, normalize(b)), {"reflect": [L.lower_reflect]}),
    "smoothstep": (lambda: smoothstep(-0.5, c.x, a), {"smoothstep": [L.lower_smoothstep]}),
    "sign": (lambda: sign(a), {"sign": [L.lower_sign]}),
    "select_lt": (lambda: select(a < b, a, c), {"select": [L.canonical_select]}),
    "select_gt": (lambda: select(a > b.x, b, c), {"select": [L.canonical_select]}),
    "select_le": (lambda: select(a <= b, a, c), {"select": [L.canonical_select]}),
    "select_ge": (lambda: select(s >= 0.25, a, c), {"select": [L.canonical_select]}),
    "select_eq": (lambda: select(Value(L._make("eq", a.node, a.node)), b, c), {"select": [L.canonical_select]}),
    "select_ne": (lambda: select(Value(L._make("ne", a.node, b.node)), b, c), {"select": [L.canonical_select]}),
    "vertex_select": (lambda: select(Value(L._make("lt", a.node, L._zero())), b, c), {"select": [L.vertex_select]}),
    "vertex_mix": (lambda: mix(a, b, c), {"mix": [L.vertex_mix]}),
    "extend_into_uniforms": (lambda: vec4(u + w * saturate(s), 1.0), {"construct": [L.extend_into_uniforms]}),
}


@pytest.mark.parametrize("case", sorted(MATH_CASES))
def test_lowering_rule_keeps_the_value(case):
    make, rules = MATH_CASES[case]
    before = _stage(make())
    after = Rewriter(rules).stage(before)
    _fired(before, after)
    _same(before, after)


def _cost_pass(name: str):
    return {p.__name__: p for p in L.cost_passes()}[name]


COST_CASES = {
    "scale_by_complement": lambda: k * (1.0 - abs_(s)) * a,
    "scalars_first": lambda: (s * a) * k,
    "widen_product": lambda: vec4(vec4(a, s).xyz * (u + w), vec4(a, s).w),
}


@pytest.mark.parametrize("case", sorted(COST_CASES))
def test_cost_rule_keeps_the_value(case):
    from dsl.ir import use_counts

    before = _stage(COST_CASES[case]())
    after = Rewriter(_cost_pass(case)(use_counts(before))).stage(before)
    _fired(before, after)
    _same(before, after)


def test_unfolding_a_scaled_vector_keeps_the_value():
    n = normalize(a)
    before = _stage(vec4(dot(n, b), n.z, 0.0, 1.0))
    after = L.replace_nodes(before, L.unfold_scaled(before))
    _fired(before, after)
    assert "normalize" not in {x.op for x in after.nodes()}
    _same(before, after)


def test_whole_lowering_keeps_the_value_and_leaves_only_arb_ops():
    before = _stage(vec4(smoothstep(0.0, 1.0, length(a)) * normalize(b) / c + sign(a) * mix(a, b, 0.25), 1.0))
    after = L.lower_stage(before)
    assert not {x.op for x in after.nodes()} & {"normalize", "div", "length", "smoothstep", "sign", "sqrt"}
    inputs = _random_inputs()
    np.testing.assert_allclose(evaluate(after, inputs, "fp64")["color"], evaluate(before, inputs, "fp64")["color"],
                               rtol=1e-9, atol=1e-9)


# ----- effects -----------------------------------------------------------------------------------

def _vertex_passthrough(v, names):
    pos = v.attribute("position", vec3)
    v.position(vec4(pos, 1.0))
    for name, t in names:
        v.out(name, v.attribute(name, t))


def plain_normal_mapping() -> Effect:
    """The `flat` scene by hand: normal mapping with diffuse and ambient light."""
    def vertex(v, scene):
        _vertex_passthrough(v, [("uv", vec2), ("light_ts", vec3)])

    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        n = normalize(texture(f.texture("normal_map"), uv).xyz * 2.0 - 1.0)
        light = normalize(f.varying("light_ts", vec3))
        albedo = texture(f.texture("albedo_map"), uv)
        diffuse = saturate(dot(n, light))
        f.out("color", vec4(albedo.rgb * (f.uniform("ambient", vec3) + f.uniform("light_color", vec3) * diffuse),
                            albedo.a))

    return Effect("plain_normal_mapping", vertex, fragment)


def toon_rim() -> Effect:
    """A small effect for select, mix, smoothstep, abs and a packed scalar uniform."""
    def vertex(v, scene):
        _vertex_passthrough(v, [("uv", vec2), ("view_ts", vec3)])

    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        view = normalize(f.varying("view_ts", vec3))
        base = texture(f.texture("base_map"), uv)
        rim = smoothstep(f.uniform("rim_start", float), 1.0, 1.0 - abs_(view.z))
        band = select(base.g > f.uniform("cut", float), 1.0, 0.5)
        colour = mix(base.rgb * band, f.uniform("rim_color", vec3), rim)
        f.out("color", vec4(colour, base.a))

    return Effect("toon_rim", vertex, fragment)


def _random_fragment_inputs(stage: Stage, n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    inputs = {}
    for node in stage.inputs:
        role, name = node.attr
        if role == "varying":
            if node.type.size == 2:
                inputs[name] = rng.uniform(-1.0, 2.0, size=(n, 2))
            else:
                inputs[name] = rng.normal(size=(n, node.type.size)) + np.array([0.0, 0.0, 0.5])[:node.type.size]
        elif role == "uniform":
            inputs[name] = rng.uniform(0.05, 1.0, size=node.type.shape) if node.type.shape else np.float64(
                rng.uniform(0.05, 1.0))
        else:
            inputs[name] = rng.uniform(0.0, 1.0, size=(8, 8, 4))
    return inputs


def run_on_mesa(program, emitted, n: int = 256):
    """Mesa's result.color and the interpreter's fp64 colour for the same random inputs."""
    stage = program.fragment
    inputs = _random_fragment_inputs(stage, n)
    want = evaluate(stage, inputs, "fp64")["color"]
    code = emitted.stages["fragment"]
    index = lambda binding: int(re.search(r"\[(\d+)\]", binding).group(1))  # noqa: E731
    texcoords = {index(x["binding"]): inputs[x["name"]] for x in code.bindings["inputs"]}
    mipmapped = mipmapped_textures(stage)
    textures = {index(t["binding"]): TextureData(t["name"], inputs[t["name"]], t["name"] in mipmapped)
                for t in code.bindings["textures"]}
    uniforms = {n_.attr[1]: inputs[n_.attr[1]] for n_ in stage.inputs_of("uniform")}
    got = run_gl.run_arb_fragment(code.text, texcoords, fill_locals(code.bindings, uniforms), textures, n)
    return got, want


@pytest.fixture(scope="module")
def flagship_programs(flagship):
    return {
        "default": build(flagship, flagship.default_scene),
        "default_unguarded": build(flagship, flagship.default_scene, guards=False),
        "front_facing": build(flagship, replace(flagship.default_scene, settings=(("front_facing_only", True),)),
                              guards=False),
        "flat": build(flagship, Scene(settings=(("perturb", "off"),))),
    }


# ----- counts and targets ------------------------------------------------------------------------

def test_flagship_fragment_meets_the_target_without_guards(flagship_programs):
    counts = BACKEND.emit(flagship_programs["default_unguarded"]).stages["fragment"].counts
    assert counts.total <= 21 and counts.temporaries <= 3, counts


def test_flagship_fragment_with_guards_pays_only_their_two_max(flagship_programs):
    counts = BACKEND.emit(flagship_programs["default"]).stages["fragment"].counts
    assert counts.total <= 23 and counts.temporaries <= 3, counts


def test_front_facing_only_meets_its_target(flagship_programs):
    counts = BACKEND.emit(flagship_programs["front_facing"]).stages["fragment"].counts
    assert counts.total <= 20 and counts.temporaries <= 3, counts


def test_flat_scene_and_plain_normal_mapping_meet_their_target(flagship_programs):
    assert BACKEND.emit(flagship_programs["flat"]).stages["fragment"].counts.total <= 13
    assert BACKEND.emit(build(plain_normal_mapping(), BARE)).stages["fragment"].counts.total <= 13


@pytest.mark.parametrize("name", ["default", "default_unguarded", "front_facing", "flat"])
def test_mesa_counts_our_instructions_plus_end(flagship_programs, name):
    emitted = BACKEND.emit(flagship_programs[name])
    for kind, code in emitted.stages.items():
        info = mesa.program_info(code.text, f"{name}{code.suffix}")
        assert info.counts["instructions"] == code.counts.total + 1, (kind, info.counts)
        assert info.counts["temporaries"] == code.counts.temporaries
        if kind == "fragment":
            assert (info.counts["alu"], info.counts["tex"]) == (code.counts.alu, code.counts.tex)
    BACKEND.validate(emitted, name)


def test_counts_comment_ends_the_file(flagship_programs):
    code = BACKEND.emit(flagship_programs["default_unguarded"]).stages["fragment"]
    assert code.text.rstrip().splitlines()[-1].startswith(f"# {code.counts.total} instructions, "
                                                          f"{code.counts.temporaries} R-regs")


def test_reflection_says_what_each_local_holds(flagship_programs):
    bindings = BACKEND.emit(flagship_programs["default"]).stages["fragment"].bindings
    held = list(bindings["locals"].values())
    assert ["ambient.x", "ambient.y", "ambient.z", "1.0"] in held
    assert ["light_color.x", "light_color.y", "light_color.z", "0.0"] in held
    strength = next(x for x in bindings["uniforms"] if x["name"] == "strength")
    assert strength["binding"][0].startswith("program.local[") and strength["binding"][0][-2] == "."
    vertex = BACKEND.emit(flagship_programs["default"]).stages["vertex"].bindings
    model = next(x for x in vertex["uniforms"] if x["name"] == "model")
    assert "rows" in model["layout"]


# ----- Mesa runs ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["default", "default_unguarded", "front_facing", "flat"])
def test_mesa_computes_the_interpreters_colour(flagship_programs, name):
    program = flagship_programs[name]
    got, want = run_on_mesa(program, BACKEND.emit(program))
    assert np.abs(got - want).max() < 1e-5, np.abs(got - want).max()


@pytest.mark.parametrize("make", [plain_normal_mapping, toon_rim])
def test_small_effects_run_on_mesa(make):
    program = build(make(), BARE)
    got, want = run_on_mesa(program, BACKEND.emit(program))
    assert np.abs(got - want).max() < 1e-5, np.abs(got - want).max()


# ----- golden files ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["view_dependent_bump", "plain_normal_mapping", "toon_rim"])
def test_golden(golden, flagship, name):
    effect = {"view_dependent_bump": flagship, "plain_normal_mapping": plain_normal_mapping(),
              "toon_rim": toon_rim()}[name]
    emitted = BACKEND.emit(build(effect, flagship.default_scene if effect is flagship else BARE))
    for suffix, text in emitted.files.items():
        golden(f"arb/{name}{suffix}", text)
    BACKEND.validate(emitted, name)


def test_output_is_deterministic(flagship):
    first = BACKEND.emit(build(flagship)).files
    second = BACKEND.emit(build(flagship)).files
    assert first == second


# ----- errors ------------------------------------------------------------------------------------

def test_exceeding_a_limit_is_a_clear_error():
    def vertex(v, scene):
        _vertex_passthrough(v, [("uv", vec2)])

    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        total = texture(f.texture("t0"), uv)
        for i in range(1, 26):
            total = total + texture(f.texture(f"t{i}"), uv)
        f.out("color", total)

    with pytest.raises(BackendError, match=r"26 tex exceed the 24 allowed by ARBfp1\.0 \(2 too many\)"):
        BACKEND.emit(build(Effect("too_many_fetches", vertex, fragment), BARE))


def test_native_limits_come_from_mesa(flagship_programs):
    limits = mesa.native_limits("fragment")
    assert limits["instructions"] >= 72 and limits["indirections"] >= 4
    assert ArbBackend(limits="native").emit(flagship_programs["default"]).stages["fragment"].counts.total <= 23


def test_derivatives_are_refused_with_the_effect_line():
    def vertex(v, scene):
        _vertex_passthrough(v, [("uv", vec2)])

    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        f.out("color", vec4(dFdx(texture(f.texture("height"), uv).x), 0.0, 0.0, 1.0))

    with pytest.raises(BackendError, match=r"test_backend_arb\.py:\d+: dfdx .*arb target"):
        BACKEND.emit(build(Effect("slope", vertex, fragment), BARE))


def test_explicit_lod_is_refused():
    def vertex(v, scene):
        _vertex_passthrough(v, [("uv", vec2)])

    def fragment(f, scene):
        f.out("color", texture_lod(f.texture("t"), f.varying("uv", vec2), 1.0))

    with pytest.raises(BackendError, match="sample_lod"):
        BACKEND.emit(build(Effect("lod", vertex, fragment), BARE))


def test_mesa_error_names_file_and_line():
    with pytest.raises(ValidationError, match=r"broken\.fp:3: Mesa's ARB assembler"):
        mesa.program_info("!!ARBfp1.0\nTEMP a;\nFOO a, a;\nEND\n", "broken.fp")


def test_height_map_offset_fetches_fit_the_indirection_limit(flagship):
    """The four offset fetches of normal_source = "height_map": each coordinate is one vector ADD
    of uv and a host-filled local (arb_lower.offset_vector), and the fetches are grouped by
    texture level, so the program stays within ARBfp1.0's 4 indirections and Mesa runs it right."""
    from dsl import load_scene

    scene = load_scene(str(Path(__file__).resolve().parent.parent / "examples" / "scenes" / "height_map.toml"))
    program = build(flagship, scene)
    emitted = BACKEND.emit(program)
    BACKEND.validate(emitted, "height_map")
    counts = emitted.stages["fragment"].counts
    assert counts.tex == 5 and counts.extra["indirections"] <= 4, counts.as_dict()
    assert not any(line.startswith("MOV") and "uv" in line for line in emitted.stages["fragment"].text.splitlines())
    got, want = run_on_mesa(program, emitted)
    np.testing.assert_allclose(got, want, atol=2e-5)
