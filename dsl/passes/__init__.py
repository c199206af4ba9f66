"""Passes: pure functions Program -> Program, one per file, and the standard pipeline."""
from __future__ import annotations

from typing import Callable

from ..ir import Program, validate
from ..trace import in_trace_of
from .dce import dce
from .fold import fold
from .guards import Guard, apply_guards, find_guards, guard
from .preshade import preshade
from .simplify import simplify
from .specialize import specialize

# guards come before preshade, so a clamp on a uniform-only value is hoisted to the host with it
PIPELINE = (("fold", fold), ("simplify", simplify), ("guards", guard), ("preshade", preshade), ("dce", dce))


def _choosing_guards(choose: Callable[[list[Guard]], list[Guard]]):
    def guard_pass(program: Program) -> Program:
        return apply_guards(program, choose(find_guards(program)))
    return guard_pass


def optimize(program: Program, check: bool = False,
             guards: bool | Callable[[list[Guard]], list[Guard]] = True, preshade: bool = True) -> Program:
    """Fold, simplify, guard, preshade and drop dead declarations; with check, validate the IR
    after every pass. guards=False leaves the dangerous ops unguarded (see passes/guards.py); a
    function instead applies the guards it picks from all those found (the stability report's
    with-and-without comparisons). preshade=False keeps every uniform-only computation in the
    shader, so its uniforms are exactly the user's."""
    with in_trace_of(program):
        for name, run in PIPELINE:
            if name == "preshade" and not preshade:
                continue
            if name == "guards" and guards is not True:
                if guards is False:
                    continue
                run = _choosing_guards(guards)
            program = run(program)
            if check:
                validate(program)
    return program


__all__ = ["optimize", "fold", "simplify", "guard", "preshade", "dce", "specialize", "PIPELINE"]
