"""The GLSL ES 3.00 target (WebGL2, three.js): golden files, glslangValidator as ES on every example
scene, the user's attribute names, precision chosen per value, and the shaders run on llvmpipe
(whose GLSL ES path computes mediump in fp16) against the interpreter."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

import dsl
from backends import get_backend, glsl
from conftest import assert_validator_names_the_broken_line
from dsl.pipeline import build
from example_cases import CASES, IDS, example_program
from shadeonce.check import MEDIUMP_TOLERANCE, compare

ROOT = Path(__file__).resolve().parent.parent
BACKEND = get_backend("glsl_es")


@pytest.fixture(scope="module")
def default_program(flagship):
    return build(flagship, flagship.default_scene)


def test_flagship_golden(golden, default_program):
    emitted = BACKEND.emit(default_program, spirv_counts=False)
    BACKEND.validate(emitted, "view_dependent_bump")
    assert set(emitted.files) == {".es.vert", ".es.frag"}
    for suffix, text in emitted.files.items():
        golden(f"glsl_es/view_dependent_bump{suffix}", text)


@pytest.mark.parametrize("effect,scene", CASES, ids=IDS)
def test_every_example_validates_as_es(effect, scene):
    emitted = BACKEND.emit(example_program(effect, scene), spirv_counts=False)
    BACKEND.validate(emitted, "example")  # each file, then the pair linked
    for text in emitted.files.values():
        assert text.startswith("#version 300 es\n") and "precision highp float;" in text


def test_attributes_carry_the_users_names(default_program):
    """An engine binds attributes by name: none of them may be a name the user never chose."""
    emitted = BACKEND.emit(default_program, spirv_counts=False)
    attributes = [d for d in emitted.stages["vertex"].bindings["inputs"] if d["role"] == "attribute"]
    assert [(d["name"], d["final_name"]) for d in attributes] == [
        ("position", "position"), ("normal", "normal"), ("tangent", "tangent"), ("uv", "uv")]
    assert "layout(location = 3) in vec2 uv;" in emitted.files[".es.vert"]
    # the varying uv yields instead, alike in both files, as the reflection says
    varying = next(d for d in emitted.stages["fragment"].bindings["inputs"] if d["name"] == "uv")
    assert varying["final_name"] == "so_varying_uv"
    assert "out vec2 so_varying_uv;" in emitted.files[".es.vert"] and "in vec2 so_varying_uv;" in emitted.files[".es.frag"]
    uniforms = {d["final_name"] for s in emitted.stages.values() for d in s.bindings["uniforms"]}
    assert not any(name.startswith("so_") for name in uniforms)


def test_precision_is_reported_and_conservative(default_program):
    emitted = BACKEND.emit(default_program, spirv_counts=False)
    vertex, fragment = emitted.stages["vertex"], emitted.stages["fragment"]
    assert "mediump" not in vertex.text.replace("precision", "") and vertex.counts.extra["mediump"] == 0
    declared = re.findall(r"^    mediump \w+ (\w+) = ", fragment.text, re.M)
    assert fragment.counts.extra["mediump"] == len(declared) > 0
    assert fragment.counts.extra["mediump"] + fragment.counts.extra["highp"] == fragment.counts.temporaries
    assert declared == fragment.bindings["precision"]["mediump"]
    # a value a normalize or a division follows stays highp: view, light, the squared lengths
    for name in ("view", "light", "so_max_2"):
        assert re.search(rf"^    (vec\d|float) {name} = ", fragment.text, re.M), name
    assert "albedo" in declared and "diffuse" in declared


@pytest.mark.parametrize("scene", ["default", "beach", "unguarded"])
def test_runs_on_llvmpipe_like_the_interpreter(flagship, scene):
    program = build(flagship, dsl.load_scene(str(ROOT / "examples" / "scenes" / f"{scene}.toml")))
    report = compare(program, {"glsl_es": BACKEND.emit(program, spirv_counts=False)}, samples=1024,
                     columns=("driver",))
    column = report.targets["glsl_es"]["driver"]
    assert not column.unavailable and column.name.startswith("Mesa llvmpipe"), column.unavailable
    assert column.failed == 0, column.failures


def test_mediump_everywhere_is_caught(flagship, monkeypatch):
    """The planted bug: every temporary mediump. Mesa computes it in fp16; where a normal cancels
    (the unguarded scene's extreme cases) the result leaves the engine tolerance, and the
    comparison must say so."""
    program = build(flagship, dsl.load_scene(str(ROOT / "examples" / "scenes" / "unguarded.toml")))
    monkeypatch.setattr(glsl, "mediump_nodes", lambda stage, temps: {id(n) for n in temps}
                        if stage.kind == "fragment" else set())
    emitted = BACKEND.emit(program, spirv_counts=False)
    report = compare(program, {"glsl_es": emitted}, samples=1024, columns=("driver",))
    column = report.targets["glsl_es"]["driver"]
    assert column.failed > 0 and "> tolerance" in column.failures[0]
    assert MEDIUMP_TOLERANCE == 2.0 / 255.0


def test_validation_error_names_file_and_line(default_program):
    assert_validator_names_the_broken_line(BACKEND, default_program, ".es.frag")


def test_full_pipeline_plane_on_llvmpipe(default_program):
    """Both ES stages drawn by llvmpipe (GLSL ES through ARB_ES3_compatibility), against the
    interpreter's plane (tests/test_drivers.py), within the engine tolerance of the mediump values."""
    import numpy as np
    from backends import run_gl
    from test_drivers import HEIGHT, TRIANGLES, WIDTH, interpreted_plane, plane_inputs

    attributes, uniforms = plane_inputs(default_program, np.random.default_rng(7))
    expected = interpreted_plane(default_program, attributes, uniforms)
    e = BACKEND.emit(default_program, spirv_counts=False)
    vertex, fragment = e.stages["vertex"], e.stages["fragment"]
    got = run_gl.render_glsl(vertex.text, fragment.text, vertex.bindings, fragment.bindings, attributes, TRIANGLES,
                             uniforms, WIDTH, HEIGHT)
    assert np.abs(expected).max() > 0.05
    assert np.abs(got - expected).max() < MEDIUMP_TOLERANCE * max(1.0, np.abs(expected).max())


def test_highp_only_variant_matches_to_fp32(flagship):
    """glsl_es_highp: no mediump value, so llvmpipe matches the interpreter within the fp32 tolerance."""
    highp = get_backend("glsl_es_highp")
    program = build(flagship, dsl.load_scene(str(ROOT / "examples" / "scenes" / "beach.toml")))
    emitted = highp.emit(program, spirv_counts=False)
    highp.validate(emitted, "beach")
    assert set(emitted.files) == {".es-highp.vert", ".es-highp.frag"}
    assert all(code.counts.extra["mediump"] == 0 and " mediump " not in code.text for code in emitted.stages.values())
    column = compare(program, {"glsl_es_highp": emitted}, samples=1024, columns=("driver",)).targets[
        "glsl_es_highp"]["driver"]
    assert column.failed == 0 and column.max_abs_err < 1e-4, column.failures
