"""Constant folding with the op table's own NumPy functions, in float64.

A result that is not finite is left for run time: the targets cannot all spell inf or NaN.
"""
from __future__ import annotations

import numpy as np

from ..ir import Node, Program, const
from ..ops import OPS
from .rewrite import rewrite_program


def fold_node(node: Node) -> Node | None:
    row = OPS[node.op]
    if not row.foldable or row.numpy is None or not node.args or not all(a.is_const for a in node.args):
        return None
    operands = [tuple(np.float64(v) if not a.type.is_bool else np.bool_(v) for v in a.attr) for a in node.args]
    with np.errstate(all="ignore"):
        values = row.numpy(None, node.attr, *operands)
    if node.type.is_bool:
        return const(tuple(bool(v) for v in values), node.type, node.loc)
    if not all(np.isfinite(v) for v in values):
        return None
    return const(tuple(float(v) for v in values), node.type, node.loc)


RULES = {"*": [fold_node]}


def fold(program: Program) -> Program:
    return rewrite_program(program, RULES)
