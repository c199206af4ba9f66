"""Benchmark: the NumPy interpreter on the flagship fragment stage against hand-written NumPy.

All run the same formula (DESIGN.md's fragment stage, default scene) on the same 1,000,000
fragments (and 10,000, where per-call costs show) in fp32, in this process: a naive NumPy
version with (N, 3) arrays, and a tuned structure-of-arrays one (flat per-component arrays,
in-place operations, texture planes built once). The script prints fragments per second for
each, the ratios, and the largest difference between the colours (so a fast but wrong run shows).

    .venv/bin/python benchmarks/interp.py [--fragments N] [--repeat R]
"""
from __future__ import annotations

import argparse
import runpy
import time
from pathlib import Path

import numpy as np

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


class Planes:
    """A texture as four flat fp32 channel planes with a one-texel border copied from the
    opposite edges (repeat wrapping without a modulo per sample): built once, as a program that
    samples a texture many times would keep it."""

    def __init__(self, texture: np.ndarray):
        h, w, _ = texture.shape
        padded = np.concatenate([texture[-1:], texture, texture[:1]], axis=0)
        padded = np.concatenate([padded[:, -1:], padded, padded[:, :1]], axis=1)
        self.h, self.w = h, w
        self.channels = [np.ascontiguousarray(padded[:, :, c], dtype=np.float32).reshape(-1) for c in range(4)]

    def footprint(self, u: np.ndarray, v: np.ndarray):
        """The four texels of each bilinear footprint (flat indices into the padded planes) and
        their four weights, computed once for every channel and every texture of this size."""
        col = (u.astype(np.float64) % 1.0) * self.w - 0.5  # repeat, then texel centres at +0.5
        row = (v.astype(np.float64) % 1.0) * self.h - 0.5
        left, top = np.floor(col), np.floor(row)
        wx = (col - left).astype(np.float32)
        wy = (row - top).astype(np.float32)
        stride = self.w + 2
        first = ((top + 1) * stride + (left + 1)).astype(np.intp)  # +1: the border row and column
        ux, uy = np.float32(1) - wx, np.float32(1) - wy
        corners = (first, first + 1, first + stride, first + stride + 1)
        return corners, (ux * uy, wx * uy, ux * wy, wx * wy)

    def sample(self, footprint, channels: int) -> list[np.ndarray]:
        corners, weights = footprint
        out = []
        for plane in self.channels[:channels]:
            total = plane.take(corners[0])
            total *= weights[0]
            for corner, weight in zip(corners[1:], weights[1:]):
                texel = plane.take(corner)
                texel *= weight
                total += texel
            out.append(total)
        return out


def tuned_soa(inputs: dict[str, np.ndarray], normal_planes: Planes, albedo_planes: Planes) -> np.ndarray:
    """The optimized fragment stage (what `shadeonce emit` writes for the default scene) by hand,
    tuned: structure of arrays (one flat fp32 array per component), operations in place so few
    buffers are ever allocated, the two textures sharing one footprint, planes built beforehand."""
    f32 = np.float32
    uv = inputs["uv"]
    u, v = np.ascontiguousarray(uv[:, 0]), np.ascontiguousarray(uv[:, 1])
    foot = normal_planes.footprint(u, v)
    nx, ny, nz = normal_planes.sample(foot, 3)
    ar, ag, ab, aa = albedo_planes.sample(foot, 4) if albedo_planes.w == normal_planes.w and \
        albedo_planes.h == normal_planes.h else albedo_planes.sample(albedo_planes.footprint(u, v), 4)
    for c in (nx, ny, nz):
        c *= f32(2)
        c -= f32(1)
    vx, vy, vz = (np.ascontiguousarray(inputs["view_ts"][:, k]) for k in range(3))
    lx, ly, lz = (np.ascontiguousarray(inputs["light_ts"][:, k]) for k in range(3))
    eps = f32(6.103515625e-05)

    def rsqrt_length(x, y, z):
        r = x * x
        r += y * y
        r += z * z
        np.maximum(r, eps, out=r)
        np.sqrt(r, out=r)
        np.reciprocal(r, out=r)
        return r

    rv = rsqrt_length(vx, vy, vz)
    vx *= rv
    vy *= rv
    vz *= rv
    rl = rsqrt_length(lx, ly, lz)
    lx *= rl
    ly *= rl
    lz *= rl
    scale = np.abs(vz)  # 1 - |view.z|, times strength
    np.subtract(f32(1), scale, out=scale)
    scale *= f32(inputs["strength"])
    vl = vx * lx
    vl += vy * ly
    vl += vz * lz
    scale *= vl
    nx += scale * lx
    ny += scale * ly
    rn = rsqrt_length(nx, ny, nz)
    diffuse = nx * lx
    diffuse += ny * ly
    diffuse += nz * lz
    diffuse *= rn
    np.clip(diffuse, f32(0), f32(1), out=diffuse)
    ambient, light_color = inputs["ambient"].astype(f32), inputs["light_color"].astype(f32)
    color = np.empty((len(u), 4), dtype=f32)
    for k, channel in enumerate((ar, ag, ab)):
        lit = diffuse * light_color[k]
        lit += ambient[k]
        lit *= channel
        color[:, k] = lit
    color[:, 3] = aa
    return color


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
    parser.add_argument("--repeat", type=int, default=5, help="runs of each; the fastest counts (x20 below 1e5)")
    parser.add_argument("--also", type=int, nargs="*", default=[10_000], metavar="N",
                        help="further fragment counts to measure (default: 10000, where fixed costs show)")
    args = parser.parse_args()

    effect = runpy.run_path(str(FLAGSHIP))["effect"]
    stage = build(effect, effect.default_scene).fragment
    inputs = make_inputs(args.fragments)

    planes = Planes(inputs["normal_map"]), Planes(inputs["albedo_map"])
    for n in sorted({args.fragments, *args.also}):
        part = {k: (a[:n] if np.ndim(a) == 2 else a) for k, a in inputs.items()}
        repeat = args.repeat if n >= 100_000 else args.repeat * 20
        evaluate(stage, part, "fp32")  # warm: plans, mip chains and caches are built once
        hand_written(part)
        tuned_soa(part, *planes)
        t_interp, ours = best_of(repeat, lambda: evaluate(stage, part, "fp32")["color"])
        t_hand, theirs = best_of(repeat, lambda: hand_written(part))
        t_tuned, tuned = best_of(repeat, lambda: tuned_soa(part, *planes))
        diff = float(np.max(np.abs(ours.astype(np.float64) - theirs)))
        diff_tuned = float(np.max(np.abs(ours.astype(np.float64) - tuned)))
        print(f"flagship fragment stage, {n:,} fragments, fp32, best of {repeat}")
        print(f"  dsl.interp.evaluate     {n / t_interp / 1e6:8.2f} M fragments/s   ({t_interp * 1e3:8.2f} ms)")
        print(f"  hand-written NumPy      {n / t_hand / 1e6:8.2f} M fragments/s   ({t_hand * 1e3:8.2f} ms)")
        print(f"  tuned SoA NumPy         {n / t_tuned / 1e6:8.2f} M fragments/s   ({t_tuned * 1e3:8.2f} ms)")
        print(f"  ratio interp / hand     {t_hand / t_interp:8.2f}x   (target >= 1.0, aim 2.0)")
        print(f"  ratio interp / tuned    {t_tuned / t_interp:8.2f}x   (target >= 1.0)")
        print(f"  max |color difference|  {diff:.2e} (hand), {diff_tuned:.2e} (tuned)")


if __name__ == "__main__":
    main()
