"""The five LearnOpenGL ports in examples/ against the originals' mathematics.

Each reference is written in NumPy from the original GLSL (LearnOpenGL's lessons), not from the
port, in tests/port_formulas.py (shared with tests/test_ports_render.py, which holds the drivers
to the same formulas): the same sums, loops and rules, vectorized or per sample. The ports run in
the interpreter at fp64, as traced and as optimized (folded, guarded; preshade off, so the
uniforms stay the user's), on random inputs drawn from the domains the ports declare, and must
agree to 1e-5. Every port also keeps the original's interface names and types.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from port_formulas import (EXAMPLES, N, PORTS, close, hdr_buffer, inputs_of, parallax_fragment, parallax_vertex,
                           pbr_fragment, pbr_vertex, port, program_of, run, shadow_fragment, shadow_inputs,
                           shadow_vertex, skinning_fragment, skinning_ids, skinning_vertex, tonemap_fragment)


# ----- every port keeps the original's interface --------------------------------------------------

INTERFACES = {
    "pbr": {"attribute": {"aPos": "vec3", "aTexCoords": "vec2", "aNormal": "vec3"},
            "uniform": {"projection": "mat4", "view": "mat4", "model": "mat4", "albedo": "vec3",
                        "metallic": "float", "roughness": "float", "ao": "float",
                        "lightPositions": "vec3[4]", "lightColors": "vec3[4]", "camPos": "vec3"},
            "texture": {}},
    "parallax_occlusion": {"attribute": {"aPos": "vec3", "aNormal": "vec3", "aTexCoords": "vec2",
                                         "aTangent": "vec3", "aBitangent": "vec3"},
                           "uniform": {"projection": "mat4", "view": "mat4", "model": "mat4", "lightPos": "vec3",
                                       "viewPos": "vec3", "heightScale": "float"},
                           "texture": {"diffuseMap", "normalMap", "depthMap"}},
    "shadow_mapping": {"attribute": {"aPos": "vec3", "aNormal": "vec3", "aTexCoords": "vec2"},
                       "uniform": {"projection": "mat4", "view": "mat4", "model": "mat4", "lightSpaceMatrix": "mat4",
                                   "lightPos": "vec3", "viewPos": "vec3"},
                       "texture": {"diffuseTexture", "shadowMap"}},
    "skinning": {"attribute": {"pos": "vec3", "norm": "vec3", "tex": "vec2", "boneIds": "ivec4", "weights": "vec4"},
                 "uniform": {"projection": "mat4", "view": "mat4", "model": "mat4",
                             "finalBonesMatrices": "mat4[100]"},
                 "texture": set()},
    "tonemap": {"attribute": {"aPos": "vec3", "aTexCoords": "vec2"},
                "uniform": {"hdr": "bool", "exposure": "float"}, "texture": {"hdrBuffer"}},
}

# what a port adds to the original's interface, and why (said in the port's docstring)
ADDED = {"skinning": {"lightDir", "texture_diffuse1"}}  # the lit fragment stage the original lacks


@pytest.mark.parametrize("name", PORTS)
def test_a_port_keeps_the_originals_interface(name):
    program = port(name).trace(port(name).default_scene)
    declared = {"attribute": {}, "uniform": {}, "texture": {}}
    for stage in (program.vertex, program.fragment):
        for node in stage.inputs:
            role, input_name = node.attr
            if role in declared:
                declared[role][input_name] = node.type.name
    want = INTERFACES[name]
    assert declared["attribute"] == want["attribute"]
    uniforms = {k: v for k, v in declared["uniform"].items() if k not in ADDED.get(name, ())}
    assert uniforms == want["uniform"]
    assert set(declared["texture"]) - ADDED.get(name, set()) == set(want["texture"])
    colours = [o for o in program.fragment.outputs if o.role == "color"]
    assert [(o.name, o.node.type.name) for o in colours] == [("FragColor", "vec4")]



# ----- the comparisons ----------------------------------------------------------------------------

FORMS = ["traced", "optimized"]


@pytest.mark.parametrize("form", FORMS)
def test_pbr_equals_the_originals_formula(form):
    program = program_of("pbr", form)
    for seed in (1, 2):
        inputs = inputs_of(program, "fragment", seed)
        close(run(program, "fragment", inputs)["FragColor"], pbr_fragment(inputs))


@pytest.mark.parametrize("form", FORMS)
def test_parallax_occlusion_equals_the_originals_ray_march_and_discard(form):
    program = program_of("parallax_occlusion", form)
    inputs = inputs_of(program, "fragment", 3, n=256)
    got = run(program, "fragment", inputs)
    want, discard = parallax_fragment(inputs)
    assert got["discard"][:, 0].tolist() == discard.tolist()
    assert 0 < discard.sum() < len(discard)  # both sides of the discard are exercised
    close(got["FragColor"], want, where=~discard)


@pytest.mark.parametrize("form", FORMS)
def test_shadow_mapping_equals_the_originals_pcf(form):
    program = program_of("shadow_mapping", form)
    inputs = shadow_inputs(inputs_of(program, "fragment", 4), N)
    want = shadow_fragment(inputs)
    close(run(program, "fragment", inputs)["FragColor"], want)


@pytest.mark.parametrize("form", FORMS)
def test_skinning_follows_the_originals_loop_rules(form):
    program = program_of("skinning", form)
    inputs = inputs_of(program, "vertex", 5)
    inputs["boneIds"] = skinning_ids(np.random.default_rng(50), N)
    got = run(program, "vertex", inputs)
    want = skinning_vertex(inputs)
    for name in ("position", "TexCoords", "Normal"):
        close(got[name], want[name])
    fragment_inputs = inputs_of(program, "fragment", 6)
    close(run(program, "fragment", fragment_inputs)["FragColor"], skinning_fragment(fragment_inputs))


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("operator", ["exposure", "reinhard", "aces"])
def test_tonemap_equals_the_originals_operators(operator, form):
    program = program_of("tonemap", form, {"operator": operator})
    for hdr in (True, False):
        inputs = inputs_of(program, "fragment", 7)
        inputs["hdrBuffer"] = hdr_buffer(70)
        inputs["hdr"] = hdr
        close(run(program, "fragment", inputs)["FragColor"], tonemap_fragment(inputs, operator))


VERTEX_REFERENCES = {"pbr": pbr_vertex, "parallax_occlusion": parallax_vertex, "shadow_mapping": shadow_vertex}


@pytest.mark.parametrize("name", sorted(VERTEX_REFERENCES))
def test_vertex_stages_equal_the_originals(name):
    program = program_of(name, "traced")
    inputs = inputs_of(program, "vertex", 8)
    got = run(program, "vertex", inputs)
    want = VERTEX_REFERENCES[name](inputs)
    assert set(got) == set(want)
    for output, value in want.items():
        close(got[output], value)


@pytest.mark.parametrize("operator", ["aces", "reinhard"])
def test_the_tone_maps_scene_files_choose_its_operator(operator):
    from dsl import load_scene

    effect = port("tonemap")
    program = effect.trace(load_scene(str(EXAMPLES / "scenes" / "tonemap" / f"{operator}.toml")))
    inputs = inputs_of(program, "fragment", 9)
    inputs["hdrBuffer"] = hdr_buffer(90)
    inputs["hdr"] = True
    close(run(program, "fragment", inputs)["FragColor"], tonemap_fragment(inputs, operator))


def test_the_default_tone_map_is_the_lessons_exposure_line():
    effect = port("tonemap")
    assert effect.settings["operator"].default == "exposure"
    assert port("tonemap").trace(effect.default_scene).fragment.outputs[0].name == "FragColor"


def test_a_planted_bug_in_a_port_is_reported():
    # the PBR port with pi taken as 3 (its GGX and its Lambert term): the comparison must notice
    effect = port("pbr")
    effect.fragment.__globals__["math"] = type("planted", (), {"pi": 3.0})
    program = effect.trace(effect.default_scene)
    inputs = inputs_of(program, "fragment", 1)
    with pytest.raises(AssertionError, match="Not equal to tolerance"):
        close(run(program, "fragment", inputs)["FragColor"], pbr_fragment(inputs))



# ----- on a driver ----------------------------------------------------------------------------------
# Only the ARB writer expresses ports on today's main (the tone map under ARBfp1.0's limits; PBR's
# unrolled lights and skinning's 100 bones, through ARL, under Mesa's native limits); the C-like
# writers' control flow, integers and arrays have not landed, so the emission of every target and
# the GLSL/HLSL/WGSL drivers are not tested here yet (see docs/ports.md).

ARB_RUNS = [("tonemap", None, "spec"), ("tonemap", "aces", "spec"), ("tonemap", "reinhard", "spec"),
            ("pbr", None, "native"), ("skinning", None, "native")]


@pytest.mark.parametrize("name, scene, limits", ARB_RUNS)
def test_a_port_on_mesas_arb_driver_agrees_with_the_interpreter(name, scene, limits, capsys):
    from shadeonce.cli import main

    args = ["check", str(EXAMPLES / f"{name}.py"), "--target", "arb", "--arb-limits", limits, "--samples", "256",
            "--json"]
    if scene:
        args += ["--scene", str(EXAMPLES / "scenes" / name / f"{scene}.toml")]
    code = main(args)
    report = json.loads(capsys.readouterr().out)
    for column in ("text", "driver", "vertex"):
        result = report["targets"]["arb"][column]
        assert "unavailable" not in result, (column, result)
        assert result["failed_samples"] == 0, (column, result)
    assert "ARB_fragment_program" in report["targets"]["arb"]["driver"]["name"]
    assert code == 0
