"""`shadeonce eval` on either stage and on inputs of every type: the vertex stage from an npz,
a uniform array of structs given field by field, int uniforms, and the discard output.

Each result is compared with a NumPy formula written here (or, for the flagship's vertex stage,
with the interpreter run directly), so the command's plumbing of names, shapes and types is
what is tested."""
from __future__ import annotations

import numpy as np
import pytest

from dsl.host import prepare_inputs, user_inputs
from dsl.interp import evaluate
from dsl.pipeline import build
from shadeonce import compile as compiler

from language_effects import effect_file as _effect_file
from test_cli import FLAGSHIP, assert_one_line_error, cli

N = 16


def _run(capsys, tmp_path, effect, given, *extra):
    np.savez(tmp_path / "in.npz", **given)
    code, _, err = cli(capsys, "eval", effect, "--inputs", tmp_path / "in.npz", "--out", tmp_path / "out.npz", *extra)
    assert code == 0, err
    with np.load(tmp_path / "out.npz") as got:
        return {k: got[k] for k in got.files}


def test_the_vertex_stage_evaluates_from_an_npz(capsys, tmp_path):
    program = build(compiler.load_effect(str(FLAGSHIP)), compiler.load_effect(str(FLAGSHIP)).default_scene)
    rng = np.random.default_rng(3)
    given = {}
    for node in user_inputs(program, "vertex"):
        t = node.type
        given[node.attr[1]] = rng.normal(size=(N, t.size)) if node.attr[0] == "attribute" else rng.normal(size=t.shape)
    got = _run(capsys, tmp_path, FLAGSHIP, given, "--stage", "vertex", "--precision", "fp64")
    want = evaluate(program.vertex, prepare_inputs(program, "vertex", given), "fp64")
    assert sorted(got) == sorted(o.name for o in program.vertex.outputs) and "position" in got
    for name, value in want.items():
        np.testing.assert_array_equal(got[name], value)


def test_the_vertex_stage_of_a_quad_is_its_corners(capsys, tmp_path):
    corners = np.random.default_rng(1).uniform(-1, 1, (N, 2))
    got = _run(capsys, tmp_path, _effect_file(tmp_path, "branch"), {"corner": corners}, "--stage", "vertex",
               "--precision", "fp64")
    np.testing.assert_array_equal(got["position"], np.c_[corners, np.zeros(N), np.ones(N)])
    np.testing.assert_array_equal(got["uv"], corners)


def test_an_array_of_structs_is_given_field_by_field(capsys, tmp_path):
    rng = np.random.default_rng(4)
    uv = rng.uniform(-1, 1, (N, 2))
    positions, colours = rng.uniform(-1, 1, (3, 3)), rng.uniform(0, 1, (3, 3))
    got = _run(capsys, tmp_path, _effect_file(tmp_path, "lights"),
               {"uv": uv, "lights.position": positions, "lights.color": colours}, "--precision", "fp64")
    here = np.c_[uv, np.zeros(N)]
    d = positions[None, :, :] - here[:, None, :]
    want = (colours[None, :, :] / (1.0 + (d * d).sum(axis=2))[:, :, None]).sum(axis=1)
    np.testing.assert_allclose(got["FragColor"][:, :3], want, rtol=1e-12)


def test_a_misspelt_field_is_one_line_naming_it(capsys, tmp_path):
    np.savez(tmp_path / "in.npz", uv=np.zeros((N, 2)), **{"lights.positon": np.zeros((3, 3)),
                                                         "lights.color": np.zeros((3, 3))})
    code, _, err = cli(capsys, "eval", _effect_file(tmp_path, "lights"), "--inputs", tmp_path / "in.npz",
                       "--out", tmp_path / "out.npz")
    assert_one_line_error(code, err, "in.npz", "lights.positon", "position, color")
    assert not (tmp_path / "out.npz").exists()


def test_int_uniforms_and_the_discard_output(capsys, tmp_path):
    rng = np.random.default_rng(5)
    uv = rng.uniform(-1, 1, (N, 2))
    got = _run(capsys, tmp_path, _effect_file(tmp_path, "int_uniforms"), {"uv": uv, "cells": np.int32(3)},
               "--precision", "fp64")
    cell = np.trunc((uv * 0.5 + 0.5) * 3).astype(int)
    np.testing.assert_array_equal(got["FragColor"][:, 0], (cell[:, 0] + cell[:, 1]) % 2)
    got = _run(capsys, tmp_path, _effect_file(tmp_path, "discarding"), {"uv": uv, "cutoff": np.float64(0.1)})
    assert got["discard"].dtype == bool and got["discard"].shape == (N, 1)
    np.testing.assert_array_equal(got["discard"][:, 0], uv[:, 0] < 0.1)


@pytest.mark.parametrize("stage", ["fragment", "vertex"])
def test_a_wrong_npz_lists_the_stage_s_inputs(capsys, tmp_path, stage):
    np.savez(tmp_path / "in.npz", nothing=np.zeros(3))
    code, _, err = cli(capsys, "eval", _effect_file(tmp_path, "lights"), "--stage", stage,
                       "--inputs", tmp_path / "in.npz", "--out", tmp_path / "out.npz")
    assert_one_line_error(code, err, "in.npz", "nothing", f"the {stage} stage expects exactly",
                          "lights" if stage == "fragment" else "corner")


def test_a_vertex_stage_with_int_attributes_and_a_uniform_array_of_matrices(capsys, tmp_path):
    rng = np.random.default_rng(6)
    position = rng.normal(size=(N, 3))
    ids = rng.integers(-2, 6, size=(N, 4)).astype(np.int32)  # out of range too: the index is clamped
    bones = rng.normal(size=(3, 4, 4))
    got = _run(capsys, tmp_path, _effect_file(tmp_path, "bones"), {"position": position, "boneIds": ids,
                                                                    "bones": bones}, "--stage", "vertex",
               "--precision", "fp64")
    want = np.stack([bones[min(max(ids[s, 0], 0), 2)] @ np.r_[position[s], 1.0] for s in range(N)])
    np.testing.assert_allclose(got["position"], want, rtol=1e-13)
