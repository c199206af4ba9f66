"""Benchmark: the NumPy interpreter on the flagship fragment stage against hand-written NumPy.

Both run the same formula (DESIGN.md's fragment stage, default scene) on the same 1,000,000
fragments in fp32, in this process, and the script prints fragments per second for each, the
ratio, and the largest difference between their colours (so a fast but wrong run shows).

    .venv/bin/python benchmarks/interp.py [--fragments N] [--repeat R]
"""
from __future__ import annotations

import argparse
import runpy
import time
from pathlib import Path

import numpy as np

import dsl
from dsl.interp import evaluate
from dsl.pipeline import build

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"


def make_inputs(n: int, seed: int = 1) -> dict[str, np.ndarray]:
    """Random fragments: directions anywhere above the surface, a plausible normal map."""
    rng = np.random.default_rng(seed)
    normals = rng.normal(size=(256, 256, 3))
    normals[..., 2] = np.abs(normals[..., 2]) + 0.5
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    normal_map = np.concatenate([normals * 0.5 + 0.5, np.ones((256, 256, 1))], axis=2)
    view_ts = rng.normal(size=(n, 3))
    view_ts[:, 2] = np.abs(view_ts[:, 2]) + 1e-3
    light_ts = rng.normal(size=(n, 3))
    light_ts[:, 2] = np.abs(light_ts[:, 2])
    return {
        "uv": rng.uniform(-1.0, 2.0, size=(n, 2)).astype(np.float32),
        "view_ts": view_ts.astype(np.float32),
        "light_ts": light_ts.astype(np.float32),
        "normal_map": normal_map,
        "albedo_map": rng.uniform(size=(256, 256, 4)),
        "strength": np.array(0.8),
        "ambient": np.array([0.1, 0.12, 0.15]),
        "light_color": np.array([1.0, 0.9, 0.8]),
    }


def sample(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear, repeat wrapping, texel (i, j) centred at ((j + 0.5) / W, (i + 0.5) / H)."""
    h, w, _ = texture.shape
    x = uv[:, 0] * w - 0.5
    y = uv[:, 1] * h - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]
    j0 = x0.astype(np.int64) % w
    i0 = y0.astype(np.int64) % h
    j1 = (j0 + 1) % w
    i1 = (i0 + 1) % h
    top = texture[i0, j0] * (1 - fx) + texture[i0, j1] * fx
    bottom = texture[i1, j0] * (1 - fx) + texture[i1, j1] * fx
    return top * (1 - fy) + bottom * fy


def hand_written(inputs: dict[str, np.ndarray]) -> np.ndarray:
    """The note's formula with (N, 3) arrays, as one would write it by hand in fp32."""
    f32 = np.float32
    normal_map = inputs["normal_map"].astype(f32)
    albedo_map = inputs["albedo_map"].astype(f32)
    strength = f32(inputs["strength"])
    ambient = inputs["ambient"].astype(f32)
    light_color = inputs["light_color"].astype(f32)
    uv = inputs["uv"]
    flat_normal = np.array([0.0, 0.0, 1.0], dtype=f32)

    view = inputs["view_ts"] / np.linalg.norm(inputs["view_ts"], axis=1, keepdims=True)
    light = inputs["light_ts"] / np.linalg.norm(inputs["light_ts"], axis=1, keepdims=True)
    n = sample(normal_map, uv)[:, :3] * f32(2) - f32(1)
    scale = np.clip(1 - np.abs(view @ flat_normal), 0, 1)
    light_proj = light - flat_normal * (light @ flat_normal)[:, None]
    perturb = (strength * scale * np.sum(view * light, axis=1))[:, None] * light_proj
    perturbed = n + perturb
    perturbed /= np.linalg.norm(perturbed, axis=1, keepdims=True)
    diffuse = np.maximum(np.sum(perturbed * light, axis=1), 0)
    albedo = sample(albedo_map, uv)
    lit = albedo[:, :3] * (ambient + light_color * diffuse[:, None])
    return np.concatenate([lit, albedo[:, 3:]], axis=1)


def best_of(repeat: int, run) -> tuple[float, object]:
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - start)
    return best, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fragments", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=5, help="runs of each; the fastest counts")
    args = parser.parse_args()

    effect = runpy.run_path(str(FLAGSHIP))["effect"]
    stage = build(effect, effect.default_scene).fragment
    inputs = make_inputs(args.fragments)

    evaluate(stage, inputs, "fp32")  # warm: plans, mip chains and caches are built once
    hand_written(inputs)
    t_interp, ours = best_of(args.repeat, lambda: evaluate(stage, inputs, "fp32")["color"])
    t_hand, theirs = best_of(args.repeat, lambda: hand_written(inputs))
    diff = float(np.max(np.abs(ours.astype(np.float64) - theirs)))

    n = args.fragments
    print(f"flagship fragment stage, {n:,} fragments, fp32, best of {args.repeat}")
    print(f"  dsl.interp.evaluate     {n / t_interp / 1e6:8.2f} M fragments/s   ({t_interp * 1e3:7.1f} ms)")
    print(f"  hand-written NumPy      {n / t_hand / 1e6:8.2f} M fragments/s   ({t_hand * 1e3:7.1f} ms)")
    print(f"  ratio interp / hand     {t_hand / t_interp:8.2f}x   (target >= 1.0, aim 2.0)")
    print(f"  max |color difference|  {diff:.2e}")


if __name__ == "__main__":
    main()
