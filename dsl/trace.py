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
from .types import BOOL, FLOAT, MAT3, MAT4, VEC2, VEC3, VEC4, Type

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
            f"runs; use select(cond, a, b) for a per-pixel choice, or a scene setting for a per-scene one"
        )

    def __iter__(self):
        raise fail(f"a traced {self.type.name} cannot be iterated; take components with .x, .y or [i]")

    def __setattr__(self, name, value):
        raise fail("traced values are immutable: build a new vector instead of assigning a component")

    def __getattr__(self, name: str) -> "Value":
        if name.startswith("__"):
            raise AttributeError(name)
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

    def __getitem__(self, index: int) -> "Value":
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
    def __lt__(self, o): return apply("lt", self, o)
    def __le__(self, o): return apply("le", self, o)
    def __gt__(self, o): return apply("gt", self, o)
    def __ge__(self, o): return apply("ge", self, o)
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


def apply(op: str, *operands: Any, attr: Any = None) -> Value:
    """Build the node for op(operands), turning a type mistake into an error at the user's line."""
    values = [lift(x) for x in operands]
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


def equal(a, b):
    return apply("eq", a, b)


def not_equal(a, b):
    return apply("ne", a, b)


class TypeCtor:
    """A type name that is also its constructor: vec3(x, y, z), vec4(v.xyz, 1.0), vec3(0.5)."""

    def __init__(self, type: Type):
        self.type = type

    def __repr__(self) -> str:
        return self.type.name

    def __call__(self, *parts) -> Value:
        values = [lift(p) for p in parts]
        size = self.type.size
        if len(values) == 1 and values[0].type.is_scalar:
            values = values * size
        if sum(v.type.size for v in values) != size or any(not v.type.is_float for v in values):
            got = ", ".join(v.type.name for v in values)
            raise fail(f"{self.type.name}({got}): the parts must be floats and float vectors with "
                       f"{size} components in all, or one float to repeat")
        return apply("construct", *values) if len(values) > 1 else values[0]


vec2 = TypeCtor(VEC2)
vec3 = TypeCtor(VEC3)
vec4 = TypeCtor(VEC4)


class _MatrixType:
    def __init__(self, type: Type):
        self.type = type

    def __repr__(self) -> str:
        return self.type.name


mat3 = _MatrixType(MAT3)
mat4 = _MatrixType(MAT4)


def as_type(spec: Any) -> Type:
    """The DSL type named by `spec`: vec3, mat4, float, bool or a Type."""
    if isinstance(spec, Type):
        return spec
    if spec is float:
        return FLOAT
    if spec is bool:
        return BOOL
    if isinstance(spec, (TypeCtor, _MatrixType)):
        return spec.type
    raise fail(f"{spec!r} is not a shader type; accepted: float, bool, vec2, vec3, vec4, mat3, mat4")

