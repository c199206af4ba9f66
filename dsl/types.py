"""The DSL's value types and their spellings.

Numeric values are scalars, vectors and matrices of float, int (32-bit two's complement), uint
(32-bit) or bool components. Aggregates are built from them: fixed-size arrays, structs (declared
once with `struct(...)` in dsl.trace) and the tuples that control flow returns (a loop's carried
values). Textures are opaque values of five kinds, each with the sampler state it declares (its
own block at the end of this file).
"""
from __future__ import annotations

from dataclasses import dataclass

NUMERIC = frozenset({"float", "int", "uint", "bool"})
AGGREGATE = frozenset({"array", "struct", "tuple"})


@dataclass(frozen=True)
class Type:
    """A value type. `size` is the number of scalar components (0 for textures).

    scalar is the component kind: "float", "int", "uint", "bool", "texture", or for an
    aggregate "array", "struct" or "tuple". An array has `element` and `length`; a struct and a
    tuple have `fields`, ((name, type), ...) in order."""

    name: str
    scalar: str
    size: int
    shape: tuple[int, ...]
    element: "Type | None" = None
    length: int = 0
    fields: tuple = ()
    # a texture's sampler state (SamplerState below); None is the default state. It is part of the
    # type so that it travels with the texture's node through every pass, and two declarations that
    # differ only in their state are different inputs
    sampler: "SamplerState | None" = None

    def __repr__(self) -> str:
        return self.name

    @property
    def is_numeric(self) -> bool:
        return self.scalar in NUMERIC

    @property
    def is_vector(self) -> bool:
        return self.scalar in NUMERIC and len(self.shape) == 1

    @property
    def is_scalar(self) -> bool:
        return self.shape == () and self.scalar in NUMERIC

    @property
    def is_matrix(self) -> bool:
        return self.scalar in NUMERIC and len(self.shape) == 2

    @property
    def is_float(self) -> bool:
        return self.scalar == "float"

    @property
    def is_bool(self) -> bool:
        return self.scalar == "bool"

    @property
    def is_int(self) -> bool:
        """int or uint components (not bool)."""
        return self.scalar in ("int", "uint")

    @property
    def is_texture(self) -> bool:
        return self.scalar == "texture"

    @property
    def is_array(self) -> bool:
        return self.scalar == "array"

    @property
    def is_struct(self) -> bool:
        return self.scalar == "struct"

    @property
    def is_tuple(self) -> bool:
        return self.scalar == "tuple"

    @property
    def is_aggregate(self) -> bool:
        return self.scalar in AGGREGATE

    def field(self, name: str) -> "Type":
        for field_name, t in self.fields:
            if field_name == name:
                return t
        raise KeyError(name)


FLOAT = Type("float", "float", 1, ())
VEC2 = Type("vec2", "float", 2, (2,))
VEC3 = Type("vec3", "float", 3, (3,))
VEC4 = Type("vec4", "float", 4, (4,))
BOOL = Type("bool", "bool", 1, ())
BVEC2 = Type("bvec2", "bool", 2, (2,))
BVEC3 = Type("bvec3", "bool", 3, (3,))
BVEC4 = Type("bvec4", "bool", 4, (4,))
INT = Type("int", "int", 1, ())
IVEC2 = Type("ivec2", "int", 2, (2,))
IVEC3 = Type("ivec3", "int", 3, (3,))
IVEC4 = Type("ivec4", "int", 4, (4,))
UINT = Type("uint", "uint", 1, ())
UVEC2 = Type("uvec2", "uint", 2, (2,))
UVEC3 = Type("uvec3", "uint", 3, (3,))
UVEC4 = Type("uvec4", "uint", 4, (4,))
MAT3 = Type("mat3", "float", 9, (3, 3))
MAT4 = Type("mat4", "float", 16, (4, 4))
TEXTURE2D = Type("texture2d", "texture", 0, ())

ALL_TYPES = (FLOAT, VEC2, VEC3, VEC4, BOOL, BVEC2, BVEC3, BVEC4, INT, IVEC2, IVEC3, IVEC4, UINT, UVEC2, UVEC3,
             UVEC4, MAT3, MAT4, TEXTURE2D)
BY_NAME = {t.name: t for t in ALL_TYPES}

_BY_KIND_SIZE = {(t.scalar, t.size): t for t in ALL_TYPES if t.is_scalar or t.is_vector}


def float_type(size: int) -> Type:
    """float, vec2, vec3 or vec4 by component count."""
    return _BY_KIND_SIZE[("float", size)]


def bool_type(size: int) -> Type:
    """bool, bvec2, bvec3 or bvec4 by component count."""
    return _BY_KIND_SIZE[("bool", size)]


def int_type(size: int) -> Type:
    return _BY_KIND_SIZE[("int", size)]


def uint_type(size: int) -> Type:
    return _BY_KIND_SIZE[("uint", size)]


def numeric_type(kind: str, size: int) -> Type:
    """The scalar or vector of component kind `kind` ("float", "int", "uint", "bool") and `size`."""
    return _BY_KIND_SIZE[(kind, size)]


def like(t: Type, size: int) -> Type:
    """The type with t's scalar kind and `size` components."""
    return _BY_KIND_SIZE[(t.scalar, size)]


def array_type(element: Type, length: int) -> Type:
    """element[length]: a fixed-size array of a numeric type or a struct (arrays of arrays are not)."""
    if not isinstance(length, int) or isinstance(length, bool) or length < 1:
        raise ValueError(f"an array's length is a positive Python int, got {length!r}")
    if not (element.is_numeric or element.is_struct):
        raise ValueError(f"an array holds numbers, vectors, matrices or structs, not {element.name}")
    return Type(f"{element.name}[{length}]", "array", element.size * length, (), element, length)


def struct_type(name: str, fields: tuple) -> Type:
    """A struct named `name` with ((field, type), ...)."""
    if not fields:
        raise ValueError(f"struct {name} has no fields")
    names = [f for f, _ in fields]
    if len(set(names)) != len(names):
        raise ValueError(f"struct {name} names a field twice: {names}")
    for field_name, t in fields:
        if not (t.is_numeric or t.is_struct or t.is_array):
            raise ValueError(f"struct {name}: field {field_name} cannot be a {t.name}")
    return Type(name, "struct", sum(t.size for _, t in fields), (), fields=tuple(fields))


def tuple_type(members: tuple) -> Type:
    """The values a loop carries or a conditional returns, in order."""
    return Type("tuple<" + ", ".join(t.name for t in members) + ">", "tuple", sum(t.size for t in members), (),
                fields=tuple((str(i), t) for i, t in enumerate(members)))


def leaves(t: Type) -> list[Type]:
    """The numeric types an aggregate is made of, in order (a numeric type is its own leaf)."""
    if t.is_array:
        return leaves(t.element) * t.length
    if t.is_struct or t.is_tuple:
        return [leaf for _, f in t.fields for leaf in leaves(f)]
    return [t]


# ----- textures: sampler kinds and sampler state (issue 10, point 6) ----------------------------
# Each kind is a texture type; the sampler state a texture declares rides on its type (Type.sampler).

TEXTURE_CUBE = Type("texturecube", "texture", 0, ())
TEXTURE3D = Type("texture3d", "texture", 0, ())
TEXTURE2D_ARRAY = Type("texture2darray", "texture", 0, ())
TEXTURE2D_SHADOW = Type("texture2dshadow", "texture", 0, ())
TEXTURE_TYPES = {"2d": TEXTURE2D, "cube": TEXTURE_CUBE, "3d": TEXTURE3D, "2d_array": TEXTURE2D_ARRAY,
                 "2d_shadow": TEXTURE2D_SHADOW}
TEXTURE_KIND = {t.name: kind for kind, t in TEXTURE_TYPES.items()}
# per kind: the components of the sampling coordinate (a shadow's third is the depth reference),
# of a texel offset (0: none allowed) and of the texels' own dimensions
TEXTURE_COORDS = {"2d": 2, "cube": 3, "3d": 3, "2d_array": 3, "2d_shadow": 3}
TEXTURE_OFFSET_SIZE = {"2d": 2, "cube": 0, "3d": 3, "2d_array": 2, "2d_shadow": 2}
TEXTURE_DIMS = {"2d": 2, "cube": 2, "3d": 3, "2d_array": 2, "2d_shadow": 2}

FILTERS = ("nearest", "linear", "nearest_mipmap_nearest", "linear_mipmap_nearest", "nearest_mipmap_linear",
           "linear_mipmap_linear")
WRAPS = ("repeat", "clamp", "mirror", "border")


@dataclass(frozen=True)
class SamplerState:
    """How a texture is filtered and wrapped, as GL names it.

    filter: None is the default (bilinear; linear_mipmap_linear when the stage samples the texture
    with a bias, a level or gradients, else its base level only), or one of FILTERS: the first word
    filters within a level (and magnifies), the last picks levels. wrap applies to every axis;
    border is the colour read outside [0, 1] under wrap "border". A shadow texture compares
    with LEQUAL (the reference <= the texel's depth, its red channel, gives 1)."""

    filter: str | None = None
    wrap: str = "repeat"
    border: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    @property
    def texel_filter(self) -> str:
        """nearest or linear: the filter within one level."""
        return "linear" if self.filter is None else self.filter.split("_")[0]

    @property
    def mipmap(self) -> str | None:
        """How levels are picked: nearest, linear, None (base level only) or "auto" (the default)."""
        if self.filter is None:
            return "auto"
        return self.filter.split("_")[-1] if "_mipmap_" in self.filter else None

    def as_dict(self) -> dict:
        """The state as the reflection file writes it."""
        return {"filter": self.filter or "default", "wrap": self.wrap, "border": [float(c) for c in self.border]}


DEFAULT_SAMPLER = SamplerState()
BY_NAME.update({t.name: t for t in TEXTURE_TYPES.values()})


def sampler_state(filter: str | None = None, wrap: str = "repeat", border=(0.0, 0.0, 0.0, 0.0)) -> SamplerState:
    """A SamplerState from a declaration's keywords, or ValueError naming the bad one and the accepted."""
    if filter is not None and filter not in FILTERS:
        raise ValueError(f"filter {filter!r}: accepted are {', '.join(FILTERS)}")
    if wrap not in WRAPS:
        raise ValueError(f"wrap {wrap!r}: accepted are {', '.join(WRAPS)}")
    given = border
    if isinstance(border, (int, float)):
        border = (border,) * 4
    try:
        border = tuple(float(c) for c in border)
    except (TypeError, ValueError):
        border = ()
    if len(border) != 4:
        raise ValueError(f"border {given!r}: accepted is an RGBA colour of four numbers")
    return SamplerState(filter, wrap, border)


def texture_type(kind: str, sampler: SamplerState | None = None) -> Type:
    """The texture type of `kind` ("2d", "cube", "3d", "2d_array", "2d_shadow") with its state."""
    base = TEXTURE_TYPES[kind]
    if sampler is None or sampler == DEFAULT_SAMPLER:
        return base
    return Type(base.name, base.scalar, base.size, base.shape, sampler=sampler)


def texture_kind(t: Type) -> str:
    """"2d", "cube", "3d", "2d_array" or "2d_shadow" for a texture type."""
    return TEXTURE_KIND[t.name]


def sampler_of(t: Type) -> SamplerState:
    """A texture type's sampler state (the default when it declares none)."""
    return t.sampler or DEFAULT_SAMPLER
