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
packoffset, WGSL stage structs by @location and resources by @binding; the rest by name. GLSL's
engine profiles are dialects of the GLSL reader: ES 3.00 (precision qualifiers; a mediump
variable is rounded to fp16 where it is stored, as an implementation may compute it) and 450 for
Vulkan (varyings by location, std140 block members at their std140 offsets, textures and
separate samplers by set and binding).
Parsing also counts the text (ALU, texture ops, temporaries) as a second source of the counts.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from lark import Lark, Tree
from lark.exceptions import LarkError

from dsl.interp import DTYPES, INT_DTYPES, Context, TextureData, uniform_value
from dsl.ops import OPS, OpTypeError, infer
from dsl.types import (BOOL, BVEC2, BVEC3, BVEC4, FLOAT, INT, MAT3, MAT4, TEXTURE2D, TEXTURE2D_ARRAY, TEXTURE2D_SHADOW,
                       TEXTURE3D, TEXTURE_CUBE, UINT, VEC2, VEC3, VEC4, Type, array_type, int_type, like, struct_type,
                       texture_type, uint_type)

from .common import std140_layout, texture_for

_GRAMMARS = Path(__file__).resolve().parent / "grammars"
# the grammars' binary operator rules, each named after the DSL op it means
BINARY_KINDS = frozenset({"add", "sub", "mul", "div", "rem", "lt", "le", "gt", "ge", "eq", "ne", "and", "or", "xor",
                          "shl", "shr"})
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
    # texture size queries, each computed by the texture_size row: (call name, argument count) ->
    # (index of the level argument, or None for level 0; which of texture_size's components the
    # call gives: "size" every one, "dimensions" all but a 2D array's layers, "layers" only those;
    # the scalar kind it gives them in)
    size_queries: Mapping[tuple[str, int], tuple[int | None, str, str]] = field(default_factory=dict)
    # the texture method that writes its size to out-parameters, as a statement (HLSL's GetDimensions)
    size_method: str | None = None
    matrix_constructor_by_rows: bool = False  # HLSL fills float3x3(...) row by row
    aggregate_equality: bool = False  # GLSL: `==` of two vectors is one bool (all components equal)
    implicit_truncation: bool = False  # HLSL: `float3 x = float4_value;` keeps the first components
    cast_widens: bool = False  # HLSL: `(float3)x` widens a scalar
    index_reads_rows: bool = False  # HLSL: m[i] is row i of a matrix (GLSL and WGSL: column i)
    family: str = ""  # the language a profile belongs to (glsl_es, glsl_vk: "glsl"); "": its own name
    # GLSL ES: an implementation may compute a mediump (or lowp) value at fp16; the reader rounds
    # each such variable to fp16 where it is stored, so the text is run as the qualifiers allow
    mediump_rounds: bool = False

    @property
    def language(self) -> str:
        return self.family or self.name


GLSL = ReaderDialect(
    name="glsl", grammar="glsl.lark",
    types={"float": FLOAT, "vec2": VEC2, "vec3": VEC3, "vec4": VEC4, "bool": BOOL, "bvec2": BVEC2, "bvec3": BVEC3,
           "bvec4": BVEC4, "mat3": MAT3, "mat4": MAT4, "sampler2D": TEXTURE2D, "samplerCube": TEXTURE_CUBE,
           "sampler3D": TEXTURE3D, "sampler2DArray": TEXTURE2D_ARRAY, "sampler2DShadow": TEXTURE2D_SHADOW,
           "int": INT, "uint": UINT,
           **{f"ivec{k}": int_type(k) for k in (2, 3, 4)}, **{f"uvec{k}": uint_type(k) for k in (2, 3, 4)}},
    builtins={**_SHARED, "inversesqrt": (("rsqrt", ()),), "fract": (("fract", ()),), "not": (("not", ()),),
              "mix": (("mix", ()), ("select", (2, 1, 0))), "dFdx": (("dfdx", ()),), "dFdy": (("dfdy", ()),),
              "lessThan": (("lt", ()),), "lessThanEqual": (("le", ()),), "greaterThan": (("gt", ()),),
              "greaterThanEqual": (("ge", ()),), "equal": (("eq", ()),), "notEqual": (("ne", ()),),
              "atan": (("atan", ()), ("atan2", ())), "mod": (("mod", ()),), "fma": (("fma", ()),),
              "roundEven": (("round", ()),), "inverse": (("inverse", ()),), "outerProduct": (("outer", ()),)},
    texture_calls={("texture", 2): ("sample", 0, 1, (), None), ("texture", 3): ("sample_bias", 0, 1, (2,), None),
                   ("textureLod", 3): ("sample_lod", 0, 1, (2,), None),
                   ("textureGrad", 4): ("sample_grad", 0, 1, (2, 3), None)},
    offset_vectors=frozenset({"ivec2", "ivec3"}),
    size_queries={("textureSize", 2): (1, "size", "int")},
    aggregate_equality=True,
)

HLSL = ReaderDialect(
    name="hlsl", grammar="hlsl.lark",
    types={"float": FLOAT, "float2": VEC2, "float3": VEC3, "float4": VEC4, "bool": BOOL, "bool2": BVEC2,
           "bool3": BVEC3, "bool4": BVEC4, "float3x3": MAT3, "float4x4": MAT4, "Texture2D": TEXTURE2D,
           "TextureCube": TEXTURE_CUBE, "Texture3D": TEXTURE3D, "Texture2DArray": TEXTURE2D_ARRAY,
           "Texture2D<float>": TEXTURE2D_SHADOW, "SamplerState": SAMPLER, "SamplerComparisonState": SAMPLER,
           "int": INT, "uint": UINT, **{f"int{k}": int_type(k) for k in (2, 3, 4)},
           **{f"uint{k}": uint_type(k) for k in (2, 3, 4)}},
    builtins={**_SHARED, "rsqrt": (("rsqrt", ()),), "frac": (("fract", ()),), "lerp": (("mix", ()),),
              "saturate": (("saturate", ()),), "rcp": (("rcp", ()),), "ddx": (("dfdx", ()),),
              "ddy": (("dfdy", ()),), "mul": (("matmul", ()),), **_HLSL_WGSL, "mad": (("fma", ()),)},
    texture_calls={("Sample", 2): ("sample", None, 2, (), None), ("SampleBias", 3): ("sample_bias", None, 2, (3,), None),
                   ("SampleLevel", 3): ("sample_lod", None, 2, (3,), None),
                   ("SampleGrad", 4): ("sample_grad", None, 2, (3, 4), None),
                   ("SampleCmp", 3): ("sample", None, 2, (), 3), ("SampleCmpLevelZero", 3): ("sample", None, 2, (), 3)},
    offset_vectors=frozenset({"int2", "int3"}),
    size_method="GetDimensions",
    matrix_constructor_by_rows=True, implicit_truncation=True, cast_widens=True, index_reads_rows=True,
)

WGSL = ReaderDialect(
    name="wgsl", grammar="wgsl.lark",
    types={"f32": FLOAT, "vec2<f32>": VEC2, "vec3<f32>": VEC3, "vec4<f32>": VEC4, "bool": BOOL,
           "vec2<bool>": BVEC2, "vec3<bool>": BVEC3, "vec4<bool>": BVEC4, "mat3x3<f32>": MAT3, "mat4x4<f32>": MAT4,
           "texture_2d<f32>": TEXTURE2D, "texture_cube<f32>": TEXTURE_CUBE, "texture_3d<f32>": TEXTURE3D,
           "texture_2d_array<f32>": TEXTURE2D_ARRAY, "texture_depth_2d": TEXTURE2D_SHADOW, "sampler": SAMPLER,
           "sampler_comparison": SAMPLER, "i32": INT, "u32": UINT,
           **{f"vec{k}<i32>": int_type(k) for k in (2, 3, 4)}, **{f"vec{k}<u32>": uint_type(k) for k in (2, 3, 4)}},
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
    # unsigned; a sampled texture's level is optional (level 0), and an array's layers are asked apart
    size_queries={("textureDimensions", 1): (None, "dimensions", "uint"),
                  ("textureDimensions", 2): (1, "dimensions", "uint"),
                  ("textureNumLayers", 1): (None, "layers", "uint")},
)

# the engine profiles of GLSL: one grammar, the binding rules of their own text (ES: varyings by
# name, uniforms by name; Vulkan: std140 blocks and set/binding, read in _bind_glsl)
GLSL_ES = replace(GLSL, name="glsl_es", family="glsl", mediump_rounds=True)
GLSL_ES_HIGHP = replace(GLSL_ES, name="glsl_es_highp")
GLSL_VK = replace(GLSL, name="glsl_vk", family="glsl")
# separate objects: `sampler2D(tex, samp)` pairs a texture2D with a sampler (Runner.construct)
GLSL_VK_SEPARATE = replace(GLSL_VK, name="glsl_vk_separate", types={
    **GLSL.types, "texture2D": TEXTURE2D, "textureCube": TEXTURE_CUBE, "texture3D": TEXTURE3D,
    "texture2DArray": TEXTURE2D_ARRAY, "sampler": SAMPLER, "samplerShadow": SAMPLER})

DIALECTS = {d.name: d for d in (GLSL, HLSL, WGSL, GLSL_ES, GLSL_ES_HIGHP, GLSL_VK, GLSL_VK_SEPARATE)}


@lru_cache(maxsize=None)
def parser(grammar: str) -> Lark:
    return Lark.open(str(_GRAMMARS / grammar), parser="lalr", propagate_positions=True,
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
        tree = parser(DIALECTS[dialect].grammar).parse(text)
    except LarkError as err:
        line = getattr(err, "line", "?")
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise ReadbackError(f"{filename}:{line}: cannot read {dialect}: {first}") from None
    for sub in tree.iter_subtrees():  # a declaration's precision qualifier: kept apart from its children
        qualifier = [c for c in sub.children if getattr(c, "type", None) == "PRECISION"]
        if qualifier and _kind(sub) != "precision":
            sub.children = [c for c in sub.children if c is not qualifier[0]]
            sub.precision = str(qualifier[0])
    return tree


def _precision(tree) -> str | None:
    """The precision qualifier a declaration spells (GLSL ES), or None."""
    return getattr(tree, "precision", None)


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
    parameter: Declaration | None  # an entry point's one parameter (HLSL, WGSL: the stage struct)
    statements: list[Tree]
    line: int
    parameters: list[Declaration] = field(default_factory=list)  # every parameter, in order
    extra_parameters: list = field(default_factory=list)  # Declarations of builtin inputs (front facing)


def _parameters(tree, typed_first: bool) -> tuple[list[Declaration], list[Declaration]]:
    """A function's parameters, `type name` (GLSL, HLSL) or `name: type` (WGSL), and apart from
    them the builtin inputs the pipeline gives (an HLSL semantic, a WGSL attribute)."""
    own: list[Declaration] = []
    extra: list[Declaration] = []
    for p in (tree.children if tree is not None else ()):
        if typed_first:
            type_name, name, semantic = (list(p.children) + [None])[:3]
            if semantic is not None:
                extra.append(Declaration(str(name), str(type_name), {"semantic": str(semantic)}))
            else:
                own.append(Declaration(str(name), str(type_name)))
            continue
        keys = _wgsl_attributes(p.children)
        name, type_ = [c for c in p.children if not (isinstance(c, Tree) and _kind(c) == "attribute")]
        (extra if keys else own).append(Declaration(str(name), _type_text(type_), keys))
    return own, extra


@dataclass
class Module:
    dialect: str
    globals: dict[str, list[Declaration]] = field(default_factory=dict)  # role -> declarations
    structs: dict[str, list[Declaration]] = field(default_factory=dict)
    functions: dict[str, Function] = field(default_factory=dict)
    default_precision: dict[str, str] = field(default_factory=dict)  # `precision highp float;`: type -> qualifier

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
        if DIALECTS[dialect].language == "glsl":
            _glsl_global(module, item, kind)
        elif dialect == "hlsl":
            _hlsl_item(module, item, kind)
        else:
            _wgsl_item(module, item, kind)
    return module


def _length(tree) -> dict:
    """{"length": n} of an array declarator, {} without one."""
    return {"length": int(tree.children[0])} if isinstance(tree, Tree) and _kind(tree) == "length" else {}


def _glsl_global(module: Module, item: Tree, kind: str) -> None:
    if kind == "function":
        return_type, name, parameters = item.children[:3]
        params = _parameters(parameters, True)[0]
        module.functions[str(name)] = Function(str(name), str(return_type), params[0] if params else None,
                                               list(item.children[3:]), _line(item), params)
        return
    if kind == "struct":
        module.structs[str(item.children[0])] = [
            Declaration(str(m.children[1]), str(m.children[0]), _length(m.children[2])) for m in item.children[1:]]
        return
    if kind == "precision":
        module.default_precision[str(item.children[1])] = str(item.children[0])
        return
    if kind == "uniform_block":  # Vulkan: each member a uniform of the block's set and binding
        set_, binding, block = item.children[:3]
        for m in item.children[3:]:
            module.add("uniform", Declaration(str(m.children[1]), str(m.children[0]), {
                "block": str(block), "set": int(set_), "binding": int(binding), **_length(m.children[2])}))
        return
    if kind == "bound_uniform":
        set_, binding, type_name, name = item.children
        t = DIALECTS[module.dialect].types.get(str(type_name), FLOAT)
        role = "texture" if t.is_texture else "sampler" if t == SAMPLER else "uniform"
        module.add(role, Declaration(str(name), str(type_name), {"set": int(set_), "binding": int(binding)}))
        return
    if kind == "uniform":
        type_name, name, length = item.children
        location, keys = None, _length(length)
    else:
        location, _flat, type_name, name = item.children
        keys = {}
    keys.update({"location": int(location.children[0])} if location is not None else {})
    role = {"input": "in", "output": "out", "uniform": "uniform"}[kind]
    if role == "uniform" and DIALECTS[module.dialect].types.get(str(type_name), FLOAT).is_texture:
        role = "texture"
    module.add(role, Declaration(str(name), str(type_name), keys))


def _hlsl_item(module: Module, item: Tree, kind: str) -> None:
    if kind == "cbuffer":
        name, register = item.children[0], item.children[1]
        for constant in item.children[2:]:
            layout, type_name, cname, length, pack = constant.children
            module.add("constant", Declaration(str(cname), str(type_name), {
                "cbuffer": str(name), "register": str(register.children[0]), "packoffset": str(pack),
                "layout": str(layout) if layout is not None else "column_major", **_length(length)}))
    elif kind in ("texture", "sampler"):
        type_name, name, register = item.children
        module.add(kind, Declaration(str(name), str(type_name), {"register": str(register.children[0])}))
    elif kind == "struct":
        name = str(item.children[0])
        module.structs[name] = [Declaration(str(f.children[2]), str(f.children[1]),
                                            {**({"semantic": str(f.children[4])} if f.children[4] is not None else {}),
                                             **_length(f.children[3])})
                                for f in item.children[1:]]
    elif kind == "function":
        return_type, name, parameters = item.children[:3]
        params, extra = _parameters(parameters, True)
        module.functions[str(name)] = Function(str(name), str(return_type), params[0] if params else None,
                                               list(item.children[3:]), _line(item), params, extra)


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
        name, parameters, return_type = rest[:3]
        params, extra = _parameters(parameters, False)
        module.functions[str(name)] = Function(str(name), _type_text(return_type), params[0] if params else None,
                                               list(rest[3:]), _line(item), params, extra)


# ----- values ----------------------------------------------------------------------------------------

@dataclass
class Value:
    type: Type
    c: Any  # components (tuple of arrays or 0-d values); TextureData for a texture; None for a sampler


@dataclass
class OffsetValue(Value):
    """An int vector of literals (`ivec2(1, -1)`): a texel offset where a texture call takes one,
    a value anywhere else."""

    components: tuple = ()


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
        if kind in BINARY_KINDS:
            return self._binary(tree, env, kind)
        method = getattr(self, f"e_{kind}", None)
        if method is None:
            raise self.fail(tree, f"the reader does not run `{kind}` expressions")
        return method(tree, env)

    def e_number(self, tree, env):
        return self.constant(FLOAT, (float(tree.children[0]),))

    def e_integer(self, tree, env):
        return Value(INT, (np.int32(int(tree.children[0])),))

    def e_unsigned(self, tree, env):
        return Value(UINT, (np.uint32(int(str(tree.children[0])[:-1])),))

    def check_index(self, tree, t: Type, index: Value) -> None:
        """An index past the array is undefined in the text's own language (the writer clamps):
        the reader refuses it rather than clamp as the IR does, so a missing clamp shows."""
        i = np.asarray(index.c[0]).astype(np.int64)
        if np.any((i < 0) | (i >= t.length)):
            bad = int(i[(i < 0) | (i >= t.length)].reshape(-1)[0])
            raise self.fail(tree, f"index {bad} is outside {t} (undefined in {self.d.name}; the writer clamps)")

    def e_array_call(self, tree, env):
        spelled, args_tree = tree.children
        element, _, length = str(spelled)[:-1].partition("[")
        t = array_type(self.type_of(tree, element), int(length))
        return self.make_array(tree, t, self.arguments(args_tree, env))

    def make_array(self, tree, t: Type, args: list[Value]) -> Value:
        if len(args) != t.length:
            raise self.fail(tree, f"{t} built from {len(args)} values")
        elements = [self.convert(tree, t.element, a, f"{t} element") for a in args]
        return self.apply(tree, "make_array", elements)

    def make_struct(self, tree, t: Type, args: list[Value]) -> Value:
        if len(args) != len(t.fields):
            raise self.fail(tree, f"{t} built from {len(args)} values; it has {len(t.fields)} fields")
        parts = [self.convert(tree, ft, a, f"{t}.{f}") for a, (f, ft) in zip(args, t.fields)]
        return self.apply(tree, "make_struct", parts, t)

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

    def e_not(self, tree, env):
        return self.apply(tree, "not", [self.expr(tree.children[0], env)])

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
        if value.type.is_struct:
            for position, (f, _) in enumerate(value.type.fields):
                if f == name:
                    return self.apply(tree, "field", [value], (name, position))
            raise self.fail(tree, f"struct {value.type} has no field `{name}`")
        indices = _swizzle_indices(name)
        if indices is None:
            raise self.fail(tree, f"`.{name}` is neither a member nor a swizzle")
        return self.apply(tree, "swizzle", [value], indices)

    def e_index(self, tree, env):
        base, index = tree.children
        value = self.expr(base, env)
        if value.type.is_array:  # an element, by any int
            element = self.expr(index, env)
            self.check_index(tree, value.type, element)
            return self.apply(tree, "index", [value, element])
        if _kind(index) != "integer":
            raise self.fail(tree, f"a {value.type} is indexed by an integer literal here")
        i = int(index.children[0])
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
        if name in self.d.offset_vectors and self.literal_parts(args_tree):
            # ivec2(1, -1): a texture call's texel offset, or an int vector like any other
            value = self.construct(tree, self.d.types[name], self.arguments(args_tree, env))
            return OffsetValue(value.type, value.c, self.offset(tree, args_tree))
        args = self.arguments(args_tree, env)
        stripped, offset = self.without_offset(args)
        sampled = name.removesuffix("Offset") if offset is not None and self.d.language == "glsl" else name
        if offset is not None and (sampled, len(stripped)) in self.d.texture_calls:
            args, name = stripped, sampled
        else:
            offset = None
        if name in self.d.types:
            return self.construct(tree, self.d.types[name], args)
        if name in self.module.structs:
            return self.make_struct(tree, self.type_of(tree, name), args)
        if name.startswith("array<"):
            return self.make_array(tree, self.type_of(tree, name), args)
        query = self.d.size_queries.get((name, len(args)))
        if query is not None and offset is None:
            level, components, scalar = query
            return self.size_query(tree, name, args[0], None if level is None else args[level], components, scalar)
        texture = self.d.texture_calls.get((name, len(args)))
        if texture is not None and texture[1] is not None:
            return self.sample(tree, texture, args, args[texture[1]], offset)
        if offset is not None:
            raise self.fail(tree, f"`{name}` takes no texel offset")
        if name in self.module.functions:
            return self.call_function(tree, self.module.functions[name], args)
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

    def texture_size(self, tree, texture: Value, level: Value | None) -> Value:
        """The texture_size row's value for a query of the text: level 0 where it names none, an
        unsigned level (HLSL's MipLevel, WGSL's u32) as the row's int."""
        if not texture.type.is_texture:
            raise self.fail(tree, f"a texture size query of a {texture.type}, not a texture")
        if level is None:
            level = Value(INT, (np.int32(0),))
        elif level.type == UINT:
            level = self.apply(tree, "to_int", [level])
        return self.apply(tree, "texture_size", [texture, level])

    def size_query(self, tree, name: str, texture: Value, level: Value | None, components: str,
                   scalar: str) -> Value:
        size = self.texture_size(tree, texture, level)
        array = texture.type == TEXTURE2D_ARRAY
        if components == "layers" and not array:
            raise self.fail(tree, f"`{name}` asks an array's layers, and {texture.type} has none")
        picks = {"size": range(size.type.size), "dimensions": range(2 if array else size.type.size),
                 "layers": (2,)}[components]
        value = size if len(picks) == size.type.size else self.apply(tree, "swizzle", [size], tuple(picks))
        return value if value.type.scalar == scalar else self.apply(tree, f"to_{scalar}", [value])

    def out_call(self, stmt, call, env: dict) -> None:
        """A call whose results are its out-parameters, HLSL's
        `texture.GetDimensions([level,] width, height[, depth or layers][, levels])`: the level's
        sizes go to uint variables; NumberOfLevels is no value of texture_size, so its variable is
        dropped, and a read of it fails."""
        if _kind(call) != "method" or str(call.children[1]) != self.d.size_method:
            raise self.fail(stmt, f"a call as a statement is {self.d.size_method or 'none'} here")
        receiver, name, args_tree = call.children
        texture = self.expr(receiver, env)
        outs = [] if args_tree is None or args_tree.children == [None] else list(args_tree.children)
        if not texture.type.is_texture:
            raise self.fail(stmt, f"`{name}` of a {texture.type}, not a texture")
        k = infer("texture_size", (texture.type, INT)).size
        level = levels = None
        if len(outs) == k + 2:
            level, outs, levels = self.expr(outs[0], env), outs[1:k + 1], outs[k + 1]
        elif len(outs) != k:
            raise self.fail(stmt, f"`{name}` of a {texture.type} takes {k} out-parameters, or a level, {k} and "
                                  f"the number of levels; got {len(outs)} arguments")
        size = self.texture_size(stmt, texture, level)
        for i, target in enumerate([*outs, *([levels] if levels is not None else [])]):
            if _kind(target) != "name" or not isinstance(env.get(str(target.children[0])), Value) \
                    or env[str(target.children[0])].type != UINT:
                raise self.fail(stmt, f"`{name}` writes to uint variables here")
            if i < k:
                self.store(stmt, target, self.apply(stmt, "to_uint", [self.apply(stmt, "swizzle", [size], (i,))]),
                           env)
            else:
                del env[str(target.children[0])]

    @staticmethod
    def literal_parts(args_tree) -> bool:
        """The call's arguments are integer literals, each perhaps negated (a texel offset's form)."""
        parts = [] if args_tree is None or args_tree.children == [None] else args_tree.children
        for part in parts:
            while _kind(part) == "neg":
                part = part.children[0]
            if _kind(part) not in ("integer", "number") or not str(part.children[0]).isdigit():
                return False
        return bool(parts)

    def offset(self, tree, args_tree) -> tuple[int, ...]:
        """A texel offset's components: integer literals, each perhaps negated."""
        parts = [] if args_tree is None or args_tree.children == [None] else args_tree.children
        values = []
        for part in parts:
            sign = 1
            while _kind(part) == "neg":
                sign, part = -sign, part.children[0]
            if _kind(part) not in ("integer", "number") or not str(part.children[0]).isdigit():
                raise self.fail(tree, "a texel offset is a vector of integer literals here")
            values.append(sign * int(str(part.children[0])))
        return tuple(values)

    @staticmethod
    def without_offset(args: list) -> tuple[list, tuple[int, ...] | None]:
        offsets = [a for a in args if isinstance(a, (Offset, OffsetValue))]
        return ([a for a in args if not isinstance(a, (Offset, OffsetValue))],
                (offsets[0].components if offsets else None))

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
    def type_of(self, tree, spelled: str, length: int | None = None) -> Type:
        """The DSL type the text spells: a dialect's type, a struct the text declares (its
        fields' types read the same way), WGSL's array<T, n>, or with `length` an array of it."""
        if length is not None:
            return array_type(self.type_of(tree, spelled), length)
        if spelled in self.d.types:
            return self.d.types[spelled]
        if spelled in self.module.structs:
            return struct_type(spelled, tuple((f.name, self.type_of(tree, f.type_name, f.keys.get("length")))
                                              for f in self.module.structs[spelled]))
        if spelled.startswith("array<") and spelled.endswith(">"):
            element, _, count = spelled[len("array<"):-1].rpartition(",")
            return array_type(self.type_of(tree, element.strip()), int(count))
        raise self.fail(tree, f"`{spelled}` is not a {self.d.name} type the reader knows")

    def construct(self, tree, t: Type, args: list[Value]) -> Value:
        if t.is_texture and len(args) == 2 and args[0].type.is_texture and args[1].type == SAMPLER:
            return Value(t, args[0].c)  # Vulkan's sampler2D(texture, sampler): the texture, sampled
        if len(args) == 1 and args[0].type.is_numeric and not args[0].type.is_matrix and \
                args[0].type.scalar != t.scalar and args[0].type.size in (1, t.size):
            converted = self.apply(tree, f"to_{t.scalar}", args)  # int(x), vec3(ivec3), bvec2(x): conversions
            return converted if converted.type == t else Value(t, converted.c * t.size)
        if len(args) == 1 and args[0].type.is_scalar and not t.is_scalar and not t.is_matrix:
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
        if how == "cast" and value.type.is_numeric and value.type.scalar != t.scalar \
                and value.type.size in (1, t.size) and t.is_numeric:
            converted = self.apply(tree, f"to_{t.scalar}", [value])  # (int)x, (float3)i3: HLSL's conversions
            return converted if converted.type == t else Value(t, converted.c * t.size)
        if value.type.is_scalar and (t.is_vector or t.is_scalar) and (how == "cast" and self.d.cast_widens
                                                                      or self.d.implicit_truncation):
            if value.type.scalar != t.scalar:
                raise self.fail(tree, f"{how}: {value.type} to {t} converts between kinds implicitly")
            return Value(t, value.c * t.size)
        if (self.d.implicit_truncation and value.type.is_vector and (t.is_vector or t.is_scalar)
                and value.type.size > t.size and value.type.scalar == t.scalar):
            return Value(t, value.c[:t.size])
        raise self.fail(tree, f"{how}: a {value.type} where the text declares {t}")

    # ---- statements
    def run(self, function: Function, env: dict) -> Value | Struct | None:
        self.mask = None  # the lanes the current statement runs for (None: all), as a GPU masks them
        self.loops: list[np.ndarray] = []  # per enclosing loop: the lanes that left it by break
        self.discarded = None
        return self.statements(function.statements, env, None)

    def statements(self, statements, env: dict, mask) -> Value | Struct | None:
        for stmt in statements:
            self.mask = _both(mask, ~self.loops[-1]) if self.loops else mask
            if self.mask is not None and not self.mask.any():
                return None  # no lane runs the rest of this block
            kind = _kind(stmt)
            if kind in FLOW_STATEMENTS:
                getattr(self, f"s_{kind}")(stmt, env)
            elif kind == "local":
                type_name, name, value = stmt.children
                env[str(name)] = self.reduce(stmt, str(name), self.convert(
                    stmt, self.type_of(stmt, str(type_name)), self.expr(value, env), f"`{name}`"))
            elif kind in ("let", "var_value"):
                name, value = stmt.children
                env[str(name)] = self.expr(value, env)
            elif kind == "var_init":
                name, type_, value = stmt.children
                env[str(name)] = self.convert(stmt, self.type_of(stmt, _type_text(type_)), self.expr(value, env),
                                              f"`{name}`")
            elif kind == "local_array":
                type_name, name, length, value = stmt.children
                t = self.type_of(stmt, str(type_name), int(length.children[0]))
                env[str(name)] = self.reduce(stmt, str(name), self.convert(stmt, t, self.expr(value, env), f"`{name}`"))
            elif kind == "local_list":  # HLSL: T a[n] = { ... }; or S s = { ... };
                type_name, name, length, *items = stmt.children
                t = self.type_of(stmt, str(type_name), int(length.children[0]) if length is not None else None)
                values = [self.expr(v, env) for v in items]
                env[str(name)] = (self.make_array(stmt, t, values) if t.is_array else self.make_struct(stmt, t, values))
            elif kind in ("declare", "var"):
                name = str(stmt.children[1] if kind == "declare" else stmt.children[0])
                struct = _type_text(stmt.children[0] if kind == "declare" else stmt.children[1])
                if struct in self.d.types:  # a variable each branch of an `if` stores to
                    t = self.type_of(stmt, struct)
                    env[name] = self.reduce(stmt, name, self.constant(t, (0,) * t.size))
                    continue
                if struct not in self.module.structs:
                    raise self.fail(stmt, f"`{name}` is declared without a value and is not a struct")
                env[name] = Struct(_struct_type=struct)
            elif kind == "assign":
                self.store(stmt, stmt.children[0], self.expr(stmt.children[1], env), env)
            elif kind == "call_statement":
                self.out_call(stmt, stmt.children[0], env)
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
            value = self.convert(stmt, declared, value, f"`{name}`") if declared is not None else value
            env[name] = self.masked(self.reduce(None, name, value), env.get(name))
            return
        if kind == "member" and _kind(target.children[0]) == "name":
            base = str(target.children[0].children[0])
            struct = env.get(base)
            if isinstance(struct, Struct):
                fname = str(target.children[1])
                fields = {f.name: f for f in self.module.structs[struct["_struct_type"]]}
                if fname not in fields:
                    raise self.fail(stmt, f"struct {struct['_struct_type']} has no member `{fname}`")
                value = self.convert(stmt, self.type_of(stmt, fields[fname].type_name), value, f"`{base}.{fname}`")
                struct[fname] = self.masked(value, struct.get(fname))
                return
        if kind == "index" and _kind(target.children[0]) == "name":  # a[i] = v: the array with one element replaced
            base = str(target.children[0].children[0])
            array, index = env.get(base), self.expr(target.children[1], env)
            if not isinstance(array, Value) or not array.type.is_array:
                raise self.fail(stmt, f"`{base}[...] =` stores to an element of an array; `{base}` is none")
            self.check_index(stmt, array.type, index)
            env[base] = self.apply(stmt, "set_index", [array, index, self.convert(stmt, array.type.element, value,
                                                                                 f"`{base}[...]`")])
            return
        raise self.fail(stmt, "the reader stores to a variable, a struct member or an array element only")

    module_types: dict[str, Type] = {}
    reduced: set = frozenset()  # the variables declared mediump or lowp, where the dialect rounds them

    def reduce(self, declaration, name: str, value: Value) -> Value:
        """The value as a mediump variable holds it: rounded to fp16 where the dialect lets an
        implementation compute it so (GLSL ES) and the text runs at fp32; at fp64 the reader
        gives the exact value, and a highp variable keeps fp32. `declaration` is the statement
        that declares `name` (None: a later store to it)."""
        if not self.d.mediump_rounds or self.dtype != np.float32 or not value.type.is_float:
            return value
        if declaration is not None:
            base = value.type.element.scalar if value.type.is_array else value.type.scalar
            qualifier = _precision(declaration) or self.module.default_precision.get(base, "highp")
            if qualifier == "highp":
                self.reduced = self.reduced - {name}
                return value
            self.reduced = self.reduced | {name}
        elif name not in self.reduced:
            return value
        if value.type.is_aggregate:
            return value  # the writer qualifies no array or struct; such a value keeps fp32
        return Value(value.type, tuple(np.asarray(c).astype(np.float16).astype(self.dtype) for c in value.c))
    globals: dict = {}  # what a user function sees: the module's uniforms and textures

    # ---- control flow, run as masked SIMD: each lane takes its own path through the same text
    def masked(self, value: Value, old) -> Value:
        """A store by the lanes of the current mask: the other lanes keep the old value."""
        if self.mask is None or not isinstance(old, Value) or old.type != value.type:
            return value
        return Value(value.type, tuple(np.where(self.mask, a, b) for a, b in zip(value.c, old.c)))

    def lanes(self, tree, value: Value) -> np.ndarray:
        if value.type != BOOL:
            raise self.fail(tree, f"a condition is a bool, got {value.type}")
        return np.broadcast_to(np.asarray(value.c[0], dtype=bool), (self.n,))

    def s_if(self, stmt, env):
        test, then, other = stmt.children
        holds = self.lanes(stmt, self.expr(test, env))
        outer = self.mask
        self.statements(then.children, env, _both(outer, holds))
        if other is not None:
            self.statements(other.children, env, _both(outer, ~holds))
        self.mask = outer

    def s_for(self, stmt, env):
        if self.d.name == "wgsl":
            name, _type, low, test, step, body = stmt.children
        else:
            _type, name, low, test, step, body = stmt.children
        if str(step) != str(name):
            raise self.fail(stmt, f"the loop tests {name} and steps {step}")
        env[str(name)] = self.expr(low, env)
        self.loop(stmt, env, test, body, str(name))

    def s_while(self, stmt, env):
        test, body = stmt.children
        self.loop(stmt, env, test, body, None)

    def loop(self, stmt, env, test, body, counter: str | None) -> None:
        outer = active = self.mask
        for _ in range(MAX_ITERATIONS):
            self.mask = active
            active = _both(active, self.lanes(stmt, self.expr(test, env)))
            if not active.any():
                self.mask = outer
                return
            self.loops.append(np.zeros(self.n, dtype=bool))
            self.statements(body.children, env, active)
            active = _both(active, ~self.loops.pop())
            if counter is not None:  # every lane steps: a lane that left never reads it again
                i = env[counter]
                env[counter] = Value(i.type, tuple(c + 1 for c in i.c))
        raise self.fail(stmt, f"a loop ran {MAX_ITERATIONS} iterations without every lane leaving it")

    def s_break(self, stmt, env):
        if not self.loops:
            raise self.fail(stmt, "break outside a loop")
        self.loops[-1] = self.loops[-1] | _both(self.mask, np.ones(self.n, dtype=bool))

    def s_discard(self, stmt, env):
        lanes = _both(self.mask, np.ones(self.n, dtype=bool))
        self.discarded = lanes if self.discarded is None else self.discarded | lanes

    def call_function(self, tree, function: Function, args: list[Value]) -> Value:
        if len(args) != len(function.parameters):
            raise self.fail(tree, f"{function.name} takes {len(function.parameters)} arguments, got {len(args)}")
        env = dict(self.globals)
        for p, a in zip(function.parameters, args):
            env[p.name] = self.convert(tree, self.type_of(tree, p.type_name), a, f"parameter `{p.name}`")
        mask, loops = self.mask, self.loops
        self.loops = []
        try:
            result = self.statements(function.statements, env, mask)
        finally:
            self.mask, self.loops = mask, loops
        if not isinstance(result, Value):
            raise self.fail(tree, f"{function.name} returns no value")
        return self.convert(tree, self.type_of(tree, function.return_type), result, f"{function.name}'s result")


FLOW_STATEMENTS = frozenset({"if", "for", "while", "break", "discard"})
MAX_ITERATIONS = 1 << 16  # a loop that has not ended for every lane by then is reported, not run on


def _both(mask, lanes):
    """The lanes in both (None: every lane)."""
    if mask is None:
        return lanes
    return mask & lanes


# ----- binding inputs and outputs as a host would ----------------------------------------------------

def _components(name: str, t: Type, value, n: int, dtype, role: str):
    arr = np.asarray(value)
    if role == "builtin" and t.is_bool:  # front_facing, per sample
        return (np.broadcast_to(arr.astype(bool).reshape(-1), (n,)).copy(),)
    if role in ("varying", "attribute", "builtin"):
        if arr.shape not in ((n, t.size),) + (((n,),) if t.size == 1 else ()):
            raise ReadbackError(f"input {name}: a {role} {t.name} takes shape ({n}, {t.size}), got {arr.shape}")
        arr = arr.reshape(n, t.size)
        kind = INT_DTYPES.get(t.scalar, dtype)  # int attributes and flat varyings keep their integers
        return tuple(np.ascontiguousarray(arr[:, i].astype(np.int64) if t.is_int else arr[:, i], dtype=kind)
                     for i in range(t.size))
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
                named = str(callee).removesuffix("Offset") if len(argv) < _argc(args) and dialect.language == "glsl" \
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
    mipmapped = set().union(*(_mipmapped(f, dialect) for f in module.functions.values()))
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
        t = _dsl_type(entry["type"], runner)
        if role == "uniform" and (t.is_aggregate or not t.is_float):
            return Value(t, uniform_value(name, t, inputs[name], dtype))
        return Value(t, _components(name, t, inputs[name], n, dtype, role))

    env: dict[str, Any] = {}
    binder = {"glsl": _bind_glsl, "hlsl": _bind_hlsl, "wgsl": _bind_wgsl}[dialect.language]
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
    runner.globals = dict(env)
    with np.errstate(all="ignore"):
        returned = runner.run(function, env)
    outputs = {}
    for entry in bindings.get("outputs", []):
        out = _output(module, function, entry, env, returned, filename)
        outputs[entry["name"]] = _as_array(out, n, dtype)
    if any(_kind(sub) == "discard" for stmt in function.statements for sub in stmt.iter_subtrees()):
        discarded = runner.discarded if runner.discarded is not None else np.zeros(n, dtype=bool)
        outputs["discard"] = discarded.reshape(n, 1)
    return outputs


def _dsl_type(name: str, runner: "Runner | None" = None) -> Type:
    """A reflected type's name as a Type: numeric types by name; "Light[4]" or a struct's name
    through the structs the text declares."""
    from dsl.types import BY_NAME

    if name in BY_NAME or runner is None:
        return BY_NAME[name]
    base, _, length = name.partition("[")
    element = BY_NAME[base] if base in BY_NAME else runner.type_of(None, base)
    return array_type(element, int(length[:-1])) if length else element


def _to_storage(value: Value, stored: Type) -> Value:
    """A value as a uniform buffer holds it where the text declares another type for it (WGSL:
    a bool as a u32, an array's scalar or vec2 in the first components of a vec4)."""
    t = value.type
    if t == stored:
        return value
    if t.is_array:
        return Value(stored, tuple(_to_storage(Value(t.element, e), stored.element).c for e in value.c))
    if t.is_struct:
        return Value(stored, tuple(_to_storage(Value(ft, v), st).c
                                   for v, (_, ft), (_, st) in zip(value.c, t.fields, stored.fields)))
    comps = tuple(np.asarray(c).astype(np.uint32) for c in value.c) if t.is_bool else value.c
    zero = np.zeros_like(np.asarray(comps[0]))
    return Value(stored, comps + (zero,) * (stored.size - len(comps)))


def _as_array(value: Value, n: int, dtype) -> np.ndarray:
    array = np.empty((n, len(value.c)), dtype=dtype)
    for i, c in enumerate(value.c):
        array[:, i] = c
    return array


def _check_type(runner: Runner, decl: Declaration, entry: Mapping, filename: str) -> None:
    declared = runner.type_of(None, decl.type_name, decl.keys.get("length"))
    if declared.name != entry["type"]:
        raise ReadbackError(f"{filename}: {decl.name} is declared {decl.type_name}, but binds {entry['name']}, "
                            f"a {entry['type']}")


def _block_offsets(module: Module, runner: Runner) -> dict[int, dict]:
    """{id of a uniform block member's Declaration: its std140 offset}, from the members' declared
    types in the order the text declares them, as the driver lays the block out."""
    blocks: dict[str, list[Declaration]] = {}
    for decl in module.globals.get("uniform", []):
        if "block" in decl.keys:
            blocks.setdefault(decl.keys["block"], []).append(decl)
    offsets = {}
    for members in blocks.values():
        layout = std140_layout([runner.type_of(None, d.type_name, d.keys.get("length")) for d in members])
        offsets.update({id(d): m["offset"] for d, m in zip(members, layout.members)})
    return offsets


def _bind_glsl(module, function, bindings, value, env, runner, filename):
    by_location = any("location" in d.keys for d in module.globals.get("in", []) if d.name != "gl_FragCoord")
    offsets = _block_offsets(module, runner)
    for entry in bindings.get("inputs", []):
        # attributes by location; Vulkan's varyings too (every input has one), GL's and ES's by name
        keys = {"location": entry["location"]} if entry["role"] == "attribute" or (
            by_location and "location" in entry) else {}
        decl = (module.find("in", filename, **keys) if keys else
                next((d for d in module.globals.get("in", []) if d.name == entry["final_name"]), None))
        if decl is None:
            raise ReadbackError(f"{filename}: no `in` declaration named {entry['final_name']}")
        _check_type(runner, decl, entry, filename)
        env[decl.name] = value(entry, entry["role"])
    for entry in bindings.get("uniforms", []):
        if "offset" in entry:  # a std140 block member: the bytes at its offset, as a host uploads the block
            decl = next((d for d in module.globals.get("uniform", []) if d.keys.get("set") == entry["set"]
                         and d.keys.get("binding") == entry["binding"] and offsets.get(id(d)) == entry["offset"]), None)
            if decl is None:
                raise ReadbackError(f"{filename}: no member of the uniform block at set {entry['set']} binding "
                                    f"{entry['binding']} lies at offset {entry['offset']} (for {entry['name']})")
        else:
            decl = next((d for d in module.globals.get("uniform", []) if d.name == entry["final_name"]), None)
        if decl is None:
            raise ReadbackError(f"{filename}: no uniform named {entry['final_name']}")
        _check_type(runner, decl, entry, filename)
        env[decl.name] = value(entry, "uniform")
    unbound = [d for d in module.globals.get("uniform", []) if id(d) in offsets and d.name not in env]
    if unbound:  # bytes the host never writes
        d = unbound[0]
        raise ReadbackError(f"{filename}: uniform block {d.keys['block']} member {d.name} at offset {offsets[id(d)]} "
                            f"holds no uniform of the reflection")
    for entry in bindings.get("textures", []):
        if "set" in entry:  # Vulkan: by set and binding, a separate sampler by its own binding
            decl = module.find("texture", filename, set=entry["set"], binding=entry["binding"])
            if "sampler_binding" in entry:
                sampler = module.find("sampler", filename, set=entry["set"], binding=entry["sampler_binding"])
                env[sampler.name] = Value(SAMPLER, None)
        else:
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
        v = value(entry, "uniform")
        stored = runner.type_of(None, member.type_name)
        if stored.name != v.type.name and (v.type.is_aggregate or v.type.is_bool):  # as the buffer holds it
            struct[member.name] = _to_storage(v, stored)
            continue
        _check_type(runner, member, entry, filename)
        struct[member.name] = v
    for entry in bindings.get("textures", []):
        decl = module.find("texture", filename, group=entry["group"], binding=entry["binding"])
        env[decl.name] = value(entry, "texture")
        sampler = module.find("sampler", filename, group=entry["group"], binding=entry["sampler_binding"])
        env[sampler.name] = Value(SAMPLER, None)
    return _bind_struct_parameter(module, function, bindings, value, runner, filename, "location")


def _output(module: Module, function: Function, entry: Mapping, env: dict, returned, filename: str) -> Value:
    where = f"{filename} ({function.name})"
    if DIALECTS[module.dialect].language == "glsl":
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
    """ALU and texture operations and temporaries of one entry point and of the functions it
    calls (each once), counted on its parse: each operator, builtin call, user function call and
    texture call is one; an `if` or a `while` one more (a `for` has its test); a loop's exit test
    `if (!c) { break; }` is part of its loop; constructors, casts, swizzles, member reads and
    negated literals are free; each declared value is one temporary (a `for` header's is not)."""
    dialect = DIALECTS[dialect_name]
    module = read_module(dialect_name, text, filename)
    entry = _entry(module, bindings, filename)
    functions, pending = [entry], [entry]
    while pending:  # the user functions it reaches
        for sub in (t for stmt in pending.pop().statements for t in stmt.iter_subtrees()):
            callee = module.functions.get(str(sub.children[0])) if _kind(sub) == "call" else None
            if callee is not None and callee not in functions:
                functions.append(callee)
                pending.append(callee)
    alu = tex = temporaries = 0
    for function in functions:
        for stmt in function.statements:
            trees = list(stmt.iter_subtrees())
            exits = {id(_unwrapped(t.children[0])) for t in trees if _is_exit_test(t)}
            for sub in trees:
                kind = _kind(sub)
                if kind in _DECLARATIONS:
                    declared = sub.children[0] if kind == "declare" else sub.children[1] if kind == "var" else None
                    temporaries += declared is None or _type_text(declared) not in module.structs
                elif kind in ("if", "while") and not _is_exit_test(sub):
                    alu += 1
                elif kind in _ARITHMETIC:
                    alu += 1
                elif kind == "neg":
                    alu += 0 if _kind(sub.children[0]) == "number" else 1
                elif kind == "not":
                    alu += 0 if id(sub) in exits else 1
                elif kind == "call":
                    callee, args = sub.children
                    name = str(callee)
                    argv = [] if args is None or args.children == [None] else args.children
                    if name in dialect.types:
                        continue
                    if (name, len(argv)) in dialect.texture_calls or (name, len(argv)) in dialect.size_queries:
                        tex += 1
                    else:
                        alu += 1
                elif kind == "method":
                    tex += 1
    return {"total": alu + tex, "alu": alu, "tex": tex, "temporaries": temporaries}


_DECLARATIONS = frozenset({"local", "let", "var_init", "declare", "var"})


def _is_exit_test(tree) -> bool:
    """`if (!c) { break; }`: how shadeonce writes a loop whose test needs statements."""
    if _kind(tree) != "if" or tree.children[2] is not None:
        return False
    then = tree.children[1].children
    return len(then) == 1 and _kind(then[0]) == "break" and _kind(_unwrapped(tree.children[0])) == "not"


def _unwrapped(tree):
    while _kind(tree) == "parenthesized":
        tree = tree.children[0]
    return tree
