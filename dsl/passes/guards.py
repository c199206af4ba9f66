"""Guards: make the ops that can meet a bad operand inside the input domain safe, and only those.

The interval analysis (ranges.domain_range, with input bounds from dsl.domain) and a small
"cannot be zero" analysis decide where a guard is needed:

    normalize(x)  ->  x * rsqrt(max(dot(x, x), FLOOR))     where x can be (nearly) zero
    a / d, rcp(d) ->  a / max(d, FLOOR)                    where d can reach 0 (two-sided if d may be negative)
    rsqrt(x), log2(x) -> of max(x, FLOOR);  sqrt(x) -> of max(x, 0);  pow(x, y) -> pow(max(x, .), y)

A guard changes only the degenerate case. FLOOR is the smallest normal number of the precision the
value is computed in: it is written as fp32's (FLT_MIN, 2^-126), and the interpreter reads that
constant as fp16's (2^-14) when it computes in half precision (dsl/interp.py), as a half shader
writes HALF_MIN where a float one writes FLT_MIN. max(d, FLOOR) is d itself for every normal d, so
wherever the unguarded program computes a normal dot product or denominator the guarded one gives
the same bits; a subnormal d (which hardware may flush to zero before or after the max) becomes
FLOOR, whose rsqrt and reciprocal are finite (2^63, 2^126). One max costs what a select on zero
would, and unlike the select it survives flushing. No guard tests for NaN (WGSL and Vulkan let
implementations assume there is none); each guard is one max, min or select.

Whether an op needs a guard at all is decided against SAFE = 2^-14, fp16's smallest normal: a
value the domain keeps that far from zero is normal in every precision.

Normalizes of one stage that do not feed each other share one vector max when `pack` is on:
max(vec2(dot(a, a), dot(b, b)), FLOOR) is one ARB instruction where two scalar guards are two.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterable

import numpy as np

from ..domain import input_domain
from ..ir import Node, Program, Region, Stage, const, param_dependence, regions, topological, with_regions
from ..ops import REGION_OPS
from ..trace import give_name, in_program_scope, name_of
from ..types import FLOAT
from .ranges import domain_range, is_guarded_normalize, param_holders, square_sum_range

SAFE = 2.0 ** -14
FLOOR = float(np.finfo(np.float32).tiny)
MAX_PACK = 4


@dataclass(frozen=True)
class Guard:
    """One inserted clamp: the ops it protects (several normalizes when packed), and why."""

    stage: str
    op: str
    nodes: tuple[Node, ...]
    reason: str
    locs: tuple[str, ...] = ()  # the effect lines of `nodes`, taken when the guard is found (in its trace)

    def __post_init__(self):
        if not self.locs:
            object.__setattr__(self, "locs", tuple(n.loc or "<no line>" for n in self.nodes))

    @property
    def where(self) -> str:
        locs = self.locs
        files = {loc.rsplit(":", 1)[0] for loc in locs}
        if len(locs) > 1 and len(files) == 1:
            return f"{files.pop()}:{','.join(loc.rsplit(':', 1)[-1] for loc in locs)}"
        return ", ".join(locs)

    @property
    def key(self) -> str:
        return f"{self.stage} {self.op} {self.where}"


class _Analysis:
    """Ranges and "cannot be zero" facts for one program's nodes, with its input domain."""

    def __init__(self, program: Program):
        self.derived = dict(getattr(program, "derived", ()))
        self.memo: dict = {}
        self.holders = param_holders([*program.vertex.nodes(), *program.fragment.nodes()])

    def input_range(self, node: Node) -> tuple[float, float]:
        name = node.attr[1]
        if node.attr[0] == "uniform" and name in self.derived:
            return self.range(self.derived[name])
        return input_domain(node).range()

    def range(self, node: Node) -> tuple[float, float]:
        return domain_range(node, self.input_range, self.memo, self.holders)

    def nonzero(self, node: Node) -> bool:
        """True when the vector (or scalar) stays away from zero everywhere in the domain: every
        component of some part beyond SAFE, or a unit input carried through invertible maps."""
        lo, hi = self.range(node)
        if lo >= SAFE or hi <= -SAFE:
            return True
        op, args = node.op, node.args
        if op == "input":
            d = input_domain(node)
            return bool(d.unit)
        if op == "swizzle":
            x = args[0]
            if x.is_input and input_domain(x).unit and set(input_domain(x).unit) <= set(node.attr):
                return True
            if node.attr == (0, 1, 2) and x.op == "matmul" and self._affine_direction(x):
                return True
            return False
        if op == "normalize" or is_guarded_normalize(node):
            return self.nonzero(args[0])
        if op == "matmul":
            m, v = args
            return m.is_input and input_domain(m).invertible and self.nonzero(v)
        if op == "mul":
            return all(self.nonzero(a) for a in args)
        if op == "construct":
            return any(self.nonzero(a) for a in args)
        return False

    def _affine_direction(self, node: Node) -> bool:
        # model * vec4(d, 0.0) with model affine: its xyz is the 3x3 part times d, nonzero when d is
        m, v = node.args
        if not (m.is_input and input_domain(m).affine and v.op == "construct" and len(v.args) == 2):
            return False
        d, w = v.args
        return d.type.size == 3 and w.is_splat(0.0) and self.nonzero(d)

    # ---- what each dangerous op needs
    def risk(self, node: Node) -> str | None:
        op, args = node.op, node.args
        if op in GUARDED_OPS and op != "normalize" and _is_clamped(args[-1] if op in ("div", "rcp") else args[0]):
            return None  # guarded already (the pass runs again on its own output)
        if op == "normalize":
            lo, _ = square_sum_range(args[0], self.range)
            if lo < SAFE and not self.nonzero(args[0]):
                return f"dot(x, x) of its operand can be {_bound(lo)} (below {SAFE:g})"
        elif op in ("div", "rcp"):
            lo, hi = self.range(args[-1])
            if lo < SAFE and hi > -SAFE and not self.nonzero(args[-1]):
                return f"the denominator lies in [{_bound(lo)}, {_bound(hi)}], within {SAFE:g} of 0"
        elif op in ("rsqrt", "log2"):
            lo, _ = self.range(args[0])
            if lo < SAFE:
                return f"the operand can be {_bound(lo)} (below {SAFE:g})"
        elif op == "sqrt":
            lo, _ = self.range(args[0])
            if lo < 0:
                return f"the operand can be {_bound(lo)}, below 0"
        elif op == "pow":
            (xlo, _), (ylo, _) = self.range(args[0]), self.range(args[1])
            if xlo < 0 or (xlo < SAFE and ylo <= 0):
                return f"the base can be {_bound(xlo)} with an exponent down to {_bound(ylo)}"
        return None


def _bound(x: float) -> str:
    return f"{x:g}"


GUARDED_OPS = ("normalize", "div", "rcp", "rsqrt", "log2", "sqrt", "pow")


@in_program_scope  # the input domains its effect declared
def find_guards(program: Program, pack: bool = True) -> list[Guard]:
    """The guards the domain makes necessary, in a stable order (stage, then topological)."""
    analysis = _Analysis(program)
    found: list[Guard] = []
    for stage in program.stages:
        risky = [(n, analysis.risk(n)) for n in stage.nodes() if n.op in GUARDED_OPS and n.type.is_float]
        risky = [(n, why) for n, why in risky if why]
        normalizes = [(n, why) for n, why in risky if n.op == "normalize"]
        for n, why in risky:
            if n.op != "normalize":
                found.append(Guard(stage.kind, n.op, (n,), why))
        found.extend(_pack(stage.kind, normalizes, pack))
    return found


def _pack(kind: str, normalizes: list[tuple[Node, str]], pack: bool) -> list[Guard]:
    if not pack:
        return [Guard(kind, "normalize", (n,), why) for n, why in normalizes]
    # depth: how many guarded normalizes feed a normalize; those of one depth cannot feed each other
    # (through a region too: what a branch or a loop returns feeds what reads its result)
    ids = {id(n) for n, _ in normalizes}
    order = topological([n for n, _ in normalizes])
    depth: dict[int, int] = {}
    for n in order:
        feeding = list(n.args) + [r for region in regions(n) for r in region.results]
        below = max((depth[id(a)] for a in feeding), default=0)
        depth[id(n)] = below + (1 if id(n) in ids else 0)
    # a normalize inside a loop, branch or function body is guarded on its own: a packed length
    # is computed in one place, which must be where every member can be
    inside = param_dependence(order)
    groups: dict[int, list[tuple[Node, str]]] = {}
    guards = []
    for n, why in normalizes:
        if inside[id(n)]:
            guards.append(Guard(kind, "normalize", (n,), why))
        else:
            groups.setdefault(depth[id(n)], []).append((n, why))
    for level in sorted(groups):
        members = groups[level]
        for start in range(0, len(members), MAX_PACK):
            chunk = members[start:start + MAX_PACK]
            reasons = "; ".join(dict.fromkeys(why for _, why in chunk))
            guards.append(Guard(kind, "normalize", tuple(n for n, _ in chunk), reasons))
    return guards


# ----- rewriting ----------------------------------------------------------------------------------

def _make(op: str, *args: Node, loc=None, attr=None) -> Node:
    return Node.make(op, args, None, attr, loc)


def _eps(loc, value: float | None = None) -> Node:
    return const(FLOOR if value is None else value, FLOAT, loc)


def _clamp_away_from_zero(d: Node, lo: float, hi: float, loc) -> Node:
    if lo >= 0:
        return _make("max", d, _eps(loc), loc=loc)
    if hi <= 0:
        return _make("min", d, _eps(loc, -FLOOR), loc=loc)
    negative = _make("lt", d, _eps(loc, 0.0), loc=loc)
    return _make("select", negative, _make("min", d, _eps(loc, -FLOOR), loc=loc), _make("max", d, _eps(loc), loc=loc),
                 loc=loc)


class _Rebuild:
    """Rebuild a stage bottom-up, replacing each guarded node; decisions were made on the
    original nodes, so the memo maps original to new."""

    def __init__(self, stage: Stage, guards: list[Guard], analysis: _Analysis):
        self.by_node = {id(n): g for g in guards if g.stage == stage.kind for n in g.nodes}
        self.analysis = analysis
        self.memo: dict[int, tuple[Node, Node]] = {}
        self.packed: dict[int, Node] = {}

    def __call__(self, node: Node) -> Node:
        hit = self.memo.get(id(node))
        if hit is not None and hit[0] is node:  # an id of a node gone may be taken by another
            return hit[1]
        args = tuple(self(a) for a in node.args)
        guard = self.by_node.get(id(node))
        out = node.with_args(args) if guard is None else self.guarded(node, args, guard)
        if node.op in REGION_OPS:
            out = with_regions(out, tuple(Region(r.params, tuple(self(x) for x in r.results)) for r in regions(node)))
        name = name_of(node)
        if name is not None:
            give_name(out, name)
        self.memo[id(node)] = (node, out)
        return out

    def guarded(self, node: Node, args: tuple[Node, ...], guard: Guard) -> Node:
        loc = node.loc
        op = node.op
        if op == "normalize":
            (x,) = args
            if len(guard.nodes) == 1:
                safe = _make("max", _make("dot", x, x, loc=loc), _eps(loc), loc=loc)
            else:
                safe = _make("swizzle", self.packed_lengths(guard), attr=(guard.nodes.index(node),), loc=loc)
            return _make("mul", x, _make("rsqrt", safe, loc=loc), loc=loc)
        if op in ("div", "rcp"):
            lo, hi = self.analysis.range(node.args[-1])
            d = _clamp_away_from_zero(args[-1], lo, hi, loc)
            return _make(op, *args[:-1], d, loc=loc)
        if op in ("rsqrt", "log2"):
            return _make(op, _make("max", args[0], _eps(loc), loc=loc), loc=loc)
        if op == "sqrt":
            return _make(op, _make("max", args[0], _eps(loc, 0.0), loc=loc), loc=loc)
        if op == "pow":
            ylo, _ = self.analysis.range(node.args[1])
            floor = FLOOR if ylo <= 0 else 0.0
            return _make("pow", _make("max", args[0], _eps(loc, floor), loc=loc), args[1], loc=loc)
        raise AssertionError(f"no guard for {op}")

    def packed_lengths(self, guard: Guard) -> Node:
        key = id(guard.nodes[0])
        hit = self.packed.get(key)
        if hit is None:
            loc = guard.nodes[0].loc
            xs = [self(n.args[0]) for n in guard.nodes]
            lengths = _make("construct", *(_make("dot", x, x, loc=n.loc) for x, n in zip(xs, guard.nodes)), loc=loc)
            hit = _make("max", lengths, _eps(loc), loc=loc)
            self.packed[key] = hit
        return hit

    def stage(self, stage: Stage) -> Stage:
        for node in topological(o.node for o in stage.outputs):  # bottom-up keeps recursion shallow
            self(node)
        return stage.with_nodes(self(o.node) for o in stage.outputs)


def apply_guards(program: Program, guards: Iterable[Guard]) -> Program:
    """The program with exactly these guards (from find_guards on this program) applied."""
    guards = list(guards)
    if not guards:
        return program
    analysis = _Analysis(program)
    stages = {s.kind: _Rebuild(s, guards, analysis).stage(s) for s in program.stages}
    notes = tuple(f"{g.stage}: {g.op} at {g.where} guarded: {g.reason}" for g in guards)
    return replace(program, vertex=stages["vertex"], fragment=stages["fragment"], notes=program.notes + notes)


def _is_floor_clamp(node: Node) -> bool:
    if node.op not in ("max", "min") or len(node.args) != 2:
        return False
    floor = node.args[1]
    return floor.is_const and set(floor.attr) == {FLOOR if node.op == "max" else -FLOOR}


def _is_clamped(node: Node) -> bool:
    if node.op == "swizzle":
        node = node.args[0]
    if node.op == "select":
        return _is_floor_clamp(node.args[1]) and _is_floor_clamp(node.args[2])
    return _is_floor_clamp(node)


def clamps(stage: Stage) -> list[tuple[Node, Node, Node]]:
    """The guard pass's clamps in a stage, as (clamp, operand, floor): a max(operand, FLOOR) or a
    min(operand, -FLOOR). Where the operand passes the floor the guard changed the value: the
    degenerate case (a sample where none does computes exactly what the unguarded program does)."""
    return [(node, *node.args) for node in stage.nodes() if _is_floor_clamp(node)]


def clamped_samples(stage: Stage, values, n: int, smallest_normal: float) -> np.ndarray:
    """Per sample: is the operand of one of `stage`'s clamps below `smallest_normal` (on the clamp's
    side of zero), given every node's values from one run (dsl.interp.evaluate_node_values)? That
    is the degenerate case a guard exists for: a zero or subnormal length or denominator in the
    precision whose smallest normal is given. The bound is the precision's, not the clamp's own
    constant, so a guard that clamps too high is not excused by it."""
    sides: dict[int, set[str]] = {}
    for node, operand, _floor in clamps(stage):
        sides.setdefault(id(operand), set()).add(node.op)
    hit = np.zeros(n, dtype=bool)
    for key, ops in sides.items():
        if key not in values:  # inside a loop or branch body: no one value per sample, so not excused
            continue
        for c in values[key]:
            c = np.asarray(c)
            if ops == {"max", "min"}:  # two-sided: the select picks the side of the operand's sign
                near = np.abs(c) < smallest_normal
            else:
                near = c < smallest_normal if ops == {"max"} else c > -smallest_normal
            hit |= np.broadcast_to(near, (n,))
    return hit


def guard(program: Program, pack: bool = True) -> Program:
    """The guard pass: every guard the domain makes necessary."""
    return apply_guards(program, find_guards(program, pack))
