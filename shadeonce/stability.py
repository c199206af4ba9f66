"""`shadeonce stability`: NaN, Inf and rounding error of an effect on the edges of its input domain.

The fragment stage runs in the NumPy interpreter on fixed extreme cases (grazing angles, vectors of
zero, denormal and huge length, normal-map texels at 0 and 1, perturbations that cancel the
normal, threshold angles near 90 degrees) and on the worst inputs a seeded search finds, in fp16
and fp32 against fp64. The fp64 reference runs on the inputs rounded to the lower precision, so
the error measured is the arithmetic's, not the inputs' representation. Each result names the op,
with the effect's file and line, where the first NaN or Inf appears or where the error grows most
(each node's relative error against its operands'). The report shows all of it with and without
the guard pass (dsl/passes/guards.py), and each guard's cost in every target's instruction count.

A sample whose colour error passes the bound because one of the stage's comparisons or steps (a
`<`, a step, a select's condition, a loop's test, sign, floor, fract) lies within the precision's
rounding of its threshold (shadeonce/thresholds.py, with that precision's unit roundoff) and took
the other side than in fp64 is counted apart, "near a threshold", not as a violation: the jump is
the comparison's and no arithmetic of that precision avoids it. It must err within the bound once
every comparison is decided as fp64 decides it, so an error of the arithmetic beside the jump
stays a violation; a NaN or Inf where fp64 is finite is never set apart. Comparisons inside loops,
branches and function bodies are looked at on each run of their body (evaluate_node_values' visit).
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import dataclass, field
from typing import Callable, Iterable, Mapping

import numpy as np

import backends
from dsl import Program, Scene
from dsl.domain import PRECISIONS, input_domain, random_inputs, random_value
from dsl.host import prepare_inputs, user_inputs
from dsl.interp import evaluate as interp_evaluate, evaluate_node_values, mipmapped_textures
from dsl.ir import Node, Region, Stage, const, regions, with_regions
from dsl.ops import REGION_OPS, TEXTURE_OPS
from dsl.types import FLOAT
from dsl.passes import optimize, specialize
from dsl.trace import in_program_scope, in_trace_of
from dsl.passes.guards import Guard, clamped_samples

from .check import K, PER_OP, stage_ops
from .stage_values import PER_SAMPLE, float_leaves, map_floats
from .thresholds import COMPARISONS, STEPS, near_threshold

LOW_PRECISIONS = ("fp16", "fp32")
SAMPLES = 64
FP32_TARGET = 1e-5  # the issue's bound on fp32 colour error, in-domain
FP16_EXPLAIN = 1e-2  # fp16 errors above this get an explanation
FP16_MAX_ERR = 0.1  # `--max-err-fp16`'s default: the flagship's worst well-conditioned fp16 error found is 0.013
MAX_ERR = {"fp32": FP32_TARGET, "fp16": FP16_MAX_ERR}  # the bounds the command judges by default


# ----- building programs with chosen guards ---------------------------------------------------------

def build_with_guards(effect, scene: Scene, choose: Callable[[list[Guard]], list[Guard]] | None = None) -> Program:
    """dsl.pipeline.build with the guards on whatever the scene says, the guard pass applying
    choose(all guards found) (None: all of them)."""
    return optimize(specialize(effect.trace(scene), scene), guards=True if choose is None else choose,
                    preshade=scene.preshade)


def guard_list(effect, scene: Scene) -> list[Guard]:
    """The guards the pass inserts for this scene (found on the program just before the pass)."""
    seen: list[Guard] = []

    def keep(found):
        seen.extend(found)
        return found

    build_with_guards(effect, scene, keep)
    return seen


# ----- cases ------------------------------------------------------------------------------------------

@dataclass
class Case:
    """Named user inputs for the fragment stage (N samples), and what the case is about."""

    name: str
    inputs: dict[str, object]
    note: str = ""
    out_of_domain: dict[str, str] = field(default_factory=dict)  # precision -> why it is outside


def _direction(theta_deg: float, phi: np.ndarray) -> np.ndarray:
    t = math.radians(theta_deg)
    st, ct = (1.0, 0.0) if theta_deg == 90 else (math.sin(t), math.cos(t))
    return np.stack([st * np.cos(phi), st * np.sin(phi), np.full_like(phi, ct)], axis=1)


@in_program_scope
def fixed_cases(program: Program, seed: int = 0) -> list[Case]:
    """The extreme cases, built from the fragment stage's user inputs and their roles; the
    geometric ones use DESIGN.md's names (view_ts, light_ts, normal_map, strength, threshold_deg)."""
    nodes = user_inputs(program, "fragment")
    names = {n.attr[1]: n for n in nodes}
    cases: list[Case] = []
    counter = [0]

    def base() -> tuple[dict, np.random.Generator]:
        rng = np.random.default_rng([seed, counter[0]])
        counter[0] += 1
        inputs = random_inputs(nodes, SAMPLES, rng)
        for name, node in names.items():
            if node.type.is_texture:
                inputs[name] = np.round(inputs[name] * 255) / 255  # 8-bit texels
        return inputs, rng

    def add(name: str, note: str = "", **overrides) -> None:
        inputs, rng = base()
        for key, value in overrides.items():
            if key in names:
                inputs[key] = value(rng) if callable(value) else value
        cases.append(Case(name, inputs, note))

    def lengths(rng, lo=0.1, hi=10.0):
        return np.exp(rng.uniform(math.log(lo), math.log(hi), size=(SAMPLES, 1)))

    def at_angle(theta):
        return lambda rng: _direction(theta, rng.uniform(0, 2 * math.pi, SAMPLES)) * lengths(rng)

    add("typical", "random in-domain inputs")
    vectors = [v for v in ("view_ts", "light_ts", "view_ws", "light_ws") if v in names]
    for vector in vectors:
        for theta in (89.0, 89.9, 89.99, 90.0):
            add(f"{vector} at {theta:g} deg", "grazing: the vector nearly in the surface plane",
                **{vector: at_angle(theta)})
    if "view_ts" in names and "light_ts" in names:
        add("both at 89.99 deg", "view and light grazing", view_ts=at_angle(89.99), light_ts=at_angle(89.99))
        add("light along the flat normal", "LIGHTPROJ is zero", light_ts=at_angle(0.0))
        add("view along the flat normal", "SCALE is zero", view_ts=at_angle(0.0))
        shared = np.random.default_rng([seed, 999]).normal(size=(SAMPLES, 3))
        add("view == light", "dot(view, light) = 1", view_ts=shared * 2.0, light_ts=shared)
        add("view == -light", "dot(view, light) = -1", view_ts=-shared * 2.0, light_ts=shared)
    for vector in vectors:
        size = names[vector].type.size
        add(f"{vector} zero", "zero-length interpolated vector", **{vector: np.zeros((SAMPLES, size))})
        for length, why in ((1e-40, "denormal in fp32 (zero in fp16)"), (1e-3, "dot(x, x) is fp16-subnormal"),
                            (200.0, "dot(x, x) overflows fp16 for most directions"),
                            (1e19, "beyond fp16; dot(x, x) near fp32's limit"),
                            (1e20, "dot(x, x) overflows fp32")):
            add(f"{vector} length {length:g}", why,
                **{vector: lambda rng, L=length, k=size: _unit(rng, k) * L})
    if len(vectors) >= 2:
        add("view and light zero", "both zero-length", **{v: np.zeros((SAMPLES, 3)) for v in vectors})
    if "normal_map" in names:
        def texels(r, g, b):
            return lambda rng: np.broadcast_to(np.array([r, g, b, 1.0]), (8, 8, 4)).copy()
        add("normal map texels 0", "n = (-1, -1, -1)", normal_map=texels(0, 0, 0))
        add("normal map texels 1", "n = (1, 1, 1)", normal_map=texels(1, 1, 1))
        add("normal map flat", "n = (0, 0, 1)", normal_map=texels(0.5, 0.5, 1.0))
        add("normal map back-facing", "texels with n.z < 0",
            normal_map=lambda rng: np.concatenate([rng.uniform(0, 1, (8, 8, 2)), rng.uniform(0, 0.45, (8, 8, 1)),
                                                   np.ones((8, 8, 1))], axis=2))
        add("normal map null texels", "n = 0: texels at 0.5", normal_map=texels(0.5, 0.5, 0.5),
            view_ts=at_angle(0.0))
        if "strength" in names and "view_ts" in names and "light_ts" in names:
            add("large strength, back-facing", "strength 100 with n.z < 0", strength=np.float64(100.0),
                normal_map=texels(0.5, 0.5, 0.2))
            cases.extend(_cancelling_cases(program, base, counter))
    if "threshold_deg" in names:
        for deg in (0.0, 45.0, 89.0, 89.9, 89.99, 90.0):
            add(f"threshold {deg:g} deg", "SCALE divides by cos(threshold)", threshold_deg=np.float64(deg),
                view_ts=at_angle(min(deg + 0.001, 90.0)) if deg else at_angle(45.0))
    for case in cases:
        case.out_of_domain = _outside(program, case.inputs)
    return cases


def _unit(rng, size):
    x = rng.normal(size=(SAMPLES, size))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def _cancelling_cases(program: Program, base, counter) -> list[Case]:
    """n + PERTURB = 0: the texel's xy chosen as minus the perturbation (computed in fp64 with a
    null texel), its z at 0.5 so n.z = 0; and near-cancellations 1e-3 and 1e-6 away."""
    found = []
    probe, rng = base()
    phi = 0.0
    view = np.repeat(_direction(80.0, np.array([phi])), SAMPLES, axis=0) * 3.0
    light = np.repeat(_direction(60.0, np.array([phi + math.pi])), SAMPLES, axis=0) * 2.0
    probe.update(view_ts=view, light_ts=light, strength=np.float64(1.0),
                 normal_map=np.broadcast_to(np.array([0.5, 0.5, 0.5, 1.0]), (8, 8, 4)).copy())
    values = evaluate_node_values(program.fragment, prepare_inputs(program, "fragment", probe), "fp64")
    target = next((n for n in program.fragment.nodes() if n.op == "normalize" and _samples_texture(n.args[0])), None)
    if target is None:
        return found
    perturb = np.array([np.broadcast_to(c, (SAMPLES,))[0] for c in values[id(target.args[0])]])
    for offset in (0.0, 1e-3, 1e-6):
        inputs = dict(probe)
        texel = np.array([0.5 - perturb[0] / 2 + offset, 0.5 - perturb[1] / 2, 0.5, 1.0])
        inputs["normal_map"] = np.broadcast_to(texel, (8, 8, 4)).copy()
        found.append(Case(f"n + perturb cancels{f' to {offset:g}' if offset else ''}",
                          inputs, "the normal-map normal plus PERTURB is (nearly) zero"))
    return found


def _samples_texture(node: Node) -> bool:
    stack, seen = [node], set()
    while stack:
        n = stack.pop()
        if id(n) in seen:
            continue
        seen.add(id(n))
        if n.op in TEXTURE_OPS:
            return True
        stack.extend(n.args)
    return False


@in_program_scope
def _outside(program: Program, inputs: Mapping[str, object]) -> dict[str, str]:
    """Per precision, why the case lies outside that precision's domain ("" keys omitted)."""
    out: dict[str, str] = {}
    nodes = {n.attr[1]: n for n in user_inputs(program, "fragment")}
    for precision in LOW_PRECISIONS:
        limits = PRECISIONS[precision]
        for name, value in inputs.items():
            d = input_domain(nodes[name])
            leaves = float_leaves(value)  # ints, bools and the structure of aggregates do not round
            if not leaves:
                continue
            arr = np.concatenate([x.reshape(-1) for x in leaves]) if len(leaves) > 1 else leaves[0]
            if np.any(np.abs(arr) > limits.largest):
                out[precision] = f"{name} is not finite in {precision}"
                break
            if d.interpolated_vector and np.any(np.sum(arr * arr, axis=-1) > limits.largest):
                out[precision] = (f"dot({name}, {name}) exceeds {precision}'s largest value {limits.largest:g} "
                                  f"(a vertex stage that scales it by a power of two per draw keeps it in range: "
                                  f"the flagship's range_reduction = \"vertex\")")
                break
            if np.any(arr < d.low) or np.any(arr > d.high):
                out[precision] = f"{name} outside its domain [{d.low:g}, {d.high:g}]"
                break
    derived = dict(program.derived)
    if derived:
        # what the host computes (in fp64) must still fit the precision the shader reads it in
        prepared = prepare_inputs(program, "fragment", inputs)
        for precision in LOW_PRECISIONS:
            too_big = [k for k in derived if k in prepared and
                       np.any(np.abs(np.asarray(prepared[k], dtype=np.float64)) > PRECISIONS[precision].largest)]
            if too_big and precision not in out:
                out[precision] = f"the host's derived uniform {too_big[0]} is not finite in {precision}"
    return out


# ----- evaluating one case ----------------------------------------------------------------------------

def _rounded(inputs: Mapping[str, object], precision: str) -> dict[str, np.ndarray]:
    dtype = PRECISIONS[precision].dtype
    with np.errstate(over="ignore"):
        return {k: map_floats(v, lambda a: np.asarray(a.astype(dtype), dtype=np.float64)) for k, v in inputs.items()}


def _per_sample(components, n: int) -> np.ndarray:
    return np.stack([np.broadcast_to(np.asarray(c, dtype=np.float64), (n,)) for c in components], axis=1)


@dataclass
class CaseResult:
    name: str
    precision: str
    nan: int
    inf: int
    max_abs_err: float
    max_rel_err: float
    worst_op: str
    amplification: float
    in_domain: bool
    note: str = ""
    explanation: str = ""
    ill_conditioned: int = 0  # samples no arithmetic of this precision can get right (see ill_conditioned)
    conditioned_err: float = 0.0  # the largest colour error among the other samples
    near_threshold: int = 0  # of the other samples, those beyond the bound set apart by threshold_jumps

    def as_dict(self) -> dict:
        return {"name": self.name, "precision": self.precision, "nan": self.nan, "inf": self.inf,
                "max_abs_err": self.max_abs_err, "max_rel_err": self.max_rel_err, "worst_op": self.worst_op,
                "amplification": self.amplification, "in_domain": self.in_domain, "explanation": self.explanation,
                "ill_conditioned": self.ill_conditioned, "conditioned_err": self.conditioned_err,
                "near_threshold": self.near_threshold}


def _every_rounding_moved(stage: Stage, rng: np.random.Generator, u: float) -> Stage:
    """The stage with every arithmetic result multiplied by 1 + u or 1 - u (a random sign per
    node): one rounding of each op, made on purpose, in fp64."""
    memo: dict[int, Node] = {}
    for node in stage.nodes():  # a region's params and body come before it: its bodies are moved too
        new = node.with_args(tuple(memo[id(a)] for a in node.args))
        if node.op in REGION_OPS:
            new = with_regions(new, tuple(Region(r.params, tuple(memo[id(x)] for x in r.results))
                                          for r in regions(node)))
        t = node.type
        if t.is_float and not (node.is_input or node.is_const or node.op in ("swizzle", "construct", "param")
                               or t.is_matrix):
            new = Node.make("mul", (new, const(1.0 + u * float(rng.choice((-1.0, 1.0))), FLOAT)))
        memo[id(node)] = new
    return stage.with_nodes(memo[id(o.node)] for o in stage.outputs)


def ill_conditioned(stage: Stage, inputs: Mapping[str, object], n: int, precision: str = "fp32",
                    tolerance: float = FP32_TARGET, trials: int = 3, relative: bool = False) -> np.ndarray:
    """Per sample: do the fp64 outputs move by more than `tolerance` when every float input (texels
    included) and every op's result moves by two units of roundoff of `precision`? Such a sample (the
    normalize of rounding noise, a cancellation that an amplifying strength magnifies) has no answer
    that precision's arithmetic can be expected to compute to `tolerance`, so errors there say
    nothing about the guards. (An exact zero stays zero under relative moves; clamped_samples finds
    the degenerate case.) relative: the tolerance is relative to 1 + |output|."""
    # two units per op: a dot product or an rsqrt is one node but rounds more than once
    u = 2.0 * PRECISIONS[precision].unit_roundoff
    base = interp_evaluate(stage, inputs, "fp64", n=n)
    bad = np.zeros(n, dtype=bool)
    rng = np.random.default_rng(len(stage.inputs))
    for _ in range(trials):
        moved = {name: map_floats(value, lambda a: a * (1.0 + u * rng.uniform(-1.0, 1.0, a.shape)))
                 for name, value in inputs.items()}
        got = interp_evaluate(_every_rounding_moved(stage, rng, u), moved, "fp64", n=n)
        for name, ref in base.items():
            if ref.dtype.kind != "f":  # the discard mask: where it flips, the colours are not compared anyway
                continue
            with np.errstate(invalid="ignore"):
                far = np.abs(got[name] - ref) > tolerance * ((1.0 + np.abs(ref)) if relative else 1.0)
            far |= np.isfinite(ref) & ~np.isfinite(got[name])
            bad |= far.any(axis=1)
    return bad


def run_case(program: Program, inputs: Mapping[str, object], precision: str):
    """(low-precision node values, fp64 node values, N) for one case's user inputs."""
    rounded = _rounded(inputs, precision)
    prepared = prepare_inputs(program, "fragment", rounded)
    low = evaluate_node_values(program.fragment, prepared, precision)
    ref = evaluate_node_values(program.fragment, prepared, "fp64")
    n = max((np.asarray(prepared[node.attr[1]]).shape[0] for node in program.fragment.inputs
             if node.attr[0] == "varying" and np.asarray(prepared[node.attr[1]]).ndim >= 1), default=1)
    return low, ref, n


def output_errors(stage: Stage, low, ref, n: int, precision: str):
    floor = PRECISIONS[precision].smallest_normal
    nan = inf = 0
    abs_err = rel_err = 0.0
    per_sample = np.zeros(n)
    for out in stage.outputs:
        if not out.node.type.is_float:  # the discard mask has no rounding error
            continue
        lo = _per_sample(low[id(out.node)], n)
        rf = _per_sample(ref[id(out.node)], n)
        nan += int(np.isnan(lo).sum())
        inf += int(np.isinf(lo).sum())
        err, worst = _errors(lo, rf)
        abs_err = max(abs_err, float(err.max(initial=0.0)))
        with np.errstate(invalid="ignore", over="ignore"):
            rel_err = max(rel_err, float((err / np.maximum(np.abs(rf), floor)).max(initial=0.0)))
        per_sample = np.maximum(per_sample, worst)
    return nan, inf, abs_err, rel_err, per_sample


def _errors(lo: np.ndarray, rf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, k) low-precision outputs against fp64: each component's error where both are finite
    (else 0), and (n,) each sample's largest, inf where the low precision is not finite and fp64 is."""
    with np.errstate(invalid="ignore", over="ignore"):
        err = np.where(np.isfinite(lo) & np.isfinite(rf), np.abs(lo - rf), 0.0)
    bad = ~np.isfinite(lo) & np.isfinite(rf)
    return err, np.where(bad.any(axis=1), np.inf, err.max(axis=1, initial=0.0))


def where(node: Node) -> str:
    if node.op == "get" and node.args[0].op in REGION_OPS:
        # a loop's or branch's body has no one value per sample: its result stands for it
        holder = node.args[0]
        kind = {"cond": "branch", "for": "counted loop", "while": "while loop", "call": "call of"}[holder.op]
        name = f" {holder.attr.name}" if holder.op == "call" else ""
        return f"{kind}{name} result {node.attr} at {holder.loc or node.loc or '<no line>'}"
    if node.op == "call":
        return f"call of {node.attr.name} at {node.loc or '<no line>'}"
    loc = node.loc
    probe = node
    while loc is None and probe.args:  # a swizzle the simplifier made: its operand's line
        probe = probe.args[0]
        loc = probe.loc
    return f"{node.op} at {loc or '<no line>'}"


def attribute(stage: Stage, low, ref, n: int, precision: str, sample: int) -> tuple[str, float]:
    """The op where the first NaN/Inf appears, else where the relative error grows most at `sample`
    (the sample with the worst output): its error over its operands' (at least the unit roundoff)."""
    u = PRECISIONS[precision].unit_roundoff
    floor = PRECISIONS[precision].smallest_normal
    # values the interpreter keeps per sample: the top level (a body's values live in its region,
    # attributed through the region's results), numbers only (not bools, aggregates or textures)
    nodes = [nd for nd in stage.nodes() if id(nd) in low and id(nd) in ref and nd.type.is_numeric
             and not nd.type.is_bool]
    for nd in nodes:
        if nd.op == "input":
            continue
        lo = _per_sample(low[id(nd)], n)
        if not np.isfinite(lo).all():
            kind = "NaN" if np.isnan(lo).any() else "Inf"
            also = " (fp64 too)" if not np.isfinite(_per_sample(ref[id(nd)], n)).all() else ""
            return f"{where(nd)}: first {kind}{also}", math.inf
    errors: dict[int, float] = {}
    best, best_amp = None, 0.0
    for nd in nodes:
        lo = _per_sample(low[id(nd)], n)[sample]
        rf = _per_sample(ref[id(nd)], n)[sample]
        err = float(np.max(np.abs(lo - rf) / np.maximum(np.abs(rf), floor)))
        errors[id(nd)] = err
        if nd.op in ("input", "const"):
            continue
        below = max((errors.get(id(a), 0.0) for a in nd.args), default=0.0)
        amp = err / max(below, u)
        if err > 4 * u and amp > best_amp:
            best, best_amp = nd, amp
    if best is None:
        return "none: every op within a few units of roundoff", 1.0
    return where(best), best_amp


def degenerate_samples(program: Program, inputs, precision: str, low, ref, n: int) -> np.ndarray:
    """Samples of a case where a guard clamped (in either run) or the fp64 colour is ill-conditioned
    at this precision's error target."""
    rounded = prepare_inputs(program, "fragment", _rounded(inputs, precision))
    limit = FP32_TARGET if precision == "fp32" else FP16_EXPLAIN
    noisy = ill_conditioned(program.fragment, rounded, n, precision, limit)
    tiny = PRECISIONS[precision].smallest_normal
    return noisy | clamped_samples(program.fragment, low, n, tiny) | clamped_samples(program.fragment, ref, n, tiny)


@dataclass
class _Decision:
    """One comparison or step on floats as it ran once (at the top level, or in one iteration of a
    loop, one side of a branch, one call): its operands' values and its own, (n, k), and the lanes
    it ran on."""

    node: Node
    operands: list[np.ndarray]
    value: np.ndarray
    lanes: np.ndarray


def _decides(node: Node) -> bool:
    return (node.op in COMPARISONS or node.op in STEPS) and node.args[0].type.is_float  # ints compare exactly


def _decisions(stage: Stage, inputs: Mapping[str, object], precision: str, n: int,
               decide: Mapping[tuple, _Decision] | None = None) -> tuple[dict, dict[tuple, _Decision]]:
    """The stage run in `precision`: its node values, and every comparison or step it decided by
    (path, id(node)) (dsl.interp.evaluate_node_values' visit). With `decide` (another run's), each
    is decided as there, on the lanes that ran it in both: a comparison takes that run's bools, a
    step its value, a fract its operand here minus the floor there."""
    seen: dict[tuple, _Decision] = {}

    def visit(path, node, value, operands, active):
        if not _decides(node):
            return value
        lanes = np.ones(n, dtype=bool) if active is None else np.broadcast_to(np.asarray(active), (n,))
        mine = seen[(path, id(node))] = _Decision(node, [_per_sample(o, n) for o in operands],
                                                  _per_sample(value, n), lanes)
        there = None if decide is None else decide.get((path, id(node)))
        if there is None:
            return value
        wanted = there.value if node.op != "fract" else mine.operands[0] - (there.operands[0] - there.value)
        both = lanes & there.lanes
        return tuple(np.where(both, w > 0.5 if node.type.is_bool else w.astype(np.asarray(c).dtype), c)
                     for w, c in zip(wanted.T, value))

    return evaluate_node_values(stage, inputs, precision, n=n, visit=visit), seen


def _near(program: Program, precision: str, n: int, ref, low, ref_seen: Mapping, low_seen: Mapping) -> np.ndarray:
    """thresholds.near_threshold on the top-level values, and on each body's run alike: the
    operands both runs had at one path, on the lanes that ran it in both."""
    ops, u = stage_ops(program), PRECISIONS[precision].unit_roundoff
    near = near_threshold(program.fragment, {}, n, ops, K, PER_OP, u, precision, {"fp64": ref, precision: low})
    by_path: dict[tuple, tuple[dict, dict]] = {}
    for (path, key), there in ref_seen.items():
        here = low_seen.get((path, key))
        if not path or here is None:
            continue
        both = (there.lanes & here.lanes)[:, None]
        runs = by_path.setdefault(path, ({}, {}))
        for arg, a64, a in zip(there.node.args, there.operands, here.operands):
            runs[0][id(arg)] = tuple(np.where(both, a64, np.nan).T)  # a lane that ran in one run only: never near
            runs[1][id(arg)] = tuple(np.where(both, a, np.nan).T)
    for ref_path, low_path in by_path.values():
        near |= near_threshold(program.fragment, {}, n, ops, K, PER_OP, u, precision,
                               {"fp64": ref_path, precision: low_path})
    return near


def threshold_jumps(program: Program, inputs: Mapping[str, object], precision: str, n: int,
                    per_sample: np.ndarray, limit: float) -> np.ndarray:
    """(n,) bool: the samples to set apart, "near a threshold": a finite colour error above `limit`
    where a comparison or step lies within `precision`'s rounding of its threshold
    (thresholds.near_threshold, with check's K and per-operation floor and this precision's unit
    roundoff), in a body's run too, and whose error falls within `limit` once every comparison and
    step is decided as fp64 decides it (_decisions): the jump was all of it. An error of the
    arithmetic beside the jump (a cancellation) keeps the sample a violation, and so does a NaN or
    Inf where fp64 is finite (its error is not finite)."""
    beyond = np.isfinite(per_sample) & (per_sample > limit)
    if not beyond.any() or not any(_decides(node) for node in program.fragment.nodes()):
        return beyond & False
    prepared = prepare_inputs(program, "fragment", _rounded(inputs, precision))
    ref, ref_seen = _decisions(program.fragment, prepared, "fp64", n)
    low, low_seen = _decisions(program.fragment, prepared, precision, n)
    with np.errstate(invalid="ignore", over="ignore"):  # operands that overflowed: never near, see below
        near = beyond & _near(program, precision, n, ref, low, ref_seen, low_seen)
    if not near.any():
        return near
    forced, _ = _decisions(program.fragment, prepared, precision, n, decide=ref_seen)
    errors = np.zeros(n)
    for out in program.fragment.outputs:
        if out.node.type.is_float:
            errors = np.maximum(errors, _errors(_per_sample(forced[id(out.node)], n),
                                                _per_sample(ref[id(out.node)], n))[1])
    return near & (errors <= limit)


def evaluate(program: Program, case: Case, precision: str, limit: float | None = None) -> CaseResult:
    """One case in one precision; `limit` (default MAX_ERR's) is the bound beyond which a sample
    near a threshold is set apart (threshold_jumps)."""
    limit = MAX_ERR[precision] if limit is None else limit
    low, ref, n = run_case(program, case.inputs, precision)
    nan, inf, abs_err, rel_err, per_sample = output_errors(program.fragment, low, ref, n, precision)
    worst = int(np.argmax(per_sample)) if n else 0
    op, amp = attribute(program.fragment, low, ref, n, precision, worst)
    in_domain = precision not in case.out_of_domain
    noisy = degenerate_samples(program, case.inputs, precision, low, ref, n)
    apart = threshold_jumps(program, case.inputs, precision, n, per_sample, limit) & ~noisy
    conditioned = float(per_sample[~noisy & ~apart].max(initial=0.0))
    result = CaseResult(case.name, precision, nan, inf, abs_err, rel_err, op, amp, in_domain, case.note,
                        ill_conditioned=int(noisy.sum()), conditioned_err=conditioned,
                        near_threshold=int(apart.sum()))
    result.explanation = explain(result, case)
    return result


def explain(result: CaseResult, case: Case) -> str:
    limit = FP32_TARGET if result.precision == "fp32" else FP16_EXPLAIN
    if not (result.nan or result.inf or result.max_abs_err > limit):
        return ""
    parts = []
    if not result.in_domain:
        parts.append(f"outside {result.precision}'s domain: {case.out_of_domain[result.precision]}")
    if case.note:
        parts.append(case.note)
    if result.ill_conditioned:
        parts.append(f"{result.ill_conditioned} samples degenerate or ill-conditioned (a guard clamps, or their fp64 "
                     f"colour moves by more than {limit:g} when inputs and ops move by two {result.precision} roundings); "
                     f"the others err at most {result.conditioned_err:.3g}")
    if result.near_threshold:
        parts.append(f"{result.near_threshold} samples near a threshold (a comparison within {result.precision} "
                     f"rounding of it took the other side), set apart")
    if math.isinf(result.amplification):
        parts.append(result.worst_op)
    else:
        u = PRECISIONS[result.precision].unit_roundoff
        parts.append(f"{result.worst_op} turns its operands' error into {result.amplification:.3g}x more "
                     f"({result.precision} carries a unit roundoff of {u:.2g})")
    return "; ".join(parts)


# ----- the search ----------------------------------------------------------------------------------

@dataclass
class SearchResult:
    precision: str
    score: float  # the largest colour error found; inf: a NaN or Inf
    inputs: dict[str, list]
    worst_op: str
    evaluations: int
    near_threshold: int = 0  # inputs tried that were set apart, near a threshold (threshold_jumps)
    input_near_threshold: bool = False  # the input shown is one of them: not a violation

    def as_dict(self) -> dict:
        return {"precision": self.precision, "max_abs_err": None if math.isinf(self.score) else self.score,
                "nan_or_inf": math.isinf(self.score), "worst_op": self.worst_op, "input": self.inputs,
                "evaluations": self.evaluations, "near_threshold": self.near_threshold,
                "input_near_threshold": self.input_near_threshold}


class _Space:
    """The search's parameter space for a fragment stage's user inputs: per-sample parameters
    (varyings, and each candidate's own texel through a 1-row texture) and per-batch uniforms."""

    def __init__(self, program: Program, precision: str, limit: float):
        self.limit = limit
        self.near_threshold = 0  # candidates set apart by threshold_jumps
        with in_trace_of(program):  # the domains the effect declared
            self._declare_space(program, precision)

    def _declare_space(self, program: Program, precision: str) -> None:
        self.program = program
        self.precision = precision
        self.nodes = user_inputs(program, "fragment")
        self.max_length = min(1e6, PRECISIONS[precision].max_vector_length(1) * 0.99)
        self.min_length = 1e-4 if precision == "fp16" else 1e-30
        self.sample_params = []  # (name, kind, width)
        self.uniform_params = []
        self.length_cap: dict[str, float] = {}
        uv = next((n for n in program.fragment.inputs  # the texture coordinate, as the effect declares it
                   if n.attr[0] == "varying" and input_domain(n).kind == "texcoord"), None)
        # one texel per candidate only works where every fetch reads exactly at uv
        self.texel_per_sample = uv is not None and all(
            n.args[1] is uv for n in program.fragment.nodes() if n.op in TEXTURE_OPS)
        # inputs the search does not move: ints, bools, arrays and structs, drawn once from their domains
        self.fixed: dict[str, object] = {}
        self.fixed_per_sample: list[tuple[str, object]] = []
        fixed_rng = np.random.default_rng(len(self.nodes))
        for node in self.nodes:
            d = input_domain(node)
            role = node.attr[0]
            if not (node.type.is_float or node.type.is_texture):
                if role in PER_SAMPLE:
                    self.fixed_per_sample.append((node.attr[1], d))
                else:
                    self.fixed[node.attr[1]] = random_value(d, 1, fixed_rng)
            elif role == "texture" and not self.texel_per_sample:
                self.uniform_params.append((node.attr[1], d, 4))
            elif role == "texture":
                self.sample_params.append((node.attr[1], "texel", 4))
            elif role == "varying" and d.interpolated_vector:
                self.sample_params.append((node.attr[1], "vector", d.type.size + 1))
                if math.isfinite(d.high):
                    self.length_cap[node.attr[1]] = d.high
            elif role in PER_SAMPLE:  # f.frag_coord and f.front_facing vary per sample too
                self.sample_params.append((node.attr[1], "plain", d.type.size))
            elif not node.type.is_matrix:
                self.uniform_params.append((node.attr[1], d, node.type.size))
        self.per_sample_names = {name for name, kind, _ in self.sample_params if kind != "texel"} | {"uv"} \
            | {name for name, _ in self.fixed_per_sample}
        self.uv_driven = "uv" in {node.attr[1] for node in self.nodes}

    def random_samples(self, rng, k):
        cols = []
        for name, kind, width in self.sample_params:
            if kind == "vector":
                cols.append(rng.normal(size=(k, width - 1)))
                cols.append(rng.uniform(math.log(self.min_length), math.log(self.max_length), size=(k, 1)))
            elif kind == "texel":
                cols.append(rng.uniform(0, 1, size=(k, 4)))
            else:
                cols.append(rng.uniform(0, 1, size=(k, width)))
        return np.concatenate(cols, axis=1)

    def random_uniforms(self, rng):
        out = []
        for name, d, size in self.uniform_params:
            lo, hi = (d.low, d.high) if math.isfinite(d.low) and math.isfinite(d.high) else d.typical
            out.append(rng.uniform(lo, hi, size=size))
        return out

    def clip_uniforms(self, values):
        out = []
        for (name, d, size), v in zip(self.uniform_params, values):
            lo, hi = (d.low, d.high) if math.isfinite(d.low) and math.isfinite(d.high) else d.typical
            out.append(np.clip(v, lo, hi))
        return out

    def inputs(self, params: np.ndarray, uniforms) -> dict[str, object]:
        k = params.shape[0]
        out: dict[str, object] = {}
        col = 0
        for name, kind, width in self.sample_params:
            p = params[:, col:col + width]
            col += width
            if kind == "vector":
                direction = p[:, :-1] / np.maximum(np.linalg.norm(p[:, :-1], axis=1, keepdims=True), 1e-300)
                cap = min(self.max_length, self.length_cap.get(name, math.inf))
                length = np.exp(np.clip(p[:, -1:], math.log(self.min_length), math.log(cap)))
                out[name] = direction * length
            elif kind == "texel":
                out[name] = np.clip(p, 0, 1)[None, :, :]  # (1, k, 4): candidate j reads texel j
            else:
                out[name] = np.clip(p, 0, 1)
        if self.uv_driven and self.texel_per_sample:  # uv at texel centres: candidate j reads texel j
            out["uv"] = np.stack([(np.arange(k) + 0.5) / k, np.full(k, 0.5)], axis=1)
        for name, d in self.fixed_per_sample:
            out[name] = random_value(d, k, np.random.default_rng(k))
        out.update(self.fixed)
        for (name, d, size), v in zip(self.uniform_params, uniforms):
            if d.type.is_texture:
                out[name] = np.broadcast_to(np.asarray(v, dtype=np.float64), (1, 1, 4)).copy()
            else:
                out[name] = np.float64(v[0]) if size == 1 else np.asarray(v, dtype=np.float64)
        return out

    def scores(self, inputs) -> np.ndarray:
        """Each candidate's colour error (inf: NaN or Inf); 0 where the sample is degenerate or
        ill-conditioned, or beyond the bound near a threshold, so the search looks for error the
        arithmetic could have avoided."""
        low, ref, n = run_case(self.program, inputs, self.precision)
        errors = output_errors(self.program.fragment, low, ref, n, self.precision)[4]
        noisy = degenerate_samples(self.program, inputs, self.precision, low, ref, n)
        apart = threshold_jumps(self.program, inputs, self.precision, n, errors, self.limit) & ~noisy
        self.near_threshold += int(apart.sum())
        return np.where((noisy | apart) & np.isfinite(errors), 0.0, errors)


def search(program: Program, precision: str, seed: int = 0, restarts: int = 6, steps: int = 12,
           batch: int = 32, limit: float | None = None) -> SearchResult:
    """Random restarts with local refinement (a shrinking Gaussian step around the best candidate),
    maximizing the colour error against fp64, or finding a NaN/Inf; deterministic for a seed.
    `limit` (default MAX_ERR's): beyond it a candidate near a threshold scores 0 (threshold_jumps)."""
    space = _Space(program, precision, MAX_ERR[precision] if limit is None else limit)
    rng = np.random.default_rng([seed, 7, LOW_PRECISIONS.index(precision)])
    best_score, best_inputs, evaluations = -1.0, None, 0
    for _ in range(restarts):
        params = space.random_samples(rng, batch)
        uniforms = space.random_uniforms(rng)
        scores = space.scores(space.inputs(params, uniforms))
        evaluations += batch
        i = int(np.argmax(scores))
        centre, score, sigma = params[i], float(scores[i]), 0.5
        for step in range(steps):
            if math.isinf(score):
                break
            children = centre + sigma * rng.normal(size=(batch, params.shape[1]))
            children[0] = centre
            trial = space.clip_uniforms([u + sigma * rng.normal(size=u.shape) * (1 + np.abs(u)) for u in uniforms]) \
                if step % 2 else uniforms
            scores = space.scores(space.inputs(children, trial))
            evaluations += batch
            i = int(np.argmax(scores))
            if scores[i] > score:
                centre, score, uniforms = children[i], float(scores[i]), trial
            else:
                sigma *= 0.6
        if score > best_score:
            best_score = score
            best_inputs = space.inputs(centre[None, :], uniforms)
        if math.isinf(best_score):
            break
    # the input alone, as reported: one 2x2 quad of it, so implicit texture levels are defined
    best_inputs = {k: (np.repeat(v, 4, axis=0) if k in space.per_sample_names else v) for k, v in best_inputs.items()}
    low, ref, n = run_case(program, best_inputs, precision)
    errors = output_errors(program.fragment, low, ref, n, precision)[4]
    best_score = float(errors[0])
    # every candidate scored 0 (degenerate or near a threshold): the input shown may be one set apart
    shown_near = bool(threshold_jumps(program, best_inputs, precision, n, errors, space.limit)[0])
    op, _ = attribute(program.fragment, low, ref, n, precision, 0)
    shown = {k: _shown(v, k in space.per_sample_names) for k, v in best_inputs.items()}
    return SearchResult(precision, best_score, shown, op, evaluations, space.near_threshold, shown_near)


def _shown(value, per_sample: bool):
    """An input as the report's JSON gives it: the first sample's components (all of a uniform's)
    as a flat list, an array as a list of its elements, a struct as {field: ...}."""
    if isinstance(value, Mapping):
        return {f: _shown(v, per_sample) for f, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_shown(v, per_sample) for v in value]
    arr = np.asarray(value)
    flat = (arr[:1] if per_sample else arr).reshape(-1)
    if arr.dtype.kind == "b":
        return [bool(x) for x in flat]
    if arr.dtype.kind in "iu":
        return [int(x) for x in flat]
    return [float(f"{x:.9g}") for x in flat]


# ----- guard costs per target ------------------------------------------------------------------------

def target_counts(program: Program) -> tuple[dict[str, dict[str, int]], dict[str, str]]:
    """{target: {stage: total}} for every backend that exists, and {target: why not} for the others."""
    counts, missing = {}, {}
    for target in backends.TARGETS:
        try:
            backend = backends.get_backend(target)
        except ImportError as err:
            missing[target] = f"backends/{target}.py not available ({err})"
            continue
        try:
            emitted = backend.emit(program)
        except Exception as err:  # a backend still being written: report, do not stop the report
            missing[target] = f"emit failed: {type(err).__name__}: {err}"
            continue
        counts[target] = {kind: code.counts.total for kind, code in emitted.stages.items()}
    return counts, missing


def guard_costs(effect, scene: Scene) -> dict:
    """Each guard's cost per target: the guarded stage's count with all guards minus without this one."""
    guards = guard_list(effect, scene)
    full, missing = target_counts(build_with_guards(effect, scene))
    none, _ = target_counts(build_with_guards(effect, scene, lambda found: []))
    rows = []
    for g in guards:
        without, _ = target_counts(build_with_guards(effect, scene, lambda found, key=g.key: [
            f for f in found if f.key != key]))
        cost = {t: full[t][g.stage] - without[t][g.stage] for t in full if t in without}
        rows.append({"op": g.op, "where": g.where, "stage": g.stage, "reason": g.reason, "cost": cost})
    total = {t: sum(full[t].values()) - sum(none[t].values()) for t in full if t in none}
    return {"guards": rows, "total_cost": total, "counts_with": full, "counts_without": none,
            "unavailable": missing}


# ----- the drivers at the extremes (item 4 of issue 6) --------------------------------------------------

def run_cases_on_drivers(program: Program, cases: Iterable[Case], targets: Iterable[str]) -> list[dict]:
    """The same cases through each target's real driver (shadeonce.check's runners), compared
    with the interpreter in fp32: where one gives NaN or Inf and the other does not, and the
    largest difference where both are finite. In-domain cases only; fp16 has no driver here."""
    from backends import get_backend

    from .check import DRIVERS, driver_outputs
    from .stage_values import Layout

    emitted = {t: get_backend(t).emit(program) for t in targets}
    layout = Layout.of(program.fragment)
    mipmapped = mipmapped_textures(program.fragment)
    rows = []
    for case in cases:
        if "fp32" in case.out_of_domain:
            continue
        inputs = prepare_inputs(program, "fragment", case.inputs)
        n = len(next(v for k, v in case.inputs.items() if np.ndim(v) == 2))
        ref = layout.stack(interp_evaluate(program.fragment, inputs, "fp32", n=n), n)
        for target, code in emitted.items():
            got = layout.stack(driver_outputs(DRIVERS[target](code, inputs, n, mipmapped, {}), layout, n), n)
            bad_driver = ~np.isfinite(got)
            bad_interp = ~np.isfinite(ref)
            both = ~bad_driver & ~bad_interp
            rows.append({"case": case.name, "target": target,
                         "driver_nan": int(np.isnan(got).sum()), "driver_inf": int(np.isinf(got).sum()),
                         "interp_nonfinite": int(bad_interp.sum()),
                         "disagree_nonfinite": int((bad_driver != bad_interp).sum()),
                         "max_abs_diff": _round(float(np.max(np.abs(got - ref)[both]))) if both.any() else None})
    return rows


# ----- the report --------------------------------------------------------------------------------------

def _round(x: float) -> float:
    return float(f"{x:.6g}")


def stability_report(effect, scene: Scene, seed: int = 0, search_restarts: int = 6, costs: bool = True,
                     max_err: Mapping[str, float] = MAX_ERR) -> dict:
    """The whole report; `max_err` per precision is the bound beyond which a sample near a threshold
    is set apart (the command passes its --max-err and --max-err-fp16)."""
    guarded = build_with_guards(effect, scene)
    unguarded = build_with_guards(effect, scene, lambda found: [])
    cases = fixed_cases(unguarded, seed)
    report = {"effect": guarded.name, "scene": guarded.scene, "seed": seed}
    searches = {}
    for name, program in (("", guarded), ("unguarded_", unguarded)):
        with in_trace_of(program):  # the ops' lines are where this program's trace made them
            rows = []
            for case in cases:
                for precision in LOW_PRECISIONS:
                    row = evaluate(program, case, precision, max_err[precision]).as_dict()
                    for k in ("max_abs_err", "max_rel_err", "amplification", "conditioned_err"):
                        row[k] = None if math.isinf(row[k]) else _round(row[k])
                    rows.append(row)
            report[name + "cases"] = rows
            searches[name + "search"] = [search(program, p, seed, restarts=search_restarts,
                                                limit=max_err[p]).as_dict() for p in LOW_PRECISIONS]
    for key, found in searches.items():
        for row in found:
            if row["max_abs_err"] is not None:
                row["max_abs_err"] = _round(row["max_abs_err"])
        report[key] = found
    if costs:
        report.update(guard_costs(effect, scene))
    else:
        report["guards"] = [{"op": g.op, "where": g.where, "stage": g.stage, "reason": g.reason, "cost": {}}
                            for g in guard_list(effect, scene)]
    report["summary"] = summary(report)
    return report


def summary(report: dict) -> dict:
    def totals(rows, precision):
        mine = [r for r in rows if r["precision"] == precision]
        inside = [r for r in mine if r["in_domain"]]
        return {"nan": sum(r["nan"] for r in mine), "inf": sum(r["inf"] for r in mine),
                "in_domain_nan": sum(r["nan"] for r in inside), "in_domain_inf": sum(r["inf"] for r in inside),
                "in_domain_max_abs_err": max((r["max_abs_err"] or 0.0 for r in inside), default=0.0),
                "in_domain_near_threshold": sum(r["near_threshold"] for r in inside)}
    return {key: {p: totals(report[key], p) for p in LOW_PRECISIONS} for key in ("cases", "unguarded_cases")}


def table_text(report: dict) -> str:
    lines = [f"stability of {report['effect']}, scene {report['scene']} (seed {report['seed']}); errors are "
             f"colour errors against fp64 on the same rounded inputs"]
    for key, title in (("unguarded_cases", "without guards"), ("cases", "with guards (default)")):
        lines += ["", f"{title}:"]
        header = ("case", "prec", "nan", "inf", "max_abs", "max_rel", "domain", "near", "worst op")
        rows = [header]
        for r in report[key]:
            rows.append((r["name"], r["precision"], str(r["nan"]), str(r["inf"]), _num(r["max_abs_err"]),
                         _num(r["max_rel_err"]), "in" if r["in_domain"] else "out", str(r["near_threshold"]),
                         r["worst_op"]))
        widths = [max(len(row[i]) for row in rows) for i in range(len(header) - 1)]
        for row in rows:
            lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(row, widths)) + "  " + row[-1])
        explained = [r for r in report[key] if r["explanation"]]
        if explained and key == "cases":
            lines += ["", "explained:"]
            lines += [f"  {r['name']} ({r['precision']}): {r['explanation']}" for r in explained]
        near = [r for r in report[key] if r["near_threshold"]]
        if near:
            lines += ["", f"near a threshold ({title}): samples beyond the bound where a comparison or step lies "
                          f"within the precision's rounding of its threshold and took the other side than fp64, "
                          f"and erred within the bound once decided as fp64 decides; set apart, not violations:"]
            lines += [f"  {r['name']} ({r['precision']}): {r['near_threshold']} samples" for r in near]
    for key, title in (("unguarded_search", "search without guards"), ("search", "search with guards")):
        lines += ["", f"{title}:"]
        for r in report[key]:
            found = "NaN/Inf" if r["nan_or_inf"] else f"max abs err {_num(r['max_abs_err'])}"
            if r["input_near_threshold"]:
                found += " (near a threshold: set apart)"
            near = f", {r['near_threshold']} set apart near a threshold" if r["near_threshold"] else ""
            lines.append(f"  {r['precision']}: {found} after {r['evaluations']} inputs{near}; {r['worst_op']}")
            lines.append(f"    input: {json.dumps(r['input'], sort_keys=True)}")
    lines += ["", "guards:"]
    for g in report["guards"]:
        cost = ", ".join(f"{t} +{c}" for t, c in g["cost"].items()) or "no backend counted"
        lines.append(f"  {g['stage']} {g['op']} at {g['where']}: {cost}; {g['reason']}")
    if report.get("total_cost"):
        lines.append("  total: " + ", ".join(f"{t} +{c}" for t, c in report["total_cost"].items()))
    for t, why in report.get("unavailable", {}).items():
        lines.append(f"  {t}: {why}")
    s = report["summary"]
    lines += ["", "summary (in-domain NaN / Inf / max abs err):"]
    for key in ("unguarded_cases", "cases"):
        for p, v in s[key].items():
            lines.append(f"  {key} {p}: {v['in_domain_nan']} / {v['in_domain_inf']} / {_num(v['in_domain_max_abs_err'])}"
                         f"   (all cases: {v['nan']} NaN, {v['inf']} Inf)")
    return "\n".join(lines) + "\n"


def _num(x) -> str:
    return "-" if x is None else f"{x:.3g}"


# ----- the command ------------------------------------------------------------------------------------

def add_arguments(parser) -> None:
    from . import compile as compiler

    compiler.add_effect_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random cases and the search (default 0)")
    parser.add_argument("--drivers", action="store_true",
                        help="also run the in-domain fixed cases on every target's real driver")
    parser.add_argument("--max-err", type=float, default=FP32_TARGET, metavar="E",
                        help=f"exit 1 when an in-domain fp32 colour error (fixed cases and search, guards as the "
                             f"scene says) exceeds E (default {FP32_TARGET:g}); any in-domain NaN or Inf exits 1 too")
    parser.add_argument("--max-err-fp16", type=float, default=FP16_MAX_ERR, metavar="E",
                        help=f"the same bound for fp16 (default {FP16_MAX_ERR:g})")


def violations(report: dict, max_err: Mapping[str, float], guards: bool = True) -> list[str]:
    """Why the report fails: an in-domain case or search result of the program as built (guards on,
    or off where the scene says `guards = false`) with NaN or Inf, or a colour error above
    max_err[precision] on a sample that is neither degenerate, ill-conditioned nor near a threshold
    (threshold_jumps, judged at the bounds the report was made with); one line each."""
    found = []
    prefix = "" if guards else "unguarded_"
    for r in report[prefix + "cases"]:
        if not r["in_domain"]:
            continue
        limit = max_err[r["precision"]]
        if r["nan"] or r["inf"]:
            found.append(f"{r['precision']} case {r['name']!r}: {r['nan']} NaN, {r['inf']} Inf; {r['worst_op']}")
        # the bound is on the samples the arithmetic can get right: not where a guard clamped or
        # the fp64 colour is ill-conditioned (CaseResult.conditioned_err)
        elif r["conditioned_err"] is not None and r["conditioned_err"] > limit:
            found.append(f"{r['precision']} case {r['name']!r}: colour error {r['conditioned_err']:.3g} > {limit:g} "
                         f"on a well-conditioned sample; {r['worst_op']}")
    for r in report[prefix + "search"]:
        limit = max_err[r["precision"]]
        if r["nan_or_inf"]:
            found.append(f"{r['precision']} search: NaN or Inf at {json.dumps(r['input'], sort_keys=True)}; "
                         f"{r['worst_op']}")
        elif r["max_abs_err"] > limit and not r.get("input_near_threshold"):
            found.append(f"{r['precision']} search: colour error {r['max_abs_err']:.3g} > {limit:g} at "
                         f"{json.dumps(r['input'], sort_keys=True)}; {r['worst_op']}")
    return found


def run(args) -> int:
    from . import compile as compiler
    from dsl import DSLError

    for name, limit in (("--max-err", args.max_err), ("--max-err-fp16", args.max_err_fp16)):
        if not limit > 0 or not math.isfinite(limit):
            raise compiler.UserError(f"{name} {limit:g}: accepted is a positive finite number")
    limits = {"fp32": args.max_err, "fp16": args.max_err_fp16}
    effect = compiler.load_effect(args.effect)
    scene = compiler.load_scene_arg(args.scene, effect)
    try:
        report = stability_report(effect, scene, seed=args.seed, max_err=limits)
        if args.drivers:
            from backends import TARGETS
            program = build_with_guards(effect, scene)
            report["drivers"] = run_cases_on_drivers(program, fixed_cases(program, args.seed), TARGETS)
    except DSLError as err:
        raise compiler.UserError(str(err)) from None
    failed = violations(report, limits, scene.guards)
    report["verdict"] = {"ok": not failed, "max_err": limits, "violations": failed}
    if args.json:
        print(json.dumps(report, indent=2, allow_nan=False))
    else:
        print(table_text(report), end="")
    for line in failed:
        sys.stderr.write(f"stability: {report['effect']} ({report['scene']}): {line}\n")
    return 1 if failed else 0
