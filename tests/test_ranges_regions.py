"""Interval analysis through control flow (dsl/passes/ranges.py, _Ranges): branches, loops and
functions, against what the programs compute.

The bounds must hold for every value a node takes on inputs inside the declared domains: the
examples (the flagship, GGX spheres and the five ports, with their loops, branches and
functions) run in fp64 on in-domain inputs, and every value of every node the interpreter reports
lies within its bounds. A planted analysis that forgets a loop's later iterations is caught.
What the bounds buy: a guard the domains do not need is left out (PBR's Reinhard division by
color + 1, whose color sums lights that are never negative).
"""
from __future__ import annotations

import json
import runpy
from pathlib import Path

import numpy as np
import pytest

from dsl.domain import declared_in, random_inputs
from dsl.interp import evaluate_node_values
from dsl.passes import ranges
from dsl.passes.guards import _Analysis

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted(p.stem for p in (ROOT / "examples").glob("*.py"))


def _values_within_bounds(name: str, n: int = 256) -> list[str]:
    effect = runpy.run_path(str(ROOT / "examples" / f"{name}.py"))["effect"]
    program = effect.trace(effect.default_scene)
    wrong = []
    with declared_in(program.domains):
        analysis = _Analysis(program)
        for stage in (program.vertex, program.fragment):
            inputs = random_inputs(stage.inputs, n, np.random.default_rng(3))
            values = evaluate_node_values(stage, inputs, "fp64", n=n)
            for node in stage.nodes():
                got = values.get(id(node))
                if got is None or node.type.is_bool or node.type.is_texture or node.op in ("input", "const"):
                    continue
                try:
                    parts = np.concatenate([np.ravel(np.asarray(c, dtype=np.float64)) for c in got])
                except (TypeError, ValueError):
                    continue  # a tuple of a region's members, or a struct: its members are nodes too
                parts = parts[np.isfinite(parts)]
                lo, hi = analysis.range(node)
                slack = 1e-9 * (1.0 + np.abs(parts))
                if parts.size and ((parts < lo - slack).any() or (parts > hi + slack).any()):
                    wrong.append(f"{name} {stage.kind} {node.op} at {node.loc}: [{parts.min():.6g}, "
                                 f"{parts.max():.6g}] outside [{lo:.6g}, {hi:.6g}]")
    return wrong


@pytest.mark.parametrize("name", EXAMPLES)
def test_every_value_lies_within_its_bounds(name):
    assert _values_within_bounds(name) == []


def test_an_analysis_that_forgets_later_iterations_is_caught(monkeypatch):
    monkeypatch.setattr(ranges._Ranges, "loop", lambda self, body, counter, carried: carried)
    wrong = _values_within_bounds("pbr")
    assert any("pbr.py:94" in w or "get" in w for w in wrong), wrong


def test_a_loop_of_non_negative_terms_is_not_negative_and_its_division_goes_unguarded(tmp_path):
    from shadeonce.cli import main

    status = main(["emit", str(ROOT / "examples" / "pbr.py"), "--target", "glsl", "--out", str(tmp_path)])
    assert status == 0
    notes = json.loads((tmp_path / "pbr.json").read_text())
    guards = " ".join(x for x in notes["notes"] if " guarded: " in x)
    assert "pbr.py:96" not in guards  # color / (color + 1.0): color is ambient plus lights, >= 0
    assert "pbr.py:85" in guards  # the light's 1 / distance^2 at the light itself stays guarded


def test_a_texel_size_is_never_a_division_by_zero(tmp_path):
    from shadeonce.cli import main

    assert main(["emit", str(ROOT / "examples" / "shadow_mapping.py"), "--target", "glsl", "--out", str(tmp_path)]) == 0
    guards = [x for x in json.loads((tmp_path / "shadow_mapping.json").read_text())["notes"] if " guarded: " in x]
    assert not any("shadow_mapping.py:50" in g for g in guards), guards  # 1.0 / textureSize(shadowMap, 0)
    assert any("shadow_mapping.py:47" in g for g in guards), guards  # xyz / w of a position: w may be 0
