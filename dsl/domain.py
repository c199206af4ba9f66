"""The input domain of a stage: which values each input may take, declared by the effect.

The guard pass asks it where a dangerous op can meet a bad operand ("can this vector be zero?"),
and `check`, the stability analysis and the fuzzer draw in-domain samples from it. An effect
declares an input's domain where it declares the input, as a kind and/or a range:

    v.attribute("normal", vec3, kind="unit")          # a unit vector
    f.uniform("ambient", vec3, kind="colour")         # components in [0, 1]
    f.uniform("strength", float, range=(0, 100), typical=(0, 4))
    f.varying("uv", vec2, kind="texcoord")

A scene's [ranges] narrows a declared range. An input that declares nothing gets what its role
and type allow, never something read from its name: a texture holds values in [0, 1]; an
interpolated vec3 varying is a direction times a length, and the length may be zero (a point
light on the surface, or vertex vectors that cancel when interpolated).
"""
from __future__ import annotations

import contextvars
import math
from dataclasses import dataclass, replace

import numpy as np

from .ir import Node, scoped
from .sampling import texel_shape
from .types import Type, texture_kind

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
    handedness: bool = False  # a vec4 whose w is +1 or -1 (a tangent's bitangent sign)
    kind: str = ""
    note: str = ""

    def range(self) -> tuple[float, float]:
        return (self.low, self.high)


# the kinds an input may declare: the facts each one guarantees, and the types it fits
KINDS: dict[str, tuple[dict, tuple[str, ...]]] = {
    "colour": (dict(low=0.0, high=1.0, typical=(0.0, 1.0), note="a colour"), ("float", "vec3", "vec4")),
    "unit": (dict(low=-1.0, high=1.0, note="a unit vector"), ("vec2", "vec3")),
    "tangent": (dict(low=-1.0, high=1.0, unit=(0, 1, 2), handedness=True,
                     note="a unit tangent, w = handedness +-1"), ("vec4",)),
    "direction": (dict(interpolated_vector=True, note="any direction, any length including zero"),
                  ("vec2", "vec3", "vec4")),
    "position": (dict(typical=(-100.0, 100.0), note="a position"), ("vec2", "vec3", "vec4")),
    "texcoord": (dict(typical=(0.0, 1.0), note="a texture coordinate"), ("float", "vec2", "vec3")),
    "transform": (dict(invertible=True, affine=True, note="an invertible affine transform"), ("mat3", "mat4")),
    "invertible": (dict(invertible=True, note="an invertible matrix"), ("mat3", "mat4")),
}


_components = range  # the parameter `range` below is the user's word for a declared range


class DomainError(ValueError):
    """A declared domain that cannot be: the message says what is accepted."""


def declared_facts(type: Type, kind: str | None = None, range: tuple | None = None,
                   typical: tuple | None = None) -> dict:
    """The facts an input's declaration gives (what InputDomain takes), checked against its type."""
    facts: dict = {}
    while type.is_array:  # an array's declared domain is each element's
        type = type.element
    if kind is not None:
        if kind not in KINDS:
            raise DomainError(f"kind={kind!r}: accepted kinds are {', '.join(map(repr, KINDS))}")
        given, types = KINDS[kind]
        if type.name not in types:
            raise DomainError(f"kind={kind!r} is for {', '.join(types)}, not {type.name}")
        facts.update(given, kind=kind)
        if kind == "unit":
            facts["unit"] = tuple(_components(type.size))
        if kind == "transform" and type.name == "mat3":
            facts["affine"] = False
    for label, pair in (("range", range), ("typical", typical)):
        if pair is None:
            continue
        if not (isinstance(pair, tuple) and len(pair) == 2 and all(isinstance(x, (int, float)) and
                                                                    not isinstance(x, bool) for x in pair)
                and not math.isnan(pair[0]) and not math.isnan(pair[1]) and pair[0] <= pair[1]):
            raise DomainError(f"{label}={pair!r}: accepted is a pair (low, high) of numbers with low <= high")
    if range is not None:
        low, high = float(range[0]), float(range[1])
        if low < facts.get("low", -INF) or high > facts.get("high", INF):
            raise DomainError(f"range={range!r} leaves kind={kind!r}'s [{facts['low']}, {facts['high']}]")
        facts["low"], facts["high"] = low, high
        if "typical" not in facts:
            facts["typical"] = (max(low, -10.0), min(high, 10.0)) if low < 10.0 and high > -10.0 else (low, high)
    if typical is not None:
        lo, hi = float(typical[0]), float(typical[1])
        if lo < facts.get("low", -INF) or hi > facts.get("high", INF):
            raise DomainError(f"typical={typical!r} must lie within the range")
        facts["typical"] = (lo, hi)
    return facts


# the declared facts of the trace in scope, by (role, name); see dsl.trace.naming
_DECLARED: "contextvars.ContextVar[dict | None]" = contextvars.ContextVar("shadeonce_domains", default=None)


def declared_in(domains: dict | None):
    """input_domain answers from one trace's declared domains, for the duration."""
    return scoped(_DECLARED, domains)


def declare(role: str, name: str, facts: dict) -> None:
    """Record an input's declared facts in the trace in scope; declaring it again must agree."""
    scope = _DECLARED.get()
    if scope is None or not facts:
        return
    old = scope.get((role, name))
    if old is not None and old != facts:
        raise DomainError(f"{role} {name} is declared with another domain before: {old}")
    scope[(role, name)] = facts


def narrowed(facts: dict, type: Type, low: float, high: float) -> dict:
    """The facts with [low, high] as the range (a scene's [ranges]): it may only narrow."""
    base = InputDomain("", "", type, **facts)
    if low < base.low or high > base.high or low > high:
        raise DomainError(f"[{low}, {high}] must narrow the declared range [{base.low}, {base.high}]")
    lo, hi = base.typical
    typical = (max(lo, low), min(hi, high)) if max(lo, low) <= min(hi, high) else (low, high)
    return {**facts, "low": float(low), "high": float(high), "typical": typical}


def input_domain(node: Node) -> InputDomain:
    """The domain of one input node: what the effect declared for it (in the trace in scope),
    else what its role and type allow."""
    role, name = node.attr
    t = node.type
    facts: dict = {}
    if role == "texture":
        facts.update(low=0.0, high=1.0, typical=(0.0, 1.0))
    if role == "varying" and t.is_vector and t.is_float and t.size == 3:  # int varyings are flat, not vectors
        facts.update(interpolated_vector=True, note="interpolated vector: any direction, any length including zero")
    scope = _DECLARED.get()
    if scope is not None:
        facts.update(scope.get((role, name), {}))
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
        return rng.uniform(domain.low, domain.high, size=texel_shape(texture_kind(t)))
    if domain.role == "builtin":  # f.front_facing: either; f.frag_coord: a pixel centre of a 2048-wide window
        if t.is_bool:
            return rng.random(n) < 0.5
        centres = np.floor(rng.uniform(0.0, 2048.0, size=(n, 2))) + 0.5
        return np.concatenate([centres, rng.uniform(0.0, 1.0, size=(n, 1)), np.ones((n, 1))], axis=1)
    if t.is_array:  # each element in the array's declared domain
        element = replace(domain, type=t.element, name=f"{domain.name}[]")
        return [random_value(element, n, rng, max_length) for _ in range(t.length)]
    if t.is_struct:  # each field in its type's default domain
        return {f: random_value(InputDomain(domain.role, f"{domain.name}.{f}", ft), n, rng, max_length)
                for f, ft in t.fields}
    shape = (n, t.size) if domain.role in ("varying", "attribute", "builtin") else t.shape
    if t.is_bool:
        return rng.integers(0, 2, size=shape).astype(bool)
    lo, hi = domain.typical
    lo, hi = max(lo, domain.low), min(hi, domain.high)
    per_sample = domain.role in ("varying", "attribute", "builtin")
    if domain.interpolated_vector:
        longest = min(max_length, domain.high) if math.isfinite(domain.high) else max_length
        lengths = np.exp(rng.uniform(math.log(1e-2), math.log(longest), size=(n, 1)))
        return unit_vectors(rng, n, t.size) * lengths
    if domain.unit:
        v = rng.uniform(lo, hi, size=(n if per_sample else 1, t.size))
        k = list(domain.unit)
        v[:, k] = unit_vectors(rng, v.shape[0], len(k))
        if domain.handedness:
            v[:, 3] = rng.choice([-1.0, 1.0], size=v.shape[0])
        return v if per_sample else v[0]
    if t.is_matrix:
        return random_matrix(domain, rng)
    if t.is_int:
        lo = max(math.ceil(lo), 0 if t.scalar == "uint" else -2 ** 31)
        hi = max(min(math.floor(hi), 2 ** 31 - 1), lo)
        return rng.integers(lo, hi + 1, size=shape).astype(np.int64)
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
