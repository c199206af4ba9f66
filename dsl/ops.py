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

from .types import BOOL, FLOAT, MAT3, MAT4, TEXTURE2D, VEC2, VEC3, VEC4, Type, bool_type, float_type, like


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
    if (m, v) in ((MAT4, VEC4), (MAT3, VEC3), (MAT4, MAT4), (MAT3, MAT3)):
        return v
    raise OpTypeError(f"matrix times vector or matrix takes (mat4, vec4), (mat3, vec3), (mat4, mat4) or "
                      f"(mat3, mat3), got ({_names(types)})")


def _sample_rule(types, attr):
    want = (TEXTURE2D, VEC2) + (FLOAT,) * (len(types) - 2)
    if types != want:
        raise OpTypeError(f"texture sampling takes ({_names(want)}), got ({_names(types)})")
    return VEC4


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
    def run(ctx, attr, tex, uv, *level):
        return ctx.sample(tex, uv, mode, level[0][0] if level else None)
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
_row(Op("atan2", 2, _float_rule, elementwise(np.arctan2), spell={C: "atan2({0}, {1})", "glsl": "atan({0}, {1})"},
        doc="atan2(y, x), the angle of (x, y) in [-pi, pi]; ARB: refused"))
_row(Op("mod", 2, _float_rule, elementwise(_mod), spell={"glsl": "mod({0}, {1})"},
        doc="x - y * floor(x / y) (GLSL's); HLSL's fmod and WGSL's % truncate, so they get the expansion"))
_row(Op("fma", 3, _float_rule, elementwise(lambda a, b, c: a * b + c),
        spell={"glsl": "({0} * {1} + {2})", "hlsl": "mad({0}, {1}, {2})", "wgsl": "fma({0}, {1}, {2})"},
        doc="a * b + c, fused or not (GLSL 330 and ES 300 have no fma(); HLSL's fma is for doubles); ARB: MAD"))
_row(Op("trunc", 1, _float_rule, elementwise(np.trunc), spell={C: "trunc({0})"}, doc="ARB: CMP of floor(x), -floor(-x)"))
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

LEAVES = frozenset({"const", "input"})
TEXTURE_OPS = frozenset({"sample", "sample_bias", "sample_lod"})
DERIVATIVE_OPS = frozenset({"dfdx", "dfdy"})


def infer(op: str, types: tuple[Type, ...], attr: Any = None) -> Type:
    """The result type of `op` on operands of `types`, or OpTypeError saying what is accepted."""
    row = OPS[op]
    if row.arity is not None and len(types) != row.arity:
        raise OpTypeError(f"{op} takes {row.arity} operand(s), got {len(types)}")
    return row.infer(tuple(types), attr)


__all__ = ["OPS", "Op", "OpTypeError", "infer", "elementwise", "LEAVES", "TEXTURE_OPS", "DERIVATIVE_OPS",
           "FLOAT", "VEC2", "VEC3", "VEC4", "BOOL", "MAT3", "MAT4", "TEXTURE2D"]
