"""The NumPy interpreter: evaluates a stage on N samples in fp16, fp32 or fp64.

Values are structure-of-arrays (a vec3 is three arrays of N), so swizzles and constructors cost
nothing; every op runs through its row's NumPy function in the op table, which the constant
folder uses too. Textures are (H, W, 4) arrays in [0, 1], sampled bilinearly with repeat
wrapping; row i, column j is the texel centred at v = (i + 0.5) / H, u = (j + 0.5) / W. A texture
the stage samples with a bias or an explicit level gets a mip chain (2x2 box filter, as the
drivers are given it); a plainly sampled texture of a stage with no such sampling is read at its
base level, as a texture without mipmaps is. Derivatives and implicit levels of detail are taken
across 2x2 quads of consecutive samples: sample 4q + (x + 2y) is pixel (x, y) of quad q.
"""
from __future__ import annotations

import weakref
from collections import OrderedDict
from typing import Mapping

import numpy as np

from .ir import Node, Stage, param_dependence, regions
from .ops import AGGREGATE_OPS, OPS, REGION_OPS, where
from .sampling import Sampler, downsample_level, level_shape_ok
from .types import DEFAULT_SAMPLER, TEXTURE_DIMS, SamplerState, Type, sampler_of, texture_kind

# a loop that has not ended after this many iterations on some sample is taken for one that never ends
MAX_ITERATIONS = 1 << 16

INT_DTYPES = {"int": np.int32, "uint": np.uint32, "bool": np.bool_}

DTYPES = {"fp16": np.float16, "fp32": np.float32, "fp64": np.float64}


class InterpError(ValueError):
    """Inputs that do not fit the stage: the message names the input and what was expected."""


class TextureData:
    """A texture as levels of float64 arrays; level 0 is what the user gave. `kind` and `sampler`
    are the texture type's (dsl.types): a 2D texture's levels are (H, W, 4), the other kinds'
    shapes are in dsl/sampling.py."""

    def __init__(self, name: str, texels: np.ndarray, mipmapped: bool, kind: str = "2d",
                 sampler: SamplerState | None = None):
        texels = np.asarray(texels, dtype=np.float64)
        want = level_shape_ok(texels, kind)
        if want is not None:
            raise InterpError(f"texture {name}: a {kind} texture is an array of shape {want}, got {texels.shape}")
        self.name = name
        self.kind = kind
        self.sampler = sampler or DEFAULT_SAMPLER
        self.levels = [texels]
        self._planes: dict[tuple[int, type], tuple[np.ndarray, ...]] = {}
        if mipmapped:
            dims = texels.shape[:3] if kind == "3d" else texels.shape[-3:-1]
            if any(d & (d - 1) for d in dims):
                raise InterpError(f"texture {name}: a mipmapped texture needs power-of-two sizes, got "
                                  f"{'x'.join(map(str, dims))}")
            while max(self.levels[-1].shape[:3] if kind == "3d" else self.levels[-1].shape[-3:-1]) > 1:
                self.levels.append(downsample_level(self.levels[-1], kind))

    @property
    def plain(self) -> bool:
        """The flagship's case, which the fast path below serves: 2D, default state."""
        return self.kind == "2d" and self.sampler == DEFAULT_SAMPLER

    def planes(self, level: int, dtype) -> tuple[np.ndarray, ...]:
        """The level as four flat channel planes with a one-texel border copied from the opposite
        edges, so the four texels of a bilinear footprint never need wrapping (repeat mode)."""
        key = (level, dtype)
        hit = self._planes.get(key)
        if hit is None:
            tex = self.levels[level]
            padded = np.concatenate([tex[-1:], tex, tex[:1]], axis=0)
            padded = np.concatenate([padded[:, -1:], padded, padded[:, :1]], axis=1)
            hit = tuple(np.ascontiguousarray(padded[:, :, c], dtype=dtype).reshape(-1) for c in range(4))
            self._planes[key] = hit
        return hit

    def footprint(self, level: int, u: np.ndarray, v: np.ndarray):
        """Where a bilinear sample reads in the padded planes: the index of its top-left texel
        and the blend weights along u and v (float64, so coordinates keep their precision)."""
        h, w, _ = self.levels[level].shape
        u = np.asarray(u, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        x = u - np.floor(u)  # repeat wrapping first, so the footprint lies inside the border
        x *= w
        x -= 0.5
        y = v - np.floor(v)
        y *= h
        y -= 0.5
        x0 = np.floor(x)
        y0 = np.floor(y)
        x -= x0
        y -= y0
        y0 *= w + 2
        y0 += x0
        index = y0.astype(np.intp)
        index += w + 3  # the border row and column
        # a coordinate that is not finite has no texel; keep its (NaN) sample inside the planes
        np.clip(index, 0, (h + 2) * (w + 2) - w - 4, out=index)
        return index, x, y

    def bilinear_channels(self, level: int, u, v, dtype=np.float64, footprint=None,
                          channels: frozenset[int] | None = None) -> tuple[np.ndarray, ...]:
        """A bilinear sample of `level` at (u, v): four channel arrays of `dtype` (None in place of
        a channel not among `channels`, when given)."""
        w = self.levels[level].shape[1]
        shared = footprint if isinstance(footprint, SharedFootprint) else \
            SharedFootprint(footprint if footprint is not None else self.footprint(level, u, v))
        right, below, below_right = shared.neighbours(w)
        index, (fx, fy) = shared.index, shared.weights(dtype)
        out = []
        for c, plane in enumerate(self.planes(level, dtype)):
            if channels is not None and c not in channels:
                out.append(None)
                continue
            top = plane.take(index)
            top_right = plane.take(right)
            bottom = plane.take(below)
            bottom_right = plane.take(below_right)
            top_right -= top
            top_right *= fx
            top += top_right
            bottom_right -= bottom
            bottom_right *= fx
            bottom += bottom_right
            bottom -= top
            bottom *= fy
            top += bottom
            out.append(top)
        return tuple(out)

    def bilinear(self, level: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """A bilinear sample of `level` at (u, v), as an (N, 4) float64 array."""
        return np.stack(self.bilinear_channels(level, u, v), axis=1)


# The textures of recent calls, with a copy of the bytes they were built from: evaluating a stage
# again on the same texture arrays (a check's batches, a benchmark) reuses their mip chains and
# padded planes. A texture is reused only if the same array object still holds the same bytes,
# so changing an array in place is seen.
_TEXTURES: "OrderedDict[tuple, tuple[np.ndarray, np.ndarray, TextureData]]" = OrderedDict()
_TEXTURES_KEPT = 8


def _bits(texels: np.ndarray) -> np.ndarray:
    """The array's bytes as unsigned integers of its item size: equal bits compare equal, NaN too."""
    return texels.reshape(-1).view(f"u{texels.itemsize}")


def texture_data(name: str, texels, mipmapped: bool, kind: str = "2d",
                 sampler: SamplerState | None = None) -> TextureData:
    """TextureData(name, texels, mipmapped, kind, sampler), the same object as last time for unchanged texels."""
    if not isinstance(texels, np.ndarray) or texels.dtype.kind != "f" or texels.itemsize not in (2, 4, 8) \
            or not texels.flags.c_contiguous:
        return TextureData(name, texels, mipmapped, kind, sampler)
    key = (id(texels), name, mipmapped, kind, sampler)
    hit = _TEXTURES.get(key)
    if hit is not None and hit[0] is texels and hit[1].shape == texels.shape and hit[1].dtype == texels.dtype \
            and np.array_equal(_bits(hit[1]), _bits(texels)):
        _TEXTURES.move_to_end(key)
        return hit[2]
    data = TextureData(name, texels, mipmapped, kind, sampler)
    _TEXTURES[key] = (texels, texels.copy(), data)
    while len(_TEXTURES) > _TEXTURES_KEPT:
        _TEXTURES.popitem(last=False)
    return data


class SharedFootprint:
    """A footprint (TextureData.footprint) that textures of one size sampled at one coordinate
    share: its neighbour indices and its weights in each precision are derived once."""

    def __init__(self, footprint: tuple):
        self.index, self._fx, self._fy = footprint
        self._weights: dict = {}
        self._neighbours: dict = {}

    def weights(self, dtype) -> tuple[np.ndarray, np.ndarray]:
        hit = self._weights.get(dtype)
        if hit is None:
            hit = self._weights[dtype] = (self._fx.astype(dtype, copy=False), self._fy.astype(dtype, copy=False))
        return hit

    def neighbours(self, width: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The right, lower and lower right texels' indices in planes `width` + 2 texels wide."""
        hit = self._neighbours.get(width)
        if hit is None:
            index = self.index
            hit = self._neighbours[width] = (index + 1, index + (width + 2), index + (width + 3))
        return hit


def downsample(level: np.ndarray) -> np.ndarray:
    """One mip level down: the mean of each 2x2 block (a 1-wide side stays 1 wide)."""
    h, w, _ = level.shape
    if h > 1:
        level = 0.5 * (level[0::2] + level[1::2])
    if w > 1:
        level = 0.5 * (level[:, 0::2] + level[:, 1::2])
    return level


TEXEL_REACH = 2.0 ** 24  # texels from the origin beyond which a texture coordinate addresses no texel (Context.sample)


def _sampling_dtype(dtype):
    # texels are filtered in fp32 when shading in fp16, as texture units do; fp64 keeps fp64
    return np.float64 if dtype == np.float64 else np.float32


class Context:
    """What ops that need more than their operands (textures, derivatives) read."""

    def __init__(self, dtype, n: int):
        self.dtype = dtype
        self.n = n
        self._footprints: list[tuple] = []  # (u, v, level shape, footprint): shared by textures of one size
        # the channels the current plain sample's users read (None: all); set by the run loop
        self.channels: frozenset[int] | None = None

    def derivative(self, x, axis: str):
        x = np.asarray(x)
        if x.ndim == 0:
            return self.dtype(0)
        if self.n % 4:
            raise InterpError(f"derivatives need samples in 2x2 quads: N must be a multiple of 4, got {self.n}")
        q = x.reshape(-1, 4)
        d = np.empty_like(q)
        if axis == "x":  # fine derivatives: each row of the quad its own difference
            np.subtract(q[:, 1], q[:, 0], out=d[:, 0])
            np.subtract(q[:, 3], q[:, 2], out=d[:, 2])
            d[:, 1] = d[:, 0]
            d[:, 3] = d[:, 2]
        else:
            np.subtract(q[:, 2], q[:, 0], out=d[:, 0])
            np.subtract(q[:, 3], q[:, 1], out=d[:, 1])
            d[:, 2] = d[:, 0]
            d[:, 3] = d[:, 1]
        return d.reshape(-1).astype(self.dtype, copy=False)

    def _implicit_lod(self, tex: TextureData, u, v):
        h, w, _ = tex.levels[0].shape
        dudx, dvdx = self.derivative(u, "x").astype(np.float64), self.derivative(v, "x").astype(np.float64)
        dudy, dvdy = self.derivative(u, "y").astype(np.float64), self.derivative(v, "y").astype(np.float64)
        rho = np.maximum(np.hypot(dudx * w, dvdx * h), np.hypot(dudy * w, dvdy * h))
        with np.errstate(divide="ignore"):
            return np.log2(rho)

    def _footprint(self, tex: TextureData, uv):
        shape = tex.levels[0].shape
        for u0, v0, shape0, hit in self._footprints:
            if u0 is uv[0] and v0 is uv[1] and shape0 == shape:
                return hit
        hit = SharedFootprint(tex.footprint(0, np.broadcast_to(uv[0], (self.n,)), np.broadcast_to(uv[1], (self.n,))))
        self._footprints.append((uv[0], uv[1], shape, hit))
        return hit

    def sample(self, tex: TextureData, uv, mode: str, level, offset=None):
        """The texture's channels at `uv`. Where a coordinate, an explicit level or a bias is not
        finite, no API defines the result (GL and Vulkan turn coordinates into texel indices that
        do not exist; WGSL calls it indeterminate), and neither where a coordinate lies TEXEL_REACH
        texels or more from the origin: fp32 no longer tells neighbouring texels apart there, and a
        GPU's conversion to a texel index overflows (llvmpipe returns NaN). Both are NaN here: it
        reaches the colour, and `check` finds no value there to compare a target with."""
        rgba = self._sample_finite(tex, uv, mode, level, offset)
        undefined = np.zeros(self.n, dtype=bool)
        with np.errstate(invalid="ignore", over="ignore"):
            for c in list(uv) + ([level] if mode in ("lod", "bias") else []):
                if c is not None and np.issubdtype(np.asarray(c).dtype, np.floating):
                    undefined |= ~np.isfinite(np.broadcast_to(np.asarray(c), (self.n,)))
            if tex.kind != "cube":  # a cube's direction is divided by its major axis first
                for c, size in zip(uv, Sampler(tex).size(0)):  # (x, y[, z]): a layer or a depth reference is not a position
                    undefined |= np.abs(np.broadcast_to(np.asarray(c, dtype=np.float64), (self.n,))) * size >= TEXEL_REACH
        if not undefined.any():
            return rgba
        return tuple(None if c is None else np.where(undefined, np.nan, c).astype(c.dtype, copy=False) for c in rgba)

    def _sample_finite(self, tex: TextureData, uv, mode: str, level, offset=None):
        if not tex.plain or offset is not None or mode == "grad":
            return self._sample_general(tex, uv, mode, level, offset)
        u = np.broadcast_to(np.asarray(uv[0]), (self.n,))
        v = np.broadcast_to(np.asarray(uv[1]), (self.n,))
        sampling = _sampling_dtype(self.dtype)
        if mode == "plain" and len(tex.levels) == 1:
            rgba = tex.bilinear_channels(0, u, v, sampling, self._footprint(tex, uv), self.channels)
        else:
            if mode == "lod":
                lod = np.broadcast_to(np.asarray(level, dtype=np.float64), (self.n,))
            else:
                lod = self._implicit_lod(tex, u, v)
                if mode == "bias":
                    lod = lod + np.asarray(level, dtype=np.float64)
            rgba = trilinear_channels(tex, u, v, lod, sampling)
        return tuple(None if c is None else c.astype(self.dtype, copy=False) for c in rgba)

    def texture_size(self, tex: TextureData, level):
        return Sampler(tex).dimensions(level)

    def texel_fetch(self, tex: TextureData, coord, level):
        rgba = Sampler(tex).texel(coord, level).astype(self.dtype)
        return tuple(rgba[:, c] for c in range(4))

    def _sample_general(self, tex: TextureData, coord, mode: str, level, offset):
        """Any kind and sampler state (dsl/sampling.py); a shadow texture gives one component."""
        coord = [np.broadcast_to(np.asarray(c, dtype=np.float64), (self.n,)) for c in coord]
        sampler = Sampler(tex)
        face = sampler.cube_st(coord) if tex.kind == "cube" else None
        dims = 3 if tex.kind == "cube" else TEXTURE_DIMS[tex.kind]
        lam = None
        if len(tex.levels) > 1:
            if mode == "lod":
                lam = np.asarray(level, dtype=np.float64)
            else:
                if mode == "grad":
                    derivatives = [[np.broadcast_to(np.asarray(c, dtype=np.float64), (self.n,)) for c in g]
                                   for g in level]
                else:
                    derivatives = [[self.derivative(c, axis).astype(np.float64) for c in coord[:dims]]
                                   for axis in ("x", "y")]
                with np.errstate(divide="ignore", invalid="ignore"):
                    lam = np.log2(sampler.rho(derivatives, coord, face))
                if mode == "bias":
                    lam = lam + np.asarray(level, dtype=np.float64)
        rgba = sampler.sample(coord, lam, offset)
        # texels are filtered in fp32 by the drivers: round as they do, then to the shading precision
        rgba = rgba.astype(_sampling_dtype(self.dtype)).astype(self.dtype)
        if tex.kind == "2d_shadow":
            return (rgba[:, 0],)
        return tuple(rgba[:, c] for c in range(4))


def trilinear_channels(tex: TextureData, u, v, lod, dtype=np.float64) -> tuple[np.ndarray, ...]:
    """GL_LINEAR_MIPMAP_LINEAR: blend the two nearest levels; at or below level 0, the base level."""
    top = len(tex.levels) - 1
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    lod = np.clip(np.nan_to_num(lod, nan=0.0, posinf=top, neginf=0.0), 0.0, top)
    lo = np.floor(lod).astype(np.int64)
    frac = (lod - lo).astype(dtype)
    out = np.zeros((4, len(u)), dtype=dtype)
    for level in np.unique(lo):
        mask = lo == level
        a = np.stack(tex.bilinear_channels(int(level), u[mask], v[mask], dtype))
        if level < top:
            b = np.stack(tex.bilinear_channels(int(level) + 1, u[mask], v[mask], dtype))
            t = frac[mask]
            a = a * (1 - t) + b * t
        out[:, mask] = a
    return tuple(out)


def mipmapped_textures(stage: Stage) -> set[str]:
    """Textures with mip levels: those whose sampler state filters between levels, and those of the
    default state sampled with a bias, an explicit level or gradients anywhere in the stage."""
    sampled = {n.args[0].attr[1] for n in stage.nodes() if n.op in ("sample_bias", "sample_lod", "sample_grad")}
    return {n.attr[1] for n in stage.inputs if n.type.is_texture and (
        sampler_of(n.type).mipmap not in (None, "auto") or
        sampler_of(n.type).mipmap == "auto" and n.attr[1] in sampled)}


def _components(name: str, node: Node, value, n: int, dtype):
    t = node.type
    role = node.attr[0]
    if role == "builtin" and t.is_bool:  # front_facing, per sample
        return (np.broadcast_to(np.asarray(value).astype(bool).reshape(-1), (n,)).copy(),)
    if role in ("varying", "attribute", "builtin"):
        arr = np.asarray(value)
        want = (n,) if t.size == 1 and arr.ndim == 1 else (n, t.size)
        if arr.shape != want and arr.shape != (n, t.size):
            raise InterpError(f"input {name}: a {role} {t.name} takes shape ({n}, {t.size}), got {arr.shape}")
        arr = arr.reshape(n, t.size)
        kind = INT_DTYPES.get(t.scalar, dtype)
        if t.is_int and arr.dtype.kind == "f" and not np.array_equal(arr, np.round(arr)):
            raise InterpError(f"input {name}: a {role} {t.name} takes integers, got {arr.dtype} values with fractions")
        return tuple(np.ascontiguousarray(arr[:, i].astype(np.int64) if t.is_int else arr[:, i], dtype=kind)
                     for i in range(t.size))
    return uniform_value(name, t, value, dtype)


def uniform_value(name: str, t: Type, value, dtype):
    """A uniform's value as the interpreter holds it: the tuple of its components (matrices
    column-major), or for an array or a struct the tuple of its members' values. An array is
    given as a sequence of its elements (an array of numbers as a NumPy array too), a struct as a
    {field: value} mapping, an array of structs as a sequence of mappings or one mapping of
    per-field sequences."""
    if t.is_array:
        if isinstance(value, dict) and t.element.is_struct:
            try:
                value = [{f: value[f][k] for f, _ in t.element.fields} for k in range(t.length)]
            except (KeyError, IndexError, TypeError) as err:
                raise InterpError(f"input {name}: {t.name} as fields of arrays: {err!r}") from None
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != t.length:
            raise InterpError(f"input {name}: a uniform {t.name} takes {t.length} elements")
        return tuple(uniform_value(f"{name}[{k}]", t.element, value[k], dtype) for k in range(t.length))
    if t.is_struct:
        if not isinstance(value, dict) or set(value) != {f for f, _ in t.fields}:
            raise InterpError(f"input {name}: a uniform {t.name} takes a mapping of exactly its fields "
                              f"({', '.join(f for f, _ in t.fields)})")
        return tuple(uniform_value(f"{name}.{f}", ft, value[f], dtype) for f, ft in t.fields)
    arr = np.asarray(value)
    want = t.shape
    if arr.shape != want:
        raise InterpError(f"input {name}: a uniform {t.name} takes shape {want}, got {arr.shape}")
    if t.is_matrix:
        rows = t.shape[0]
        flat = arr.astype(np.float64).T.reshape(-1)  # column-major: column c, row r at c * rows + r
        assert flat.size == rows * rows
        return tuple(dtype(x) for x in flat)
    kind = INT_DTYPES.get(t.scalar)
    if kind is not None:
        if t.is_int and not np.array_equal(arr, np.round(arr.astype(np.float64))):
            raise InterpError(f"input {name}: a uniform {t.name} takes integers, got {arr.tolist()}")
        return tuple(kind(int(x)) if t.is_int else kind(bool(x)) for x in arr.reshape(-1))
    return tuple(dtype(x) for x in arr.reshape(-1))


def input_names(stage: Stage) -> list[str]:
    return [n.attr[1] for n in stage.inputs]


def evaluate(stage: Stage, inputs: Mapping[str, object], precision: str = "fp32",
             n: int | None = None) -> dict[str, np.ndarray]:
    """Run `stage` on per-sample inputs; returns each output as an (N, k) array of the precision."""
    values, n, dtype = _run(stage, inputs, precision, n, keep_all=False)
    result = {}
    for out in stage.outputs:
        components = values[id(out.node)]
        t = out.node.type
        array = np.empty((n, len(components)), dtype=INT_DTYPES.get(t.scalar, dtype))
        for i, c in enumerate(components):
            array[:, i] = c
        result[out.name] = array
    return result


def evaluate_node_values(stage: Stage, inputs: Mapping[str, object], precision: str = "fp32",
                         n: int | None = None) -> dict[int, tuple]:
    """Every node's components by id(node), for per-op error attribution."""
    return _run(stage, inputs, precision, n)[0]


def check_inputs(stage: Stage, inputs: Mapping[str, object]) -> None:
    expected = input_names(stage)
    missing = [k for k in expected if k not in inputs]
    unknown = [k for k in inputs if k not in expected]
    if missing or unknown:
        parts = []
        if missing:
            parts.append(f"missing {', '.join(missing)}")
        if unknown:
            parts.append(f"unknown {', '.join(unknown)}")
        raise InterpError(f"{'; '.join(parts)}; the {stage.kind} stage expects exactly: {', '.join(expected) or 'nothing'}")


def scope_key(holder: Node):
    """What a region node's bodies are filed under: the node, or for a call its function, whose
    one body every call shares. A function by value: passes that rewrite each call's regions
    make equal Function objects of one body, which must share it too."""
    return holder.attr if holder.op == "call" else id(holder)


def _run_region(ctx, attr, *args):
    raise AssertionError("control flow runs through _Region, not as an op")


def _step(node: Node) -> tuple:
    fn = None if node.is_const else _run_region if node.op in REGION_OPS else OPS[node.op].numpy
    return (id(node), node, fn, node.attr, tuple(id(a) for a in node.args))


class _Scopes:
    """Where each node of a stage is computed. A node that depends on a region's parameters is
    computed in that region's body (the innermost such region); one that depends on none, at the
    top level. Then each node sinks into a branch (a cond's side) that holds all its uses, so a
    loop that only one side runs runs masked, on that side's lanes; nothing sinks into a loop or
    a function body, where it would be computed again on every iteration or call."""

    def __init__(self, nodes: list[Node], outputs: frozenset = frozenset()):
        self.deps = param_dependence(nodes)
        holders = [n for n in nodes if n.op in REGION_OPS]
        own_scope: dict[int, tuple] = {}  # param id -> (scope key, region index)
        holder_of: dict[int, Node] = {}  # scope key -> a holder (every call of a function shares its body)
        for holder in holders:
            holder_of[scope_key(holder)] = holder
            for w, r in enumerate(regions(holder)):
                for p in r.params:
                    own_scope[id(p)] = (scope_key(holder), w)
        scope: dict[int, tuple | None] = {}
        parent: dict[tuple, tuple | None] = {}
        # the scope by dependence: the region whose parameters the node depends on, innermost
        # (an enclosing region's parameters are captured by the inner region node too)
        for node in reversed(nodes):  # users first: a holder is placed before its bodies' nodes
            if node.op == "param":
                continue
            scope[id(node)] = self._innermost(self.deps[id(node)], own_scope, holder_of)
        users: dict[int, list] = {}
        for node in nodes:
            for a in node.args:
                users.setdefault(id(a), []).append(id(node))
        result_scopes: dict[int, list] = {}
        for holder in holders:
            for w, r in enumerate(regions(holder)):
                for res in r.results:
                    result_scopes.setdefault(id(res), []).append((scope_key(holder), w))
        for node in reversed(nodes):  # users before operands: a use's scope is final when asked
            key = id(node)
            if node.op == "param":
                continue
            if node.op in REGION_OPS:  # its bodies sit in its scope; a function's body is isolated: top
                for w in range(len(regions(node))):
                    parent[(scope_key(node), w)] = None if node.op == "call" else scope[key]
            if node.is_input or node.is_const:
                continue  # the stage's inputs and constants are there from the start
            uses = [scope[u] for u in users.get(key, ()) if u in scope] + result_scopes.get(key, [])
            if key in outputs:  # a stage output is read at the top level
                uses.append(None)
            if not uses:
                continue
            scope[key] = self._sunk(scope[key], uses, parent, holder_of)
        self.scope = scope
        self.top = [n for n in nodes if n.op != "param" and scope[id(n)] is None]
        self.bodies: dict[int, tuple[list, ...]] = {scope_key(h): tuple([] for _ in regions(h)) for h in holders}
        for node in nodes:
            where_ = scope.get(id(node))
            if node.op != "param" and where_ is not None:
                self.bodies[where_[0]][where_[1]].append(_step(node))
        # everything a region node reads from the top level, directly or through its bodies:
        # those values stay alive until it has run
        self.captures: dict[int, tuple[int, ...]] = {}
        for holder in holders:
            if scope[id(holder)] is None:
                self.captures[id(holder)] = tuple(self._top_reads(holder))

    def _innermost(self, d: frozenset, own_scope: dict, holder_of: dict):
        if not d:
            return None
        candidates = {own_scope[p] for p in d}
        if len(candidates) == 1:
            return candidates.pop()
        # nested regions: an inner region's holder depends on the outer ones' parameters
        for c in candidates:
            around = {own_scope[p] for p in self.deps[id(holder_of[c[0]])]}
            if candidates - {c} <= around:
                return c
        raise InterpError("a value depends on the parameters of regions that are not nested")

    @staticmethod
    def _sunk(current, uses: list, parent: dict, holder_of: dict):
        """The innermost scope below `current`, entered through cond sides only, that holds
        every use (`current` itself when there is none)."""
        paths = []
        for u in uses:
            chain = []
            while u is not None and u != current:
                chain.append(u)
                u = parent[u]
            if u != current:
                return current  # a use outside: cannot happen for a legal placement, stay
            paths.append(chain[::-1])  # from just inside `current` down to the use
        best = current
        for depth in range(min(len(p) for p in paths)):
            candidate = paths[0][depth]
            if any(p[depth] != candidate for p in paths) or holder_of[candidate[0]].op != "cond":
                break
            best = candidate
        return best

    def _top_reads(self, holder: Node) -> list[int]:
        seen: dict[int, None] = {}
        stack = [holder]
        while stack:
            h = stack.pop()
            reads = list(h.args) + [res for r in regions(h) for res in r.results]
            for steps in self.bodies[scope_key(h)]:
                for _key, node, _fn, _attr, _args in steps:
                    reads.extend(node.args)
                    if node.op in REGION_OPS:
                        stack.append(node)
            for a in reads:
                if a.op != "param" and self.scope[id(a)] is None:
                    seen[id(a)] = None
        return list(seen)


class _Plan:
    """How to run one stage, worked out once: the steps in order, and after which step each
    value is last needed, so its buffers go back to the allocator while the stage runs."""

    def __init__(self, stage: Stage):
        all_nodes = stage.nodes()
        self.mipmapped = mipmapped_textures(stage)
        self.inputs = [(id(node), node) for node in stage.inputs]
        declared = {id(node) for node in stage.inputs}
        self.scopes = (_Scopes(all_nodes, frozenset(id(o.node) for o in stage.outputs))
                       if any(n.op in REGION_OPS for n in all_nodes) else None)
        nodes = self.scopes.top if self.scopes is not None else all_nodes
        self.steps = []  # (key, node, function or None for a constant, attr, operand keys)
        for node in nodes:
            if id(node) in declared:
                continue
            if node.is_input:
                raise InterpError(f"{stage.kind} stage: {node.attr[0]} {node.attr[1]} is used but not declared; "
                                  f"declared: {', '.join(input_names(stage)) or 'nothing'}")
            key, node, fn, attr, args = _step(node)
            if node.op in REGION_OPS:
                args = self.scopes.captures[key]
            self.steps.append((key, node, fn, attr, args))
        self.body_constants: dict[type, dict[int, tuple]] = {}
        last_use: dict[int, int] = {}
        for i, (_key, _node, _fn, _attr, args) in enumerate(self.steps):
            for a in args:
                last_use[a] = i
        kept = {id(out.node) for out in stage.outputs}
        self.frees: list[tuple[int, ...]] = [() for _ in self.steps]
        by_step: dict[int, list[int]] = {}
        for key, i in last_use.items():
            if key not in kept:
                by_step.setdefault(i, []).append(key)
        for i, keys in by_step.items():
            self.frees[i] = tuple(keys)
        self.reuse = self._buffers_to_reuse(nodes, kept, last_use)
        # a sample whose every user is a swizzle fetches only the channels they pick (the
        # flagship reads three of the normal map's four): step index -> those channels
        users: dict[int, list[Node]] = {}
        for node in all_nodes:
            for a in node.args:
                users.setdefault(id(a), []).append(node)
            if node.op in REGION_OPS:  # a region's result is read whole, by the region's node
                for r in regions(node):
                    for res in r.results:
                        users.setdefault(id(res), []).append(node)
        self.channels: dict[int, frozenset[int]] = {}
        for i, (key, node, _fn, _attr, _args) in enumerate(self.steps):
            readers = users.get(key, [])
            if node.op == "sample" and key not in kept and readers and all(u.op == "swizzle" for u in readers) \
                    and (self.scopes is None or all(not self.scopes.deps[id(u)] for u in readers)):
                wanted = frozenset(c for u in readers for c in u.attr)
                if len(wanted) < 4:
                    self.channels[i] = wanted
        self._constants: dict[type, dict[int, tuple]] = {}

    def _buffers_to_reuse(self, nodes, kept, last_use) -> dict[int, tuple]:
        """step index -> per result component, (operand, component) whose array the step may
        overwrite (ufunc out=), or None. Swizzles and constructors share their operands' arrays,
        so an array is followed to the op that made it; it is overwritten only when it was made
        by an op of this plan (never a user's input), nothing reads it after this step, and this
        step reads it once. Saves allocating and faulting in a fresh array per component."""
        origin: dict[int, list] = {}  # node key -> per component: (maker key, component) or None
        ours: set[tuple] = set()  # arrays made by a step here: a ufunc op or a plain sample
        for node in nodes:
            key = id(node)
            if not node.type.is_numeric or node.op in REGION_OPS:
                origin[key] = []  # aggregates, tuples and control flow: never overwritten
            elif node.is_const:
                origin[key] = [None] * max(node.type.size, 1)
            elif node.is_input:
                origin[key] = [("input", key, c) for c in range(max(node.type.size, 1))]
            elif node.op == "swizzle" and origin[id(node.args[0])]:
                origin[key] = [origin[id(node.args[0])][c] for c in node.attr]
            elif node.op == "construct" and all(origin[id(a)] for a in node.args):
                origin[key] = [o for a in node.args for o in origin[id(a)]]
            else:
                origin[key] = [(key, c) for c in range(max(node.type.size, 1))]
                if node.type.is_float and (node.op == "sample" or _ufunc_of(OPS[node.op].numpy) is not None):
                    ours.update(origin[key])
        # an array an aggregate or a region holds (or may hand on unchanged: an element, a value
        # a branch returns, a loop's initial value) is never overwritten
        for step in self.steps:
            node = step[1]
            if node.op in AGGREGATE_OPS or node.op in REGION_OPS:
                for a in step[4]:
                    ours.difference_update(o for o in origin.get(a, ()) if o is not None)
        alive: dict[tuple, float] = {}  # array -> the last step any value holding it is read
        for node in nodes:
            end = float("inf") if id(node) in kept else last_use.get(id(node), -1)
            for o in origin[id(node)]:
                if o is not None:
                    alive[o] = max(alive.get(o, -1), end)
        reuse: dict[int, tuple] = {}
        for i, (key, node, fn, _attr, args) in enumerate(self.steps):
            if fn is None or _ufunc_of(fn) is None or not node.type.is_float \
                    or any(not origin[a] for a in args):
                continue
            size = max(len(origin[a]) for a in args)
            reads: dict[tuple, int] = {}
            for j in range(size):
                for a in args:
                    o = origin[a][j] if len(origin[a]) > 1 else origin[a][0]
                    if o is not None:
                        reads[o] = reads.get(o, 0) + 1
            plan = []
            taken: set[tuple] = set()
            for j in range(size):
                choice = None
                for p, a in enumerate(args):
                    q = j if len(origin[a]) > 1 else 0
                    o = origin[a][q]
                    if o in ours and o not in taken and alive.get(o) == i and reads.get(o) == 1:
                        choice = (p, q)
                        taken.add(o)
                        break
                plan.append(choice)
            if any(c is not None for c in plan):
                reuse[i] = tuple(plan)
        return reuse

    def constants(self, dtype) -> dict[int, tuple]:
        hit = self._constants.get(dtype)
        if hit is None:
            steps = list(self.steps)
            if self.scopes is not None:
                steps += [step for bodies in self.scopes.bodies.values() for body in bodies for step in body]
            hit = {key: tuple(_constant_of(node.type, v, dtype) for v in node.attr)
                   for key, node, fn, _attr, _args in steps if fn is None}
            self._constants[dtype] = hit
        return hit


_FLT_MIN = float(np.finfo(np.float32).tiny)


def _constant_of(t: Type, value, dtype):
    kind = INT_DTYPES.get(t.scalar)
    return kind(value) if kind is not None else _constant(value, dtype)


def _constant(value: float, dtype):
    # fp32's smallest normal is the guard floor (passes/guards.py): in half precision it is half's
    # smallest normal, as a half shader writes HALF_MIN where a float one writes FLT_MIN
    if abs(value) == _FLT_MIN and dtype == np.float16:
        return dtype(np.copysign(np.finfo(np.float16).tiny, value))
    return dtype(value)


_PLANS: "weakref.WeakKeyDictionary[Stage, _Plan]" = weakref.WeakKeyDictionary()


def _plan(stage: Stage) -> _Plan:
    plan = _PLANS.get(stage)
    if plan is None:
        plan = _Plan(stage)
        _PLANS[stage] = plan
    return plan


def _run(stage: Stage, inputs: Mapping[str, object], precision: str, n: int | None, keep_all: bool = True):
    if precision not in DTYPES:
        raise InterpError(f"precision {precision!r}: accepted are fp16, fp32 and fp64")
    dtype = DTYPES[precision]
    check_inputs(stage, inputs)
    if n is None:
        n = _sample_count(stage, inputs)
    plan = _plan(stage)
    ctx = Context(dtype, n)
    values: dict[int, tuple] = {}
    for key, node in plan.inputs:
        name = node.attr[1]
        values[key] = (texture_data(name, inputs[name], name in plan.mipmapped, texture_kind(node.type),
                                    node.type.sampler) if node.type.is_texture
                       else _components(name, node, inputs[name], n, dtype))
    constants = plan.constants(dtype)
    channels = {} if keep_all else plan.channels  # every node's whole value is asked for: fetch all
    reuse = {} if keep_all else plan.reuse  # ... and kept, so no array may be overwritten
    with np.errstate(all="ignore"):
        for i, ((key, _node, fn, attr, args), frees) in enumerate(zip(plan.steps, plan.frees)):
            if fn is None:
                values[key] = constants[key]
            elif _node.op in REGION_OPS:
                ctx.channels = None
                values[key] = _Region(plan, ctx, constants).run(_node, values, None)
            elif i in reuse:
                values[key] = _in_place(fn.per_component, [values[a] for a in args], reuse[i], n)
            else:
                ctx.channels = channels.get(i)
                values[key] = fn(ctx, attr, *[values[a] for a in args])
            if not keep_all:
                for dead in frees:
                    del values[dead]
    return values, n, dtype


class _Region:
    """Runs structured control flow as a GPU does, as masked SIMD over the samples: `active` is
    the samples (lanes) still running, or None for all of them. A branch runs on the lanes that
    take it (both sides when they diverge, each masked) and a loop iterates until every active
    lane has left it; a lane's values change only while it is active. Derivatives inside a
    divergent branch are taken across the whole quad, as if its helper lanes ran it (GLSL leaves
    them undefined there)."""

    def __init__(self, plan: _Plan, ctx: Context, constants: dict):
        self.plan, self.ctx, self.constants = plan, ctx, constants

    def body(self, holder: Node, which: int, env: dict, active) -> dict:
        env = dict(env)
        for key, node, fn, attr, args in self.plan.scopes.bodies[scope_key(holder)][which]:
            if fn is None:
                env[key] = self.constants[key]
            elif node.op in REGION_OPS:
                env[key] = self.run(node, env, active)
            else:
                env[key] = fn(self.ctx, attr, *[env[a] for a in args])
        return env

    def results(self, holder: Node, which: int, env: dict, active, bound: tuple = ()) -> tuple:
        region = regions(holder)[which]
        env = dict(env)
        for p, value in zip(region.params, bound):
            env[id(p)] = value
        env = self.body(holder, which, env, active)
        return tuple(env[id(r)] for r in region.results)

    def run(self, node: Node, env: dict, active):
        args = [env[id(a)] for a in node.args]
        if node.op == "call":
            return self.results(node, 0, env, active, tuple(args))[0]
        if node.op == "cond":
            pred = np.asarray(args[0][0])
            if pred.ndim == 0:
                return self.results(node, 0 if bool(pred) else 1, env, active)
            taken = pred if active is None else pred & active
            skipped = ~pred if active is None else ~pred & active
            if not skipped.any():
                return self.results(node, 0, env, active)
            if not taken.any():
                return self.results(node, 1, env, active)
            return where(pred, self.results(node, 0, env, taken), self.results(node, 1, env, skipped))
        if node.op == "for":
            (low,), (high,), carried = args[0], args[1], tuple(args[2:])
            i = np.asarray(low, dtype=np.int32)
            high = np.asarray(high, dtype=np.int32)
            for _ in range(MAX_ITERATIONS):
                live = i < high if active is None else (i < high) & active
                if not np.any(live):
                    return carried
                new = self.results(node, 0, env, live, ((i,), *carried))
                carried = new if np.all(live) else where(live, new, carried)
                i = (i + 1).astype(np.int32)
            raise InterpError(f"a counted loop made at {node.loc} ran {MAX_ITERATIONS} times on some sample")
        if node.op == "while":
            carried = tuple(args)
            live = active
            for _ in range(MAX_ITERATIONS):
                (test,) = self.results(node, 0, env, live, carried)
                test = np.asarray(test[0])
                live = test if live is None else test & live
                if not np.any(live):
                    return carried
                new = self.results(node, 1, env, live, carried)
                carried = new if np.all(live) else where(live, new, carried)
            raise InterpError(f"the while loop made at {node.loc} ran {MAX_ITERATIONS} times on some sample: "
                              f"its condition never fails there")
        raise InterpError(f"unknown control flow {node.op}")


def _ufunc_of(fn) -> np.ufunc | None:
    """The NumPy ufunc an op row applies per component (dsl.ops.elementwise), if it is one."""
    f = getattr(fn, "per_component", None)
    return f if isinstance(f, np.ufunc) else None


def _in_place(ufunc, operands: list[tuple], reuse: tuple, n: int) -> tuple:
    """What dsl.ops.elementwise(ufunc) computes, writing component j into the operand array
    reuse[j] names where that array has the result's shape and type (so the values are the same)."""
    size = max(len(a) for a in operands)
    out = []
    for j in range(size):
        parts = [a[j] if len(a) > 1 else a[0] for a in operands]
        place = reuse[j]
        buffer = operands[place[0]][place[1]] if place is not None else None
        if isinstance(buffer, np.ndarray) and buffer.shape == (n,) and buffer.dtype == np.result_type(*parts):
            out.append(ufunc(*parts, out=buffer))
        else:
            out.append(ufunc(*parts))
    return tuple(out)


def _sample_count(stage: Stage, inputs: Mapping[str, object]) -> int:
    sizes = {np.asarray(inputs[n.attr[1]]).shape[0] for n in stage.inputs
             if n.attr[0] in ("varying", "attribute", "builtin")
             and np.asarray(inputs[n.attr[1]]).ndim >= 1}
    if len(sizes) > 1:
        raise InterpError(f"per-sample inputs disagree on the number of samples: {sorted(sizes)}")
    return sizes.pop() if sizes else 1
