"""Benchmark: what reading back the discard mask costs each driver harness. The same discarding
stage (tests/test_driver_discard.py's four-channel effect) is run through check's runner of each
driver without the mask (colours only: the path of a stage that cannot discard) and with it (a
stencil attachment written by every kept fragment and read back), in the same run; the figure is
the ratio of the two medians.

    .venv/bin/python benchmarks/discard_mask.py [--samples 100000] [--runs 5]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from browser import median_seconds  # noqa: E402  (benchmarks/, this script's folder)
from dsl import DEFAULT_SCENE  # noqa: E402
from dsl.interp import mipmapped_textures  # noqa: E402
from dsl.pipeline import build  # noqa: E402
from shadeonce.check import DRIVERS  # noqa: E402
from test_driver_discard import RGBA, _emit  # noqa: E402

ROUTES = ("glsl", "glsl_es", "arb", "wgsl", "hlsl", "hlsl_gl", "glsl_vk")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args(argv)
    program = build(RGBA, DEFAULT_SCENE)
    rng = np.random.default_rng(0)
    n = args.samples
    inputs = {"uv": rng.uniform(-1.0, 1.0, (n, 2)), "cutoff": 0.125}
    mipmapped = mipmapped_textures(program.fragment)
    print(f"{n} samples of {RGBA.name}, median of {args.runs} runs of check's runner")
    print(f"  {'driver':10s} {'colours':>10s} {'and mask':>10s}  ratio")
    for route in ROUTES:
        target = "hlsl" if route.startswith("hlsl") else route
        emitted = _emit(program, target)
        notes = {"wgpu_refused": "measured on GL"} if route == "hlsl_gl" else {}

        def run(discard: bool):
            return DRIVERS[target](emitted, inputs, n, mipmapped, notes, every_output=True, discard=discard)

        run(True)  # warm: compiles, the device, glslang's SPIR-V kept in notes
        plain = median_seconds(args.runs, lambda: run(False))
        masked = median_seconds(args.runs, lambda: run(True))
        print(f"  {route:10s} {plain * 1e3:8.1f} ms {masked * 1e3:8.1f} ms  {masked / plain:5.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
