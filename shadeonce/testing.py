"""Helpers for users' own test suites: assert that every backend computes what the effect says.

    from shadeonce.testing import assert_backends_agree

    def test_my_effect():
        assert_backends_agree(my_effect, scene=load_scene("scenes/mine.toml"), samples=4096)

Each target's emitted fragment stage runs on real drivers (and, when the text reader is there,
as parsed text) against the fp64 interpreter, with shadeonce check's tolerances (see
shadeonce/check.py). A disagreement raises AssertionError naming the target, the worst sample,
its inputs and the expected and actual values.

`run_stage` runs one target's emitted stage (vertex or fragment) on its driver for a batch of
the user's inputs and gives every output back by name, for a test that compares them with a
formula of its own.
"""
from __future__ import annotations

from typing import Iterable, Mapping

import numpy as np

import backends
from backends.common import Emitted
from backends.run_wgpu import DriverUnavailable
from dsl.host import prepare_inputs, user_input_names
from dsl.interp import mipmapped_textures
from dsl.ir import Program
from dsl.pipeline import build

from .check import DRIVERS, Reference, compare, driver_outputs
from .stage_values import Layout


def assert_backends_agree(effect, scene=None, samples: int = 4096, targets: Iterable[str] | None = None,
                          seed: int = 0, emitted: Mapping[str, Emitted] | None = None,
                          columns=("text", "driver")) -> dict:
    """Run `effect` (a dsl.Effect) for `scene` (a dsl.Scene; None: the default scene) on every
    target (or `targets`) and raise AssertionError if any result is outside tolerance. `emitted`
    replaces the backends' output (to test a hand-edited shader). Returns the report as a dict."""
    scene = scene or effect.default_scene
    program = build(effect, scene)
    if emitted is None:
        names = list(targets or backends.TARGETS)
        emitted = {}
        for name in names:
            backend = backends.get_backend(name)
            emitted[name] = (backend.emit(program, spirv_counts=False) if name != "arb" else backend.emit(program))
    report = compare(program, emitted, samples, seed, columns, reference=Reference.of(effect, scene))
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


def run_stage(program: Program, emitted: Emitted, stage: str, given: Mapping[str, object],
              n: int) -> tuple[dict[str, np.ndarray], str]:
    """Run `emitted` (one target's output for `program`, the optimized program it was written
    from) on the driver `shadeonce check` uses for that target and `stage` ("vertex" or
    "fragment"), on n samples of the user's inputs `given` (keys the stage does not read are left
    out; derived uniforms are computed from them as a host would). Returns ({output name: (n, size)
    float64}, the driver's name). A fragment harness that reads back render target 0 only gives
    the first colour output; for a stage that can discard, "discard" is the (n,) bool mask of the
    samples it discarded, where the harness reports one. A driver that cannot run the code raises
    DriverUnavailable with the reason; a missing tool raises ToolMissing."""
    from . import check_vertex

    target = emitted.target
    inputs = prepare_inputs(program, stage, {k: given[k] for k in user_input_names(program, stage)})
    if stage == "vertex":
        if target in check_vertex.UNAVAILABLE:
            raise DriverUnavailable(check_vertex.UNAVAILABLE[target])
        return check_vertex._run(target, emitted, inputs, n, mipmapped_textures(program.vertex))
    notes: dict = {}
    layout = Layout.of(program.fragment)
    got = DRIVERS[target](emitted, inputs, n, mipmapped_textures(program.fragment), notes, every_output=True,
                          discard=layout.discard)
    name = notes.get("name", "")
    if "wgpu_refused" in notes:
        name += f" ({notes['wgpu_refused']})"
    return driver_outputs(got, layout, n), name
