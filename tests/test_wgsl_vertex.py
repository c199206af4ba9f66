"""check's WGSL vertex column: the emitted vertex entry point run on lavapipe as an ordinary
function that a compute entry point calls (backends/run_wgpu.run_wgsl_vertex), every output
written to a storage buffer and compared with the traced program in fp64.

The flagship and the five ports agree; integer attributes and integer varyings travel as their
bits; the harness keeps the emitted text as written; a planted bug in the emitted vertex text (a
flipped sign, two varyings swapped, a wrong bone) is reported by the column.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from backends import get_backend, run_wgpu
from dsl import DEFAULT_SCENE, Effect, texture_lod, vec2, vec4
from dsl.passes import specialize
from dsl.pipeline import build
from shadeonce import compile as compiler
from shadeonce.check_vertex import compare_vertex

from types_effects import C_RULES, SKINNED

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
VERTICES = 1024
PORTS = ("view_dependent_bump", "pbr", "parallax_occlusion", "shadow_mapping", "skinning", "tonemap")


def _example(name):
    path = str(EXAMPLES / f"{name}.py")
    effect = compiler.load_effect(path)
    scene = compiler.load_scene_arg(None, effect)
    return effect, scene, compiler.build_program(effect, scene, path)


def _wgsl_column(effect, scene, program, emitted=None, vertices=VERTICES):
    emitted = emitted or get_backend("wgsl").emit(program, spirv_counts=False)
    return compare_vertex(program, specialize(effect.trace(scene), scene), {"wgsl": emitted}, vertices)["wgsl"]


def _plant(emitted, old: str, new: str):
    code = emitted.stages["vertex"]
    assert code.text.count(old) == 1, f"the planted bug's text {old!r} is not in the emitted WGSL once:\n{code.text}"
    stage = dataclasses.replace(code, text=code.text.replace(old, new))
    return dataclasses.replace(emitted, stages={**emitted.stages, "vertex": stage})


@pytest.mark.parametrize("name", PORTS)
def test_every_vertex_output_of_the_flagship_and_the_ports_agrees(name):
    effect, scene, program = _example(name)
    column = _wgsl_column(effect, scene, program)
    assert not column.unavailable, column.unavailable
    assert column.failed == 0 and column.worst_ratio < 0.5, column.failures[:2]
    assert column.max_abs_err > 0  # fp32 against fp64: the outputs were read back and compared
    assert column.name.startswith("WGSL vertex function called from a compute entry point, ")
    assert "wgpu" in column.name


def test_each_output_is_the_vertex_function_s_own_field():
    """Every field of the result, the clip position included, read back in its own place: the
    interpreter's values in fp32 rounding, field by field (a shifted stride would mix them)."""
    from dsl.host import prepare_inputs
    from dsl.interp import evaluate
    from shadeonce.check_vertex import vertex_inputs

    _, _, program = _example("view_dependent_bump")
    code = get_backend("wgsl").emit(program, spirv_counts=False).stages["vertex"]
    inputs = prepare_inputs(program, "vertex", vertex_inputs(program, 300, 5))
    got = run_wgpu.run_wgsl_vertex(code.text, code.bindings, inputs, 300)
    want = evaluate(program.vertex, inputs, "fp64")
    assert sorted(got) == sorted(o.name for o in program.vertex.outputs) == ["light_ts", "position", "uv", "view_ts"]
    for name, values in got.items():
        expected = np.asarray(want[name], dtype=np.float64).reshape(300, -1)
        assert values.shape == expected.shape
        np.testing.assert_allclose(values, expected, rtol=1e-4, atol=1e-4 * np.abs(expected).max(), err_msg=name)


def test_the_vertex_function_s_body_is_the_emitted_code():
    _, _, program = _example("skinning")
    code = get_backend("wgsl").emit(program, spirv_counts=False).stages["vertex"]
    module = run_wgpu.vertex_compute_wgsl(code.text, code.bindings, 16)
    assert "@vertex\nfn vs_main(" in code.text
    assert module.startswith(code.text.replace("@vertex\nfn vs_main(", "fn vs_main(", 1))
    assert "@vertex" not in module and "@compute @workgroup_size(64)" in module
    assert "@group(1) @binding(0) var<storage, read>" in module  # the harness's own group
    assert "@group(1)" not in code.text


@pytest.mark.parametrize("effect", [SKINNED, C_RULES], ids=lambda e: e.name)
def test_integer_attributes_and_integer_varyings_agree(effect):
    program = build(effect, DEFAULT_SCENE)
    emitted = get_backend("wgsl").emit(program, spirv_counts=False)
    bindings = emitted.stages["vertex"].bindings
    assert any(o["type"] == "int" for o in bindings["outputs"])  # an int varying is written as its bits
    column = _wgsl_column(effect, DEFAULT_SCENE, program, emitted)
    assert not column.unavailable and column.failed == 0, (column.unavailable, column.failures[:2])


def _lifted_vertex(v, scene):
    corner = v.attribute("corner", vec2)
    lift = texture_lod(v.texture("lift_map"), corner, 0.0)
    v.position(vec4(corner, lift.x, 1.0) * v.uniform("scale", float))
    v.out("quad_uv", corner * lift.y)


def _lifted_fragment(f, scene):
    f.out("color", vec4(f.varying("quad_uv", vec2), 0.0, 1.0))


def test_a_vertex_stage_s_uniforms_and_textures_are_bound():
    """The vertex stage's uniform buffer and texture bind in group 0 as the fragment harness binds
    them (run_wgpu.wgsl_resources): a texture read in the vertex stage agrees with the interpreter."""
    effect = Effect("lifted", _lifted_vertex, _lifted_fragment)
    program = build(effect, DEFAULT_SCENE)
    column = _wgsl_column(effect, DEFAULT_SCENE, program, vertices=512)
    assert not column.unavailable and column.failed == 0, (column.unavailable, column.failures[:2])
    assert column.max_abs_err > 0


def test_a_builtin_parameter_gets_its_value_from_the_harness():
    """naga refuses @builtin on an ordinary function's parameter, so the harness strips it and
    passes the vertex's number (vertex_index) and instance 0 (instance_index)."""
    text = ("struct so_VertexInput {\n    @location(0) base: f32,\n}\n"
            "struct so_Varyings {\n    @builtin(position) so_position: vec4<f32>,\n"
            "    @location(0) @interpolate(flat) which: u32,\n}\n"
            "@vertex\nfn vs_main(@builtin(vertex_index) index: u32, so_in: so_VertexInput, "
            "@builtin(instance_index) instance: u32) -> so_Varyings {\n    var so_out: so_Varyings;\n"
            "    so_out.so_position = vec4<f32>(so_in.base + f32(index), 0.0, 0.0, 1.0);\n"
            "    so_out.which = index * 10u + instance;\n    return so_out;\n}\n")
    bindings = {"inputs": [{"name": "base", "final_name": "base", "type": "float"}], "uniforms": [], "textures": [],
                "outputs": [{"name": "position", "final_name": "so_position", "type": "vec4"},
                            {"name": "which", "final_name": "which", "type": "uint"}]}
    got = run_wgpu.run_wgsl_vertex(text, bindings, {"base": np.full((100, 1), 0.5)}, 100)
    assert got["position"][:, 0].tolist() == [i + 0.5 for i in range(100)]
    assert got["which"][:, 0].tolist() == [10.0 * i for i in range(100)]


@pytest.mark.parametrize("old, new", [
    # a flipped sign on one varying
    ("so_out.view_ts = vec3<f32>(", "so_out.view_ts = -vec3<f32>("),
    # two varyings swapped
    ("so_out.view_ts = vec3<f32>(dot(tangent_ws, to_eye), dot(bitangent_ws, to_eye), dot(normal_ws, to_eye));\n"
     "    so_out.light_ts = vec3<f32>(dot(tangent_ws, to_light), dot(bitangent_ws, to_light), "
     "dot(normal_ws, to_light));",
     "so_out.light_ts = vec3<f32>(dot(tangent_ws, to_eye), dot(bitangent_ws, to_eye), dot(normal_ws, to_eye));\n"
     "    so_out.view_ts = vec3<f32>(dot(tangent_ws, to_light), dot(bitangent_ws, to_light), "
     "dot(normal_ws, to_light));"),
], ids=["sign", "swap"])
def test_a_planted_bug_in_the_flagship_s_wgsl_vertex_text_is_reported(old, new):
    effect, scene, program = _example("view_dependent_bump")
    broken = _plant(get_backend("wgsl").emit(program, spirv_counts=False), old, new)
    column = _wgsl_column(effect, scene, program, broken, 512)
    assert column.failed > 0 and column.failures and column.failures[0].startswith("wgsl vertex: ")
    assert "view_ts" in " ".join(column.failures) or "light_ts" in " ".join(column.failures)


@pytest.mark.parametrize("effect_name, old, new", [
    # the next bone's matrix: the int index is what is wrong
    ("skinning", "finalBonesMatrices[clamp(so_index_2, 0, 99)]", "finalBonesMatrices[clamp(so_index_2 + 1, 0, 99)]"),
    # an int varying one off
    ("skinned", "bone_ids.z + 1", "bone_ids.z + 2"),
])
def test_a_planted_integer_bug_is_reported(effect_name, old, new):
    if effect_name == "skinning":
        effect, scene, program = _example("skinning")
    else:
        effect, scene = SKINNED, DEFAULT_SCENE
        program = build(effect, scene)
    broken = _plant(get_backend("wgsl").emit(program, spirv_counts=False), old, new)
    column = _wgsl_column(effect, scene, program, broken, 512)
    assert column.failed > 0 and column.failures[0].startswith("wgsl vertex: ")
