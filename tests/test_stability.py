"""Stability analysis and guards: planted instabilities are found at the line that made them,
the guard pass protects exactly the ops the domain puts at risk, and the flagship stays free of
NaN and Inf on the extreme cases and the search."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from dsl import Effect, FragmentStage, Scene, cos, dot, max_, normalize, rsqrt, vec3, vec4
from dsl.interp import evaluate
from dsl.passes.guards import FLOOR, SAFE
from dsl.scene import load_scene
from shadeonce import stability as st

HERE = Path(__file__).read_text().splitlines()
ROOT = Path(__file__).resolve().parent.parent


def line_of(marker: str) -> str:
    """test_stability.py:LINE of the line carrying `marker`: where the planted op is made."""
    (number,) = [i + 1 for i, text in enumerate(HERE) if text.rstrip().endswith(f"# {marker}")]
    return f"test_stability.py:{number}"


def vertex_passing(*varyings):
    def vertex(v, scene):
        p = v.attribute("position", vec3)
        v.position(vec4(p, 1.0))
        for name, size in varyings:
            v.out(name, p if size == 3 else p.x)
    return vertex


def planted_normalize(f, scene):
    d = f.varying("d", vec3)
    n = normalize(d)  # PLANT-normalize
    f.out("color", vec4(n, 1.0))


def planted_one_minus_cos(f, scene):
    x = f.varying("x", float)
    bump = 1.0 - cos(x)  # PLANT-cos
    f.out("color", vec4(bump / (x * x), 0.0, 0.0, 1.0))


def planted_division(f, scene):
    a = f.varying("a", vec3)
    b = f.varying("b", vec3)
    ratio = 1.0 / dot(a, b)  # PLANT-div
    f.out("color", vec4(ratio * 1e-3, 0.0, 0.0, 1.0))


def planted_safe(f, scene):
    d = f.varying("d", vec3)
    n = normalize(vec3(d.x, d.y, 1.0))  # never zero: z is 1
    f.out("color", vec4(n, 1.0))


SCENE = Scene(name="planted", constants=())


def program(fragment, varyings, guards: bool):
    effect = Effect("planted", vertex_passing(*varyings), fragment)
    return st.build_with_guards(effect, SCENE, None if guards else (lambda found: []))


def case(**inputs):
    return st.Case("planted", {k: np.asarray(v, dtype=np.float64) for k, v in inputs.items()})


def test_normalize_of_a_vector_that_can_be_zero_is_found_and_guarded():
    zero = case(d=np.array([[0.0, 0.0, 0.0], [1e-30, 0.0, 0.0], [1.0, 2.0, 2.0], [0.0, 0.0, 0.0]]))
    unguarded = program(planted_normalize, [("d", 3)], guards=False)
    for precision in ("fp16", "fp32"):
        result = st.evaluate(unguarded, zero, precision)
        assert result.nan > 0
        assert result.worst_op.startswith("normalize at ") and line_of("PLANT-normalize") in result.worst_op
        assert "first NaN" in result.worst_op or "first Inf" in result.worst_op
    guarded = program(planted_normalize, [("d", 3)], guards=True)
    (guard,) = [g for g in st.guard_list(Effect("planted", vertex_passing(("d", 3)), planted_normalize), SCENE)]
    assert guard.op == "normalize" and guard.where.endswith(line_of("PLANT-normalize"))
    for precision in ("fp16", "fp32"):
        result = st.evaluate(guarded, zero, precision)
        assert (result.nan, result.inf) == (0, 0)
    colour = st.run_case(guarded, zero.inputs, "fp32")
    assert colour[2] == 4


def test_one_minus_cos_near_zero_loses_everything_in_fp16_at_the_sub():
    # x * x stays a normal fp16 number (x >= 2^-7), so the division's guard leaves it alone and the
    # whole loss is the sub's
    x = np.array([0.01, 0.0125, 0.015, 0.02])
    result = st.evaluate(program(planted_one_minus_cos, [("x", 1)], guards=True), case(x=x), "fp16")
    assert result.max_abs_err > 0.1  # (1 - cos x) / x^2 is 0.5; fp16's cos(x) rounds to 1
    assert result.worst_op == f"sub at {result.worst_op.split(' at ')[1]}"
    assert result.worst_op.endswith(line_of("PLANT-cos"))
    assert result.amplification > 100
    fp32 = st.evaluate(program(planted_one_minus_cos, [("x", 1)], guards=True), case(x=x), "fp32")
    assert fp32.max_abs_err < result.max_abs_err


def test_division_by_a_dot_product_that_can_vanish_is_found_and_guarded():
    a = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.5, 0.5, 0.5], [1.0, 0.0, 0.0]])
    b = np.array([[0.0, 1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 1.0], [1e-4, 0.0, 0.0]])
    inputs = case(a=a, b=b)
    unguarded = st.evaluate(program(planted_division, [("a", 3), ("b", 3)], guards=False), inputs, "fp16")
    assert unguarded.inf > 0
    assert unguarded.worst_op.startswith("div at ") and unguarded.worst_op.endswith(
        f"{line_of('PLANT-div')}: first Inf (fp64 too)")
    effect = Effect("planted", vertex_passing(("a", 3), ("b", 3)), planted_division)
    (guard,) = st.guard_list(effect, SCENE)
    assert guard.op == "div" and guard.where.endswith(line_of("PLANT-div"))
    for precision in ("fp16", "fp32"):
        result = st.evaluate(program(planted_division, [("a", 3), ("b", 3)], guards=True), inputs, precision)
        assert (result.nan, result.inf) == (0, 0)


def test_guards_only_where_the_domain_puts_an_op_at_risk():
    effect = Effect("planted", vertex_passing(("d", 3)), planted_safe)
    assert st.guard_list(effect, SCENE) == []
    guarded = program(planted_safe, [("d", 3)], guards=True)
    assert not any(n.op == "max" for n in guarded.fragment.nodes())
    flagship = st.guard_list(_flagship(), load_scene(str(ROOT / "examples/scenes/default.toml")))
    # the vertex normalizes act on a unit normal and tangent through invertible matrices: no guard
    assert [g.stage for g in flagship] == ["fragment", "fragment"]
    assert [len(g.nodes) for g in flagship] == [2, 1]  # view and light share one max
    assert all(g.op == "normalize" for g in flagship)


def test_guard_floor_is_each_precisions_smallest_normal():
    """FLOOR is fp32's smallest normal; the interpreter reads it as fp16's in half precision, so a
    guarded zero stays finite there too, and a normal operand passes the max unchanged."""
    assert FLOOR == np.finfo(np.float32).tiny and SAFE == np.finfo(np.float16).tiny

    def clamp_and_invert(f):
        d = f.varying("d", float)
        return vec4(max_(d, FLOOR), rsqrt(max_(d, FLOOR)), 0.0, 0.0)

    stage = FragmentStage()
    stage.out("color", clamp_and_invert(stage))
    fragment = stage.stage()
    d = np.array([0.0, 1e-30, 1e-6, 2.0 ** -14, 0.5])
    for precision, tiny in (("fp16", np.finfo(np.float16).tiny), ("fp32", np.finfo(np.float32).tiny)):
        got = evaluate(fragment, {"d": d}, precision)["color"]
        dtype = got.dtype.type
        expected = np.maximum(d.astype(dtype), dtype(tiny))
        np.testing.assert_array_equal(got[:, 0], expected)
        assert np.isfinite(got).all(), precision
        assert np.float64(got[0, 1]) == pytest.approx(1 / np.sqrt(np.float64(tiny)), rel=1e-3)


def _flagship():
    import runpy

    return runpy.run_path(str(ROOT / "examples" / "view_dependent_bump.py"))["effect"]


@pytest.fixture(scope="module")
def default_report():
    return st.stability_report(_flagship(), load_scene(str(ROOT / "examples/scenes/default.toml")), seed=0,
                               search_restarts=3, costs=False)


def test_flagship_default_has_no_nan_or_inf_in_its_domain(default_report):
    rows = [r for r in default_report["cases"] if r["in_domain"]]
    assert len(rows) > 60
    assert [r for r in rows if r["nan"] or r["inf"]] == []
    for found in default_report["search"]:
        assert not found["nan_or_inf"], found
    # without guards the same cases do give NaN: the guards are what removes them
    before = default_report["summary"]["unguarded_cases"]
    assert before["fp32"]["in_domain_nan"] > 0 and before["fp16"]["in_domain_nan"] > 0
    assert any(found["nan_or_inf"] for found in default_report["unguarded_search"])


def test_flagship_fp32_error_within_target_and_fp16_explained(default_report):
    fp32 = [r for r in default_report["cases"] if r["in_domain"] and r["precision"] == "fp32"]
    # samples whose fp64 colour no fp32 arithmetic can pin down (the normalize of rounding noise) aside
    assert max(r["conditioned_err"] for r in fp32) <= st.FP32_TARGET
    noisy = [r for r in fp32 if r["max_abs_err"] > st.FP32_TARGET]
    assert all(r["ill_conditioned"] and "ill-conditioned" in r["explanation"] for r in noisy), noisy
    for r in default_report["cases"]:
        if r["precision"] == "fp16" and (r["max_abs_err"] or 0) > st.FP16_EXPLAIN:
            assert r["explanation"], r
    assert default_report["search"][1]["max_abs_err"] <= st.FP32_TARGET


def test_threshold_near_90_is_guarded_on_the_host():
    scene = Scene(name="threshold_uniform", constants=())
    guards = st.guard_list(_flagship(), scene)
    assert [g.op for g in guards].count("div") == 1
    program = st.build_with_guards(_flagship(), scene)
    derived = dict(program.derived)
    assert any(n.op == "max" for expression in derived.values() for n in _nodes(expression))
    cases = [c for c in st.fixed_cases(program) if c.name.startswith("threshold")]
    assert len(cases) == 6
    for c in cases:
        for precision in ("fp16", "fp32"):
            result = st.evaluate(program, c, precision)
            if not result.in_domain:
                # at 90 degrees 1 / cos(threshold) is 1.6e16: finite in fp32, beyond what fp16 holds;
                # the guard (FLT_MIN) leaves it alone because fp32 and fp64 compute it correctly
                assert (c.name, precision) == ("threshold 90 deg", "fp16")
                assert "derived uniform so_pre" in c.out_of_domain["fp16"] and "fp32" not in c.out_of_domain
                continue
            assert (result.nan, result.inf) == (0, 0), (c.name, precision)


def _nodes(node):
    from dsl.ir import topological

    return topological([node])


def test_report_is_deterministic_and_json_has_the_issue_keys():
    effect = Effect("planted", vertex_passing(("d", 3)), planted_normalize)
    one = st.stability_report(effect, SCENE, seed=3, search_restarts=2, costs=False)
    two = st.stability_report(effect, SCENE, seed=3, search_restarts=2, costs=False)
    text = json.dumps(one, allow_nan=False, sort_keys=True)
    assert text == json.dumps(two, allow_nan=False, sort_keys=True)
    row = one["cases"][0]
    assert {"name", "precision", "nan", "inf", "max_abs_err", "max_rel_err", "worst_op"} <= set(row)
    assert row["precision"] in ("fp16", "fp32")
    assert {"op", "where", "cost"} <= set(one["guards"][0])


def test_cli_stability_json(capsys):
    from shadeonce import cli

    if "stability" not in cli.COMMANDS:
        pytest.fail("shadeonce/cli.py has no row for the stability command")
    code = cli.main(["stability", str(ROOT / "examples" / "view_dependent_bump.py"), "--json"])
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert report["scene"] == "default"
    assert len(report["guards"]) == 2
    for guard in report["guards"]:
        assert set(guard["cost"]) >= {"glsl", "hlsl", "wgsl"} - set(report["unavailable"])
        assert all(isinstance(c, int) and c >= 0 for c in guard["cost"].values())
    assert math.isfinite(report["summary"]["cases"]["fp32"]["in_domain_max_abs_err"])


def test_drivers_at_the_extremes_give_no_nan_where_the_interpreter_gives_none(flagship):
    """Issue 6 item 4: the in-domain fixed cases on every target's real driver."""
    from backends import TARGETS
    from shadeonce.stability import build_with_guards, fixed_cases, run_cases_on_drivers

    program = build_with_guards(flagship, flagship.default_scene)
    cases = [c for c in fixed_cases(program, 0) if "fp32" not in c.out_of_domain][:10]
    rows = run_cases_on_drivers(program, cases, TARGETS)
    assert {r["target"] for r in rows} == set(TARGETS) and len(rows) == len(cases) * len(TARGETS)
    for r in rows:
        assert r["driver_nan"] == 0 and r["driver_inf"] == 0 and r["disagree_nonfinite"] == 0, r
        assert r["max_abs_diff"] is not None and r["max_abs_diff"] < 1e-4, r
