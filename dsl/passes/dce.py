"""Dead-code elimination across both stages.

Nodes are reachable or not by construction; what this pass removes are declarations: inputs
no output depends on, and varyings the fragment stage does not read (then whatever fed only
them in the vertex stage). Each removal is recorded in the program's notes.
"""
from __future__ import annotations

from dataclasses import replace

from ..ir import Program, Stage, topological


def _prune_inputs(stage: Stage, notes: list[str], host: dict[str, list[str]]) -> Stage:
    used = stage.used_inputs()
    kept = {id(node) for node in used}  # a set: an effect may declare hundreds of inputs
    for node in stage.inputs:
        if id(node) not in kept:
            name = node.attr[1]
            if name in host:
                notes.append(f"{stage.kind}: {node.attr[0]} {name} is read only on the host, by {', '.join(host[name])}")
            else:
                notes.append(f"{stage.kind}: {node.attr[0]} {name} no longer affects any output")
    return replace(stage, inputs=tuple(used))


def dce(program: Program) -> Program:
    notes = list(program.notes)
    host: dict[str, list[str]] = {}  # user uniform -> the derived uniforms computed from it
    for derived_name, expression in program.derived:
        for node in topological([expression]):
            if node.is_input:
                host.setdefault(node.attr[1], []).append(derived_name)
    fragment = _prune_inputs(program.fragment, notes, host)
    read = {n.attr[1] for n in fragment.inputs_of("varying")}
    kept = []
    for out in program.vertex.outputs:
        if out.role == "varying" and out.name not in read:
            notes.append(f"vertex: varying {out.name} is not read by the fragment stage")
            continue
        kept.append(out)
    vertex = _prune_inputs(replace(program.vertex, outputs=tuple(kept)), notes, host)
    return replace(program, vertex=vertex, fragment=fragment, notes=tuple(notes))
