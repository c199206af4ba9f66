"""`shadeonce check`'s tolerance against planted differences just above it.

check.py documents its bound: per sample, OPS * 4u * (1 + |ref|) + K * |fp32 interpreter - fp64|
with u = 2^-24 and K = 8. A bound made looser (by a constant typed wrong, a unit mixed up) would
still pass every correct shader, so only a planted difference shows it: a constant added in the
emitted text, a few times the documented bound on the samples where it lands, must be reported
on every one of those samples, and the unplanted text on none.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from backends import get_backend
from backends.readback import evaluate_stage_text
from dsl import DEFAULT_SCENE
from dsl.host import prepare_inputs
from dsl.interp import evaluate
from dsl.pipeline import build
from shadeonce.check import compare, stage_ops, tolerance
from shadeonce.samples import fragment_batches

U = 2.0 ** -24
SAMPLES = 2000
PLANT = 0.00005  # added to the ambient term: albedo * 5e-5 on the colour, a few times the bound


def documented_bound(ref: np.ndarray, fp32: np.ndarray, ops: int) -> np.ndarray:
    """The module docstring's formula, written out here."""
    return ops * 4 * U * (1 + np.abs(ref).max(axis=1, keepdims=True)) + 8 * np.abs(fp32 - ref)


@pytest.fixture(scope="module")
def program(flagship):
    return build(flagship, DEFAULT_SCENE)


@pytest.fixture(scope="module")
def batches(program):
    out = []
    for batch in fragment_batches(program, SAMPLES, seed=0):
        inputs = prepare_inputs(program, "fragment", batch.given)
        ref = evaluate(program.fragment, inputs, "fp64", n=batch.n)["color"]
        fp32 = evaluate(program.fragment, inputs, "fp32", n=batch.n)["color"].astype(np.float64)
        out.append((batch, inputs, ref, fp32))
    return out


def test_tolerance_is_no_looser_than_documented(program, batches):
    ops = stage_ops(program)
    for _batch, _inputs, ref, fp32 in batches:
        tol = tolerance(ref, fp32, ops)
        bound = documented_bound(ref, fp32, ops)
        assert (tol <= 1.5 * bound).all(), f"tolerance up to {float((tol / bound).max()):.3g} times the documented bound"
        assert (tol >= bound / 1.5).all(), "tolerance tighter than documented: correct drivers would fail"


def _planted(emitted):
    code = emitted.stages["fragment"]
    old = "ambient + "
    assert old in code.text
    text = code.text.replace(old, f"ambient + {PLANT:.5f} + ", 1)
    return dataclasses.replace(emitted, stages={**emitted.stages, "fragment": dataclasses.replace(code, text=text)})


@pytest.mark.parametrize("target", ["glsl", "wgsl"])
def test_a_difference_just_above_the_tolerance_is_reported(program, batches, target):
    emitted = get_backend(target).emit(program, spirv_counts=False)
    planted = _planted(emitted)
    ops = stage_ops(program)
    must_fail = 0
    for batch, inputs, ref, fp32 in batches:
        clean = evaluate_stage_text(target, emitted, "fragment", inputs)["color"].astype(np.float64)
        dirty = evaluate_stage_text(target, planted, "fragment", inputs)["color"].astype(np.float64)
        shift = np.abs(dirty - clean)
        bound = documented_bound(ref, fp32, ops)
        # a sample the plant moves by 2x the bound or more, beyond what the clean text already differs
        must_fail += int(((shift - np.abs(clean - ref)) > 2 * bound).any(axis=1).sum())
    assert must_fail > SAMPLES // 10, f"the plant moved only {must_fail} samples past twice the bound"
    clean_report = compare(program, {target: emitted}, SAMPLES, 0, columns=("text",))
    assert clean_report.ok and clean_report.targets[target]["text"].failed == 0
    report = compare(program, {target: planted}, SAMPLES, 0, columns=("text",))
    column = report.targets[target]["text"]
    assert not report.ok and column.failed >= must_fail, (column.failed, must_fail)


def test_a_nan_where_the_reference_is_finite_is_reported(program):
    """NaN compares false with everything: a comparison that forgot it would pass any NaN."""
    emitted = get_backend("glsl").emit(program, spirv_counts=False)
    code = emitted.stages["fragment"]
    text = code.text.replace("ambient + ", "ambient + inversesqrt(-ambient) + ", 1)
    assert text != code.text
    broken = dataclasses.replace(emitted, stages={**emitted.stages, "fragment": dataclasses.replace(code, text=text)})
    report = compare(program, {"glsl": broken}, 200, 0, columns=("text",))
    column = report.targets["glsl"]["text"]
    assert not report.ok and column.failed == report.samples, (column.failed, report.samples)
