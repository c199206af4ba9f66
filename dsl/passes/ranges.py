"""Interval analysis: a bound on every component of a node's value, for exact-arithmetic inputs.

Used by simplification (a saturate of something already in [0, 1] is dropped) and by the
stability analysis. Bounds describe the mathematical value; rounding may step outside by an ulp.
Textures hold values in [0, 1] (DESIGN.md); `normalize` gives components in [-1, 1], and the dot
product of two normalized vectors lies in [-1, 1].
"""
from __future__ import annotations

import math
import weakref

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
        hit = _range(node)
        _CACHE[node] = hit
    return hit


def _range(node: Node) -> tuple[float, float]:
    op, args = node.op, node.args
    if node.type.is_bool or node.type.is_texture:
        return UNKNOWN
    if op == "const":
        return (min(node.attr), max(node.attr))
    if op in ("sample", "sample_bias", "sample_lod"):
        return (0.0, 1.0)
    if op in ("normalize", "sin", "cos"):
        return (-1.0, 1.0)
    if op == "input":
        return UNKNOWN
    r = [value_range(a) for a in args]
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
    if op == "clamp":
        lo = min(max(r[0][0], r[1][0]), r[2][1])
        hi = max(min(r[0][1], r[2][1]), r[1][0])
        return (lo, hi)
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
