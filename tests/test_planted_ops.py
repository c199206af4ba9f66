"""Each op row of dsl/ops.py against a real driver, one op at a time.

The interpreter, the constant folder and the text readers all compute an op with its row's NumPy
function, so a wrong row (a cross product with a sign turned, mix with its ends swapped, step at
its edge) is invisible to every comparison among them. Mesa's llvmpipe computes GLSL's builtins
from the GLSL spec, independently: here every float op is written alone into a GLSL fragment
shader, run on llvmpipe, and compared with the fp32 interpreter. Integer-valued operands (floors
of the inputs) make ties, so comparisons and step are seen exactly at their edges.
"""
from __future__ import annotations

import numpy as np
import pytest

from backends import get_backend
from backends.run_gl import run_glsl_fragment
from dsl import (Effect, FragmentStage, Scene, abs_, clamp, cos, cross, dot, exp2, floor, fract, length, log2, max_, min_, mix,
                 normalize, pow_, reflect, rsqrt, saturate, select, sign, sin, smoothstep, sqrt, step, texture,
                 texture_grad, texture_lod, trace, vec2, vec3, vec4)
import dsl
from dsl import mat3, mat4
from dsl.interp import evaluate, mipmapped_textures
from dsl.ops import DERIVATIVE_OPS, LANGUAGE_OPS, LOOSE_PRECISION_ULPS, OPS
from dsl.types import MAT3, MAT4

N = 256


def _ops(f):
    """op name -> a vec4 that applies it to the stage's inputs (positive operands where its domain asks)."""
    a, b, p = f.varying("a", vec3), f.varying("b", vec3), f.varying("p", vec3)
    s, uv = f.varying("s", float), f.varying("uv", vec2)
    fa, fb = floor(a), floor(b)  # small integers: equal about a quarter of the time
    m3, m4, t = f.uniform("m3", MAT3), f.uniform("m4", MAT4), f.texture("t")
    w = lambda x: vec4(x, 1.0) if x.type.size == 3 else (vec4(x) if x.type.size == 1 else x)  # noqa: E731
    return {
        "add": w(a + b), "sub": w(a - b), "mul": w(a * b), "div": w(a / p), "neg": w(-a),
        "lt": w(select(fa < fb, a, b)), "le": w(select(fa <= fb, a, b)), "gt": w(select(fa > fb, a, b)),
        "ge": w(select(fa >= fb, a, b)), "eq": w(select(trace.equal(fa, fb), a, b)),
        "ne": w(select(trace.not_equal(fa, fb), a, b)),
        "dot": w(dot(a, b)), "cross": w(cross(a, b)), "normalize": w(normalize(a)), "length": w(length(a)),
        "abs": w(abs_(a)), "sign": w(sign(fa)), "min": w(min_(a, b)), "max": w(max_(a, b)),
        "clamp": w(clamp(a, -p, p)), "saturate": w(saturate(a)), "mix": w(mix(a, b, s)),
        "step": w(step(fa, fb)), "smoothstep": w(smoothstep(-p, p, a)), "sqrt": w(sqrt(p)), "rsqrt": w(rsqrt(p)),
        "rcp": w(trace.apply("rcp", p)), "pow": w(pow_(p, a)), "exp2": w(exp2(a)), "log2": w(log2(p)),
        "sin": w(sin(a)), "cos": w(cos(a)), "floor": w(floor(a)), "fract": w(fract(a)),
        "reflect": w(reflect(a, normalize(b))), "select": w(select(a > b, p, a)), "matmul": m4 * w(m3 * a),
        "swizzle": a.zxyx, "construct": vec4(s, a.y, p.zx),
        "sample": texture(t, uv), "sample_lod": texture_lod(t, uv, 1.0),
        # footprints of 2 and 1 texels: lambda 1; between powers of two llvmpipe approximates log2
        # (docs/textures.md), and its linear blend of levels would differ by up to 0.04 in lambda
        "sample_grad": texture_grad(t, uv, vec2(0.25, 0.0), vec2(0.0, 0.125)),
        # forms of the rows above: a component of a bool vector as the condition of a vector select
        "select_of_a_bool_component": w(select((fa < fb).y, a, b)),
        # issue 10 point 5; round at fa + 0.5 meets exact halves, which go to the even neighbour
        "exp": w(dsl.exp(a)), "log": w(dsl.log(p)), "tan": w(dsl.tan(a * 0.5)), "asin": w(dsl.asin(s)),
        "acos": w(dsl.acos(s)), "atan": w(dsl.atan(a)), "atan2": w(dsl.atan2(a, b)), "mod": w(dsl.mod(a, p)),
        "fma": w(dsl.fma(a, b, p)), "trunc": w(dsl.trunc(a)), "round": w(dsl.round_(fa + 0.5)),
        "ceil": w(dsl.ceil(a)), "transpose": dsl.transpose(m4) * w(a),
        "inverse": dsl.inverse(mat4(*(m4[j] + vec4(*(3.0 if i == j else 0.0 for i in range(4))) for j in range(4))))
        * w(a), "determinant": w(dsl.determinant(m3)), "outer": w(dsl.outer(a, b) * p),
        "columns": mat4(w(a), w(b), w(p), vec4(s)) * w(b), "column": m4[2] * w(a),
        "rows": trace.apply("rows", w(a), w(b), w(p), vec4(s)) * w(b), "mat3_of": w(mat3(m4) * a),
    }


def _program(op: str):
    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec3), 1.0))
        for name, kind in (("a", vec3), ("b", vec3), ("p", vec3), ("s", float), ("uv", vec2)):
            v.out(name, v.attribute("attr_" + name, kind))

    def fragment(f, scene):
        f.out("color", _ops(f)[op])

    return Effect(f"op_{op}", vertex, fragment).trace(Scene(name="ops", constants=()))


def _inputs(program) -> dict:
    rng = np.random.default_rng(11)
    given = {"a": rng.uniform(-2.5, 2.5, (N, 3)), "b": rng.uniform(-2.5, 2.5, (N, 3)),
             "p": rng.uniform(0.1, 2.0, (N, 3)), "s": rng.uniform(0, 1, N), "uv": rng.uniform(-1, 2, (N, 2)),
             "m3": rng.uniform(-1, 1, (3, 3)), "m4": rng.uniform(-1, 1, (4, 4)), "t": rng.uniform(0, 1, (8, 8, 4))}
    # fp32 inputs, as the driver gets them, so floors and ties are the same on both sides
    given = {k: np.asarray(v, dtype=np.float32).astype(np.float64) for k, v in given.items()}
    return {n.attr[1]: given[n.attr[1]] for n in program.fragment.inputs}




def test_every_float_op_is_written_alone():
    names = set(_ops(FragmentStage()))
    # derivatives and implicit levels need 2x2 quads, which one point per sample does not have;
    # tests/test_drivers.py runs them in whole frames
    wanted = set(OPS) - {"const", "input", "sample_bias"} - DERIVATIVE_OPS - LANGUAGE_OPS
    assert wanted <= names, sorted(wanted - names)


@pytest.mark.parametrize("op", sorted(_ops(FragmentStage())))
def test_op_row_computes_what_llvmpipe_computes(op):
    program = _program(op)
    emitted = get_backend("glsl").emit(program, spirv_counts=False)
    inputs = _inputs(program)
    want = evaluate(program.fragment, inputs, "fp32")["color"].astype(np.float64)
    code = emitted.stages["fragment"]
    got = run_glsl_fragment(code.text, code.bindings, inputs, N, mipmapped_textures(program.fragment))
    err = np.abs(got - want) / (1.0 + np.abs(want))
    # asin, acos, atan: 4096 ULP allowed (dsl.ops.LOOSE_PRECISION_ULPS); llvmpipe's are off by up to ~1500
    bound = max(2e-5, LOOSE_PRECISION_ULPS.get(op, 0) * 2.0 ** -23)
    assert np.isfinite(got).all() and err.max() <= bound, (op, float(err.max()), got[err.max(axis=1) > 2e-5][:2],
                                                          want[err.max(axis=1) > 2e-5][:2])
