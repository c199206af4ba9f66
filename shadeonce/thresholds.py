"""Samples near a threshold, for `check`: where one of the reference's comparisons (lt, le, gt, ge,
eq, ne, step; a select takes its condition from one of them) or steps (sign at zero, floor and
fract at an integer) has its operands within fp32's rounding of each other, a correct fp32 target
may take the other side, and its colour then differs from the fp64 reference by the jump, however
exactly it follows the formula.

A sample is near a threshold when, for some such node, the fp64 distance between its operands is
at most what fp32 rounding may move them: K times their measured error (the reference's own fp32
run against fp64, as the tolerance in shadeonce/check.py uses it) plus the per-operation floor,
OPS * 4u * (|a| + |b|). Every sample whose fp32 and fp64 runs disagree on a comparison is
therefore near one (its distance is below its measured error). `check` still compares a near
sample; only one beyond tolerance is counted apart, as "near a threshold", instead of failed.

Nodes inside control-flow regions (loop bodies, branches) have no values here and are not
looked at; their comparisons are not yet set apart.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from dsl.interp import evaluate_node_values
from dsl.ir import Stage

COMPARISONS = ("lt", "le", "gt", "ge", "eq", "ne", "step")  # two operands compared with each other
STEPS = ("sign", "floor", "fract")  # one operand, compared with zero (sign) or the nearest integer


def _components(values: Mapping[int, tuple], node, n: int) -> np.ndarray | None:
    """A node's values as (n, components) float64, or None where the run has none (regions)."""
    comps = values.get(id(node))
    if comps is None:
        return None
    return np.stack([np.broadcast_to(np.asarray(c, dtype=np.float64), (n,)) for c in comps], axis=1)


def near_threshold(stage: Stage, inputs: Mapping[str, object], n: int, ops: int, k: float, per_op: float,
                   unit_roundoff: float, precision: str = "fp32",
                   runs: Mapping[str, Mapping] | None = None) -> np.ndarray:
    """(n,) bool: the samples where one of the stage's comparisons or steps lies within fp32
    rounding of its threshold (module docstring), from the stage run in fp64 and in fp32.
    `precision` (with its unit_roundoff) replaces fp32 (`shadeonce stability` asks for fp16 too);
    `runs`: {"fp64": ..., precision: ...}, the node values of the two runs where the caller has them."""
    runs = runs or {p: evaluate_node_values(stage, inputs, p, n=n) for p in ("fp64", precision)}
    near = np.zeros(n, dtype=bool)
    floor = ops * per_op * unit_roundoff
    for node in stage.nodes():
        if node.op in COMPARISONS or node.op in STEPS:
            if not node.args[0].type.name.startswith(("float", "vec", "mat")):
                continue  # integers and bools compare exactly in every target
        if node.op in COMPARISONS:
            pairs = [(_components(runs[p], a, n) for a in node.args[:2]) for p in ("fp64", precision)]
            (a64, b64), (a32, b32) = [tuple(x) for x in pairs]
            if any(v is None for v in (a64, b64, a32, b32)):
                continue
            a64, b64, a32, b32 = np.broadcast_arrays(a64, b64, a32, b32)
            distance = np.abs(a64 - b64)
            slack = k * (np.abs(a32 - a64) + np.abs(b32 - b64)) + floor * (np.abs(a64) + np.abs(b64))
        elif node.op in STEPS:
            x64, x32 = (_components(runs[p], node.args[0], n) for p in ("fp64", precision))
            if x64 is None or x32 is None:
                continue
            threshold = np.zeros_like(x64) if node.op == "sign" else np.round(x64)
            distance = np.abs(x64 - threshold)
            slack = k * np.abs(x32 - x64) + floor * np.abs(x64)
        else:
            continue
        with np.errstate(invalid="ignore"):
            near |= (distance < slack).any(axis=1)  # strictly: operands exact in fp32 are not near
    return near
