"""The language on the arb target: control flow, integers, bools, aggregates, discard and outputs.

Each construct is emitted as ARB assembly, run by Mesa's ARB path on llvmpipe and compared with
the interpreter (dsl/interp.py) sample by sample; what ARB cannot express is refused in one line
naming the construct and the effect's line, while the other targets go on; small effects have
golden ARB text."""
from __future__ import annotations

import re

import numpy as np
import pytest

from backends import run_gl
from backends.arb import ArbBackend, BACKEND, fill_locals
from backends.common import BackendError
from dsl import (Effect, and_, array, cond, cross, dot, fori_loop, function, int_, ivec4, log, mat3, mat4, mod, normalize,
                 not_, or_, select, struct, to_float, to_int, transpose, vec2, vec3, vec4, while_loop)
from dsl.host import prepare_inputs
from dsl.interp import evaluate
from dsl.pipeline import build
from dsl.scene import Scene

BARE = Scene(constants=())
N = 512
BACKGROUND = (-7.0, -7.0, -7.0, -7.0)  # what a discarded sample keeps on Mesa
Light = struct("Light", position=vec3, color=vec3)


def _unit(binding: str) -> int:
    return int(re.search(r"\[(\d+)\]", binding).group(1))


def _vertex(v, scene):
    v.position(vec4(v.attribute("position", vec3), 1.0))
    v.out("uv", v.attribute("uv", vec2))


def _uv(seed: int = 2) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 2.0, size=(N, 2))


def run_fragment(program, uniforms: dict, uv: np.ndarray, backend=BACKEND):
    """Mesa's colours (one array per colour output) and the interpreter's outputs, same inputs."""
    emitted = backend.emit(program)
    code = emitted.stages["fragment"]
    uniforms = prepare_inputs(program, "fragment", {"uv": uv, **uniforms})
    want = evaluate(program.fragment, uniforms, "fp64")
    colours = [o for o in program.fragment.outputs if o.role == "color"]
    got = run_gl.run_arb_fragment(code.text, {_unit(x["binding"]): uv for x in code.bindings["inputs"]},
                                  fill_locals(code.bindings, uniforms), {}, N, colours=len(colours),
                                  background=BACKGROUND)
    got = [got] if len(colours) == 1 else list(got)
    return {o.name: g for o, g in zip(colours, got)}, want, code


def assert_same(program, uniforms: dict, uv=None, atol: float = 1e-5):
    uv = _uv() if uv is None else uv
    got, want, code = run_fragment(program, uniforms, uv)
    kept = ~want["discard"][:, 0] if "discard" in want else np.ones(N, bool)
    for name, colour in got.items():
        size = want[name].shape[1]
        np.testing.assert_allclose(colour[kept, :size], want[name][kept].astype(np.float64), atol=atol,
                                   err_msg=f"{name}\n{code.text}")
        if size < 4:  # the widened components: (x, 0, 0, 1)
            np.testing.assert_array_equal(colour[kept, size:], np.tile((0.0, 0.0, 1.0)[size - 1:], (kept.sum(), 1)))
        assert np.all(colour[~kept] == BACKGROUND[0]), "a discarded sample was written"
    return code


# ----- effects, each reaching a few constructs -------------------------------------------------------

@function
def falloff(d):
    return 1.0 / (1.0 + dot(d, d))


def _lights_fragment(f, scene):
    uv = f.varying("uv", vec2)
    lights = f.uniform("lights", array(Light, 3))
    p = vec3(uv, 0.0)

    def add_light(i, total):
        light = lights[i]
        return total + light.color * falloff(light.position - p)

    total = fori_loop(0, len(lights), add_light, vec3(0.0, 0.0, 0.0))
    f.out("color", vec4(total, 1.0))


LIGHTS = Effect("arb_lights", _vertex, _lights_fragment)
LIGHTS_UNIFORMS = {"lights": [{"position": [0.2, 0.3, 0.5], "color": [1.0, 0.5, 0.25]},
                              {"position": [1.0, -0.5, 0.2], "color": [0.1, 0.9, 0.3]},
                              {"position": [-0.4, 1.5, 1.0], "color": [0.6, 0.2, 0.8]}]}


def _branch_fragment(f, scene):
    uv = f.varying("uv", vec2)
    k = f.uniform("k", float)
    a, b = cond(uv.x > uv.y, lambda: (uv.x * k, uv.y + 1.0), lambda: (uv.y - k, uv.x * uv.y))
    f.out("color", vec4(a, b, select(uv.x < 0.5, k, 2.0 * k), 1.0))


BRANCH = Effect("arb_branch", _vertex, _branch_fragment)


def _nested_fragment(f, scene):
    uv = f.varying("uv", vec2)

    def step_(i, total, count):
        near = falloff(vec3(uv - to_float(i) * 0.25, 0.0))
        return cond(near > 0.5, lambda: (total + near, count + int_(1)), lambda: (total * 0.5, count))

    total, count = fori_loop(0, 3, step_, (0.0, int_(0)))
    # builtins that arb_lower expands, in a stage that needed flattening (they were refused there)
    f.out("color", vec2(log(1.0 + total), mod(to_float(count) + uv.x, 2.0)))


NESTED = Effect("arb_nested", _vertex, _nested_fragment)


def _integer_fragment(f, scene):
    uv = f.varying("uv", vec2)
    b = f.uniform("b", int)
    i = to_int(uv * 10.0)
    q, r = i / b, i % b
    small = select(i.x < i.y, i.x - b, i.y * b)
    f.out("color", to_float(ivec4(q, r)))
    f.out("more", vec2(to_float(small), to_float(i.x + i.y)))


INTEGER = Effect("arb_integer", _vertex, _integer_fragment)


def _bool_fragment(f, scene):
    uv = f.varying("uv", vec2)
    flag = f.uniform("flag", bool)
    inside = and_(uv.x > 0.0, uv.x < 1.0)
    either = or_(not_(inside), uv.y > 0.5)
    picked = select(and_(either, flag), 1.0, 0.25)
    f.out("color", vec4(to_float(inside), to_float(either != flag), picked, to_float(not_(either))))
    f.out("steps", vec2(to_float(uv.y >= 0.25), to_float(uv.x <= uv.y)))  # SGE each


BOOL = Effect("arb_bool", _vertex, _bool_fragment)


def _discard_fragment(f, scene):
    uv = f.varying("uv", vec2)
    f.discard(or_(uv.x < 0.2, uv.y > 1.5))
    f.out("color", vec3(uv, 0.5))


DISCARD = Effect("arb_discard", _vertex, _discard_fragment)


def _index_fragment(f, scene):
    uv = f.varying("uv", vec2)
    weights = f.uniform("weights", array(float, 4))
    i = to_int(uv.x * 4.0)  # -4 .. 8: outside the array on both sides, clamped
    local = fori_loop(0, 4, lambda k, a: a.set(k, to_float(k) * uv.y), array(float, 4)(0.0, 0.0, 0.0, 0.0))
    local = local.set(to_int(uv.y * 3.0), 9.0)
    f.out("color", vec2(weights[i], local[i]))


INDEX = Effect("arb_index", _vertex, _index_fragment)
INDEX_UNIFORMS = {"weights": np.array([0.5, 1.5, -2.0, 4.0])}


@pytest.mark.parametrize("effect, uniforms", [
    (LIGHTS, LIGHTS_UNIFORMS), (BRANCH, {"k": 0.75}), (BOOL, {"flag": True}), (BOOL, {"flag": False}),
    (DISCARD, {}), (INDEX, INDEX_UNIFORMS), (NESTED, {})],
    ids=["lights", "branch", "bool_true", "bool_false", "discard", "index", "nested"])
def test_construct_runs_on_mesa_as_the_interpreter_says(effect, uniforms):
    assert_same(build(effect, BARE), uniforms)


@pytest.mark.parametrize("b", [-3, 0, 2, 7])  # x / 0 and x % 0 are 0, as the interpreter says
def test_integer_division_and_remainder_follow_c_on_mesa(b):
    code = assert_same(build(INTEGER, BARE), {"b": b}, atol=0.0)
    assert "OPTION ARB_draw_buffers;" in code.text and "result.color[1]" in code.text


def test_a_discarded_sample_is_killed_where_the_condition_holds():
    code = assert_same(build(DISCARD, BARE), {})
    assert any(line.startswith("KIL ") for line in code.text.splitlines())
    assert code.counts.tex == 1  # Mesa counts KIL among the texture instructions


# ----- the vertex program: skinning through ARL and relative addressing --------------------------------

BONES = 100


def _skinning_vertex(v, scene):
    position = vec4(v.attribute("position", vec3), 1.0)
    ids = v.attribute("bone_ids", ivec4)
    weights = v.attribute("weights", vec4)
    bones = v.uniform("bones", array(mat4, BONES))
    skinned = vec4(0.0, 0.0, 0.0, 0.0)
    for k in range(4):
        skinned = skinned + (bones[ids[k]] * position) * weights[k]
    v.position(skinned)
    v.out("uv", skinned.xy * 0.5)


def _uv_fragment(f, scene):
    f.out("color", vec4(f.varying("uv", vec2), 0.0, 1.0))


SKINNING = Effect("arb_skinning", _skinning_vertex, _uv_fragment)


def _skinning_inputs(rng):
    bones = rng.normal(size=(BONES, 4, 4))
    ids = rng.integers(-3, BONES + 3, size=(N, 4))  # a few outside the array: clamped
    return {"position": rng.normal(size=(N, 3)), "bone_ids": ids, "weights": rng.uniform(0, 1, size=(N, 4)),
            "bones": bones}


def test_skinning_indexes_bones_with_relative_addressing_under_native_limits():
    program = build(SKINNING, BARE)
    with pytest.raises(BackendError, match=r"parameters exceed the 96 allowed by ARBvp1\.0"):
        BACKEND.emit(program)
    native = ArbBackend(limits="native")
    emitted = native.emit(program)
    native.validate(emitted, "skinning")
    code = emitted.stages["vertex"]
    assert "ADDRESS A0;" in code.text and re.search(r"DP[4H] \S+, \S+, bones\[A0\.x \+ 3\]", code.text)
    inputs = prepare_inputs(program, "vertex", _skinning_inputs(np.random.default_rng(4)))
    want = evaluate(program.vertex, inputs, "fp64")
    attributes = {_unit(x["binding"]): inputs[x["name"]] for x in code.bindings["inputs"]}
    got = run_gl.run_arb_vertex(code.text, attributes, fill_locals(code.bindings, inputs), N)
    np.testing.assert_allclose(got["result.position"], want["position"], rtol=1e-5, atol=1e-4)
    uv = next(o["binding"] for o in code.bindings["outputs"] if o["name"] == "uv")
    np.testing.assert_allclose(got[uv][:, :2], want["uv"], rtol=1e-5, atol=1e-4)


Lamp = struct("Lamp", position=vec3, color=vec3, power=float)


def _lamps_vertex(v, scene):
    p = v.attribute("position", vec3)
    which = v.attribute("which", int)
    lamps = v.uniform("lamps", array(Lamp, 5))
    tints = v.uniform("tints", array(vec3, 3))
    steps = v.uniform("steps", array(int, 5))
    lamp = lamps[which]
    lift = select(v.uniform("lit", array(bool, 5))[which], to_float(steps[which]), 0.5)
    v.position(vec4(p + lamp.position * lamp.power, lift))
    v.out("uv", (lamp.color * tints[which + 1]).xy)


LAMPS = Effect("arb_lamps", _lamps_vertex, _uv_fragment)


def test_vertex_program_reads_fields_of_struct_arrays_through_A0():
    program = build(LAMPS, BARE)
    code = BACKEND.emit(program).stages["vertex"]
    assert re.search(r"lamps\[A0\.x \+ 2\]\.x", code.text), code.text  # power: the third register of a Lamp
    rng = np.random.default_rng(8)
    given = {"position": rng.normal(size=(N, 3)), "which": rng.integers(-2, 7, size=N),
             "lamps": [{"position": rng.normal(size=3), "color": rng.normal(size=3), "power": rng.normal()}
                       for _ in range(5)], "tints": rng.normal(size=(3, 3)),
             "steps": np.array([3, -1, 4, 1, -5]), "lit": np.array([True, False, True, True, False])}
    inputs = prepare_inputs(program, "vertex", given)
    want = evaluate(program.vertex, inputs, "fp64")
    attributes = {_unit(x["binding"]): inputs[x["name"]] for x in code.bindings["inputs"]}
    got = run_gl.run_arb_vertex(code.text, attributes, fill_locals(code.bindings, inputs), N)
    np.testing.assert_allclose(got["result.position"], want["position"], atol=1e-5)
    np.testing.assert_allclose(got["result.texcoord[0]"][:, :2], want["uv"], atol=1e-5)


def test_a_matrix_chosen_per_fragment_is_refused():
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        frames = f.uniform("frames", array(mat4, 3))
        f.out("color", frames[to_int(uv.x * 3.0)] * vec4(uv, 0.0, 1.0))

    with pytest.raises(BackendError, match=r"test_arb_language\.py:\d+: a mat4 chosen per sample"):
        BACKEND.emit(build(Effect("frames", _vertex, fragment), BARE))


# ----- refusals: one line, the construct and the effect's line; the other targets go on ----------------

def _refused_fragment(kind):
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        if kind == "while":
            x = while_loop(lambda t: t < 1.0, lambda t: t + uv.x + 0.5, uv.y)
        elif kind == "traced_bound":
            x = fori_loop(0, f.uniform("count", int), lambda i, t: t + uv.x, 0.0)
        elif kind == "bits":
            x = to_float(to_int(uv.x * 8.0) & int_(3))
        else:
            x = to_float(to_int(uv.x * 8.0) << int_(2))
        f.out("color", vec4(x, 0.0, 0.0, 1.0))
    return fragment


@pytest.mark.parametrize("kind, words", [
    ("while", "a while_loop"), ("traced_bound", "a fori_loop with a traced bound"),
    ("bits", "the integer bit operation and"), ("shift", "the integer shift shl")])
def test_what_arb_cannot_express_is_refused_in_one_line_and_the_other_targets_go_on(kind, words):
    from shadeonce import compile as compiler

    program = build(Effect(f"refused_{kind}", _vertex, _refused_fragment(kind)), BARE)
    with pytest.raises(BackendError) as info:
        BACKEND.emit(program)
    message = str(info.value)
    assert "\n" not in message
    assert re.match(rf"\S*test_arb_language\.py:\d+: {re.escape(words)}", message), message
    # the C-like targets of this branch do not write the new ops yet: arb alone shows the refusal kept aside
    emitted, refused = compiler.emit_available(program, ["arb"], False, ["arb"])
    assert emitted == {} and refused == {"arb": message}


def test_a_while_refusal_names_the_users_line():
    program = build(Effect("refused_while", _vertex, _refused_fragment("while")), BARE)
    line = _refused_fragment.__code__.co_firstlineno + 4
    with pytest.raises(BackendError, match=rf"test_arb_language\.py:{line}: a while_loop"):
        BACKEND.emit(program)


# ----- golden text and counts ---------------------------------------------------------------------------

SMALL = {"arb_lights": LIGHTS, "arb_branch": BRANCH, "arb_integer": INTEGER, "arb_bool": BOOL, "arb_discard": DISCARD,
         "arb_index": INDEX, "arb_nested": NESTED}


@pytest.mark.parametrize("name", sorted(SMALL))
def test_golden(golden, name):
    emitted = BACKEND.emit(build(SMALL[name], BARE))
    golden(f"arb/{name}.fp", emitted.files[".fp"])  # the vertex programs are the same pass-through
    BACKEND.validate(emitted, name)


def test_skinning_golden(golden):
    emitted = ArbBackend(limits="native").emit(build(SKINNING, BARE))
    golden("arb/arb_skinning.vp", emitted.files[".vp"])


def test_flattening_leaves_a_program_without_the_new_constructs_alone(flagship):
    from backends.arb_flatten import flatten_stage

    program = build(flagship, flagship.default_scene)
    for stage in program.stages:
        assert flatten_stage(stage) is stage


# ----- read-back: the text reader runs what was written, KIL, ARL and relative addressing included -------

@pytest.mark.parametrize("name", sorted(SMALL))
def test_the_text_reader_runs_the_small_effects_as_the_interpreter(name):
    from backends import readback_arb

    program = build(SMALL[name], BARE)
    uniforms = {"arb_lights": LIGHTS_UNIFORMS, "arb_branch": {"k": 0.75}, "arb_integer": {"b": -3},
                "arb_bool": {"flag": True}, "arb_discard": {}, "arb_index": INDEX_UNIFORMS, "arb_nested": {}}[name]
    inputs = prepare_inputs(program, "fragment", {"uv": _uv(), **uniforms})
    code = BACKEND.emit(program).stages["fragment"]
    got = readback_arb.evaluate(code.text, code.bindings, inputs, "fp64")
    want = evaluate(program.fragment, inputs, "fp64")
    assert set(got) == set(want)
    kept = ~want["discard"][:, 0] if "discard" in want else np.ones(N, bool)
    for key in want:
        if key == "discard":
            np.testing.assert_array_equal(got[key], want[key])
        else:
            np.testing.assert_allclose(got[key][kept], want[key][kept].astype(np.float64), atol=1e-9)


def test_the_text_reader_runs_skinning_through_relative_addressing():
    from backends import readback_arb

    program = build(SKINNING, BARE)
    code = ArbBackend(limits="native").emit(program).stages["vertex"]
    inputs = prepare_inputs(program, "vertex", _skinning_inputs(np.random.default_rng(6)))
    got = readback_arb.evaluate(code.text, code.bindings, inputs, "fp64")
    want = evaluate(program.vertex, inputs, "fp64")
    np.testing.assert_allclose(got["position"], want["position"], atol=1e-9)
    planted = code.text.replace("bones[A0.x + 3]", "bones[A0.x + 2]", 1)  # a wrong row must show
    assert not np.allclose(readback_arb.evaluate(planted, code.bindings, inputs, "fp64")["position"], want["position"])


# ----- a fixed sweep of the fuzzer's language recipes (benchmarks/arb_language_fuzz.py runs thousands) ----

def test_language_recipes_agree_or_are_refused_in_one_line():
    from dsl import fuzz
    from shadeonce.arb_fuzzing import check_arb_language

    rng = np.random.default_rng(20261216)
    outcomes = [check_arb_language(fuzz.random_recipe(rng, 3, 15, language=True), int(rng.integers(2 ** 31)),
                                   validate=i % 10 == 0) for i in range(30)]
    refused = [o for o in outcomes if o != "agrees"]
    assert len(refused) < len(outcomes) // 2, refused
    # a construct names the effect's line; a program past a limit names the program and the limit
    assert all("\n" not in o and re.match(r"refused: (\S+:\d+: |arb fragment program of )", o)
               for o in refused), refused


def _tangent_frame_fragment(f, scene):
    # the parallax port's TBN: world to tangent space is the transpose of the frame's columns
    uv = f.varying("uv", vec2)
    t = normalize(vec3(uv, 1.0))
    b = normalize(vec3(-uv.y, uv.x, 0.5))
    n = cross(t, b)
    light = f.uniform("light", vec3)
    f.out("color", vec4(transpose(mat3(t, b, n)) * light, 1.0) + vec4(mat3(t, b, n) * light * 0.5, 0.0))


def test_a_frame_built_from_columns_and_its_transpose_multiply_on_mesa():
    program = build(Effect("arb_tangent_frame", _vertex, _tangent_frame_fragment), BARE)
    code = assert_same(program, {"light": np.array([0.3, -0.8, 2.0])}, atol=2e-5)
    assert len(re.findall(r"^DP3 ", code.text, re.M)) >= 3  # the transpose: a dot product per row
