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
from backends.common import ValidationError, spirv_tool
from dsl.pipeline import build
from shadeonce.check import compare

ROOT = Path(__file__).resolve().parent.parent
SCENES = sorted((ROOT / "examples" / "scenes").glob("*.toml"))
BACKEND = get_backend("glsl_vk")
SEPARATE = get_backend("glsl_vk_separate")


@pytest.fixture(scope="module")
def default_program(flagship):
    return build(flagship, dsl.DEFAULT_SCENE)


def test_flagship_golden(golden, default_program):
    emitted = BACKEND.emit(default_program)
    BACKEND.validate(emitted, "view_dependent_bump")
    assert set(emitted.files) == {".vk.vert", ".vk.frag"}
    for suffix, text in emitted.files.items():
        golden(f"glsl_vk/view_dependent_bump{suffix}", text)
    frag = emitted.stages["fragment"].counts
    assert frag.extra["spirv_tex"] == 2 and 0 < frag.extra["spirv_alu"] <= frag.alu + 2, frag.as_dict()


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.stem)
def test_every_example_scene_validates_for_vulkan(flagship, scene):
    program = build(flagship, dsl.load_scene(str(scene)))
    for backend in (BACKEND, SEPARATE):
        emitted = backend.emit(program, spirv_counts=False)
        backend.validate(emitted, scene.stem)  # glslang -V and spirv-val --target-env vulkan1.0 per file, then linked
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
    emitted = BACKEND.emit(default_program, spirv_counts=False)
    lines = emitted.files[".vk.frag"].splitlines()
    broken = next(i for i, line in enumerate(lines) if " albedo = " in line)
    lines[broken] = lines[broken].replace("=", "= undeclared_thing +", 1)
    emitted.files[".vk.frag"] = "\n".join(lines) + "\n"
    with pytest.raises(ValidationError) as err:
        BACKEND.validate(emitted, "broken")
    assert str(err.value).startswith(f"broken.vk.frag:{broken + 1}: glslangValidator:")
