"""The rewrite engine: rules keyed by op name, applied bottom-up to a fixed point.

A rule is a function Node -> Node | None (None: does not apply). The engine rebuilds each node
from its rewritten operands, then applies its op's rules (and the "*" rules) until none fires;
a node a rule returns is itself rewritten first, so rules may build unsimplified nodes.
"""
from __future__ import annotations

from typing import Callable, Iterable, Mapping

from ..ir import Node, Program, Region, Stage, regions, with_regions
from ..ops import REGION_OPS
from ..trace import give_name, in_trace_of, name_of

Rule = Callable[[Node], "Node | None"]
Rules = Mapping[str, Iterable[Rule]]

_MAX_STEPS = 200  # rules that do not terminate are a bug; this turns a hang into an error


class Rewriter:
    def __init__(self, rules: Rules):
        self.rules = {op: tuple(rs) for op, rs in rules.items()}
        self.memo: dict[int, tuple[Node, Node]] = {}
        self._for_op: dict[str, tuple[Rule, ...]] = {}  # an op's rules, then the "*" rules

    def _rules_of(self, op: str) -> tuple[Rule, ...]:
        rules = self._for_op.get(op)
        if rules is None:
            rules = self._for_op[op] = self.rules.get(op, ()) + self.rules.get("*", ())
        return rules

    def __call__(self, node: Node) -> Node:
        memo = self.memo
        hit = memo.get(id(node))
        if hit is not None and hit[0] is node:
            return hit[1]
        args = []
        for a in node.args:  # operands are mostly rewritten already (bottom-up): look them up here
            done = memo.get(id(a))
            args.append(done[1] if done is not None and done[0] is a else self(a))
        result = node.with_args(tuple(args))
        if node.op in REGION_OPS:  # the bodies are rewritten by the same rules; their params stay
            result = with_regions(result, tuple(Region(r.params, tuple(self(x) for x in r.results))
                                                for r in regions(node)))
        for _ in range(_MAX_STEPS):
            for rule in self._rules_of(result.op):
                new = rule(result)
                if new is not None and new is not result:
                    if new.type != result.type:
                        raise AssertionError(f"rule {rule.__name__} changed {result.type} to {new.type}")
                    result = self(new)
                    break
            else:
                break
        else:
            raise RuntimeError(f"rewrite rules did not reach a fixed point at {node!r}")
        name = name_of(node)
        if name is not None:
            give_name(result, name)
        self.memo[id(node)] = (node, result)
        self.memo[id(result)] = (result, result)
        return result

    def stage(self, stage: Stage) -> Stage:
        for node in stage.nodes():  # bottom-up keeps recursion shallow
            self(node)
        return stage.with_nodes(self(o.node) for o in stage.outputs)


def rewrite_program(program: Program, rules: Rules) -> Program:
    from dataclasses import replace

    rewriter = Rewriter(rules)
    with in_trace_of(program):
        return replace(program, vertex=rewriter.stage(program.vertex), fragment=rewriter.stage(program.fragment))
