"""Benchmark: trace + specialize + optimize (dsl.pipeline.build) and emit GLSL for the flagship, warm.

Prints the median of 20 runs of each phase in milliseconds beside the 20 ms target of issue 2.
The GLSL figure is the writer alone (`emit(..., spirv_counts=False)`); glslangValidator and
spirv-opt are separate processes and are not part of compiling. When backends/glsl.py is not
importable the script says so and times the DSL phases only.

    .venv/bin/python benchmarks/compile.py [--runs 20]
"""
from __future__ import annotations

import argparse
import runpy
import statistics
import time
from pathlib import Path

from dsl.pipeline import build

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
TARGET_MS = 20.0


def median_ms(runs: int, work) -> float:
    work()  # warm: imports, templates and caches are loaded once
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    args = parser.parse_args()

    effect = runpy.run_path(str(FLAGSHIP))["effect"]
    scene = effect.default_scene
    try:
        from backends import get_backend

        glsl = get_backend("glsl")
        missing = None
    except Exception as err:  # the GLSL backend is written by another part of the project
        glsl, missing = None, f"{type(err).__name__}: {err}"

    def trace():
        return effect.trace(scene)

    def trace_optimize():
        return build(effect, scene)  # trace, specialize, optimize: what every command starts from

    def everything():
        program = trace_optimize()
        return glsl.emit(program, spirv_counts=False) if glsl is not None else program

    rows = [("trace", median_ms(args.runs, trace)), ("trace + optimize", median_ms(args.runs, trace_optimize))]
    if glsl is not None:
        rows.append(("trace + optimize + emit GLSL", median_ms(args.runs, everything)))
    print(f"flagship effect, default scene, warm, median of {args.runs} runs (target {TARGET_MS:.0f} ms)")
    for label, ms in rows:
        verdict = "meets" if ms <= TARGET_MS else "misses"
        print(f"  {label:30s} {ms:7.2f} ms   {verdict} the target")
    if missing is not None:
        print(f"  emit GLSL: not timed, backends.glsl is not importable ({missing})")


if __name__ == "__main__":
    main()
