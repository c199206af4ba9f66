"""The input domain of a stage: which values each input may take, from its role, type and name.

The guard pass asks it where a dangerous op can meet a bad operand ("can this vector be zero?"),
and the stability analysis draws in-domain samples from it. Facts come from the names engines
bind (DESIGN.md's table): `normal` is a unit vector, `model` an invertible affine transform, a
texture holds values in [0, 1]; an input the table does not name gets what its role and type
allow. Interpolated vectors (a vec3 varying) are a direction times a length, and the length may
be zero: a point light on the surface, or vertex vectors that cancel when interpolated.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .ir import Node
from .types import Type

INF = math.inf


@dataclass(frozen=True)
class Precision:
    """What a floating-point format can hold: its largest finite value, its smallest normal
    number, and its unit roundoff (half an ulp of 1)."""

    name: str
    dtype: type
    largest: float
    smallest_normal: float
    unit_roundoff: float

    def max_vector_length(self, size: int) -> float:
        """The longest vector of `size` equal components whose dot(x, x) is still finite."""
        return math.sqrt(self.largest / size)


PRECISIONS = {
    "fp16": Precision("fp16", np.float16, 65504.0, 2.0 ** -14, 2.0 ** -11),
    "fp32": Precision("fp32", np.float32, float(np.finfo(np.float32).max), 2.0 ** -126, 2.0 ** -24),
    "fp64": Precision("fp64", np.float64, float(np.finfo(np.float64).max), 2.0 ** -1022, 2.0 ** -53),
}


@dataclass(frozen=True)
class InputDomain:
    """One input's domain. `low`/`high` bound every component (texels for a texture); `typical`
    is the sub-range random samples are drawn from when the bounds are infinite."""

    role: str
    name: str
    type: Type
    low: float = -INF
    high: float = INF
    typical: tuple[float, float] = (-10.0, 10.0)
    unit: tuple[int, ...] = ()  # components that together form a unit vector
    invertible: bool = False  # a matrix that maps nonzero vectors to nonzero vectors
    affine: bool = False  # a mat4 whose last row is (0, 0, 0, 1)
    interpolated_vector: bool = False  # a direction times a length that may be zero
    note: str = ""

    def range(self) -> tuple[float, float]:
        return (self.low, self.high)


# DESIGN.md's names, with what an engine guarantees about them
_KNOWN: dict[tuple[str, str], dict] = {
    ("attribute", "normal"): dict(low=-1.0, high=1.0, unit=(0, 1, 2), note="unit vertex normal"),
    ("attribute", "tangent"): dict(low=-1.0, high=1.0, unit=(0, 1, 2), note="unit tangent, w = handedness +-1"),
    ("attribute", "uv"): dict(typical=(0.0, 1.0)),
    ("attribute", "position"): dict(typical=(-100.0, 100.0)),
    ("uniform", "model"): dict(invertible=True, affine=True, note="invertible affine transform"),
    ("uniform", "normal_matrix"): dict(invertible=True, note="inverse transpose of model's 3x3"),
    ("uniform", "view_proj"): dict(invertible=True),
    ("uniform", "eye_pos"): dict(typical=(-100.0, 100.0)),
    ("uniform", "light_pos"): dict(typical=(-100.0, 100.0)),
    ("varying", "uv"): dict(typical=(0.0, 1.0)),
    # interpolated unit vectors: no longer than 1, but may shrink to zero between opposite vertices
    ("varying", "normal_ws"): dict(low=-1.0, high=1.0),
    ("varying", "tangent_ws"): dict(low=-1.0, high=1.0),
    ("varying", "bitangent_ws"): dict(low=-1.0, high=1.0),
    ("uniform", "ambient"): dict(low=0.0, high=1.0, typical=(0.0, 0.5), note="a colour"),
    ("uniform", "light_color"): dict(low=0.0, high=4.0, typical=(0.0, 2.0), note="a colour, HDR allowed"),
    ("uniform", "strength"): dict(low=0.0, high=100.0, typical=(0.0, 4.0), note="the perturbation's gain"),
    ("uniform", "threshold_deg"): dict(low=0.0, high=90.0, typical=(0.0, 89.0),
                                       note="degrees; SCALE divides by its cosine"),
    ("uniform", "height_scale"): dict(low=0.0, high=100.0, typical=(0.0, 8.0)),
    # physically based materials (examples/ggx_spheres.py)
    ("uniform", "albedo"): dict(low=0.0, high=1.0, typical=(0.0, 1.0), note="a colour"),
    ("uniform", "metallic"): dict(low=0.0, high=1.0, typical=(0.0, 1.0)),
    ("uniform", "roughness"): dict(low=0.0, high=1.0, typical=(0.0, 1.0), note="GGX's a is its square"),
    ("uniform", "texel_size"): dict(low=2.0 ** -14, high=1.0, typical=(1 / 1024, 1 / 16)),
}

# vec3 varyings that carry a direction times a length: interpolated, so possibly zero
INTERPOLATED_VECTORS = frozenset({"view_ts", "light_ts", "view_ws", "light_ws", "normal_ws", "tangent_ws",
                                  "bitangent_ws"})


def input_domain(node: Node) -> InputDomain:
    """The domain of one input node, from DESIGN.md's names, else from its role and type."""
    role, name = node.attr
    t = node.type
    facts = dict(_KNOWN.get((role, name), {}))
    if role == "texture":
        facts.setdefault("low", 0.0)
        facts.setdefault("high", 1.0)
        facts.setdefault("typical", (0.0, 1.0))
    if role == "varying" and t.is_vector and (name in INTERPOLATED_VECTORS or t.size == 3):
        facts.setdefault("interpolated_vector", True)
        facts.setdefault("note", "interpolated vector: any direction, any length including zero")
    return InputDomain(role, name, t, **facts)


# ----- sampling ---------------------------------------------------------------------------------

def unit_vectors(rng: np.random.Generator, n: int, size: int = 3) -> np.ndarray:
    x = rng.normal(size=(n, size))
    return x / np.linalg.norm(x, axis=1, keepdims=True)


def random_value(domain: InputDomain, n: int, rng: np.random.Generator, max_length: float = 100.0):
    """In-domain random values: (n, k) for per-sample inputs, the type's shape for uniforms, an
    8x8 texture of random texels for a texture."""
    t = domain.type
    if t.is_texture:
        return rng.uniform(domain.low, domain.high, size=(8, 8, 4))
    lo, hi = domain.typical
    lo, hi = max(lo, domain.low), min(hi, domain.high)
    per_sample = domain.role in ("varying", "attribute")
    if domain.interpolated_vector:
        longest = min(max_length, domain.high) if math.isfinite(domain.high) else max_length
        lengths = np.exp(rng.uniform(math.log(1e-2), math.log(longest), size=(n, 1)))
        return unit_vectors(rng, n, t.size) * lengths
    if domain.unit:
        v = rng.uniform(lo, hi, size=(n if per_sample else 1, t.size))
        k = list(domain.unit)
        v[:, k] = unit_vectors(rng, v.shape[0], len(k))
        if t.size == 4 and domain.name == "tangent":
            v[:, 3] = rng.choice([-1.0, 1.0], size=v.shape[0])
        return v if per_sample else v[0]
    if t.is_matrix:
        return random_matrix(domain, rng)
    shape = (n, t.size) if per_sample else t.shape
    return rng.uniform(lo, hi, size=shape)


def random_matrix(domain: InputDomain, rng: np.random.Generator) -> np.ndarray:
    rows = domain.type.shape[0]
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    m3 = q * rng.uniform(0.5, 2.0)
    if rows == 3:
        return m3
    m = np.eye(4)
    m[:3, :3] = m3
    m[:3, 3] = rng.uniform(-10, 10, size=3)
    return m


def random_inputs(inputs, n: int, rng: np.random.Generator, max_length: float = 100.0) -> dict[str, object]:
    """One in-domain sample set for the given input nodes, in their declaration order."""
    return {node.attr[1]: random_value(input_domain(node), n, rng, max_length) for node in inputs}
