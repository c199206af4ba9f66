"""`shadeonce render`: the note's illustrations: a sand plane under a low sun, toward and away from it.

Writes OUT (the grid) and, beside it, OUT's stem + `_toward_light.png` / `_away_from_light.png`
(the chosen variant alone, as the note's two pictures). The grid has one column per view
(looking toward the sun, away from it) and one row each for the ground truth, plain normal
mapping, the note's technique and the best variant of the trade-off report (masking_per_vertex
unless --variant names another). Each shader row is the variant's vertex stage on a 1 m grid of
vertices and its fragment stage per sample, through the NumPy interpreter (shadeonce/tradeoff.py),
with the same sand: shadeonce/groundtruth.py's Surface, whose baked normal map every row samples.

The ground truth row is made per pixel by horizon mapping the heightfield itself: a sample at
texture coordinate uv shows the texel there with weight (n.v / n.z) * seen(v) * max(n.l, 0) *
lit(l) / v.z, the per-texel term whose patch average is groundtruth.truth_reflectance, so each
pixel shows the bumps it covers, masked and shadowed. The view direction's azimuth is rounded to
AZIMUTH_STEP_DEG so a handful of horizon maps serve the whole frame. Parallax (a bump hiding the
one behind it along the ray) is not drawn: the masking decides visibility, not position.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import compile as compiler
from . import preview
from . import tradeoff
from .groundtruth import Surface
from .variants_catalog import BY_NAME, PLAIN, REFERENCE, require_variants

AZIMUTH_STEP_DEG = 5.0
SAND_COLOUR = np.array(preview.SAND)
PATCH_METRES = 1.0  # one repeat of the sand patch; bumps are patch size / correlation = ~12 cm
ROWS = ("ground truth", PLAIN, REFERENCE)
BEST_DEFAULT = "masking_per_vertex"


def add_arguments(parser) -> None:
    parser.add_argument("effect", help="the effect file (the flagship: examples/view_dependent_bump.py)")
    parser.add_argument("--out", required=True, metavar="PNG", help="the grid PNG; the two views go beside it")
    parser.add_argument("--view", choices=("toward", "away", "both"), default="both",
                        help="which views the grid shows (default both)")
    parser.add_argument("--sun-elevation", type=float, default=preview.SUN_ELEVATION_DEG, metavar="DEG",
                        help=f"the sun above the horizon in degrees (default {preview.SUN_ELEVATION_DEG:g})")
    parser.add_argument("--variant", default=BEST_DEFAULT, help=f"the grid's last row (default {BEST_DEFAULT})")
    parser.add_argument("--roughness", type=float, default=tradeoff.HEADLINE_ROUGHNESS, help="RMS slope of the sand")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=200)


def truth_image(surface: Surface, hits: np.ndarray, eye: np.ndarray, sun: np.ndarray) -> np.ndarray:
    """Per sample, R of the texel under it, masked and shadowed (see the module docstring)."""
    size = surface.height.shape[0]
    uv = hits[:, :2] / PATCH_METRES
    j = np.floor((uv[:, 0] % 1.0) * size).astype(np.int64) % size
    i = np.floor((uv[:, 1] % 1.0) * size).astype(np.int64) % size
    light = sun / np.linalg.norm(sun)
    lit = np.where(surface.unoccluded(light), np.maximum(surface.normals @ light, 0.0), 0.0)
    to_eye = eye[None, :] - hits
    view = to_eye / np.linalg.norm(to_eye, axis=1, keepdims=True)
    azimuth = np.degrees(np.arctan2(view[:, 1], view[:, 0]))
    bins = np.round(azimuth / AZIMUTH_STEP_DEG).astype(np.int64)
    out = np.zeros(len(hits))
    for b in np.unique(bins):
        pick = bins == b
        a = math.radians(b * AZIMUTH_STEP_DEG)
        v = view[pick]
        horizontal = np.hypot(v[:, 0], v[:, 1])
        tan_elevation = v[:, 2] / np.maximum(horizontal, 1e-12)
        horizon = surface.horizon(a, float(tan_elevation.min()))
        area = (surface.area_normals[i[pick], j[pick]] * v).sum(axis=1)
        seen = (tan_elevation > horizon[i[pick], j[pick]]) & (area > 0)
        out[pick] = np.where(seen, area, 0.0) * lit[i[pick], j[pick]] / v[:, 2]
    return out


def frames(effect, variant_name: str, roughness: float, sun_elevation: float, width: int, height: int) -> dict:
    """{row: {view: (height, width, 3) image in [0, 1]}} for the grid's rows."""
    surface = Surface.random(tradeoff.PATCH_SIZE * 2, roughness, tradeoff.PATCH_SEED)
    textures = {"normal_map": surface.normal_map_texture(),
                "albedo_map": np.concatenate([np.tile(SAND_COLOUR, (4, 4, 1)), np.ones((4, 4, 1))], axis=-1),
                "gloss_map": np.zeros((4, 4, 4))}
    out: dict[str, dict[str, np.ndarray]] = {}
    scene = tradeoff.beach(width, height, sun_elevation_deg=sun_elevation)
    scene.textures = textures
    rows = [*ROWS, variant_name]
    for row in rows:
        out[row] = {}
        for k, (view, _yaw) in enumerate(zip(("toward", "away"), (0, 1))):
            hits = scene.hits[k]
            if row == "ground truth":
                r = truth_image(surface, hits, scene.eye, scene.sun)
                rgb = SAND_COLOUR[None, :] * (np.array(preview.AMBIENT)[None, :] + np.array(preview.SUN_COLOR)[None, :] * r[:, None])
                samples = np.concatenate([rgb, np.ones((len(r), 1))], axis=1)
            else:
                variant = BY_NAME[row]
                program = tradeoff.build_variant(effect, variant)
                varyings = tradeoff.interpolated_varyings(program, variant, hits, scene.eye, scene.sun,
                                                          scene.forwards[k], texture_metres=PATCH_METRES)
                uniforms = tradeoff.effect_uniforms()
                uniforms.update({"ambient": np.array(preview.AMBIENT), "light_color": np.array(preview.SUN_COLOR)})
                samples = tradeoff.fragment_colour(program, variant, varyings, textures, uniforms)
            out[row][view] = np.clip(preview._from_quads(samples, width, height)[..., :3], 0.0, 1.0)
    return out


def grid(images: dict, views) -> np.ndarray:
    gap = preview.GAP
    rows = []
    for row_images in images.values():
        cells = []
        for view in views:
            if cells:
                cells.append(np.ones((row_images[view].shape[0], gap, 3)))
            cells.append(row_images[view])
        rows.append(np.concatenate(cells, axis=1))
    out = []
    for r in rows:
        if out:
            out.append(np.ones((gap, r.shape[1], 3)))
        out.append(r)
    return np.concatenate(out, axis=0)


def run(args) -> int:
    effect = compiler.load_effect(args.effect)
    if args.variant not in BY_NAME:
        raise compiler.UserError(f"--variant {args.variant}: unknown; accepted: {', '.join(BY_NAME)}")
    if not 0 < args.sun_elevation < 90:
        raise compiler.UserError(f"--sun-elevation {args.sun_elevation}: accepted is a number of degrees in (0, 90)")
    if args.width < 2 or args.height < 2 or args.width % 2 or args.height % 2:
        raise compiler.UserError(f"--width {args.width} --height {args.height}: accepted are even sizes of at least 2")
    if not 0 < args.roughness <= 2:
        raise compiler.UserError(f"--roughness {args.roughness}: accepted is an RMS slope in (0, 2]")
    out = Path(args.out)
    if not out.parent.is_dir():
        raise compiler.UserError(f"--out {args.out}: no folder {out.parent}")
    from dsl.scene import SceneError

    try:
        shown = [BY_NAME[name] for name in dict.fromkeys([*ROWS, args.variant]) if name in BY_NAME]
        require_variants(effect, args.effect, shown)
    except SceneError as err:
        raise compiler.UserError(str(err)) from None
    images = frames(effect, args.variant, args.roughness, args.sun_elevation, args.width, args.height)
    views = ("toward", "away") if args.view == "both" else (args.view,)
    preview.write_png(out, grid(images, views))
    written = [out]
    for view in views:
        path = out.with_name(f"{out.stem}_{view}_light.png" if view == "toward" else f"{out.stem}_away_from_light.png")
        preview.write_png(path, images[args.variant][view])
        written.append(path)
    for row, per_view in images.items():
        means = ", ".join(f"{v} {float(per_view[v].mean()):.3f}" for v in views)
        print(f"{row:22s} mean brightness: {means}")
    print("wrote " + ", ".join(str(p) for p in written))
    return 0
