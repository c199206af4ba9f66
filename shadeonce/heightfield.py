"""A periodic random heightfield (the sand patch of the ground truth) and its horizon maps.

Units and axes: one texel is one length unit; heights are in texels too. Array row i is the
tangent-space y (texture v), column j is x (texture u), as DESIGN.md's texture convention, so
the baked normal map can be handed to the shaders unchanged and both see the same bumps.

The heights are Gaussian noise filtered by a Gaussian spectrum (a Gaussian random process, so
its slopes are Gaussian too: the distribution Smith's Beckmann Lambda assumes). The slopes are
the central differences of the heights, the same ones the normal map stores; `rms_slope` is
their total RMS, sqrt(mean(hx^2 + hy^2)), i.e. Beckmann's alpha (each axis has alpha / sqrt 2).

Horizon maps (Max 1988): for an azimuth phi, the tangent of the horizon elevation seen from
every texel centre towards phi, max over s > 0 of (h(p + s d) - h(p)) / s with bilinear heights
and periodic wrap. A direction of that azimuth is unoccluded at p when the tangent of its
elevation exceeds it. Each azimuth is marched once and cached; a lower elevation than the
march covers extends the march instead of redoing it.
"""
from __future__ import annotations

import math

import numpy as np

# Why 8: features several texels wide keep central differences within a fraction of a percent
# of the true slopes, and a 256^2 patch still holds about a thousand independent bumps.
DEFAULT_CORRELATION = 8.0
HORIZON_STEP = 0.5          # texels between height samples near the facet
FARTHEST_HORIZON_STEP = 2.0  # far away: a quarter of a bump, so no crest falls between samples
NEAREST_OCCLUDER = 0.5      # closer than this the facet's own normal decides (n.v > 0)
# In periods. Horizons are exact for elevations above atan(height range / reach); one period
# covers all but the last degree or two above the horizon, where almost nothing is lit anyway.
LONGEST_HORIZON_RAY = 1.0


class Surface:
    """A periodic heightfield with its central-difference slopes, normals and horizon maps."""

    def __init__(self, height: np.ndarray):
        height = np.asarray(height, dtype=np.float64)
        if height.ndim != 2 or min(height.shape) < 3:
            raise ValueError(f"Surface: height must be a 2-D array at least 3x3, got shape {height.shape}")
        self.height = height
        self.slopes = central_slopes(height)
        # Unnormalized normal (-hx, -hy, 1): its dot with v is (n.v) / n.z, the projected area
        # of one texel's microfacet per unit macro area, which is why it is kept apart.
        self.area_normals = np.stack([-self.slopes[..., 0], -self.slopes[..., 1], np.ones_like(height)], axis=-1)
        self.normals = self.area_normals / np.linalg.norm(self.area_normals, axis=-1, keepdims=True)
        self.height_range = float(height.max() - height.min())
        self._horizons: dict[float, tuple[float, np.ndarray]] = {}

    @classmethod
    def random(cls, size: int = 256, rms_slope: float = 0.5, seed: int = 0,
               correlation: float = DEFAULT_CORRELATION) -> "Surface":
        """A size x size sand-like patch whose central-difference slopes have total RMS rms_slope."""
        if size < 8 or rms_slope <= 0 or correlation <= 0:
            raise ValueError(f"Surface.random: need size >= 8, rms_slope > 0, correlation > 0; "
                             f"got size={size}, rms_slope={rms_slope}, correlation={correlation}")
        rng = np.random.default_rng(seed)
        noise = rng.standard_normal((size, size))
        k = 2 * np.pi * np.fft.fftfreq(size)
        k2 = k[:, None] ** 2 + k[None, :] ** 2
        # Amplitude exp(-k^2 c^2 / 4) gives the autocorrelation exp(-r^2 / c^2).
        spectrum = np.fft.fft2(noise) * np.exp(-k2 * correlation ** 2 / 4)
        spectrum[0, 0] = 0.0
        height = np.fft.ifft2(spectrum).real
        slopes = central_slopes(height)
        height *= rms_slope / math.sqrt(np.mean(np.sum(slopes ** 2, axis=-1)))
        return cls(height)

    @property
    def size(self) -> tuple[int, int]:
        return self.height.shape

    @property
    def rms_slope(self) -> float:
        """Measured total RMS slope sqrt(mean(hx^2 + hy^2)): Beckmann's alpha."""
        return float(math.sqrt(np.mean(np.sum(self.slopes ** 2, axis=-1))))

    def rms_slope_along(self, azimuth: float) -> float:
        """sqrt(2) * the RMS of the slope along azimuth: the alpha Smith's Lambda needs for that azimuth."""
        along = self.slopes[..., 0] * math.cos(azimuth) + self.slopes[..., 1] * math.sin(azimuth)
        return float(math.sqrt(2 * np.mean(along ** 2)))

    @property
    def oren_nayar_sigma(self) -> float:
        """Oren-Nayar's sigma (radians): the RMS tilt angle of the facets, sqrt(mean(acos(n.z)^2))."""
        tilt = np.arccos(np.clip(self.normals[..., 2], -1.0, 1.0))
        return float(math.sqrt(np.mean(tilt ** 2)))

    def normal_map_texture(self) -> np.ndarray:
        """(H, W, 4) RGBA in [0, 1]: rgb = n * 0.5 + 0.5 (tangent space, +Z up), alpha = 1."""
        rgb = self.normals * 0.5 + 0.5
        return np.concatenate([rgb, np.ones(self.height.shape + (1,))], axis=-1)

    def horizon(self, azimuth: float, min_tan_elevation: float) -> np.ndarray:
        """Tangent of the horizon elevation towards azimuth at every texel, exact for elevations
        whose tangent is at least min_tan_elevation (farther heights cannot reach such a ray)."""
        key = round(math.atan2(math.sin(azimuth), math.cos(azimuth)), 9)
        longest = LONGEST_HORIZON_RAY * max(self.height.shape)
        reach = min(longest, self.height_range / max(min_tan_elevation, 1e-12) + 2 * HORIZON_STEP)
        marched, tangents = self._horizons.get(key, (0.0, None))
        if tangents is None or reach > marched:
            tangents = march_horizon(self.height, key, marched, reach, tangents)
            self._horizons[key] = (reach, tangents)
        return tangents

    def unoccluded(self, direction: np.ndarray) -> np.ndarray:
        """Boolean map: the texel centre sees along direction (unit, z up) past every other bump,
        and faces it (n.d > 0). For a view that is visibility (masking), for a light, lighting."""
        d = np.asarray(direction, dtype=np.float64)
        facing = self.area_normals @ d > 0
        horizontal = math.hypot(d[0], d[1])
        if horizontal < 1e-12:
            return facing
        tan_elevation = d[2] / horizontal
        if tan_elevation <= 0:
            return np.zeros(self.height.shape, dtype=bool)
        return facing & (tan_elevation > self.horizon(math.atan2(d[1], d[0]), tan_elevation))


def central_slopes(height: np.ndarray) -> np.ndarray:
    """(H, W, 2) slopes (dh/dx, dh/dy) by periodic central differences; x along columns."""
    hx = (np.roll(height, -1, axis=1) - np.roll(height, 1, axis=1)) / 2
    hy = (np.roll(height, -1, axis=0) - np.roll(height, 1, axis=0)) / 2
    return np.stack([hx, hy], axis=-1)


def horizon_steps(reach: float) -> np.ndarray:
    """Distances at which horizon rays sample the heights, up to reach. The gap grows with the
    distance (a far crest changes the horizon's tangent by height / distance), within
    [HORIZON_STEP, FARTHEST_HORIZON_STEP]; the list is the same for every reach, so a longer
    march extends a shorter one exactly."""
    steps = [NEAREST_OCCLUDER]
    while steps[-1] < reach:
        steps.append(steps[-1] + min(max(steps[-1] / 16, HORIZON_STEP), FARTHEST_HORIZON_STEP))
    return np.array([s for s in steps if s <= reach])


def march_horizon(height: np.ndarray, azimuth: float, start: float, reach: float,
                  tangents: np.ndarray | None) -> np.ndarray:
    """Max of (h(p + s d) - h(p)) / s over the steps s in (start, reach], folded into tangents."""
    rows, cols = height.shape
    # A wrap-padded copy lets every shift be a slice: the offset modulo the period, plus one
    # more row and column for the bilinear neighbour.
    padded = np.pad(height, ((0, rows + 1), (0, cols + 1)), mode="wrap")
    best = np.full(height.shape, -np.inf) if tangents is None else tangents.copy()
    cos_a, sin_a = math.cos(azimuth), math.sin(azimuth)
    shifted = np.empty_like(height)
    for s in horizon_steps(reach):
        if s <= start:
            continue
        dx, dy = s * cos_a, s * sin_a
        jx, iy = math.floor(dx), math.floor(dy)
        fx, fy = dx - jx, dy - iy
        j0, i0 = jx % cols, iy % rows
        np.multiply(padded[i0:i0 + rows, j0:j0 + cols], (1 - fx) * (1 - fy), out=shifted)
        shifted += padded[i0:i0 + rows, j0 + 1:j0 + 1 + cols] * (fx * (1 - fy))
        shifted += padded[i0 + 1:i0 + 1 + rows, j0:j0 + cols] * ((1 - fx) * fy)
        shifted += padded[i0 + 1:i0 + 1 + rows, j0 + 1:j0 + 1 + cols] * (fx * fy)
        shifted -= height
        shifted *= 1.0 / s
        np.maximum(best, shifted, out=best)
    return best
