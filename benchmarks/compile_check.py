"""Benchmark: `check --target hlsl` with the HLSL compiled once per check, beside the baseline that
compiles it again for every 32,768-sample batch (as check did before issue 14, with its pass-through vertex stage), in the same run.

Both runs compare the flagship's HLSL on the same samples with the driver; the table gives the
seconds, the glslangValidator/spirv-opt runs counted at backends.common's one door to them, and the
ratio to the baseline.

    .venv/bin/python benchmarks/compile_check.py [--samples 300000]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import backends.common as common  # noqa: E402
from backends import run_gl  # noqa: E402
from dsl.pipeline import build  # noqa: E402
from shadeonce import check  # noqa: E402
from shadeonce import compile as compiler  # noqa: E402


def _every_batch(notes, key, make):  # the baseline: nothing kept between batches
    return make()


def timed(samples: int, keep: bool) -> tuple[float, int, bool]:
    flagship = compiler.load_effect(str(compiler.FLAGSHIP))
    program = build(flagship, flagship.default_scene)
    emitted = compiler.emit_targets(program, ["hlsl"], validate=False, spirv_counts=False)
    runs = [0]
    tool = common.run_tool

    def counting(*args, **kwargs):
        runs[0] += 1
        return tool(*args, **kwargs)

    once, vertex = check._once, run_gl.compile_glsl_spirv
    common.run_tool = counting
    run_gl.compile_glsl_spirv.cache_clear()
    if not keep:
        check._once, run_gl.compile_glsl_spirv = _every_batch, vertex.__wrapped__
    try:
        start = time.perf_counter()
        report = check.compare(program, emitted, samples=samples, columns=("driver",))
        seconds = time.perf_counter() - start
    finally:
        common.run_tool, check._once, run_gl.compile_glsl_spirv = tool, once, vertex
    return seconds, runs[0], report.ok


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=300_000)
    args = parser.parse_args()
    base = timed(args.samples, keep=False)
    mine = timed(args.samples, keep=True)
    print(f"check --target hlsl (driver column), flagship, {args.samples} samples")
    print(f"  {'':28s} {'seconds':>8s} {'tool runs':>10s} {'agrees':>7s} {'ratio':>6s}")
    for label, (s, runs, ok) in (("compiled every batch (base)", base), ("compiled once", mine)):
        print(f"  {label:28s} {s:8.2f} {runs:10d} {str(ok):>7s} {s / base[0]:6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
