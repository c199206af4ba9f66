"""The WGSL backend: golden files that naga accepts and that make a render pipeline on lavapipe,
explicit bindings, reserved names, refusals and counts."""
from __future__ import annotations

import re

import pytest

from backends.common import BackendError, ValidationError
from backends.wgsl import BACKEND, uniform_layout
from dsl.pipeline import build
from dsl.types import FLOAT, MAT3, MAT4, VEC2, VEC3, VEC4
from small_effects import VERTEX_BIAS_LINE, ASSORTED, PLAIN, RESERVED, TEXTURED, VERTEX_BIAS


def _emit_checked(program):
    emitted = BACKEND.emit(program)
    BACKEND.validate(emitted, program.name)
    return emitted


def test_flagship_golden(golden, flagship):
    emitted = _emit_checked(build(flagship, flagship.default_scene))
    assert set(emitted.files) == {".wgsl"}
    golden("wgsl/view_dependent_bump.wgsl", emitted.files[".wgsl"])


def test_textured_golden(golden):
    golden("wgsl/textured.wgsl", _emit_checked(build(TEXTURED, PLAIN)).files[".wgsl"])


def test_assorted_golden(golden):
    text = _emit_checked(build(ASSORTED, PLAIN)).files[".wgsl"]
    for spelled in ("mix(", "smoothstep(", "pow(", "reflect(", "dpdx(", "dpdy(", "fract(", "select(",
                    "textureSampleBias(", "textureSampleLevel(", "vec3<bool>("):
        assert spelled in text, spelled
    golden("wgsl/assorted.wgsl", text)


def test_output_is_deterministic(flagship):
    assert BACKEND.emit(build(flagship, flagship.default_scene)).files == BACKEND.emit(build(flagship, flagship.default_scene)).files


def test_flagship_interface(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene))
    text = emitted.files[".wgsl"]
    assert "@vertex\nfn vs_main(so_in: so_VertexInput) -> so_Varyings {" in text
    assert "@fragment\nfn fs_main(so_in: so_Varyings) -> so_FragmentOutput {" in text
    assert "@group(0) @binding(0) var<uniform> so_vertex_uniforms: so_VertexUniforms;" in text
    assert "@group(0) @binding(1) var<uniform> so_fragment_uniforms: so_FragmentUniforms;" in text
    attributes = [(d["name"], d["binding"]) for d in emitted.stages["vertex"].bindings["inputs"]]
    assert attributes == [("position", "@location(0)"), ("normal", "@location(1)"), ("tangent", "@location(2)"),
                          ("uv", "@location(3)")]
    for t in emitted.stages["fragment"].bindings["textures"]:
        assert f"@group(0) @binding({t['binding']}) var {t['final_name']}: texture_2d<f32>;" in text
        assert f"@group(0) @binding({t['sampler_binding']}) var {t['sampler']}: sampler;" in text
    uniforms = emitted.stages["vertex"].bindings["uniforms"]
    assert [(u["name"], u["offset"]) for u in uniforms] == [("model", 0), ("normal_matrix", 64), ("view_proj", 112),
                                                            ("eye_pos", 176), ("light_pos", 192)]


def test_uniform_layout_rules():
    assert uniform_layout([FLOAT, VEC3, FLOAT, VEC2, MAT3, VEC4, MAT4]) == [0, 16, 28, 32, 48, 96, 112]


def test_reserved_names_are_mangled():
    emitted = _emit_checked(build(RESERVED, PLAIN))
    text = emitted.files[".wgsl"]
    finals = {d["name"]: d["final_name"] for s in emitted.stages.values()
              for group in ("inputs", "uniforms", "textures", "outputs") for d in s.bindings[group]}
    for name in ("var", "mix"):
        assert finals[name] == "so_" + name, name
        assert not re.search(rf"\b{name}:", text), name
    for name in ("sample", "point", "input", "texture", "fragment"):  # not WGSL words
        assert finals[name] == name
    assert "let so_dot = " in text


def test_op_without_spelling_is_refused():
    with pytest.raises(BackendError) as err:
        BACKEND.emit(build(VERTEX_BIAS, PLAIN))
    message = str(err.value)
    assert "'sample_bias'" in message and "wgsl" in message and re.match(rf"(.*/)?small_effects\.py:{VERTEX_BIAS_LINE}: ", message)


def test_naga_error_names_file_and_line(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene))
    lines = emitted.files[".wgsl"].splitlines()
    broken = next(i for i, line in enumerate(lines) if "let n = " in line)
    lines[broken] = lines[broken].replace("=", "= undeclared_thing +", 1)
    emitted.files[".wgsl"] = "\n".join(lines) + "\n"
    with pytest.raises(ValidationError) as err:
        BACKEND.validate(emitted, "broken")
    assert str(err.value).startswith(f"broken.wgsl:{broken + 1}:") and "undeclared_thing" in str(err.value)


def test_render_pipeline_checks_the_interface(flagship):
    """A module naga accepts can still disagree with the pipeline: here a vertex buffer is missing."""
    emitted = BACKEND.emit(build(flagship, flagship.default_scene))
    emitted.stages["vertex"].bindings["inputs"].pop()
    with pytest.raises(ValidationError) as err:
        BACKEND.validate(emitted, "short")
    assert str(err.value).startswith("short.wgsl: wgpu render pipeline:") and "Location[3]" in str(err.value)


def test_flagship_counts(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene, guards=False))
    frag = emitted.stages["fragment"].counts
    assert (frag.alu, frag.tex) == (17, 2)
    assert frag.tex == emitted.files[".wgsl"].count("textureSample(")
    assert frag.temporaries == len(re.findall(r"^    let ", emitted.files[".wgsl"].split("fn fs_main")[1], re.M))
    assert emitted.files[".wgsl"].rstrip().endswith(
        f"// fs_main: approximately {frag.total} instruction slots used ({frag.tex} texture, {frag.alu} arithmetic), "
        f"{frag.temporaries} temporaries")
