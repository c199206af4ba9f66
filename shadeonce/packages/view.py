"""The example view that the engine packages, the HTML preview and the browser tests share: a plane
of sand seen in perspective from above, its mesh, camera, light, textures and uniform values, and
the interpreter's image of it (dsl.interp on both stages), the reference a browser's frame is
compared with.

The plane is z = 0 in the world, 8 m square and wholly in front of the eye, with tangent +X, so
tangent space is world space; its mesh is in object space, under a model matrix that rotates and
scales non-uniformly, so the host's `model` and `normal_matrix` matter; a camera 1 m up
looks down 50 degrees, so the plane fills every pixel and each texel of the 32 x 32 sand textures
(shadeonce/preview.py's, tiled every 2 m) covers three or more pixels: sampling is magnification
everywhere, and the drivers' filtering cannot differ from the interpreter's by a level choice.

The reference rasterizes as a GPU does: the vertex stage on the four corners, perspective-correct
barycentric interpolation of the varyings at pixel centres, then the fragment stage on 2 x 2
quads (the interpreter's derivative order). Images are (height, width, 4), row 0 at the top, as a
canvas reads back.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from dsl import Program
from dsl.domain import input_domain
from dsl.host import derived_value, prepare_inputs, user_inputs
from dsl.interp import TextureData, evaluate, mipmapped_textures
from dsl.types import texture_kind

from .. import preview

SIZE = 128  # canvas pixels per side: small, so a browser frame and its reference take milliseconds
PLANE_HALF = 4.0  # metres
TEXTURE_METRES = 2.0
TEXTURE_TEXELS = 32
EYE = (0.0, -0.6, 1.0)
YAW_DEG = 90.0  # looking along +y
PITCH_DEG = -50.0
FOV_DEG = 50.0
SUN_ELEVATION_DEG = 20.0
SUN_DISTANCE = 1000.0
NEAR, FAR = 0.05, 50.0
SEED = 389

# the example's values of the names DESIGN.md gives the flagship; other inputs get their domain's middle
EXAMPLE_VALUES = {"ambient": preview.AMBIENT, "light_color": preview.SUN_COLOR, "strength": 1.0,
                  "threshold_deg": 30.0, "height_scale": 2.0, "texel_size": (1.0 / TEXTURE_TEXELS,) * 2,
                  "masking_bias": 0.0, "retroreflection": 0.5, "light_shadowing": 0.1}


class ViewGap(Exception):
    """The example view has nothing to feed one of the effect's inputs (one line: which, and what it has)."""


def mesh_attributes(program: Program) -> dict[str, np.ndarray]:
    """The plane's attributes that the vertex stage reads; ViewGap for one the mesh lacks."""
    attributes, _ = plane_mesh()
    wanted = [n.attr[1] for n in user_inputs(program, "vertex") if n.attr[0] == "attribute"]
    missing = [name for name in wanted if name not in attributes]
    if missing:
        raise ViewGap(f"the example mesh has no attribute {', '.join(missing)} (it has {', '.join(attributes)})")
    return {name: attributes[name] for name in wanted}


def look(yaw_deg: float = YAW_DEG, pitch_deg: float = PITCH_DEG) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """forward, right, up of the camera (z up)."""
    yaw, pitch = math.radians(yaw_deg), math.radians(pitch_deg)
    forward = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return forward, right, np.cross(right, forward)


def view_matrix() -> np.ndarray:
    forward, right, up = look()
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = right, up, -forward
    view[:3, 3] = -view[:3, :3] @ np.array(EYE)
    return view


def projection_matrix(aspect: float = 1.0) -> np.ndarray:
    """A perspective with clip depth 0..w, as WebGPU (and D3D, Vulkan) clip; WebGL's -w..w holds
    it too, so every path takes the same matrix."""
    f = 1.0 / math.tan(math.radians(FOV_DEG) / 2)
    proj = np.zeros((4, 4))
    proj[0, 0], proj[1, 1] = f / aspect, f
    proj[2, 2] = FAR / (NEAR - FAR)
    proj[2, 3] = FAR * NEAR / (NEAR - FAR)
    proj[3, 2] = -1.0
    return proj


def model_matrix() -> np.ndarray:
    """The plane's object-to-world transform: translate * rotate (20 degrees about x, 30 about z) *
    a non-uniform scale, so `model` is not the identity, and its 3x3 is not its own inverse
    transpose: a host that passes one for the other, or drops either, draws another image."""
    a, b = math.radians(20.0), math.radians(30.0)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    rz = np.array([[math.cos(b), -math.sin(b), 0], [math.sin(b), math.cos(b), 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rz @ rx @ np.diag([1.0, 1.6, 0.7])
    m[:3, 3] = (0.3, -0.2, 0.1)
    return m


def plane_mesh() -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The four corners' object-space attributes (position, normal, tangent with w = 1, uv) and two
    triangles. In the world (model_matrix) the plane is z = 0 with normal +z and tangent +x."""
    s, near, far = PLANE_HALF, EYE[1] + 0.1, EYE[1] + 2 * PLANE_HALF  # all in front of the eye: no clipping
    world = np.array([[-s, near, 0.0], [s, near, 0.0], [s, far, 0.0], [-s, far, 0.0]])
    m = model_matrix()
    inverse = np.linalg.inv(m[:3, :3])
    position = (world - m[:3, 3]) @ inverse.T
    normal = m[:3, :3].T @ np.array([0.0, 0.0, 1.0])  # normal_matrix (inverse transpose) maps it back to +z
    tangent = inverse @ np.array([1.0, 0.0, 0.0])  # model maps it to +x
    attributes = {"position": position, "normal": np.tile(normal / np.linalg.norm(normal), (4, 1)),
                  "tangent": np.tile(np.append(tangent / np.linalg.norm(tangent), 1.0), (4, 1)),
                  "uv": world[:, :2] / TEXTURE_METRES}
    return attributes, np.array([[0, 1, 2], [0, 2, 3]])


def textures(seed: int = SEED) -> dict[str, np.ndarray]:
    """Every texture name the flagship may sample, (H, W, 4) in [0, 1]; row 0 is v = 0."""
    sand = preview.sand_textures(seed, TEXTURE_TEXELS)
    rng = np.random.default_rng(seed + 1)
    gloss = preview._periodic_blur(rng.standard_normal((TEXTURE_TEXELS,) * 2), 2.0)
    gloss = np.clip(0.5 + 0.5 * gloss / np.abs(gloss).max(), 0.0, 1.0)
    height = preview._periodic_blur(rng.standard_normal((TEXTURE_TEXELS,) * 2), 1.5)
    height = 0.5 + 0.5 * height / np.abs(height).max()
    one = np.ones((TEXTURE_TEXELS, TEXTURE_TEXELS, 1))
    return {**sand, "gloss_map": np.concatenate([np.repeat(gloss[..., None], 3, axis=2), one], axis=2),
            "height_map": np.concatenate([np.repeat(height[..., None], 3, axis=2), one], axis=2)}


def default_value(node) -> object:
    """The example's value of a user input: the view's (EXAMPLE_VALUES, the example camera and
    light for DESIGN.md's vertex uniforms), else the middle of its domain."""
    name, t = node.attr[1], node.type
    engine = View().engine_values()
    if name in engine and engine[name].shape == t.shape:
        return engine[name]
    if name in EXAMPLE_VALUES:
        return np.asarray(EXAMPLE_VALUES[name], dtype=np.float64).reshape(t.shape) if t.shape else \
            float(EXAMPLE_VALUES[name])
    if t.is_matrix:
        return np.eye(t.shape[0])
    domain = input_domain(node)
    lo, hi = max(domain.typical[0], domain.low), min(domain.typical[1], domain.high)
    middle = 0.5 * (lo + hi)
    return np.full(t.shape, middle) if t.shape else float(middle)


@dataclass
class View:
    """Everything one frame needs: the host's matrices and light, the user uniforms, the textures."""

    width: int = SIZE
    height: int = SIZE
    directional: bool = False
    uniforms: dict = field(default_factory=dict)  # user uniforms a test or slider sets

    def engine_values(self) -> dict[str, np.ndarray]:
        """What an engine computes from its scene graph: DESIGN.md's vertex uniforms."""
        sun = np.array([math.cos(math.radians(SUN_ELEVATION_DEG)), 0.3, math.sin(math.radians(SUN_ELEVATION_DEG))])
        sun /= np.linalg.norm(sun)
        model = model_matrix()
        return {"model": model, "normal_matrix": np.linalg.inv(model[:3, :3]).T,
                "view_proj": projection_matrix(self.width / self.height) @ view_matrix(),
                "eye_pos": np.array(EYE),
                "light_pos": np.append(sun, 0.0) if self.directional else np.append(SUN_DISTANCE * sun, 1.0)}


def user_values(program: Program, view: View) -> dict[str, object]:
    """Every user uniform and texture of both stages: the view's engine values, the view's own
    uniforms, the example textures, else each input's default."""
    engine, maps = view.engine_values(), textures()
    values: dict[str, object] = {}
    for kind in ("vertex", "fragment"):
        for node in user_inputs(program, kind):
            role, name = node.attr
            if role == "texture":
                values[name] = quantized(maps[name] if name in maps else np.full((TEXTURE_TEXELS,) * 2 + (4,), 0.5))
            elif role == "uniform":
                values[name] = view.uniforms.get(name, engine.get(name, default_value(node)))
    return values


def _pixel_quads(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """NDC (x, y) of every pixel centre in 2x2-quad order, and each sample's (row, column), row 0 on top."""
    rows, cols = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    rows = rows.reshape(height // 2, 2, width // 2, 2).transpose(0, 2, 1, 3).reshape(-1)
    cols = cols.reshape(height // 2, 2, width // 2, 2).transpose(0, 2, 1, 3).reshape(-1)
    x = (cols + 0.5) / width * 2.0 - 1.0
    y = 1.0 - (rows + 0.5) / height * 2.0
    return np.stack([x, y], axis=1), np.stack([rows, cols], axis=1)


def reference_image(program: Program, view: View, precision: str = "fp32") -> np.ndarray:
    """The interpreter's frame of the view: (height, width, 4), row 0 on top, 0 where not covered."""
    corners, triangles = plane_mesh()
    attributes = mesh_attributes(program)
    values = user_values(program, view)
    vs = program.vertex
    vertex_given = {k: v for k, v in values.items() if k in {n.attr[1] for n in user_inputs(program, "vertex")}}
    vertex_given.update(attributes)
    vertex_out = evaluate(vs, prepare_inputs(program, "vertex", vertex_given), "fp64", n=len(corners["position"]))
    clip = vertex_out[next(o.name for o in vs.outputs if o.role == "position")]
    ndc = clip[:, :2] / clip[:, 3:4]
    points, pixels = _pixel_quads(view.width, view.height)
    varyings = {o.name: np.zeros((len(points), o.node.type.size)) for o in vs.outputs if o.role == "varying"}
    covered = np.zeros(len(points), dtype=bool)
    for tri in triangles:
        a, b, c = ndc[tri]
        w = np.linalg.solve(np.array([b - a, c - a]).T, (points - a).T).T
        screen = np.c_[1 - w.sum(axis=1), w]
        inside = (screen >= 0).all(axis=1) & ~covered
        perspective = screen / clip[tri, 3][None, :]
        perspective /= perspective.sum(axis=1, keepdims=True)
        for name in varyings:
            varyings[name][inside] = perspective[inside] @ vertex_out[name][tri]
        covered |= inside
    fragment_given = {n.attr[1]: (varyings[n.attr[1]] if n.attr[0] == "varying" else values[n.attr[1]])
                      for n in user_inputs(program, "fragment")}
    color = evaluate(program.fragment, prepare_inputs(program, "fragment", fragment_given), precision,
                     n=len(points))["color"]
    image = np.zeros((view.height, view.width, 4))
    image[pixels[:, 0], pixels[:, 1]] = np.where(covered[:, None], color, 0.0)
    return image


def quantized(texels: np.ndarray) -> np.ndarray:
    """Texels as an RGBA8 texture holds them: what both the browser and the reference sample."""
    return np.round(np.clip(texels, 0.0, 1.0) * 255.0) / 255.0


def scene_document(program: Program, view: View) -> dict:
    """The view as a page's JSON (web/drivers/frame.js's scene): the camera (for three.js), the
    mesh, the textures as base64 RGBA8 (row 0 at v = 0; `levels`, the mip levels below level 0,
    for those sampled with a bias or a level), every user uniform as a package takes it (matrices
    column-major)."""
    import base64

    from . import js_value

    attributes, triangles = plane_mesh()
    values = user_values(program, view)
    kinds = {n.attr[1]: n for kind in ("vertex", "fragment") for n in user_inputs(program, kind)}
    def rgba8(texels: np.ndarray) -> dict:
        rgba = np.round(np.clip(texels, 0.0, 1.0) * 255.0).astype(np.uint8)
        return {"width": rgba.shape[1], "height": rgba.shape[0],
                "rgba": base64.b64encode(rgba.tobytes()).decode("ascii")}

    # a texture sampled with a bias or a level gets the interpreter's mip levels too (each the
    # mean of 2x2 texels of the one above), as RGBA8
    mipmapped = set().union(*(mipmapped_textures(stage) for stage in program.stages))
    images, uniforms = {}, {}
    for name, value in values.items():
        node = kinds[name]
        if node.attr[0] == "texture":
            if node.type.name != "texture2d":  # the pages make 2D RGBA8 textures
                raise ViewGap(f"texture {name} is a {texture_kind(node.type)} texture; the browser views upload "
                              f"2D textures only")
            images[name] = rgba8(value)
            if name in mipmapped:
                images[name]["levels"] = [rgba8(level) for level in TextureData(name, value, True).levels[1:]]
        else:
            uniforms[name] = js_value(value, node.type.name)
    forward, _, _ = look()
    camera = {"position": list(EYE), "target": [float(x) for x in np.array(EYE) + forward], "up": [0.0, 0.0, 1.0],
              "fov": FOV_DEG, "near": NEAR, "far": FAR}
    return {"width": view.width, "height": view.height, "camera": camera,
            "mesh": {"attributes": {k: [float(x) for x in v.reshape(-1)] for k, v in attributes.items()},
                     "sizes": {k: int(v.shape[1]) for k, v in attributes.items()},
                     "indices": [int(i) for i in triangles.reshape(-1)]},
            "images": images, "uniforms": uniforms, "derived": derived_values(program, values)}


def derived_values(program: Program, values: Mapping[str, object]) -> dict[str, object]:
    """The derived uniforms' values (dsl.host, fp64), for a path that has no host code of its own."""
    from . import js_value

    return {name: js_value(derived_value(program, name, values), node.type.name) for name, node in program.derived}
