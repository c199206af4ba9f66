"""Texture reads that no API defines, and what `check` makes of them.

A coordinate that is not finite, or one TEXEL_REACH (2^24) texels or more from the origin, picks
no texel: GL and Vulkan would turn it into a texel index that does not exist (llvmpipe returns
NaN there), WGSL calls it indeterminate. The interpreter gives NaN for such a read, on every
texture kind but the cube (whose direction is divided by its major axis first), in each
precision, and leaves every other read as it was. `check` then has no value to compare with
there, counts those samples, and asks only that a target's colour be finite where the optimized
program's is. The parallax port, whose ray march divides by the view direction's z, is the case
that needs it: a viewer in the tangent plane sends the march to infinity (tests/test_ports_check.py
checks the port, and that check counts those samples).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from dsl.interp import TEXEL_REACH, evaluate
from dsl.pipeline import build
from texture_effects import checker, sampling as probe

SIZE = 8


def _read(kind, u, v, wrap="repeat", precision="fp64"):
    program = build(probe(kind, "nearest" if kind != "cube" else "linear", wrap))
    shape = {"2d": (SIZE, SIZE, 4), "3d": (SIZE, SIZE, SIZE, 4), "2d_array": (3, SIZE, SIZE, 4),
             "cube": (6, SIZE, SIZE, 4)}[kind]
    texels = checker(shape, np.random.default_rng(7))
    coords = np.stack([u, v, np.full_like(u, 0.25), np.zeros_like(u)], axis=1)
    return evaluate(program.fragment, {"coord": coords, "probe": texels}, precision)["color"]


@pytest.mark.parametrize("kind", ["2d", "3d", "2d_array"])
@pytest.mark.parametrize("precision", ["fp64", "fp32", "fp16"])
def test_a_read_at_no_texel_is_nan_and_every_other_read_is_unchanged(kind, precision):
    reach = TEXEL_REACH / SIZE
    u = np.array([0.3, -1.7, math.inf, -math.inf, math.nan, reach * 1.001, -reach * 1.5, reach * 0.5, 0.6])
    v = np.full_like(u, 0.4)
    got = _read(kind, u, v, precision=precision)
    with np.errstate(over="ignore"):  # as the stage holds it: fp16 has no 2^21
        held = u.astype({"fp64": np.float64, "fp32": np.float32, "fp16": np.float16}[precision]).astype(np.float64)
    undefined = ~np.isfinite(held) | (np.abs(held) * SIZE >= TEXEL_REACH)
    assert np.isnan(got[undefined]).all()
    assert np.isfinite(got[~undefined]).all()
    # the defined reads are the texels GL's repeat picks, as before
    inside = ~undefined
    again = _read(kind, np.where(inside, u, 0.0), v, precision=precision)
    np.testing.assert_array_equal(got[inside], again[inside])


def test_a_cube_read_far_along_a_direction_is_defined_and_a_nan_direction_is_not():
    u = np.array([1e30, -1e30, 0.5, math.nan, math.inf])
    got = _read("cube", u, np.full_like(u, 0.25))
    assert np.isfinite(got[:3]).all()
    assert np.isnan(got[3:]).all()
