"""From an effect and a scene to the optimized Program that every backend starts from."""
from __future__ import annotations

from .effect import Effect
from .ir import Program
from .passes import optimize, specialize
from .scene import DEFAULT, Scene


def build(effect: Effect, scene: Scene = DEFAULT, check: bool = False, guards: bool = True) -> Program:
    """Trace, specialize to the scene's constants, fold, simplify, guard the ops the input domain
    makes dangerous (guards=False or the scene's `guards = false`: leave them), preshade (unless
    the scene says `preshade = false`) and drop dead code."""
    program = effect.trace(scene)
    return optimize(specialize(program, scene), check=check, guards=guards and scene.guards, preshade=scene.preshade)
