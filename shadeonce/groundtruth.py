"""Physically based ground truth for the note's sand: what a rough Lambertian patch really reflects.

Issue 7 asks whether the note's view dependent perturbation is "sufficient"; this module gives
the answer to compare with. A `Surface` (shadeonce/heightfield.py) is a periodic Gaussian
heightfield whose baked normal map the shaders sample, so the ground truth and the shaders see
the same bumps. Here are the estimators of the patch's macro reflectance and the analytic
references of issue 7's item 1.

One normalization everywhere, the reflectance factor R(v, l):

    R(v, l) = pi * L_o(v) / (albedo * E)

where E is the irradiance of the directional light on a plane facing it and L_o the radiance
the patch sends towards v, averaged over its projected area. For a flat Lambertian surface
R = l.z: R is in the units of the shader's diffuse term max(dot(n, l), 0) (times albedo and
light colour), so a variant's colour divided by albedo * light_color compares with it directly,
and R / l.z is the reflectance relative to a flat Lambertian surface under the same light.
The BRDF is f = albedo * R / (pi * l.z), so reciprocity reads R(v, l) / l.z == R(l, v) / v.z,
and the directional albedo is (1 / pi) * integral of R(v, l) over the light hemisphere.

Directions are unit vectors in tangent space, z up; view points from the surface to the eye,
light from the surface to the light. Only single scattering is modelled (interreflections
between bumps are dropped, as Smith's model drops them), so a white patch reflects less than
it receives.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from shadeonce.heightfield import NEAREST_OCCLUDER, Surface

__all__ = [
    "Surface", "truth_reflectance", "truth_reflectances", "projected_area_ratio", "visible_fraction",
    "raymarch_reflectance", "smith_lambda", "smith_visible_fraction", "smith_reflectance",
    "oren_nayar", "directional_albedo", "direction", "sweep_cases", "truth_sweep",
    "SWEEP_POLAR_DEG", "SWEEP_RELATIVE_AZIMUTH_DEG",
]

# Issue 7's sweep: polar angles from the flat normal (0 = straight down at the patch; 90, the
# grazing limit, is left out because R / v.z is 0 / 0 there), and the view's azimuth relative
# to the light's. "away_from_light": the sun behind the viewer; "toward_light": looking into it.
SWEEP_POLAR_DEG = tuple(range(0, 81, 10))
SWEEP_RELATIVE_AZIMUTH_DEG = {"away_from_light": 0.0, "side_on": 90.0, "toward_light": 180.0}


def unit(vector, what: str = "direction") -> np.ndarray:
    """The vector normalized; an error naming it if it is zero or points below the patch."""
    d = np.asarray(vector, dtype=np.float64).reshape(3)
    norm = float(np.linalg.norm(d))
    if not np.isfinite(norm) or norm == 0.0:
        raise ValueError(f"{what} must be a finite non-zero 3-vector, got {list(d)}")
    d = d / norm
    if d[2] <= 0.0:
        raise ValueError(f"{what} must point above the patch (z > 0 in tangent space), got {list(d)}")
    return d


def direction(polar_deg: float, azimuth_deg: float) -> np.ndarray:
    """The unit vector polar_deg from +Z, at azimuth_deg from +X towards +Y."""
    t, p = math.radians(polar_deg), math.radians(azimuth_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


# --- the horizon estimator (the ground truth) -------------------------------------------------

def _visible_area(surface: Surface, view: np.ndarray) -> np.ndarray:
    """Per texel, the projected area towards view of its facet if seen, else 0: (n.v) / n.z."""
    return np.where(surface.unoccluded(view), surface.area_normals @ view, 0.0)


def _lit_cosine(surface: Surface, light: np.ndarray) -> np.ndarray:
    """Per texel, max(n.l, 0) where the light reaches the facet centre past the other bumps."""
    return np.where(surface.unoccluded(light), np.maximum(surface.normals @ light, 0.0), 0.0)


def truth_reflectances(surface: Surface, views, lights) -> np.ndarray:
    """(V, L) array of R(view, light) by horizon mapping, every pair at once; see truth_reflectance."""
    views = [unit(v, "view") for v in views]
    lights = [unit(l, "light") for l in lights]
    count = surface.height.size
    seen = np.stack([_visible_area(surface, v).ravel() for v in views])
    lit = np.stack([_lit_cosine(surface, l).ravel() for l in lights])
    cos_view = np.array([v[2] for v in views])
    # einsum, not @: a BLAS product this thin is slower, and erratic when other work shares the cores.
    return np.einsum("vk,lk->vl", seen, lit) / (count * cos_view[:, None])


def truth_reflectance(surface: Surface, view, light) -> float:
    """R(view, light) of the patch by horizon mapping (Max 1988), the module's normalization.

    Each texel centre is a Lambertian microfacet with the baked normal n. It is seen if it faces
    the eye and the view's elevation clears the horizon towards the view's azimuth, lit likewise
    towards the light. R = sum over seen texels of (n.v / n.z) * max(n.l, 0) * lit, divided by
    (texel count * v.z): the facets' cosine weighted by their share of the projected area.
    """
    return float(truth_reflectances(surface, [view], [light])[0, 0])


def projected_area_ratio(surface: Surface, view) -> float:
    """Weak white furnace (Heitz 2014): seen projected area / macro projected area; exactly 1 ideally."""
    v = unit(view, "view")
    return float(np.sum(_visible_area(surface, v)) / (surface.height.size * v[2]))


def visible_fraction(surface: Surface, view, weighted: bool = True) -> float:
    """Share of the front-facing microsurface that the eye sees; Smith predicts 1 / (1 + Lambda).

    weighted: by projected area (n.v / n.z), the measure in which Smith's Lambda is defined;
    otherwise a plain count of front-facing texels (Smith's uncorrelated assumption, stricter).
    """
    v = unit(view, "view")
    facing_area = np.maximum(surface.area_normals @ v, 0.0)
    seen = surface.unoccluded(v)
    if weighted:
        return float(np.sum(facing_area[seen]) / np.sum(facing_area))
    return float(np.count_nonzero(seen) / np.count_nonzero(facing_area > 0))


def truth_sweep(surface: Surface, polar_deg=SWEEP_POLAR_DEG,
                relative_azimuth_deg=SWEEP_RELATIVE_AZIMUTH_DEG) -> np.ndarray:
    """R over issue 7's sweep: array [view polar, light polar, relative azimuth] in the given orders.

    The light is at azimuth 0; the view at each relative azimuth. Horizons are marched once per
    azimuth, so the whole sweep costs three horizon maps and one matrix product per azimuth.
    """
    lights = [direction(t, 0.0) for t in polar_deg]
    out = np.empty((len(polar_deg), len(polar_deg), len(relative_azimuth_deg)))
    for k, azimuth in enumerate(relative_azimuth_deg.values()):
        views = [direction(t, azimuth) for t in polar_deg]
        out[:, :, k] = truth_reflectances(surface, views, lights)
    return out


def sweep_cases(polar_deg=SWEEP_POLAR_DEG, relative_azimuth_deg=SWEEP_RELATIVE_AZIMUTH_DEG):
    """The sweep as a flat list of (azimuth name, view polar, light polar, view, light)."""
    return [(name, tv, tl, direction(tv, azimuth), direction(tl, 0.0))
            for name, azimuth in relative_azimuth_deg.items() for tv in polar_deg for tl in polar_deg]


# --- the ray-marching estimator (the cross-check) ---------------------------------------------

def _bilinear(field: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Periodic bilinear lookup; texel (i, j) sits at x = j, y = i (the horizon maps' convention)."""
    rows, cols = field.shape[:2]
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    j0 = x0.astype(np.int64) % cols
    i0 = y0.astype(np.int64) % rows
    j1, i1 = (j0 + 1) % cols, (i0 + 1) % rows
    if field.ndim == 3:
        fx, fy = fx[:, None], fy[:, None]
    return ((field[i0, j0] * (1 - fx) + field[i0, j1] * fx) * (1 - fy)
            + (field[i1, j0] * (1 - fx) + field[i1, j1] * fx) * fy)


def _first_hit(height: np.ndarray, start: np.ndarray, down: np.ndarray, step: float) -> np.ndarray:
    """Where rays from start (K, 3) along down (z < 0) first meet the bilinear heights, refined
    by bisection to a thousandth of a texel."""
    t = np.zeros(len(start))
    t_hit = np.full(len(start), np.nan)
    active = np.arange(len(start))
    lowest = float(height.min())
    while active.size:
        t_next = t[active] + step
        p = start[active] + t_next[:, None] * down
        below = p[:, 2] <= _bilinear(height, p[:, 0], p[:, 1])
        if np.any(below):
            lo, hi = t[active[below]], t_next[below]
            origin = start[active[below]]
            for _ in range(int(math.ceil(math.log2(step / 1e-3)))):
                mid = (lo + hi) / 2
                q = origin + mid[:, None] * down
                inside = q[:, 2] <= _bilinear(height, q[:, 0], q[:, 1])
                hi = np.where(inside, mid, hi)
                lo = np.where(inside, lo, mid)
            t_hit[active[below]] = hi
        t[active] = t_next
        active = active[~below & (p[:, 2] > lowest)]
    return start + t_hit[:, None] * down


def _escapes(height: np.ndarray, origin: np.ndarray, up: np.ndarray, step: float) -> np.ndarray:
    """Whether rays from origin (K, 3) along up (z > 0) leave the bumps without entering them.
    The first NEAREST_OCCLUDER texels are skipped: there the facet's own n.l decides, as in
    the horizon maps, so both estimators treat a facet's immediate neighbourhood alike."""
    top = float(height.max())
    free = np.ones(len(origin), dtype=bool)
    t = NEAREST_OCCLUDER
    active = np.arange(len(origin))
    while active.size:
        p = origin[active] + t * up
        blocked = p[:, 2] < _bilinear(height, p[:, 0], p[:, 1])
        free[active[blocked]] = False
        active = active[~blocked & (p[:, 2] <= top)]
        t += step
    return free


def raymarch_reflectance(surface: Surface, view, light, rays_per_side: int | None = None,
                         seed: int = 0, step: float = 0.25) -> float:
    """R(view, light) by first-hit ray marching with shadow rays, same normalization as the truth.

    Eye rays start on a jittered grid (rays_per_side^2, default one per texel) on a plane above
    every bump, so they sample the macro projected area uniformly; each marches down the bilinear
    heights (periodic) to its first hit, takes the baked normal there (bilinear, renormalized)
    and a shadow ray towards the light. R = mean over eye rays of max(n.l, 0) * unshadowed.
    """
    v, l = unit(view, "view"), unit(light, "light")
    rows, cols = surface.size
    side = rays_per_side or max(rows, cols)
    rng = np.random.default_rng(seed)
    grid_y, grid_x = np.meshgrid(np.arange(side), np.arange(side), indexing="ij")
    start = np.stack([
        (grid_x.ravel() + rng.random(side * side)) * cols / side,
        (grid_y.ravel() + rng.random(side * side)) * rows / side,
        np.full(side * side, float(surface.height.max()) + 1e-6),
    ], axis=1)
    hits = _first_hit(surface.height, start, -v, step)
    normals = _bilinear(surface.normals, hits[:, 0], hits[:, 1])
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    cosine = np.maximum(normals @ l, 0.0)
    shade = np.zeros(len(hits))
    facing = cosine > 0
    shade[facing] = cosine[facing] * _escapes(surface.height, hits[facing], l, step)
    return float(np.mean(shade))


# --- analytic references ----------------------------------------------------------------------

def smith_lambda(cos_theta, alpha):
    """Smith's Lambda for Gaussian slopes (Beckmann): (erf(a) - 1) / 2 + exp(-a^2) / (2 a sqrt(pi)),
    a = cot(theta) / alpha, alpha = sqrt(2) * the RMS slope along the direction's azimuth
    (for isotropic slopes, the total RMS slope)."""
    c = float(np.clip(cos_theta, -1.0, 1.0))
    if c >= 1.0:
        return 0.0
    a = c / (math.sqrt(1 - c * c) * alpha)
    if a > 30.0:
        return 0.0
    return (math.erf(a) - 1) / 2 + math.exp(-a * a) / (2 * a * math.sqrt(math.pi))


def smith_visible_fraction(cos_theta: float, alpha: float) -> float:
    """Smith's masking G1 = 1 / (1 + Lambda): the seen share of the front-facing microsurface."""
    return 1.0 / (1.0 + smith_lambda(cos_theta, alpha))


def smith_reflectance(rms_slope: float, view, light, samples: int = 241) -> float:
    """R(view, light) of Lambertian microfacets with Gaussian slopes (total RMS rms_slope) and
    Smith masking-shadowing, in the module's normalization:

        R = (1 / v.z) * E_slopes[(m.v)+ (m.l)+ / m.z] * G2,

    the slope expectation done numerically on a samples^2 grid over +-6 sigma per axis. G2 is
    Smith's height-direction correlated form (Heitz 2014, after Ginneken et al. 1998):
    1 / (1 + max(Lv, Ll) + lam(phi) * min(Lv, Ll)), lam(phi) = 4.41 phi / (4.41 phi + 1),
    phi the azimuth between view and light: a light behind the eye (phi = 0) lights what the
    eye sees, the note's "looking away from the light, the sand is bright".
    """
    v, l = unit(view, "view"), unit(light, "light")
    if rms_slope <= 0:
        return float(l[2])
    sigma = rms_slope / math.sqrt(2)
    s = np.linspace(-6 * sigma, 6 * sigma, samples)
    weight = np.exp(-s ** 2 / (2 * sigma ** 2))
    weight = np.outer(weight, weight)
    weight /= weight.sum()
    p, q = np.meshgrid(s, s, indexing="ij")
    # Unnormalized normal (-p, -q, 1): (m.v)(m.l)/m.z = (n.v)(n.l)/|n|.
    nv = -p * v[0] - q * v[1] + v[2]
    nl = -p * l[0] - q * l[1] + l[2]
    cosines = np.maximum(nv, 0) * np.maximum(nl, 0) / np.sqrt(1 + p * p + q * q)
    lam_v, lam_l = smith_lambda(v[2], rms_slope), smith_lambda(l[2], rms_slope)
    phi = _relative_azimuth(v, l)
    correlation = 4.41 * phi / (4.41 * phi + 1)
    g2 = 1.0 / (1.0 + max(lam_v, lam_l) + correlation * min(lam_v, lam_l))
    return float(np.sum(weight * cosines) * g2 / v[2])


def oren_nayar(sigma: float, view, light) -> float:
    """Oren and Nayar's qualitative model (1994) as R(view, light):

        R = l.z * (A + B * max(0, cos(phi)) * sin(alpha) * tan(beta)),
        A = 1 - 0.5 s2 / (s2 + 0.33), B = 0.45 s2 / (s2 + 0.09), s2 = sigma^2,

    alpha = max, beta = min of the two polar angles, phi the azimuth between them. sigma is in
    radians; for a heightfield take Surface.oren_nayar_sigma, the RMS facet tilt angle (the
    standard deviation of the facet slope angle in Oren and Nayar's V-cavity terms).
    """
    v, l = unit(view, "view"), unit(light, "light")
    s2 = sigma * sigma
    a = 1 - 0.5 * s2 / (s2 + 0.33)
    b = 0.45 * s2 / (s2 + 0.09)
    theta_v, theta_l = math.acos(min(v[2], 1.0)), math.acos(min(l[2], 1.0))
    alpha, beta = max(theta_v, theta_l), min(theta_v, theta_l)
    cos_phi = math.cos(_relative_azimuth(v, l))
    return float(l[2] * (a + b * max(0.0, cos_phi) * math.sin(alpha) * math.tan(beta)))


def _relative_azimuth(v: np.ndarray, l: np.ndarray) -> float:
    """The angle in [0, pi] between the horizontal parts of v and l (0 if either is vertical)."""
    hv, hl = math.hypot(v[0], v[1]), math.hypot(l[0], l[1])
    if hv < 1e-12 or hl < 1e-12:
        return 0.0
    return math.acos(float(np.clip((v[0] * l[0] + v[1] * l[1]) / (hv * hl), -1.0, 1.0)))


def directional_albedo(fn: Callable[[np.ndarray, np.ndarray], float], view,
                       polar_points: int = 16, azimuth_points: int = 32) -> float:
    """(1 / pi) * integral over the light hemisphere of fn(view, light) d(light): the share of the
    incoming energy that a white surface sends back for this view (1 for flat Lambert, R = l.z).

    fn is any R(view, light) in the module's normalization, e.g.
    lambda v, l: truth_reflectance(surface, v, l). Gauss-Legendre in cos(polar) on (0, 1),
    evenly spaced azimuths starting at the view's (so toward and away from the light are sampled).
    """
    v = unit(view, "view")
    nodes, weights = np.polynomial.legendre.leggauss(polar_points)
    mu, mu_weight = (nodes + 1) / 2, weights / 2
    start = math.atan2(v[1], v[0])
    total = 0.0
    for m, w in zip(mu, mu_weight):
        sin_polar = math.sqrt(1 - m * m)
        for k in range(azimuth_points):
            phi = start + 2 * math.pi * k / azimuth_points
            light = np.array([sin_polar * math.cos(phi), sin_polar * math.sin(phi), m])
            total += w * fn(v, light)
    return float(total * 2 * math.pi / azimuth_points / math.pi)
