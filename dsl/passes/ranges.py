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

from ..ir import Node, regions
from ..ops import REGION_OPS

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


def param_holders(nodes) -> dict:
    """parameter id -> (the region nodes that bind it, its position among the region's
    parameters): every call of a function binds its body's parameters, a loop its own."""
    holders: dict = {}
    for n in nodes:
        for body in regions(n):
            for position, p in enumerate(body.params):
                holders.setdefault(id(p), ([], position))[0].append(n)
    return holders


def domain_range(node: Node, input_range: Callable[[Node], tuple[float, float]],
                 memo: dict | None = None, holders: dict | None = None) -> tuple[float, float]:
    """value_range with bounds on the inputs (from dsl.domain) and a few rules that only pay off
    with them: dot(x, x) >= 0, cos and sin on a bounded argument, the guarded normalize, a
    quotient whose divisor excludes 0, and control flow (_Ranges). Kept apart from value_range
    so the simplifier's results do not change. `holders` (param_holders) lets a node inside a
    region be asked about on its own: its parameters then range over every binding they get."""
    return _Ranges(input_range, {} if memo is None else memo, holders=holders)(node)


LOOP_STEPS = 8  # iterations of a loop's interval function before its bounds are widened


def _join(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    return (min(a[0], b[0]), max(a[1], b[1]))


class _Ranges:
    """domain_range's recursion, through regions too. A branch's result lies in the join of its
    sides'; a function's in its body's with the parameters bound to the arguments' ranges; a
    loop's in the join over every number of iterations: the body's interval function applied
    from the initial values until the carried bounds stop growing (LOOP_STEPS times, then a bound
    still moving goes to infinity and the iteration runs on to a fixed point, or gives up). A
    node read outside the region that binds a parameter it depends on (the guard pass asks about
    a loop body's nodes one by one) has the parameter range over all its bindings (_unbound), or
    over everything without `holders`: its range is then sound but loose, and is not kept, so a
    region's own analysis, which binds the parameter, never reuses it."""

    def __init__(self, input_range, memo: dict, parent: "_Ranges | None" = None, binding: dict | None = None,
                 taint: list | None = None, actual: dict | None = None, holders: dict | None = None):
        self.input_range, self.memo, self.parent = input_range, memo, parent
        self.binding = binding or {}  # parameter id -> its range in this context
        self.taint = taint if taint is not None else [False]  # shared: a parameter no context binds was read
        self.actual = actual or {}  # a function's parameter id -> the argument node it stands for
        self.holders = holders or {}  # on the outermost context: param_holders, for unbound parameters

    def _lookup(self, key):
        ctx = self
        while ctx is not None:
            if key in ctx.memo:
                return ctx.memo[key]
            ctx = ctx.parent
        return None

    def _param(self, n: Node) -> tuple[float, float]:
        ctx = self
        while ctx is not None:
            if id(n) in ctx.binding:
                return ctx.binding[id(n)]
            ctx = ctx.parent
        self.taint[0] = True  # what depends on it is not kept: a binding may narrow it
        hit = self._unbound(n)
        return UNKNOWN if hit is None else hit

    def child(self, binding: dict, actual: dict | None = None) -> "_Ranges":
        return _Ranges(self.input_range, {}, self, binding, self.taint, actual)

    def _unbound(self, n: Node) -> tuple[float, float] | None:
        """A parameter no enclosing context binds, over every binding it gets: the join over a
        function's calls of the argument's range; a loop's counter's bounds; a carried value's
        join over every iteration, which is what the loop's results are."""
        root = self
        while root.parent is not None:
            root = root.parent
        found = root.holders.get(id(n))
        if found is None:
            return None
        key = ("param", id(n))
        if key in root.memo:
            return root.memo[key]
        root.memo[key] = UNKNOWN  # while it is being worked out (no shader recursion reaches here)
        nodes, position = found
        ranges = []
        for h in nodes:
            if h.op == "call":
                ranges.append(root(h.args[position]))
            elif h.op == "for" and position == 0:
                ranges.append(root.counter(h))
            else:
                ranges.append(root.holder(h)[position - (h.op == "for")])
        hit = ranges[0]
        for r in ranges[1:]:
            hit = _join(hit, r)
        root.memo[key] = hit
        return hit

    def resolve(self, n: Node) -> Node:
        """The node a function's parameter stands for at this call (n itself otherwise)."""
        ctx = self
        while n.op == "param" and ctx is not None:
            n = ctx.actual.get(id(n), n)
            ctx = ctx.parent
        return n

    def _kept(self, key, compute):
        """compute(), or what an enclosing context kept under `key`; kept here unless it read a
        parameter that no context binds."""
        hit = self._lookup(key)
        if hit is not None:
            return hit
        outer, self.taint[0] = self.taint[0], False
        hit = compute()
        if not self.taint[0]:
            self.memo[key] = hit
        self.taint[0] = self.taint[0] or outer
        return hit

    def __call__(self, n: Node) -> tuple[float, float]:
        if n.op == "param":
            return self._param(n)
        return self._kept(id(n), lambda: self._node(n))

    def _node(self, n: Node) -> tuple[float, float]:
        if n.op == "input" and not (n.type.is_bool or n.type.is_texture):
            return self.input_range(n)
        if n.op == "get" and n.args[0].op in REGION_OPS:
            return self.holder(n.args[0])[n.attr]
        if n.op == "call":  # a function's value is its one result
            return self.holder(n)[0]
        return _domain_rules(n, self) or _range(n, self)

    def counter(self, h: Node) -> tuple[float, float]:
        """A for loop's counter: from its low bound to one below its high bound."""
        return (self(h.args[0])[0], self(h.args[1])[1] - 1.0)

    def holder(self, h: Node) -> list:
        """The ranges of a region node's results, in order."""
        return self._kept(("results", id(h)), lambda: self._results(h))

    def _results(self, h: Node) -> list:
        bodies = regions(h)
        if h.op == "cond":
            sides = []
            for body in bodies:
                inside = self.child({})
                sides.append([inside(r) for r in body.results])
            return [_join(a, b) for a, b in zip(*sides)]
        if h.op == "call":
            body = bodies[0]
            inside = self.child({id(p): self(a) for p, a in zip(body.params, h.args)},
                                {id(p): a for p, a in zip(body.params, h.args)})
            return [inside(r) for r in body.results]
        # for: params (i, *carried); while: its body's params are the carried values
        if h.op == "for":
            counter, init = [self.counter(h)], h.args[2:]
        else:
            counter, init = [], h.args
        return self.loop(bodies[-1], counter, [self(a) for a in init])

    def loop(self, body, counter: list, carried: list) -> list:
        def step(values):
            inside = self.child({id(p): v for p, v in zip(body.params, counter + values)})
            return [_join(v, inside(r)) for v, r in zip(values, body.results)]

        for k in range(3 * LOOP_STEPS):
            new = step(carried)
            if new == carried:
                return carried
            if k >= LOOP_STEPS:  # still growing: what keeps moving goes to infinity
                new = [(a[0] if b[0] >= a[0] else -INF, a[1] if b[1] <= a[1] else INF) for a, b in zip(carried, new)]
            carried = new
        return [UNKNOWN] * len(carried)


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
    if op == "dot" and all(_is_unit(getattr(rec, "resolve", lambda x: x)(a)) for a in args):
        return (-1.0, 1.0)  # normalized vectors, perhaps passed to a function as its parameters
    if op == "add":  # x + (c - x) * t with t in [0, 1] is a blend of x and c (Schlick's Fresnel)
        for x, other in ((args[0], args[1]), (args[1], args[0])):
            if other.op == "mul":
                for d, t in ((other.args[0], other.args[1]), (other.args[1], other.args[0])):
                    if d.op == "sub" and d.args[1] is x and 0.0 <= rec(t)[0] and rec(t)[1] <= 1.0:
                        return _join(rec(x), rec(d.args[0]))
    if op == "mul" and args[0] is args[1]:  # a square
        lo, hi = rec(args[0])
        return (0.0 if lo <= 0.0 <= hi else min(lo * lo, hi * hi), max(lo * lo, hi * hi))
    if op == "div" and node.type.scalar == "float":
        lo, hi = rec(args[1])
        if lo > 0.0 or hi < 0.0:  # a divisor that excludes 0: a times its reciprocal's bounds
            return _mul(rec(args[0]), (1.0 / hi if abs(hi) < INF else 0.0, 1.0 / lo if abs(lo) < INF else 0.0))
        n_lo, n_hi = rec(args[0])
        if lo >= 0.0 or hi <= 0.0:  # a divisor of one sign, 0 included: the quotient's sign at least
            positive = (n_lo >= 0.0) == (lo >= 0.0) if (n_lo >= 0.0 or n_hi <= 0.0) else None
            return UNKNOWN if positive is None else ((0.0, INF) if positive else (-INF, 0.0))
        return UNKNOWN
    if op == "pow":  # of a base that is not negative (a negative base is undefined)
        (b_lo, b_hi), (e_lo, _) = rec(args[0]), rec(args[1])
        if b_lo >= 0.0:
            return (0.0, 1.0) if b_hi <= 1.0 and e_lo >= 0.0 else (0.0, INF)
        return UNKNOWN
    if op == "texture_size":  # every level of a texture is at least one texel wide (a mip chain ends at 1)
        return (1.0, INF)
    if op in ("to_float", "index"):  # an int's bounds as a float; an array's element lies in the array's
        return rec(args[0])
    if op == "make_array":
        return (min(rec(a)[0] for a in args), max(rec(a)[1] for a in args))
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
