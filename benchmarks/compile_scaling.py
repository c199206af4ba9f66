"""Benchmark: how every compile phase grows with the effect, as log-log slopes (target: at most 1.2).

Two sweeps, each phase timed warm (median of --repeats) at every size:
* size: a dependent chain of x*a+b steps (shadeonce.compile_bench.chain_effect) from 100 to
  100,000 IR nodes, and a chain of normalizes of the same node counts (each normalize is several
  nodes once guarded);
* lights: 1 to 64 diffuse lights, summed as they come (lights_effect) or all live at once
  (live_lights_effect, which makes the ARB allocator hold a register per few lights).
Small sizes get more repeats (up to 25), so that noise does not decide a slope.
Phases: trace, specialize, each pass of dsl.passes.PIPELINE, each target's emit (the writer alone;
ARB without its limits, so its growth past them is measured too). The baseline of each row is
its smallest size, measured in the same run: the table prints time per unit of size as a ratio
to it (1.0 everywhere is linear), then the least-squares slope of log time on log size over all
sizes and the slope between the two largest ("tail", where fixed costs no longer hide growth); both
must be at most 1.2. A phase
that fails at a size (e.g. RecursionError) says so in its cell.

    .venv/bin/python benchmarks/compile_scaling.py [--repeats 3] [--max-nodes 100000] [--sweep size,lights]
"""
from __future__ import annotations

import argparse
import math
import statistics
import sys
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from dsl.scene import Scene  # noqa: E402
from shadeonce import compile_bench  # noqa: E402

TARGETS = ["glsl", "hlsl", "wgsl", "arb"]
SLOPE_TARGET = 1.2
SCENE = Scene(name="bench", constants=())
LIGHTS = (compile_bench.lights_effect, compile_bench.live_lights_effect)


def slope(points: list[tuple[float, float]]) -> float:
    """Least-squares slope of log(seconds) on log(size)."""
    xs = [math.log(s) for s, _t in points]
    ys = [math.log(max(t, 1e-9)) for _s, t in points]
    mx, my = statistics.fmean(xs), statistics.fmean(ys)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sum((x - mx) ** 2 for x in xs)


def measure(make, sizes, repeats, size_of) -> tuple[dict, dict]:
    """{phase: {size: median seconds}} and {phase: {size: failure}} over the sweep."""
    medians: dict[str, dict[int, float]] = {}
    failures: dict[str, dict[int, str]] = {}
    for n in sizes:
        effect = make(n)
        size = size_of(n)
        # small effects take well under a millisecond a phase: more repeats, or noise decides the slope
        runs = max(repeats, min(25, 20_000 // max(size if make not in LIGHTS else 10 * size, 1)))
        try:
            times = compile_bench.phase_times(effect, SCENE, TARGETS, runs, limits=False)
        except Exception:  # a phase that fails: time the others, name the failures
            times, failed = _phases_until_failure(effect, runs)
            for phase, why in failed:
                failures.setdefault(phase, {})[size] = why
        for phase, values in times.items():
            medians.setdefault(phase, {})[size] = statistics.median(values)
        print(f"  measured {effect.name} ({size} {'nodes' if make not in LIGHTS else 'lights'})",
              file=sys.stderr)
    return medians, failures


def _phases_until_failure(effect, repeats):
    """The DSL phases alone, then each target on its own, so one failing writer hides nothing."""
    failed = []
    try:
        times = compile_bench.phase_times(effect, SCENE, [], repeats, limits=False)
    except Exception as err:  # noqa: BLE001 -- reported in the table
        return {}, [("trace", _why(err))]
    for target in TARGETS:
        try:
            got = compile_bench.phase_times(effect, SCENE, [target], repeats, limits=False)
        except Exception as err:  # noqa: BLE001 -- reported in the table
            failed.append((f"emit {target}", _why(err)))
            continue
        times[f"emit {target}"] = got[f"emit {target}"]
    return times, failed


def _why(err: BaseException) -> str:
    frame = traceback.extract_tb(err.__traceback__)[-1]
    return f"{type(err).__name__} ({Path(frame.filename).name}:{frame.lineno})"


def report(title: str, unit: str, medians: dict, failures: dict) -> list[tuple[str, float]]:
    sizes = sorted({s for row in medians.values() for s in row} | {s for row in failures.values() for s in row})
    print(f"\n{title}: time per {unit} as a ratio to the smallest size's (1.0 = linear), and the log-log slope")
    print(f"  {'phase':16s} {'ms at ' + str(sizes[0]):>12s} " + " ".join(f"{s:>9d}" for s in sizes)
          + f" {'slope':>7s} {'tail':>6s}  verdict")
    slopes = []
    for phase, row in medians.items():
        base = row.get(sizes[0])
        cells = []
        for s in sizes:
            if s in failures.get(phase, {}):
                cells.append(f"{'failed':>9s}")
            elif s in row and base:
                cells.append(f"{row[s] / s / (base / sizes[0]):9.2f}")
            else:
                cells.append(f"{'-':>9s}")
        points = sorted(row.items())
        k = slope(points) if len(points) >= 2 else float("nan")
        tail = slope(points[-2:]) if len(points) >= 2 else float("nan")
        verdict = "meets" if k <= SLOPE_TARGET and tail <= SLOPE_TARGET else "misses"
        if phase in failures:
            verdict += "; fails at " + ", ".join(f"{s}: {why}" for s, why in failures[phase].items())
        first = f"{base * 1e3:12.3f}" if base else f"{'-':>12s}"
        print(f"  {phase:16s} {first} " + " ".join(cells) + f" {k:7.2f} {tail:6.2f}  {verdict}")
        slopes.append((phase, max(k, tail)))
    for phase in failures:
        if phase not in medians:
            print(f"  {phase:16s} fails at " + ", ".join(f"{s}: {why}" for s, why in failures[phase].items()))
    return slopes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--max-nodes", type=int, default=100_000)
    parser.add_argument("--max-lights", type=int, default=64)
    parser.add_argument("--sweep", default="size,lights", help="size, lights or both")
    args = parser.parse_args()
    sweeps = set(args.sweep.split(","))
    print(f"compile phases, warm, median of at least {args.repeats} repeats; recursion limit {sys.getrecursionlimit()}")
    worst = []
    if "size" in sweeps:
        sizes = [n for n in (100, 1_000, 10_000, 100_000) if n <= args.max_nodes]
        m, f = measure(compile_bench.chain_effect, sizes, args.repeats, lambda n: n)
        worst += report("x*a+b chain", "node", m, f)
        # a normalize step is about 5 traced nodes before guards (add, dot, rsqrt, mul, ...)
        m, f = measure(lambda n: compile_bench.normalize_chain_effect(max(1, n // 5)), sizes, args.repeats, lambda n: n)
        worst += report("normalize chain", "node", m, f)
    if "lights" in sweeps:
        lights = [n for n in (1, 4, 16, 64) if n <= args.max_lights]
        m, f = measure(compile_bench.lights_effect, lights, args.repeats, lambda n: n)
        worst += report("lights", "light", m, f)
        m, f = measure(compile_bench.live_lights_effect, lights, args.repeats, lambda n: n)
        worst += report("lights, every term live at once", "light", m, f)
    if worst:
        phase, k = max(worst, key=lambda pk: pk[1] if not math.isnan(pk[1]) else -1)
        print(f"\nsteepest: {phase} at slope {k:.2f} (overall or tail; target <= {SLOPE_TARGET})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
