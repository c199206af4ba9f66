"""check's vertex column: every vertex output on llvmpipe through transform feedback, against the
traced program in fp64; a planted bug in the emitted vertex text must be reported."""
from __future__ import annotations

import dataclasses

import pytest

from backends import get_backend
from dsl import load_scene
from dsl.passes import specialize
from dsl.pipeline import build
from shadeonce.check_vertex import UNAVAILABLE, compare_vertex

from conftest import FLAGSHIP

TARGETS = ("glsl", "glsl_es", "hlsl", "glsl_vk", "wgsl", "arb")


def emitted_for(program, targets=TARGETS):
    return {t: get_backend(t).emit(program) if t == "arb" else get_backend(t).emit(program, spirv_counts=False)
            for t in targets}


@pytest.mark.parametrize("scene_name", ["default", "world_space", "per_vertex"])
def test_every_vertex_output_agrees_on_the_driver(flagship, scene_name):
    scene = load_scene(str(FLAGSHIP.parent / "scenes" / f"{scene_name}.toml"))
    program = build(flagship, scene)
    columns = compare_vertex(program, specialize(flagship.trace(scene), scene), emitted_for(program), 1024)
    for target, column in columns.items():
        if target in UNAVAILABLE:
            assert column.unavailable == UNAVAILABLE[target]
            continue
        assert not column.unavailable, (target, column.unavailable)
        assert column.failed == 0 and column.worst_ratio < 0.5, (target, column.failures[:2])
        assert ("transform feedback" in column.name or target == "arb" and "drawn as points" in column.name
                or target == "wgsl" and "called from a compute entry point" in column.name)


def plant(emitted, old: str, new: str):
    code = emitted.stages["vertex"]
    assert old in code.text, old
    stage = dataclasses.replace(code, text=code.text.replace(old, new, 1))
    return dataclasses.replace(emitted, stages={**emitted.stages, "vertex": stage})


@pytest.mark.parametrize("target, old, new", [
    ("glsl", "dot(bitangent_ws, to_eye)", "dot(bitangent_ws, to_light)"),  # a wrong operand
    ("hlsl", "mul(view_proj, world)", "mul(world, view_proj)"),  # a transposed matrix product
    ("glsl_vk", "so_varying_uv = uv;", "so_varying_uv = uv.yx;"),  # a swapped swizzle
    ("arb", "DPH R0.z, position.xyzz, model[1];", "DPH R0.z, position.xyzz, model[2];"),  # a wrong matrix row
])
def test_a_planted_bug_in_the_vertex_text_is_reported(flagship, target, old, new):
    program = build(flagship, flagship.default_scene)
    emitted = emitted_for(program, (target,))
    text = emitted[target].stages["vertex"].text
    if old not in text:  # the writer's spelling decides the exact text; find the line to break
        pytest.fail(f"{target}'s vertex text no longer contains {old!r}: update the planted bug\n{text}")
    broken = {target: plant(emitted[target], old, new)}
    column = compare_vertex(program, specialize(flagship.trace(flagship.default_scene), flagship.default_scene),
                            broken, 512)[target]
    assert column.failed > 0 and column.failures and f"{target} vertex:" in column.failures[0]


def _displacing_vertex(level: float):
    from dsl import Effect, texture_lod, vec2, vec3, vec4

    def vertex(v, scene):
        p = v.attribute("position", vec3, kind="position")
        height = texture_lod(v.texture("height_map"), v.attribute("uv", vec2, kind="texcoord"), level)
        v.position(vec4(p + vec3(0.0, 0.0, height.x), 1.0))
        v.out("shade", height.yzw)

    def fragment(f, scene):
        f.out("color", vec4(f.varying("shade", vec3, range=(0.0, 1.0)), 1.0))

    return Effect(f"displace_lod_{level:g}".replace(".", "_"), vertex, fragment)


@pytest.mark.parametrize("level", [0.0, 1.5])
def test_a_texture_the_vertex_stage_reads_is_bound_on_every_route(level):
    # a height map read by level (a vertex stage has no derivatives): the GL harness bound no
    # texture, so every vertex read zero, and the WGSL one bound the base level only
    effect = _displacing_vertex(level)
    program = build(effect)
    targets = ("glsl", "glsl_es", "hlsl", "glsl_vk", "wgsl")
    columns = compare_vertex(program, effect.trace(), emitted_for(program, targets), 512)
    for target, column in columns.items():
        assert not column.unavailable, (target, column.unavailable)
        assert column.failed == 0, (target, column.failures[:2])
