"""Benchmark: linear-blend skinning on the arb target, through relative addressing or by hand.

The port issue 10 describes kept each bone as a uniform of its own and chose among their products
with selects (`bones_k * p` for every bone, picked where the vertex's id equals k): the baseline.
The language's version reads `bones[ids[k]]` from one uniform array, which the ARB vertex program
addresses with ARL and `bones[A0.x + n]`. Prints, for each, the vertex program's instructions,
temporaries and parameters, the seconds to emit it (median of --runs) and the seconds Mesa's
ARB_vertex_program takes to run it on --vertices vertices, with each figure's ratio to the
baseline's, measured in the same run. Both are emitted without limits (the baseline's thousands of
instructions are past every limit) and checked against the interpreter on Mesa first.

    .venv/bin/python benchmarks/arb_skinning.py [--bones 100] [--vertices 20000] [--runs 3]
"""
from __future__ import annotations

import argparse
import re
import statistics
import time

import numpy as np

from backends import run_gl
from backends.arb import ArbBackend, fill_locals
from dsl import Effect, array, equal, int_, ivec4, mat4, select, vec2, vec3, vec4
from dsl.host import prepare_inputs
from dsl.interp import evaluate
from dsl.pipeline import build
from dsl.scene import Scene

BARE = Scene(constants=())


def _uv_fragment(f, scene):
    f.out("color", vec4(f.varying("uv", vec2), 0.0, 1.0))


def skinning(bones: int, by_hand: bool) -> Effect:
    def vertex(v, scene):
        position = vec4(v.attribute("position", vec3), 1.0)
        ids = v.attribute("bone_ids", ivec4)
        weights = v.attribute("weights", vec4)
        if by_hand:
            matrices = [v.uniform(f"bone{b}", mat4) for b in range(bones)]
        else:
            table = v.uniform("bones", array(mat4, bones))
        skinned = vec4(0.0, 0.0, 0.0, 0.0)
        for k in range(4):
            if by_hand:
                moved = matrices[0] * position
                for b in range(1, bones):
                    moved = select(equal(ids[k], int_(b)), matrices[b] * position, moved)
            else:
                moved = table[ids[k]] * position
            skinned = skinned + moved * weights[k]
        v.position(skinned)
        v.out("uv", skinned.xy)

    return Effect(f"skinning_{'by_hand' if by_hand else 'relative'}", vertex, _uv_fragment)


def inputs_for(program, bones: int, n: int, by_hand: bool) -> dict:
    rng = np.random.default_rng(1)
    matrices = rng.normal(size=(bones, 4, 4))
    given = {"position": rng.normal(size=(n, 3)), "bone_ids": rng.integers(0, bones, size=(n, 4)),
             "weights": rng.uniform(0, 1, size=(n, 4))}
    given.update({f"bone{b}": matrices[b] for b in range(bones)} if by_hand else {"bones": matrices})
    return prepare_inputs(program, "vertex", given)


def median_seconds(runs: int, work) -> tuple[float, object]:
    times, result = [], None
    for _ in range(runs):
        start = time.perf_counter()
        result = work()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bones", type=int, default=100)
    parser.add_argument("--vertices", type=int, default=20000)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args(argv)
    backend = ArbBackend()
    rows = {}
    for by_hand in (True, False):
        program = build(skinning(args.bones, by_hand), BARE)
        emit_s, emitted = median_seconds(args.runs, lambda: backend.emit_unlimited(program))
        code = emitted.stages["vertex"]
        inputs = inputs_for(program, args.bones, args.vertices, by_hand)
        attributes = {int(re.search(r"\[(\d+)\]", x["binding"]).group(1)): inputs[x["name"]]
                      for x in code.bindings["inputs"]}
        locals_ = fill_locals(code.bindings, inputs)
        run_s, got = median_seconds(args.runs, lambda: run_gl.run_arb_vertex(code.text, attributes, locals_,
                                                                             args.vertices))
        want = evaluate(program.vertex, inputs, "fp64")["position"]
        error = float(np.abs(got["result.position"] - want).max())
        if error > 1e-3 * max(1.0, float(np.abs(want).max())):
            raise SystemExit(f"{program.name}: Mesa differs from the interpreter by {error}")
        rows["by hand (baseline)" if by_hand else "relative addressing"] = (
            code.counts.total, code.counts.temporaries, code.counts.extra["parameters"], emit_s, run_s)
    base = rows["by hand (baseline)"]
    print(f"skinning, {args.bones} bones, {args.vertices} vertices, median of {args.runs}")
    print(f"{'version':<22} {'instructions':>12} {'ratio':>7} {'temps':>6} {'params':>7} {'emit s':>8} {'ratio':>7} "
          f"{'Mesa s':>8} {'ratio':>7}")
    for name, (total, temps, params, emit_s, run_s) in rows.items():
        print(f"{name:<22} {total:>12} {total / base[0]:>7.3f} {temps:>6} {params:>7} {emit_s:>8.3f} "
              f"{emit_s / base[3]:>7.3f} {run_s:>8.3f} {run_s / base[4]:>7.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
