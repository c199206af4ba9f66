"""Effects that sample one texture of each kind and sampler state, for the texture tests.

`sampling(kind, ...)` makes an effect whose fragment stage samples one texture, declared with the
given state, at a varying coordinate and writes what it read; EVERY_KIND samples one texture of
every kind, with offsets, a level, gradients and a depth comparison, and is the golden subject.
Texel makers give textures whose filtering and wrapping are plain to see: a checkerboard of
sharp steps, and a texture whose edge texels differ from the border colour."""
from __future__ import annotations

import numpy as np

from dsl import Effect, texture, texture_grad, texture_lod, vec2, vec3, vec4, mat4

COORDS = {"2d": vec2, "cube": vec3, "3d": vec3, "2d_array": vec3, "2d_shadow": vec3}


def quad_vertex(v, scene):
    corner = v.attribute("corner", vec2)
    v.position(v.uniform("clip_from_quad", mat4) * vec4(corner, 0.0, 1.0))
    v.out("coord", vec4(corner * 0.5 + 0.5, 0.5, 0.5))


def sampling(kind: str = "2d", filter: str | None = None, wrap: str = "repeat", border=(0.0, 0.0, 0.0, 0.0),
             how: str = "plain", offset: tuple | None = None, name: str | None = None) -> Effect:
    """One texture of `kind` and state, sampled at the varying `coord` (how: plain, lod (coord's w
    is the level), grad (gradients from the uniform `footprint`))."""

    def fragment(f, scene):
        size = 2 if kind == "2d" else 3
        raw = f.varying("coord", vec4, range=(-2.0, 3.0))
        coord = raw.xy if size == 2 else raw.xyz
        tex = f.texture("probe", kind=kind, filter=filter, wrap=wrap, border=border)
        if how == "lod":
            value = texture_lod(tex, coord, raw.w, offset=offset)
        elif how == "grad":
            footprint = f.uniform("footprint", float, range=(0.0, 1.0))
            flat = kind in ("2d", "2d_array", "2d_shadow")
            dx = vec2(footprint, 0.0) if flat else vec3(footprint, 0.0, 0.0)
            dy = vec2(0.0, footprint) if flat else vec3(0.0, footprint, 0.0)
            value = texture_grad(tex, coord, dx, dy, offset=offset)
        else:
            value = texture(tex, coord, offset=offset)
        f.out("color", vec4(value, value, value, 1.0) if kind == "2d_shadow" else value)

    return Effect(name or f"probe_{kind}", quad_vertex, fragment)


def _every_kind_fragment(f, scene):
    coord = f.varying("coord", vec4, range=(-1.0, 2.0))
    flat = f.texture("flat_map", filter="nearest", wrap="clamp")
    sky = f.texture("sky_map", kind="cube", filter="linear")
    volume = f.texture("volume_map", kind="3d", filter="linear_mipmap_nearest", wrap="mirror")
    layers = f.texture("layer_map", kind="2d_array", filter="nearest", wrap="repeat")
    depth = f.texture("depth_map", kind="2d_shadow", filter="nearest", wrap="border", border=(1.0, 1.0, 1.0, 1.0))
    a = texture(flat, coord.xy, offset=(1, -1))
    b = texture(sky, coord.xyz * 2.0 - 1.0)
    c = texture_lod(volume, coord.xyz, coord.w)
    d = texture_grad(layers, vec3(coord.xy, 1.0), vec2(coord.w, 0.0), vec2(0.0, coord.w))
    lit = texture(depth, vec3(coord.xy, coord.z))
    f.out("color", (a + b + c + d) * lit)


EVERY_KIND = Effect("every_kind", quad_vertex, _every_kind_fragment)


# ----- texels -------------------------------------------------------------------------------------

def checker(shape: tuple[int, ...], rng: np.random.Generator | None = None) -> np.ndarray:
    """Texels of `shape` (..., H, W, 4) alternating 0.1 and 0.9 in a checkerboard per channel
    phase, with a little noise from rng so channels and neighbours differ."""
    index = np.indices(shape[:-1]).sum(axis=0)
    base = np.where(index % 2 == 0, 0.1, 0.9)[..., None] * np.ones(4)
    base[..., 1] = 1.0 - base[..., 1]
    if rng is not None:
        base = base + rng.uniform(-0.05, 0.05, size=shape)
    return np.ascontiguousarray(base)


TEXEL_SHAPES = {"2d": (8, 8, 4), "2d_shadow": (8, 8, 4), "cube": (6, 8, 8, 4), "3d": (4, 8, 8, 4),
                "2d_array": (3, 8, 8, 4)}
