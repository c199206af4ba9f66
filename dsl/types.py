"""The DSL's value types: scalars, vectors, matrices and 2D textures, and their spellings."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Type:
    """A value type. `size` is the number of scalar components (0 for textures)."""

    name: str
    scalar: str  # "float", "bool" or "texture"
    size: int
    shape: tuple[int, ...]

    def __repr__(self) -> str:
        return self.name

    @property
    def is_vector(self) -> bool:
        return len(self.shape) == 1

    @property
    def is_scalar(self) -> bool:
        return self.shape == () and self.scalar != "texture"

    @property
    def is_matrix(self) -> bool:
        return len(self.shape) == 2

    @property
    def is_float(self) -> bool:
        return self.scalar == "float"

    @property
    def is_bool(self) -> bool:
        return self.scalar == "bool"

    @property
    def is_texture(self) -> bool:
        return self.scalar == "texture"


FLOAT = Type("float", "float", 1, ())
VEC2 = Type("vec2", "float", 2, (2,))
VEC3 = Type("vec3", "float", 3, (3,))
VEC4 = Type("vec4", "float", 4, (4,))
BOOL = Type("bool", "bool", 1, ())
BVEC2 = Type("bvec2", "bool", 2, (2,))
BVEC3 = Type("bvec3", "bool", 3, (3,))
BVEC4 = Type("bvec4", "bool", 4, (4,))
MAT3 = Type("mat3", "float", 9, (3, 3))
MAT4 = Type("mat4", "float", 16, (4, 4))
TEXTURE2D = Type("texture2d", "texture", 0, ())

ALL_TYPES = (FLOAT, VEC2, VEC3, VEC4, BOOL, BVEC2, BVEC3, BVEC4, MAT3, MAT4, TEXTURE2D)
BY_NAME = {t.name: t for t in ALL_TYPES}

_FLOAT_BY_SIZE = {1: FLOAT, 2: VEC2, 3: VEC3, 4: VEC4}
_BOOL_BY_SIZE = {1: BOOL, 2: BVEC2, 3: BVEC3, 4: BVEC4}


def float_type(size: int) -> Type:
    """float, vec2, vec3 or vec4 by component count."""
    return _FLOAT_BY_SIZE[size]


def bool_type(size: int) -> Type:
    """bool, bvec2, bvec3 or bvec4 by component count."""
    return _BOOL_BY_SIZE[size]


def like(t: Type, size: int) -> Type:
    """The type with t's scalar kind and `size` components."""
    return bool_type(size) if t.is_bool else float_type(size)
