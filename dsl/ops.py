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

from .types import (BOOL, FLOAT, INT, IVEC2, IVEC3, MAT3, MAT4, TEXTURE2D, TEXTURE_COORDS, TEXTURE_DIMS,
                    TEXTURE_OFFSET_SIZE, VEC2, VEC3, VEC4, Type, bool_type, float_type, like, numeric_type,
                    texture_kind, tuple_type)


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
    precedence: float = 0  # C-like binding strength of `infix` (higher binds tighter): C's order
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
    """GLSL-like broadcasting: every operand a scalar or a vector of one size, all of one
    component kind. want is "float", "bool", "int" (int or uint), "arith" (float, int or uint)
    or "any" (any kind, bool included); the kinds are never mixed (conversions are explicit)."""
    sizes = {t.size for t in types if not t.is_scalar}
    kinds = {t.scalar for t in types}
    accepted = {"float": {"float"}, "bool": {"bool"}, "int": {"int", "uint"}, "arith": {"float", "int", "uint"},
                "any": {"float", "int", "uint", "bool"}}[want]
    bad = [t for t in types if t.scalar not in accepted or t.is_matrix]
    if bad or len(sizes) > 1 or len(kinds) > 1:
        kind = {"float": "float", "bool": "bool", "int": "int or uint", "arith": "float, int or uint",
                "any": "float, int, uint or bool"}[want]
        mixed = " of one component kind (convert with to_float, to_int, to_uint)" if len(kinds) > 1 and not bad \
            and len(sizes) <= 1 else ""
        raise OpTypeError(
            f"operands ({_names(types)}) do not match: accepted are {kind} scalars and vectors of one size"
            f"{mixed} (a scalar is broadcast to the vector's size)"
        )
    size = sizes.pop() if sizes else 1
    return numeric_type(kinds.pop(), size)


def _same_vectors(types: tuple[Type, ...]) -> Type:
    t0 = types[0]
    if not all(t == t0 for t in types) or not t0.is_float or t0.is_matrix or t0.is_texture:
        raise OpTypeError(f"operands ({_names(types)}) must be float vectors of the same size")
    return t0


def _float_rule(types, attr):
    return _broadcast(types, "float")


def _arith_rule(types, attr):
    return _broadcast(types, "arith")


def _compare_rule(types, attr):
    t = _broadcast(types, "arith")
    return bool_type(t.size)


def _equality_rule(types, attr):
    t = _broadcast(types, "any")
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
    value = _broadcast((a, b), "any")
    if not cond.is_bool or (not cond.is_scalar and cond.size != value.size):
        raise OpTypeError(
            f"select(cond, a, b) takes a bool or a bool vector the size of a and b, got ({_names(types)})"
        )
    return like(value, max(value.size, cond.size))


def _matmul_rule(types, attr):
    m, v = types
    if (m, v) in ((MAT4, VEC4), (MAT3, VEC3), (MAT4, MAT4), (MAT3, MAT3)):
        return v
    raise OpTypeError(f"matrix times vector takes (mat4, vec4) or (mat3, vec3), matrix times matrix (mat4, mat4) "
                      f"or (mat3, mat3), got ({_names(types)})")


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


def _size_rule(types, attr):
    """texture_size(texture, level): ivec2 (ivec3 for a 3D texture's depth or an array's layers)."""
    tex, level = types
    if not tex.is_texture or level != INT:
        raise OpTypeError(f"texture_size takes (a texture, int), got ({_names(types)})")
    return IVEC3 if texture_kind(tex) in ("3d", "2d_array") else IVEC2


def _fetch_rule(types, attr):
    """texel_fetch(texture, integer texel coordinate, level): no filter, no wrap, no comparison."""
    tex, coord, level = types
    kind = texture_kind(tex) if tex.is_texture else None
    if kind in ("cube", "2d_shadow"):
        raise OpTypeError(f"texel_fetch reads 2D, 3D and 2D array textures (GLSL has no texelFetch of a {tex.name})")
    want = (tex, IVEC3 if kind in ("3d", "2d_array") else IVEC2, INT)
    if kind is None or types != want:
        raise OpTypeError(f"texel_fetch takes ({_names(want) if kind else 'a texture, ivec2, int'}), got "
                          f"({_names(types)})")
    return VEC4


def _swizzle_rule(types, attr):
    (t,) = types
    if t.is_matrix or t.is_texture or any(i >= t.size for i in attr):
        raise OpTypeError(f"swizzle {attr} does not fit {t.name}")
    return like(t, len(attr))


def _construct_rule(types, attr):
    size = sum(t.size for t in types)
    kinds = {t.scalar for t in types}
    if any(not t.is_numeric or t.is_matrix for t in types) or len(kinds) != 1 or not 1 <= size <= 4:
        raise OpTypeError(
            f"a vector is built from scalars and vectors of one component kind with 2 to 4 components in all, "
            f"got ({_names(types)})"
        )
    return numeric_type(kinds.pop(), size)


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
    if len(v) == len(m):  # matrix times matrix: column by column
        rows = {9: 3, 16: 4}[len(m)]
        return tuple(c for j in range(rows) for c in _matmul(ctx, attr, m, v[j * rows:(j + 1) * rows]))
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


def _is_integer(*xs) -> bool:
    return np.result_type(*xs).kind in "iu"


def _truncating_divide(a, b):
    """C's integer division (toward zero), with x / 0 = 0: GLSL and HLSL leave it undefined."""
    a, b = np.asarray(a), np.asarray(b)
    safe = np.where(b == 0, 1, b).astype(b.dtype)
    q = a // safe
    r = a - q * safe
    q = q + ((r != 0) & ((a < 0) != (safe < 0))).astype(q.dtype)  # floor -> toward zero
    return np.where(b == 0, 0, q).astype(np.result_type(a, b))


def _divide(a, b):
    return _truncating_divide(a, b) if _is_integer(a, b) else np.divide(a, b)


_divide.ufunc = np.divide  # floats divide as the ufunc does (the interpreter may write in place)


def _remainder(a, b):
    """C's %: a - b * (a / b), the sign of the dividend; x % 0 = 0."""
    a, b = np.asarray(a), np.asarray(b)
    return np.where(b == 0, 0, a - b * _truncating_divide(a, b)).astype(np.result_type(a, b))


def _shift(left: bool):
    def shift(a, b):
        # the count is taken modulo 32 as HLSL and WGSL do (GLSL leaves counts >= 32 undefined)
        a = np.asarray(a)
        count = (np.asarray(b).astype(np.int64) & 31).astype(a.dtype)
        return np.left_shift(a, count) if left else np.right_shift(a, count)
    return shift


def _converter(kind: str):
    def convert(ctx, attr, x):
        dtype = {"int": np.int32, "uint": np.uint32, "bool": np.bool_}.get(kind)
        if dtype is None:
            dtype = ctx.dtype if ctx is not None else np.float64
        out = []
        for c in x:
            c = np.asarray(c)
            if kind == "bool":
                out.append(c != 0)
            elif kind in ("int", "uint") and c.dtype.kind == "f":
                # toward zero, as C; a value out of range (or NaN) is undefined in every target
                with np.errstate(invalid="ignore"):
                    t = np.trunc(np.nan_to_num(c.astype(np.float64), nan=0.0))
                    t = np.clip(t, -2.0 ** 31 if kind == "int" else 0.0, 2.0 ** 31 - 1 if kind == "int" else 2.0 ** 32 - 1)
                out.append(t.astype(dtype))
            elif kind in ("int", "uint") and c.dtype.kind in "iu":
                out.append(c.astype(np.int64).astype(dtype))  # two's complement reinterpretation
            else:
                out.append(c.astype(dtype))
        return tuple(v if v.ndim else v[()] for v in out)
    return convert


# ----- the table ----------------------------------------------------------------------------

C = "c"  # the spelling shared by GLSL, HLSL and WGSL unless a dialect overrides it

_row(Op("add", 2, _arith_rule, elementwise(np.add), infix="+", precedence=4, arb="ADD", commutative=True))
_row(Op("sub", 2, _arith_rule, elementwise(np.subtract), infix="-", precedence=4, arb="SUB"))
_row(Op("mul", 2, _arith_rule, elementwise(np.multiply), infix="*", precedence=5, arb="MUL", commutative=True))
_row(Op("div", 2, _arith_rule, elementwise(_divide), infix="/", precedence=5))
_row(Op("neg", 1, _arith_rule, elementwise(np.negative), spell={C: "-{0}", "wgsl_uint": "(0u - {0})"}, precedence=6,
        doc="WGSL has no unary minus on u32: 0u - x wraps the same way"))
_row(Op("lt", 2, _compare_rule, elementwise(np.less), infix="<", precedence=3,
        spell={"glsl_vector": "lessThan({0}, {1})"}))
_row(Op("le", 2, _compare_rule, elementwise(np.less_equal), infix="<=", precedence=3,
        spell={"glsl_vector": "lessThanEqual({0}, {1})"}))
_row(Op("gt", 2, _compare_rule, elementwise(np.greater), infix=">", precedence=3,
        spell={"glsl_vector": "greaterThan({0}, {1})"}))
_row(Op("ge", 2, _compare_rule, elementwise(np.greater_equal), infix=">=", precedence=3,
        spell={"glsl_vector": "greaterThanEqual({0}, {1})"}))
_row(Op("eq", 2, _equality_rule, elementwise(np.equal), infix="==", precedence=2,
        spell={"glsl_vector": "equal({0}, {1})"}))
_row(Op("ne", 2, _equality_rule, elementwise(np.not_equal), infix="!=", precedence=2,
        spell={"glsl_vector": "notEqual({0}, {1})"}))
_row(Op("dot", 2, _dot_rule, lambda ctx, attr, a, b: (_dot(a, b),), spell={C: "dot({0}, {1})"},
        commutative=True, doc="DP2 has no ARB instruction; DP3 and DP4 do"))
_row(Op("cross", 2, _cross_rule, _cross, spell={C: "cross({0}, {1})"}, arb="XPD"))
_row(Op("normalize", 1, _vector_rule, _normalize, spell={C: "normalize({0})"}))
_row(Op("length", 1, _length_rule, lambda ctx, attr, x: (np.sqrt(_dot(x, x)),), spell={C: "length({0})"}))
_row(Op("abs", 1, _arith_rule, elementwise(_abs), spell={C: "abs({0})"}, arb="ABS"))
_row(Op("sign", 1, _arith_rule, elementwise(np.sign), spell={C: "sign({0})"}))
_row(Op("min", 2, _arith_rule, elementwise(np.minimum), spell={C: "min({0}, {1})"}, arb="MIN", commutative=True))
_row(Op("max", 2, _arith_rule, elementwise(np.maximum), spell={C: "max({0}, {1})"}, arb="MAX", commutative=True))
_row(Op("clamp", 3, _arith_rule, elementwise(lambda x, lo, hi: np.minimum(np.maximum(x, lo), hi)),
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
        spell={"glsl": "mix({2}, {1}, {0})", "hlsl": "({0} ? {1} : {2})", "wgsl": "select({2}, {1}, {0})",
               # GLSL's mix() takes int, uint and bool operands only with GL_EXT_shader_integer_mix; ?:
               # takes a scalar condition (a vector one is made component-wise before writing)
               **{f"glsl_{k}": "({0} ? {1} : {2})" for k in ("int", "uint", "bool")}},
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
_row(Op("texture_size", 2, _size_rule, lambda ctx, attr, tex, level: ctx.texture_size(tex, level[0]), foldable=False,
        doc="a level's size in texels (its layers for an array): what the drivers report"))
_row(Op("texel_fetch", 3, _fetch_rule, lambda ctx, attr, tex, coord, level: ctx.texel_fetch(tex, coord, level[0]),
        foldable=False, doc="one texel; (0, 0, 0, 0) outside the level"))
_row(Op("swizzle", 1, _swizzle_rule, lambda ctx, attr, x: tuple(x[i] for i in attr)))
_row(Op("construct", None, _construct_rule, lambda ctx, attr, *parts: tuple(c for p in parts for c in p)))
_row(Op("const", 0, _leaf_rule, None, foldable=False))
_row(Op("input", 0, _leaf_rule, None, foldable=False))

# ===== builtins of issue 10 point 5: float functions and matrix algebra ==========================
# Rows below add exp ... ceil and the matrix ops. Matrices are column-major tuples (see the module
# docstring); `columns` builds one from its columns, `rows` from its rows (the form a cofactor
# expansion gives, and HLSL's constructor), `column` (attr: the index) reads one column.


def _square_rule(types, attr):
    (m,) = types
    if m not in (MAT3, MAT4):
        raise OpTypeError(f"expected a mat3 or a mat4, got {m.name}")
    return m


def _determinant_rule(types, attr):
    _square_rule(types, attr)
    return FLOAT


def _column_rule(types, attr):
    (m,) = types
    _square_rule(types, attr)
    n = m.shape[0]
    if not isinstance(attr, int) or not 0 <= attr < n:
        raise OpTypeError(f"column {attr!r} is not a column of a {m.name} (0 to {n - 1})")
    return float_type(n)


def _matrix_of_vectors_rule(types, attr):
    n = len(types)
    if n not in (3, 4) or any(t != float_type(n) for t in types):
        raise OpTypeError(f"a matrix is built from three vec3 (mat3) or four vec4 (mat4), got ({_names(types)})")
    return MAT3 if n == 3 else MAT4


def _outer_rule(types, attr):
    if types not in ((VEC3, VEC3), (VEC4, VEC4)):
        raise OpTypeError(f"outer(column, row) takes (vec3, vec3) or (vec4, vec4), got ({_names(types)})")
    return MAT3 if types[0] == VEC3 else MAT4


def _mat3_of_rule(types, attr):
    if types != (MAT4,):
        raise OpTypeError(f"mat3(m) takes the upper-left 3x3 of a mat4, got ({_names(types)})")
    return MAT3


def matrix_order(m: tuple) -> int:
    """Rows (= columns) of a square matrix given as its components."""
    return {9: 3, 16: 4}[len(m)]


def _transpose(ctx, attr, m):
    n = matrix_order(m)
    return tuple(m[r * n + c] for c in range(n) for r in range(n))


def _column(ctx, attr, m):
    n = matrix_order(m)
    return tuple(m[attr * n:(attr + 1) * n])


def _from_rows(ctx, attr, *rows):
    n = len(rows)
    return tuple(rows[r][c] for c in range(n) for r in range(n))


def _atan2(y, x):
    # GLSL leaves atan(y, x) undefined where both are 0 (ARB's polynomial gives NaN there, llvmpipe
    # an angle): NaN, as the interpreter gives every undefined result, so `check` asks nothing there
    with np.errstate(invalid="ignore"):
        angle = np.arctan2(y, x)
    return np.where((y == 0) & (x == 0), np.nan, angle).astype(angle.dtype)


def _mod(x, y):
    # GLSL's definition, floor semantics: the result takes y's sign (C's fmod truncates)
    return x - y * np.floor(x / y)


class TupleAlgebra:
    """Vector algebra on component tuples: what `inverse_rows` and `determinant_of` compute with
    in the interpreter (dsl.passes.expand gives the same formulas over IR nodes)."""

    @staticmethod
    def cross(a, b):
        return _cross(None, None, a, b)

    @staticmethod
    def dot(a, b):
        return _dot(a, b)

    @staticmethod
    def scale(v, s):
        return tuple(c * s for c in v)

    @staticmethod
    def add(a, b):
        return tuple(x + y for x, y in zip(a, b))

    @staticmethod
    def sub(a, b):
        return tuple(x - y for x, y in zip(a, b))

    @staticmethod
    def sum(a, b):  # of two scalars
        return a + b

    @staticmethod
    def neg(s):
        return -s

    @staticmethod
    def part(v, i):
        return v[i] if isinstance(i, int) else tuple(v[k] for k in i)

    @staticmethod
    def extend(v3, w):
        return (*v3, w)

    @staticmethod
    def rcp(s):
        return 1.0 / s


def _mat4_terms(cols, alg):
    """The 2x2 sub-determinants of a mat4 with columns a, b, c, d gathered as four 3-vectors:
    s = a x b, t = c x d (upper rows), u = a b.w - b a.w, v = c d.w - d c.w (against the last row)."""
    a, b, c, d = (alg.part(col, (0, 1, 2)) for col in cols)
    x, y, z, w = (alg.part(col, 3) for col in cols)
    s, t = alg.cross(a, b), alg.cross(c, d)
    u = alg.sub(alg.scale(a, y), alg.scale(b, x))
    v = alg.sub(alg.scale(c, w), alg.scale(d, z))
    return (a, b, c, d), (x, y, z, w), (s, t, u, v)


def determinant_of(cols, alg):
    """det of the matrix whose columns are `cols` (3 or 4 of them), by cofactors."""
    if len(cols) == 3:
        return alg.dot(alg.cross(cols[0], cols[1]), cols[2])
    _abcd, _xyzw, (s, t, u, v) = _mat4_terms(cols, alg)
    return alg.sum(alg.dot(s, v), alg.dot(t, u))


def inverse_rows(cols, alg):
    """The rows of the inverse of the matrix with columns `cols`: its adjugate over its determinant.
    Row i of the inverse is orthogonal to every column but column i, so for a mat3 it is the cross
    product of the other two columns (scaled by 1/det); a mat4 builds the same from the 2x2 terms."""
    if len(cols) == 3:
        a, b, c = cols
        rows = (alg.cross(b, c), alg.cross(c, a), alg.cross(a, b))
        inv = alg.rcp(alg.dot(rows[2], c))
        return tuple(alg.scale(r, inv) for r in rows)
    (a, b, c, d), (x, y, z, w), (s, t, u, v) = _mat4_terms(cols, alg)
    inv = alg.rcp(determinant_of(cols, alg))
    s, t, u, v = (alg.scale(e, inv) for e in (s, t, u, v))
    return (alg.extend(alg.add(alg.cross(b, v), alg.scale(t, y)), alg.neg(alg.dot(b, t))),
            alg.extend(alg.sub(alg.cross(v, a), alg.scale(t, x)), alg.dot(a, t)),
            alg.extend(alg.add(alg.cross(d, u), alg.scale(s, w)), alg.neg(alg.dot(d, s))),
            alg.extend(alg.sub(alg.cross(u, c), alg.scale(s, z)), alg.dot(c, s)))


def _columns_of(m):
    n = matrix_order(m)
    return [tuple(m[c * n:(c + 1) * n]) for c in range(n)]


def _inverse(ctx, attr, m):
    return _from_rows(ctx, attr, *inverse_rows(_columns_of(m), TupleAlgebra))


def _determinant(ctx, attr, m):
    return (determinant_of(_columns_of(m), TupleAlgebra),)


_row(Op("exp", 1, _float_rule, elementwise(np.exp), spell={C: "exp({0})"}, doc="ARB: EX2 of x * log2(e)"))
_row(Op("log", 1, _float_rule, elementwise(np.log), spell={C: "log({0})"}, doc="ARB: LG2 times ln(2)"))
_row(Op("tan", 1, _float_rule, elementwise(np.tan), spell={C: "tan({0})"}, doc="ARB: SIN times RCP of COS"))
_row(Op("asin", 1, _float_rule, elementwise(np.arcsin), spell={C: "asin({0})"}, doc="ARB: refused"))
_row(Op("acos", 1, _float_rule, elementwise(np.arccos), spell={C: "acos({0})"}, doc="ARB: refused"))
_row(Op("atan", 1, _float_rule, elementwise(np.arctan), spell={C: "atan({0})"}, doc="ARB: refused"))
_row(Op("atan2", 2, _float_rule, elementwise(_atan2), spell={C: "atan2({0}, {1})", "glsl": "atan({0}, {1})"},
        doc="atan2(y, x), the angle of (x, y) in [-pi, pi], undefined (NaN) at (0, 0); ARB: a polynomial"))
_row(Op("mod", 2, _float_rule, elementwise(_mod), spell={"glsl": "mod({0}, {1})"},
        doc="x - y * floor(x / y) (GLSL's); HLSL's fmod and WGSL's % truncate, so they get the expansion"))
_row(Op("fma", 3, _float_rule, elementwise(lambda a, b, c: a * b + c),
        spell={"glsl": "({0} * {1} + {2})", "hlsl": "mad({0}, {1}, {2})", "wgsl": "fma({0}, {1}, {2})"},
        doc="a * b + c, fused or not (GLSL 330 and ES 300 have no fma(); HLSL's fma is for doubles); ARB: MAD"))
_row(Op("trunc", 1, _float_rule, elementwise(np.trunc), spell={C: "trunc({0})"},
        doc="ARB: CMP of floor(x), -floor(-x)"))
_row(Op("round", 1, _float_rule, elementwise(np.rint),
        spell={C: "round({0})", "glsl": "roundEven({0})"},
        doc="to the nearest integer, halves to even (GLSL's roundEven; HLSL's and WGSL's round); ARB: expanded"))
_row(Op("ceil", 1, _float_rule, elementwise(np.ceil), spell={C: "ceil({0})"}, doc="ARB: -floor(-x)"))
_row(Op("transpose", 1, _square_rule, _transpose, spell={C: "transpose({0})"},
        doc="ARB: transpose(M) * v of a uniform M by rows (MUL, MAD)"))
_row(Op("inverse", 1, _square_rule, _inverse, spell={"glsl": "inverse({0})"},
        doc="HLSL and WGSL have none: expanded into cofactors (dsl.passes.expand)"))
_row(Op("determinant", 1, _determinant_rule, _determinant, spell={C: "determinant({0})"}))
_row(Op("outer", 2, _outer_rule, lambda ctx, attr, c, r: tuple(ci * rj for rj in r for ci in c),
        spell={"glsl": "outerProduct({0}, {1})"}, doc="outer(c, r) = c * transpose(r): column j is c * r[j]"))
_row(Op("columns", None, _matrix_of_vectors_rule, lambda ctx, attr, *cols: tuple(x for c in cols for x in c),
        spell={"glsl": "{type}({args})", "hlsl": "transpose({type}({args}))", "wgsl": "{type}({args})"},
        doc="mat4(c0, c1, c2, c3): HLSL's constructor takes rows, hence the transpose"))
_row(Op("rows", None, _matrix_of_vectors_rule, _from_rows,
        spell={"glsl": "transpose({type}({args}))", "hlsl": "{type}({args})", "wgsl": "transpose({type}({args}))"},
        doc="a matrix from its rows: what a cofactor expansion gives"))
_row(Op("column", 1, _column_rule, _column, spell={"glsl": "{0}[{attr}]", "wgsl": "{0}[{attr}]",
                                                   "hlsl": "transpose({0})[{attr}]"},
        doc="column attr of a matrix (HLSL indexes rows)"))
_row(Op("mat3_of", 1, _mat3_of_rule, lambda ctx, attr, m: tuple(m[c * 4 + r] for c in range(3) for r in range(3)),
        spell={"glsl": "mat3({0})", "hlsl": "((float3x3){0})"},
        doc="the upper-left 3x3 of a mat4; WGSL has no such constructor: expanded into columns"))

# ULPs a conforming implementation may be off for ops whose precision the specifications leave
# loose (Vulkan's precision table: atan and atan2 4096 ULP, asin and acos inherited from atan2;
# Mesa's llvmpipe is off by up to ~1500 ULP on asin): shadeonce.check allows for them per use
LOOSE_PRECISION_ULPS = {"asin": 4096, "acos": 4096, "atan": 4096, "atan2": 4096}

MATRIX_OPS = frozenset({"transpose", "inverse", "determinant", "outer", "columns", "rows", "column", "mat3_of"})
# ===== end of the builtins of issue 10 point 5 =================================================


OPS["div"].numpy.per_component = np.divide  # for floats; the interpreter reuses buffers of float nodes only


# ----- integers and bools -------------------------------------------------------------------

def _logic_rule(types, attr):
    """and/or/xor: bools (logical) or ints of one kind (bitwise)."""
    t = _broadcast(types, "any")
    if t.is_float:
        raise OpTypeError(f"& | ^ take bools (logical) or int/uint (bitwise), got ({_names(types)})")
    return t


def _not_rule(types, attr):
    return _logic_rule(types, attr)


def _shift_rule(types, attr):
    a, b = types
    if not a.is_int or not b.is_int or a.is_matrix or b.is_matrix or (not b.is_scalar and b.size != a.size):
        raise OpTypeError(f"<< and >> take an int or uint value and an int or uint count, got ({_names(types)})")
    return a


def _int_only_rule(types, attr):
    return _broadcast(types, "int")


def _conversion_rule(kind: str):
    def rule(types, attr):
        (t,) = types
        if not t.is_numeric or t.is_matrix:
            raise OpTypeError(f"to_{kind} converts a scalar or vector, got {t.name}")
        return numeric_type(kind, t.size)
    return rule


# WGSL's bitwise and shift operators take unary operands only (`a & b + c` does not parse), so WGSL
# writes them parenthesized, with parenthesized operands
# logical forms: GLSL and HLSL take && || ! on bools (GLSL's & | ~ take integers only); WGSL's & | on
# bools are the component-wise logical forms; xor of bools is inequality everywhere
_BOOL_AND = {"glsl_bool": "({0} && {1})", "hlsl_bool": "({0} && {1})", "hlsl_bool_vector": "({0} && {1})",
             "wgsl_bool": "({0} & {1})", "wgsl_bool_vector": "({0} & {1})"}
_BOOL_OR = {"glsl_bool": "({0} || {1})", "hlsl_bool": "({0} || {1})", "hlsl_bool_vector": "({0} || {1})",
            "wgsl_bool": "({0} | {1})", "wgsl_bool_vector": "({0} | {1})"}
_BOOL_XOR = {"glsl_bool": "({0} != {1})", "glsl_bool_vector": "notEqual({0}, {1})", "hlsl_bool": "({0} != {1})",
             "hlsl_bool_vector": "({0} != {1})", "wgsl_bool": "({0} != {1})", "wgsl_bool_vector": "({0} != {1})"}
_row(Op("rem", 2, _int_only_rule, elementwise(_remainder), infix="%", precedence=5,
        doc="C's remainder on int/uint: the sign of the dividend (GLSL and HLSL write a - b * (a / b) on int)"))
_row(Op("and", 2, _logic_rule, elementwise(np.bitwise_and), infix="&", precedence=1.6, commutative=True,
        spell={"wgsl": "({0} & {1})", **_BOOL_AND}, doc="logical on bools, bitwise on int/uint"))
_row(Op("or", 2, _logic_rule, elementwise(np.bitwise_or), infix="|", precedence=1, commutative=True,
        spell={"wgsl": "({0} | {1})", **_BOOL_OR}))
_row(Op("xor", 2, _logic_rule, elementwise(np.bitwise_xor), infix="^", precedence=1.3, commutative=True,
        spell={"wgsl": "({0} ^ {1})", **_BOOL_XOR}))
_row(Op("not", 1, _not_rule, elementwise(np.invert),
        spell={C: "~{0}", "glsl_bool": "!{0}", "glsl_bool_vector": "not({0})", "hlsl_bool": "!{0}",
               "hlsl_bool_vector": "!{0}", "wgsl_bool": "!{0}", "wgsl_bool_vector": "!{0}"},
        precedence=6, doc="logical on bools, bitwise on int/uint"))
# the count is masked to 0..31 before writing (backends.clike.lower), so every target shifts alike
_row(Op("shl", 2, _shift_rule, elementwise(_shift(True)), infix="<<", precedence=3.5, spell={"wgsl": "({0} << {1})"}))
_row(Op("shr", 2, _shift_rule, elementwise(_shift(False)), infix=">>", precedence=3.5, spell={"wgsl": "({0} >> {1})"},
        doc="arithmetic on int, logical on uint"))
for _kind in ("float", "int", "uint", "bool"):
    _row(Op(f"to_{_kind}", 1, _conversion_rule(_kind), _converter(_kind),
            spell={C: "{type}({0})", "hlsl": "(({type}){0})"},
            doc="float to int/uint truncates toward zero; to bool is x != 0"))


# ----- aggregates: arrays, structs and the tuples control flow returns ----------------------
# An aggregate's value (interpreter, folder) is the tuple of its members' values, recursively.

def _index_rule(types, attr):
    array, index = types
    if not array.is_array or not index.is_int or not index.is_scalar:
        raise OpTypeError(f"indexing takes an array and an int or uint index, got ({_names(types)})")
    return array.element


def _set_index_rule(types, attr):
    array, index, value = types
    if not array.is_array or not index.is_int or not index.is_scalar or value != array.element:
        raise OpTypeError(f"set_index takes (array, int, element), got ({_names(types)})")
    return array


def _field_rule(types, attr):
    (t,) = types
    name, position = attr
    if not t.is_struct:
        raise OpTypeError(f".{name} reads a field of a struct, not of a {t.name}")
    if not 0 <= position < len(t.fields) or t.fields[position][0] != name:
        raise OpTypeError(f"{t.name} has no field {name}; its fields: {', '.join(f for f, _ in t.fields)}")
    return t.fields[position][1]


def _get_rule(types, attr):
    (t,) = types
    if not t.is_tuple or not 0 <= attr < len(t.fields):
        raise OpTypeError(f"get {attr} takes a tuple with more members, got {t.name}")
    return t.fields[attr][1]


def _make_array_rule(types, attr):
    from .types import array_type
    if not types or any(t != types[0] for t in types):
        raise OpTypeError(f"an array's elements have one type, got ({_names(types)})")
    return array_type(types[0], len(types))


def _make_struct_rule(types, attr):
    if tuple(t for _, t in attr.fields) != tuple(types):
        raise OpTypeError(f"{attr.name} takes ({_names(t for _, t in attr.fields)}), got ({_names(types)})")
    return attr


def _clamped_index(index, length: int):
    return np.clip(np.asarray(index).astype(np.int64), 0, length - 1)


def pick(elements: tuple, index):
    """elements[index] per sample, the index clamped to the array (every target clamps too)."""
    index = _clamped_index(index, len(elements))
    if index.ndim == 0:
        return elements[int(index)]
    return _pick_lanes(elements, index)


def _pick_lanes(elements, index):
    first = elements[0]
    if isinstance(first, tuple):
        return tuple(_pick_lanes(tuple(e[k] for e in elements), index) for k in range(len(first)))
    stack = np.stack([np.broadcast_to(np.asarray(e), index.shape) for e in elements])
    return np.take_along_axis(stack, index[None], 0)[0]


def where(mask, a, b):
    """a where mask holds, else b, through aggregates; mask is one bool per sample (or 0-d)."""
    if isinstance(a, tuple):
        return tuple(where(mask, x, y) for x, y in zip(a, b))
    if np.ndim(mask) == 0:
        return a if bool(mask) else b
    return np.where(mask, a, b)


def _set_index(ctx, attr, array, index, value):
    index = _clamped_index(index[0], len(array))
    if index.ndim == 0:
        return tuple(value if k == int(index) else e for k, e in enumerate(array))
    return tuple(where(index == k, value, e) for k, e in enumerate(array))


_row(Op("index", 2, _index_rule, lambda ctx, attr, array, index: pick(array, index[0]), spell={C: "{0}[{1}]"},
        doc="an out-of-range index is clamped to the array, in every target"))
_row(Op("set_index", 3, _set_index_rule, _set_index, spell={C: "{name}[{1}] = {2};"},
        doc="the array with one element replaced: C-like targets copy the array and store {2} in the copy {name}"))
_row(Op("field", 1, _field_rule, lambda ctx, attr, s: s[attr[1]], foldable=False, spell={C: "{0}.{field}"},
        doc="attr: (field name, its position)"))
_row(Op("get", 1, _get_rule, lambda ctx, attr, t: t[attr], foldable=False, doc="a member of a tuple"))
# HLSL has no array or struct constructors: an initializer list, in the declaration of a temporary
_AGGREGATE_SPELL = {C: "{type}({args})", "hlsl": "{{ {args} }}"}
_row(Op("make_array", None, _make_array_rule, lambda ctx, attr, *elements: tuple(elements), foldable=False,
        spell=_AGGREGATE_SPELL))
_row(Op("make_struct", None, _make_struct_rule, lambda ctx, attr, *fields: tuple(fields), foldable=False,
        spell=_AGGREGATE_SPELL))


# ----- structured control flow --------------------------------------------------------------
# A region op's attribute holds its regions (dsl.ir.Region: params and results); its operands
# are the values it starts from. The interpreter runs them (dsl.interp); nothing folds them as
# a whole, but passes fold inside them and simplify removes a branch on a constant.

def _cond_rule(types, attr):
    (pred,) = types
    then, other = attr
    if pred != BOOL:
        raise OpTypeError(f"cond takes a bool predicate, got {pred.name}")
    a = tuple(r.type for r in then.results)
    b = tuple(r.type for r in other.results)
    if a != b:
        raise OpTypeError(f"cond's branches return different types: ({_names(a)}) and ({_names(b)})")
    return tuple_type(a)


def _for_rule(types, attr):
    (body,) = attr
    low, high, *carried = types
    if low != INT or high != INT:
        raise OpTypeError(f"a counted loop's bounds are ints, got ({low.name}, {high.name})")
    params = tuple(p.type for p in body.params)
    results = tuple(r.type for r in body.results)
    if params != (INT, *carried) or results != tuple(carried):
        raise OpTypeError(f"a counted loop's body takes (int, {_names(carried)}) and returns ({_names(carried)}), "
                          f"it takes ({_names(params)}) and returns ({_names(results)})")
    return tuple_type(tuple(carried))


def _while_rule(types, attr):
    test, body = attr
    carried = tuple(types)
    if tuple(p.type for p in test.params) != carried or tuple(r.type for r in test.results) != (BOOL,):
        raise OpTypeError(f"a while loop's condition takes ({_names(carried)}) and returns a bool")
    if tuple(p.type for p in body.params) != carried or tuple(r.type for r in body.results) != carried:
        raise OpTypeError(f"a while loop's body takes and returns ({_names(carried)}), it returns "
                          f"({_names(r.type for r in body.results)})")
    return tuple_type(carried)


def _call_rule(types, attr):
    params = tuple(p.type for p in attr.body.params)
    if tuple(types) != params:
        raise OpTypeError(f"{attr.name} takes ({_names(params)}), got ({_names(types)})")
    return attr.body.results[0].type


_row(Op("cond", 1, _cond_rule, None, foldable=False, doc="then/else regions, each run where its side holds"))
_row(Op("for", None, _for_rule, None, foldable=False, doc="for (i = low; i < high; ++i) carried = body(i, carried)"))
_row(Op("while", None, _while_rule, None, foldable=False, doc="while (test(carried)) carried = body(carried)"))
_row(Op("call", None, _call_rule, None, foldable=False, doc="a user function, emitted once and called"))
_row(Op("param", 0, _leaf_rule, None, foldable=False, doc="a region's parameter"))

REGION_OPS = frozenset({"cond", "for", "while", "call"})
AGGREGATE_OPS = frozenset({"index", "set_index", "field", "get", "make_array", "make_struct"})
INTEGER_OPS = frozenset({"rem", "and", "or", "xor", "not", "shl", "shr", "to_float", "to_int", "to_uint", "to_bool"})
# the ops of the language beyond float expressions: tests/test_language_core.py and each
# backend's tests cover them; the float-expression fuzzer and the per-op driver tests do not
SAMPLING_OPS = frozenset({"sample", "sample_bias", "sample_lod", "sample_grad"})  # filtered, wrapped
INTEGER_TEXTURE_OPS = frozenset({"texture_size", "texel_fetch"})  # int operands or results
TEXTURE_OPS = SAMPLING_OPS | INTEGER_TEXTURE_OPS
LANGUAGE_OPS = REGION_OPS | AGGREGATE_OPS | INTEGER_OPS | {"param"} | INTEGER_TEXTURE_OPS
LEAVES = frozenset({"const", "input", "param"})
DERIVATIVE_OPS = frozenset({"dfdx", "dfdy"})


def infer(op: str, types: tuple[Type, ...], attr: Any = None) -> Type:
    """The result type of `op` on operands of `types`, or OpTypeError saying what is accepted."""
    row = OPS[op]
    if row.arity is not None and len(types) != row.arity:
        raise OpTypeError(f"{op} takes {row.arity} operand(s), got {len(types)}")
    return row.infer(tuple(types), attr)


__all__ = ["OPS", "Op", "OpTypeError", "infer", "elementwise", "LEAVES", "TEXTURE_OPS", "DERIVATIVE_OPS",
           "FLOAT", "VEC2", "VEC3", "VEC4", "BOOL", "MAT3", "MAT4", "TEXTURE2D"]
