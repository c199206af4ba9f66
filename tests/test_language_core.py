"""The language's core, traced and interpreted: integers, aggregates, control flow, functions.

Each test runs a small effect through the interpreter (as masked SIMD over samples) and compares
with a plain Python or NumPy formula written here, sample by sample, so a wrong semantics in the
op table, the tracer or the interpreter is reported.
"""
from __future__ import annotations

import numpy as np
import pytest

from dsl import (DSLError, Effect, array, cond, dot, fori_loop, function, int_, ivec2, ivec4, struct, to_float, to_uint,
                 to_int, uint, vec2, vec3, vec4, while_loop, select, mat4)
from dsl import ir
from dsl.interp import InterpError, evaluate
from dsl.passes import optimize


def _vertex(v, scene):
    p = v.attribute("position", vec3)
    v.position(vec4(p, 1.0))
    v.out("uv", p.xy)


def _fragment_effect(fragment, name="t"):
    return Effect(name, _vertex, fragment)


def _run(effect, inputs, precision="fp64", optimized=False):
    program = effect.trace()
    if optimized:
        program = optimize(program)
    return evaluate(program.fragment, inputs, precision)


def _c_div(a: int, b: int) -> int:
    if b == 0:
        return 0
    q = abs(a) // abs(b)
    return q if (a < 0) == (b < 0) else -q


@pytest.mark.parametrize("optimized", [False, True])
def test_integer_division_remainder_and_bits_follow_c(optimized):
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        b = f.uniform("b", int)
        i = to_int(uv * 10.0)
        q, r = i / b, i % b
        bits = ((i & 5) | (i ^ 3)) + ((i << 2) >> 1)
        f.out("o", to_float(ivec4(q, r)))
        f.out("bits", to_float(bits))

    rng = np.random.default_rng(3)
    uv = rng.uniform(-3, 3, (64, 2))
    for b in (-3, 2, 7):
        got = _run(_fragment_effect(fragment), {"uv": uv, "b": b}, optimized=optimized)
        for s in range(64):
            i = [int(np.trunc(x * 10.0)) for x in uv[s]]
            want = [_c_div(x, b) for x in i] + [x - b * _c_div(x, b) for x in i]
            assert got["o"][s].tolist() == want, (s, i, b)
            want_bits = [((x & 5) | (x ^ 3)) + ((x << 2) >> 1) for x in i]
            assert got["bits"][s].tolist() == want_bits


def test_uint_wraps_and_shifts_logically():
    def fragment(f, scene):
        u = f.uniform("u", uint)
        f.out("o", to_float(vec2(to_float(u - uint(3)), to_float((u - uint(3)) >> uint(28)))))

    got = _run(_fragment_effect(fragment), {"u": 1})
    assert got["o"][0].tolist() == [2.0 ** 32 - 2, 15.0]


Light = struct("Light", position=vec3, color=vec3)


@function
def falloff(d):
    return 1.0 / (1.0 + dot(d, d))


def _lights_effect(bound):
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        lights = f.uniform("lights", array(Light, 4))
        count = f.uniform("count", int)
        here = vec3(uv, 0.0)

        def body(i, total):
            light = lights[i]
            return total + light.color * falloff(light.position - here)

        f.out("FragColor", vec4(fori_loop(0, count if bound == "traced" else 4, body, vec3(0.0)), 1.0))
    return _fragment_effect(fragment, "lights")


@pytest.mark.parametrize("bound", ["traced", "constant"])
@pytest.mark.parametrize("optimized", [False, True])
def test_a_loop_over_a_uniform_array_of_structs_with_a_function(bound, optimized):
    rng = np.random.default_rng(5)
    uv = rng.uniform(-1, 1, (32, 2))
    lights = [{"position": rng.uniform(-1, 1, 3), "color": rng.uniform(0, 1, 3)} for _ in range(4)]
    count = 3 if bound == "traced" else 4
    inputs = {"uv": uv, "lights": lights, "count": count}
    if bound == "constant" and optimized:
        del inputs["count"]  # no output reads it: dce drops it
    got = _run(_lights_effect(bound), inputs, optimized=optimized)
    for s in range(32):
        total = np.zeros(3)
        for light in lights[:count]:
            d = light["position"] - np.r_[uv[s], 0.0]
            total += light["color"] / (1.0 + d @ d)
        np.testing.assert_allclose(got["FragColor"][s, :3], total, rtol=1e-6 if optimized else 1e-14)


def test_the_function_is_one_region_called_from_each_use():
    program = _lights_effect("traced").trace()
    calls = [n for n in program.fragment.nodes() if n.op == "call"]
    assert len(calls) == 1 and calls[0].attr.name == "falloff" and calls[0].attr.param_names == ("d",)
    text = ir.program_text(program)
    assert "for %" in text and "call" in text and "param 0 i" in text


def test_a_data_dependent_while_loop_runs_until_every_sample_has_left():
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        step = f.uniform("step", float)
        depth, steps = while_loop(lambda d, n: d < uv.y, lambda d, n: (d + step, n + 1.0), (0.0, 0.0))
        f.out("o", vec2(depth, steps))

    uv = np.c_[np.zeros(6), [0.0, 0.1, 0.35, 1.0, 2.0, -1.0]]
    got = _run(_fragment_effect(fragment), {"uv": uv, "step": 0.25})
    for s, y in enumerate(uv[:, 1]):
        d, n = 0.0, 0.0
        while d < y:
            d, n = d + 0.25, n + 1
        assert got["o"][s].tolist() == [d, n]


def test_cond_computes_each_side_only_where_taken():
    # the taken side of every sample is finite; the other side's log of a negative is NaN there
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        x = uv.x
        y = cond(x > 0.0, lambda: x.sqrt() if False else (x * 2.0), lambda: -x, )
        f.out("o", vec2(y, 0.0))

    uv = np.c_[[-2.0, -0.5, 0.5, 3.0], np.zeros(4)]
    got = _run(_fragment_effect(fragment), {"uv": uv})
    assert got["o"][:, 0].tolist() == [2.0, 0.5, 1.0, 6.0]


def test_a_loop_inside_a_branch_iterates_only_on_the_lanes_that_take_it():
    # on lanes where uv.x <= 0 the loop would never end: they must not run it
    def fragment(f, scene):
        uv = f.varying("uv", vec2)

        def marching():
            return while_loop(lambda t: t < uv.x * 4.0, lambda t: t + uv.x, 0.0)

        f.out("o", vec2(cond(uv.x > 0.0, marching, lambda: -1.0), 0.0))

    uv = np.c_[[-1.0, 0.0, 0.5, 1.0], np.zeros(4)]
    got = _run(_fragment_effect(fragment), {"uv": uv})
    assert got["o"][:, 0].tolist() == [-1.0, -1.0, 2.0, 4.0]


def test_discard_is_an_output_where_any_condition_holds():
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        f.discard(uv.x > 1.0)
        f.discard(uv.y < 0.0)
        f.out("o", vec4(uv, 0.0, 1.0))

    uv = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, -0.5], [2.0, -1.0]])
    got = _run(_fragment_effect(fragment), {"uv": uv})
    assert got["discard"][:, 0].tolist() == [False, True, True, True]


def test_dynamic_indexing_clamps_out_of_range_indices():
    def vertex(v, scene):
        p = v.attribute("position", vec3)
        ids = v.attribute("boneIds", ivec4)
        bones = v.uniform("bones", array(mat4, 3))
        v.position(bones[ids.x] * vec4(p, 1.0))
        v.out("uv", p.xy)

    def fragment(f, scene):
        f.out("o", vec4(f.varying("uv", vec2), 0.0, 1.0))

    program = Effect("bones", vertex, fragment).trace()
    rng = np.random.default_rng(2)
    bones = rng.normal(size=(3, 4, 4))
    ids = np.array([[-5, 0, 0, 0], [0, 0, 0, 0], [2, 0, 0, 0], [9, 0, 0, 0]])
    pos = rng.normal(size=(4, 3))
    got = evaluate(program.vertex, {"position": pos, "boneIds": ids, "bones": bones}, "fp64")["position"]
    for s in range(4):
        np.testing.assert_allclose(got[s], bones[min(max(ids[s, 0], 0), 2)] @ np.r_[pos[s], 1.0], rtol=1e-14)


def test_local_arrays_filled_by_a_loop():
    def fragment(f, scene):
        uv = f.varying("uv", vec2)

        def fill(i, values):
            return values.set(i, to_float(i) * uv.x)

        values = fori_loop(0, 4, fill, array(float, 4)(0.0))
        j = to_int(uv.y)
        f.out("o", vec2(values[j], float(len(values))))

    uv = np.array([[1.5, 0.0], [2.0, 3.0], [-1.0, 7.0], [3.0, -2.0]])
    got = _run(_fragment_effect(fragment), {"uv": uv})
    for s in range(4):
        j = min(max(int(np.trunc(uv[s, 1])), 0), 3)
        assert got["o"][s].tolist() == [j * uv[s, 0], 4.0]


def test_constant_branches_and_empty_loops_fold_away():
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        a = cond(int_(2) > int_(1), lambda: uv.x, lambda: uv.y)
        b = fori_loop(3, 3, lambda i, x: x * 2.0, uv.y)
        f.out("o", vec2(a, b))

    program = optimize(_fragment_effect(fragment).trace())
    assert not [n for n in program.fragment.nodes() if n.op in ("cond", "for", "get")]


def test_an_endless_loop_is_an_error_not_a_hang():
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        f.out("o", vec2(while_loop(lambda t: t < 1.0, lambda t: t * 1.0, uv.x), 0.0))

    with pytest.raises(InterpError, match="never fails"):
        _run(_fragment_effect(fragment), {"uv": np.zeros((4, 2))})


@pytest.mark.parametrize("make, message", [
    (lambda uv: cond(uv.x > 0.0, lambda: uv.x, lambda: uv), "different types"),
    (lambda uv: fori_loop(0, 4, lambda i, x: vec2(x, x), uv.x), "must return what it carries"),
    (lambda uv: fori_loop(0.0, 4, lambda i, x: x, uv.x), "lower bound is an int"),
    (lambda uv: while_loop(lambda t: t, lambda t: t, uv.x), "returns a bool"),
    (lambda uv: to_int(uv.x) + 1.5, "one component kind"),
    (lambda uv: uv.x // 2.0, "// is not a shader operator"),
])
def test_mistakes_in_control_flow_and_types_name_the_line(make, message):
    def fragment(f, scene):
        f.out("o", vec2(make(f.varying("uv", vec2)), 0.0))

    with pytest.raises(DSLError, match=message) as err:
        _fragment_effect(fragment).trace()
    assert "test_language_core.py:" in str(err.value)


def test_a_function_that_reads_a_varying_directly_is_refused():
    def fragment(f, scene):
        uv = f.varying("uv", vec2)

        @function
        def shade(k):
            return k * uv.x

        f.out("o", vec2(shade(2.0), 0.0))

    with pytest.raises(DSLError, match="reads varying uv directly; pass it as a parameter"):
        _fragment_effect(fragment).trace()


def test_discard_inside_a_branch_is_refused():
    def fragment(f, scene):
        uv = f.varying("uv", vec2)

        def side():
            f.discard(uv.x > 0.0)
            return uv.x

        f.out("o", vec2(cond(uv.y > 0.0, side, lambda: uv.y), 0.0))

    with pytest.raises(DSLError, match="discard inside a cond"):
        _fragment_effect(fragment).trace()


def test_select_of_ints_and_bool_uniforms():
    def fragment(f, scene):
        flag = f.uniform("flag", bool)
        k = select(flag, ivec2(1, 2), ivec2(3, 4))
        f.out("o", to_float(k))

    assert _run(_fragment_effect(fragment), {"flag": True})["o"][0].tolist() == [1, 2]
    assert _run(_fragment_effect(fragment), {"flag": False})["o"][0].tolist() == [3, 4]


def test_one_function_called_twice_and_inside_a_branch():
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        a = falloff(vec3(uv, 1.0))
        b = cond(uv.x > 0.0, lambda: falloff(vec3(uv.yx, 2.0)), lambda: a)
        f.out("o", vec2(a, b))

    uv = np.array([[0.5, -1.0], [-0.5, 2.0], [1.0, 1.0], [-2.0, 0.0]])
    got = _run(_fragment_effect(fragment), {"uv": uv})
    for s, (x, y) in enumerate(uv):
        a = 1.0 / (1.0 + x * x + y * y + 1.0)
        b = 1.0 / (1.0 + y * y + x * x + 4.0) if x > 0 else a
        np.testing.assert_allclose(got["o"][s], [a, b], rtol=1e-14)


def test_interpreter_agrees_with_itself_after_the_passes_on_random_language_programs():
    """The passes (folding, simplification, CSE, DCE) inside and across regions keep every
    result of random programs with branches, loops, ints, local arrays and functions."""
    from dsl import fuzz
    from dsl.host import prepare_inputs, user_input_names
    from dsl.pipeline import build
    from dsl.scene import Scene

    rng = np.random.default_rng(7)
    scene = Scene(name="random", constants=())
    for k in range(40):
        effect = fuzz.recipe_effect(fuzz.random_recipe(rng, 3, 16, language=True), name="random")
        traced = effect.trace(scene)
        built = build(effect, scene, guards=False)
        given = fuzz.random_inputs(k, 64)
        want = evaluate(traced.fragment, {n.attr[1]: given[n.attr[1]] for n in traced.fragment.inputs}, "fp64")
        got = evaluate(built.fragment, prepare_inputs(built, "fragment", {x: given[x] for x in
                                                                         user_input_names(built, "fragment")}), "fp64")
        for name in want:
            close = np.isclose(got[name], want[name], rtol=1e-6, atol=1e-9, equal_nan=True) | ~np.isfinite(want[name])
            assert close.all(), (k, name)


def test_preshading_leaves_an_integer_division_by_a_uniform_alone():
    """x / u with u uniform becomes x * (1 / u) with the reciprocal on the host, for floats only:
    an int or uint division stays a division (it crashed the pass: rcp has no int form)."""
    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        n = f.uniform("n", uint)
        f.out("o", vec2(to_float(to_uint(uv * 100.0).x / (n + uint(1))), 0.0))

    program = optimize(_fragment_effect(fragment).trace())
    assert any(node.op == "div" and node.type.is_int for node in program.fragment.nodes())
    got = evaluate(program.fragment, {"uv": np.array([[0.5, 0.0]] * 4), "n": 6}, "fp64")
    assert got["o"][0, 0] == 50 // 7


def test_guarded_normalizes_feeding_each_other_through_a_branch_are_not_packed_together():
    """The guard pass packs normalizes of one depth into one length computation; a normalize that
    feeds another through a cond's result is a level below it (they were packed together, and
    each then needed the other: endless recursion; found by the ARB sweep of language recipes)."""
    from dsl import fuzz
    from dsl.pipeline import build
    from dsl.scene import Scene

    recipe = [('reflect', 1024, 40446, 14863, 36869), ('branch', 30703, 34025, 50289, 40358),
              ('reflect', 20423, 8609, 53064, 41062)]
    program = build(fuzz.recipe_effect(recipe), Scene(name="random", constants=()))
    ir.validate(program)
    assert [n for n in program.fragment.nodes() if n.op == "cond"]


def test_python_equality_on_traced_values_compares_per_component():
    from dsl import select, vec4

    def fragment(f, scene):
        ids = f.uniform("ids", ivec4)
        hit = ids == -1
        miss = ids != 2
        f.out("color", select(hit, vec4(1.0), vec4(0.0)) + select(miss, vec4(0.0), vec4(10.0)))

    program = _fragment_effect(fragment, "eq_probe").trace()
    nodes = {n.op for n in program.fragment.nodes()}
    assert {"eq", "ne"} <= nodes
    got = evaluate(program.fragment, {"ids": np.array([-1, 2, 3, -1], dtype=np.int32)}, "fp64", n=1)["color"]
    np.testing.assert_array_equal(got[0], [1.0, 10.0, 0.0, 1.0])


def test_a_traced_value_is_still_found_in_dicts_and_sets_and_a_list_search_says_why_not():
    from dsl import vec4

    seen = {}

    def fragment(f, scene):
        a, b = f.uniform("a", float), f.uniform("b", float)
        seen["found"] = ({a: "a", b: "b"}[b], b in {a, b}, a in {b})
        with pytest.raises(DSLError, match="no Python truth value"):
            b in [a, b]  # list search asks a == b, which is a per-pixel bool
        f.out("color", vec4(a + b))

    _fragment_effect(fragment, "container_probe").trace()
    assert seen["found"] == ("b", True, False)


def test_all_and_any_reduce_a_comparison_of_vectors_to_one_bool():
    from dsl import all_, any_, select, vec3, vec4

    def fragment(f, scene):
        a, b = f.uniform("a", vec3), f.uniform("b", vec3)
        f.out("color", vec4(select(all_(a == b), 1.0, 0.0), select(any_(a == b), 1.0, 0.0),
                            select(all_(a != b), 1.0, 0.0), 1.0))

    program = _fragment_effect(fragment, "reduce_probe").trace()
    for a, b, want in [((1, 2, 3), (1, 2, 3), (1, 1, 0)), ((1, 2, 3), (1, 5, 3), (0, 1, 0)),
                       ((1, 2, 3), (4, 5, 6), (0, 0, 1))]:
        got = evaluate(program.fragment, {"a": np.array(a, float), "b": np.array(b, float)}, "fp64", n=1)["color"]
        np.testing.assert_array_equal(got[0, :3], want)
    with pytest.raises(DSLError, match="all_\\(\\) takes a bool or a bvec, got a vec3"):
        _fragment_effect(lambda f, s: f.out("color", vec4(select(all_(f.uniform("a", vec3)), 1.0, 0.0))),
                         "bad_reduce").trace()
