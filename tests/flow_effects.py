"""Small effects with control flow and functions, for the C-like writers' tests: each short
enough to read whole. BRANCHES chooses with cond and discards; LOOPS has a counted loop and a
ray march with a data-dependent exit; FUNCTIONS calls a user function (which calls another)
from two places; NESTED has a branch in a loop in a function, and a loop whose test needs a
statement of its own; SHARED calls one function from both stages."""
from __future__ import annotations

from dsl import (Effect, cond, dot, fori_loop, function, mat4, max_, named, normalize, texture, texture_lod, vec2,
                 vec3, vec4, while_loop)
from small_effects import quad_vertex


def _branches_fragment(f, scene):
    uv = f.varying("quad_uv", vec2)
    edge = f.uniform("edge", float)
    tex = f.texture("detail_map")
    base = texture(tex, uv)

    def lit(shade):
        return normalize(base.xyz * 2.0 - 1.0) * shade, shade + 0.5

    def unlit(shade):
        return base.zyx * edge, shade * 2.0

    tint, weight = cond(uv.x > edge, lit, unlit, base.w)
    f.discard(weight < 0.6)
    f.out("color", vec4(named("tint", tint) * weight, 1.0))


BRANCHES = Effect("branches", quad_vertex, _branches_fragment)


def _loops_fragment(f, scene):
    uv = f.varying("quad_uv", vec2)
    edge = f.uniform("edge", float)
    tex = f.texture("detail_map")

    def blur(i, total, scale):
        return total + texture_lod(tex, uv * scale, 0.0).xyz * scale, scale * 0.5

    total, _scale = fori_loop(0, 4, blur, (vec3(0.0, 0.0, 0.0), 1.0))

    def above(depth, height):
        return depth < height

    def march(depth, height):
        return depth + 0.125, texture_lod(tex, uv + vec2(depth, 0.0), 0.0).x * edge

    depth, height = while_loop(above, march, (0.0, 1.0))
    f.out("color", vec4(total * 0.5, depth + height))


LOOPS = Effect("loops", quad_vertex, _loops_fragment)


@function
def lambert(normal, light):
    return max_(dot(normal, light), 0.0)


@function
def shade(normal, light, albedo):
    return albedo * lambert(normalize(normal), light)


def _functions_fragment(f, scene):
    uv = f.varying("quad_uv", vec2)
    albedo = texture(f.texture("detail_map"), uv).xyz
    key = shade(vec3(uv, 1.0), f.uniform("key_light", vec3), albedo)
    fill = shade(vec3(uv.y, uv.x, 1.0), f.uniform("fill_light", vec3), albedo)
    f.out("color", vec4(key + fill * 0.25, 1.0))


FUNCTIONS = Effect("functions", quad_vertex, _functions_fragment)


def _nested_fragment(f, scene):
    uv = f.varying("quad_uv", vec2)
    edge = f.uniform("edge", float)
    tex = f.texture("detail_map")

    @function
    def smear(coord):  # a function with a loop, and a branch in the loop
        def step(i, total, scale):
            probe = texture_lod(tex, coord * scale, 0.0)
            (kept,) = cond(probe.x > edge, lambda: (total + probe.xyz,), lambda: (total * 0.5,))
            return kept, scale * 1.5

        total, _scale = fori_loop(0, 3, step, (vec3(0.0, 0.0, 0.0), 1.0))
        return total

    def deeper(depth):  # a test that needs a statement of its own
        return named("probe", texture_lod(tex, uv + vec2(depth, depth), 0.0).y * 2.0) > depth + edge

    def sink(depth):
        return depth + 0.25

    depth = while_loop(deeper, sink, 0.0)
    f.out("color", vec4(smear(uv) + smear(uv.yx), depth))


NESTED = Effect("nested", quad_vertex, _nested_fragment)


@function
def squash(x, k):
    return x / (x + k)


def _squashed_vertex(v, scene):
    corner = v.attribute("corner", vec2)
    v.position(v.uniform("clip_from_quad", mat4) * vec4(corner, 0.0, 1.0))
    v.out("quad_uv", squash(corner * 0.5 + 0.5, 1.0))


def _squashed_fragment(f, scene):
    f.out("color", vec4(squash(f.varying("quad_uv", vec2), f.uniform("k", float)), 0.0, 1.0))


SHARED = Effect("shared", _squashed_vertex, _squashed_fragment)  # one function, both stages
