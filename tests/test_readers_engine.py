"""The text readers of GLSL's engine profiles: GLSL ES 3.00 (precision statements and qualifiers,
varyings bound by name) and GLSL 450 for Vulkan (locations, a std140 uniform block read at its
members' offsets, set/binding textures, separate samplers). Every example's text runs in check's
text column and agrees with the interpreter; the reader rounds a mediump variable to fp16; and a
planted wrong text (a swapped block member, a flipped sign) is reported by check."""
from __future__ import annotations

import dataclasses
import runpy
from pathlib import Path

import numpy as np
import pytest

from backends import get_backend
from backends.readback import evaluate_stage_text
from backends.readback_clike import evaluate
from dsl import DEFAULT_SCENE
from dsl.host import prepare_inputs
from dsl.pipeline import build
from shadeonce.check import compare
from shadeonce.samples import fragment_batches

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted(p.stem for p in (ROOT / "examples").glob("*.py"))
ENGINE = ("glsl_es", "glsl_vk", "glsl_vk_separate")
SAMPLES = 1500


def _program(name: str):
    effect = runpy.run_path(str(ROOT / "examples" / f"{name}.py"))["effect"]
    return build(effect, effect.default_scene)


def _with_fragment(emitted, text: str):
    code = emitted.stages["fragment"]
    assert text != code.text, "the plant changed nothing"
    return dataclasses.replace(emitted, stages={**emitted.stages, "fragment": dataclasses.replace(code, text=text)})


@pytest.mark.parametrize("name", EXAMPLES)
def test_every_example_reads_back_as_the_interpreter_computes_it(name):
    program = _program(name)
    emitted = {t: get_backend(t).emit(program, spirv_counts=False) for t in ENGINE}
    report = compare(program, emitted, SAMPLES, 0, columns=("text",))
    for target in ENGINE:
        column = report.targets[target]["text"]
        assert not column.unavailable, (target, column.unavailable)
        assert column.failed == 0 and column.worst_ratio <= 1.0, (target, column.failed, column.worst_ratio)
    assert report.ok


# a fragment stage with no inputs: one mediump and one highp third, written out side by side
THIRDS = """#version 300 es
precision highp float;
layout(location = 0) out vec4 color;
void main()
{
    mediump float low = 1.0 / 3.0;
    float high = 1.0 / 3.0;
    mediump vec2 both;
    both = vec2(high, 2.0 / 3.0);
    color = vec4(low, high, both);
}
"""
COLOR_ONLY = {"inputs": [], "uniforms": [], "textures": [],
              "outputs": [{"name": "color", "final_name": "color", "role": "color", "type": "vec4", "location": 0}]}


def test_a_mediump_variable_holds_fp16s_value_at_fp32_and_the_exact_one_at_fp64():
    got = evaluate("glsl_es", THIRDS, COLOR_ONLY, "fragment", {}, "fp32", n=2)["color"]
    half_third, half_two_thirds = float(np.float16(1 / 3)), float(np.float16(2 / 3))
    np.testing.assert_array_equal(got[0], np.float32([half_third, 1 / 3, half_third, half_two_thirds]))
    assert half_third != float(np.float32(1 / 3))  # so the test can fail
    exact = evaluate("glsl_es", THIRDS, COLOR_ONLY, "fragment", {}, "fp64", n=2)["color"]
    np.testing.assert_array_equal(exact[0], [1 / 3, 1 / 3, 1 / 3, 2 / 3])
    # the Vulkan profile has no mediump rounding (its qualifiers mean nothing there), nor the desktop's
    for target in ("glsl_vk", "glsl"):
        plain = evaluate(target, THIRDS, COLOR_ONLY, "fragment", {}, "fp32", n=2)["color"]
        np.testing.assert_array_equal(plain[0], np.float32([1 / 3, 1 / 3, 1 / 3, 2 / 3]))


def test_the_flagships_mediump_temporaries_change_its_colour_as_fp16_would():
    program = build(runpy.run_path(str(ROOT / "examples" / "view_dependent_bump.py"))["effect"], DEFAULT_SCENE)
    emitted = get_backend("glsl_es").emit(program, spirv_counts=False)
    text = emitted.stages["fragment"].text
    assert "mediump float diffuse" in text
    highp = _with_fragment(emitted, text.replace("mediump ", ""))
    desktop = get_backend("glsl").emit(program, spirv_counts=False)
    batch = fragment_batches(program, 400, seed=0)[0]
    inputs = prepare_inputs(program, "fragment", batch.given)
    es = evaluate_stage_text("glsl_es", emitted, "fragment", inputs)["color"]
    es_highp = evaluate_stage_text("glsl_es", highp, "fragment", inputs)["color"]
    gl = evaluate_stage_text("glsl", desktop, "fragment", inputs)["color"]
    np.testing.assert_array_equal(es_highp, gl)  # without its qualifiers the ES text is the desktop's
    moved = np.abs(es - es_highp).max(axis=1)
    assert (moved > 1e-5).sum() > batch.n // 4, "mediump rounding did not show"
    assert moved.max() < 2.0 / 255.0  # and no more than the qualifiers allow a colour


def _planted_report(program, target: str, old: str, new: str):
    emitted = get_backend(target).emit(program, spirv_counts=False)
    clean = compare(program, {target: emitted}, SAMPLES, 0, columns=("text",))
    assert clean.ok, target
    planted = _with_fragment(emitted, emitted.stages["fragment"].text.replace(old, new, 1))
    return compare(program, {target: planted}, SAMPLES, 0, columns=("text",)).targets[target]["text"]


@pytest.mark.parametrize("target", ["glsl_vk", "glsl_vk_separate"])
def test_a_swapped_uniform_block_member_is_reported(target):
    """The host uploads the block by the reflection's offsets: two vec3 members declared in each
    other's place read each other's bytes, though each keeps its name."""
    program = _program("view_dependent_bump")
    column = _planted_report(program, target, "    vec3 ambient;  // offset 16\n    vec3 light_color;  // offset 32\n",
                             "    vec3 light_color;  // offset 16\n    vec3 ambient;  // offset 32\n")
    assert not column.unavailable and column.failed > SAMPLES // 2, (column.unavailable, column.failed)


@pytest.mark.parametrize("target", ENGINE)
def test_a_flipped_sign_is_reported(target):
    program = _program("view_dependent_bump")
    column = _planted_report(program, target, "n.xy + strength", "n.xy - strength")
    assert not column.unavailable and column.failed > SAMPLES // 10, (column.unavailable, column.failed)


def test_a_block_member_at_no_reflected_offset_is_an_error():
    program = _program("view_dependent_bump")
    column = _planted_report(program, "glsl_vk", "    float strength;  // offset 0\n",
                             "    float so_padding;\n    float strength;  // offset 0\n")  # now at 4
    assert "member strength at offset 4 holds no uniform" in column.unavailable, column.unavailable
