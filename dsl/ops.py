"""The op table: one row per op, with its arity, type rule, NumPy function and spellings.

The interpreter and the constant folder both call a row's `numpy` function, so they cannot
disagree. A C-like backend spells an op with the row's `spell` entry for its dialect (falling
back to "c", shared by GLSL, HLSL and WGSL); a row with no spelling for a dialect is an op that
dialect lacks, and must be lowered before it is written. ARB has its own writer; `arb` names
the single instruction that implements the op, where there is one.

Values in the NumPy functions are tuples of components (structure of arrays): a vec3 over N
samples is three arrays of shape (N,), a uniform vec3 is three 0-d values. Matrices are stored
column-major: component `c * rows + r` is column c, row r.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from .types import (BOOL, FLOAT, MAT3, MAT4, TEXTURE2D, TEXTURE_COORDS, TEXTURE_DIMS, TEXTURE_OFFSET_SIZE, VEC2, VEC3,
                    VEC4, Type, bool_type, float_type, like, texture_kind)


class OpTypeError(TypeError):
    """An op was applied to operands of the wrong types; the message says what is accepted."""


@dataclass(frozen=True)
class Op:
    name: str
    arity: int | None  # None: any number of operands (constructors)
    infer: Callable[[tuple[Type, ...], Any], Type]
    numpy: Callable[..., tuple] | None  # (ctx, attr, *operand components) -> components
    spell: Mapping[str, str] = field(default_factory=dict)  # dialect -> "{0} + {1}" style template
    arb: str | None = None
    infix: str | None = None  # the C-like binary operator, when the op is one
    precedence: int = 0  # C-like binding strength of `infix` (higher binds tighter)
    foldable: bool = True  # the constant folder may evaluate it
    commutative: bool = False
    doc: str = ""


OPS: dict[str, Op] = {}


def _row(op: Op) -> Op:
    OPS[op.name] = op
    return op


# ----- type rules ---------------------------------------------------------------------------

def _names(types) -> str:
    return ", ".join(t.name for t in types)


def _broadcast(types: tuple[Type, ...], want: str = "float") -> Type:
    """GLSL-like broadcasting: every operand a float (or bool) scalar or a vector of one size."""
    sizes = {t.size for t in types if not t.is_scalar}
    bad = [t for t in types if t.scalar != want or t.is_matrix or t.is_texture]
    if bad or len(sizes) > 1:
        kind = "float" if want == "float" else "bool"
        raise OpTypeError(
            f"operands ({_names(types)}) do not match: accepted are {kind} scalars and {kind} "
            f"vectors of one size (a scalar is broadcast to the vector's size)"
        )
    size = sizes.pop() if sizes else 1
    return float_type(size) if want == "float" else bool_type(size)


def _same_vectors(types: tuple[Type, ...]) -> Type:
    t0 = types[0]
    if not all(t == t0 for t in types) or not t0.is_float or t0.is_matrix or t0.is_texture:
        raise OpTypeError(f"operands ({_names(types)}) must be float vectors of the same size")
    return t0


def _float_rule(types, attr):
    return _broadcast(types, "float")


def _compare_rule(types, attr):
    t = _broadcast(types, "float")
    return bool_type(t.size)


def _dot_rule(types, attr):
    t = _same_vectors(types)
    if t.is_scalar:
        raise OpTypeError(f"dot takes two vectors of one size, got ({_names(types)})")
    return FLOAT


def _cross_rule(types, attr):
    if types != (VEC3, VEC3):
        raise OpTypeError(f"cross takes (vec3, vec3), got ({_names(types)})")
    return VEC3


def _vector_rule(types, attr):
    t = types[0]
    if not t.is_float or t.is_matrix or t.is_texture or t.is_scalar:
        raise OpTypeError(f"expected a float vector (vec2, vec3 or vec4), got {t.name}")
    return t


def _length_rule(types, attr):
    _vector_rule(types, attr)
    return FLOAT


def _reflect_rule(types, attr):
    return _same_vectors(types)


def _select_rule(types, attr):
    cond, a, b = types
    value = _broadcast((a, b), "float") if a.is_float else _broadcast((a, b), "bool")
    if not cond.is_bool or (not cond.is_scalar and cond.size != value.size):
        raise OpTypeError(
            f"select(cond, a, b) takes a bool or a bool vector the size of a and b, got ({_names(types)})"
        )
    return like(value, max(value.size, cond.size))


def _matmul_rule(types, attr):
    m, v = types
    if (m, v) in ((MAT4, VEC4), (MAT3, VEC3)):
        return v
    raise OpTypeError(f"matrix times vector takes (mat4, vec4) or (mat3, vec3), got ({_names(types)})")


def _sample_rule(types, attr):
    """(texture, coordinate, then a bias or a level (one float) or gradients (two vectors)); attr is
    a texel offset, a tuple of Python ints, or None. A shadow texture gives a float, others a vec4."""
    tex = types[0]
    if not tex.is_texture:
        raise OpTypeError(f"texture sampling takes a texture first, got ({_names(types)})")
    kind = texture_kind(tex)
    coord = float_type(TEXTURE_COORDS[kind])
    extra = types[2:]
    if len(extra) == 2:  # gradients: as many components as the texels have dimensions (a cube's: 3)
        grad = float_type(3 if kind == "cube" else TEXTURE_DIMS[kind])
        want = (tex, coord, grad, grad)
    else:
        want = (tex, coord) + (FLOAT,) * len(extra)
    if types != want:
        raise OpTypeError(f"texture sampling takes ({_names(want)}), got ({_names(types)})")
    if attr is not None:
        size = TEXTURE_OFFSET_SIZE[kind]
        if not size:
            raise OpTypeError(f"a {tex.name} takes no texel offset")
        if not isinstance(attr, tuple) or len(attr) != size or not all(
                isinstance(c, int) and not isinstance(c, bool) and -8 <= c <= 7 for c in attr):
            raise OpTypeError(f"the texel offset of a {tex.name} is a tuple of {size} Python ints in [-8, 7] "
                              f"(GL's minimum range), got {attr!r}")
    return FLOAT if kind == "2d_shadow" else VEC4


def _swizzle_rule(types, attr):
    (t,) = types
    if t.is_matrix or t.is_texture or any(i >= t.size for i in attr):
        raise OpTypeError(f"swizzle {attr} does not fit {t.name}")
    return like(t, len(attr))


def _construct_rule(types, attr):
    size = sum(t.size for t in types)
    if any(not t.is_float or t.is_matrix or t.is_texture for t in types) or not 1 <= size <= 4:
        raise OpTypeError(
            f"a vector is built from float scalars and vectors with 2 to 4 components in all, "
            f"got ({_names(types)})"
        )
    return float_type(size)


def _leaf_rule(types, attr):
    raise OpTypeError("leaf nodes are made directly, not by applying an op")


# ----- NumPy functions ----------------------------------------------------------------------

def elementwise(fn: Callable) -> Callable:
    """Apply a scalar NumPy function per component, broadcasting scalar operands."""

    def run(ctx, attr, *args):
        size = max(len(a) for a in args)
        return tuple(fn(*(a[i] if len(a) > 1 else a[0] for a in args)) for i in range(size))

    run.per_component = fn  # the interpreter may call it with out= on a buffer nothing reads any more
    return run


def _dot(a, b):
    total = a[0] * b[0]
    for x, y in zip(a[1:], b[1:]):
        total = total + x * y
    return total


def _rsqrt(x):
    return np.reciprocal(np.sqrt(x))


def _normalize(ctx, attr, x):
    r = _rsqrt(_dot(x, x))
    return tuple(c * r for c in x)


def _cross(ctx, attr, a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _reflect(ctx, attr, i, n):
    d = _dot(n, i)
    return tuple(ic - 2 * d * nc for ic, nc in zip(i, n))


def _matmul(ctx, attr, m, v):
    rows = len(v)
    out = []
    for r in range(rows):
        total = m[r] * v[0]
        for c in range(1, rows):
            total = total + m[c * rows + r] * v[c]
        out.append(total)
    return tuple(out)


def _mix(a, b, t):
    return a * (1 - t) + b * t


def _smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0, 1)
    return t * t * (3 - 2 * t)


def _step(edge, x):
    return np.where(x < edge, 0, 1).astype(np.result_type(edge, x))


def _sampler(mode: str) -> Callable:
    def run(ctx, attr, tex, coord, *level):
        return ctx.sample(tex, coord, mode, level[0][0] if len(level) == 1 else level or None, attr)
    return run


def _derivative(axis: str) -> Callable:
    def run(ctx, attr, x):
        return tuple(ctx.derivative(c, axis) for c in x)
    return run


def _abs(x):
    return np.abs(x)


# ----- the table ----------------------------------------------------------------------------

C = "c"  # the spelling shared by GLSL, HLSL and WGSL unless a dialect overrides it

_row(Op("add", 2, _float_rule, elementwise(np.add), infix="+", precedence=4, arb="ADD", commutative=True))
_row(Op("sub", 2, _float_rule, elementwise(np.subtract), infix="-", precedence=4, arb="SUB"))
_row(Op("mul", 2, _float_rule, elementwise(np.multiply), infix="*", precedence=5, arb="MUL", commutative=True))
_row(Op("div", 2, _float_rule, elementwise(np.divide), infix="/", precedence=5))
_row(Op("neg", 1, _float_rule, elementwise(np.negative), spell={C: "-{0}"}, precedence=6))
_row(Op("lt", 2, _compare_rule, elementwise(np.less), infix="<", precedence=3,
        spell={"glsl_vector": "lessThan({0}, {1})"}))
_row(Op("le", 2, _compare_rule, elementwise(np.less_equal), infix="<=", precedence=3,
        spell={"glsl_vector": "lessThanEqual({0}, {1})"}))
_row(Op("gt", 2, _compare_rule, elementwise(np.greater), infix=">", precedence=3,
        spell={"glsl_vector": "greaterThan({0}, {1})"}))
_row(Op("ge", 2, _compare_rule, elementwise(np.greater_equal), infix=">=", precedence=3,
        spell={"glsl_vector": "greaterThanEqual({0}, {1})"}))
_row(Op("eq", 2, _compare_rule, elementwise(np.equal), infix="==", precedence=2,
        spell={"glsl_vector": "equal({0}, {1})"}))
_row(Op("ne", 2, _compare_rule, elementwise(np.not_equal), infix="!=", precedence=2,
        spell={"glsl_vector": "notEqual({0}, {1})"}))
_row(Op("dot", 2, _dot_rule, lambda ctx, attr, a, b: (_dot(a, b),), spell={C: "dot({0}, {1})"},
        commutative=True, doc="DP2 has no ARB instruction; DP3 and DP4 do"))
_row(Op("cross", 2, _cross_rule, _cross, spell={C: "cross({0}, {1})"}, arb="XPD"))
_row(Op("normalize", 1, _vector_rule, _normalize, spell={C: "normalize({0})"}))
_row(Op("length", 1, _length_rule, lambda ctx, attr, x: (np.sqrt(_dot(x, x)),), spell={C: "length({0})"}))
_row(Op("abs", 1, _float_rule, elementwise(_abs), spell={C: "abs({0})"}, arb="ABS"))
_row(Op("sign", 1, _float_rule, elementwise(np.sign), spell={C: "sign({0})"}))
_row(Op("min", 2, _float_rule, elementwise(np.minimum), spell={C: "min({0}, {1})"}, arb="MIN", commutative=True))
_row(Op("max", 2, _float_rule, elementwise(np.maximum), spell={C: "max({0}, {1})"}, arb="MAX", commutative=True))
_row(Op("clamp", 3, _float_rule, elementwise(lambda x, lo, hi: np.minimum(np.maximum(x, lo), hi)),
        spell={C: "clamp({0}, {1}, {2})"}))
_row(Op("saturate", 1, _float_rule, elementwise(lambda x: np.minimum(np.maximum(x, 0), 1)),
        spell={C: "saturate({0})", "glsl": "clamp({0}, 0.0, 1.0)"}, doc="ARB: the _SAT suffix of the producer"))
_row(Op("mix", 3, _float_rule, elementwise(_mix), spell={C: "mix({0}, {1}, {2})", "hlsl": "lerp({0}, {1}, {2})"},
        doc="ARB: LRP with the operands turned round"))
_row(Op("step", 2, _float_rule, elementwise(_step), spell={C: "step({0}, {1})"}, doc="ARB: SGE"))
_row(Op("smoothstep", 3, _float_rule, elementwise(_smoothstep), spell={C: "smoothstep({0}, {1}, {2})"}))
_row(Op("sqrt", 1, _float_rule, elementwise(np.sqrt), spell={C: "sqrt({0})"}))
_row(Op("rsqrt", 1, _float_rule, elementwise(_rsqrt),
        spell={C: "rsqrt({0})", "glsl": "inversesqrt({0})", "wgsl": "inverseSqrt({0})"}, arb="RSQ"))
_row(Op("rcp", 1, _float_rule, elementwise(np.reciprocal), spell={C: "(1.0 / {0})", "hlsl": "rcp({0})"}, arb="RCP"))
_row(Op("pow", 2, _float_rule, elementwise(np.power), spell={C: "pow({0}, {1})"}, arb="POW"))
_row(Op("exp2", 1, _float_rule, elementwise(np.exp2), spell={C: "exp2({0})"}, arb="EX2"))
_row(Op("log2", 1, _float_rule, elementwise(np.log2), spell={C: "log2({0})"}, arb="LG2"))
_row(Op("sin", 1, _float_rule, elementwise(np.sin), spell={C: "sin({0})"}, arb="SIN"))
_row(Op("cos", 1, _float_rule, elementwise(np.cos), spell={C: "cos({0})"}, arb="COS"))
_row(Op("floor", 1, _float_rule, elementwise(np.floor), spell={C: "floor({0})"}, arb="FLR"))
_row(Op("fract", 1, _float_rule, elementwise(lambda x: x - np.floor(x)),
        spell={C: "fract({0})", "hlsl": "frac({0})"}, arb="FRC"))
_row(Op("reflect", 2, _reflect_rule, _reflect, spell={C: "reflect({0}, {1})"}))
_row(Op("select", 3, _select_rule, elementwise(np.where),
        spell={"glsl": "mix({2}, {1}, {0})", "hlsl": "({0} ? {1} : {2})", "wgsl": "select({2}, {1}, {0})"},
        doc="select(cond, if_true, if_false), per component; ARB: CMP on a float condition"))
_row(Op("matmul", 2, _matmul_rule, _matmul, spell={C: "({0} * {1})", "hlsl": "mul({0}, {1})"}))
_row(Op("dfdx", 1, _float_rule, _derivative("x"), spell={C: "dFdx({0})", "hlsl": "ddx({0})", "wgsl": "dpdx({0})"},
        foldable=False, doc="fine derivative across a 2x2 quad"))
_row(Op("dfdy", 1, _float_rule, _derivative("y"), spell={C: "dFdy({0})", "hlsl": "ddy({0})", "wgsl": "dpdy({0})"},
        foldable=False))
_row(Op("sample", 2, _sample_rule, _sampler("plain"), foldable=False, arb="TEX"))
_row(Op("sample_bias", 3, _sample_rule, _sampler("bias"), foldable=False, arb="TXB"))
_row(Op("sample_lod", 3, _sample_rule, _sampler("lod"), foldable=False))
_row(Op("sample_grad", 4, _sample_rule, _sampler("grad"), foldable=False, doc="explicit gradients: ARB has none"))
_row(Op("swizzle", 1, _swizzle_rule, lambda ctx, attr, x: tuple(x[i] for i in attr)))
_row(Op("construct", None, _construct_rule, lambda ctx, attr, *parts: tuple(c for p in parts for c in p)))
_row(Op("const", 0, _leaf_rule, None, foldable=False))
_row(Op("input", 0, _leaf_rule, None, foldable=False))

LEAVES = frozenset({"const", "input"})
TEXTURE_OPS = frozenset({"sample", "sample_bias", "sample_lod", "sample_grad"})
DERIVATIVE_OPS = frozenset({"dfdx", "dfdy"})


def infer(op: str, types: tuple[Type, ...], attr: Any = None) -> Type:
    """The result type of `op` on operands of `types`, or OpTypeError saying what is accepted."""
    row = OPS[op]
    if row.arity is not None and len(types) != row.arity:
        raise OpTypeError(f"{op} takes {row.arity} operand(s), got {len(types)}")
    return row.infer(tuple(types), attr)


__all__ = ["OPS", "Op", "OpTypeError", "infer", "elementwise", "LEAVES", "TEXTURE_OPS", "DERIVATIVE_OPS",
           "FLOAT", "VEC2", "VEC3", "VEC4", "BOOL", "MAT3", "MAT4", "TEXTURE2D"]
