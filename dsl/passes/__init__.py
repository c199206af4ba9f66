"""Passes: pure functions Program -> Program, one per file, and the standard pipeline."""
from __future__ import annotations

from ..ir import Program, validate
from .dce import dce
from .fold import fold
from .preshade import preshade
from .simplify import simplify
from .specialize import specialize

PIPELINE = (("fold", fold), ("simplify", simplify), ("preshade", preshade), ("dce", dce))


def optimize(program: Program, check: bool = False) -> Program:
    """Fold, simplify and drop dead declarations; with check, validate the IR after every pass."""
    for _name, run in PIPELINE:
        program = run(program)
        if check:
            validate(program)
    return program


__all__ = ["optimize", "fold", "simplify", "preshade", "dce", "specialize", "PIPELINE"]
