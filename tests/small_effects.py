"""Small effects the C-like backend tests share: each is short enough to read whole and uses
input names of its own. TEXTURED and ASSORTED are golden-file subjects (ASSORTED reaches select,
comparisons, mix, smoothstep, pow, reflect, derivatives and texture levels); RESERVED names its
inputs after reserved words of the targets; VERTEX_BIAS samples with a bias in the vertex stage,
which has no level of detail to bias."""
from __future__ import annotations

import dsl
from dsl import (Effect, clamp, dFdx, dFdy, dot, fract, max_, min_, mix, normalize, pow_, reflect, saturate, select,
                 smoothstep, step, texture, texture_bias, texture_lod, vec2, vec3, vec4, mat4)


def quad_vertex(v, scene):
    corner = v.attribute("corner", vec2)
    v.position(v.uniform("clip_from_quad", mat4) * vec4(corner, 0.0, 1.0))
    v.out("quad_uv", corner * 0.5 + 0.5)


def _textured_fragment(f, scene):
    f.out("color", texture(f.texture("base_map"), f.varying("quad_uv", vec2)) * f.uniform("tint", vec4))


TEXTURED = Effect("textured", quad_vertex, _textured_fragment)


def _assorted_fragment(f, scene):
    uv = f.varying("quad_uv", vec2)
    edge = f.uniform("edge", float)
    tex = f.texture("detail_map")
    a = texture(tex, uv)
    b = texture_bias(tex, uv * 2.0, edge)
    c = texture_lod(tex, uv, 1.5)
    n = normalize(a.xyz * 2.0 - 1.0)
    r = reflect(-n, vec3(0.0, 0.0, 1.0))
    wave = smoothstep(0.2, 0.8, fract(uv.x * 4.0)) * pow_(saturate(r.z), edge + 1.0)
    ramp = step(edge, b.y) - min_(c.x, 0.5) / (b.w + 1.0)
    picked = select(a.xyz > vec3(0.5, 0.5, 0.5), mix(b.xyz, c.xyz, wave), clamp(c.xyz, 0.0, edge))
    slope = dFdx(uv.x) - dFdy(uv.y)
    chosen = select(edge < slope, max_(picked, ramp), picked - (ramp - slope))
    f.out("color", vec4(chosen, dot(chosen, vec3(0.25, 0.5, 0.25))))


ASSORTED = Effect("assorted", quad_vertex, _assorted_fragment)


def _reserved_vertex(v, scene):
    sample = v.attribute("sample", vec3)
    point = v.attribute("point", vec2)
    input_ = v.attribute("input", vec4)
    var = v.uniform("var", mat4)
    v.position(var * vec4(sample, 1.0))
    v.out("output", point * input_.w)
    v.out("line", input_.xyz)


def _reserved_fragment(f, scene):
    texture_ = f.texture("texture")
    value = texture(texture_, f.varying("output", vec2)).xyz * f.varying("line", vec3) * f.uniform("mix", float)
    f.out("fragment", vec4(dsl.named("dot", normalize(value)), 1.0))


RESERVED = Effect("reserved", _reserved_vertex, _reserved_fragment)


def _vertex_bias_vertex(v, scene):
    corner = v.attribute("corner", vec2)
    height = texture_bias(v.texture("lift_map"), corner, 1.0).x
    v.position(vec4(corner, height, 1.0))
    v.out("quad_uv", corner)


def _plain_fragment(f, scene):
    f.out("color", vec4(f.varying("quad_uv", vec2), 0.0, 1.0))


VERTEX_BIAS = Effect("vertex_bias", _vertex_bias_vertex, _plain_fragment)
# the line where VERTEX_BIAS makes its texture_bias: a refusal must name it
VERTEX_BIAS_LINE = _vertex_bias_vertex.__code__.co_firstlineno + 2


PLAIN = dsl.Scene(name="plain", constants=())  # the small effects have no uniform for a scene to fix
