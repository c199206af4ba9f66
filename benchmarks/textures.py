"""Benchmark: what sampling costs in the interpreter per texture kind and sampler state, beside
its fast path (a default 2D texture, bilinear and repeating: the flagship's case) measured in the
same run, as ratios; and how far llvmpipe's level of detail strays from GL's exact
log2(rho) when the level is computed (gradients, implicit): llvmpipe takes 0.5 * log2(rho^2)
with a piecewise-linear log2, which GL allows, so linear blends between levels differ there.

    .venv/bin/python benchmarks/textures.py [--samples 262144] [--runs 5]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from browser import median_seconds as seconds  # noqa: E402  (benchmarks/, this script's folder)
from dsl.interp import TextureData, evaluate  # noqa: E402
from dsl.pipeline import build  # noqa: E402
from texture_effects import TEXEL_SHAPES, checker, sampling  # noqa: E402

CASES = [("2d", None, "repeat", "plain"), ("2d", "nearest", "clamp", "plain"), ("2d", "linear", "border", "plain"),
         ("2d", "linear_mipmap_linear", "mirror", "lod"), ("2d", "linear_mipmap_linear", "repeat", "grad"),
         ("cube", "linear", "clamp", "plain"), ("3d", "linear", "repeat", "plain"),
         ("2d_array", "linear", "repeat", "plain"), ("2d_shadow", "linear", "clamp", "plain")]


def sampling_costs(samples: int, runs: int) -> None:
    rng = np.random.default_rng(0)
    coords = rng.uniform(-1.0, 2.0, (samples, 4))
    rows = []
    for kind, filter, wrap, how in CASES:
        effect = sampling(kind, filter, wrap, how=how)
        program = build(effect)
        inputs = {"coord": coords, "probe": checker(TEXEL_SHAPES[kind], rng)}
        if how == "grad":
            inputs["footprint"] = np.float64(0.3)
        evaluate(program.fragment, inputs)  # warm: plans, mip chains
        rows.append((f"{kind} {filter or 'default'} {wrap} {how}", seconds(runs, lambda: evaluate(program.fragment,
                                                                                                    inputs))))
    base = rows[0][1]
    print(f"interpreter, {samples} samples, median of {runs} (fp32):")
    for name, t in rows:
        print(f"  {name:42s} {t * 1e3:8.1f} ms  {t / base:5.2f}x the default 2D texture")


def llvmpipe_lambda() -> None:
    from backends import get_backend
    from backends.run_gl import run_glsl_fragment

    program = build(sampling("2d", None, "repeat", how="grad"))
    code = get_backend("glsl").emit(program, spirv_counts=False).stages["fragment"]
    tex = TextureData("probe", np.zeros((8, 8, 4)), True)
    tex.levels = [np.full(level.shape, k / 3.0) for k, level in enumerate(tex.levels)]  # red = level / 3
    footprints = np.exp2(np.linspace(-3.0, 0.0, 97))  # rho = 8 * footprint: lambda from 0 to 3
    exact = 3.0 + np.log2(footprints)
    got = np.array([run_glsl_fragment(code.text, code.bindings, {"coord": np.full((4, 4), 0.3), "probe": tex,
                                                                  "footprint": np.float64(f)}, 4, {"probe"})[0, 0] * 3
                    for f in footprints])
    fast = 0.5 * np.array([_piecewise_log2(8.0 * f * 8.0 * f) for f in footprints])
    print("llvmpipe's level of detail for texture_grad (lambda 0..3, 97 footprints):")
    print(f"  |llvmpipe - log2(rho)|: max {np.abs(got - exact).max():.4f}, mean {np.abs(got - exact).mean():.4f}")
    print(f"  |llvmpipe - 0.5 * piecewise-linear log2(rho^2)|: max {np.abs(got - fast).max():.2e}")


def _piecewise_log2(x: float) -> float:
    exponent = np.floor(np.log2(x))
    return exponent + x / 2.0 ** exponent - 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=262144)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    sampling_costs(args.samples, args.runs)
    llvmpipe_lambda()


if __name__ == "__main__":
    main()
