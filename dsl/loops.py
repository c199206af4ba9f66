"""What a stage's loops cost in IR operations: for each `for` and `while` region node, the
operations one iteration runs and the trip count where it is known (a `for` whose bounds are
constants), for `shadeonce count` (docs/counts.md).

An iteration's operations are the nodes its body (and a while loop's test) computes: those that
depend on the region's own parameters, as the interpreter places them (dsl/interp.py). What the
body reads without depending on its parameters is computed once, outside, and is not counted
per iteration; a loop nested in the body is reported on its own.
"""
from __future__ import annotations

from .ir import Stage, param_dependence, regions
from .ops import TEXTURE_OPS

FREE_OPS = frozenset({"input", "const", "swizzle", "construct", "param", "get"})  # no work of their own
LOOP_OPS = ("for", "while")


def loop_counts(stage: Stage) -> list[dict]:
    """[{"loop": "for" | "while", "line", "alu_per_iteration", "tex_per_iteration", "trip_count"
    (None unless known), "trip": how it is known or why not}] in the stage's order."""
    nodes = stage.nodes()
    deps = param_dependence(nodes)
    out = []
    for holder in nodes:
        if holder.op not in LOOP_OPS:
            continue
        own = {id(p) for r in regions(holder) for p in r.params}
        allowed = own | deps[id(holder)]
        members = [n for n in nodes if n.op not in FREE_OPS and n.op not in LOOP_OPS and deps[id(n)]
                   and not deps[id(n)].isdisjoint(own) and deps[id(n)] <= allowed]
        tex = sum(1 for n in members if n.op in TEXTURE_OPS)
        row = {"loop": holder.op, "line": holder.loc or "", "alu_per_iteration": len(members) - tex,
               "tex_per_iteration": tex, "trip_count": None}
        if holder.op == "for":
            low, high = holder.args[:2]
            if low.is_const and high.is_const:
                row["trip_count"] = max(0, int(high.attr[0]) - int(low.attr[0]))
                row["trip"] = "constant bounds"
            else:
                row["trip"] = "traced bound"
        else:
            row["trip"] = "data-dependent exit"
        out.append(row)
    return out
