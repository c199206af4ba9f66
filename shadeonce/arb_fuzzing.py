"""The arb target's differential check on the grown language (benchmarks/arb_language_fuzz.py and
tests/test_arb_language.py): a language recipe of dsl/fuzz.py emitted as ARB assembly, read back
by the text evaluator and compared with the interpreter in fp64.

A sample is compared where the interpreter's fp32 and fp64 agree, shadeonce/fuzzing.py calls it
well conditioned (no operand near a jump, such as a float-to-int conversion near an integer or a
comparison of nearly equal values, where ARB's RCP-based division may fall on the other side), and
no float-to-int conversion meets a value that is not finite (undefined in every target: the
interpreter makes it 0, ARB's FLR keeps the NaN).
"""
from __future__ import annotations

import numpy as np

from backends import get_backend
from backends.common import BackendError
from backends.readback import evaluate_stage_text
from dsl import fuzz
from dsl.host import prepare_inputs, user_input_names
from dsl.interp import evaluate, evaluate_node_values
from dsl.pipeline import build

from .fuzzing import ARB_RTOL, N, SCENE, well_conditioned


def defined(stage, inputs) -> np.ndarray:
    """Samples where every float-to-int conversion reads a finite value."""
    values = evaluate_node_values(stage, inputs, "fp64", n=N)
    ok = np.ones(N, dtype=bool)
    for node in stage.nodes():
        if node.op in ("to_int", "to_uint") and node.args[0].type.is_float and id(node.args[0]) in values:
            for c in values[id(node.args[0])]:
                ok &= np.broadcast_to(np.isfinite(np.asarray(c, dtype=np.float64)), (N,))
    return ok


def check_arb_language(recipe, seed: int, validate: bool = False) -> str:
    """"agrees", "refused: <words>", or raises AssertionError with what differs."""
    effect = fuzz.recipe_effect(recipe, derivatives=False, levels=False, extra=False, bool_selects=seed % 3 == 0)
    program = build(effect, SCENE)
    given = fuzz.random_inputs(seed, N)
    inputs = prepare_inputs(program, "fragment", {k: given[k] for k in user_input_names(program, "fragment")})
    backend = get_backend("arb")
    try:
        emitted = backend.emit(program)
    except BackendError as err:
        return f"refused: {err}"
    if validate:
        backend.validate(emitted, "fuzz")
    got = evaluate_stage_text("arb", emitted, "fragment", inputs, n=N)
    want64 = evaluate(program.fragment, inputs, "fp64", n=N)
    want32 = evaluate(program.fragment, inputs, "fp32", n=N)
    mask = defined(program.fragment, inputs) & well_conditioned(program.fragment, inputs)
    for name, w in want64.items():
        w = w.astype(np.float64)
        g, w32 = got[name].astype(np.float64), want32[name].astype(np.float64)
        with np.errstate(invalid="ignore"):
            where = mask & np.isfinite(w).all(1) & (np.abs(w32 - w) <= 1e-4 * (1 + np.abs(w))).all(1)
            close = np.abs(g[where] - w[where]) <= ARB_RTOL * (1.0 + np.abs(w[where]))
        assert close.all(), (f"arb differs from the interpreter on {name}: {g[where][~close][:4]} instead of "
                             f"{w[where][~close][:4]}\n{emitted.stages['fragment'].text}")
    return "agrees"
