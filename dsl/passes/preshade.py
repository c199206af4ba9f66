"""Preshaders: work that depends only on uniforms leaves the shader and is done once on the host.

As the D3D effect framework's preshaders did, every maximal subexpression of a stage that reads
only uniforms and constants, and costs an operation, becomes a derived uniform `so_preN`. The
program records each one's expression over the user's uniforms (`Program.derived`); the
reflection file describes it, and `dsl.interp.prepare_inputs` computes it from the user's values.
"""
from __future__ import annotations

from dataclasses import replace

from ..ir import Node, Program, Stage, expression_text, input_node
from ..ops import AGGREGATE_OPS, DERIVATIVE_OPS, REGION_OPS, TEXTURE_OPS
from .rewrite import Rewriter

NOT_ON_HOST = REGION_OPS | AGGREGATE_OPS | {"param"}
FREE = frozenset({"input", "const", "swizzle", "construct"})
PREFIX = "so_pre"


def _uniform_only(stage: Stage) -> dict[int, bool]:
    flags: dict[int, bool] = {}
    for node in stage.nodes():
        if node.is_input:
            flags[id(node)] = node.attr[0] == "uniform" and node.type.is_float
        elif node.is_const:
            flags[id(node)] = True
        elif node.op in TEXTURE_OPS or node.op in DERIVATIVE_OPS or node.op in NOT_ON_HOST \
                or not (node.type.is_float or node.type.is_bool):
            # the host code (shadeonce.hostcode) computes float expressions without control flow
            flags[id(node)] = False
        else:
            flags[id(node)] = all(flags[id(a)] for a in node.args)
    return flags


def _hoisted(stage: Stage) -> list[Node]:
    """Uniform-only nodes that cost an op and feed something that is not uniform-only."""
    flags = _uniform_only(stage)
    roots: list[Node] = []
    seen: set[int] = set()

    def consider(node: Node) -> None:
        if flags[id(node)] and node.op not in FREE and id(node) not in seen and not node.type.is_bool:
            seen.add(id(node))
            roots.append(node)

    for node in stage.nodes():
        if not flags[id(node)]:
            for a in node.args:
                consider(a)
    for out in stage.outputs:
        consider(out.node)
    return roots


def _reciprocal_rule(flags: dict[int, bool]):
    def rule(node: Node) -> Node | None:
        # x / u with u uniform-only: the host computes 1 / u, the shader multiplies
        if node.op == "div" and node.type.is_float and not flags.get(id(node.args[0]), False) \
                and flags.get(id(node.args[1]), False):
            rcp = Node.make("rcp", (node.args[1],), None, None, node.loc)
            flags[id(rcp)] = True
            return Node.make("mul", (node.args[0], rcp), None, None, node.loc)
        return None
    return rule


def _divisions_to_reciprocals(stage: Stage) -> Stage:
    flags = _uniform_only(stage)
    if not any(n.op == "div" for n in stage.nodes()):
        return stage
    return Rewriter({"div": [_reciprocal_rule(flags)]}).stage(stage)


def preshade(program: Program) -> Program:
    program = replace(program, vertex=_divisions_to_reciprocals(program.vertex),
                      fragment=_divisions_to_reciprocals(program.fragment))
    derived: dict[int, tuple[str, Node]] = {id(n): (name, n) for name, n in program.derived}
    stages = {}
    for stage in program.stages:
        table: dict[int, Node] = {}
        for node in _hoisted(stage):
            if id(node) not in derived:
                derived[id(node)] = (f"{PREFIX}{len(derived)}", node)
            name = derived[id(node)][0]
            table[id(node)] = input_node("uniform", name, node.type, node.loc)
        if not table:
            stages[stage.kind] = stage
            continue
        rewriter = Rewriter({"*": [lambda n: table.get(id(n))]})
        new = rewriter.stage(stage)
        stages[stage.kind] = replace(new, inputs=stage.inputs + tuple(table.values()))
    before = {(name, id(node)) for name, node in program.derived}  # a set: one look-up per derived uniform
    notes = tuple(f"{name} = {expression_text(node)} is computed once on the host" for name, node in derived.values()
                  if (name, id(node)) not in before)
    return replace(program, vertex=stages["vertex"], fragment=stages["fragment"],
                   derived=tuple(derived.values()), notes=program.notes + notes)
