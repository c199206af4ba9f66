"""`shadeonce tradeoff`: each variant's error (against the exact result and a ground truth) against its cost.

Answers the note's "So is this sufficient? I don't know." For every variant of
shadeonce/variants_catalog.py it measures:

* rms_err_exact, max_err_exact: colour error against the note's per-pixel formula in fp64 on the
  note's beach (shadeonce/preview.py's camera and sand), looking toward and away from a low sun.
  The vertex stage really runs, on a grid of vertices one metre apart, and its outputs are
  interpolated to each pixel's hit point (barycentric in world space, which is what perspective
  correct interpolation gives), so per-vertex variants show their interpolation error.
* rms_log_err_truth: over issue 7's sweep (view and light polar angles 0..80 degrees, view toward,
  away from and side-on to the light), the RMS of log(R_variant / R_truth), where R_variant is
  the variant's diffuse term averaged over the same Surface the ground truth sees (its baked
  normal map, albedo white, ambient 0, light colour 1, strength 1), and R_truth is
  shadeonce/groundtruth.py's horizon-mapped reflectance of that patch; both in R = pi L /
  (albedo E), the units of the shader's max(dot(n, l), 0). Reflectances are floored at
  LOG_FLOOR first: a variant that turns a faintly lit patch black is charged log(floor / R).
* gain: the best constant factor per roughness, log gain = mean(log R_truth - log R_variant),
  the 1-parameter least-squares fit in log space; reported with the error after it. A gain is
  free in every target: it is the light colour the host passes.
* albedo_max: the variant's largest directional albedo over a few views (energy: a white surface
  reflects at most what it receives), albedo_excess its largest ratio to the truth's minus 1, and
  reciprocity_err the RMS of log(R(v, l) / l.z) - log(R(l, v) / v.z) over the sweep.
* counts from each backend, and time: per target, the fragment stage's measured ns per fragment
  and its ratio to plain normal mapping's, with their spreads over the repeats
  (shadeonce/bench.py's harness, run by shadeonce/tradeoff_timing.py), and per target Pearson's
  r of each count against the measured time.

`--fit` prints only the gain fit for a material: `--roughness R` (a random surface of that RMS
slope) or `--height-map FILE.npz` (an array `height`, in texels).
"""
from __future__ import annotations

import json
import math
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

import backends
from dsl import Program
from dsl.host import prepare_inputs, user_input_names
from dsl.interp import evaluate
from dsl.pipeline import build
from dsl.scene import SceneError

from . import compile as compiler
from . import preview
from .groundtruth import (SWEEP_POLAR_DEG, SWEEP_RELATIVE_AZIMUTH_DEG, Surface, direction, oren_nayar,
                          smith_reflectance, truth_reflectances, truth_sweep)
from .variants_catalog import BY_NAME, MASKING_DEFAULTS, PLAIN, REFERENCE, VARIANTS, Variant, require_variants

ROUGHNESS = (0.25, 0.5, 1.0)  # RMS slopes of the sand patches (Beckmann alpha)
HEADLINE_ROUGHNESS = 0.5  # the figures without a roughness in their name are for this patch
PATCH_SIZE = 128  # texels; the truth changes by under 1% from 128 to 256 (measured)
PATCH_SEED = 7
LOG_FLOOR = 1e-3  # of the flat surface's reflectance under an overhead light
ALBEDO_VIEWS_DEG = (0.0, 40.0, 60.0, 80.0)
ALBEDO_POLAR_POINTS, ALBEDO_AZIMUTH_POINTS = 12, 24  # Gauss-Legendre in cos(polar) x even azimuths
ALBEDO_TEXEL_STRIDE = 4  # the albedo integrals average every 4th texel each way (1024 of them)
EXACT_WIDTH, EXACT_HEIGHT = 160, 100  # the beach frames of the exact-error measurement
VERTEX_SPACING = 1.0  # metres between the plane's vertices
SAND_SEED = 389
TARGET_ARB_FRAGMENT = 22  # issue 7's target: at most this many ARB fragment instructions ...
TARGET_ERROR_SHARE = 1.0 / 3.0  # ... an RMS log error at most this share of plain normal mapping's ...
TARGET_ALBEDO_EXCESS = 0.02  # ... and a directional albedo at most 2% over the truth's
CASE_CHUNK_SAMPLES = 1 << 18  # samples per interpreter call: bounds the memory of a sweep


class Progress:
    """A one-line progress bar on stderr (only where stderr is a terminal, or when forced)."""

    def __init__(self, total: int, label: str, enabled: bool | None = None):
        self.total, self.done, self.label = max(total, 1), 0, label
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.start = time.monotonic()

    def step(self, what: str = "") -> None:
        self.done += 1
        if not self.enabled:
            return
        width = 30
        filled = int(width * self.done / self.total)
        elapsed = time.monotonic() - self.start
        sys.stderr.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} "
                         f"{elapsed:5.0f}s {what[:28]:28s}")
        if self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


# ----- running a variant ------------------------------------------------------------------------

IDENTITY4 = np.eye(4)
IDENTITY3 = np.eye(3)


def effect_uniforms(masking: Mapping[str, float] | None = None) -> dict[str, object]:
    """The uniforms the report fixes: strength 1 (the note as written) and the masking factor's."""
    values: dict[str, object] = {"strength": np.float64(1.0)}
    values.update({k: np.float64(v) for k, v in (masking or MASKING_DEFAULTS).items()})
    return values


def build_variant(effect, variant: Variant) -> Program:
    return build(effect, variant.scene, guards=variant.guards)


def _given(program: Program, kind: str, values: Mapping[str, object]) -> dict[str, object]:
    names = user_input_names(program, kind)
    return prepare_inputs(program, kind, {k: values[k] for k in names})


def vertex_varyings(program: Program, variant: Variant, attributes: Mapping[str, np.ndarray],
                    eye: np.ndarray, light: np.ndarray, view_proj: np.ndarray = IDENTITY4,
                    masking: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
    """The vertex stage's varyings (fp64 outputs of an fp32 stage, as a GPU gives them) at the
    given vertices of a plane with identity model matrix. eye: the eye point (local viewer) or
    the direction to it (infinite); light: the light point (point light) or direction."""
    directional = variant.scene.setting_map.get("light") == "directional"
    values = dict(attributes)
    values.update(effect_uniforms(masking))
    values.update({"model": IDENTITY4, "normal_matrix": IDENTITY3, "view_proj": view_proj,
                   "eye_pos": np.asarray(eye, dtype=np.float64),
                   "light_pos": np.append(np.asarray(light, dtype=np.float64), 0.0 if directional else 1.0)})
    out = evaluate(program.vertex, _given(program, "vertex", values), "fp32")
    return {name: array.astype(np.float64) for name, array in out.items() if name != "position"}


def plane_attributes(points: np.ndarray, uv: np.ndarray) -> dict[str, np.ndarray]:
    """Vertex attributes of the z = 0 plane (tangent +X, bitangent +Y, normal +Z) at points (N, 3)."""
    n = len(points)
    return {"position": points, "normal": np.tile([0.0, 0.0, 1.0], (n, 1)),
            "tangent": np.tile([1.0, 0.0, 0.0, 1.0], (n, 1)), "uv": uv}


def fragment_colour(program: Program, variant: Variant, varyings: Mapping[str, np.ndarray],
                    textures: Mapping[str, np.ndarray], uniforms: Mapping[str, object],
                    precision: str | None = None) -> np.ndarray:
    values = dict(textures)
    values.update(varyings)
    values.update(uniforms)
    out = evaluate(program.fragment, _given(program, "fragment", values), precision or variant.precision)
    return out["color"].astype(np.float64)


# ----- error against the exact result: the beach --------------------------------------------------

@dataclass
class Beach:
    """Per sample of both beach views: hit points, uv, the camera's eye and forward, the sun."""

    hits: list[np.ndarray]
    forwards: list[np.ndarray]
    eye: np.ndarray
    sun: np.ndarray
    textures: dict[str, np.ndarray]


def beach(width: int = EXACT_WIDTH, height: int = EXACT_HEIGHT, seed: int = SAND_SEED,
          sun_elevation_deg: float = preview.SUN_ELEVATION_DEG) -> Beach:
    hits, forwards = [], []
    eye = np.array([0.0, 0.0, preview.EYE_HEIGHT])
    for _name, yaw in preview.VIEWS:
        varyings = preview.view_varyings(yaw, width, height)
        hits.append(eye[None, :] - varyings["view_ts"])
        pitch, yaw_r = math.radians(preview.PITCH_DEG), math.radians(yaw)
        forwards.append(np.array([math.cos(pitch) * math.cos(yaw_r), math.cos(pitch) * math.sin(yaw_r),
                                  math.sin(pitch)]))
    sun = preview.SUN_DISTANCE * preview.sun_direction(sun_elevation_deg)
    textures = preview.sand_textures(seed)
    textures["gloss_map"] = np.zeros((4, 4, 4))
    return Beach(hits, forwards, eye, sun, textures)


def interpolated_varyings(program: Program, variant: Variant, hits: np.ndarray, eye: np.ndarray,
                          sun: np.ndarray, forward: np.ndarray, masking: Mapping[str, float] | None = None,
                          texture_metres: float = preview.TEXTURE_METRES) -> dict[str, np.ndarray]:
    """Run the vertex stage on a grid of plane vertices covering the hits, and interpolate its
    outputs linearly over the triangles (two per grid square) to every hit."""
    lo = np.floor(hits[:, :2].min(axis=0) / VERTEX_SPACING) - 1
    hi = np.ceil(hits[:, :2].max(axis=0) / VERTEX_SPACING) + 1
    nx, ny = int(hi[0] - lo[0]) + 1, int(hi[1] - lo[1]) + 1
    gx, gy = np.meshgrid(lo[0] + np.arange(nx), lo[1] + np.arange(ny))  # (ny, nx), in grid units
    points = np.stack([gx.ravel() * VERTEX_SPACING, gy.ravel() * VERTEX_SPACING, np.zeros(gx.size)], axis=1)
    directional = variant.scene.setting_map.get("light") == "directional"
    light = sun / np.linalg.norm(sun) if directional else sun
    eye_value = -forward if variant.scene.setting_map.get("viewer") == "infinite" else eye
    outs = vertex_varyings(program, variant, plane_attributes(points, points[:, :2] / texture_metres),
                           eye_value, light, masking=masking)
    cell = hits[:, :2] / VERTEX_SPACING - lo
    i0 = np.clip(np.floor(cell).astype(np.int64), 0, [nx - 2, ny - 2])
    f = cell - i0
    upper = f[:, 0] + f[:, 1] > 1  # the square's diagonal from (1, 0) to (0, 1)
    corner = lambda dx, dy: (i0[:, 1] + dy) * nx + (i0[:, 0] + dx)  # noqa: E731
    # lower triangle (0,0) (1,0) (0,1); upper (1,1) (0,1) (1,0)
    a = np.where(upper, corner(1, 1), corner(0, 0))
    b, c = corner(1, 0), corner(0, 1)
    wa = np.where(upper, f[:, 0] + f[:, 1] - 1, 1 - f[:, 0] - f[:, 1])
    wb = np.where(upper, 1 - f[:, 1], f[:, 0])
    wc = np.where(upper, 1 - f[:, 0], f[:, 1])
    return {name: values[a] * wa[:, None] + values[b] * wb[:, None] + values[c] * wc[:, None]
            for name, values in outs.items()}


def beach_colours(program: Program, variant: Variant, scene: Beach, precision: str | None = None,
                  masking: Mapping[str, float] | None = None) -> np.ndarray:
    """Colour of every sample of both views, (2N, 4)."""
    uniforms = effect_uniforms(masking)
    uniforms.update({"ambient": np.array(preview.AMBIENT), "light_color": np.array(preview.SUN_COLOR)})
    colours = []
    for hits, forward in zip(scene.hits, scene.forwards):
        varyings = interpolated_varyings(program, variant, hits, scene.eye, scene.sun, forward, masking)
        colours.append(fragment_colour(program, variant, varyings, scene.textures, uniforms, precision))
    return np.concatenate(colours)


def colour_error(colours: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    """(RMS, max) of the RGB difference; NaN (an unguarded variant's) counts as an error of 1."""
    diff = np.abs(colours[:, :3] - reference[:, :3])
    diff = np.where(np.isfinite(diff), diff, 1.0)
    return float(np.sqrt(np.mean(diff ** 2))), float(diff.max())


# ----- error against the ground truth -------------------------------------------------------------

def sweep_directions(polar_deg=SWEEP_POLAR_DEG, azimuths=SWEEP_RELATIVE_AZIMUTH_DEG):
    """(views, lights) of the sweep in truth_sweep's order, flattened [view polar, light polar, azimuth]."""
    views, lights = [], []
    for tv in polar_deg:
        for tl in polar_deg:
            for azimuth in azimuths.values():
                views.append(direction(tv, azimuth))
                lights.append(direction(tl, 0.0))
    return np.array(views), np.array(lights)


def albedo_lights(view: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lights of the directional-albedo quadrature for a view, and each one's weight:
    albedo = sum(weight * R), exactly 1 for flat Lambert (R = l.z)."""
    nodes, weights = np.polynomial.legendre.leggauss(ALBEDO_POLAR_POINTS)
    mu, mu_weight = (nodes + 1) / 2, weights / 2
    start = math.atan2(view[1], view[0])
    lights, w = [], []
    for m, mw in zip(mu, mu_weight):
        s = math.sqrt(1 - m * m)
        for k in range(ALBEDO_AZIMUTH_POINTS):
            phi = start + 2 * math.pi * k / ALBEDO_AZIMUTH_POINTS
            lights.append([s * math.cos(phi), s * math.sin(phi), m])
            w.append(2 * mw / ALBEDO_AZIMUTH_POINTS)
    return np.array(lights), np.array(w)


def albedo_cases() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(views, lights, weights) of every view's quadrature, flattened view-major."""
    views, lights, weights = [], [], []
    for polar in ALBEDO_VIEWS_DEG:
        v = direction(polar, 0.0)
        ls, ws = albedo_lights(v)
        views.extend([v] * len(ls))
        lights.extend(ls)
        weights.extend(ws)
    return np.array(views), np.array(lights), np.array(weights)


def case_varyings(program: Program, variant: Variant, views: np.ndarray, lights: np.ndarray,
                  masking: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
    """The vertex stage's varyings (except uv) for one vertex at the origin of the patch, per case:
    the eye and the light one unit away along view and light (or at infinity along them)."""
    attributes = plane_attributes(np.zeros((1, 3)), np.zeros((1, 2)))
    rows: dict[str, list] = {}
    for v, l in zip(views, lights):
        for name, value in vertex_varyings(program, variant, attributes, v, l, masking=masking).items():
            rows.setdefault(name, []).append(value[0])
    rows.pop("uv", None)
    return {name: np.array(value) for name, value in rows.items()}


def patch_uv(size: int, stride: int = 1) -> np.ndarray:
    """Texel centres of a size x size patch (every stride-th texel), in the interpreter's convention."""
    centres = (np.arange(0, size, stride) + 0.5) / size
    u, v = np.meshgrid(centres, centres)
    return np.stack([u.ravel(), v.ravel()], axis=1)


def patch_reflectance(program: Program, variant: Variant, normal_map: np.ndarray, varyings: Mapping[str, np.ndarray],
                      stride: int = 1, progress: Callable[[], None] | None = None,
                      masking: Mapping[str, float] | None = None) -> np.ndarray:
    """R of the variant per case: its diffuse term max(dot(n2, l), 0) averaged over the patch's
    texel centres, with white albedo, no ambient and a white light of strength 1."""
    uv = patch_uv(normal_map.shape[0], stride)
    cases = len(next(iter(varyings.values())))
    textures = {"normal_map": normal_map, "albedo_map": np.ones((4, 4, 4)), "gloss_map": np.zeros((4, 4, 4))}
    uniforms = effect_uniforms(masking)
    uniforms.update({"ambient": np.zeros(3), "light_color": np.ones(3)})
    per_chunk = max(1, CASE_CHUNK_SAMPLES // len(uv))
    out = np.empty(cases)
    for start in range(0, cases, per_chunk):
        stop = min(cases, start + per_chunk)
        chunk = {name: np.repeat(values[start:stop], len(uv), axis=0) for name, values in varyings.items()}
        chunk["uv"] = np.tile(uv, (stop - start, 1))
        colour = fragment_colour(program, variant, chunk, textures, uniforms)
        red = np.where(np.isfinite(colour[:, 0]), colour[:, 0], 0.0)
        out[start:stop] = red.reshape(stop - start, len(uv)).mean(axis=1)
        if progress:
            progress()
    return out


def log_errors(reflectance: np.ndarray, truth: np.ndarray) -> np.ndarray:
    return np.log(np.maximum(reflectance, LOG_FLOOR)) - np.log(np.maximum(truth, LOG_FLOOR))


def fit_gain(reflectance: np.ndarray, truth: np.ndarray) -> tuple[float, float, float]:
    """(gain, RMS log error at gain 1, RMS log error at the gain): the least-squares gain in log space."""
    err = log_errors(reflectance, truth)
    log_gain = -float(np.mean(err))
    return math.exp(log_gain), float(np.sqrt(np.mean(err ** 2))), float(np.sqrt(np.mean((err + log_gain) ** 2)))


def reciprocity_error(sweep: np.ndarray, polar_deg=SWEEP_POLAR_DEG) -> float:
    """RMS over the sweep's swapped pairs of log(R(v, l) / l.z) - log(R(l, v) / v.z); sweep is
    [view polar, light polar, azimuth]."""
    cos = np.cos(np.radians(np.asarray(polar_deg, dtype=np.float64)))
    f = np.log(np.maximum(sweep, LOG_FLOOR)) - np.log(cos)[None, :, None]
    i, j = np.triu_indices(len(polar_deg), 1)
    d = f[i, j, :] - f[j, i, :]
    return float(np.sqrt(np.mean(d ** 2)))


def albedos(reflectance: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Directional albedo per view of ALBEDO_VIEWS_DEG from R over albedo_cases()."""
    return (reflectance * weights).reshape(len(ALBEDO_VIEWS_DEG), -1).sum(axis=1)


@dataclass
class Material:
    """A ground-truth patch and its truth over the sweep and the albedo quadrature."""

    label: str
    surface: Surface
    normal_map: np.ndarray
    truth_sweep: np.ndarray  # flat, sweep_directions() order
    truth_albedo: np.ndarray  # per ALBEDO_VIEWS_DEG


def material(surface: Surface, label: str, with_albedo: bool = True) -> Material:
    sweep = truth_sweep(surface).ravel()  # [view polar, light polar, azimuth]: sweep_directions' order
    truth_albedo = np.zeros(len(ALBEDO_VIEWS_DEG))
    if with_albedo:
        for i, polar in enumerate(ALBEDO_VIEWS_DEG):
            v = direction(polar, 0.0)
            ls, ws = albedo_lights(v)
            truth_albedo[i] = float(np.sum(truth_reflectances(surface, [v], ls)[0] * ws))
    return Material(label, surface, surface.normal_map_texture(), sweep, truth_albedo)


def masking_features(views: np.ndarray, lights: np.ndarray) -> np.ndarray:
    """Per case, the terms of macro_masking's exponent: 1, the tangential product over
    (v.z + l.z), and -1 / l.z, with the effect's own guards."""
    vz, lz = views[:, 2], lights[:, 2]
    tangential = np.sum(views * lights, axis=1) - vz * lz
    return np.stack([np.ones_like(vz), tangential / np.maximum(vz + lz, 0.01), -1.0 / np.maximum(lz, 0.01)], axis=1)


def fit_masking(plain_sweep: np.ndarray, truth: np.ndarray, plain_albedo: np.ndarray | None = None,
                truth_albedo: np.ndarray | None = None) -> dict[str, float]:
    """The masking factor's uniforms for one patch: fit_masking_patches of that patch alone."""
    albedo = None if plain_albedo is None or truth_albedo is None else [(plain_albedo, truth_albedo)]
    return fit_masking_patches([(plain_sweep, truth)], albedo)


def fit_masking_patches(sweeps: Sequence[tuple[np.ndarray, np.ndarray]],
                        albedo: Sequence[tuple[np.ndarray, np.ndarray]] | None = None) -> dict[str, float]:
    """The masking factor's uniforms that best turn plain normal mapping into the truth over the
    sweep of every patch: least squares of log2(truth / plain) on masking_features (exact, as the
    factor is constant over a patch and multiplies the diffuse term). Given, per patch, plain
    normal mapping's R over albedo_cases() and the truth's albedo per view, the bias is then
    lowered (never raised) until no view's directional albedo on any patch exceeds the truth's
    by more than TARGET_ALBEDO_EXCESS less the patches' own spread of truth albedo: the log fit
    weighs the grazing cases of the sweep, the albedo the whole hemisphere, and a patch the fit
    has not seen differs from those it has by about that spread."""
    views, lights = sweep_directions()
    features = masking_features(views, lights)
    y = np.concatenate([(np.log(np.maximum(t, LOG_FLOOR)) - np.log(np.maximum(p, LOG_FLOOR))) / math.log(2)
                        for p, t in sweeps])
    coefficients, *_ = np.linalg.lstsq(np.concatenate([features] * len(sweeps)), y, rcond=None)
    if albedo:
        truths = np.array([t for _, t in albedo])
        spread = float(np.max(truths.max(axis=0) / truths.min(axis=0) - 1))
        allowed = max(TARGET_ALBEDO_EXCESS - spread, 0.0)
        a_views, a_lights, a_weights = albedo_cases()
        factor = np.exp2(masking_features(a_views, a_lights) @ coefficients)
        excess = max(float(np.max(albedos(p * factor, a_weights) / t)) for p, t in albedo)
        if excess > 1 + allowed:
            # a hair inside the limit, so the rounding below cannot carry it over
            coefficients[0] -= math.log2(excess / (1 + allowed)) + 1e-3
    return {name: round(float(c), 4) for name, c in zip(MASKING_DEFAULTS, coefficients)}


# ----- the report ---------------------------------------------------------------------------------

def counts_of(program: Program) -> dict[str, dict[str, dict]]:
    out = {}
    for target in backends.TARGETS:
        emitted = backends.get_backend(target).emit(program)
        out[target] = {stage: code.counts.as_dict() for stage, code in emitted.stages.items()}
    return out


def roughness_key(r: float) -> str:
    return f"{r:g}"


def measure(effect, variants: Sequence[Variant] = VARIANTS, roughness: Sequence[float] = ROUGHNESS,
            runs: int = 5, timing: bool = True, progress: bool | None = None,
            patch_size: int = PATCH_SIZE, exact_size: tuple[int, int] = (EXACT_WIDTH, EXACT_HEIGHT)) -> dict:
    """Every figure of the report, as a JSON-ready dict (see the module docstring)."""
    roughness = list(roughness)
    headline = HEADLINE_ROUGHNESS if HEADLINE_ROUGHNESS in roughness else roughness[0]
    from .tradeoff_timing import TIMED_TARGETS

    steps = len(roughness) + len(variants) * (1 + len(roughness)) + (runs * len(TIMED_TARGETS) if timing else 0)
    bar = Progress(steps, "tradeoff", progress)
    materials = {}
    for r in roughness:
        materials[r] = material(Surface.random(patch_size, r, PATCH_SEED), roughness_key(r))
        bar.step(f"truth, roughness {r:g}")
    sweep_views, sweep_lights = sweep_directions()
    albedo_views, albedo_lights_, albedo_weights = albedo_cases()
    scene = beach(*exact_size)
    by_name = {v.name: v for v in variants}
    reference = by_name.get(REFERENCE) or next(v for v in VARIANTS if v.name == REFERENCE)
    reference_colours = beach_colours(build_variant(effect, reference), reference, scene, "fp64")
    rows, programs, sweeps = [], {}, {}
    for variant in variants:
        program = build_variant(effect, variant)
        programs[variant.name] = program
        colours = beach_colours(program, variant, scene)
        rms_exact, max_exact = colour_error(colours, reference_colours)
        sweep_varyings = case_varyings(program, variant, sweep_views, sweep_lights)
        albedo_varyings = case_varyings(program, variant, albedo_views, albedo_lights_)
        per_roughness = {}
        for r in roughness:
            m = materials[r]
            reflectance = patch_reflectance(program, variant, m.normal_map, sweep_varyings)
            sweeps[(variant.name, r)] = reflectance
            gain, err1, errg = fit_gain(reflectance, m.truth_sweep)
            albedo_reflectance = patch_reflectance(program, variant, m.normal_map, albedo_varyings,
                                                   stride=ALBEDO_TEXEL_STRIDE)
            sweeps[(variant.name, r, "albedo")] = albedo_reflectance
            albedo = albedos(albedo_reflectance, albedo_weights)
            per_roughness[roughness_key(r)] = {
                "rms_log_err_truth": round(err1, 4), "gain": round(gain, 4), "rms_log_err_truth_fitted": round(errg, 4),
                "albedo": [round(float(a), 4) for a in albedo],
                "albedo_excess": round(float(np.max(albedo / m.truth_albedo) - 1), 4),
                "reciprocity_err": round(reciprocity_error(reflectance.reshape(len(SWEEP_POLAR_DEG), len(SWEEP_POLAR_DEG), -1)), 4),
            }
            bar.step(f"{variant.name} {r:g}")
        main = per_roughness[roughness_key(headline)]
        rows.append({
            "name": variant.name, "doc": variant.doc, "precision": variant.precision, "guards": variant.guards,
            "rms_err_exact": round(rms_exact, 5), "max_err_exact": round(max_exact, 5),
            "rms_log_err_truth": main["rms_log_err_truth"], "rms_log_err_truth_fitted": main["rms_log_err_truth_fitted"],
            "gain": main["gain"], "albedo_max": round(max(main["albedo"]), 4), "albedo_excess": main["albedo_excess"],
            "reciprocity_err": main["reciprocity_err"], "per_roughness": per_roughness,
            "counts": counts_of(program),
        })
        bar.step(f"{variant.name} counts")
    timing_report = None
    if timing:
        from .tradeoff_timing import shading_times

        given = dict(scene.textures)
        given.update(effect_uniforms())
        given.update({"ambient": np.array(preview.AMBIENT), "light_color": np.array(preview.SUN_COLOR)})
        timing_report = shading_times(rows, programs, given, PLAIN if PLAIN in programs else None, runs,
                                      progress=lambda: bar.step("shading time"))
    else:
        for row in rows:
            row["time"] = {t: None for t in backends.TARGETS}
            row["time_reason"] = {t: "timing skipped (--no-timing)" for t in backends.TARGETS}
    masking_fit = {}
    if PLAIN in by_name:
        views, lights = sweep_views, sweep_lights
        for r in roughness:
            m = materials[r]
            coefficients = fit_masking(sweeps[(PLAIN, r)], m.truth_sweep, sweeps[(PLAIN, r, "albedo")], m.truth_albedo)
            refit = sweeps[(PLAIN, r)] * np.exp2(masking_features(views, lights) @ np.array(list(coefficients.values())))
            masked_albedo = sweeps[(PLAIN, r, "albedo")] * np.exp2(
                masking_features(albedo_views, albedo_lights_) @ np.array(list(coefficients.values())))
            masking_fit[roughness_key(r)] = dict(
                coefficients, rms_log_err_truth=round(fit_gain(refit, m.truth_sweep)[1], 4),
                albedo_excess=round(float(np.max(albedos(masked_albedo, albedo_weights) / m.truth_albedo) - 1), 4))
    report = {
        "effect": effect.name, "headline_roughness": headline,
        "patch": {"size": patch_size, "seed": PATCH_SEED, "log_floor": LOG_FLOOR},
        "sweep": {"polar_deg": list(SWEEP_POLAR_DEG), "relative_azimuth_deg": dict(SWEEP_RELATIVE_AZIMUTH_DEG)},
        "truth": {roughness_key(r): {"albedo": [round(float(a), 4) for a in materials[r].truth_albedo]}
                  for r in roughness},
        "albedo_views_deg": list(ALBEDO_VIEWS_DEG),
        "masking_defaults": dict(MASKING_DEFAULTS), "masking_fit": masking_fit,
        "variants": rows,
        "references": reference_rows(materials, headline),
        "timing": timing_report,
    }
    report["target"] = target_verdict(rows, masking_fit.get(roughness_key(headline)))
    return report


REFERENCES = (
    ("oren_nayar", "Oren-Nayar's qualitative model, sigma the patch's RMS facet tilt (Surface.oren_nayar_sigma)",
     lambda surface, v, l: oren_nayar(surface.oren_nayar_sigma, v, l)),
    ("smith_microfacet", "Lambertian microfacets with Smith masking-shadowing for the patch's Gaussian slopes",
     lambda surface, v, l: smith_reflectance(surface.rms_slope, v, l)),
)


def reference_rows(materials: Mapping[float, "Material"], headline: float) -> list[dict]:
    """The analytic references against the same truth, sweep and albedo quadrature as the
    variants: what a closed-form model of the same surface gets, for scale. No shader, no counts."""
    views, lights = sweep_directions()
    a_views, a_lights, a_weights = albedo_cases()
    rows = []
    for name, doc, model in REFERENCES:
        per_roughness = {}
        for r, m in materials.items():
            sweep = np.array([model(m.surface, v, l) for v, l in zip(views, lights)])
            gain, err1, errg = fit_gain(sweep, m.truth_sweep)
            albedo = albedos(np.array([model(m.surface, v, l) for v, l in zip(a_views, a_lights)]), a_weights)
            per_roughness[roughness_key(r)] = {
                "rms_log_err_truth": round(err1, 4), "gain": round(gain, 4), "rms_log_err_truth_fitted": round(errg, 4),
                "albedo": [round(float(a), 4) for a in albedo],
                "albedo_excess": round(float(np.max(albedo / m.truth_albedo) - 1), 4),
                "reciprocity_err": round(reciprocity_error(sweep.reshape(len(SWEEP_POLAR_DEG), len(SWEEP_POLAR_DEG), -1)), 4),
            }
        main = per_roughness[roughness_key(headline)]
        rows.append({"name": name, "doc": doc, "rms_log_err_truth": main["rms_log_err_truth"],
                     "rms_log_err_truth_fitted": main["rms_log_err_truth_fitted"], "gain": main["gain"],
                     "albedo_max": round(max(main["albedo"]), 4), "albedo_excess": main["albedo_excess"],
                     "reciprocity_err": main["reciprocity_err"], "per_roughness": per_roughness})
    return rows


def target_verdict(rows: Sequence[dict], masking_refit: Mapping[str, float] | None = None) -> dict:
    """Issue 7's target: which variants meet it, measured in this run with the catalog's uniforms;
    and, apart, whether masking_per_vertex meets it with its uniforms refitted to this very patch
    (what `--fit` gives a user for their own material: an in-sample figure)."""
    plain = next((r for r in rows if r["name"] == PLAIN), None)
    if plain is None:
        return {"met": None, "reason": f"{PLAIN} was not measured"}
    limit = plain["rms_log_err_truth"] * TARGET_ERROR_SHARE
    meeting = [r["name"] for r in rows
               if r["counts"]["arb"]["fragment"]["total"] <= TARGET_ARB_FRAGMENT
               and r["rms_log_err_truth"] <= limit and r["albedo_excess"] <= TARGET_ALBEDO_EXCESS]
    meeting.sort(key=lambda name: next(r["rms_log_err_truth"] for r in rows if r["name"] == name))
    refit = None
    masking_row = next((r for r in rows if r["name"] == "masking_per_vertex"), None)
    if masking_refit is not None and masking_row is not None:
        refit = {"variant": "masking_per_vertex", "uniforms": {k: masking_refit[k] for k in MASKING_DEFAULTS},
                 "rms_log_err_truth": masking_refit["rms_log_err_truth"], "albedo_excess": masking_refit["albedo_excess"],
                 "met": masking_row["counts"]["arb"]["fragment"]["total"] <= TARGET_ARB_FRAGMENT
                 and masking_refit["rms_log_err_truth"] <= limit and masking_refit["albedo_excess"] <= TARGET_ALBEDO_EXCESS}
    return {"met": bool(meeting), "variants": meeting, "best": meeting[0] if meeting else None,
            "with_uniforms_fitted_to_this_patch": refit,
            "max_arb_fragment": TARGET_ARB_FRAGMENT, "max_rms_log_err_truth": round(limit, 4),
            "max_albedo_excess": TARGET_ALBEDO_EXCESS}


def time_cell(row: dict, target: str) -> str:
    """A variant's measured time over plain normal mapping's on a target, with its spread."""
    t = (row.get("time") or {}).get(target)
    if not t or t.get("ratio_to_reference") is None:
        return "-"
    return f"{t['ratio_to_reference']:.2f} ({t['ratio_spread'] * 100:.1f}%)"


def timing_text(timing: dict | None) -> list[str]:
    """The timing's settings, per target its driver and timer, and the counts' correlation."""
    if not timing:
        return ["shading time: not measured"]
    from .bench import settings_line

    lines = [f"shading time: {settings_line(timing['settings'])}; the ratio to {timing['reference']} (its spread)"]
    for target, t in timing["targets"].items():
        if "error" in t:
            lines.append(f"  {target}: not timed: {t['error']}")
            continue
        c = t["correlation"]
        r = ", ".join(f"{k} {'-' if v is None else f'{v:+.2f}'}" for k, v in c["r"].items())
        lines.append(f"  {target}: {t['driver']}; {t['timer']}; Pearson r of count against ns/fragment over "
                     f"{c['variants']} variants: {r}; best {c['best']}" + (" (weak)" if c["weak"] else ""))
    return lines


def table_text(report: dict) -> str:
    from .tradeoff_timing import TIMED_TARGETS

    head = ("variant", "ARB", "GLSL", "rms_exact", "max_exact", "log_err", "fitted", "gain", "albedo_max",
            "excess", "recip") + tuple(f"{t}_time" for t in TIMED_TARGETS)
    lines = [head]
    for r in report["variants"]:
        lines.append((r["name"], str(r["counts"]["arb"]["fragment"]["total"]), str(r["counts"]["glsl"]["fragment"]["total"]),
                      f"{r['rms_err_exact']:.4f}", f"{r['max_err_exact']:.3f}", f"{r['rms_log_err_truth']:.3f}",
                      f"{r['rms_log_err_truth_fitted']:.3f}", f"{r['gain']:.3f}", f"{r['albedo_max']:.3f}",
                      f"{r['albedo_excess']:+.3f}", f"{r['reciprocity_err']:.3f}") + tuple(time_cell(r, t) for t in TIMED_TARGETS))
    widths = [max(len(row[i]) for row in lines) for i in range(len(head))]
    text = [f"{report['effect']}: error against cost; ground truth at RMS slope {report['headline_roughness']:g} "
            f"(fragment instruction counts; shading time per fragment over {PLAIN}'s)"]
    text += ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))) for row in lines]
    text += timing_text(report.get("timing"))
    references = report.get("references", [])
    if references:
        text.append("analytic references of the same surface (no shader): "
                    + "; ".join(f"{r['name']} log error {r['rms_log_err_truth']:.3f} (fitted {r['rms_log_err_truth_fitted']:.3f}), "
                                f"albedo excess {r['albedo_excess']:+.3f}, reciprocity {r['reciprocity_err']:.3f}"
                                for r in references))
    t = report["target"]
    if t.get("met") is None:
        text.append(f"target: not evaluated ({t['reason']})")
    else:
        text.append(f"target (ARB fragment <= {t['max_arb_fragment']}, log error <= {t['max_rms_log_err_truth']:.3f}, "
                    f"albedo excess <= {t['max_albedo_excess']:.0%}): "
                    + (f"met by {', '.join(t['variants'])}" if t["met"] else "not met by any variant"))
        refit = t.get("with_uniforms_fitted_to_this_patch")
        if refit:
            text.append(f"  {refit['variant']} with its uniforms fitted to this patch ({', '.join(f'{k} = {v}' for k, v in refit['uniforms'].items())}): "
                        f"log error {refit['rms_log_err_truth']:.3f}, albedo excess {refit['albedo_excess']:+.3f}: "
                        + ("meets it (in sample)" if refit["met"] else "misses it"))
    return "\n".join(text) + "\n"


def pareto(points: Sequence[tuple[float, float, str]]) -> list[tuple[float, float, str]]:
    """The points no other point beats in both cost (x) and error (y), by increasing cost."""
    front, best = [], math.inf
    for x, y, name in sorted(points):
        if y < best:
            front.append((x, y, name))
            best = y
    return front


def _overlap(a, b) -> bool:
    """Whether boxes (x, y, w, h) overlap (touching edges do not)."""
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


def place_labels(anchors: Sequence[tuple[float, float]], sizes: Sequence[tuple[float, float]],
                 marker: float = 6.0, step: float = 3.0, rings: int = 40,
                 obstacles: Sequence[tuple[float, float, float, float]] = ()) -> list[tuple[float, float]]:
    """Lower-left corners (in pixels) of each anchor's label box, of sizes (w, h), so that no box
    overlaps another, any anchor's marker (a square of side 2 * marker around it) or any of the
    `obstacles` boxes (x, y, w, h: error bars). Greedy, in the anchors' order: the first free
    place on rings of growing radius, right of the point first, then above, left, below and the
    diagonals; the last ring's first place if none is free."""
    markers = [(x - marker, y - marker, 2 * marker, 2 * marker) for x, y in anchors] + list(obstacles)
    placed: list[tuple[float, float, float, float]] = []
    out = []
    directions = [(1, 0), (0, 1), (-1, 0), (0, -1), (1, 1), (-1, 1), (-1, -1), (1, -1)]
    for (x, y), (w, h) in zip(anchors, sizes):
        choice = None
        for ring in range(rings):
            radius = marker + 1.0 + ring * step
            for dx, dy in directions:
                # the box's edge nearest the point sits `radius` from it
                bx = x + radius if dx > 0 else (x - radius - w if dx < 0 else x - w / 2)
                by = y + radius if dy > 0 else (y - radius - h if dy < 0 else y - h / 2)
                box = (bx, by, w, h)
                if not any(_overlap(box, other) for other in placed + markers):
                    choice = box
                    break
            if choice:
                break
        choice = choice or (x + marker + 1.0 + rings * step, y, w, h)
        placed.append(choice)
        out.append((choice[0], choice[1]))
    return out


def _numbered(ax, fig, points: Sequence[tuple[float, float, int]], fontsize: float,
              bars: Sequence[tuple[float, float]] = ()) -> None:
    """Each point's number beside it, placed by place_labels in the axes' pixels clear of the
    points and of their horizontal error bars (`bars`: each point's (low, high) x)."""
    fig.canvas.draw()
    to_px = ax.transData
    anchors = [tuple(to_px.transform((x, y))) for x, y, _ in points]
    scale = fig.dpi / 72.0
    sizes = [((0.62 * len(str(n)) * fontsize + 2) * scale, (fontsize + 2) * scale) for _, _, n in points]
    obstacles = []
    for (low, high), (_x, y, _n) in zip(bars, points):
        (x0, y0), (x1, _y1) = to_px.transform((low, y)), to_px.transform((high, y))
        obstacles.append((x0 - 2 * scale, y0 - 2.5 * scale, x1 - x0 + 4 * scale, 5 * scale))
    corners = place_labels(anchors, sizes, marker=4.0 * scale, obstacles=obstacles)
    back = to_px.inverted()
    for (x, y, n), (cx, cy), (w, h), (ax_px, ay_px) in zip(points, corners, sizes, anchors):
        lx, ly = back.transform((cx + 1 * scale, cy + 1 * scale))
        ax.text(lx, ly, str(n), fontsize=fontsize, ha="left", va="bottom", color="0.1")
        if math.hypot(cx + w / 2 - ax_px, cy + h / 2 - ay_px) > 1.6 * max(w, h):  # not beside it: a leader line
            mx, my = back.transform((cx + w / 2, cy + h / 2))
            ax.plot([x, mx], [y, my], color="0.6", lw=0.5, zorder=1)


def write_plot(report: dict, path: str) -> None:
    """Error against ARB instructions and against measured GLSL time, numbered points, a legend table."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = report["variants"]
    number = {r["name"]: i + 1 for i, r in enumerate(rows)}
    fig = plt.figure(figsize=(17, 6.4))
    grid = fig.add_gridspec(1, 3, width_ratios=[0.85, 1.45, 0.8])
    axes = [fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1])]
    legend = fig.add_subplot(grid[0, 2])
    timing = report.get("timing") or {}
    glsl = (timing.get("targets") or {}).get("glsl", {})

    def measured(r):
        t = (r.get("time") or {}).get("glsl")
        return None if not t or t.get("ratio_to_reference") is None else t["ratio_to_reference"]

    panels = [("ARB fragment instructions", lambda r: r["counts"]["arb"]["fragment"]["total"], False),
              (f"GLSL time per fragment / {PLAIN}'s (measured on llvmpipe;\nbars: the range over the repeats)",
               measured, True)]
    numbered = []
    for ax, (label, cost, bars) in zip(axes, panels):
        points = [(cost(r), r["rms_log_err_truth"], r["name"]) for r in rows if cost(r) is not None]
        if not points:
            ax.text(0.5, 0.5, "not measured", ha="center", va="center", transform=ax.transAxes)
            ax.set_xlabel(label)
            continue
        xs, ys = [p[0] for p in points], [p[1] for p in points]
        if bars:
            ranges = [r["time"]["glsl"]["ratio_range"] for r in rows if cost(r) is not None]
            lo = [x - low for x, (low, _high) in zip(xs, ranges)]
            hi = [high - x for x, (_low, high) in zip(xs, ranges)]
            ax.errorbar(xs, ys, xerr=[lo, hi], fmt="none", ecolor="tab:blue", elinewidth=1, capsize=2, alpha=0.7)
        ax.scatter(xs, ys, color="tab:blue", s=18, zorder=3)
        front = pareto(points)
        ax.plot([p[0] for p in front], [p[1] for p in front], color="tab:red", marker="o", lw=1.2, zorder=2,
                label="Pareto front" + (" (on the median time)" if bars else ""))
        ax.legend(loc="upper right", fontsize=8)
        pad_x = (max(xs) - min(xs)) * 0.08 or 0.5
        pad_y = (max(ys) - min(ys)) * 0.08 or 0.01
        ax.set_xlim(min(xs) - pad_x, max(xs) + pad_x * 1.5)
        ax.set_ylim(min(ys) - pad_y, max(ys) + pad_y * 2.5)
        ax.set_xlabel(label, fontsize=9)
        ax.set_ylabel(f"RMS log error against the ground truth (RMS slope {report['headline_roughness']:g})", fontsize=9)
        ax.grid(alpha=0.3)
        numbered.append((ax, [(x, y, number[name]) for x, y, name in points],
                         [tuple(r["time"]["glsl"]["ratio_range"]) for r in rows if cost(r) is not None] if bars else []))
    legend.axis("off")
    lines = [f"{'#':>2}  {'variant':22s} {'ARB':>3} {'log_err':>7} {'GLSL time':>13} {'ARB time':>13}"]
    for r in rows:
        lines.append(f"{number[r['name']]:>2}  {r['name']:22s} {r['counts']['arb']['fragment']['total']:>3} "
                     f"{r['rms_log_err_truth']:>7.3f} {time_cell(r, 'glsl'):>13} {time_cell(r, 'arb'):>13}")
    lines += ["", "time: ratio to plain_normal_map's (spread)"]
    if glsl.get("correlation"):
        c = glsl["correlation"]
        lines += ["", "GLSL: Pearson r of count vs ns/fragment", "  " + ", ".join(
            f"{k} {v:+.2f}" for k, v in c["r"].items() if v is not None)]
    legend.text(0.0, 1.0, "\n".join(lines), family="monospace", fontsize=8, va="top", ha="left",
                transform=legend.transAxes)
    fig.suptitle(f"{report['effect']}: error against cost")
    fig.tight_layout()
    for ax, points, ranges in numbered:  # after the layout: the numbers are placed in the final pixels
        _numbered(ax, fig, points, 8, ranges)
    try:
        with compiler.replacing(Path(path), suffix=".png") as staging:
            fig.savefig(staging, dpi=110, metadata={"Software": None})
    finally:
        plt.close(fig)


# ----- the command --------------------------------------------------------------------------------

def add_arguments(parser) -> None:
    parser.add_argument("effect", help="the effect file (the flagship: examples/view_dependent_bump.py)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--plot", metavar="PNG", help="also write error against cost as a PNG")
    parser.add_argument("--runs", type=int, default=5,
                        help="repeats of the shading-time measurement per variant and target (median, spread; default 5)")
    parser.add_argument("--no-timing", action="store_true", help="skip the shading-time measurement (deterministic output)")
    parser.add_argument("--variants", help="comma-separated variant names (default: all)")
    parser.add_argument("--fit", action="store_true",
                        help="only fit each variant's gain (and the masking factor) to a material's ground truth")
    parser.add_argument("--roughness", type=float, help="--fit: a random sand patch of this RMS slope")
    parser.add_argument("--height-map", metavar="NPZ", help="--fit: a periodic height field, array `height` in texels")
    parser.add_argument("--seed", type=int, default=PATCH_SEED, help="--fit: seed of the (first) random patch")
    parser.add_argument("--patches", type=int, default=1,
                        help="--fit --roughness: fit the masking factor over this many random patches, seeds "
                             "SEED, SEED+1, ...; its albedo margin shrinks by their own spread")


def _selected(spec: str | None) -> list[Variant]:
    if not spec:
        return list(VARIANTS)
    names = [n.strip() for n in spec.split(",") if n.strip()]
    known = {v.name: v for v in VARIANTS}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise compiler.UserError(f"--variants: unknown {', '.join(unknown)}; accepted: {', '.join(known)}")
    return [known[n] for n in names]


def load_height_map(path: str) -> Surface:
    try:
        with np.load(path) as data:
            if "height" not in data:
                raise compiler.UserError(f"{path}: no array `height`; it holds: {', '.join(data.files) or 'nothing'}")
            height = np.asarray(data["height"], dtype=np.float64)
    except (OSError, ValueError) as err:
        raise compiler.UserError(f"{path}: not a readable npz file ({err})") from None
    if height.ndim != 2 or min(height.shape) < 8 or not np.isfinite(height).all():
        raise compiler.UserError(f"{path}: height must be a finite 2-D array at least 8x8, got shape {height.shape}")
    return Surface(height)


def fit_report(effect, variants: Sequence[Variant], surfaces: Sequence[Surface], label: str) -> dict:
    """Each variant's best gain for the first patch of a material, and the masking factor's
    uniforms fitted over all its patches."""
    views, lights = sweep_directions()
    a_views, a_lights, _weights = albedo_cases()
    first = surfaces[0]
    out = {"material": label, "rms_slope": round(first.rms_slope, 4), "patches": len(surfaces), "variants": []}
    m = material(first, label)
    plain_sweep = None
    for variant in variants:
        program = build_variant(effect, variant)
        reflectance = patch_reflectance(program, variant, m.normal_map, case_varyings(program, variant, views, lights))
        if variant.name == PLAIN:
            plain_sweep = reflectance
        gain, err1, errg = fit_gain(reflectance, m.truth_sweep)
        out["variants"].append({"name": variant.name, "gain": round(gain, 4), "rms_log_err_truth": round(err1, 4),
                                "rms_log_err_truth_fitted": round(errg, 4)})
    if plain_sweep is not None:
        plain = BY_NAME[PLAIN]
        program = build_variant(effect, plain)
        sweeps, albedo = [], []
        for i, surface in enumerate(surfaces):
            patch = m if i == 0 else material(surface, f"{label}, patch {i + 1}")
            reflectance = plain_sweep if i == 0 else patch_reflectance(
                program, plain, patch.normal_map, case_varyings(program, plain, views, lights))
            sweeps.append((reflectance, patch.truth_sweep))
            albedo.append((patch_reflectance(program, plain, patch.normal_map,
                                             case_varyings(program, plain, a_views, a_lights),
                                             stride=ALBEDO_TEXEL_STRIDE), patch.truth_albedo))
        out["masking"] = fit_masking_patches(sweeps, albedo)
    return out


def run(args) -> int:
    effect = compiler.load_effect(args.effect)
    variants = _selected(args.variants)
    try:
        require_variants(effect, args.effect, variants if args.variants else VARIANTS)
    except SceneError as err:
        raise compiler.UserError(str(err)) from None
    if args.runs < 1:
        raise compiler.UserError(f"--runs {args.runs}: must be at least 1")
    if args.fit:
        if (args.roughness is None) == (args.height_map is None):
            raise compiler.UserError("--fit needs exactly one of --roughness R or --height-map FILE.npz")
        if args.roughness is not None:
            if not 0 < args.roughness <= 2:
                raise compiler.UserError(f"--roughness {args.roughness}: accepted is an RMS slope in (0, 2]")
            if args.patches < 1:
                raise compiler.UserError(f"--patches {args.patches}: must be at least 1")
            surfaces = [Surface.random(PATCH_SIZE, args.roughness, args.seed + i) for i in range(args.patches)]
            label = f"random, RMS slope {args.roughness:g}"
        else:
            surfaces, label = [load_height_map(args.height_map)], args.height_map
        result = fit_report(effect, variants if args.variants else list(VARIANTS), surfaces, label)
        if args.json:
            print(json.dumps(result, indent=2, sort_keys=False))
        else:
            print(f"{result['material']} (measured RMS slope {result['rms_slope']:g})")
            for v in result["variants"]:
                print(f"  {v['name']:22s} gain {v['gain']:.4f}  log error {v['rms_log_err_truth']:.4f} -> "
                      f"{v['rms_log_err_truth_fitted']:.4f}")
            if "masking" in result:
                print("  masking uniforms: " + ", ".join(f"{k} = {v}" for k, v in result["masking"].items()))
        return 0
    started = time.monotonic()
    if not args.no_timing:  # before any driver starts: llvmpipe reads LP_NUM_THREADS once
        from .bench import pin_threads

        pin_threads()
    with warnings.catch_warnings():
        # note_fp16's 1e5 m sun overflows half precision: the report shows it as that variant's error
        warnings.simplefilter("ignore", RuntimeWarning)
        report = measure(effect, variants, runs=args.runs, timing=not args.no_timing)
    if args.plot:
        write_plot(report, args.plot)
    print(json.dumps(report, indent=2) if args.json else table_text(report), end="\n" if args.json else "")
    print(f"shadeonce tradeoff: {len(variants)} variants in {time.monotonic() - started:.0f} s", file=sys.stderr)
    return 0
