"""`shadeonce stability` near thresholds: a sample whose comparison lies within the rounding of
the precision under test of its threshold, and whose colour jumps there, is counted apart
("near_threshold") and is no violation; an instability planted beside the comparison (a
cancellation, an fp16 overflow) is still reported, and never set apart."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dsl import Effect, Scene, dot, mat4, normalize, select, vec3, vec4
from shadeonce import stability as st
from shadeonce.check import K, PER_OP, stage_ops
from shadeonce.thresholds import near_threshold

HERE = Path(__file__).read_text().splitlines()
SCENE = Scene(constants=())
SAMPLES = 64


def line_of(marker: str) -> str:
    (number,) = [i + 1 for i, text in enumerate(HERE) if text.rstrip().endswith(f"# {marker}")]
    return f"test_stability_thresholds.py:{number}"


def _vertex(v, scene):
    position = v.attribute("position", vec3)
    v.position(v.uniform("view_proj", mat4) * vec4(position, 1.0))
    v.out("direction", v.attribute("normal", vec3))
    v.out("x", position.x)


def _on_the_threshold(f):
    """dot(d, d) < 1 for a normalized d: every sample sits on the threshold, within rounding, so
    fp16 and fp32 take either side and the colour jumps by 1."""
    d = normalize(f.varying("direction", vec3))
    return select(dot(d, d) < 1.0, 1.0, 0.0)


def _unit_length(f, scene):
    f.out("color", vec4(_on_the_threshold(f), 0.0, 0.0, 1.0))


def _cancelling(f, scene):
    x = f.varying("x", float, range=(0.5, 1.0))
    lost = (x + 1e4) - 1e4  # PLANT-cancel
    f.out("color", vec4(_on_the_threshold(f), lost, 0.0, 1.0))


def _overflowing(f, scene):
    x = f.varying("x", float, range=(0.5, 1.0))
    big = x * 300.0 * (x * 300.0) * 1e-5  # PLANT-overflow: the square passes fp16's 65504 for x > 0.85
    f.out("color", vec4(_on_the_threshold(f), big, 0.0, 1.0))


def _half(f, scene):
    t = f.varying("x", float, range=(0.0, 1.0))
    f.out("color", vec4(select(t > 0.5, 1.0, 0.0), 0.0, 0.0, 1.0))


def _program(fragment):
    return st.build_with_guards(Effect(fragment.__name__.strip("_"), _vertex, fragment), SCENE)


def _cases(seeds=(0, 1, 2), **extra):
    found = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        inputs = {"direction": rng.normal(size=(SAMPLES, 3)) * np.exp(rng.uniform(-3, 3, (SAMPLES, 1)))}
        inputs.update({k: v(rng) for k, v in extra.items()})
        found.append(st.Case(f"seed {seed}", inputs))
    return found


@pytest.mark.parametrize("precision", st.LOW_PRECISIONS)
def test_a_colour_that_jumps_at_a_threshold_is_set_apart_not_a_violation(precision):
    program = _program(_unit_length)
    rows = [st.evaluate(program, case, precision) for case in _cases()]
    assert all(r.max_abs_err == 1.0 for r in rows)  # the colour did jump, from red to black
    # the guarded normalize's rounding flips some samples that moving every op by two units of
    # roundoff (ill_conditioned) does not: without the allowance those were violations
    assert sum(r.near_threshold for r in rows) > 0
    assert all(r.conditioned_err <= st.MAX_ERR[precision] for r in rows), [r.as_dict() for r in rows]
    assert all(r.near_threshold + r.ill_conditioned <= SAMPLES for r in rows)
    report = {"cases": [dict(r.as_dict(), in_domain=True) for r in rows], "search": []}
    assert st.violations(report, st.MAX_ERR) == []
    # at a bound above the jump nothing is beyond it, so nothing is set apart
    assert all(st.evaluate(program, case, precision, limit=1.5).near_threshold == 0 for case in _cases())


def test_only_samples_near_the_threshold_are_set_apart():
    program = _program(_half)
    t = np.array([0.1, 0.5, 0.5 + 1e-9, 0.5 + 1e-2, 0.9])
    inputs = {"x": t[:, None]}
    n = len(t)
    # every sample said to err by 1: only those within the precision's rounding of 0.5 may owe it to the step
    for precision in st.LOW_PRECISIONS:
        apart = st.threshold_jumps(program, inputs, precision, n, np.ones(n), st.MAX_ERR[precision])
        assert apart.tolist() == [False, True, True, False, False], precision
    assert not st.threshold_jumps(program, inputs, "fp32", n, np.zeros(n), st.FP32_TARGET).any()


@pytest.mark.parametrize("precision", st.LOW_PRECISIONS)
def test_a_cancellation_beside_the_comparison_is_not_set_apart(precision):
    program = _program(_cancelling)
    # x a quarter of fp32's spacing near 1e4 (2^-10) off its grid: 1e4 + x loses 2^-12 in fp32, and
    # all of x in fp16 (spacing 8), both beyond the bounds
    for case in _cases(x=lambda rng: ((512 + rng.integers(0, 512, SAMPLES)) / 1024 + 2.0 ** -12)[:, None]):
        low, ref, n = st.run_case(program, case.inputs, precision)
        errors = st.output_errors(program.fragment, low, ref, n, precision)[4]
        limit = st.MAX_ERR[precision]
        prepared = st.prepare_inputs(program, "fragment", st._rounded(case.inputs, precision))
        with np.errstate(invalid="ignore"):
            near = near_threshold(program.fragment, prepared, n, stage_ops(program), K, PER_OP,
                                  st.PRECISIONS[precision].unit_roundoff, precision)
        assert (near & (errors >= 1.0)).any()  # the comparison flipped, near its threshold ...
        # ... but decided as fp64 decides it, the colour still errs by the cancellation
        assert not st.threshold_jumps(program, case.inputs, precision, n, errors, limit).any()


def test_a_cancellation_beside_the_comparison_is_still_reported():
    effect = Effect("cancelling", _vertex, _cancelling)
    report = st.stability_report(effect, SCENE, search_restarts=1, costs=False)
    failed = st.violations(report, st.MAX_ERR)
    # the fixed cases call every sample ill-conditioned (moving 1e4 + x by two units of roundoff
    # moves the colour as much); the search reports the input it shows, here one whose comparison
    # flipped too (the error attributed to the select), which the cancellation keeps a violation
    (fp32,) = [r for r in report["search"] if r["precision"] == "fp32"]
    assert not fp32["input_near_threshold"] and fp32["max_abs_err"] > st.FP32_TARGET
    assert any(line.startswith("fp32 search: colour error ") for line in failed), failed
    json.dumps(report, allow_nan=False)


def test_an_fp16_overflow_beside_the_comparison_is_never_set_apart():
    program = _program(_overflowing)
    for case in _cases(x=lambda rng: rng.uniform(0.5, 1.0, (SAMPLES, 1))):
        result = st.evaluate(program, case, "fp16")
        assert result.inf > 0
        low, ref, n = st.run_case(program, case.inputs, "fp16")
        errors = st.output_errors(program.fragment, low, ref, n, "fp16")[4]
        apart = st.threshold_jumps(program, case.inputs, "fp16", n, errors, 0.1)
        assert not (apart & np.isinf(errors)).any()
        report = {"cases": [dict(result.as_dict(), in_domain=True)], "search": []}
        (line,) = st.violations(report, st.MAX_ERR)
        assert line.startswith("fp16 case") and " Inf" in line


def test_the_report_counts_and_says_what_it_set_apart():
    report = st.stability_report(Effect("unit_length", _vertex, _unit_length), SCENE, search_restarts=1,
                                 costs=False)
    json.dumps(report, allow_nan=False)
    counted = {p: report["summary"]["cases"][p]["in_domain_near_threshold"] for p in st.LOW_PRECISIONS}
    assert counted == {p: sum(r["near_threshold"] for r in report["cases"] if r["precision"] == p
                              and r["in_domain"]) for p in st.LOW_PRECISIONS}
    assert all(counted.values()), counted
    assert all("near_threshold" in r and "input_near_threshold" in r for r in report["search"])
    assert st.violations(report, st.MAX_ERR) == []
    text = st.table_text(report)
    header = next(line for line in text.splitlines() if line.strip().startswith("case "))
    assert header.split()[:9] == ["case", "prec", "nan", "inf", "max_abs", "max_rel", "domain", "near", "worst"]
    assert "set apart, not violations" in text
    row = next(r for r in report["cases"] if r["near_threshold"])
    assert f"  {row['name']} ({row['precision']}): {row['near_threshold']} samples" in text
