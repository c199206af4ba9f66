"""`check` on comparisons near their thresholds (shadeonce/thresholds.py): a correct shader whose
comparison sits exactly on its threshold passes, its flipped samples counted apart; a comparison
emitted wrong (the other way round, or against another constant) is still reported."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from backends import get_backend
from dsl import Effect, Scene, dot, mat4, normalize, select, vec3, vec4
from dsl.pipeline import build
from shadeonce.check import K, PER_OP, UNIT_ROUNDOFF, Reference, compare, stage_ops
from shadeonce.thresholds import near_threshold

SAMPLES = 1500
SCENE = Scene(constants=())
RED, GREEN = (1.0, 0.0, 0.0, 1.0), (0.0, 1.0, 0.0, 1.0)


def _vertex(v, scene):
    position = v.attribute("position", vec3)
    v.position(v.uniform("view_proj", mat4) * vec4(position, 1.0))
    v.out("direction", v.attribute("normal", vec3))
    v.out("t", position.x)


def _unit_length(f, scene):
    """dot(d, d) < 1 for a normalized d: every sample sits on the threshold, within rounding."""
    d = normalize(f.varying("direction", vec3))
    f.out("color", select(dot(d, d) < 1.0, vec4(*RED), vec4(*GREEN)))


def _half(f, scene):
    """t > 0.5, t in [0, 1]: the samples near 0.5 are few and the rest far from it."""
    t = f.varying("t", float, range=(0.0, 1.0))
    f.out("color", select(t > 0.5, vec4(*RED), vec4(*GREEN)))


def _effect(name, fragment):
    def vertex(v, scene):
        _vertex(v, scene)

    return Effect(name, vertex, fragment)


def _check(effect, emitted):
    program = build(effect, SCENE)
    return compare(program, emitted, SAMPLES, seed=3, reference=Reference.of(effect, SCENE))


@pytest.mark.parametrize("target", ["glsl", "arb"])
def test_a_comparison_on_its_threshold_passes_with_its_flips_set_apart(target):
    effect = _effect("unit_length", _unit_length)
    program = build(effect, SCENE)
    report = _check(effect, {target: get_backend(target).emit(program)})
    assert report.ok, report.failures()
    driver = report.targets[target]["driver"]
    # llvmpipe's fp32 lands on the other side of 1.0 than fp64 on some samples that the fp32
    # interpreter gets right: without the thresholds those would have failed
    assert driver.near_threshold > 0 and driver.failed == 0, driver.as_dict()
    assert driver.as_dict()["near_threshold_samples"] == driver.near_threshold


def test_near_is_where_the_operands_are_within_rounding():
    effect = _effect("half", _half)
    program = build(effect, SCENE)
    t = np.array([0.1, 0.5, 0.5 + 2e-8, 0.5 + 1e-3, 0.9])
    inputs = {"t": t[:, None]}
    near = near_threshold(program.fragment, inputs, len(t), stage_ops(program), K, PER_OP, UNIT_ROUNDOFF)
    assert near.tolist() == [False, True, True, False, False]


def _planted(emitted, old: str, new: str):
    code = emitted.stages["fragment"]
    assert old in code.text, code.text
    text = code.text.replace(old, new, 1)
    return dataclasses.replace(emitted, stages={**emitted.stages, "fragment": dataclasses.replace(code, text=text)})


@pytest.mark.parametrize("old, new", [("t > 0.5", "t < 0.5"), ("t > 0.5", "t > 0.6")])
def test_a_wrong_comparison_is_still_reported(old, new):
    effect = _effect("half", _half)
    program = build(effect, SCENE)
    emitted = get_backend("glsl").emit(program, spirv_counts=False)
    clean = _check(effect, {"glsl": emitted})
    assert clean.ok, clean.failures()
    report = _check(effect, {"glsl": _planted(emitted, old, new)})
    assert not report.ok
    for kind in ("text", "driver"):
        column = report.targets["glsl"][kind]
        # the wrong constant moves the threshold by 0.1: a tenth of the samples, none of them near 0.5
        assert column.failed >= SAMPLES // 20, (kind, column.as_dict())
        assert column.near_threshold <= 3, (kind, column.as_dict())
