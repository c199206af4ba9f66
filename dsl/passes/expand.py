"""Expansions of builtins a target lacks into ops it has: IR -> IR rewrite rules.

HLSL and WGSL have no inverse(), WGSL no mat3(mat4) and no outer product, HLSL and WGSL no
floor-semantics mod (fmod and % truncate), ARB assembly none of these and no fma; host code
(shadeonce/hostcode.py) computes derived uniforms per component. Each of them takes
`rules(ops)` for the ops it lacks and runs them with dsl.passes.rewrite. The inverse and the
determinant are the cofactor formulas of dsl.ops (`inverse_rows`, `determinant_of`) written over
IR nodes, so the interpreter and every expansion compute the same thing.
"""
from __future__ import annotations

from typing import Callable

from ..ir import Node, Program, const
from ..ops import OPS, determinant_of, inverse_rows
from ..types import FLOAT, UINT
from .rewrite import rewrite_program

Rule = Callable[[Node], "Node | None"]


def _make(op: str, *args: Node, attr=None, loc=None) -> Node:
    return Node.make(op, args, None, attr, loc)


class NodeAlgebra:
    """The vector algebra of dsl.ops.TupleAlgebra over IR nodes, every node at one effect line."""

    def __init__(self, loc):
        self.loc = loc

    def _op(self, op, *args, attr=None):
        return _make(op, *args, attr=attr, loc=self.loc)

    def cross(self, a, b):
        return self._op("cross", a, b)

    def dot(self, a, b):
        return self._op("dot", a, b)

    def scale(self, v, s):
        return self._op("mul", v, s)

    def add(self, a, b):
        return self._op("add", a, b)

    def sub(self, a, b):
        return self._op("sub", a, b)

    sum = add

    def neg(self, s):
        return self._op("neg", s)

    def part(self, v, i):
        return self._op("swizzle", v, attr=(i,) if isinstance(i, int) else tuple(i))

    def extend(self, v3, w):
        return self._op("construct", v3, w)

    def rcp(self, s):
        return self._op("div", const(1.0, FLOAT, self.loc), s)


def columns_of(m: Node) -> list[Node]:
    return [_make("column", m, attr=j, loc=m.loc) for j in range(m.type.shape[0])]


def expand_inverse(node: Node) -> Node:
    (m,) = node.args
    return _make("rows", *inverse_rows(columns_of(m), NodeAlgebra(node.loc)), loc=node.loc)


def expand_determinant(node: Node) -> Node:
    (m,) = node.args
    return determinant_of(columns_of(m), NodeAlgebra(node.loc))


def expand_outer(node: Node) -> Node:
    c, r = node.args
    return _make("columns", *(_make("mul", c, _make("swizzle", r, attr=(j,)), loc=node.loc)
                              for j in range(r.type.size)), loc=node.loc)


def expand_mod(node: Node) -> Node:
    x, y = node.args
    quotient = _make("floor", _make("div", x, y, loc=node.loc), loc=node.loc)
    return _make("sub", x, _make("mul", y, quotient, loc=node.loc), loc=node.loc)


def expand_fma(node: Node) -> Node:
    a, b, c = node.args
    return _make("add", _make("mul", a, b, loc=node.loc), c, loc=node.loc)


def expand_mat3_of(node: Node) -> Node:
    (m,) = node.args
    return _make("columns", *(_make("swizzle", col, attr=(0, 1, 2)) for col in columns_of(m)[:3]), loc=node.loc)


def unsigned_abs_sign(node: Node) -> Node | None:
    """abs and sign of a uint: GLSL has neither (its abs and sign take floats and ints), and both
    are exact without one: abs(u) = u, sign(u) = min(u, 1)."""
    (x,) = node.args
    if x.type.scalar != "uint":
        return None
    return x if node.op == "abs" else _make("min", x, const(1, UINT), loc=node.loc)


def column_of_built(node: Node) -> Node | None:
    """column j of a matrix built from columns is that column; of one built from rows, the j-th
    component of each row."""
    (m,) = node.args
    j = node.attr
    if m.op == "columns":
        return m.args[j]
    if m.op == "rows":
        return _make("construct", *(_make("swizzle", r, attr=(j,)) for r in m.args), loc=node.loc)
    return None


def transpose_twice(node: Node) -> Node | None:
    (m,) = node.args
    return m.args[0] if m.op == "transpose" else None


EXPANSIONS: dict[str, Rule] = {
    "inverse": expand_inverse, "determinant": expand_determinant, "outer": expand_outer, "mod": expand_mod,
    "fma": expand_fma, "mat3_of": expand_mat3_of,
}


def rules(ops) -> dict[str, list[Rule]]:
    """Rewrite rules expanding each of `ops` (names in EXPANSIONS), with the simplifications the
    expansions make worth having."""
    from .fold import fold_node  # a constant's component, as an outer product of a constant takes

    table: dict[str, list[Rule]] = {op: [EXPANSIONS[op]] for op in ops}
    table["*"] = [fold_node]
    table["column"] = [column_of_built]
    table.setdefault("transpose", []).insert(0, transpose_twice)
    return table


def lacking(dialect: str) -> list[str]:
    """The expandable ops a C-like dialect has no spelling for (see dsl.ops: the dialect's own key,
    else the infix operator, else the shared "c" spelling)."""
    return [op for op in EXPANSIONS if not ({dialect, "c"} & set(OPS[op].spell)) and not OPS[op].infix]


def expand_for(program: Program, dialect: str) -> Program:
    """The program with every builtin `dialect` lacks expanded (unchanged when it uses none)."""
    nodes = [n for stage in program.stages for n in stage.nodes()]
    missing = [op for op in lacking(dialect) if op in {n.op for n in nodes}]
    unsigned = any(n.op in ("abs", "sign") and n.args[0].type.scalar == "uint" for n in nodes)
    if not missing and not unsigned:
        return program
    table = rules(missing)
    table["abs"] = table["sign"] = [unsigned_abs_sign]
    return rewrite_program(program, table)
