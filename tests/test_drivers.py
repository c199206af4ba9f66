"""Emitted code on real software GPUs (Mesa llvmpipe via OSMesa, lavapipe via wgpu) against the interpreter."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import backends
from backends import run_gl, run_wgpu
from dsl import load_scene
from dsl.interp import evaluate
from dsl.pipeline import build
from shadeonce.check import arb_stage_inputs, compare

ROOT = Path(__file__).resolve().parent.parent
BEACH = ROOT / "examples" / "scenes" / "beach.toml"


def emit(program, target):
    backend = backends.get_backend(target)
    return backend.emit(program) if target == "arb" else backend.emit(program, spirv_counts=False)


def corrupt(emitted, old: str, new: str):
    """The same Emitted with `old` replaced by `new` in the fragment stage's text (and its file)."""
    code = emitted.stages["fragment"]
    assert old in code.text, f"{old!r} is not in the {emitted.target} fragment text"
    stages = dict(emitted.stages, fragment=dataclasses.replace(code, text=code.text.replace(old, new, 1)))
    files = {k: (v.replace(old, new, 1) if v == code.text else v) for k, v in emitted.files.items()}
    return dataclasses.replace(emitted, stages=stages, files=files)


@pytest.fixture(scope="module")
def programs(flagship):
    return {"default": build(flagship, flagship.default_scene), "beach": build(flagship, load_scene(str(BEACH)))}


@pytest.mark.parametrize("scene", ["default", "beach"])
@pytest.mark.parametrize("target", backends.TARGETS)
def test_driver_agrees_with_interpreter(programs, target, scene):
    program = programs[scene]
    report = compare(program, {target: emit(program, target)}, samples=4096, columns=("driver",))
    column = report.targets[target]["driver"]
    assert not column.unavailable, column.unavailable
    assert column.failed == 0, column.failures
    assert column.name  # which driver ran it
    # a driver that wrote nothing would be caught by the comparison; check it really drew colours
    assert column.max_abs_err < 1e-3


def test_hlsl_runs_on_a_driver(programs):
    report = compare(programs["default"], {"hlsl": emit(programs["default"], "hlsl")}, samples=512,
                     columns=("driver",))
    column = report.targets["hlsl"]["driver"]
    assert column.failed == 0 and ("GL_ARB_gl_spirv" in column.name or "wgpu" in column.name)


@pytest.mark.parametrize("target,old,new", [
    ("glsl", "light.xy", "light.yx"),  # one swizzle changed
    ("wgsl", "light.xy", "light.yx"),
    ("hlsl", "light.xy", "light.yx"),
    ("arb", "MAD R2, light_color, R2.w, ambient;", "MAD R2, light_color, R2.w, light_color;"),
])
def test_wrong_shader_is_caught(programs, target, old, new):
    program = programs["default"]
    report = compare(program, {target: corrupt(emit(program, target), old, new)}, samples=2048, columns=("driver",))
    column = report.targets[target]["driver"]
    assert column.failed > 0
    line = column.failures[0]
    assert line.startswith(f"{target} driver: sample ") and "expected (" in line and "got (" in line
    assert "view_ts=(" in line and "strength=" in line


# ----- the full pipeline on a plane seen by an orthographic camera ------------------------------------

WIDTH = HEIGHT = 24
CORNERS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]])


def plane_inputs(program, rng):
    """A unit plane z = 0 filling clip space: model and view_proj identity, so clip = world (w = 1)."""
    attributes = {"position": np.c_[CORNERS, np.zeros(4)], "normal": np.tile([0.0, 0.0, 1.0], (4, 1)),
                  "tangent": np.tile([1.0, 0.0, 0.0, 1.0], (4, 1)), "uv": (CORNERS + 1.0) / 2.0 * 1.5 + 0.1}
    uniforms = {"model": np.eye(4), "normal_matrix": np.eye(3), "view_proj": np.eye(4),
                "eye_pos": np.array([0.4, -2.0, 1.2]), "light_pos": np.array([1.5, 1.0, 0.6, 1.0]),
                "strength": 1.5, "ambient": np.array([0.1, 0.1, 0.15]), "light_color": np.array([1.0, 0.9, 0.8]),
                "normal_map": rng.uniform(0, 1, (8, 8, 4)), "albedo_map": rng.uniform(0, 1, (8, 8, 4))}
    names = {n.attr[1] for s in program.stages for n in s.inputs}
    return attributes, {k: v for k, v in uniforms.items() if k in names}


def interpreted_plane(program, attributes, uniforms):
    """The vertex stage on the corners, varyings interpolated at pixel centres (affine: w = 1), then
    the fragment stage: (HEIGHT, WIDTH, 4) with row 0 at clip y = -1, in fp64."""
    vs = program.vertex
    vertex_inputs = {**attributes, **{n.attr[1]: uniforms[n.attr[1]] for n in vs.inputs if n.attr[0] == "uniform"}}
    vertex_out = evaluate(vs, vertex_inputs, "fp64", n=4)
    clip = vertex_out[next(o.name for o in vs.outputs if o.role == "position")]
    assert np.allclose(clip[:, 3], 1.0)
    px, py = np.meshgrid((np.arange(WIDTH) + 0.5) / WIDTH * 2 - 1, (np.arange(HEIGHT) + 0.5) / HEIGHT * 2 - 1)
    p = np.stack([px.ravel(), py.ravel()], axis=1)
    varyings = {o.name: np.zeros((len(p), o.node.type.size)) for o in vs.outputs if o.role == "varying"}
    covered = np.zeros(len(p), dtype=bool)
    for tri in TRIANGLES:
        a, b, c = clip[tri, :2]
        m = np.array([b - a, c - a]).T
        w = np.linalg.solve(m, (p - a).T).T
        bary = np.c_[1 - w.sum(axis=1), w]
        inside = (bary >= -1e-12).all(axis=1) & ~covered
        for name in varyings:
            varyings[name][inside] = bary[inside] @ vertex_out[name][tri]
        covered |= inside
    assert covered.all()
    fs = program.fragment
    fragment_inputs = {n.attr[1]: (varyings[n.attr[1]] if n.attr[0] == "varying" else uniforms[n.attr[1]])
                       for n in fs.inputs}
    color = evaluate(fs, fragment_inputs, "fp64", n=len(p))["color"]
    return color.reshape(HEIGHT, WIDTH, 4)


# rasterizer interpolation of the varyings in fp32 (llvmpipe: fp32 plane equations) moves each
# varying by a few ulp of its size (|view_ts| ~ 2.5): ~1e-6; the colour's slope against the
# varyings is of order strength * |light_color| ~ 2, so 1e-4 leaves a wide margin and still sits
# far below the ~1e-1 a wrong varying or swizzle makes
PLANE_TOLERANCE = 1e-4


@pytest.mark.parametrize("target", ["glsl", "wgsl", "arb"])
def test_full_pipeline_plane(programs, target):
    program = programs["default"]
    attributes, uniforms = plane_inputs(program, np.random.default_rng(7))
    expected = interpreted_plane(program, attributes, uniforms)
    e = emit(program, target)
    vb, fb = e.stages["vertex"].bindings, e.stages["fragment"].bindings
    if target == "glsl":
        got = run_gl.render_glsl(e.stages["vertex"].text, e.stages["fragment"].text, vb, fb, attributes, TRIANGLES,
                                 uniforms, WIDTH, HEIGHT)
    elif target == "wgsl":
        got = run_wgpu.render_wgsl(e.files[".wgsl"], vb, fb, attributes, TRIANGLES, uniforms, WIDTH, HEIGHT)
    else:
        given = {**attributes, **uniforms}
        vertex_attribs, vertex_locals, _ = arb_stage_inputs(vb, given, set())
        _, fragment_locals, textures = arb_stage_inputs(fb, given, set(), per_sample=False)
        got = run_gl.render_arb(e.stages["vertex"].text, e.stages["fragment"].text, vertex_locals, fragment_locals,
                                vertex_attribs, textures, TRIANGLES, WIDTH, HEIGHT)
    assert np.abs(expected).max() > 0.05  # the scene is lit, not black
    err = np.abs(got - expected)
    worst = np.unravel_index(err.argmax(), err.shape)
    assert err.max() < PLANE_TOLERANCE, f"pixel {worst[:2]}: expected {expected[worst[:2]]}, got {got[worst[:2]]}"


def test_full_pipeline_catches_a_wrong_vertex_stage(programs):
    program = programs["default"]
    attributes, uniforms = plane_inputs(program, np.random.default_rng(7))
    expected = interpreted_plane(program, attributes, uniforms)
    e = emit(program, "glsl")
    wrong = e.stages["vertex"].text.replace("dot(tangent_ws, to_eye)", "dot(tangent_ws, to_light)", 1)
    assert wrong != e.stages["vertex"].text
    got = run_gl.render_glsl(wrong, e.stages["fragment"].text, e.stages["vertex"].bindings,
                             e.stages["fragment"].bindings, attributes, TRIANGLES, uniforms, WIDTH, HEIGHT)
    assert np.abs(got - expected).max() > 100 * PLANE_TOLERANCE
