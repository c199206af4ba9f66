"""Passes: pure functions Program -> Program, one per file, and the standard pipeline."""
from __future__ import annotations

from ..ir import Program, validate
from ..trace import naming
from .dce import dce
from .fold import fold
from .guards import guard
from .preshade import preshade
from .simplify import simplify
from .specialize import specialize

# guards come before preshade, so a clamp on a uniform-only value is hoisted to the host with it
PIPELINE = (("fold", fold), ("simplify", simplify), ("guards", guard), ("preshade", preshade), ("dce", dce))


def optimize(program: Program, check: bool = False, guards: bool = True) -> Program:
    """Fold, simplify, guard, preshade and drop dead declarations; with check, validate the IR
    after every pass. guards=False leaves the dangerous ops unguarded (see passes/guards.py)."""
    with naming(program.names):
        for name, run in PIPELINE:
            if name == "guards" and not guards:
                continue
            program = run(program)
            if check:
                validate(program)
    return program


__all__ = ["optimize", "fold", "simplify", "guard", "preshade", "dce", "specialize", "PIPELINE"]
