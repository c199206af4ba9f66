"""Differential fuzzing in the spirit of GraphicsFuzz (Donaldson et al., OOPSLA 2017): one random
well-typed program (dsl/fuzz.py) through all four targets, their validators and the parsed-text
evaluator, checked against the interpreter. tests/test_fuzz.py runs a bounded number of programs,
benchmarks/fuzz.py thousands.

The C-like texts run the IR's ops in the IR's order, so in fp32 they must agree with the fp32
interpreter to the bit (NaN where it has NaN). The ARB text is the lowered program (RCP for
division, CMP for select, SGE for step, ...), so it is compared with the fp64 interpreter, within
a relative tolerance, on the samples where every value is finite and no value sits within the
tolerance of a discontinuity (floor, fract, step, sign, a comparison) or a guarded singularity.
"""
from __future__ import annotations

import numpy as np

from backends import get_backend
from backends.common import BackendError
from backends.readback import evaluate_stage_text
from dsl import fuzz
from dsl.host import prepare_inputs, user_input_names
from dsl.interp import evaluate, evaluate_node_values
from dsl.ops import LEAVES, OPS
from dsl.pipeline import build
from dsl.scene import Scene

N = 64
SCENE = Scene(name="random", constants=())
ARB_RTOL = 2e-3
_DISCONTINUOUS = {"floor", "fract", "step", "sign", "lt", "le", "gt", "ge", "eq", "ne"}


def well_conditioned(stage, inputs) -> np.ndarray:
    """Samples where every fp64 value is finite and no operand sits near a jump or a singularity."""
    values = evaluate_node_values(stage, inputs, "fp64", n=N)
    ok = np.ones(N, dtype=bool)

    def near(x, at, scale=1.0):
        return np.abs(x - at) <= ARB_RTOL * 8 * (scale + np.abs(x))

    for node in stage.nodes():
        if node.type.is_aggregate or any(a.type.is_aggregate for a in node.args):
            continue  # an aggregate's members are checked where they are made
        comps = values.get(id(node))
        if isinstance(comps, tuple):
            for c in comps:
                c = np.asarray(c)
                if c.dtype.kind == "f":
                    ok &= np.broadcast_to(np.isfinite(c) & (np.abs(c) < 1e6), (N,))
        if node.op in LEAVES or node.op not in OPS:
            continue
        args = [values.get(id(a)) for a in node.args]
        if any(not isinstance(a, tuple) for a in args):
            continue
        arrays = [[np.asarray(c, dtype=np.float64) for c in a] for a in args]
        if node.op in ("floor", "fract") or node.op in ("to_int", "to_uint") and node.args[0].type.is_float:
            for c in arrays[0]:
                ok &= np.broadcast_to(~near(c, np.round(c)), (N,))
        elif node.op == "sign":
            for c in arrays[0]:
                ok &= np.broadcast_to(~near(c, 0.0), (N,))
        elif node.op in _DISCONTINUOUS:
            a, b = arrays
            for i in range(max(len(a), len(b))):
                x, y = a[i if len(a) > 1 else 0], b[i if len(b) > 1 else 0]
                ok &= np.broadcast_to(~near(x - y, 0.0, 1.0 + np.abs(y)), (N,))
        elif node.op in ("div", "rcp", "rsqrt", "log2", "pow", "sqrt", "normalize"):
            for c in arrays[-1] if node.op in ("div", "rcp") else arrays[0]:
                ok &= np.broadcast_to(np.abs(c) > 1e-2, (N,))
        elif node.op in ("smoothstep", "clamp"):
            lo, hi = arrays[0], arrays[1]
            for i in range(max(len(lo), len(hi))):
                gap = hi[i if len(hi) > 1 else 0] - lo[i if len(lo) > 1 else 0]
                ok &= np.broadcast_to(np.abs(gap) > 1e-2, (N,))
    # texture levels and derivatives couple the four samples of a 2x2 quad
    return np.repeat(ok.reshape(-1, 4).all(axis=1), 4)


def check_program(recipe, seed: int, validate: bool = False) -> dict:
    """Run one recipe through every target; returns {target: "agrees" | "refused: ..."}.
    Odd seeds leave out derivatives and explicit levels, so the ARB target can take part; every
    third seed draws selects of bools too."""
    arb_friendly = bool(seed % 2)
    effect = fuzz.recipe_effect(recipe, derivatives=not arb_friendly, levels=not arb_friendly, extra=not arb_friendly,
                                bool_selects=seed % 3 == 0)
    program = build(effect, SCENE)
    given = fuzz.random_inputs(seed, N)
    inputs = prepare_inputs(program, "fragment", {k: given[k] for k in user_input_names(program, "fragment")})
    want32 = evaluate(program.fragment, inputs, "fp32", n=N)
    want64 = evaluate(program.fragment, inputs, "fp64", n=N)
    outcome = {}
    for target in ("glsl", "hlsl", "wgsl", "arb"):
        backend = get_backend(target)
        try:
            emitted = backend.emit(program) if target == "arb" else backend.emit(program, spirv_counts=False)
        except BackendError as err:
            # the ARB target has no derivatives or explicit levels, and a program may exceed its limits
            assert target == "arb" and ("has no" in str(err) or "exceed" in str(err) or "cannot" in str(err)
                                         or "lod" in str(err).lower() or "colour output" in str(err)
                                         or "must be a comparison" in str(err)), f"{target} refused: {err}"
            outcome[target] = f"refused: {err}"
            continue
        if validate:
            backend.validate(emitted, "fuzz")
        got = evaluate_stage_text(target, emitted, "fragment", inputs, n=N)
        for name in want32:
            if target != "arb":
                same = np.array_equal(got[name], want32[name], equal_nan=True)
                assert same, (f"{target} text differs from the interpreter on {name}:\n"
                              f"{emitted.stages['fragment'].text}")
            else:
                where = well_conditioned(program.fragment, inputs)
                g, w = got[name][where].astype(np.float64), want64[name][where]
                close = np.abs(g - w) <= ARB_RTOL * (1.0 + np.abs(w))
                assert close.all(), (f"arb text differs from the interpreter on {name}: {g[~close][:4]} "
                                     f"instead of {w[~close][:4]}\n{emitted.stages['fragment'].text}")
        outcome[target] = "agrees"
    return outcome
