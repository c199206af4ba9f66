"""Small effects that the C-like writers' type tests share, each reaching one part of the
language's types: INTEGERS (int and uint arithmetic, C's division and remainder, shifts, bitwise
ops, conversions, min/max/abs/clamp/sign), LOGIC (bools and bvecs: and, or, xor, not, selects of
bools and ints), AGGREGATES (uniform arrays of structs, numbers and vectors, a struct uniform with
an array field, clamped dynamic indexing, a local array with an element replaced, a struct
built and read), TARGETS (several colour outputs of float, vec2 and vec3), SKINNED (an ivec4
attribute indexing a uniform mat4 array, a flat int varying) and C_RULES (int varyings through
division, remainder, shifts and an out-of-range index, for a test to give exact inputs)."""
from __future__ import annotations

from dsl import (Effect, abs_, and_, array, clamp, equal, ivec3, ivec4, mat4, max_, min_, not_, not_equal, or_,
                 select, sign, struct, to_bool, to_float, to_int, to_uint, uint, uvec2, vec2, vec3, vec4)


def quad_vertex(v, scene):
    corner = v.attribute("corner", vec2)
    v.position(vec4(corner, 0.0, 1.0))
    v.out("quad_uv", corner * 0.5 + 0.5)


def _integers(f, scene):
    uv = f.varying("quad_uv", vec2)
    count = f.uniform("count", int, range=(1, 9))
    mask = f.uniform("mask", uint)
    column = to_int(uv.x * 100.0) - 50
    row = to_int(uv.y * 37.0) - 11
    mixed = column / 7 + column % 5 + row % count - (column << 2) + (row >> 1) + (column & row) + (column | 3) \
        + (column ^ row) + ~column
    texel = to_uint(abs_(uv) * 1000.0)
    unsigned = texel / uvec2(7) + texel % uvec2(3) + (texel >> 1) + (texel << mask) + max_(texel, uvec2(mask))
    cell = ivec3(column, row, count)
    folded = abs_(cell) + min_(cell, ivec3(3)) + clamp(cell, -2, 5) + sign(cell)
    f.out("color", vec4(to_float(folded) * 0.01 + to_float(unsigned.x + unsigned.y) * 0.001,
                        to_float(mixed) * 0.001 + to_float(to_bool(mixed))))


INTEGERS = Effect("integers", quad_vertex, _integers)


def _logic(f, scene):
    uv = f.varying("quad_uv", vec2)
    enabled = f.uniform("enabled", bool)
    column = to_int(uv.x * 20.0) - 10
    cell = ivec3(column, to_int(uv.y * 9.0), 2)
    inside = and_(cell > ivec3(0), cell < ivec3(6))
    outside = or_(inside, not_(equal(cell, ivec3(2))))
    either = ((column < 3) & enabled) | ~(column > 7) ^ equal(column, 4)
    picked = select(outside, cell, -cell)
    flags = select(either, inside, outside)
    f.out("color", vec4(to_float(picked) * 0.1 + to_float(flags), select(either, 1.0, 0.0)
                        + to_float(not_equal(inside, outside).x)))


LOGIC = Effect("logic", quad_vertex, _logic)

Light = struct("Light", position=vec3, color=vec3, on=bool)
Falloff = struct("Falloff", weights=array(float, 3), steps=int)


def _aggregates(f, scene):
    uv = f.varying("quad_uv", vec2)
    lights = f.uniform("lights", array(Light, 4))
    gains = f.uniform("gains", array(float, 4))
    masks = f.uniform("masks", array(bool, 3))
    offsets = f.uniform("offsets", array(vec2, 2))
    falloff = f.uniform("falloff", Falloff)
    key = f.uniform("key", Light)
    i = to_int(uv.x * 6.0) - 1  # -1 .. 5: reaches past both ends of every array
    light = lights[i]
    lit = select(light.on, light.color, vec3(0.0)) + light.position * gains[i + 1] + key.color
    ramp = array(float, 4)(uv.x, uv.y, 0.5, 0.25).set(i, 2.0)
    made = Light(position=vec3(uv, 1.0), color=lit, on=masks[i])
    shade = select(made.on, ramp[i + 2], falloff.weights[i] + to_float(falloff.steps)) + offsets[i].y
    f.out("color", vec4(lit * made.position, shade + ramp[i]))


AGGREGATES = Effect("aggregates", quad_vertex, _aggregates)


def _targets(f, scene):
    uv = f.varying("quad_uv", vec2)
    tint = f.uniform("tint", vec3)
    f.out("color", vec4(tint * uv.x, 1.0))
    f.out("coverage", uv.x * uv.y)
    f.out("motion", uv - 0.5)
    f.out("normal", tint.zyx * uv.y)


TARGETS = Effect("targets", quad_vertex, _targets)


def _skinned_vertex(v, scene):
    corner = v.attribute("corner", vec2)
    bone_ids = v.attribute("bone_ids", ivec4)
    bones = v.uniform("bones", array(mat4, 4))
    v.position(bones[bone_ids.x] * vec4(corner, 0.0, 1.0) + bones[bone_ids.y] * vec4(0.0, corner, 1.0))
    v.out("quad_uv", corner * 0.5 + 0.5)
    v.out("bone", bone_ids.z + 1)


def _skinned_fragment(f, scene):
    bone = f.varying("bone", int)
    f.out("color", vec4(f.varying("quad_uv", vec2), to_float(bone) * 0.25, 1.0))


def _c_rules(f, scene):
    a = f.varying("dividend", int)
    b = f.varying("divisor", int)
    table = f.uniform("table", array(float, 4))
    shifted = (a << b) + (a >> b)
    f.out("color", vec4(to_float(a / b), to_float(a % b), to_float(shifted), table[b]))


def _c_rules_vertex(v, scene):
    quad_vertex(v, scene)
    v.out("dividend", v.attribute("numerator", int))
    v.out("divisor", v.attribute("denominator", int))


C_RULES = Effect("c_rules", _c_rules_vertex, _c_rules)
SKINNED = Effect("skinned", _skinned_vertex, _skinned_fragment)
EFFECTS = {"integers": INTEGERS, "logic": LOGIC, "aggregates": AGGREGATES, "targets": TARGETS, "skinned": SKINNED}
