"""Read emitted GLSL, HLSL and WGSL back: parse the text with lark and run it with NumPy.

This runs the text that was written, not the IR it came from: the reader knows the three
languages (their precedence, swizzles, constructors, casts, HLSL's `?:` and matrix layouts,
GLSL's aggregate `==`, how each binds its inputs and outputs), never the writer. What differs
between the dialects is data in a `ReaderDialect`: type spellings, a table from each spelled
builtin to the DSL op it means, and texture calls. Every builtin is computed by its op row's
NumPy function in dsl.ops, so the reader and the interpreter cannot drift apart in semantics;
only what the text says about structure can differ, which is the point.

Inputs reach the text the way a host binds them, from the emitted reflection: GLSL attributes
and colour outputs by layout location, HLSL stage structs by semantic and cbuffer members by
packoffset, WGSL stage structs by @location and resources by @binding; the rest by name.
Parsing also counts the text (ALU, texture ops, temporaries) as a second source of the counts.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from lark import Lark, Tree
from lark.exceptions import LarkError

from dsl.interp import DTYPES, Context, TextureData
from dsl.ops import OPS, OpTypeError, infer
from dsl.types import (BOOL, BVEC2, BVEC3, BVEC4, FLOAT, MAT3, MAT4, TEXTURE2D, TEXTURE2D_ARRAY, TEXTURE2D_SHADOW,
                       TEXTURE3D, TEXTURE_CUBE, VEC2, VEC3, VEC4, Type, like, texture_type)

from .common import texture_for

_GRAMMARS = Path(__file__).resolve().parent / "grammars"
SAMPLER = Type("sampler", "sampler", 0, ())  # a sampler state: no value, only paired with a texture


@dataclass(frozen=True)
class Offset:
    """A constant texel offset read from the text: an argument of a texture call, never a value."""

    components: tuple[int, ...]


class ReadbackError(ValueError):
    """The text does not parse, or does something the reader cannot run: names the file and line."""


# ----- what each dialect's words mean ---------------------------------------------------------------

def _same(*names: str) -> dict[str, tuple[tuple[str, tuple[int, ...]], ...]]:
    return {n: ((n, ()),) for n in names}


# builtins spelled alike in all three languages, and meaning the DSL op of the same name
_SHARED = _same("dot", "cross", "normalize", "length", "abs", "sign", "min", "max", "clamp", "step", "smoothstep",
                "sqrt", "pow", "exp2", "log2", "sin", "cos", "floor", "reflect",
                # issue 10 point 5
                "exp", "log", "tan", "asin", "acos", "trunc", "ceil", "transpose", "determinant")
# spelled alike in HLSL and WGSL (GLSL: atan with two arguments, roundEven, outerProduct, inverse)
_HLSL_WGSL = {"atan": (("atan", ()),), "atan2": (("atan2", ()),), "round": (("round", ()),)}


@dataclass(frozen=True)
class ReaderDialect:
    """One C-like language as the reader knows it. A builtin maps to candidates (op, order): op
    operand i is call argument order[i] (empty: in order); the first candidate whose DSL type
    rule accepts the arguments is the meaning (GLSL's mix with a bool vector is a select)."""

    name: str
    grammar: str
    types: Mapping[str, Type]
    builtins: Mapping[str, tuple[tuple[str, tuple[int, ...]], ...]]
    # (call or method name, argument count) -> (op, index of the texture argument or None for a
    # method of the texture, index of the coordinate, indices of the bias, level or gradients, index
    # of a depth comparison's reference where it is an argument apart from the coordinate, or None);
    # a method's indices count its receiver as argument 0
    texture_calls: Mapping[tuple[str, int], tuple[str, int | None, int, tuple[int, ...], int | None]]
    # how the dialect spells a constant texel offset's int vector (GLSL ivec2(1, -2)); a call with
    # one is read as the call without it (GLSL's ...Offset names lose the suffix), with the offset
    offset_vectors: frozenset = frozenset()
    matrix_constructor_by_rows: bool = False  # HLSL fills float3x3(...) row by row
    aggregate_equality: bool = False  # GLSL: `==` of two vectors is one bool (all components equal)
    implicit_truncation: bool = False  # HLSL: `float3 x = float4_value;` keeps the first components
    cast_widens: bool = False  # HLSL: `(float3)x` widens a scalar
    index_reads_rows: bool = False  # HLSL: m[i] is row i of a matrix (GLSL and WGSL: column i)


GLSL = ReaderDialect(
    name="glsl", grammar="glsl.lark",
    types={"float": FLOAT, "vec2": VEC2, "vec3": VEC3, "vec4": VEC4, "bool": BOOL, "bvec2": BVEC2, "bvec3": BVEC3,
           "bvec4": BVEC4, "mat3": MAT3, "mat4": MAT4, "sampler2D": TEXTURE2D, "samplerCube": TEXTURE_CUBE,
           "sampler3D": TEXTURE3D, "sampler2DArray": TEXTURE2D_ARRAY, "sampler2DShadow": TEXTURE2D_SHADOW},
    builtins={**_SHARED, "inversesqrt": (("rsqrt", ()),), "fract": (("fract", ()),),
              "mix": (("mix", ()), ("select", (2, 1, 0))), "dFdx": (("dfdx", ()),), "dFdy": (("dfdy", ()),),
              "lessThan": (("lt", ()),), "lessThanEqual": (("le", ()),), "greaterThan": (("gt", ()),),
              "greaterThanEqual": (("ge", ()),), "equal": (("eq", ()),), "notEqual": (("ne", ()),),
              "atan": (("atan", ()), ("atan2", ())), "mod": (("mod", ()),), "fma": (("fma", ()),),
              "roundEven": (("round", ()),), "inverse": (("inverse", ()),), "outerProduct": (("outer", ()),)},
    texture_calls={("texture", 2): ("sample", 0, 1, (), None), ("texture", 3): ("sample_bias", 0, 1, (2,), None),
                   ("textureLod", 3): ("sample_lod", 0, 1, (2,), None),
                   ("textureGrad", 4): ("sample_grad", 0, 1, (2, 3), None)},
    offset_vectors=frozenset({"ivec2", "ivec3"}),
    aggregate_equality=True,
)

HLSL = ReaderDialect(
    name="hlsl", grammar="hlsl.lark",
    types={"float": FLOAT, "float2": VEC2, "float3": VEC3, "float4": VEC4, "bool": BOOL, "bool2": BVEC2,
           "bool3": BVEC3, "bool4": BVEC4, "float3x3": MAT3, "float4x4": MAT4, "Texture2D": TEXTURE2D,
           "TextureCube": TEXTURE_CUBE, "Texture3D": TEXTURE3D, "Texture2DArray": TEXTURE2D_ARRAY,
           "Texture2D<float>": TEXTURE2D_SHADOW, "SamplerState": SAMPLER, "SamplerComparisonState": SAMPLER},
    builtins={**_SHARED, "rsqrt": (("rsqrt", ()),), "frac": (("fract", ()),), "lerp": (("mix", ()),),
              "saturate": (("saturate", ()),), "rcp": (("rcp", ()),), "ddx": (("dfdx", ()),),
              "ddy": (("dfdy", ()),), "mul": (("matmul", ()),), **_HLSL_WGSL, "mad": (("fma", ()),)},
    texture_calls={("Sample", 2): ("sample", None, 2, (), None), ("SampleBias", 3): ("sample_bias", None, 2, (3,), None),
                   ("SampleLevel", 3): ("sample_lod", None, 2, (3,), None),
                   ("SampleGrad", 4): ("sample_grad", None, 2, (3, 4), None),
                   ("SampleCmp", 3): ("sample", None, 2, (), 3), ("SampleCmpLevelZero", 3): ("sample", None, 2, (), 3)},
    offset_vectors=frozenset({"int2", "int3"}),
    matrix_constructor_by_rows=True, implicit_truncation=True, cast_widens=True, index_reads_rows=True,
)

WGSL = ReaderDialect(
    name="wgsl", grammar="wgsl.lark",
    types={"f32": FLOAT, "vec2<f32>": VEC2, "vec3<f32>": VEC3, "vec4<f32>": VEC4, "bool": BOOL,
           "vec2<bool>": BVEC2, "vec3<bool>": BVEC3, "vec4<bool>": BVEC4, "mat3x3<f32>": MAT3, "mat4x4<f32>": MAT4,
           "texture_2d<f32>": TEXTURE2D, "texture_cube<f32>": TEXTURE_CUBE, "texture_3d<f32>": TEXTURE3D,
           "texture_2d_array<f32>": TEXTURE2D_ARRAY, "texture_depth_2d": TEXTURE2D_SHADOW, "sampler": SAMPLER,
           "sampler_comparison": SAMPLER},
    builtins={**_SHARED, "inverseSqrt": (("rsqrt", ()),), "fract": (("fract", ()),), "mix": (("mix", ()),),
              "saturate": (("saturate", ()),), "select": (("select", (2, 1, 0)),), "dpdx": (("dfdx", ()),),
              "dpdy": (("dfdy", ()),), **_HLSL_WGSL, "fma": (("fma", ()),), "i32": (("to_int", ()),)},
    texture_calls={("textureSample", 3): ("sample", 0, 2, (), None),
                   ("textureSampleBias", 4): ("sample_bias", 0, 2, (3,), None),
                   ("textureSampleLevel", 4): ("sample_lod", 0, 2, (3,), None),
                   ("textureSampleGrad", 5): ("sample_grad", 0, 2, (3, 4), None),
                   ("textureSampleCompare", 4): ("sample", 0, 2, (), 3),
                   ("textureSampleCompareLevel", 4): ("sample", 0, 2, (), 3),
                   # a 2D array's layer is an argument of its own, after the coordinate
                   ("textureSample", 4): ("sample", 0, 2, (), 3), ("textureSampleBias", 5): ("sample_bias", 0, 2, (4,), 3),
                   ("textureSampleLevel", 5): ("sample_lod", 0, 2, (4,), 3),
                   ("textureSampleGrad", 6): ("sample_grad", 0, 2, (4, 5), 3)},
    offset_vectors=frozenset({"vec2<i32>", "vec3<i32>"}),
)

DIALECTS = {d.name: d for d in (GLSL, HLSL, WGSL)}


@lru_cache(maxsize=None)
def parser(dialect: str) -> Lark:
    return Lark.open(str(_GRAMMARS / DIALECTS[dialect].grammar), parser="lalr", propagate_positions=True,
                     maybe_placeholders=True)


def _kind(tree: Tree) -> str:
    """A rule's own name: rules imported from common.lark arrive as `common__add`."""
    return str(tree.data).rsplit("__", 1)[-1]


def _line(tree) -> int | str:
    meta = getattr(tree, "meta", None)
    return getattr(meta, "line", None) or getattr(tree, "line", None) or "?"


@lru_cache(maxsize=256)
def parse(dialect: str, text: str, filename: str = "<text>") -> Tree:
    try:
        return parser(dialect).parse(text)
    except LarkError as err:
        line = getattr(err, "line", "?")
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ReadbackError(f"{filename}:{line}: cannot read {dialect}: {first}") from None


# ----- the module: declarations as the text states them ---------------------------------------------

@dataclass
class Declaration:
    name: str
    type_name: str
    keys: dict[str, Any] = field(default_factory=dict)  # location, semantic, register, packoffset, binding...


@dataclass
class Function:
    name: str
    return_type: str
    parameter: Declaration | None
    statements: list[Tree]
    line: int
    extra_parameters: list = field(default_factory=list)  # Declarations of builtin inputs (front facing)


@dataclass
class Module:
    dialect: str
    globals: dict[str, list[Declaration]] = field(default_factory=dict)  # role -> declarations
    structs: dict[str, list[Declaration]] = field(default_factory=dict)
    functions: dict[str, Function] = field(default_factory=dict)

    def add(self, role: str, decl: Declaration) -> None:
        self.globals.setdefault(role, []).append(decl)

    def find(self, role: str, where: str, **keys) -> Declaration:
        for decl in self.globals.get(role, []):
            if all(decl.keys.get(k) == v for k, v in keys.items()):
                return decl
        raise ReadbackError(f"{where}: the text declares no {role} with {_keys_text(keys)}")


def _keys_text(keys: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} {v}" for k, v in keys.items())


def _type_text(tree) -> str:
    return str(tree.children[0]) if isinstance(tree, Tree) else str(tree)


def read_module(dialect: str, text: str, filename: str) -> Module:
    tree = parse(dialect, text, filename)
    module = Module(dialect)
    for item in tree.children:
        if not isinstance(item, Tree):
            continue
        kind = _kind(item)
        if dialect == "glsl":
            _glsl_global(module, item, kind)
        elif dialect == "hlsl":
            _hlsl_item(module, item, kind)
        else:
            _wgsl_item(module, item, kind)
    return module


def _glsl_global(module: Module, item: Tree, kind: str) -> None:
    if kind == "function":
        name = str(item.children[0])
        module.functions[name] = Function(name, "void", None, list(item.children[1:]), _line(item))
        return
    location, type_name, name = item.children if kind != "uniform" else (None, *item.children)
    keys = {"location": int(location.children[0])} if location is not None else {}
    role = {"input": "in", "output": "out", "uniform": "uniform"}[kind]
    if role == "uniform" and GLSL.types.get(str(type_name), FLOAT).is_texture:
        role = "texture"
    module.add(role, Declaration(str(name), str(type_name), keys))


def _hlsl_item(module: Module, item: Tree, kind: str) -> None:
    if kind == "cbuffer":
        name, register = item.children[0], item.children[1]
        for constant in item.children[2:]:
            layout, type_name, cname, pack = constant.children
            module.add("constant", Declaration(str(cname), str(type_name), {
                "cbuffer": str(name), "register": str(register.children[0]), "packoffset": str(pack),
                "layout": str(layout) if layout is not None else "column_major"}))
    elif kind in ("texture", "sampler"):
        type_name, name, register = item.children
        module.add(kind, Declaration(str(name), str(type_name), {"register": str(register.children[0])}))
    elif kind == "struct":
        name = str(item.children[0])
        module.structs[name] = [Declaration(str(f.children[1]), str(f.children[0]), {"semantic": str(f.children[2])})
                                for f in item.children[1:]]
    elif kind == "function":
        return_type, name, parameter = item.children[:3]
        param = (Declaration(str(parameter.children[1]), str(parameter.children[0]))
                 if parameter is not None else None)
        rest = list(item.children[3:])
        extra = [Declaration(str(p.children[1]), str(p.children[0]), {"semantic": str(p.children[2])})
                 for p in rest if _kind(p) == "extra_parameter"]
        module.functions[str(name)] = Function(str(name), str(return_type), param,
                                               [s for s in rest if _kind(s) != "extra_parameter"], _line(item), extra)


def _wgsl_attributes(children) -> dict[str, Any]:
    keys: dict[str, Any] = {}
    for a in children:
        if isinstance(a, Tree) and _kind(a) == "attribute":
            word, value = a.children
            if value is None:
                keys[str(word)] = True
            else:
                keys[str(word)] = int(value) if value.type == "INT" else str(value)
    return keys


def _wgsl_item(module: Module, item: Tree, kind: str) -> None:
    attributes = _wgsl_attributes(item.children)
    rest = [c for c in item.children if not (isinstance(c, Tree) and _kind(c) == "attribute")]
    if kind == "struct":
        name = str(rest[0])
        fields = []
        for f in rest[1:]:
            keys = _wgsl_attributes(f.children)
            fname, ftype = [c for c in f.children if not (isinstance(c, Tree) and _kind(c) == "attribute")]
            fields.append(Declaration(str(fname), _type_text(ftype), keys))
        module.structs[name] = fields
    elif kind in ("uniform", "resource"):
        name, type_ = rest
        type_name = _type_text(type_)
        role = "uniform" if kind == "uniform" else ("sampler" if type_name.startswith("sampler") else "texture")
        module.add(role, Declaration(str(name), type_name, attributes))
    elif kind == "function":
        extra = []
        for p in [c for c in rest if isinstance(c, Tree) and _kind(c) == "extra_parameter"]:
            pname, ptype = [c for c in p.children if not (isinstance(c, Tree) and _kind(c) == "attribute")]
            extra.append(Declaration(str(pname), _type_text(ptype), _wgsl_attributes(p.children)))
        rest = [c for c in rest if not (isinstance(c, Tree) and _kind(c) == "extra_parameter")]
        name, parameter, return_type = rest[:3]
        param = (Declaration(str(parameter.children[0]), _type_text(parameter.children[1]))
                 if parameter is not None else None)
        module.functions[str(name)] = Function(str(name), _type_text(return_type), param, list(rest[3:]),
                                               _line(item), extra)


# ----- values ----------------------------------------------------------------------------------------

@dataclass
class Value:
    type: Type
    c: Any  # components (tuple of arrays or 0-d values); TextureData for a texture; None for a sampler


class Struct(dict):
    """A struct value: field name -> Value."""


def _swizzle_indices(letters: str) -> tuple[int, ...] | None:
    for table in ("xyzw", "rgba"):
        if all(ch in table for ch in letters) and 1 <= len(letters) <= 4:
            return tuple(table.index(ch) for ch in letters)
    return None


class Runner:
    """Runs one entry point's statements over N samples."""

    def __init__(self, dialect: ReaderDialect, module: Module, dtype, n: int, filename: str):
        self.d = dialect
        self.module = module
        self.dtype = dtype
        self.n = n
        self.ctx = Context(dtype, n)
        self.filename = filename

    def fail(self, tree, words: str) -> ReadbackError:
        return ReadbackError(f"{self.filename}:{_line(tree)}: {words}")

    # ---- ops through their rows
    def apply(self, tree, op: str, values: list[Value], attr=None) -> Value:
        try:
            t = infer(op, tuple(v.type for v in values), attr)
        except OpTypeError as err:
            raise self.fail(tree, f"{op}: {err}") from None
        return Value(t, OPS[op].numpy(self.ctx, attr, *[v.c for v in values]))

    def constant(self, t: Type, values) -> Value:
        if t.is_bool:
            return Value(t, tuple(np.bool_(v) for v in values))
        return Value(t, tuple(self.dtype(v) for v in values))

    # ---- expressions
    def expr(self, tree, env: dict) -> Value:
        kind = _kind(tree)
        method = getattr(self, f"e_{kind}", None)
        if method is None:
            raise self.fail(tree, f"the reader does not run `{kind}` expressions")
        return method(tree, env)

    def e_number(self, tree, env):
        return self.constant(FLOAT, (float(tree.children[0]),))

    def e_boolean(self, tree, env):
        return self.constant(BOOL, (str(tree.children[0]) == "true",))

    def e_name(self, tree, env):
        name = str(tree.children[0])
        if name not in env:
            raise self.fail(tree, f"`{name}` is not declared or not bound to an input")
        return env[name]

    def e_parenthesized(self, tree, env):
        return self.expr(tree.children[0], env)

    def e_neg(self, tree, env):
        return self.apply(tree, "neg", [self.expr(tree.children[0], env)])

    def _binary(self, tree, env, op):
        a, b = (self.expr(c, env) for c in tree.children)
        if op == "mul" and (a.type.is_matrix or b.type.is_matrix):
            return self.matrix_product(tree, a, b)
        if op in ("eq", "ne") and self.d.aggregate_equality and not a.type.is_scalar and not b.type.is_scalar:
            each = self.apply(tree, op, [a, b])
            join = np.logical_and.reduce if op == "eq" else np.logical_or.reduce
            return Value(BOOL, (join([np.asarray(c) for c in each.c]),))
        return self.apply(tree, op, [a, b])

    def matrix_product(self, tree, a: Value, b: Value) -> Value:
        if a.type.is_matrix and (b.type.is_vector or b.type.is_matrix):
            return self.apply(tree, "matmul", [a, b])
        if a.type.is_vector and b.type.is_matrix:  # a row vector: v * M is transpose(M) * v
            return self.apply(tree, "matmul", [self.transpose(b), a])
        raise self.fail(tree, f"the reader multiplies a matrix with a vector only, got {a.type} and {b.type}")

    @staticmethod
    def transpose(m: Value) -> Value:
        rows = m.type.shape[0]
        return Value(m.type, tuple(m.c[r * rows + c] for c in range(rows) for r in range(rows)))

    def e_add(self, tree, env): return self._binary(tree, env, "add")
    def e_sub(self, tree, env): return self._binary(tree, env, "sub")
    def e_mul(self, tree, env): return self._binary(tree, env, "mul")
    def e_div(self, tree, env): return self._binary(tree, env, "div")
    def e_lt(self, tree, env): return self._binary(tree, env, "lt")
    def e_le(self, tree, env): return self._binary(tree, env, "le")
    def e_gt(self, tree, env): return self._binary(tree, env, "gt")
    def e_ge(self, tree, env): return self._binary(tree, env, "ge")
    def e_eq(self, tree, env): return self._binary(tree, env, "eq")
    def e_ne(self, tree, env): return self._binary(tree, env, "ne")

    def e_ternary(self, tree, env):
        cond, a, b = (self.expr(c, env) for c in tree.children)
        return self.apply(tree, "select", [cond, a, b])

    def e_cast(self, tree, env):
        spelled = str(tree.children[0])[1:-1]
        value = self.expr(tree.children[1], env)
        return self.convert(tree, self.type_of(tree, spelled), value, "cast")

    def e_member(self, tree, env):
        base, name = tree.children
        value = self.expr(base, env)
        name = str(name)
        if isinstance(value, Struct):
            if name not in value:
                raise self.fail(tree, f"member `{name}` is not set")
            return value[name]
        indices = _swizzle_indices(name)
        if indices is None:
            raise self.fail(tree, f"`.{name}` is neither a member nor a swizzle")
        return self.apply(tree, "swizzle", [value], indices)

    def e_index(self, tree, env):
        base, index = tree.children
        value = self.expr(base, env)
        i = int(index)
        if value.type.is_matrix:
            if self.d.index_reads_rows:  # HLSL: row i, which is column i of the transpose
                value = self.apply(tree, "transpose", [value])
            return self.apply(tree, "column", [value], i)
        return self.apply(tree, "swizzle", [value], (i,))

    def arguments(self, tree, env) -> list[Value]:
        if tree is None or (not tree.children) or tree.children == [None]:
            return []
        return [self.expr(c, env) for c in tree.children]

    def e_call(self, tree, env):
        callee, args_tree = tree.children
        name = str(callee)
        if name in self.d.offset_vectors:
            return Offset(self.offset(tree, args_tree))
        args = self.arguments(args_tree, env)
        args, offset = self.without_offset(args)
        if offset is not None and self.d.name == "glsl":
            name = name.removesuffix("Offset")
        if name in self.d.types:
            return self.construct(tree, self.d.types[name], args)
        texture = self.d.texture_calls.get((name, len(args)))
        if texture is not None and texture[1] is not None:
            return self.sample(tree, texture, args, args[texture[1]], offset)
        if offset is not None:
            raise self.fail(tree, f"`{name}` takes no texel offset")
        if name not in self.d.builtins:
            raise self.fail(tree, f"`{name}` is not a builtin the {self.d.name} reader knows")
        if name == "mul" and self.d.name == "hlsl":
            return self.matrix_product(tree, *args)
        tried = []
        for op, order in self.d.builtins[name]:
            operands = [args[i] for i in order] if order else args
            try:
                infer(op, tuple(v.type for v in operands))
            except (OpTypeError, IndexError) as err:
                tried.append(f"{op}: {err}")
                continue
            return self.apply(tree, op, operands)
        raise self.fail(tree, f"{name}({', '.join(v.type.name for v in args)}): " + "; ".join(tried))

    def e_method(self, tree, env):
        receiver, name, args_tree = tree.children
        texture = self.expr(receiver, env)
        args, offset = self.without_offset(self.arguments(args_tree, env))
        spec = self.d.texture_calls.get((str(name), len(args)))
        if spec is None or spec[1] is not None:
            raise self.fail(tree, f"method `{name}` with {len(args)} arguments is not a texture call the reader knows")
        return self.sample(tree, spec, [texture, *args], texture, offset)

    def offset(self, tree, args_tree) -> tuple[int, ...]:
        """A texel offset's components: integer literals, each perhaps negated."""
        parts = [] if args_tree is None or args_tree.children == [None] else args_tree.children
        values = []
        for part in parts:
            sign = 1
            while _kind(part) == "neg":
                sign, part = -sign, part.children[0]
            if _kind(part) != "number" or not str(part.children[0]).isdigit():
                raise self.fail(tree, "a texel offset is a vector of integer literals here")
            values.append(sign * int(str(part.children[0])))
        return tuple(values)

    @staticmethod
    def without_offset(args: list) -> tuple[list, tuple[int, ...] | None]:
        offsets = [a for a in args if isinstance(a, Offset)]
        return [a for a in args if not isinstance(a, Offset)], (offsets[0].components if offsets else None)

    def sample(self, tree, spec, args: list[Value], texture: Value, offset=None) -> Value:
        op, _tex, coordinate, extras, reference = spec
        if not texture.type.is_texture:
            raise self.fail(tree, f"{op}: the first argument is a {texture.type}, not a texture")
        coord = args[coordinate]
        if reference is not None:  # a comparison's reference or WGSL's array layer, apart: the DSL's third component
            coord = Value(like(FLOAT, coord.type.size + 1), coord.c + args[reference].c)
        operands = [texture, coord] + [args[i] for i in extras]
        return self.apply(tree, op, operands, offset)

    # ---- constructors and conversions
    def type_of(self, tree, spelled: str) -> Type:
        if spelled not in self.d.types:
            raise self.fail(tree, f"`{spelled}` is not a {self.d.name} type the reader knows")
        return self.d.types[spelled]

    def construct(self, tree, t: Type, args: list[Value]) -> Value:
        if len(args) == 1 and args[0].type.is_scalar and not t.is_scalar and not t.is_matrix:
            if args[0].type.scalar != t.scalar:
                raise self.fail(tree, f"{t}({args[0].type}) converts between bool and float, which shadeonce never writes")
            return Value(t, args[0].c * t.size)
        if t.is_matrix and len(args) == t.shape[0] and all(a.type.is_vector for a in args):
            return self.apply(tree, "rows" if self.d.matrix_constructor_by_rows else "columns", args)
        if t == MAT3 and len(args) == 1 and args[0].type == MAT4:  # GLSL's mat3(m): the upper-left 3x3
            return self.apply(tree, "mat3_of", args)
        if t.is_matrix:
            if len(args) != t.size or not all(a.type == FLOAT for a in args):
                raise self.fail(tree, f"a {t} is built from {t.size} floats here")
            comps = [a.c[0] for a in args]
            if self.d.matrix_constructor_by_rows:
                rows = t.shape[0]
                comps = [comps[r * rows + c] for c in range(rows) for r in range(rows)]
            return Value(t, tuple(comps))
        if t.is_bool:
            comps = tuple(c for a in args for c in a.c)
            if not all(a.type.is_bool for a in args) or len(comps) != t.size:
                raise self.fail(tree, f"{t} built from ({', '.join(a.type.name for a in args)})")
            return Value(t, comps)
        if len(args) == 1 and args[0].type == t:
            return args[0]
        value = self.apply(tree, "construct", args)
        if value.type != t:
            raise self.fail(tree, f"{t} built from ({', '.join(a.type.name for a in args)}) is a {value.type}")
        return value

    def convert(self, tree, t: Type, value: Value, how: str) -> Value:
        """A value stored to a declaration of type t (or cast to it)."""
        if value.type == t:
            return value
        if how == "cast" and (value.type, t) == (MAT4, MAT3):  # HLSL's (float3x3)m: the upper-left 3x3
            return self.apply(tree, "mat3_of", [value])
        if value.type.is_scalar and (t.is_vector or t.is_scalar) and (how == "cast" and self.d.cast_widens
                                                                      or self.d.implicit_truncation):
            if value.type.scalar != t.scalar:
                raise self.fail(tree, f"{how}: {value.type} to {t} converts between bool and float")
            return Value(t, value.c * t.size)
        if (self.d.implicit_truncation and value.type.is_vector and (t.is_vector or t.is_scalar)
                and value.type.size > t.size and value.type.scalar == t.scalar):
            return Value(t, value.c[:t.size])
        raise self.fail(tree, f"{how}: a {value.type} where the text declares {t}")

    # ---- statements
    def run(self, function: Function, env: dict) -> Value | Struct | None:
        for stmt in function.statements:
            kind = _kind(stmt)
            if kind == "local":
                type_name, name, value = stmt.children
                env[str(name)] = self.convert(stmt, self.type_of(stmt, str(type_name)), self.expr(value, env),
                                              f"`{name}`")
            elif kind == "let":
                name, value = stmt.children
                env[str(name)] = self.expr(value, env)
            elif kind in ("declare", "var"):
                name = str(stmt.children[1] if kind == "declare" else stmt.children[0])
                struct = _type_text(stmt.children[0] if kind == "declare" else stmt.children[1])
                if struct not in self.module.structs:
                    raise self.fail(stmt, f"`{name}` is declared without a value and is not a struct")
                env[name] = Struct(_struct_type=struct)
            elif kind == "assign":
                self.store(stmt, stmt.children[0], self.expr(stmt.children[1], env), env)
            elif kind == "return":
                return self.expr(stmt.children[0], env)
            else:
                raise self.fail(stmt, f"the reader does not run `{kind}` statements")
        return None

    def store(self, stmt, target, value: Value, env: dict) -> None:
        kind = _kind(target)
        if kind == "name":
            name = str(target.children[0])
            declared = self.module_types.get(name)
            env[name] = self.convert(stmt, declared, value, f"`{name}`") if declared is not None else value
            return
        if kind == "member" and _kind(target.children[0]) == "name":
            base = str(target.children[0].children[0])
            struct = env.get(base)
            if isinstance(struct, Struct):
                fname = str(target.children[1])
                fields = {f.name: f for f in self.module.structs[struct["_struct_type"]]}
                if fname not in fields:
                    raise self.fail(stmt, f"struct {struct['_struct_type']} has no member `{fname}`")
                struct[fname] = self.convert(stmt, self.type_of(stmt, fields[fname].type_name), value, f"`{base}.{fname}`")
                return
        raise self.fail(stmt, "the reader stores to a variable or a struct member only (no swizzled stores)")

    module_types: dict[str, Type] = {}


# ----- binding inputs and outputs as a host would ----------------------------------------------------

def _components(name: str, t: Type, value, n: int, dtype, role: str):
    arr = np.asarray(value)
    if role == "builtin" and t.is_bool:  # front_facing, per sample
        return (np.broadcast_to(arr.astype(bool).reshape(-1), (n,)).copy(),)
    if role in ("varying", "attribute", "builtin"):
        if arr.shape not in ((n, t.size),) + (((n,),) if t.size == 1 else ()):
            raise ReadbackError(f"input {name}: a {role} {t.name} takes shape ({n}, {t.size}), got {arr.shape}")
        arr = arr.reshape(n, t.size)
        return tuple(np.ascontiguousarray(arr[:, i], dtype=dtype) for i in range(t.size))
    if arr.shape != t.shape:
        raise ReadbackError(f"input {name}: a uniform {t.name} takes shape {t.shape}, got {arr.shape}")
    if t.is_matrix:
        return tuple(dtype(x) for x in np.asarray(arr, dtype=np.float64).T.reshape(-1))  # column-major
    return tuple(dtype(x) for x in arr.reshape(-1))


def _sample_count(bindings: Mapping, inputs: Mapping[str, Any]) -> int:
    sizes = {np.asarray(inputs[e["name"]]).shape[0] for e in bindings.get("inputs", []) + bindings.get("builtins", [])
             if e["name"] in inputs}
    if len(sizes) > 1:
        raise ReadbackError(f"per-sample inputs disagree on the number of samples: {sorted(sizes)}")
    return sizes.pop() if sizes else 1


def _argc(args) -> int:
    return 0 if args is None or args.children == [None] else len(args.children)


def _without_offset_trees(args, dialect: ReaderDialect) -> list:
    """A call's argument trees, less a texel offset's (Runner.without_offset on the values)."""
    argv = [] if args is None or args.children == [None] else args.children
    return [a for a in argv if not (_kind(a) == "call" and str(a.children[0]) in dialect.offset_vectors)]


def _mipmapped(function: Function, dialect: ReaderDialect) -> set[str]:
    """Names of textures the body samples with a bias or a level: they get mip chains, as in the interpreter."""
    names = set()
    for stmt in function.statements:
        for sub in stmt.iter_subtrees():
            kind = _kind(sub)
            if kind == "call":
                callee, args = sub.children
                argv = _without_offset_trees(args, dialect)
                named = str(callee).removesuffix("Offset") if len(argv) < _argc(args) and dialect.name == "glsl" \
                    else str(callee)
                spec = dialect.texture_calls.get((named, len(argv)))
                if spec and spec[0] != "sample" and spec[1] is not None and _kind(argv[spec[1]]) == "name":
                    names.add(str(argv[spec[1]].children[0]))
            elif kind == "method":
                receiver, name, args = sub.children
                argv = _without_offset_trees(args, dialect)
                spec = dialect.texture_calls.get((str(name), len(argv)))
                if spec and spec[0] != "sample" and _kind(receiver) == "name":
                    names.add(str(receiver.children[0]))
    return names


def _entry(module: Module, bindings: Mapping, filename: str) -> Function:
    name = bindings.get("entry_point", "main")
    if name not in module.functions:
        raise ReadbackError(f"{filename}: no function {name}")
    return module.functions[name]


def evaluate(dialect_name: str, text: str, bindings: Mapping, stage_kind: str, inputs: Mapping[str, Any],
             precision: str = "fp32", filename: str = "<text>", n: int | None = None) -> dict[str, np.ndarray]:
    """Run one stage of emitted text on the IR's inputs (by IR name); returns each output (N, k)."""
    if precision not in DTYPES or precision == "fp16":
        raise ReadbackError(f"precision {precision!r}: the text reader runs fp32 or fp64")
    dialect = DIALECTS[dialect_name]
    dtype = DTYPES[precision]
    module = read_module(dialect_name, text, filename)
    function = _entry(module, bindings, filename)
    n = _sample_count(bindings, inputs) if n is None else n
    runner = Runner(dialect, module, dtype, n, filename)
    mipmapped = _mipmapped(function, dialect)
    expected = [e["name"] for group in ("inputs", "uniforms", "textures") for e in bindings.get(group, [])]
    missing = [k for k in expected if k not in inputs]
    if missing:
        raise ReadbackError(f"{filename} ({stage_kind}): missing inputs {', '.join(missing)}; "
                            f"the stage reads {', '.join(expected)}")

    def value(entry, role):
        name = entry["name"]
        if role == "texture":
            state = entry.get("sampler_state", {})
            texture = texture_for(entry, inputs[name], bool(state.get("mipmaps")) and state.get("filter") != "default")
            return Value(texture_type(texture.kind), texture)
        t = _dsl_type(entry["type"])
        return Value(t, _components(name, t, inputs[name], n, dtype, role))

    env: dict[str, Any] = {}
    binder = {"glsl": _bind_glsl, "hlsl": _bind_hlsl, "wgsl": _bind_wgsl}[dialect_name]
    parameter = binder(module, function, bindings, value, env, runner, filename)
    for name, decl_value in list(env.items()):
        if isinstance(decl_value, Value) and isinstance(decl_value.c, TextureData) and name in mipmapped:
            entry = next(e for e in bindings["textures"] if e["name"] == decl_value.c.name)
            env[name] = Value(decl_value.type, texture_for(entry, inputs[entry["name"]], True))
    if parameter is not None:
        env[parameter[0]] = parameter[1]
    for entry in bindings.get("builtins", []):  # HLSL's and WGSL's front-facing parameter
        if any(p.name == entry["final_name"] for p in function.extra_parameters):
            env[entry["final_name"]] = value(entry, "builtin")
    runner.module_types = {d.name: runner.type_of(None, d.type_name)
                           for d in module.globals.get("out", []) if d.type_name in dialect.types}
    runner.module_types["gl_Position"] = VEC4
    with np.errstate(all="ignore"):
        returned = runner.run(function, env)
    outputs = {}
    for entry in bindings.get("outputs", []):
        out = _output(module, function, entry, env, returned, filename)
        outputs[entry["name"]] = _as_array(out, n, dtype)
    return outputs


def _dsl_type(name: str) -> Type:
    from dsl.types import BY_NAME

    return BY_NAME[name]


def _as_array(value: Value, n: int, dtype) -> np.ndarray:
    array = np.empty((n, len(value.c)), dtype=dtype)
    for i, c in enumerate(value.c):
        array[:, i] = c
    return array


def _check_type(runner: Runner, decl: Declaration, entry: Mapping, filename: str) -> None:
    declared = runner.type_of(None, decl.type_name)
    if declared.name != entry["type"]:
        raise ReadbackError(f"{filename}: {decl.name} is declared {decl.type_name}, but binds {entry['name']}, "
                            f"a {entry['type']}")


def _bind_glsl(module, function, bindings, value, env, runner, filename):
    for entry in bindings.get("inputs", []):
        keys = {"location": entry["location"]} if entry["role"] == "attribute" else {}
        decl = (module.find("in", filename, **keys) if keys else
                next((d for d in module.globals.get("in", []) if d.name == entry["final_name"]), None))
        if decl is None:
            raise ReadbackError(f"{filename}: no `in` declaration named {entry['final_name']}")
        _check_type(runner, decl, entry, filename)
        env[decl.name] = value(entry, entry["role"])
    for entry in bindings.get("uniforms", []):
        decl = next((d for d in module.globals.get("uniform", []) if d.name == entry["final_name"]), None)
        if decl is None:
            raise ReadbackError(f"{filename}: no uniform named {entry['final_name']}")
        _check_type(runner, decl, entry, filename)
        env[decl.name] = value(entry, "uniform")
    for entry in bindings.get("textures", []):
        decl = next((d for d in module.globals.get("texture", []) if d.name == entry["final_name"]), None)
        if decl is None:
            raise ReadbackError(f"{filename}: no sampler2D named {entry['final_name']}")
        env[decl.name] = value(entry, "texture")
    for entry in bindings.get("builtins", []):  # gl_FragCoord, gl_FrontFacing
        env[entry["final_name"]] = value(entry, "builtin")
    return None


def _bind_struct_parameter(module, function, bindings, value, runner, filename, key):
    if function.parameter is None:
        return None
    fields = module.structs.get(function.parameter.type_name)
    if fields is None:
        raise ReadbackError(f"{filename}: {function.name} takes a {function.parameter.type_name}, which is no struct")
    struct = Struct(_struct_type=function.parameter.type_name)
    for entry in bindings.get("inputs", []):
        decl = next((f for f in fields if f.keys.get(key) == entry[key]), None)
        if decl is None:
            raise ReadbackError(f"{filename}: struct {function.parameter.type_name} has no member with {key} "
                                f"{entry[key]} (for {entry['name']})")
        _check_type(runner, decl, entry, filename)
        struct[decl.name] = value(entry, entry["role"])
    for entry in bindings.get("builtins", []):  # f.frag_coord as so_in.so_position; others are parameters
        base, _, member = entry["final_name"].partition(".")
        if base == function.parameter.name and member:
            struct[member] = value(entry, "builtin")
        elif not any(p.name == entry["final_name"] for p in function.extra_parameters):
            raise ReadbackError(f"{filename}: {function.name} has no parameter {entry['final_name']} "
                                f"(for {entry['name']})")
    return function.parameter.name, struct


def _bind_hlsl(module, function, bindings, value, env, runner, filename):
    for entry in bindings.get("uniforms", []):
        decl = module.find("constant", filename, register=entry["register"], packoffset=entry["packoffset"])
        _check_type(runner, decl, entry, filename)
        v = value(entry, "uniform")
        if v.type.is_matrix and decl.keys["layout"] == "row_major":  # the uploaded columns read as rows
            v = Runner.transpose(v)
        env[decl.name] = v
    for entry in bindings.get("textures", []):
        decl = module.find("texture", filename, register=entry["register"])
        env[decl.name] = value(entry, "texture")
        sampler = module.find("sampler", filename, register=entry["sampler_register"])
        env[sampler.name] = Value(SAMPLER, None)
    return _bind_struct_parameter(module, function, bindings, value, runner, filename, "semantic")


def _bind_wgsl(module, function, bindings, value, env, runner, filename):
    for entry in bindings.get("uniforms", []):
        decl = module.find("uniform", filename, group=entry["group"], binding=entry["binding"])
        struct = env.setdefault(decl.name, Struct(_struct_type=decl.type_name))
        fields = module.structs.get(decl.type_name, [])
        member = next((f for f in fields if f.name == entry["final_name"]), None)
        if member is None:
            raise ReadbackError(f"{filename}: struct {decl.type_name} has no member {entry['final_name']}")
        _check_type(runner, member, entry, filename)
        struct[member.name] = value(entry, "uniform")
    for entry in bindings.get("textures", []):
        decl = module.find("texture", filename, group=entry["group"], binding=entry["binding"])
        env[decl.name] = value(entry, "texture")
        sampler = module.find("sampler", filename, group=entry["group"], binding=entry["sampler_binding"])
        env[sampler.name] = Value(SAMPLER, None)
    return _bind_struct_parameter(module, function, bindings, value, runner, filename, "location")


def _output(module: Module, function: Function, entry: Mapping, env: dict, returned, filename: str) -> Value:
    where = f"{filename} ({function.name})"
    if module.dialect == "glsl":
        if entry["role"] == "position":
            name = "gl_Position"
        elif entry["role"] == "color":
            name = module.find("out", where, location=entry["location"]).name
        else:
            name = entry["final_name"]
        if name not in env or not isinstance(env[name], Value):
            raise ReadbackError(f"{where}: output {name} is never written")
        return env[name]
    if not isinstance(returned, Struct):
        raise ReadbackError(f"{where}: the entry point returns no struct")
    fields = module.structs[returned["_struct_type"]]
    if module.dialect == "hlsl":
        decl = next((f for f in fields if f.keys.get("semantic") == entry["binding"] or
                     f.keys.get("semantic") == entry.get("semantic")), None)
    elif entry["role"] == "position":
        decl = next((f for f in fields if f.keys.get("builtin") == "position"), None)
    else:
        decl = next((f for f in fields if f.keys.get("location") == entry.get("location")), None)
    if decl is None:
        raise ReadbackError(f"{where}: the returned struct has no member for output {entry['name']}")
    if decl.name not in returned:
        raise ReadbackError(f"{where}: output {decl.name} is never written")
    return returned[decl.name]


# ----- counts from the parse -----------------------------------------------------------------------

_ARITHMETIC = frozenset({"add", "sub", "mul", "div", "lt", "le", "gt", "ge", "eq", "ne", "ternary"})


def counts(dialect_name: str, text: str, bindings: Mapping, filename: str = "<text>") -> dict[str, int]:
    """ALU and texture operations and temporaries of one entry point, counted on its parse:
    each operator, builtin call and texture call is one; constructors, casts, swizzles, member
    reads and negated literals are free; each declared temporary is one."""
    dialect = DIALECTS[dialect_name]
    module = read_module(dialect_name, text, filename)
    function = _entry(module, bindings, filename)
    alu = tex = temporaries = 0
    for stmt in function.statements:
        if _kind(stmt) in ("local", "let"):
            temporaries += 1
        for sub in stmt.iter_subtrees():
            kind = _kind(sub)
            if kind in _ARITHMETIC:
                alu += 1
            elif kind == "neg":
                alu += 0 if _kind(sub.children[0]) == "number" else 1
            elif kind == "call":
                callee, args = sub.children
                name = str(callee)
                argv = [] if args is None or args.children == [None] else args.children
                if name in dialect.types:
                    continue
                if (name, len(argv)) in dialect.texture_calls:
                    tex += 1
                else:
                    alu += 1
            elif kind == "method":
                tex += 1
    return {"total": alu + tex, "alu": alu, "tex": tex, "temporaries": temporaries}
