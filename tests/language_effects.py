"""Small effects that each use one construct of the grown language, for the product's commands
(check, eval, stability): a branch, a counted loop, a data-dependent loop, discard, int
uniforms, a uniform array of structs read by a function, two outputs of other names and sizes,
the window's builtins (frag_coord, front_facing), and a vertex stage that picks a bone matrix by
an int attribute. Each declares its inputs' domains, so the samples are what a host would give."""
from __future__ import annotations

from pathlib import Path

from dsl import (Effect, array, cond, dot, fori_loop, function, ivec2, ivec4, length, mat4, max_, select, struct,
                 to_float, to_int, vec2, vec3, vec4, while_loop)


def quad_vertex(v, scene):
    corner = v.attribute("corner", vec2, range=(-1.0, 1.0))
    v.position(vec4(corner, 0.0, 1.0))
    v.out("uv", corner)


def _branch(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    lit = cond(uv.x > 0.25, lambda: vec3(uv * 2.0, 1.0), lambda: vec3(-uv.y, 0.5, uv.x * uv.x))
    f.out("FragColor", vec4(lit, 1.0))


def _counted_loop(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    gain = f.uniform("gain", float, range=(0.0, 2.0))
    total = fori_loop(0, 4, lambda i, acc: acc * gain + to_float(i) * uv.x, 0.0)
    f.out("FragColor", vec4(total, uv, 1.0))


def _march(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    step = f.uniform("step", float, range=(0.125, 0.5))
    depth, steps = while_loop(lambda d, n: d < uv.y + 1.0, lambda d, n: (d + step, n + 1.0), (0.0, 0.0))
    f.out("FragColor", vec4(depth, steps * 0.1, 0.0, 1.0))


def _discarding(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    cutoff = f.uniform("cutoff", float, range=(-0.5, 0.5))
    f.discard(uv.x < cutoff)
    f.out("FragColor", vec3(uv * 0.5 + 0.5, 1.0))


def _int_uniforms(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    cells = f.uniform("cells", int, range=(1, 8))
    cell = to_int((uv * 0.5 + 0.5) * to_float(cells))
    checker = (cell.x + cell.y) % 2
    f.out("FragColor", vec4(to_float(checker), to_float(cell * ivec2(1, 2)) / 16.0, 1.0))


Light = struct("Light", position=vec3, color=vec3)


@function
def falloff(d):
    return 1.0 / (1.0 + dot(d, d))


def _lights(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    lights = f.uniform("lights", array(Light, 3))
    here = vec3(uv, 0.0)
    total = fori_loop(0, 3, lambda i, acc: acc + lights[i].color * falloff(lights[i].position - here), vec3(0.0))
    f.out("FragColor", vec4(total, 1.0))


def _two_outputs(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    tint = f.uniform("tint", vec3, kind="colour")
    f.out("FragColor", vec4(tint * (uv.x * 0.5 + 0.5), 1.0))
    f.out("BrightColor", max_(length(uv) - 0.5, 0.0))


def _window(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    pixel = f.frag_coord.xy * 0.001
    f.out("FragColor", vec4(select(f.front_facing, vec3(pixel, uv.x), vec3(1.0)), 1.0))


def effect_file(folder: Path, name: str) -> Path:
    """An effect file for the command line that defines `effect` as EFFECTS[name]."""
    path = folder / f"{name}.py"
    path.write_text(f"import sys\nsys.path.insert(0, {str(Path(__file__).parent)!r})\n"
                    f"from language_effects import EFFECTS\neffect = EFFECTS[{name!r}]\n")
    return path


def _bones_vertex(v, scene):
    position = v.attribute("position", vec3, kind="position")
    ids = v.attribute("boneIds", ivec4, range=(-1, 3))
    bones = v.uniform("bones", array(mat4, 3))
    v.position(bones[ids.x] * vec4(position, 1.0))
    v.out("uv", position.xy)


EFFECTS = {
    "branch": Effect("branch", quad_vertex, _branch),
    "counted_loop": Effect("counted_loop", quad_vertex, _counted_loop),
    "march": Effect("march", quad_vertex, _march),
    "discarding": Effect("discarding", quad_vertex, _discarding),
    "int_uniforms": Effect("int_uniforms", quad_vertex, _int_uniforms),
    "lights": Effect("lights", quad_vertex, _lights),
    "two_outputs": Effect("two_outputs", quad_vertex, _two_outputs),
    "window": Effect("window", quad_vertex, _window),
    "bones": Effect("bones", _bones_vertex, _two_outputs),
}
