"""The clocks `shadeonce bench` could time a draw with, side by side in one run: the driver's timer
query, the process's CPU time and the wall clock, per target, for the flagship's default scene
and plain normal mapping (the reference of every ratio), each less the constant-colour baseline
measured with the same clock. It prints each clock's ns/fragment, spread and the ratio's spread,
so the choice bench makes (shadeonce/bench.py, choose_timer) can be checked on any machine.

    .venv/bin/python benchmarks/shading_timers.py [--targets glsl,wgsl,arb] [--repeats 5] [--queries 5]
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

from shadeonce import bench  # noqa: E402
from shadeonce import compile as compiler  # noqa: E402
from shadeonce.tradeoff import build_variant  # noqa: E402
from shadeonce.variants_catalog import BY_NAME, PLAIN  # noqa: E402

import backends  # noqa: E402


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", default="glsl,wgsl,arb")
    parser.add_argument("--repeats", type=int, default=bench.REPEATS)
    parser.add_argument("--queries", type=int, default=bench.QUERIES)
    parser.add_argument("--size", type=int, default=bench.SIZE)
    args = parser.parse_args(argv)
    settings = bench.pin_threads()
    effect = compiler.load_effect(str(compiler.FLAGSHIP))
    programs = {"default": compiler.build_program(effect, compiler.load_scene_arg(None)),
                PLAIN: build_variant(effect, BY_NAME[PLAIN])}
    print(f"LP_NUM_THREADS={settings['LP_NUM_THREADS']}, {args.size}x{args.size} target, {args.repeats} repeats of "
          f"the least of {args.queries} queries >= {bench.MIN_QUERY_MS:g} ms; ratio = default / {PLAIN}")
    print(f"{'target':6s} {'clock':5s} {'ns/fragment':>11s} {'spread':>7s} {'ratio':>6s} {'ratio spread':>12s}  timer")
    for target in args.targets.split(","):
        driver = bench.Driver(target, args.size, None)
        draws = {}
        for name, program in programs.items():
            draws[name] = driver.draw(backends.get_backend(target).emit(program), program, bench.bench_inputs(program))
        try:
            for method in ("time", "cpu", "wall"):
                if method == "time" and driver.query is None:
                    continue
                timed = bench.time_target(driver, draws, args.repeats, args.queries, method=method)
                row = bench.figures(timed, PLAIN)["default"]
                print(f"{target:6s} {method:5s} {row['ns_per_fragment']:11.3f} {row['spread']:7.1%} "
                      f"{row['ratio_to_reference']:6.3f} {row['ratio_spread']:12.1%}  {timed['timer'][:60]}")
        finally:
            for draw in draws.values():
                draw.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
