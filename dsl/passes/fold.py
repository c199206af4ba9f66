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
    if not row.foldable or row.numpy is None or not node.args or not all(a.is_const for a in node.args) \
            or not node.type.is_numeric:
        return None
    operands = [tuple(_DTYPES[a.type.scalar](v) for v in a.attr) for a in node.args]
    with np.errstate(all="ignore"):
        values = row.numpy(None, node.attr, *operands)
    if node.type.is_bool:
        return const(tuple(bool(v) for v in values), node.type, node.loc)
    if node.type.is_int:
        return const(tuple(int(v) for v in values), node.type, node.loc)
    if not all(np.isfinite(v) for v in values):
        return None
    return const(tuple(float(v) for v in values), node.type, node.loc)


# integers fold as 32-bit integers, as every target computes them
_DTYPES = {"float": np.float64, "bool": np.bool_, "int": np.int32, "uint": np.uint32}

RULES = {"*": [fold_node]}


def fold(program: Program) -> Program:
    return rewrite_program(program, RULES)
