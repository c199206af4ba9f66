"""The ground truth against physics: furnace, Smith, reciprocity, estimator agreement, energy."""
from __future__ import annotations

import math

import numpy as np
import pytest

from dsl.interp import TextureData
from shadeonce.groundtruth import (
    Surface, direction, directional_albedo, oren_nayar, projected_area_ratio, raymarch_reflectance,
    smith_lambda, smith_reflectance, smith_visible_fraction, sweep_cases, truth_reflectance,
    truth_sweep, visible_fraction,
)
from shadeonce.heightfield import march_horizon


@pytest.fixture(scope="module")
def sand():
    return Surface.random(256, rms_slope=0.5, seed=1)


@pytest.fixture(scope="module")
def rough_sand():
    return Surface.random(256, rms_slope=1.0, seed=3)


def test_random_surface_is_seeded_and_has_the_requested_slope():
    a = Surface.random(64, rms_slope=0.7, seed=5)
    b = Surface.random(64, rms_slope=0.7, seed=5)
    c = Surface.random(64, rms_slope=0.7, seed=6)
    assert a.height.tobytes() == b.height.tobytes()
    assert not np.array_equal(a.height, c.height)
    assert a.rms_slope == pytest.approx(0.7, rel=1e-12)
    assert abs(a.height.mean()) < 1e-12


def test_normal_map_follows_the_texture_convention():
    rows, cols = 32, 64
    j = np.arange(cols)
    # Height rising with u (columns) only: the normal leans towards -x, never along y.
    height = np.tile(np.sin(2 * np.pi * j / cols) * 3.0, (rows, 1))
    surface = Surface(height)
    texels = surface.normal_map_texture()
    assert texels.shape == (rows, cols, 4)
    assert texels.min() >= 0.0 and texels.max() <= 1.0
    assert np.all(texels[..., 3] == 1.0)
    decoded = texels[..., :3] * 2 - 1
    np.testing.assert_allclose(decoded, surface.normals, atol=1e-15)
    rising = np.cos(2 * np.pi * j / cols) > 0.1
    assert np.all(decoded[:, rising, 0] < 0)
    np.testing.assert_allclose(decoded[..., 1], 0.0, atol=1e-15)
    # The interpreter samples row i, column j at the texel centre, as the shaders will.
    texture = TextureData("normal_map", texels, mipmapped=False)
    i, jj = 5, 17
    sampled = texture.bilinear(0, np.array([(jj + 0.5) / cols]), np.array([(i + 0.5) / rows]))
    np.testing.assert_allclose(sampled[0], texels[i, jj], atol=1e-12)


def test_flat_patch_is_lambertian():
    flat = Surface(np.zeros((16, 16)))
    for view, light in [((0, 0, 1), (0.6, 0, 0.8)), (direction(70, 180), direction(50, 0))]:
        light = np.asarray(light, dtype=float) / np.linalg.norm(light)
        assert truth_reflectance(flat, view, light) == pytest.approx(light[2], abs=1e-12)
        assert smith_reflectance(0.0, view, light) == pytest.approx(light[2], abs=1e-12)
        assert oren_nayar(0.0, view, light) == pytest.approx(light[2], abs=1e-12)


@pytest.mark.parametrize("polar", [0, 20, 40, 50, 60])
def test_weak_white_furnace(sand, rough_sand, polar):
    """Heitz 2014: the seen facets' projected areas add up to the macro projected area."""
    for surface in (sand, rough_sand):
        for azimuth in (0, 90, 200):
            ratio = projected_area_ratio(surface, direction(polar, azimuth))
            assert ratio == pytest.approx(1.0, abs=0.01), (surface.rms_slope, polar, azimuth, ratio)


@pytest.mark.parametrize("polar", [50, 60, 70, 80])
def test_visible_fraction_matches_smith(sand, rough_sand, polar):
    for surface in (sand, rough_sand):
        for azimuth in (0, 135):
            view = direction(polar, azimuth)
            alpha = surface.rms_slope_along(math.radians(azimuth))
            expected = smith_visible_fraction(view[2], alpha)
            measured = visible_fraction(surface, view)
            assert measured == pytest.approx(expected, rel=0.02), (surface.rms_slope, polar, azimuth)


def test_smith_lambda_limits():
    assert smith_lambda(1.0, 0.5) == 0.0
    assert smith_lambda(math.cos(math.radians(30)), 0.1) == pytest.approx(0.0, abs=1e-12)
    # Grazing views see Lambda grow like alpha * tan(theta) / (2 sqrt(pi)).
    c = math.cos(math.radians(89.9))
    assert smith_lambda(c, 0.5) == pytest.approx(0.5 * math.tan(math.radians(89.9)) / (2 * math.sqrt(math.pi)), rel=0.01)


RECIPROCAL_PAIRS = [
    (direction(60, 180), direction(30, 0)),
    (direction(75, 0), direction(45, 0)),
    (direction(70, 90), direction(20, 0)),
    (direction(0, 0), direction(80, 0)),
]


@pytest.mark.parametrize("view, light", RECIPROCAL_PAIRS)
def test_reciprocity(sand, view, light):
    """f(v, l) = f(l, v), i.e. R(v, l) / l.z = R(l, v) / v.z, for the truth and both references."""
    estimators = [
        lambda v, l: truth_reflectance(sand, v, l),
        lambda v, l: smith_reflectance(sand.rms_slope, v, l),
        lambda v, l: oren_nayar(sand.oren_nayar_sigma, v, l),
    ]
    for estimate in estimators:
        forward = estimate(view, light) / light[2]
        backward = estimate(light, view) / view[2]
        assert forward == pytest.approx(backward, rel=0.01)


def test_raymarch_reciprocity(sand):
    view, light = direction(60, 180), direction(40, 0)
    forward = raymarch_reflectance(sand, view, light) / light[2]
    backward = raymarch_reflectance(sand, light, view) / view[2]
    assert forward == pytest.approx(backward, rel=0.01)


@pytest.mark.parametrize("view, light", [
    (direction(60, 180), direction(60, 0)),   # toward the light
    (direction(70, 0), direction(50, 0)),     # away from it
    (direction(75, 90), direction(75, 0)),    # side-on, both low
    (direction(0, 0), direction(80, 0)),      # overhead eye, low sun
])
def test_horizon_and_raymarching_agree(sand, view, light):
    horizon = truth_reflectance(sand, view, light)
    marched = raymarch_reflectance(sand, view, light)
    assert marched == pytest.approx(horizon, rel=0.02)


def test_rough_horizon_and_raymarching_agree(rough_sand):
    view, light = direction(60, 180), direction(60, 0)
    assert raymarch_reflectance(rough_sand, view, light) == pytest.approx(
        truth_reflectance(rough_sand, view, light), rel=0.02)


def test_the_notes_observation(sand):
    """At a grazing view the sand is dark looking toward the sun and bright looking away."""
    light = direction(70, 0)
    toward = truth_reflectance(sand, direction(70, 180), light)
    away = truth_reflectance(sand, direction(70, 0), light)
    flat = light[2]
    assert toward < 0.8 * flat < flat < away


def test_truth_and_smith_agree_roughly(sand):
    """Smith's model is close to exact for Gaussian surfaces; a gross error in either shows here."""
    for view, light in RECIPROCAL_PAIRS:
        assert smith_reflectance(sand.rms_slope, view, light) == pytest.approx(
            truth_reflectance(sand, view, light), rel=0.05, abs=0.005)


def test_energy(sand):
    """A white surface sends back no more than it receives; flat Lambert sends back all of it."""
    lambert = directional_albedo(lambda v, l: l[2], direction(40, 0))
    assert lambert == pytest.approx(1.0, abs=1e-9)
    for polar in (0, 60):
        view = direction(polar, 30)
        truth = directional_albedo(lambda v, l: truth_reflectance(sand, v, l), view, 8, 12)
        smith = directional_albedo(lambda v, l: smith_reflectance(sand.rms_slope, v, l, 101), view, 8, 12)
        oren = directional_albedo(lambda v, l: oren_nayar(sand.oren_nayar_sigma, v, l), view, 8, 12)
        # Single scattering loses what bounces between bumps, but only a little at this slope.
        assert 0.8 < truth < 1.0
        assert 0.8 < smith < 1.0
        assert 0.5 < oren < 1.0


def test_sweep_shape_and_consistency(sand):
    swept = truth_sweep(sand)
    cases = sweep_cases()
    assert swept.shape == (9, 9, 3) and len(cases) == 243
    name, view_polar, light_polar, view, light = cases[81 * 1 + 9 * 5 + 7]
    assert name == "side_on" and (view_polar, light_polar) == (50, 70)
    assert swept[5, 7, 1] == pytest.approx(truth_reflectance(sand, view, light), rel=1e-12)
    assert np.all(swept > 0) and np.all(np.isfinite(swept))


def test_extended_horizon_equals_a_fresh_march(sand):
    short = march_horizon(sand.height, 0.3, 0.0, 20.0, None)
    extended = march_horizon(sand.height, 0.3, 20.0, 60.0, short)
    fresh = march_horizon(sand.height, 0.3, 0.0, 60.0, None)
    assert np.array_equal(extended, fresh)
    assert np.any(short != fresh)


def test_bad_directions_are_named(sand):
    with pytest.raises(ValueError, match="view must point above the patch"):
        truth_reflectance(sand, (0, 0, -1), (0, 0, 1))
    with pytest.raises(ValueError, match="light must be a finite non-zero"):
        smith_reflectance(0.5, (0, 0, 1), (0, 0, 0))
    with pytest.raises(ValueError, match="rms_slope > 0"):
        Surface.random(64, rms_slope=0.0)
