"""Small effects that use the builtins of issue 10 point 5, for the backend, driver and golden tests.

BUILTINS uses every one of them (exp ... ceil, matrix products, transpose, inverse, determinant,
outer products, matrix constructors from columns and mat3(mat4)); ARB refuses its inverse of a
matrix of uniforms and varyings. BUILTINS_ARB and BUILTINS_ARB_MATRIX are the parts ARB assembly can express (in two, for
ARBfp1.0's 48 instructions): exp, log, tan, mod, fma, trunc, round, ceil; a matrix product and a
transposed uniform matrix applied to a vector, and a mat3 built from varyings inverted, its
determinant and an outer product. The matrices that
are inverted are built from varyings, so no preshader moves them to the host; each is the
identity plus a small varying part, so it stays well conditioned. Values sit away from the
points where floor, ceil, trunc and round jump only as random samples do.
"""
from __future__ import annotations

from dsl import (Effect, acos, asin, atan, atan2, ceil, determinant, dot, exp, floor as floor_, fma, inverse, log, mat3,
                 mat4, mod, select,
                 outer, round_, tan, transpose, trunc, vec2, vec3, vec4)
from dsl import abs_, clamp, max_, min_, sign, to_float, to_int


def _vertex(v, scene):
    corner = v.attribute("corner", vec2)
    v.position(v.uniform("clip_from_quad", mat4) * vec4(corner, 0.0, 1.0))
    v.out("wave", vec3(corner * 0.5, 0.25))
    v.out("shear", vec4(corner * 0.125, 0.0625, -0.125))


def _float_part(f):
    wave = f.varying("wave", vec3, range=(-0.9, 0.9))
    period = f.uniform("period", float, range=(0.25, 4.0))
    spread = f.uniform("spread", vec3, range=(-8.0, 8.0))
    grown = exp(wave) + log(wave * wave + 0.5)
    bent = tan(wave * 1.2) * 0.25
    wrapped = mod(spread * wave * 5.0, period) + mod(spread, -period) * 0.125
    fused = fma(wave, spread, vec3(0.5, -0.25, 1.0))
    snapped = trunc(spread * wave) + round_(spread * 1.3) - ceil(spread * wave * 0.7)
    return wave, grown + bent + wrapped * 0.5 + fused * 0.125 + snapped * 0.0625


def _matrix_part(f, wave):
    shear = f.varying("shear", vec4, range=(-0.2, 0.2))
    frame = f.uniform("frame", mat4)
    tilt = f.uniform("tilt", mat4)
    near_identity = mat4(vec4(1.0, shear.x, 0.0, shear.y), vec4(shear.z, 1.0, shear.w, 0.0),
                         vec4(0.0, shear.y, 1.0, shear.x), vec4(shear.w, 0.0, shear.z, 1.0))
    warp = near_identity
    undone = inverse(warp * frame) * vec4(wave, 1.0)
    upper = mat3(tilt) * wave + transpose(mat3(frame)) * wave
    flat = mat3(vec3(1.0, shear.x, shear.y), vec3(shear.z, 1.0, 0.0), vec3(shear.w, 0.0, 1.0))
    unflat = inverse(flat) * wave * determinant(flat) + determinant(warp) * 0.5
    spread_out = outer(wave, vec3(0.5, 1.0, -1.0)) * wave + (outer(shear, vec4(wave, 1.0)) * shear).xyz
    return undone.xyz * 0.25 + upper * 0.125 + unflat + spread_out + (frame * tilt * vec4(wave, 1.0)).xyz * 0.125


def _angles(wave):
    return asin(wave * 0.9) + acos(wave.zxy * 0.8) * 0.5 + atan(wave * 3.0) + atan2(wave.yzx, wave + 1.5)


def _fragment(f, scene):
    wave, floats = _float_part(f)
    f.out("color", vec4(floats + _matrix_part(f, wave) + _angles(wave) * 0.25, dot(wave, wave)))


def _floats_fragment(f, scene):
    wave, floats = _float_part(f)
    f.out("color", vec4(floats, 1.0))


def _angles_fragment(f, scene):
    f.out("color", vec4(_angles(f.varying("wave", vec3, range=(-0.9, 0.9))), 1.0))


def _matrices_fragment(f, scene):
    wave = f.varying("wave", vec3, range=(-0.9, 0.9))
    f.out("color", vec4(_matrix_part(f, wave), 1.0))


def _fragment_arb(f, scene):
    wave, floats = _float_part(f)
    f.out("color", vec4(floats, dot(wave, wave)))


def _fragment_arb_matrix(f, scene):
    wave = f.varying("wave", vec3, range=(-0.9, 0.9))
    shear = f.varying("shear", vec4, range=(-0.2, 0.2))
    frame = f.uniform("frame", mat4)
    tilt = f.uniform("tilt", mat4)
    moved = (frame * tilt * vec4(wave, 1.0)).xyz + (transpose(frame) * vec4(wave, 0.5)).xyz
    flat = mat3(vec3(1.0, shear.x, shear.y), vec3(shear.z, 1.0, 0.0), vec3(shear.w, 0.0, 1.0))
    unflat = inverse(flat) * wave + outer(wave, shear.xyz) * wave * determinant(flat)
    f.out("color", vec4(moved * 0.125 + unflat, dot(wave, wave)))


BUILTINS = Effect("builtins", _vertex, _fragment)
# the same in three parts, so that each is checked with its own tolerance (the angles' is looser)
FLOATS = Effect("builtin_floats", _vertex, _floats_fragment)
ANGLES = Effect("builtin_angles", _vertex, _angles_fragment)
MATRICES = Effect("builtin_matrices", _vertex, _matrices_fragment)
BUILTINS_ARB = Effect("builtins_arb", _vertex, _fragment_arb)
BUILTINS_ARB_MATRIX = Effect("builtins_arb_matrix", _vertex, _fragment_arb_matrix)


def _host_builtins_fragment(f, scene):
    """Uniform-only builtins, which the preshader moves into derived uniforms (host code)."""
    frame = f.uniform("frame", mat4)
    gain = f.uniform("gain", vec3, range=(-3.0, 3.0))
    steady = mat4(*(frame[j] + vec4(*(4.0 if i == j else 0.0 for i in range(4))) for j in range(4)))
    undone = inverse(steady) * vec4(gain, 1.0) + transpose(frame) * frame * vec4(gain, 0.0)
    turned = inverse(mat3(steady)) * gain * determinant(steady) + outer(gain, gain.zxy) * gain
    shaped = exp(gain * 0.5) + log(gain * gain + 1.0) + tan(gain * 0.4) + asin(gain * 0.3) + acos(gain * 0.3)
    cut = atan(gain) + atan2(gain, gain.yzx) + mod(gain * 3.0, 0.7) + fma(gain, gain, gain) + trunc(gain * 2.2)
    snapped = round_(gain * 2.0) + ceil(gain * 1.7) + round_(vec3(2.5, -3.5, 0.5))
    wave = f.varying("wave", vec3)
    f.out("color", vec4((turned + shaped + cut + snapped) * wave, 1.0) + undone * wave.x)


HOST_BUILTINS = Effect("host_builtins", _vertex, _host_builtins_fragment)


def _window_fragment(f, scene):
    wave = f.varying("wave", vec3, range=(-0.9, 0.9))
    position = f.frag_coord
    checker = mod(floor_(position.x * 0.25) + floor_(position.y * 0.125), 2.0)
    f.out("color", vec4(position.xy * 0.001 + wave.xy, position.z + checker, position.w))


def _facing_fragment(f, scene):
    wave = f.varying("wave", vec3, range=(-0.9, 0.9))
    f.out("color", vec4(select(f.front_facing, wave, -wave), 1.0))


WINDOW = Effect("builtin_frag_coord", _vertex, _window_fragment)
FACING = Effect("builtin_front_facing", _vertex, _facing_fragment)


def _integer_fragment(f, scene):
    wave = f.varying("wave", vec3, range=(-0.9, 0.9))
    a, b = to_int(wave * 40.0), to_int(wave.zxy * 30.0)
    mixed = min_(a, b) + max_(a, b) * 2 + abs_(a) * 3 + clamp(a, -7, 9) * 5 + sign(b)
    f.out("color", vec4(to_float(mixed) * 0.01, 1.0))


INTEGERS = Effect("builtin_integers", _vertex, _integer_fragment)
