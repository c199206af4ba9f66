"""Specialization: the uniforms a scene fixes under [constants] become constants.

Folding and DCE then carry the constants through the program and drop what they make dead.
"""
from __future__ import annotations

from dataclasses import replace

from ..ir import Node, Program, const
from ..scene import Scene, SceneError
from .rewrite import rewrite_program


def _constant_node(node: Node, value, scene: Scene) -> Node:
    t = node.type
    values = value if isinstance(value, tuple) else (value,)
    if t.is_scalar and len(values) == 1 or len(values) == t.size:
        return const(values if len(values) == t.size else values[0], t, node.loc)
    raise SceneError(f"{scene.source}: [constants] {node.attr[1]}: uniform {node.attr[1]} is a {t.name}, "
                     f"which takes {'a number' if t.size == 1 else f'an array of {t.size} numbers'}")


def specialize(program: Program, scene: Scene) -> Program:
    constants = scene.constant_map
    uniforms = {n.attr[1]: n for s in program.stages for n in s.inputs if n.attr[0] == "uniform"}
    for name in constants:
        if name not in uniforms:
            raise SceneError(f"{scene.source}: [constants] {name}: the effect has no uniform {name}; "
                             f"its uniforms: {', '.join(sorted(uniforms)) or 'none'}")
    if not constants:
        return program
    table = {id(uniforms[name]): _constant_node(uniforms[name], value, scene) for name, value in constants.items()}

    def substitute(node: Node) -> Node | None:
        return table.get(id(node))

    program = rewrite_program(program, {"input": [substitute]})
    notes = [f"uniform {name} fixed to {value} by [constants]" for name, value in sorted(constants.items())]
    return replace(program, notes=program.notes + tuple(notes))
