"""Algebraic simplification, written as rules keyed by op.

The rules assume finite values (x - x is 0, x * 0 is 0), as GPU compilers do. Every rule keeps
its node's type. From these rules alone, with the flat normal N = +Z, `l - N * dot(N, l)` folds to
`vec3(l.xy, 0.0)`: dot with an axis becomes a component, a constant vector with 0 and 1
components distributes into a constructor, and a swizzle of a constructor picks its parts.
"""
from __future__ import annotations

from ..ir import Node, Program, const
from ..ops import OPS
from ..types import FLOAT, float_type
from .fold import fold_node
from .ranges import value_range
from .rewrite import rewrite_program


def _make(op: str, *args: Node, attr=None, loc=None) -> Node:
    return Node.make(op, args, None, attr, loc)


def _swizzle(x: Node, indices) -> Node:
    return _make("swizzle", x, attr=tuple(indices))


def _zero(node: Node) -> Node:
    return const(0.0, node.type, node.loc)


def _keep(x: Node, node: Node) -> Node | None:
    """x standing for node's value: splat a scalar to node's vector type."""
    if x.type == node.type:
        return x
    if x.type.is_scalar and node.type.is_vector and node.type.is_float:
        if x.is_const:
            return const(x.attr[0], node.type, node.loc)
        return _make("construct", *([x] * node.type.size), loc=node.loc)
    return None


# ----- swizzles and constructors ---------------------------------------------------------------

def swizzle_rules(node: Node) -> Node | None:
    (x,) = node.args
    idx = node.attr
    if x.type.size == len(idx) and idx == tuple(range(len(idx))):
        return x
    if x.op == "swizzle":
        return _swizzle(x.args[0], (x.attr[i] for i in idx))
    if x.is_const:
        return const(tuple(x.attr[i] for i in idx), node.type, node.loc)
    if x.op == "construct":
        picked = []
        for i in idx:
            start = 0
            for part in x.args:
                if i < start + part.type.size:
                    picked.append(part if part.type.is_scalar else _swizzle(part, (i - start,)))
                    break
                start += part.type.size
        return picked[0] if len(picked) == 1 else _make("construct", *picked, loc=node.loc)
    return None


def construct_rules(node: Node) -> Node | None:
    parts: list[Node] = []
    for p in node.args:
        parts.extend(p.args if p.op == "construct" else (p,))
    merged: list[Node] = []
    for p in parts:
        last = merged[-1] if merged else None
        if last is not None and last.op == "swizzle" and p.op == "swizzle" and last.args[0] is p.args[0]:
            merged[-1] = _swizzle(p.args[0], last.attr + p.attr)
        elif last is not None and last.is_const and p.is_const:
            merged[-1] = const(last.attr + p.attr, float_type(len(last.attr) + len(p.attr)), p.loc)
        else:
            merged.append(p)
    if len(merged) == 1:
        return merged[0]
    if tuple(merged) != node.args:
        return _make("construct", *merged, loc=node.loc)
    return None


# ----- arithmetic identities -------------------------------------------------------------------

_ABSORBS = {
    # (op, side of the constant): what a constant operand does
    ("add", 0): lambda c: all(v == 0 for v in c),
    ("add", 1): lambda c: all(v == 0 for v in c),
    ("sub", 1): lambda c: all(v == 0 for v in c),
    ("mul", 0): lambda c: all(v == 0 for v in c) or all(v == 1 for v in c),
    ("mul", 1): lambda c: all(v == 0 for v in c) or all(v == 1 for v in c),
    ("div", 1): lambda c: all(v == 1 for v in c),
}


def distribute(node: Node) -> Node | None:
    """op(construct(parts), y) -> construct(op(part, y_part)...) where constant parts fold away.

    Applied only when it costs no more operations than it removes, so constructors with a
    constant part (the flat normal's zeros) disappear into their users.
    """
    if not node.type.is_vector or not node.type.is_float:
        return None
    for side in (0, 1):
        c, other = node.args[side], node.args[1 - side]
        if c.op == "construct" and any(p.is_const for p in c.args):
            parts = list(c.args)
        elif c.is_const and c.type.is_vector and not other.is_const:
            parts = [const(v, FLOAT, c.loc) for v in c.attr]
        else:
            continue
        absorbs = _ABSORBS.get((node.op, side))
        cost, absorbed, pieces, start = 0, 0, [], 0
        for p in parts:
            width = p.type.size
            o = other if other.type.is_scalar else _swizzle(other, range(start, start + width))
            pieces.append(_make(node.op, *((p, o) if side == 0 else (o, p)), loc=node.loc))
            start += width
            if p.is_const and absorbs is not None and absorbs(p.attr):
                absorbed += 1
            elif not (p.is_const and other.is_const):
                cost += 1
        if absorbed and cost <= 1:
            return _make("construct", *pieces, loc=node.loc)
    return None


def _is(node: Node, value: float) -> bool:
    return node.is_splat(value)


def add_rules(node: Node) -> Node | None:
    a, b = node.args
    if _is(b, 0):
        return _keep(a, node)
    if _is(a, 0):
        return _keep(b, node)
    if b.op == "neg":
        return _make("sub", a, b.args[0], loc=node.loc)
    return None


def sub_rules(node: Node) -> Node | None:
    a, b = node.args
    if a is b:
        return _zero(node)
    if _is(b, 0):
        return _keep(a, node)
    if _is(a, 0) and b.type == node.type:
        return _make("neg", b, loc=node.loc)
    if b.op == "neg":
        return _make("add", a, b.args[0], loc=node.loc)
    return None


def mul_rules(node: Node) -> Node | None:
    a, b = node.args
    for x, y in ((a, b), (b, a)):
        if _is(y, 1):
            return _keep(x, node)
        if _is(y, 0):
            return _zero(node)
        if _is(y, -1) and x.type == node.type:
            return _make("neg", x, loc=node.loc)
    return None


def div_rules(node: Node) -> Node | None:
    a, b = node.args
    if _is(b, 1):
        return _keep(a, node)
    if b.is_const and node.type.is_float and all(v != 0 for v in b.attr):
        # x / c -> x * (1 / c): exact for powers of two, within an ulp otherwise, and every
        # target multiplies faster than it divides (ARB has no division at all)
        return _make("mul", a, const(tuple(1.0 / v for v in b.attr), b.type, b.loc), loc=node.loc)
    return None


def neg_rules(node: Node) -> Node | None:
    (x,) = node.args
    if x.op == "neg":
        return x.args[0]
    if x.op == "sub":
        return _make("sub", x.args[1], x.args[0], loc=node.loc)
    return None


def abs_rules(node: Node) -> Node | None:
    (x,) = node.args
    if x.op in ("neg", "abs"):
        return _make("abs", x.args[0], loc=node.loc)
    if value_range(x)[0] >= 0:
        return x
    return None


def saturate_rules(node: Node) -> Node | None:
    (x,) = node.args
    if x.op == "saturate":
        return x
    lo, hi = value_range(x)
    if lo >= 0 and hi <= 1:
        return x
    return None


def min_max_rules(node: Node) -> Node | None:
    a, b = node.args
    if a is b:
        return a
    (alo, ahi), (blo, bhi) = value_range(a), value_range(b)
    if node.op == "max":
        if alo >= bhi:
            return _keep(a, node)
        if _is(b, 0) and ahi <= 1:
            return _keep(_make("saturate", a, loc=node.loc), node)
    else:
        if ahi <= blo:
            return _keep(a, node)
        if _is(b, 1) and alo >= 0:
            return _keep(_make("saturate", a, loc=node.loc), node)
    return None


def clamp_rules(node: Node) -> Node | None:
    x, lo, hi = node.args
    if _is(lo, 0) and _is(hi, 1) and x.type == node.type:
        return _make("saturate", x, loc=node.loc)
    return None


def dot_rules(node: Node) -> Node | None:
    a, b = node.args
    for x, c in ((a, b), (b, a)):
        if c.is_const:
            nonzero = [i for i, v in enumerate(c.attr) if v != 0]
            if not nonzero:
                return _zero(node)
            if len(nonzero) == 1:
                k = nonzero[0]
                part = _swizzle(x, (k,))
                return part if c.attr[k] == 1 else _make("mul", part, const(c.attr[k], FLOAT, c.loc), loc=node.loc)
    return None


def normalize_rules(node: Node) -> Node | None:
    (x,) = node.args
    if x.op == "normalize":
        return x
    return None


def mix_rules(node: Node) -> Node | None:
    a, b, t = node.args
    if _is(t, 0):
        return _keep(a, node)
    if _is(t, 1):
        return _keep(b, node)
    return None


def select_rules(node: Node) -> Node | None:
    cond, a, b = node.args
    if cond.is_const and len(set(cond.attr)) == 1:
        return _keep(a if cond.attr[0] else b, node)
    if cond.is_const and node.type.is_float:
        # a constant choice per component: each component is the operand it picks
        def component(x: Node, i: int) -> Node:
            return x if x.type.is_scalar else _swizzle(x, (i,))
        return _make("construct", *(component(a if c else b, i) for i, c in enumerate(cond.attr)), loc=node.loc)
    if a is b:
        return _keep(a, node)
    return None


def get_rules(node: Node) -> Node | None:
    """A member of control flow whose outcome is known: a branch on a constant, a counted loop
    that never runs, a carried value the body passes through unchanged."""
    (region_node,) = node.args
    i = node.attr
    if region_node.op == "cond":
        pred = region_node.args[0]
        if pred.is_const:
            then, other = region_node.attr
            return (then if pred.attr[0] else other).results[i]
    elif region_node.op == "for":
        low, high, *init = region_node.args
        (body,) = region_node.attr
        if low.is_const and high.is_const and high.attr[0] <= low.attr[0]:
            return init[i]
        if body.results[i] is body.params[1 + i]:
            return init[i]
    elif region_node.op == "while":
        test, body = region_node.attr
        if body.results[i] is body.params[i]:
            return region_node.args[i]
        if test.results[0].is_const and not test.results[0].attr[0]:
            return region_node.args[i]
    return None


def aggregate_rules(node: Node) -> Node | None:
    """A field of a struct built here, an element of an array built here at a constant index."""
    x = node.args[0]
    if node.op == "field" and x.op == "make_struct":
        return x.args[node.attr[1]]
    if node.op == "index" and x.op == "make_array" and node.args[1].is_const:
        return x.args[max(0, min(len(x.args) - 1, node.args[1].attr[0]))]
    return None


def constant_second(node: Node) -> Node | None:
    """Commutative ops keep a constant operand on the right, so equal expressions hash alike."""
    if OPS[node.op].commutative and len(node.args) == 2:
        a, b = node.args
        if a.is_const and not b.is_const:
            return _make(node.op, b, a, loc=node.loc)
    return None


RULES = {
    "*": [fold_node],
    "swizzle": [swizzle_rules],
    "construct": [construct_rules],
    "add": [constant_second, add_rules, distribute],
    "sub": [sub_rules, distribute],
    "mul": [constant_second, mul_rules, distribute],
    "div": [div_rules, distribute],
    "min": [constant_second, min_max_rules],
    "max": [constant_second, min_max_rules],
    "neg": [neg_rules],
    "abs": [abs_rules],
    "saturate": [saturate_rules],
    "clamp": [clamp_rules],
    "dot": [constant_second, dot_rules],
    "normalize": [normalize_rules],
    "mix": [mix_rules],
    "select": [select_rules],
    "get": [get_rules],
    "field": [aggregate_rules],
    "index": [aggregate_rules],
}


def simplify(program: Program) -> Program:
    return rewrite_program(program, RULES)
