"""The Vulkan GLSL 450 target: golden files; glslangValidator -V and spirv-val for Vulkan 1.0 on every
example scene; std140 offsets as glslang lays them out; combined and separate samplers; the
fragment stage's SPIR-V run on lavapipe through wgpu against the interpreter, and a planted bug
that run must report."""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

import dsl
from backends import get_backend, run_wgpu
from backends.common import spirv_tool
from conftest import assert_validator_names_the_broken_line
from dsl.pipeline import build
from example_cases import CASES, IDS, example_program
from shadeonce.check import compare

ROOT = Path(__file__).resolve().parent.parent
BACKEND = get_backend("glsl_vk")
SEPARATE = get_backend("glsl_vk_separate")


@pytest.fixture(scope="module")
def default_program(flagship):
    return build(flagship, flagship.default_scene)


def test_flagship_golden(golden, default_program):
    emitted = BACKEND.emit(default_program)
    BACKEND.validate(emitted, "view_dependent_bump")
    assert set(emitted.files) == {".vk.vert", ".vk.frag"}
    for suffix, text in emitted.files.items():
        golden(f"glsl_vk/view_dependent_bump{suffix}", text)
    frag = emitted.stages["fragment"].counts
    assert frag.extra["spirv_tex"] == 2 and 0 < frag.extra["spirv_alu"] <= frag.alu + 2, frag.as_dict()


@pytest.mark.parametrize("effect,scene", CASES, ids=IDS)
def test_every_example_validates_for_vulkan(effect, scene):
    program = example_program(effect, scene)
    for backend in (BACKEND, SEPARATE):
        emitted = backend.emit(program, spirv_counts=False)
        backend.validate(emitted, "example")  # glslang -V and spirv-val --target-env vulkan1.0 per file, then linked
        for text in emitted.files.values():
            assert text.startswith("#version 450\n")
            assert not re.search(r"^uniform (float|vec\d|mat\d) ", text, re.M)  # no loose uniforms
            assert not re.search(r"^(in|out) ", text, re.M)  # every input and output has a location


def test_std140_offsets_are_glslangs(default_program):
    emitted = BACKEND.emit(default_program, spirv_counts=False)
    for kind in ("vertex", "fragment"):
        bindings = emitted.stages[kind].bindings
        (buffer,) = bindings["uniform_buffers"]
        listing = spirv_tool("spirv-dis", BACKEND.compile(emitted.stages[kind].text, kind), [], "t").stdout.decode()
        offsets = [int(m) for m in re.findall(rf"OpMemberDecorate %{buffer['name']} \d+ Offset (\d+)", listing)]
        assert offsets == [u["offset"] for u in bindings["uniforms"]], kind
        strides = [int(m) for m in re.findall(rf"OpMemberDecorate %{buffer['name']} \d+ MatrixStride (\d+)", listing)]
        assert strides == [u["matrix_stride"] for u in bindings["uniforms"] if u["matrix_stride"]], kind
        assert re.search(rf"OpDecorate %\w+ Binding {buffer['binding']}", listing)
    fragment = emitted.stages["fragment"].bindings
    assert [(u["name"], u["offset"]) for u in fragment["uniforms"]] == [("strength", 0), ("ambient", 16),
                                                                       ("light_color", 32)]
    assert fragment["uniform_buffers"][0]["size"] == 48
    assert [(t["name"], t["set"], t["binding"]) for t in fragment["textures"]] == [("normal_map", 0, 2),
                                                                                 ("albedo_map", 0, 3)]


def test_separate_samplers_and_naga_glsl_front_end(default_program):
    emitted = SEPARATE.emit(default_program, spirv_counts=False)
    frag = emitted.files[".vks.frag"]
    assert "layout(set = 0, binding = 2) uniform texture2D normal_map;" in frag
    assert "layout(set = 0, binding = 3) uniform sampler so_sampler_normal_map;" in frag
    assert "texture(sampler2D(normal_map, so_sampler_normal_map), " in frag
    textures = emitted.stages["fragment"].bindings["textures"]
    assert [(t["binding"], t["sampler_binding"]) for t in textures] == [(2, 3), (4, 5)]
    dev = run_wgpu.device()  # naga's GLSL front end, which Bevy uses, reads this form (not combined samplers)
    for suffix, text in emitted.files.items():
        dev.create_shader_module(label="shader_" + suffix.rsplit(".", 1)[1], code=text)


@pytest.mark.parametrize("scene", ["default", "beach", "world_space", "height_map"])
@pytest.mark.parametrize("target", ["glsl_vk", "glsl_vk_separate"])
def test_runs_on_lavapipe_like_the_interpreter(flagship, scene, target):
    program = build(flagship, dsl.load_scene(str(ROOT / "examples" / "scenes" / f"{scene}.toml")))
    emitted = get_backend(target).emit(program, spirv_counts=False)
    report = compare(program, {target: emitted}, samples=1024, columns=("driver",))
    column = report.targets[target]["driver"]
    assert not column.unavailable, column.unavailable
    assert "Vulkan" in column.name and "wgpu" in column.name, column.name
    assert column.failed == 0, column.failures
    assert column.max_abs_err < 1e-3


def test_wrong_shader_is_caught(default_program):
    emitted = BACKEND.emit(default_program, spirv_counts=False)
    code = emitted.stages["fragment"]
    broken = dataclasses.replace(code, text=code.text.replace("light.xy", "light.yx", 1))
    assert broken.text != code.text
    emitted = dataclasses.replace(emitted, stages=dict(emitted.stages, fragment=broken))
    column = compare(default_program, {"glsl_vk": emitted}, samples=1024, columns=("driver",)).targets["glsl_vk"]["driver"]
    assert column.failed > 0 and column.failures[0].startswith("glsl_vk driver: sample ")


def test_validation_error_names_file_and_line(default_program):
    assert_validator_names_the_broken_line(BACKEND, default_program, ".vk.frag")


def test_full_pipeline_plane_on_lavapipe(default_program):
    """Both stages' SPIR-V drawn by wgpu on lavapipe, against the interpreter's plane (tests/test_drivers.py)."""
    import numpy as np
    from test_drivers import HEIGHT, PLANE_TOLERANCE, TRIANGLES, WIDTH, interpreted_plane, plane_inputs

    attributes, uniforms = plane_inputs(default_program, np.random.default_rng(7))
    expected = interpreted_plane(default_program, attributes, uniforms)
    for backend in (BACKEND, SEPARATE):
        e = backend.emit(default_program, spirv_counts=False)
        vertex, fragment = e.stages["vertex"], e.stages["fragment"]
        got = run_wgpu.render_vulkan(backend.compile(vertex.text, "vertex"), backend.compile(fragment.text, "fragment"),
                                     vertex.bindings, fragment.bindings, attributes, TRIANGLES, uniforms, WIDTH, HEIGHT)
        assert np.abs(expected).max() > 0.05
        assert np.abs(got - expected).max() < PLANE_TOLERANCE, backend.name
        wrong = vertex.text.replace("dot(tangent_ws, to_eye)", "dot(tangent_ws, to_light)", 1)
        assert wrong != vertex.text
        got = run_wgpu.render_vulkan(backend.compile(wrong, "vertex"), backend.compile(fragment.text, "fragment"),
                                     vertex.bindings, fragment.bindings, attributes, TRIANGLES, uniforms, WIDTH, HEIGHT)
        assert np.abs(got - expected).max() > 100 * PLANE_TOLERANCE
