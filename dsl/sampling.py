"""Texture sampling as the GL specification defines it, for every kind and sampler state.

The interpreter's fast path (dsl/interp.py) covers the flagship's case: a 2D texture, bilinear,
repeating, with no offset. Everything else comes here: cube maps (faces +X, -X, +Y, -Y, +Z, -Z,
GL's face table, filtered seamlessly across face edges, as Vulkan always does and GL does with
GL_TEXTURE_CUBE_MAP_SEAMLESS, which the GL harness enables), 3D textures, 2D arrays (the layer
rounded and clamped), depth comparison (LEQUAL against the texel's red channel, each texel
compared before filtering, as GL's PCF does; a cube corner's missing fourth texel is the mean
of the three there), nearest and linear filtering within a level, the
level chosen by GL's rules (nearest: round, .5 down; linear: blend the two around lambda;
lambda <= 0 magnifies the base level), constant texel offsets, and the four wrap modes applied to
integer texel coordinates (repeat, clamp to edge, mirrored repeat, clamp to border with a colour).

Texels are given per level: (H, W, 4) for 2D and shadow, (6, S, S, 4) for a cube, (D, H, W, 4)
for 3D and (L, H, W, 4) for an array; within a face, layer or slice, row i is t (or v) = (i + 0.5) / H.
"""
from __future__ import annotations

import numpy as np

# face -> (major axis, its sign, sc's axis and sign, tc's axis and sign): sc = sign * r[axis]
CUBE_FACES = ((0, 1, 2, -1, 1, -1), (0, -1, 2, 1, 1, -1), (1, 1, 0, 1, 2, 1), (1, -1, 0, 1, 2, -1),
              (2, 1, 0, 1, 1, -1), (2, -1, 0, -1, 1, -1))


def cube_face(x, y, z):
    """(face, sc, tc, |ma|) of direction arrays: the major axis picks the face, ties toward x, then y."""
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    face = np.where((ax >= ay) & (ax >= az), np.where(x >= 0, 0, 1),
                    np.where(ay >= az, np.where(y >= 0, 2, 3), np.where(z >= 0, 4, 5)))
    r = np.stack([x, y, z])
    table = np.array(CUBE_FACES)[face]  # (n, 6)
    pick = np.arange(len(face))
    ma = np.abs(r[table[:, 0], pick])
    sc = table[:, 3] * r[table[:, 2], pick]
    tc = table[:, 5] * r[table[:, 4], pick]
    return face, sc, tc, ma


def _cube_st(x, y, z):
    face, sc, tc, ma = cube_face(x, y, z)
    with np.errstate(all="ignore"):
        return face, 0.5 * (sc / ma + 1.0), 0.5 * (tc / ma + 1.0), sc, tc, ma


def wrap(i: np.ndarray, size: int, mode: str):
    """Integer texel coordinates wrapped to [0, size); with mode border, also the mask of those outside."""
    if mode == "repeat":
        return np.mod(i, size), None
    if mode == "mirror":
        m = np.mod(i, 2 * size) - size
        return (size - 1) - np.where(m >= 0, m, -(1 + m)), None
    outside = (i < 0) | (i >= size) if mode == "border" else None
    return np.clip(i, 0, size - 1), outside


class Sampler:
    """Samples one TextureData (levels, kind, sampler state) at n coordinates."""

    def __init__(self, tex):
        self.tex = tex
        self.kind = tex.kind
        self.state = tex.sampler

    # ---- the size of a level along each axis (x, y[, z])
    def size(self, level: int) -> tuple[int, ...]:
        shape = self.tex.levels[level].shape
        if self.kind == "3d":
            return (shape[2], shape[1], shape[0])
        return (shape[-2], shape[-3])

    def fetch(self, level: int, layer, iy, ix, iz=None) -> np.ndarray:
        """Texels (n, 4) at integer coordinates already inside the level."""
        texels = self.tex.levels[level]
        if self.kind == "3d":
            return texels[iz, iy, ix]
        if layer is None:
            return texels[iy, ix]
        return texels[layer, iy, ix]

    # ---- one level, one filter
    @staticmethod
    def _axis(x, filter, offset):
        """Per axis: [(integer coordinate, weight)] of the texels a sample reads along it."""
        if filter == "nearest":
            return [(np.floor(x).astype(np.int64) + offset, 1.0)]
        x = x - 0.5
        i0 = np.floor(x)
        frac = x - i0
        i0 = i0.astype(np.int64) + offset
        return [(i0, 1.0 - frac), (i0 + 1, frac)]

    def level_sample(self, level: int, coords, filter: str, offset, layer, ref):
        """A filtered sample of one level: (n, 4) float64 (shadow: the filtered comparison in all four)."""
        size = self.size(level)
        state = self.state
        axes = [self._axis(c * s, filter, o) for c, s, o in zip(coords, size, offset)]
        n = len(coords[0])
        border = np.array(state.border, dtype=np.float64)
        weights, texels, corners = [], [], []
        for combo in np.ndindex(*(len(a) for a in axes)):
            weight = np.ones(n)
            wrapped, outside = [], np.zeros(n, dtype=bool)
            for axis, pick in enumerate(combo):
                i, w = axes[axis][pick]
                weight = weight * w
                if self.kind == "cube":
                    wrapped.append(i)
                    continue
                j, out = wrap(i, size[axis], state.wrap)
                wrapped.append(j)
                if out is not None:
                    outside |= out
            if self.kind == "cube":
                face, ix, iy, corner = self._seamless(layer, wrapped[0], wrapped[1], size[0])
                texel = self.fetch(level, face, iy, ix)
                corners.append(corner)
            elif self.kind == "3d":
                texel = self.fetch(level, None, wrapped[1], wrapped[0], wrapped[2])
            else:
                texel = self.fetch(level, layer, wrapped[1], wrapped[0])
            texel = np.where(outside[:, None], border, texel)
            if ref is not None:
                passed = (ref <= texel[:, 0]).astype(np.float64)
                texel = np.repeat(passed[:, None], 4, axis=1)
            weights.append(weight)
            texels.append(texel)
        if corners and len(texels) == 4:
            # a cube's corner has three texels, one per face: the missing fourth is their mean
            for k, corner in enumerate(corners):
                if corner.any():
                    mean = sum(texels[j] for j in range(4) if j != k) / 3.0
                    texels[k] = np.where(corner[:, None], mean, texels[k])
        total = np.zeros((n, 4))
        for weight, texel in zip(weights, texels):
            total += weight[:, None] * texel
        return total

    def _seamless(self, face, ix, iy, size: int):
        """A texel outside its face read from the neighbouring face: the direction through the
        texel's centre, extended past the edge, picks the face and the texel there."""
        outside = (ix < 0) | (ix >= size) | (iy < 0) | (iy >= size)
        corner = ((ix < 0) | (ix >= size)) & ((iy < 0) | (iy >= size))
        if not outside.any():
            return face, ix, iy, corner
        # a corner texel has no face of its own (level_sample replaces it by the mean of the others)
        move = np.nonzero(outside & ~corner)[0]  # only these are looked up again, on another face
        sc = 2.0 * (ix[move] + 0.5) / size - 1.0
        tc = 2.0 * (iy[move] + 0.5) / size - 1.0
        table = np.array(CUBE_FACES)[face[move]]
        r = np.zeros((3, len(move)))
        pick = np.arange(len(move))
        r[table[:, 0], pick] = table[:, 1]
        r[table[:, 2], pick] = table[:, 3] * sc
        r[table[:, 4], pick] = table[:, 5] * tc
        nface, s, t, *_ = _cube_st(r[0], r[1], r[2])
        face, ix, iy = face.copy(), np.clip(ix, 0, size - 1), np.clip(iy, 0, size - 1)
        face[move] = nface
        ix[move] = np.clip(np.floor(s * size).astype(np.int64), 0, size - 1)
        iy[move] = np.clip(np.floor(t * size).astype(np.int64), 0, size - 1)
        return face, ix, iy, corner

    # ---- the level of detail
    def rho(self, derivatives, coord, face_data):
        """The larger screen-space footprint, in base-level texels, of d(coord)/dx and d(coord)/dy."""
        base = self.size(0)
        lengths = []
        for d in derivatives:
            if self.kind == "cube":
                face, _s, _t, sc, tc, ma = face_data
                table = np.array(CUBE_FACES)[face]
                pick = np.arange(len(face))
                dr = np.stack(d)
                dma = table[:, 1] * dr[table[:, 0], pick]
                dsc = table[:, 3] * dr[table[:, 2], pick]
                dtc = table[:, 5] * dr[table[:, 4], pick]
                with np.errstate(all="ignore"):
                    parts = [0.5 * (dsc * ma - sc * dma) / ma ** 2 * base[0],
                             0.5 * (dtc * ma - tc * dma) / ma ** 2 * base[1]]
            else:
                parts = [d[a] * base[a] for a in range(len(base))]
            lengths.append(np.sqrt(sum(p * p for p in parts)))
        return np.maximum(lengths[0], lengths[1])

    def dimensions(self, level) -> tuple[np.ndarray, ...]:
        """texture_size: a level's width and height (and depth, or an array's layers), as int32:
        the base size halved `level` times, never below 1 (what a full mip chain holds)."""
        base = self.tex.levels[0].shape
        level = np.asarray(level).astype(np.int64)
        if self.kind == "3d":
            sizes = (base[2], base[1], base[0])
        else:
            sizes = (base[-2], base[-3])
        dims = [np.maximum(1, np.right_shift(s, np.clip(level, 0, 62))).astype(np.int32) for s in sizes]
        if self.kind == "2d_array":
            dims.append(np.broadcast_to(np.int32(base[0]), dims[0].shape).astype(np.int32))
        return tuple(dims)

    def texel(self, coord, level) -> np.ndarray:
        """texel_fetch: the texel at integer coordinates of a level, (n, 4); (0, 0, 0, 0) where the
        coordinate or the level lies outside the texture (GL leaves that undefined; Mesa's drivers
        return zeros)."""
        n = len(coord[0])
        level = np.broadcast_to(np.asarray(level).astype(np.int64), (n,))
        coord = [np.broadcast_to(np.asarray(c).astype(np.int64), (n,)) for c in coord]
        out = np.zeros((n, 4))
        for d in np.unique(level):
            if not 0 <= d < len(self.tex.levels):
                continue
            mask = level == d
            texels = self.tex.levels[int(d)]
            sizes = (texels.shape[2], texels.shape[1], texels.shape[0]) if texels.ndim == 4 else \
                (texels.shape[1], texels.shape[0])
            sub = [c[mask] for c in coord]
            inside = np.ones(len(sub[0]), dtype=bool)
            for c, size in zip(sub, sizes):
                inside &= (c >= 0) & (c < size)
            clipped = [np.clip(c, 0, size - 1) for c, size in zip(sub, sizes)]
            if texels.ndim == 4:
                got = texels[clipped[2], clipped[1], clipped[0]]
            else:
                got = texels[clipped[1], clipped[0]]
            out[mask] = np.where(inside[:, None], got, 0.0)
        return out

    @staticmethod
    def cube_st(coord):
        """(face, s, t, sc, tc, |ma|) of a cube's direction components."""
        return _cube_st(*coord)

    def sample(self, coord, lam, offset) -> np.ndarray:
        """(n, 4) float64: coord the per-kind coordinate components, lam the level of detail
        (None: the base level, no minification); offset a tuple of ints or None."""
        kind = self.kind
        ref = layer = None
        face_data = None
        if kind == "cube":
            face_data = _cube_st(*coord[:3])
            layer = face_data[0]
            coords = [face_data[1], face_data[2]]
        elif kind == "3d":
            coords = list(coord)
        else:
            coords = list(coord[:2])
            if kind == "2d_array":
                layers = self.tex.levels[0].shape[0]
                layer = np.clip(np.floor(np.nan_to_num(coord[2]) + 0.5), 0, layers - 1).astype(np.int64)
            elif kind == "2d_shadow":
                ref = coord[2]
        offset = offset or (0,) * len(coords)
        state = self.state
        top = len(self.tex.levels) - 1
        mipmap = state.mipmap
        if mipmap == "auto":
            mipmap = "linear" if top > 0 else None
        texel = state.texel_filter
        n = len(coords[0])
        if lam is None or mipmap is None or top == 0:
            return self.level_sample(0, coords, texel, offset, layer, ref)
        lam = np.nan_to_num(np.asarray(lam, dtype=np.float64), nan=0.0, posinf=1e9, neginf=-1e9)
        lam = np.broadcast_to(lam, (n,))
        out = np.zeros((n, 4))
        if mipmap == "nearest":
            level = np.where(lam <= 0.5, 0, np.ceil(lam + 0.5) - 1)
            level = np.clip(level, 0, top).astype(np.int64)
            pairs = [(level, None)]
        else:
            lo = np.clip(np.floor(np.maximum(lam, 0.0)), 0, top).astype(np.int64)
            frac = np.where(lam >= top, 0.0, np.maximum(lam, 0.0) - np.floor(np.maximum(lam, 0.0)))
            pairs = [(lo, frac)]
        for level, frac in pairs:
            for d in np.unique(level):
                mask = level == d
                sub = [c[mask] for c in coords]
                lay = None if layer is None else layer[mask]
                r = None if ref is None else ref[mask]
                a = self.level_sample(int(d), sub, texel, offset, lay, r)
                if frac is not None and d < top:
                    b = self.level_sample(int(d) + 1, sub, texel, offset, lay, r)
                    t = frac[mask][:, None]
                    a = a * (1 - t) + b * t
                out[mask] = a
        # lambda <= 0 magnifies: the base level with the magnification filter (the texel filter here)
        return out


def downsample_level(level: np.ndarray, kind: str) -> np.ndarray:
    """The next mip level: 2x2 box per face or layer, 2x2x2 for a 3D texture (a 1-wide side stays)."""
    def halve(a, axis):
        if a.shape[axis] == 1:
            return a
        even = np.take(a, range(0, a.shape[axis], 2), axis=axis)
        odd = np.take(a, range(1, a.shape[axis], 2), axis=axis)
        return 0.5 * (even + odd)
    axes = (0, 1, 2) if kind == "3d" else (-3, -2) if level.ndim == 4 else (0, 1)
    for axis in axes:
        level = halve(level, axis)
    return level


def texel_shape(kind: str, size: int = 8) -> tuple[int, ...]:
    """The shape of a size x size texture of `kind` that the samplers and checks make up: six
    faces for a cube, size / 2 slices for a 3D texture, three layers for an array."""
    lead = {"cube": (6,), "3d": (max(size // 2, 1),), "2d_array": (3,)}.get(kind, ())
    return lead + (size, size, 4)


def level_shape_ok(texels: np.ndarray, kind: str) -> str | None:
    """None when texels fit `kind`, else what was expected."""
    if kind in ("2d", "2d_shadow"):
        ok = texels.ndim == 3 and texels.shape[2] == 4
        want = "(H, W, 4)"
    elif kind == "cube":
        ok = texels.ndim == 4 and texels.shape[0] == 6 and texels.shape[1] == texels.shape[2] and texels.shape[3] == 4
        want = "(6, S, S, 4): faces +X, -X, +Y, -Y, +Z, -Z"
    else:
        ok = texels.ndim == 4 and texels.shape[3] == 4
        want = "(D, H, W, 4)" if kind == "3d" else "(L, H, W, 4)"
    ok = ok and all(s >= 1 for s in texels.shape)
    return None if ok else want
