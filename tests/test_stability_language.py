"""`shadeonce stability` on effects of the grown language (tests/language_effects.py): inputs
of every type sampled and rounded as they should be (ints, bools and the shape of arrays and
structs kept), the discard mask left out of colour errors, and errors grown inside a loop or a
branch attributed to the loop or branch that returns them (a body's values live in its region,
with no one value per sample), never a crash."""
from __future__ import annotations

import json

import numpy as np
import pytest

from dsl import DEFAULT_SCENE, Effect, fori_loop, vec2, vec4, while_loop
from dsl.interp import evaluate
from shadeonce import stability

from language_effects import EFFECTS, quad_vertex


@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_every_construct_gets_a_report_with_no_in_domain_nan(name):
    report = stability.stability_report(EFFECTS[name], DEFAULT_SCENE, search_restarts=1, costs=False)
    json.dumps(report, allow_nan=False)  # the command prints it as strict JSON
    for key in ("cases", "unguarded_cases"):
        for precision in stability.LOW_PRECISIONS:
            assert report["summary"][key][precision]["in_domain_nan"] == 0
    fp32 = [r for r in report["cases"] if r["precision"] == "fp32" and r["in_domain"]]
    assert fp32 and max(r["conditioned_err"] for r in fp32) < stability.FP32_TARGET
    assert not stability.violations(report, {"fp32": stability.FP32_TARGET, "fp16": stability.FP16_MAX_ERR})


def _squaring(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    # squaring eight times: the relative rounding error of the start doubles each time
    grown = fori_loop(0, 8, lambda i, x: x * x, 1.0 + uv.x * 0.01)
    f.out("FragColor", vec4(grown, 0.0, 0.0, 1.0))


SQUARING = Effect("squaring", quad_vertex, _squaring)
SQUARING_LINE = _squaring.__code__.co_firstlineno + 3


def test_an_error_grown_in_a_loop_body_is_attributed_to_the_loop():
    program = stability.build_with_guards(SQUARING, DEFAULT_SCENE)
    case = stability.fixed_cases(program)[0]
    with stability.in_trace_of(program):
        result = stability.evaluate(program, case, "fp16")
    assert result.worst_op.startswith("counted loop result 0 at ")
    assert result.worst_op.endswith(f"test_stability_language.py:{SQUARING_LINE}")
    assert result.amplification > 8  # 2^8 in exact arithmetic, against the start's own rounding


def _counting(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    f.out("FragColor", vec4(fori_loop(0, 64, lambda i, x: x + 1.0, uv.x * 0.01), 0.0, 0.0, 1.0))


def test_the_rounding_moves_reach_into_loop_bodies():
    # the body's one op moved by 1 + u (or 1 - u) on each of 64 iterations moves the count of
    # about 64 by u * (1 + 2 + ... + 64), 32u relatively; moving only the start and the result, by u
    program = stability.build_with_guards(Effect("counting", quad_vertex, _counting), DEFAULT_SCENE)
    u = 1e-3
    moved = stability._every_rounding_moved(program.fragment, np.random.default_rng(0), u)
    uv = np.c_[np.linspace(-1, 1, 16), np.zeros(16)]
    before = evaluate(program.fragment, {"uv": uv}, "fp64")["FragColor"][:, 0]
    after = evaluate(moved, {"uv": uv}, "fp64")["FragColor"][:, 0]
    assert np.all(np.abs(after / before - 1.0) > 10 * u)



def _stepping(f, scene):
    """Steps of 0.1 up to uv.x: where uv.x is (nearly) a multiple of 0.1 the loop's test lies on
    its threshold, and fp16/fp32 stop one step before or after fp64 does."""
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    depth, _ = while_loop(lambda d, n: d < uv.x, lambda d, n: (d + 0.1, n + 1.0), (0.0, 0.0))
    f.out("FragColor", vec4(depth, 0.0, 0.0, 1.0))


def _drifting(size: float, offset: float):
    """The same march with a step that a cancellation rounds, (size + offset) - offset: by more
    than the bound on every step in the precision it is made for."""
    def fragment(f, scene):
        uv = f.varying("uv", vec2, range=(-1.0, 1.0))
        step = (uv.y * size + offset) - offset
        depth, _ = while_loop(lambda d, n: d < uv.x, lambda d, n: (d + step, n + 1.0), (0.0, 0.0))
        f.out("FragColor", vec4(depth, 0.0, 0.0, 1.0))
    return Effect("drifting", quad_vertex, fragment)


DRIFTS = {"fp32": (0.1, 1e4), "fp16": (0.3, 1000.0)}  # 1e4 + 0.1 rounds by 4e-4 in fp32; 1000.3 to 1000.5 in fp16


ON_THE_STEPS = np.c_[np.repeat(np.arange(1, 10) / 10, 8) + np.tile(np.arange(8) * 1e-9, 9), np.ones(72)]


@pytest.mark.parametrize("precision", stability.LOW_PRECISIONS)
def test_a_loop_test_on_its_threshold_is_set_apart(precision):
    program = stability.build_with_guards(Effect("stepping", quad_vertex, _stepping), DEFAULT_SCENE)
    n = len(ON_THE_STEPS)
    inputs = {"uv": ON_THE_STEPS}
    low, ref, _ = stability.run_case(program, inputs, precision)
    errors = stability.output_errors(program.fragment, low, ref, n, precision)[4]
    limit = 1e-2 if precision == "fp16" else stability.FP32_TARGET  # below the jump of 0.1
    jumped = errors > limit  # a step more or less than fp64 took: the depth jumps by 0.1
    assert jumped.any() and (errors[jumped] > 0.099).all()
    # the loop's test has a value on each iteration (dsl.interp's visit): every jump is its doing.
    # (evaluate also sets apart most of them as ill-conditioned: moving each step by two units of
    # roundoff crosses uv.x as well)
    apart = stability.threshold_jumps(program, inputs, precision, n, errors, limit)
    assert apart.tolist() == jumped.tolist()


@pytest.mark.parametrize("precision", stability.LOW_PRECISIONS)
def test_a_drift_in_the_loop_beside_its_test_is_not_set_apart(precision):
    program = stability.build_with_guards(_drifting(*DRIFTS[precision]), DEFAULT_SCENE)
    n = len(ON_THE_STEPS)
    inputs = {"uv": ON_THE_STEPS}
    low, ref, _ = stability.run_case(program, inputs, precision)
    errors = stability.output_errors(program.fragment, low, ref, n, precision)[4]
    limit = stability.MAX_ERR[precision]
    assert (errors > limit).any()
    # the test flips too (the drifted depth crosses uv.x elsewhere), but decided as fp64 decides
    # it, the depth still errs by the drift: none of it is the threshold's
    assert not stability.threshold_jumps(program, inputs, precision, n, errors, limit).any()
