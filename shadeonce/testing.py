"""Helpers for users' own test suites: assert that every backend computes what the effect says.

    from shadeonce.testing import assert_backends_agree

    def test_my_effect():
        assert_backends_agree(my_effect, scene=load_scene("scenes/mine.toml"), samples=4096)

Each target's emitted fragment stage runs on real drivers (and, when the text reader is there,
as parsed text) against the fp64 interpreter, with shadeonce check's tolerances (see
shadeonce/check.py). A disagreement raises AssertionError naming the target, the worst sample,
its inputs and the expected and actual values.
"""
from __future__ import annotations

from typing import Iterable, Mapping

import backends
from backends.common import Emitted
from dsl import DEFAULT_SCENE
from dsl.pipeline import build

from .check import Reference, compare


def assert_backends_agree(effect, scene=None, samples: int = 4096, targets: Iterable[str] | None = None,
                          seed: int = 0, emitted: Mapping[str, Emitted] | None = None,
                          columns=("text", "driver")) -> dict:
    """Run `effect` (a dsl.Effect) for `scene` (a dsl.Scene; None: the default scene) on every
    target (or `targets`) and raise AssertionError if any result is outside tolerance. `emitted`
    replaces the backends' output (to test a hand-edited shader). Returns the report as a dict."""
    program = build(effect, scene or DEFAULT_SCENE)
    if emitted is None:
        names = list(targets or backends.TARGETS)
        emitted = {}
        for name in names:
            backend = backends.get_backend(name)
            emitted[name] = (backend.emit(program, spirv_counts=False) if name != "arb" else backend.emit(program))
    report = compare(program, emitted, samples, seed, columns, reference=Reference.of(effect, scene or DEFAULT_SCENE))
    problems = []
    for target, cols in report.targets.items():
        for kind, column in cols.items():
            if column.unavailable.startswith("error"):
                problems.append(f"{target} {kind}: {column.unavailable}")
            elif column.failed:
                problems.append(f"{target} {kind}: {column.failed} of {report.samples} samples outside tolerance "
                                f"(max |err| {column.max_abs_err:.3g}, {column.worst_ratio:.3g} x tolerance); "
                                f"worst: {column.worst}")
    if problems:
        raise AssertionError(f"backends disagree with the interpreter for {program.name} ({program.scene}):\n  "
                             + "\n  ".join(problems))
    return report.as_dict()
