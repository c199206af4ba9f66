"""Dead-code elimination across both stages.

Nodes are reachable or not by construction; what this pass removes are declarations: inputs
no output depends on, varyings the fragment stage does not read (then whatever fed only
them in the vertex stage), and derived uniforms no stage reads. Each removal is recorded in the
program's notes.
"""
from __future__ import annotations

from dataclasses import replace

from ..ir import Program, Stage, topological


def _prune_inputs(stage: Stage, removed: list[tuple[str, object]]) -> Stage:
    used = stage.used_inputs()
    kept = {id(node) for node in used}  # a set: an effect may declare hundreds of inputs
    removed += [(stage.kind, node) for node in stage.inputs if id(node) not in kept]
    return replace(stage, inputs=tuple(used))


def dce(program: Program) -> Program:
    removed: list[tuple[str, object]] = []
    notes = list(program.notes)
    fragment = _prune_inputs(program.fragment, removed)
    read = {n.attr[1] for n in fragment.inputs_of("varying")}
    kept = []
    for out in program.vertex.outputs:
        if out.role == "varying" and out.name not in read:
            notes.append(f"vertex: varying {out.name} is not read by the fragment stage")
            continue
        kept.append(out)
    vertex = _prune_inputs(replace(program.vertex, outputs=tuple(kept)), removed)
    # a derived uniform that no stage reads any more (one a larger hoisted expression took in) is
    # not computed on the host either
    live = {n.attr[1] for stage in (vertex, fragment) for n in stage.inputs_of("uniform")}
    derived = tuple((name, expression) for name, expression in program.derived if name in live)
    host: dict[str, list[str]] = {}  # user uniform -> the derived uniforms computed from it
    for derived_name, expression in derived:
        for node in topological([expression]):
            if node.is_input:
                host.setdefault(node.attr[1], []).append(derived_name)
    for kind, node in removed:
        role, name = node.attr
        if name in host:
            notes.append(f"{kind}: {role} {name} is read only on the host, by {', '.join(host[name])}")
        else:
            notes.append(f"{kind}: {role} {name} no longer affects any output")
    return replace(program, vertex=vertex, fragment=fragment, derived=derived, notes=tuple(notes))
