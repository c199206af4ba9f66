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

from typing import Mapping

import numpy as np

from .ir import Node, Stage
from .ops import OPS

DTYPES = {"fp16": np.float16, "fp32": np.float32, "fp64": np.float64}


class InterpError(ValueError):
    """Inputs that do not fit the stage: the message names the input and what was expected."""


class TextureData:
    """A texture as levels of (H, W, 4) float64 arrays; level 0 is what the user gave."""

    def __init__(self, name: str, texels: np.ndarray, mipmapped: bool):
        texels = np.asarray(texels, dtype=np.float64)
        if texels.ndim != 3 or texels.shape[2] != 4 or texels.shape[0] < 1 or texels.shape[1] < 1:
            raise InterpError(f"texture {name}: expected an array of shape (H, W, 4), got {texels.shape}")
        self.name = name
        self.levels = [texels]
        if mipmapped:
            h, w, _ = texels.shape
            if h & (h - 1) or w & (w - 1):
                raise InterpError(f"texture {name}: a mipmapped texture needs power-of-two sizes, got {h}x{w}")
            while h > 1 or w > 1:
                self.levels.append(downsample(self.levels[-1]))
                h, w, _ = self.levels[-1].shape

    def bilinear(self, level: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        tex = self.levels[level]
        h, w, _ = tex.shape
        x = u * w - 0.5
        y = v * h - 0.5
        x0 = np.floor(x)
        y0 = np.floor(y)
        fx = (x - x0)[..., None]
        fy = (y - y0)[..., None]
        j0 = np.mod(x0, w).astype(np.int64)
        i0 = np.mod(y0, h).astype(np.int64)
        j1 = (j0 + 1) % w
        i1 = (i0 + 1) % h
        top = tex[i0, j0] * (1 - fx) + tex[i0, j1] * fx
        bottom = tex[i1, j0] * (1 - fx) + tex[i1, j1] * fx
        return top * (1 - fy) + bottom * fy


def downsample(level: np.ndarray) -> np.ndarray:
    """One mip level down: the mean of each 2x2 block (a 1-wide side stays 1 wide)."""
    h, w, _ = level.shape
    if h > 1:
        level = 0.5 * (level[0::2] + level[1::2])
    if w > 1:
        level = 0.5 * (level[:, 0::2] + level[:, 1::2])
    return level


class Context:
    """What ops that need more than their operands (textures, derivatives) read."""

    def __init__(self, dtype, n: int):
        self.dtype = dtype
        self.n = n

    def derivative(self, x, axis: str):
        x = np.asarray(x)
        if x.ndim == 0:
            return self.dtype(0)
        if self.n % 4:
            raise InterpError(f"derivatives need samples in 2x2 quads: N must be a multiple of 4, got {self.n}")
        q = x.reshape(-1, 4)
        if axis == "x":  # fine derivatives: each row of the quad its own difference
            row0, row1 = q[:, 1] - q[:, 0], q[:, 3] - q[:, 2]
            d = np.stack([row0, row0, row1, row1], axis=1)
        else:
            col0, col1 = q[:, 2] - q[:, 0], q[:, 3] - q[:, 1]
            d = np.stack([col0, col1, col0, col1], axis=1)
        return d.reshape(-1).astype(self.dtype, copy=False)

    def _implicit_lod(self, tex: TextureData, u, v):
        h, w, _ = tex.levels[0].shape
        dudx, dvdx = self.derivative(u, "x").astype(np.float64), self.derivative(v, "x").astype(np.float64)
        dudy, dvdy = self.derivative(u, "y").astype(np.float64), self.derivative(v, "y").astype(np.float64)
        rho = np.maximum(np.hypot(dudx * w, dvdx * h), np.hypot(dudy * w, dvdy * h))
        with np.errstate(divide="ignore"):
            return np.log2(rho)

    def sample(self, tex: TextureData, uv, mode: str, level):
        u = np.broadcast_to(np.asarray(uv[0], dtype=np.float64), (self.n,))
        v = np.broadcast_to(np.asarray(uv[1], dtype=np.float64), (self.n,))
        if mode == "plain" and len(tex.levels) == 1:
            rgba = tex.bilinear(0, u, v)
        else:
            if mode == "lod":
                lod = np.broadcast_to(np.asarray(level, dtype=np.float64), (self.n,))
            else:
                lod = self._implicit_lod(tex, u, v)
                if mode == "bias":
                    lod = lod + np.asarray(level, dtype=np.float64)
            rgba = trilinear(tex, u, v, lod)
        return tuple(np.ascontiguousarray(rgba[:, i]).astype(self.dtype) for i in range(4))


def trilinear(tex: TextureData, u, v, lod) -> np.ndarray:
    """GL_LINEAR_MIPMAP_LINEAR: blend the two nearest levels; at or below level 0, the base level."""
    top = len(tex.levels) - 1
    lod = np.clip(np.nan_to_num(lod, nan=0.0, posinf=top, neginf=0.0), 0.0, top)
    lo = np.floor(lod).astype(np.int64)
    frac = (lod - lo)[:, None]
    out = np.zeros((len(u), 4))
    for level in np.unique(lo):
        mask = lo == level
        a = tex.bilinear(int(level), u[mask], v[mask])
        if level < top:
            b = tex.bilinear(int(level) + 1, u[mask], v[mask])
            a = a * (1 - frac[mask]) + b * frac[mask]
        out[mask] = a
    return out


def mipmapped_textures(stage: Stage) -> set[str]:
    """Textures sampled with a bias or an explicit level anywhere in the stage."""
    return {n.args[0].attr[1] for n in stage.nodes() if n.op in ("sample_bias", "sample_lod")}


def _components(name: str, node: Node, value, n: int, dtype):
    t = node.type
    role = node.attr[0]
    arr = np.asarray(value)
    if role in ("varying", "attribute"):
        want = (n,) if t.size == 1 and arr.ndim == 1 else (n, t.size)
        if arr.shape != want and arr.shape != (n, t.size):
            raise InterpError(f"input {name}: a {role} {t.name} takes shape ({n}, {t.size}), got {arr.shape}")
        arr = arr.reshape(n, t.size)
        return tuple(np.ascontiguousarray(arr[:, i], dtype=dtype) for i in range(t.size))
    want = t.shape
    if arr.shape != want:
        raise InterpError(f"input {name}: a uniform {t.name} takes shape {want}, got {arr.shape}")
    if t.is_matrix:
        rows = t.shape[0]
        flat = arr.astype(np.float64).T.reshape(-1)  # column-major: column c, row r at c * rows + r
        assert flat.size == rows * rows
        return tuple(dtype(x) for x in flat)
    return tuple(dtype(x) for x in arr.reshape(-1))


def input_names(stage: Stage) -> list[str]:
    return [n.attr[1] for n in stage.inputs]


def evaluate(stage: Stage, inputs: Mapping[str, object], precision: str = "fp32",
             n: int | None = None) -> dict[str, np.ndarray]:
    """Run `stage` on per-sample inputs; returns each output as an (N, k) array of the precision."""
    values, n, dtype = _run(stage, inputs, precision, n)
    return {out.name: np.stack([np.broadcast_to(np.asarray(c, dtype=dtype), (n,)) for c in values[id(out.node)]],
                               axis=1)
            for out in stage.outputs}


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


def _run(stage: Stage, inputs: Mapping[str, object], precision: str, n: int | None):
    if precision not in DTYPES:
        raise InterpError(f"precision {precision!r}: accepted are fp16, fp32 and fp64")
    dtype = DTYPES[precision]
    check_inputs(stage, inputs)
    if n is None:
        n = _sample_count(stage, inputs)
    ctx = Context(dtype, n)
    mipmapped = mipmapped_textures(stage)
    values: dict[int, tuple] = {}
    for node in stage.inputs:
        name = node.attr[1]
        values[id(node)] = (TextureData(name, inputs[name], name in mipmapped) if node.type.is_texture
                            else _components(name, node, inputs[name], n, dtype))
    with np.errstate(all="ignore"):
        for node in stage.nodes():
            if id(node) in values:
                continue
            if node.is_const:
                values[id(node)] = tuple(np.bool_(v) if node.type.is_bool else dtype(v) for v in node.attr)
            else:
                values[id(node)] = OPS[node.op].numpy(ctx, node.attr, *[values[id(a)] for a in node.args])
    return values, n, dtype


def _sample_count(stage: Stage, inputs: Mapping[str, object]) -> int:
    sizes = {np.asarray(inputs[n.attr[1]]).shape[0] for n in stage.inputs if n.attr[0] in ("varying", "attribute")
             and np.asarray(inputs[n.attr[1]]).ndim >= 1}
    if len(sizes) > 1:
        raise InterpError(f"per-sample inputs disagree on the number of samples: {sorted(sizes)}")
    return sizes.pop() if sizes else 1
