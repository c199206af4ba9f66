"""Previews of the flagship effect, rendered with the NumPy interpreter: the note's beach.

A flat plane of sand (a normal map baked from a seeded random heightfield of grain and pitted
footprints) seen by a person-height camera under a low sun, once looking toward the sun and once
away from it. Each PNG shows plain normal mapping (strength 0) on the left and the view dependent
perturbation (strength 1) on the right; the note predicts the right half darker than the left
toward the sun and brighter away from it.

The plane is z = 0 with tangent +X and bitangent +Y, so tangent space is world space and the
per-pixel varyings are what the vertex stage would interpolate: uv from the hit point,
view_ts = eye - P, light_ts = sun - P. Only the fragment stage runs, through dsl.interp.

    python -m shadeonce.preview --out out
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.image  # noqa: E402  (after choosing the Agg backend)
import numpy as np  # noqa: E402

from dsl import Program  # noqa: E402
from dsl.host import prepare_inputs, user_input_names  # noqa: E402
from dsl.interp import evaluate  # noqa: E402

from . import compile as compiler  # noqa: E402
from .stage_values import Layout  # noqa: E402

EYE_HEIGHT = 1.7  # metres
PITCH_DEG = -28.0  # looking down, so every pixel sees sand and the horizon sits just above the frame
FOV_DEG = 60.0  # horizontal
SUN_ELEVATION_DEG = 12.0  # "after 3 pm" in November
SUN_DISTANCE = 1.0e5  # a point light far enough to act as the sun
TEXTURE_METRES = 4.0  # one repeat of the sand textures covers 4 m
TEXTURE_SIZE = 256
SUPERSAMPLE = 2  # per axis; the textures have no mipmaps, so average a few samples per pixel
AMBIENT = (0.18, 0.19, 0.22)
SUN_COLOR = (1.0, 0.93, 0.80)
SAND = (0.78, 0.68, 0.50)
GAP = 4  # pixels of white between the two halves


def _periodic_blur(field: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur with wrap-around, via the FFT: the texture tiles without seams."""
    h, w = field.shape
    fy = np.fft.fftfreq(h)[:, None]
    fx = np.fft.fftfreq(w)[None, :]
    kernel = np.exp(-2.0 * (math.pi * sigma) ** 2 * (fx ** 2 + fy ** 2))
    return np.real(np.fft.ifft2(np.fft.fft2(field) * kernel))


def sand_textures(seed: int, size: int = TEXTURE_SIZE) -> dict[str, np.ndarray]:
    """normal_map and albedo_map, (size, size, 4) in [0, 1], from a random heightfield."""
    rng = np.random.default_rng(seed)
    grain = _periodic_blur(rng.standard_normal((size, size)), 1.0)
    grain /= np.abs(grain).max()
    impulses = np.zeros((size, size))
    count = size * size // 400  # footprints: a pit every 20 x 20 texels on average
    rows, cols = rng.integers(0, size, count), rng.integers(0, size, count)
    np.add.at(impulses, (rows, cols), rng.uniform(0.5, 1.0, count))
    pits = _periodic_blur(impulses, 4.0)
    pits /= pits.max()
    height = 0.35 * grain - pits  # in texels of height, before the scale below
    slope_scale = 2.5
    dh_du = slope_scale * 0.5 * (np.roll(height, -1, axis=1) - np.roll(height, 1, axis=1))
    dh_dv = slope_scale * 0.5 * (np.roll(height, -1, axis=0) - np.roll(height, 1, axis=0))
    normal = np.stack([-dh_du, -dh_dv, np.ones_like(height)], axis=-1)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    normal_map = np.concatenate([normal * 0.5 + 0.5, np.ones((size, size, 1))], axis=-1)
    mottle = _periodic_blur(rng.standard_normal((size, size)), 2.0)
    tint = np.clip(1.0 + 0.06 * mottle / mottle.std(), 0.85, 1.15)
    albedo = np.clip(np.asarray(SAND)[None, None, :] * tint[..., None], 0.0, 1.0)
    albedo_map = np.concatenate([albedo, np.ones((size, size, 1))], axis=-1)
    return {"normal_map": normal_map, "albedo_map": albedo_map}


def sun_direction(elevation_deg: float = SUN_ELEVATION_DEG) -> np.ndarray:
    """Toward the sun, at azimuth 0 (+x), `elevation_deg` above the horizon."""
    elevation = math.radians(elevation_deg)
    return np.array([math.cos(elevation), 0.0, math.sin(elevation)])


def view_varyings(yaw_deg: float, width: int, height: int, sun_elevation_deg: float = SUN_ELEVATION_DEG,
                  texture_metres: float = TEXTURE_METRES) -> dict[str, np.ndarray]:
    """uv, view_ts, light_ts for every sample of a camera turned `yaw_deg` from the sun's azimuth.

    Samples come in 2x2 quads (sample 4q + x + 2y), as the interpreter expects for derivatives.
    """
    sw, sh = width * SUPERSAMPLE, height * SUPERSAMPLE
    yaw, pitch = math.radians(yaw_deg), math.radians(PITCH_DEG)
    forward = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    up = np.cross(right, forward)
    half_w = math.tan(math.radians(FOV_DEG) / 2)
    half_h = half_w * sh / sw
    x = (np.arange(sw) + 0.5) / sw * 2 - 1
    y = 1 - (np.arange(sh) + 0.5) / sh * 2
    px, py = np.meshgrid(x * half_w, y * half_h)
    # reorder row-major samples into 2x2 quads
    px = px.reshape(sh // 2, 2, sw // 2, 2).transpose(0, 2, 1, 3).reshape(-1)
    py = py.reshape(sh // 2, 2, sw // 2, 2).transpose(0, 2, 1, 3).reshape(-1)
    rays = forward[None, :] + px[:, None] * right[None, :] + py[:, None] * up[None, :]
    eye = np.array([0.0, 0.0, EYE_HEIGHT])
    if (rays[:, 2] >= 0).any():
        raise ValueError("the camera sees the sky; pitch it further down")
    hit = eye[None, :] + rays * (-EYE_HEIGHT / rays[:, 2])[:, None]
    sun = SUN_DISTANCE * sun_direction(sun_elevation_deg)
    return {"uv": hit[:, :2] / texture_metres, "view_ts": eye[None, :] - hit, "light_ts": sun[None, :] - hit}


def _from_quads(samples: np.ndarray, width: int, height: int) -> np.ndarray:
    """(N, 4) samples in 2x2 quads -> (height, width, 4) pixels, averaging the supersamples."""
    sw, sh = width * SUPERSAMPLE, height * SUPERSAMPLE
    image = samples.reshape(sh // 2, sw // 2, 2, 2, 4).transpose(0, 2, 1, 3, 4).reshape(sh, sw, 4)
    return image.reshape(height, SUPERSAMPLE, width, SUPERSAMPLE, 4).mean(axis=(1, 3))


def rgba(colour: np.ndarray) -> np.ndarray:
    """An (N, k) output as (N, 4) pixels: a float as grey, a vec2 as red and green, opaque unless
    the output has an alpha of its own."""
    n, k = colour.shape
    rgb = np.repeat(colour, 3, axis=1) if k == 1 else np.c_[colour, np.zeros(n)] if k == 2 else colour[:, :3]
    return np.c_[rgb, colour[:, 3] if k == 4 else np.ones(n)]


def render_view(program: Program, textures: dict, yaw_deg: float, strength: float,
                width: int, height: int) -> np.ndarray:
    """One view as (height, width, 4) float values of the fragment stage's color, in fp32."""
    given = dict(textures)
    given.update(view_varyings(yaw_deg, width, height))
    given.update({"strength": np.float64(strength), "ambient": np.array(AMBIENT), "light_color": np.array(SUN_COLOR)})
    expected = user_input_names(program, "fragment")
    unsupplied = [k for k in expected if k not in given]
    if unsupplied:
        raise compiler.UserError(f"{program.name}: the beach preview gives {', '.join(sorted(given))}; the effect's "
                                 f"fragment stage also reads {', '.join(unsupplied)} (the preview is the flagship's)")
    given = {k: v for k, v in given.items() if k in expected}
    outputs = evaluate(program.fragment, prepare_inputs(program, "fragment", given), "fp32")
    colour = outputs[Layout.of(program.fragment).names[0]].astype(np.float64)  # render target 0
    return _from_quads(rgba(colour), width, height)


def comparison(program: Program, textures: dict, yaw_deg: float, width: int, height: int):
    """[plain normal mapping | view dependent] side by side as 8-bit-ready RGB, and both mean brightnesses."""
    plain = render_view(program, textures, yaw_deg, 0.0, width, height)
    effect = render_view(program, textures, yaw_deg, 1.0, width, height)
    gap = np.ones((height, GAP, 4))
    image = np.clip(np.concatenate([plain, gap, effect], axis=1)[..., :3], 0.0, 1.0)
    return image, float(plain[..., :3].mean()), float(effect[..., :3].mean())


def write_png(path: Path, image: np.ndarray) -> None:
    """Through a temporary file in the same folder, so a reader never sees half a PNG."""
    with compiler.replacing(path, suffix=".png") as staging:
        matplotlib.image.imsave(staging, (image * 255 + 0.5).astype(np.uint8), format="png")


VIEWS = (("toward_light", 0.0), ("away_from_light", 180.0))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m shadeonce.preview", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out", help="folder for preview_*.png (default: out)")
    parser.add_argument("--effect", default=str(compiler.FLAGSHIP), help="the effect (default: the flagship)")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=200)
    parser.add_argument("--seed", type=int, default=389, help="seed of the sand's heightfield")
    args = parser.parse_args(argv)
    try:
        if args.width < 1 or args.height < 1:
            raise compiler.UserError(f"--width {args.width} --height {args.height}: both must be positive")
        effect = compiler.load_effect(args.effect)
        program = compiler.build_program(effect, compiler.load_scene_arg(None, effect), args.effect)
        textures = sand_textures(args.seed)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        rendered = [(name, *comparison(program, textures, yaw, args.width, args.height)) for name, yaw in VIEWS]
    except compiler.UserError as err:
        print(f"shadeonce preview: {err}", file=sys.stderr)
        return 1
    for name, image, plain_mean, effect_mean in rendered:
        path = out / f"preview_{name}.png"
        write_png(path, image)
        print(f"{path}: mean brightness plain normal mapping {plain_mean:.3f}, view dependent {effect_mean:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
