"""Tracing: Python operators and builtins on `Value`s build IR nodes.

An effect is ordinary Python that calls these; nothing reads its source or bytecode. Each value
remembers the file and line of the effect where it was made, so a type mistake is reported
there, with the types involved and what would have been accepted.
"""
from __future__ import annotations

import contextlib
import contextvars
import functools
import os
import sys
from typing import Any

from . import ir
from .domain import declared_in
from .ops import OpTypeError
from .types import (BOOL, FLOAT, INT, IVEC2, IVEC3, IVEC4, MAT3, MAT4, UINT, UVEC2, UVEC3, UVEC4, VEC2, VEC3, VEC4,
                    BVEC2, BVEC3, BVEC4, Type, array_type, struct_type)

_DSL_DIR = os.path.dirname(os.path.abspath(__file__))


class DSLError(Exception):
    """A mistake in an effect: the message starts with the effect's file and line."""


def user_location() -> str | None:
    """file:line of the innermost frame outside the dsl package: where the user made a value."""
    frame = sys._getframe(1)
    cwd = os.getcwd()
    while frame is not None:
        shown = _shown_file(frame.f_code.co_filename, cwd)
        if shown is not None:
            return f"{shown}:{frame.f_lineno}"
        frame = frame.f_back
    return None


@functools.lru_cache(maxsize=4096)
def _shown_file(code_filename: str, cwd: str) -> str | None:
    """How a source file is named in a location (relative to cwd when inside it), None for the
    dsl package's own files: asked once per file, not once per traced value."""
    filename = os.path.abspath(code_filename)
    if filename.startswith(_DSL_DIR + os.sep):
        return None
    shown = os.path.relpath(filename)
    return filename if shown.startswith("..") else shown


def fail(message: str) -> DSLError:
    loc = user_location()
    return DSLError(f"{loc}: {message}" if loc else message)


_SWIZZLE_SETS = ("xyzw", "rgba", "stpq")

# Domain names for values ("light_proj", "perturb"), kept beside the IR so they do not affect
# hash-consing; writers use them for temporaries, passes carry a name to a node's replacement.
# Equal nodes are shared between effects, so names belong to one trace: each Program holds the
# names its trace gave (Program.names), and they are looked up in the scope of the program being
# traced, optimized or emitted (`naming`), never across programs.
_SCOPE: "contextvars.ContextVar[dict | None]" = contextvars.ContextVar("shadeonce_names", default=None)


def name_of(node: ir.Node) -> str | None:
    scope = _SCOPE.get()
    return None if scope is None else scope.get(node)


def give_name(node: ir.Node, name: str) -> None:
    scope = _SCOPE.get()
    if scope is not None and node not in scope and not node.is_const and not node.is_input:
        scope[node] = name


@contextlib.contextmanager
def naming(names: dict, locations: dict | None, domains: dict | None = None):
    """Look names up in, and give them to, `names`, locations in `locations` (one trace's, see
    ir._LOCATIONS) and declared input domains in `domains` (see domain._DECLARED), for the duration."""
    token = _SCOPE.set(names)
    try:
        with ir.locations_in(locations), declared_in(domains):
            yield names
    finally:
        _SCOPE.reset(token)


def in_trace_of(program: ir.Program):
    """The scope of the trace `program` came from: its names and where it made its values."""
    return naming(program.names, program.locations, program.domains)


def names_of_program(method):
    """Decorate a backend's emit(self, program, ...) so names and lines come from that program's trace."""
    @functools.wraps(method)
    def emit(self, program, *args, **kwargs):
        with in_trace_of(program):
            return method(self, program, *args, **kwargs)
    return emit


def in_program_scope(function):
    """Decorate function(program, ...) so input domains, names and lines come from that program's trace."""
    @functools.wraps(function)
    def scoped(program, *args, **kwargs):
        with in_trace_of(program):
            return function(program, *args, **kwargs)
    return scoped


class Value:
    """A traced value of the DSL: wraps an IR node and overloads Python's operators."""

    __slots__ = ("node",)

    def __init__(self, node: ir.Node):
        object.__setattr__(self, "node", node)

    @property
    def type(self) -> Type:
        return self.node.type

    def __repr__(self) -> str:
        return f"<{self.type.name} {self.node.op} from {self.node.loc}>"

    def __bool__(self):
        raise fail(
            f"a traced {self.type.name} has no Python truth value: it is only known when the shader "
            f"runs; use select(cond, a, b) or cond(pred, then_fn, else_fn) for a per-pixel choice, "
            f"a scene setting for a per-scene one"
        )

    def __iter__(self):
        if self.type.is_array:
            return iter([self[i] for i in range(self.type.length)])
        raise fail(f"a traced {self.type.name} cannot be iterated; take components with .x, .y or [i]")

    def __len__(self) -> int:
        if self.type.is_array:
            return self.type.length
        if self.type.is_vector:
            return self.type.size
        raise fail(f"a {self.type.name} has no length")

    def set(self, index, value) -> "Value":
        """A local array with element `index` replaced by `value` (traced values are immutable)."""
        if not self.type.is_array:
            raise fail(f"set(index, value) updates an array, not a {self.type.name}")
        return apply("set_index", self, _index_value(index, self.type.length), _lift_as(value, self.type.element))

    def __setattr__(self, name, value):
        raise fail("traced values are immutable: build a new vector instead of assigning a component")

    def __getattr__(self, name: str) -> "Value":
        if name.startswith("__"):
            raise AttributeError(name)
        t = self.type
        if t.is_struct:
            for position, (field, _) in enumerate(t.fields):
                if field == name:
                    return apply("field", self, attr=(name, position))
            raise fail(f"struct {t.name} has no field {name}; its fields: {', '.join(f for f, _ in t.fields)}")
        for letters in _SWIZZLE_SETS:
            if 1 <= len(name) <= 4 and all(c in letters for c in name):
                indices = tuple(letters.index(c) for c in name)
                if self.type.is_matrix or self.type.is_texture:
                    raise fail(f"cannot swizzle a {self.type.name}")
                if self.type.is_scalar and any(i > 0 for i in indices) or (
                        not self.type.is_scalar and any(i >= self.type.size for i in indices)):
                    raise fail(f"swizzle .{name} reaches past the {self.type.size} components of a {self.type.name}")
                if self.type.is_scalar:
                    return apply("construct", *([self] * len(indices))) if len(indices) > 1 else self
                return apply("swizzle", self, attr=indices)
        if 1 <= len(name) <= 4 and all(any(c in letters for letters in _SWIZZLE_SETS) for c in name):
            raise fail(f"swizzle .{name} mixes letter sets; use one of {', '.join(_SWIZZLE_SETS)}")
        raise AttributeError(f"{self.type.name} has no attribute or swizzle {name!r}")

    def __getitem__(self, index) -> "Value":
        if self.type.is_array:
            return apply("index", self, _index_value(index, self.type.length))
        if self.type.is_matrix and isinstance(index, int) and 0 <= index < self.type.shape[0]:
            return apply("column", self, attr=index)  # m[j] is column j, as in GLSL
        if not isinstance(index, int) or not 0 <= index < self.type.size or not self.type.is_vector:
            raise fail(f"index {index!r} is not a component of a {self.type.name}")
        return apply("swizzle", self, attr=(index,))

    # arithmetic
    def __add__(self, o): return apply("add", self, o)
    def __radd__(self, o): return apply("add", o, self)
    def __sub__(self, o): return apply("sub", self, o)
    def __rsub__(self, o): return apply("sub", o, self)
    def __mul__(self, o):
        return apply("matmul", self, o) if self.type.is_matrix else apply("mul", self, o)
    def __rmul__(self, o): return apply("mul", o, self)
    def __truediv__(self, o): return apply("div", self, o)
    def __rtruediv__(self, o): return apply("div", o, self)
    def __matmul__(self, o): return apply("matmul", self, o)
    def __neg__(self): return apply("neg", self)
    def __pos__(self): return self
    def __abs__(self): return apply("abs", self)
    def __mod__(self, o): return apply("rem", self, o)
    def __rmod__(self, o): return apply("rem", o, self)
    def __and__(self, o): return apply("and", self, o)
    def __rand__(self, o): return apply("and", o, self)
    def __or__(self, o): return apply("or", self, o)
    def __ror__(self, o): return apply("or", o, self)
    def __xor__(self, o): return apply("xor", self, o)
    def __rxor__(self, o): return apply("xor", o, self)
    def __invert__(self): return apply("not", self)
    def __lshift__(self, o): return apply("shl", self, o)
    def __rlshift__(self, o): return apply("shl", o, self)
    def __rshift__(self, o): return apply("shr", self, o)
    def __rrshift__(self, o): return apply("shr", o, self)
    def __floordiv__(self, o):
        raise fail("// is not a shader operator: / on ints divides as C does (toward zero); use floor(a / b) "
                   "for floats")
    def __lt__(self, o): return apply("lt", self, o)
    def __le__(self, o): return apply("le", self, o)
    def __gt__(self, o): return apply("gt", self, o)
    def __ge__(self, o): return apply("ge", self, o)
    # == and != compare per pixel like < (GLSL's == on vectors is all(equal(a, b)): write that), and a
    # Value hashes by identity, so Python's containers still find the very object they hold
    def __eq__(self, o): return apply("eq", self, o)
    def __ne__(self, o): return apply("ne", self, o)
    __hash__ = object.__hash__


class Texture(Value):
    """A 2D texture input; sample it with texture(), texture_bias() or texture_lod()."""

    __slots__ = ()

    def sample(self, uv) -> Value:
        return apply("sample", self, uv)


def lift(x: Any) -> Value:
    """A Value for x: Values pass through, Python numbers become float constants."""
    if isinstance(x, Value):
        return x
    if isinstance(x, bool):
        return Value(ir.const(x, BOOL, user_location()))
    if isinstance(x, (int, float)):
        return Value(ir.const(float(x), FLOAT, user_location()))
    raise fail(f"{x!r} of type {type(x).__name__} is not a shader value; use a number or a traced value")


def _lift_as(x: Any, t: Type) -> Value:
    """x as a value of t's component kind where x is a Python number (an int operand of an int
    op is an int constant); anything else lifts as usual."""
    if isinstance(x, Value):
        return x
    if isinstance(x, int) and not isinstance(x, bool) and t.scalar in ("int", "uint"):
        return Value(ir.const(x, INT if t.scalar == "int" else UINT, user_location()))
    if isinstance(x, (int, float)) and not isinstance(x, bool) and t.is_float:
        return lift(float(x))
    return lift(x)


def _operand_kind(operands) -> Type | None:
    kinds = [x.type for x in operands if isinstance(x, Value) and x.type.is_int]
    return kinds[0] if kinds else None


def _index_value(index, length: int) -> Value:
    if isinstance(index, bool) or not isinstance(index, (int, Value)):
        raise fail(f"an array index is an int (a Python int or a traced int), got {index!r}")
    if isinstance(index, int):
        if not 0 <= index < length:
            raise fail(f"index {index} is outside an array of {length}")
        return Value(ir.const(index, INT, user_location()))
    if not index.type.is_int or not index.type.is_scalar:
        raise fail(f"an array index is an int or uint scalar, got {index.type.name}")
    return index


def apply(op: str, *operands: Any, attr: Any = None) -> Value:
    """Build the node for op(operands), turning a type mistake into an error at the user's line."""
    kind = _operand_kind(operands)
    values = [lift(x) if kind is None else _lift_as(x, kind) for x in operands]
    try:
        node = ir.Node.make(op, [v.node for v in values], None, attr, user_location())
    except OpTypeError as err:
        raise fail(f"{op}: {err}") from None
    return Texture(node) if node.type.is_texture else Value(node)


# ----- builtins -----------------------------------------------------------------------------

def _builtin(op: str, doc: str):
    def fn(*args):
        return apply(op, *args)
    fn.__name__ = op
    fn.__doc__ = doc
    return fn


dot = _builtin("dot", "dot(a, b): the dot product of two vectors of one size")
cross = _builtin("cross", "cross(a, b): the cross product of two vec3")
normalize = _builtin("normalize", "normalize(v): v / length(v)")
length = _builtin("length", "length(v)")
sign = _builtin("sign", "sign(x), per component")
min_ = _builtin("min", "min(a, b), per component")
max_ = _builtin("max", "max(a, b), per component")
clamp = _builtin("clamp", "clamp(x, lo, hi), per component")
saturate = _builtin("saturate", "clamp(x, 0, 1)")
mix = _builtin("mix", "mix(a, b, t) = a * (1 - t) + b * t")
step = _builtin("step", "step(edge, x): 0 where x < edge, else 1")
smoothstep = _builtin("smoothstep", "smoothstep(e0, e1, x): the Hermite step")
sqrt = _builtin("sqrt", "sqrt(x)")
rsqrt = _builtin("rsqrt", "1 / sqrt(x)")
pow_ = _builtin("pow", "pow(x, y) for x >= 0")
exp2 = _builtin("exp2", "2 ** x")
log2 = _builtin("log2", "log2(x)")
sin = _builtin("sin", "sin(x), radians")
cos = _builtin("cos", "cos(x), radians")
floor = _builtin("floor", "floor(x)")
fract = _builtin("fract", "x - floor(x)")
reflect = _builtin("reflect", "reflect(i, n) = i - 2 dot(n, i) n")
dFdx = _builtin("dfdx", "the screen-space x derivative (fragment stage only)")
dFdy = _builtin("dfdy", "the screen-space y derivative (fragment stage only)")

# ----- builtins of issue 10 point 5 (rows in dsl/ops.py's marked section) -----
exp = _builtin("exp", "e ** x")
log = _builtin("log", "the natural logarithm of x")
tan = _builtin("tan", "tan(x), radians")
asin = _builtin("asin", "arcsine of x in [-1, 1], in [-pi/2, pi/2]")
acos = _builtin("acos", "arccosine of x in [-1, 1], in [0, pi]")
atan = _builtin("atan", "arctangent of x, in [-pi/2, pi/2] (two operands: atan2)")
atan2 = _builtin("atan2", "atan2(y, x): the angle of the point (x, y), in [-pi, pi]")
mod = _builtin("mod", "mod(x, y) = x - y * floor(x / y), GLSL's (the result has y's sign)")
fma = _builtin("fma", "fma(a, b, c) = a * b + c (a target may or may not fuse it)")
trunc = _builtin("trunc", "x rounded toward zero")
round_ = _builtin("round", "x rounded to the nearest integer, halves to the even one (GLSL's roundEven)")
ceil = _builtin("ceil", "the smallest integer not below x")
transpose = _builtin("transpose", "transpose(m) of a mat3 or mat4")
inverse = _builtin("inverse", "inverse(m) of a mat3 or mat4 (undefined where the determinant is 0)")
determinant = _builtin("determinant", "determinant(m) of a mat3 or mat4")
outer = _builtin("outer", "outer(c, r): the matrix c * transpose(r) of two vec3 or two vec4 (GLSL's outerProduct)")


def named(name: str, value: Any) -> Any:
    """Give a value a name that emitted code uses for its temporary; returns the value."""
    if not isinstance(name, str) or not name.isidentifier():
        raise fail(f"named({name!r}, ...): a name is a Python identifier")
    v = lift(value)
    give_name(v.node, name)
    return v


def abs_(x):
    """abs(x), per component"""
    return apply("abs", x)


def select(cond, if_true, if_false):
    """if_true where cond holds, else if_false, per component."""
    return apply("select", cond, if_true, if_false)


def _offset(offset) -> tuple | None:
    if offset is None:
        return None
    if not isinstance(offset, tuple):
        raise fail(f"a texel offset is a tuple of Python ints, such as (1, 0), got {offset!r}")
    return offset


def texture(tex: Value, coord, offset: tuple | None = None) -> Value:
    """Sample a texture at coord with its declared sampler state (by default bilinear, repeating).

    coord: vec2 for a 2D texture, a vec3 direction for a cube, vec3 (u, v, w) for a 3D texture,
    vec3 (u, v, layer) for a 2D array, vec3 (u, v, depth reference) for a shadow texture, which
    gives a float: 1 where the reference <= the stored depth (LEQUAL), filtered. offset: a constant
    texel offset, a tuple of Python ints (not for cubes)."""
    return apply("sample", tex, coord, attr=_offset(offset))


def texture_bias(tex: Value, uv, bias, offset: tuple | None = None) -> Value:
    """Sample with a bias added to the level of detail the hardware picks."""
    return apply("sample_bias", tex, uv, bias, attr=_offset(offset))


def texture_lod(tex: Value, uv, lod, offset: tuple | None = None) -> Value:
    """Sample at an explicit level of detail."""
    return apply("sample_lod", tex, uv, lod, attr=_offset(offset))


def texture_grad(tex: Value, uv, dpdx, dpdy, offset: tuple | None = None) -> Value:
    """Sample with explicit gradients of the coordinate along x and y (they choose the level)."""
    return apply("sample_grad", tex, uv, dpdx, dpdy, attr=_offset(offset))


def texture_size(tex: Value, level=0) -> Value:
    """A level's size in texels: ivec2 (width, height), or ivec3 with a 3D texture's depth or a 2D
    array's layers; level is an int (a Python int or a traced int)."""
    return apply("texture_size", tex, _lift_as(level, INT))


def texel_fetch(tex: Value, coord, level=0) -> Value:
    """One texel at integer coordinates (ivec2; ivec3 for 3D and 2D arrays) of a level, with no
    filtering, wrapping or comparison; (0, 0, 0, 0) outside the level in the interpreter."""
    return apply("texel_fetch", tex, coord, _lift_as(level, INT))


def equal(a, b):
    return apply("eq", a, b)


def _reduce_bools(name: str, v, op: str) -> Value:
    v = lift(v)
    if v.type.scalar != "bool" or not (v.type.is_scalar or v.type.is_vector):
        raise fail(f"{name}() takes a bool or a bvec, got a {v.type.name}")
    if v.type.is_scalar:
        return v
    total = v[0]
    for i in range(1, v.type.size):
        total = apply(op, total, v[i])
    return total


def all_(v) -> Value:
    """GLSL's all(bvec): every component holds (GLSL's a == b of two vectors is all_(a == b))."""
    return _reduce_bools("all_", v, "and")


def any_(v) -> Value:
    """GLSL's any(bvec): some component holds."""
    return _reduce_bools("any_", v, "or")


def not_equal(a, b):
    return apply("ne", a, b)


class TypeCtor:
    """A type name that is also its constructor: vec3(x, y, z), vec4(v.xyz, 1.0), vec3(0.5),
    ivec2(i, j). The parts have the type's component kind; convert others with to_float, ..."""

    def __init__(self, type: Type):
        self.type = type

    def __repr__(self) -> str:
        return self.type.name

    def __call__(self, *parts) -> Value:
        t = self.type
        values = [_lift_as(p, t) for p in parts]
        size = t.size
        if len(values) == 1 and values[0].type.is_scalar:
            if values[0].type.scalar != t.scalar:
                return apply(f"to_{t.scalar}", values[0]) if size == 1 else \
                    self(apply(f"to_{t.scalar}", values[0]))
            values = values * size
        if len(values) == 1 and values[0].type.is_vector and values[0].type.size == size \
                and values[0].type.scalar != t.scalar:
            return apply(f"to_{t.scalar}", values[0])  # ivec3(v): a conversion, as in GLSL
        if sum(v.type.size for v in values) != size or any(v.type.scalar != t.scalar or v.type.is_matrix
                                                           for v in values):
            got = ", ".join(v.type.name for v in values)
            raise fail(f"{t.name}({got}): the parts must be {t.scalar} scalars and vectors with "
                       f"{size} components in all, or one scalar to repeat")
        return apply("construct", *values) if len(values) > 1 else values[0]


vec2 = TypeCtor(VEC2)
vec3 = TypeCtor(VEC3)
vec4 = TypeCtor(VEC4)
ivec2 = TypeCtor(IVEC2)
ivec3 = TypeCtor(IVEC3)
ivec4 = TypeCtor(IVEC4)
uvec2 = TypeCtor(UVEC2)
uvec3 = TypeCtor(UVEC3)
uvec4 = TypeCtor(UVEC4)
bvec2 = TypeCtor(BVEC2)
bvec3 = TypeCtor(BVEC3)
bvec4 = TypeCtor(BVEC4)
int_ = TypeCtor(INT)
uint = TypeCtor(UINT)


class _MatrixType:
    """A matrix type name that is also its constructor: mat4(c0, c1, c2, c3) from columns,
    mat3(m) of a mat4 (its upper-left 3x3)."""

    def __init__(self, type: Type):
        self.type = type

    def __repr__(self) -> str:
        return self.type.name

    def __call__(self, *parts) -> Value:
        values = [lift(p) for p in parts]
        n = self.type.shape[0]
        if n == 3 and len(values) == 1 and values[0].type == MAT4:
            return apply("mat3_of", values[0])
        if len(values) == 1 and values[0].type == self.type:
            return values[0]
        if len(values) != n or any(v.type.size != n or not v.type.is_vector or not v.type.is_float for v in values):
            got = ", ".join(v.type.name for v in values)
            raise fail(f"{self.type.name}({got}): a {self.type.name} is built from {n} vec{n} columns"
                       + (", or from a mat4 (its upper-left 3x3)" if n == 3 else ""))
        return apply("columns", *values)


mat3 = _MatrixType(MAT3)
mat4 = _MatrixType(MAT4)


def to_float(x) -> Value:
    """float(x) per component: exact for ints below 2**24 in magnitude."""
    return apply("to_float", x)


def to_int(x) -> Value:
    """int(x) per component: a float is truncated toward zero (out of range is undefined)."""
    return apply("to_int", x)


def to_uint(x) -> Value:
    """uint(x) per component: a float is truncated toward zero; an int keeps its bits."""
    return apply("to_uint", x)


def to_bool(x) -> Value:
    """x != 0 per component."""
    return apply("to_bool", x)


def and_(a, b):
    """a and b, per component (bools); bitwise & on ints."""
    return apply("and", a, b)


def or_(a, b):
    """a or b, per component (bools); bitwise | on ints."""
    return apply("or", a, b)


def not_(a):
    """not a, per component (bools); bitwise ~ on ints."""
    return apply("not", a)


# ----- arrays and structs -------------------------------------------------------------------

class ArrayType:
    """array(T, n): the type of n values of T, for declarations (f.uniform("lights", array(Light, 4)))
    and, called, a local array: array(float, 4)(0.0) repeats one value, array(vec3, 2)(a, b) lists them."""

    def __init__(self, element: Any, length: int):
        try:
            self.type = array_type(as_type(element), length)
        except ValueError as err:
            raise fail(f"array({element!r}, {length!r}): {err}") from None

    def __repr__(self) -> str:
        return self.type.name

    def __call__(self, *elements) -> Value:
        t = self.type
        values = [_lift_as(e, t.element) for e in elements]
        if len(values) == 1:
            values = values * t.length
        if len(values) != t.length or any(v.type != t.element for v in values):
            got = ", ".join(v.type.name for v in values)
            raise fail(f"{t.name}({got}): give {t.length} values of {t.element.name}, or one to repeat")
        return apply("make_array", *values)


def array(element: Any, length: int) -> ArrayType:
    return ArrayType(element, length)


class StructType:
    """struct("Light", position=vec3, color=vec3): a struct type, declared once; called with its
    fields by keyword (or in order), it builds a struct value; a value's fields read as light.color."""

    def __init__(self, name: str, fields: dict):
        if not isinstance(name, str) or not name.isidentifier():
            raise fail(f"struct({name!r}, ...): a struct's name is an identifier")
        try:
            self.type = struct_type(name, tuple((f, as_type(t)) for f, t in fields.items()))
        except ValueError as err:
            raise fail(str(err)) from None

    def __repr__(self) -> str:
        return self.type.name

    def __call__(self, *values, **by_name) -> Value:
        fields = self.type.fields
        if values and by_name or len(values) + len(by_name) != len(fields):
            raise fail(f"{self.type.name}(...) takes its {len(fields)} fields ({', '.join(f for f, _ in fields)}), "
                       f"in order or by name")
        if by_name:
            unknown = sorted(set(by_name) - {f for f, _ in fields})
            if unknown:
                raise fail(f"{self.type.name} has no field {unknown[0]}")
            values = tuple(by_name[f] for f, _ in fields)
        parts = [_lift_as(v, t) for v, (_, t) in zip(values, fields)]
        for part, (f, t) in zip(parts, fields):
            if part.type != t:
                raise fail(f"{self.type.name}.{f} is a {t.name}, got {part.type.name}")
        return apply("make_struct", *parts, attr=self.type)


def struct(name: str, **fields) -> StructType:
    return StructType(name, fields)


def as_type(spec: Any) -> Type:
    """The DSL type named by `spec`: vec3, mat4, float, int, bool, array(...), a struct or a Type."""
    if isinstance(spec, Type):
        return spec
    if spec is float:
        return FLOAT
    if spec is bool:
        return BOOL
    if spec is int:
        return INT
    if isinstance(spec, (TypeCtor, _MatrixType, ArrayType, StructType)):
        return spec.type
    raise fail(f"{spec!r} is not a shader type; accepted: float, int, uint, bool, vec2-4, ivec2-4, uvec2-4, "
               f"bvec2-4, mat3, mat4, array(T, n) and structs")


# ----- structured control flow --------------------------------------------------------------
# Each traces its bodies once, as regions of the IR (dsl.ir.Region); the C-like targets write
# them as if/for/while, ARB unrolls and flattens what it can. A Python `if` or `for` on Python
# values still runs at trace time (it unrolls), as before.

_REGION_DEPTH: "contextvars.ContextVar[int]" = contextvars.ContextVar("shadeonce_region_depth", default=0)


@contextlib.contextmanager
def _in_region():
    token = _REGION_DEPTH.set(_REGION_DEPTH.get() + 1)
    try:
        yield
    finally:
        _REGION_DEPTH.reset(token)


def in_region() -> bool:
    """Tracing inside a cond, a loop or a function body."""
    return _REGION_DEPTH.get() > 0


def _flatten(value, what: str) -> tuple[list[Value], Any]:
    """A body's value as a list of Values and the shape to rebuild it: a Value, or a tuple or
    list of Values (Python numbers lift)."""
    if isinstance(value, (tuple, list)):
        return [lift(v) for v in value], type(value)
    if value is None:
        raise fail(f"{what} returned None; return the value(s) it computes")
    return [lift(value)], None


def _rebuild(values: list[Value], shape):
    return values[0] if shape is None else shape(values)


def _get_all(node: ir.Node, count: int) -> list[Value]:
    loc = user_location()
    return [Value(ir.Node.make("get", (node,), None, i, loc)) for i in range(count)]


def _params(types: list[Type], names: list[str]) -> list[ir.Node]:
    loc = user_location()
    return [ir.param(t, i, n, loc) for i, (t, n) in enumerate(zip(types, names))]


def _as_values(nodes) -> list[Value]:
    return [Value(n) for n in nodes]


def cond(pred, then_fn, else_fn, *operands):
    """then_fn(*operands) where the bool pred holds, else else_fn(*operands), as a branch: each
    side is computed only where it is taken. The sides return a value, or a tuple or list of
    values, of the same types. A Python bool chooses at trace time."""
    if isinstance(pred, bool):
        return then_fn(*operands) if pred else else_fn(*operands)
    p = lift(pred)
    if p.type != BOOL:
        raise fail(f"cond's predicate is a bool, got {p.type.name}; compare, or use any()/all() of a bvec")
    with _in_region():
        a, shape = _flatten(then_fn(*operands), "cond's then_fn")
        b, shape_b = _flatten(else_fn(*operands), "cond's else_fn")
    if [v.type for v in a] != [v.type for v in b] or (shape is None) != (shape_b is None):
        raise fail(f"cond's branches return different types: ({', '.join(v.type.name for v in a)}) and "
                   f"({', '.join(v.type.name for v in b)})")
    node = ir.Node.make("cond", (p.node,), None, (ir.Region((), tuple(v.node for v in a)),
                                                   ir.Region((), tuple(v.node for v in b))), user_location())
    return _rebuild(_get_all(node, len(a)), shape)


def _loop_bound(x, what: str) -> Value:
    if isinstance(x, bool) or not isinstance(x, (int, Value)):
        raise fail(f"{what} is an int (a Python int or a traced int), got {x!r}")
    v = _lift_as(x, INT)
    if v.type != INT:
        raise fail(f"{what} is an int, got {v.type.name}; convert with to_int")
    return v


def fori_loop(lower, upper, body_fn, init):
    """for (int i = lower; i < upper; ++i) carried = body_fn(i, carried); returns the carried
    value(s): a value, or a tuple or list of values, which body_fn gets as separate arguments
    after i and returns as a tuple or list. The bounds are Python ints or traced ints
    (a uniform light count). A Python `for` over range() unrolls at trace time instead."""
    low, high = _loop_bound(lower, "fori_loop's lower bound"), _loop_bound(upper, "fori_loop's upper bound")
    start, shape = _flatten(init, "fori_loop's init")
    types = [v.type for v in start]
    names = _argument_names(body_fn, 1 + len(types), ["i"] + [f"carried{k}" for k in range(len(types))])
    params = _params([INT] + types, names)
    with _in_region():
        result, shape_r = _flatten(body_fn(Value(params[0]), *_spread(_as_values(params[1:]), shape)),
                                   "fori_loop's body")
    if [v.type for v in result] != types or (shape is None) != (shape_r is None):
        raise fail(f"fori_loop's body must return what it carries, ({', '.join(t.name for t in types)}); it "
                   f"returned ({', '.join(v.type.name for v in result)})")
    node = ir.Node.make("for", (low.node, high.node, *(v.node for v in start)), None,
                        (ir.Region(tuple(params), tuple(v.node for v in result)),), user_location())
    return _rebuild(_get_all(node, len(types)), shape)


def while_loop(cond_fn, body_fn, init):
    """while (cond_fn(carried)) carried = body_fn(carried); returns the carried value(s). A
    carried tuple or list reaches both functions as separate arguments. The loop runs until every sample's condition fails (a data-dependent exit, as a ray march)."""
    start, shape = _flatten(init, "while_loop's init")
    types = [v.type for v in start]
    default = [f"carried{k}" for k in range(len(types))]
    test_params = _params(types, _argument_names(cond_fn, len(types), default))
    body_params = _params(types, _argument_names(body_fn, len(types), default))
    with _in_region():
        test = lift(cond_fn(*_spread(_as_values(test_params), shape)))
        result, shape_r = _flatten(body_fn(*_spread(_as_values(body_params), shape)), "while_loop's body")
    if test.type != BOOL:
        raise fail(f"while_loop's cond_fn returns a bool, got {test.type.name}")
    if [v.type for v in result] != types or (shape is None) != (shape_r is None):
        raise fail(f"while_loop's body must return what it carries, ({', '.join(t.name for t in types)}); it "
                   f"returned ({', '.join(v.type.name for v in result)})")
    node = ir.Node.make("while", tuple(v.node for v in start), None,
                        (ir.Region(tuple(test_params), (test.node,)),
                         ir.Region(tuple(body_params), tuple(v.node for v in result))), user_location())
    return _rebuild(_get_all(node, len(types)), shape)


def _spread(values: list[Value], shape) -> list:
    """A body's arguments: the carried value, or each member of a carried tuple or list."""
    return values if shape is not None else [values[0]]


def _argument_names(fn, count: int, default: list[str]) -> list[str]:
    """The Python parameter names of a body, for the emitted loop variables (else `default`)."""
    import inspect
    try:
        names = [p.name for p in inspect.signature(fn).parameters.values()
                 if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    except (TypeError, ValueError):
        return default
    return names if len(names) == count else default


# ----- user functions -----------------------------------------------------------------------

_FUNCTIONS: "contextvars.ContextVar[dict | None]" = contextvars.ContextVar("shadeonce_functions", default=None)


@contextlib.contextmanager
def functions_of_trace():
    """Each user function is traced once per trace and argument types (see `function`)."""
    token = _FUNCTIONS.set({})
    try:
        yield
    finally:
        _FUNCTIONS.reset(token)


def function(fn=None, *, name: str | None = None):
    """@function: a user function, emitted once as a function in GLSL, HLSL and WGSL (its
    parameters named after the Python ones) and called from each use; ARB inlines it. It may read
    its parameters, constants, uniforms and textures; pass anything else as a parameter."""
    def wrap(fn):
        import inspect
        fname = name or fn.__name__
        if not fname.isidentifier() or fname.startswith("so_"):
            raise fail(f"@function name {fname!r}: an identifier not starting with so_")
        pnames = [p.name for p in inspect.signature(fn).parameters.values()]

        @functools.wraps(fn)
        def call(*args):
            if len(args) != len(pnames):
                raise fail(f"{fname} takes {len(pnames)} argument(s) ({', '.join(pnames)}), got {len(args)}")
            values = [lift(a) for a in args]
            key = (fn, tuple(v.type for v in values))
            cache = _FUNCTIONS.get()
            f = cache.get(key) if cache is not None else None
            if f is None:
                params = _params([v.type for v in values], pnames)
                with _in_region():
                    result = lift(fn(*_as_values(params)))
                _check_isolated(fname, result.node, params)
                f = ir.Function(fname, ir.Region(tuple(params), (result.node,)))
                if cache is not None:
                    cache[key] = f
            return apply("call", *values, attr=f)
        call.shadeonce_function = fname
        return call
    return wrap if fn is None else wrap(fn)


def _check_isolated(fname: str, result: ir.Node, params: list[ir.Node]) -> None:
    own = set(params)
    nodes = ir.topological([result])
    for node in nodes:  # a loop, branch or call inside the body binds its own parameters
        own.update(p for region in ir.regions(node) for p in region.params)
    for node in nodes:
        if node.op == "param" and node not in own:
            raise fail(f"function {fname} reads a value of the loop or function that calls it; pass it as a "
                       f"parameter")
        if node.is_input and node.attr[0] in ("varying", "attribute"):
            raise fail(f"function {fname} reads {node.attr[0]} {node.attr[1]} directly; pass it as a parameter")
