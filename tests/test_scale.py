"""The flagship does not depend on the length of its view and light vectors (issue 13).

A scene authored in kilometres or in millimetres puts view_ts and light_ts anywhere from 1e-6 to
1e6 units; the effect normalizes them, so with guards on (dsl/passes/guards.py) the colour must not
depend on their lengths:
* scaled by powers of two (exact in fp32) the fp32 colour is the same to the bit, on the
  interpreter and on Mesa llvmpipe;
* scaled by any factor in [1e-6, 1e6] it moves by at most 1e-6, on every sample whose colour is
  well conditioned in fp32 (moving every input and op by two fp32 roundings moves the fp64 colour
  by at most 1e-6; the few others are counted);
* against a NumPy formula of the note written here, independent of the DSL: within 1e-12 in fp64
  and 1e-5 in fp32 (interpreter and llvmpipe), for lengths from 1e-6 to 1e6.
"""
from __future__ import annotations

import runpy

import numpy as np
import pytest

import backends
from dsl.domain import unit_vectors
from dsl.host import prepare_inputs, user_input_names
from dsl.interp import evaluate
from dsl.pipeline import build
from dsl.scene import load_scene
from shadeonce.check import DRIVERS
from shadeonce.stability import ill_conditioned

from conftest import FLAGSHIP, ROOT

N = 4096


@pytest.fixture(scope="module")
def flagship_default():
    effect = runpy.run_path(str(FLAGSHIP))["effect"]
    return build(effect, load_scene(str(ROOT / "examples" / "scenes" / "default.toml")))


@pytest.fixture(scope="module")
def glsl(flagship_default):
    return backends.get_backend("glsl").emit(flagship_default, spirv_counts=False)


def fp32(a) -> np.ndarray:
    return np.asarray(a, dtype=np.float32).astype(np.float64)


def scene_inputs(seed: int, strength: float = 1.0) -> dict:
    """Unit view and light vectors in fp32, 8-bit texels read at texel centres, fixed uniforms."""
    rng = np.random.default_rng(seed)
    texels = lambda: np.round(rng.uniform(0, 1, (8, 8, 4)) * 255) / 255  # noqa: E731
    return {"uv": (rng.integers(0, 8, (N, 2)) + 0.5) / 8, "normal_map": texels(), "albedo_map": texels(),
            "view_ts": fp32(unit_vectors(rng, N)), "light_ts": fp32(unit_vectors(rng, N)),
            "strength": np.float64(strength), "ambient": np.array([0.2, 0.25, 0.3]),
            "light_color": np.array([1.0, 0.9, 0.8])}


def colour(program, given, precision="fp32", emitted=None) -> np.ndarray:
    inputs = prepare_inputs(program, "fragment", given)
    if emitted is not None:
        return np.asarray(DRIVERS["glsl"](emitted, inputs, N, set(), {}), dtype=np.float64)
    return evaluate(program.fragment, inputs, precision, n=N)["color"].astype(np.float64)


def scaled(given, s, t) -> dict:
    return dict(given, view_ts=given["view_ts"] * s, light_ts=given["light_ts"] * t)


def test_powers_of_two_change_nothing(flagship_default, glsl):
    given = scene_inputs(1)
    for run in ({}, {"emitted": glsl}):
        base = colour(flagship_default, given, **run)
        for k in (-20, -13, -7, -1, 3, 9, 20):  # lengths 1e-6 to 1e6
            got = colour(flagship_default, scaled(given, 2.0 ** k, 2.0 ** (-k // 2)), **run)
            np.testing.assert_array_equal(got, base, err_msg=f"2^{k} {run and 'driver'}")


@pytest.mark.parametrize("strength", [1.0, 4.0])
def test_any_factor_moves_a_well_conditioned_colour_by_at_most_1e_6(flagship_default, glsl, strength):
    given = scene_inputs(2, strength)
    noisy = ill_conditioned(flagship_default.fragment, prepare_inputs(flagship_default, "fragment", given), N,
                            "fp32", 1e-6)
    assert noisy.mean() < 0.1
    rng = np.random.default_rng(3)
    factors = np.r_[np.logspace(-6, 6, 13), 10.0 ** rng.uniform(-6, 6, 8)]
    for run in ({}, {"emitted": glsl}):
        base = colour(flagship_default, given, **run)
        for s in factors:
            for t in (s, 1.0, 10.0 ** rng.uniform(-6, 6)):
                moved = np.abs(colour(flagship_default, scaled(given, s, t), **run) - base).max(axis=1)
                assert moved[~noisy].max() <= 1e-6, (s, t, run and "driver", moved[~noisy].max())


# ----- the flagship against an independent formula ----------------------------------------------------

def note_formula(given) -> np.ndarray:
    """The note's default scene in NumPy, fp64: SCALE = 1 - |v.z|, LIGHTPROJ = (l.x, l.y, 0),
    textures read at texel centres."""
    v = given["view_ts"] / np.linalg.norm(given["view_ts"], axis=1, keepdims=True)
    l = given["light_ts"] / np.linalg.norm(given["light_ts"], axis=1, keepdims=True)
    col, row = np.floor(given["uv"] * 8).astype(int).T
    n = given["normal_map"][row, col, :3] * 2 - 1
    albedo = given["albedo_map"][row, col]
    scale = np.clip(1 - np.abs(v[:, 2]), 0, 1)
    light_proj = l * [1.0, 1.0, 0.0]
    perturb = given["strength"] * (scale * np.sum(v * l, axis=1))[:, None] * light_proj
    n2 = n + perturb
    n2 /= np.linalg.norm(n2, axis=1, keepdims=True)
    diffuse = np.maximum(np.sum(n2 * l, axis=1), 0)
    rgb = albedo[:, :3] * (given["ambient"] + given["light_color"] * diffuse[:, None])
    return np.concatenate([rgb, albedo[:, 3:]], axis=1)


def test_flagship_matches_the_note_for_vectors_of_any_length(flagship_default, glsl):
    rng = np.random.default_rng(4)
    given = scene_inputs(5)
    given["view_ts"] = fp32(given["view_ts"] * 10.0 ** rng.uniform(-6, 6, (N, 1)))
    given["light_ts"] = fp32(given["light_ts"] * 10.0 ** rng.uniform(-6, 6, (N, 1)))
    want = note_formula(given)
    assert np.abs(colour(flagship_default, given, "fp64") - want).max() <= 1e-12
    noisy = ill_conditioned(flagship_default.fragment, prepare_inputs(flagship_default, "fragment", given), N,
                            "fp32", 1e-5)
    assert noisy.mean() < 0.01
    for run in ({"precision": "fp32"}, {"emitted": glsl}):
        err = np.abs(colour(flagship_default, given, **run) - want).max(axis=1)
        assert err[~noisy].max() <= 1e-5, run


def test_the_old_guard_fails_the_formula(flagship_default, monkeypatch):
    """Planted: the guard of before issue 13 shortens vectors below 0.0078 and the test sees it."""
    from dsl.passes import guards

    monkeypatch.setattr(guards, "FLOOR", 2.0 ** -14)
    program = build(runpy.run_path(str(FLAGSHIP))["effect"], load_scene(str(ROOT / "examples/scenes/default.toml")))
    given = scene_inputs(5)
    given["light_ts"] = given["light_ts"] * 0.002  # the light 0.002 units away
    assert np.abs(colour(program, given, "fp64") - note_formula(given)).max() > 0.1
    assert np.abs(colour(flagship_default, given, "fp64") - note_formula(given)).max() <= 1e-12



# ----- range reduction: a sun 100 km away in a half-precision fragment stage --------------------------

def beach_draw(n: int, sun_distance: float, seed: int = 6) -> dict:
    """A vertex-stage input for n vertices of a flat patch 20 m across (tangent space: the normal
    +z), the eye 20 m away, a point light sun_distance away 12 degrees up."""
    rng = np.random.default_rng(seed)
    up = np.radians(12.0)
    return {"position": np.c_[rng.uniform(-10, 10, (n, 2)), np.zeros(n)], "normal": np.tile([0.0, 0.0, 1.0], (n, 1)),
            "tangent": np.tile([1.0, 0.0, 0.0, 1.0], (n, 1)), "uv": rng.uniform(0, 1, (n, 2)),
            "model": np.eye(4), "normal_matrix": np.eye(3), "view_proj": np.eye(4),
            "eye_pos": np.array([0.0, -20.0, 3.0]),
            "light_pos": np.array([0.0, sun_distance * np.cos(up), sun_distance * np.sin(up), 1.0])}


def shade(program, draw, textures, fragment_precision: str) -> np.ndarray:
    """The vertex stage in fp32, its varyings handed to the fragment stage as they are (at the
    vertices, interpolation is the identity), the fragment stage in `fragment_precision`."""
    n = len(draw["position"])
    vertex_inputs = prepare_inputs(program, "vertex", {k: draw[k] for k in user_input_names(program, "vertex")})
    varyings = evaluate(program.vertex, vertex_inputs, "fp32", n=n)
    given = {**textures, "strength": np.float64(1.0), "ambient": np.array([0.2, 0.25, 0.3]),
             "light_color": np.array([1.0, 0.9, 0.8])}
    given.update({k: varyings[k].astype(np.float64) for k in ("uv", "view_ts", "light_ts")})
    inputs = prepare_inputs(program, "fragment", {k: given[k] for k in user_input_names(program, "fragment")})
    return evaluate(program.fragment, inputs, fragment_precision, n=n)["color"].astype(np.float64)


@pytest.fixture(scope="module")
def range_programs():
    effect = runpy.run_path(str(FLAGSHIP))["effect"]
    scenes = ROOT / "examples" / "scenes"
    return build(effect, load_scene(str(scenes / "default.toml"))), build(effect, load_scene(str(scenes / "range_reduced.toml")))


def test_range_reduction_keeps_every_fp32_bit(range_programs):
    """Wherever the unreduced fp32 program computes the colour, the reduced one gives the same bits;
    beyond 1.8e19, where dot(light, light) overflows fp32, it gives the fp64 colour instead."""
    plain, reduced = range_programs
    rng = np.random.default_rng(7)
    textures = {"normal_map": rng.uniform(0, 1, (8, 8, 4)), "albedo_map": rng.uniform(0, 1, (8, 8, 4))}
    for distance in (0.5, 3.0, 1e3, 1e5, 1e12, 1e18):
        draw = beach_draw(512, distance)
        np.testing.assert_array_equal(shade(reduced, draw, textures, "fp32"), shade(plain, draw, textures, "fp32"))
    far = beach_draw(512, 1e30)
    assert np.abs(shade(reduced, far, textures, "fp32") - shade(plain, far, textures, "fp64")).max() < 1e-5


def test_range_reduction_lets_fp16_hold_a_sun_100_km_away(range_programs):
    plain, reduced = range_programs
    rng = np.random.default_rng(8)
    textures = {"normal_map": rng.uniform(0, 1, (8, 8, 4)), "albedo_map": rng.uniform(0, 1, (8, 8, 4))}
    for distance in (1e5, 1e12, 1e30, 3e38):  # up to what fp32 holds
        draw = beach_draw(512, distance)
        want = shade(plain, draw, textures, "fp64")  # the fp32 vertex stage's varyings, shaded exactly
        got = shade(reduced, draw, textures, "fp16")
        assert np.isfinite(got).all(), distance
        assert np.abs(got - want).max() < 1e-2, distance  # fp16 rounding (2^-11) through the formula
    # without it the half-precision varying overflows: light_ts = inf
    assert not np.isfinite(shade(plain, beach_draw(512, 1e5), textures, "fp16")).all()
