"""Interval analysis: a bound on every component of a node's value, for exact-arithmetic inputs.

Used by simplification (a saturate of something already in [0, 1] is dropped) and, with bounds
on the inputs (`domain_range`), by the guard pass and the stability analysis. Bounds describe the mathematical value; rounding may step outside by an ulp.
Textures hold values in [0, 1] (DESIGN.md); `normalize` gives components in [-1, 1], and the dot
product of two normalized vectors lies in [-1, 1].
"""
from __future__ import annotations

import math
import weakref
from typing import Callable

from ..ir import Node

INF = math.inf
UNKNOWN = (-INF, INF)
_CACHE: "weakref.WeakKeyDictionary[Node, tuple[float, float]]" = weakref.WeakKeyDictionary()


def _mul(a, b):
    products = []
    for x in a:
        for y in b:
            products.append(0.0 if (x == 0 or y == 0) else x * y)
    return (min(products), max(products))


def _is_unit(node: Node) -> bool:
    return node.op == "normalize"


def value_range(node: Node) -> tuple[float, float]:
    hit = _CACHE.get(node)
    if hit is None:
        hit = _range(node, value_range)
        _CACHE[node] = hit
    return hit


def domain_range(node: Node, input_range: Callable[[Node], tuple[float, float]],
                 memo: dict | None = None) -> tuple[float, float]:
    """value_range with bounds on the inputs (from dsl.domain) and a few rules that only pay off
    with them: dot(x, x) >= 0, cos and sin on a bounded argument, the guarded normalize. Kept apart
    from value_range so the simplifier's results do not change."""
    memo = {} if memo is None else memo

    def rec(n: Node) -> tuple[float, float]:
        hit = memo.get(id(n))
        if hit is None:
            if n.op == "input" and not (n.type.is_bool or n.type.is_texture):
                hit = input_range(n)
            else:
                hit = _domain_rules(n, rec) or _range(n, rec)
            memo[id(n)] = hit
        return hit

    return rec(node)


def square_sum_range(x: Node, rec) -> tuple[float, float]:
    """Bounds on dot(x, x), part by part where x is built from parts."""
    parts = x.args if x.op == "construct" else (x,)
    lo = hi = 0.0
    for part in parts:
        plo, phi = rec(part)
        if plo <= 0.0 <= phi:
            smallest = 0.0
        else:
            smallest = min(plo * plo, phi * phi)
        largest = max(plo * plo, phi * phi)
        lo += smallest * part.type.size
        hi += largest * part.type.size
    return (lo, hi)


def is_guarded_normalize(node: Node) -> bool:
    """x * rsqrt(max(dot(x, x), eps)): the guard pass's normalize, of length at most 1."""
    if node.op != "mul" or len(node.args) != 2:
        return False
    x, r = node.args
    if r.op != "rsqrt":
        return False
    safe = r.args[0]
    if safe.op == "swizzle":
        safe = safe.args[0]
    return safe.op == "max"


def _domain_rules(node: Node, rec) -> tuple[float, float] | None:
    op, args = node.op, node.args
    if node.type.is_bool or node.type.is_texture:
        return None
    if op == "dot" and args[0] is args[1]:
        return square_sum_range(args[0], rec)
    if op in ("cos", "sin"):
        lo, hi = rec(args[0])
        if op == "sin":  # sin(x) = cos(x - pi/2)
            lo, hi = lo - math.pi / 2, hi - math.pi / 2
        if 0.0 <= lo and hi <= math.pi:
            return (math.cos(hi), math.cos(lo))
        if -math.pi <= lo and hi <= 0.0:
            return (math.cos(lo), math.cos(hi))
        return (-1.0, 1.0)
    if is_guarded_normalize(node):
        return (-1.0, 1.0)
    if op in ("rsqrt", "rcp"):
        lo, hi = rec(args[0])
        if lo > 0.0:
            f = (lambda v: 1.0 / math.sqrt(v)) if op == "rsqrt" else (lambda v: 1.0 / v)
            return (f(hi) if hi < INF else 0.0, f(lo))
        return UNKNOWN
    return None


def _range(node: Node, rec) -> tuple[float, float]:
    op, args = node.op, node.args
    if node.type.is_bool or node.type.is_texture:
        return UNKNOWN
    if op == "const":
        return (min(node.attr), max(node.attr))
    if op in ("sample", "sample_bias", "sample_lod", "sample_grad", "texel_fetch"):
        return (0.0, 1.0)
    if op in ("normalize", "sin", "cos"):
        return (-1.0, 1.0)
    if op == "input":
        return UNKNOWN
    r = [rec(a) for a in args]
    if op in ("swizzle",):
        return r[0]
    if op == "construct":
        return (min(x[0] for x in r), max(x[1] for x in r))
    if op == "add":
        return (r[0][0] + r[1][0], r[0][1] + r[1][1])
    if op == "sub":
        return (r[0][0] - r[1][1], r[0][1] - r[1][0])
    if op == "neg":
        return (-r[0][1], -r[0][0])
    if op == "mul":
        return _mul(r[0], r[1])
    if op == "abs":
        lo, hi = r[0]
        if lo >= 0:
            return (lo, hi)
        if hi <= 0:
            return (-hi, -lo)
        return (0.0, max(-lo, hi))
    if op == "dot":
        if _is_unit(args[0]) and _is_unit(args[1]):
            return (-1.0, 1.0)
        lo, hi = _mul(r[0], r[1])
        n = args[0].type.size
        return (lo * n if lo < 0 else lo, hi * n if hi > 0 else hi)
    if op == "saturate":
        return (min(max(r[0][0], 0.0), 1.0), min(max(r[0][1], 0.0), 1.0))
    if op == "min":
        return (min(r[0][0], r[1][0]), min(r[0][1], r[1][1]))
    if op == "max":
        return (max(r[0][0], r[1][0]), max(r[0][1], r[1][1]))
    if op == "clamp":  # min(max(x, lo), hi), bound by bound
        return (min(max(r[0][0], r[1][0]), r[2][0]), min(max(r[0][1], r[1][1]), r[2][1]))
    if op == "sqrt":
        return (math.sqrt(max(r[0][0], 0.0)), math.sqrt(r[0][1]) if r[0][1] >= 0 else 0.0)
    if op == "exp2":
        return (0.0, INF)
    if op == "fract":
        return (0.0, 1.0)
    if op == "length":
        return (0.0, INF)
    if op == "select":
        return (min(r[1][0], r[2][0]), max(r[1][1], r[2][1]))
    if op == "mix" and 0 <= r[2][0] and r[2][1] <= 1:
        return (min(r[0][0], r[1][0]), max(r[0][1], r[1][1]))
    if op in ("step", "smoothstep"):
        return (0.0, 1.0)
    return UNKNOWN
