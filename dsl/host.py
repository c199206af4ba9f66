"""The host's side of a program: the inputs a user supplies, and the derived uniforms computed from them.

A stage's declared inputs may include derived uniforms (`so_preN`, see passes/preshade.py) and
may lack user uniforms that only feed them. `user_inputs` lists what a user gives for a stage;
`prepare_inputs` turns those into exactly what the stage reads, computing derived uniforms in
float64 with the interpreter, as an engine's host code would once per draw.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from .interp import InterpError, evaluate
from .ir import Node, Output, Program, Stage, topological


def _derived_map(program: Program) -> dict[str, Node]:
    return dict(program.derived)


def _host_inputs(program: Program, names: list[str]) -> list[Node]:
    derived = _derived_map(program)
    seen: dict[str, Node] = {}
    for name in names:
        for node in topological([derived[name]]):
            if node.is_input:
                seen.setdefault(node.attr[1], node)
    return list(seen.values())


def user_inputs(program: Program, kind: str) -> list[Node]:
    """The inputs a user supplies for stage `kind`: its own inputs, with derived uniforms replaced
    by the user uniforms they are computed from, in a stable order."""
    stage = program.stage(kind)
    derived = _derived_map(program)
    direct = [n for n in stage.inputs if n.attr[1] not in derived]
    host = _host_inputs(program, [n.attr[1] for n in stage.inputs if n.attr[1] in derived])
    names = {n.attr[1] for n in direct}
    return direct + [n for n in host if n.attr[1] not in names]


def user_input_names(program: Program, kind: str) -> list[str]:
    return [n.attr[1] for n in user_inputs(program, kind)]


def prepare_inputs(program: Program, kind: str, given: Mapping[str, object]) -> dict[str, object]:
    """From the user's inputs for stage `kind`, the exact inputs the stage reads."""
    expected = user_input_names(program, kind)
    missing = [k for k in expected if k not in given]
    unknown = [k for k in given if k not in expected]
    if missing or unknown:
        parts = ([f"missing {', '.join(missing)}"] if missing else []) + \
                ([f"unknown {', '.join(unknown)}"] if unknown else [])
        raise InterpError(f"{'; '.join(parts)}; the {kind} stage expects exactly: {', '.join(expected)}")
    stage = program.stage(kind)
    derived = _derived_map(program)
    out = {n.attr[1]: given[n.attr[1]] for n in stage.inputs if n.attr[1] not in derived}
    for node in stage.inputs:
        name = node.attr[1]
        if name in derived:
            out[name] = derived_value(program, name, given)
    return out


def derived_value(program: Program, name: str, given: Mapping[str, object]) -> np.ndarray:
    """One derived uniform's value, in float64, shaped as its type (() or (k,))."""
    expression = _derived_map(program)[name]
    inputs = _host_inputs(program, [name])
    probe = Stage("fragment", tuple(inputs), (Output(name, "color", expression),))
    value = evaluate(probe, {n.attr[1]: given[n.attr[1]] for n in inputs}, "fp64", n=1)[name][0]
    if expression.type.is_matrix:  # components are column by column; a uniform is given [row][column]
        rows = expression.type.shape[0]
        return value.reshape(rows, rows).T.copy()
    # a scalar keeps its kind: float64, or the int, uint or bool it is
    return value.reshape(expression.type.shape) if expression.type.shape else value[0]
