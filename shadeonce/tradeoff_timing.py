"""Frame times of the trade-off report: one 1024x1024 frame of the beach plane per variant and target
on the real software drivers (GLSL and ARB through OSMesa/llvmpipe, WGSL through wgpu/lavapipe),
with backends/run_gl.py's and backends/run_wgpu.py's full-pipeline renderers.

What is timed is one whole render call: compile/link, texture upload, the draw of two triangles
covering the frame (every pixel runs the fragment stage once) and the read-back of the RGBA32F
target. The fixed part is the same for every variant, so a variant's time over plain normal
mapping's, measured in the same run, understates how much slower its fragments are: it is the
ratio a user sees for a frame, not a per-fragment ratio. HLSL has no D3D driver here, so its
frame ratio is null with that reason rather than a number from a different kind of draw.
"""
from __future__ import annotations

import math
import os
import statistics
import tempfile
import time
from typing import Mapping

import numpy as np

from dsl import Program
from dsl.host import prepare_inputs, user_inputs
from dsl.interp import mipmapped_textures

from . import preview

FRAME = 1024
TIMED_TARGETS = ("glsl", "wgsl", "arb")
UNTIMED_REASON = {"hlsl": "HLSL has no D3D driver here; its SPIR-V is not timed"}
PLANE_HALF_SIZE = 60.0  # metres: the frame sees sand only (preview's pitch keeps the horizon out)


def view_proj(yaw_deg: float = 0.0) -> np.ndarray:
    """preview.py's camera as a GL clip matrix (row-major, the DSL's convention), square frame."""
    yaw, pitch = math.radians(yaw_deg), math.radians(preview.PITCH_DEG)
    forward = np.array([math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    up = np.cross(right, forward)
    eye = np.array([0.0, 0.0, preview.EYE_HEIGHT])
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = right, up, -forward
    view[:3, 3] = -view[:3, :3] @ eye
    f = 1.0 / math.tan(math.radians(preview.FOV_DEG) / 2)
    near, far = 0.1, 500.0
    proj = np.zeros((4, 4))
    proj[0, 0] = proj[1, 1] = f
    proj[2, 2] = (far + near) / (near - far)
    proj[2, 3] = 2 * far * near / (near - far)
    proj[3, 2] = -1.0
    return proj @ view


def plane_mesh() -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Two triangles of the z = 0 sand plane, big enough to fill the frame."""
    s = PLANE_HALF_SIZE
    position = np.array([[-s, -s, 0.0], [s, -s, 0.0], [s, s, 0.0], [-s, s, 0.0]])
    attributes = {"position": position, "normal": np.tile([0.0, 0.0, 1.0], (4, 1)),
                  "tangent": np.tile([1.0, 0.0, 0.0, 1.0], (4, 1)), "uv": position[:, :2] / preview.TEXTURE_METRES}
    return attributes, np.array([[0, 1, 2], [0, 2, 3]])


def stage_uniforms(program: Program, given: Mapping[str, object]) -> dict[str, object]:
    """Both stages' exact uniforms and textures (derived ones computed as the host would); the
    per-vertex and per-fragment inputs get placeholders here, the renderer feeds the real ones."""
    out: dict[str, object] = {}
    for kind in ("vertex", "fragment"):
        values = {}
        for node in user_inputs(program, kind):
            role, name = node.attr
            values[name] = given[name] if role in ("uniform", "texture") else np.zeros((1, node.type.size))
        prepared = prepare_inputs(program, kind, values)
        roles = {n.attr[1]: n.attr[0] for n in program.stage(kind).inputs}
        out.update({k: v for k, v in prepared.items() if roles.get(k) in ("uniform", "texture")})
    return out


def frame_inputs(program: Program, textures: Mapping[str, np.ndarray], uniforms: Mapping[str, object],
                 directional: bool, infinite_viewer: bool) -> dict[str, object]:
    sun_dir = preview.sun_direction()
    eye = np.array([0.0, 0.0, preview.EYE_HEIGHT])
    pitch = math.radians(preview.PITCH_DEG)
    given = dict(textures)
    given.update(uniforms)
    given.update({
        "model": np.eye(4), "normal_matrix": np.eye(3), "view_proj": view_proj(),
        "eye_pos": -np.array([math.cos(pitch), 0.0, math.sin(pitch)]) if infinite_viewer else eye,
        "light_pos": np.append(sun_dir, 0.0) if directional else np.append(preview.SUN_DISTANCE * sun_dir, 1.0),
        "ambient": np.array(preview.AMBIENT), "light_color": np.array(preview.SUN_COLOR),
    })
    return stage_uniforms(program, given)


def frame_renderer(target: str, emitted, program: Program, inputs: Mapping[str, object]):
    """A function that renders one FRAME x FRAME frame of the plane with the emitted code; it is
    called once here, and the frame checked to be finite and lit."""
    attributes, triangles = plane_mesh()
    mipmapped = mipmapped_textures(program.fragment)
    vb, fb = emitted.stages["vertex"].bindings, emitted.stages["fragment"].bindings
    if target == "glsl":
        from backends import run_gl

        def once():
            return run_gl.render_glsl(emitted.stages["vertex"].text, emitted.stages["fragment"].text, vb, fb,
                                      attributes, triangles, inputs, FRAME, FRAME, mipmapped)
    elif target == "wgsl":
        os.environ.setdefault("XDG_RUNTIME_DIR", tempfile.gettempdir())
        from backends import run_wgpu

        def once():
            return run_wgpu.render_wgsl(emitted.files[".wgsl"], vb, fb, attributes, triangles, inputs,
                                        FRAME, FRAME, mipmapped)
    elif target == "arb":
        from backends import run_gl

        from .check import arb_stage_inputs

        attribs, vertex_locals, _ = arb_stage_inputs(vb, {**attributes, **inputs}, mipmapped)
        _, fragment_locals, textures = arb_stage_inputs(fb, inputs, mipmapped, per_sample=False)

        def once():
            return run_gl.render_arb(emitted.stages["vertex"].text, emitted.stages["fragment"].text, vertex_locals,
                                     fragment_locals, attribs, textures, triangles, FRAME, FRAME)
    else:
        raise ValueError(f"target {target}: {UNTIMED_REASON.get(target, 'not timed')}")
    image = once()
    if not np.isfinite(image).all() or float(np.abs(image[..., :3]).max()) == 0.0:
        raise RuntimeError(f"{target}: the frame of {program.scene} came out empty or not finite")
    return once


def median_times(renderers: Mapping[str, object], runs: int, progress=None) -> dict[str, float]:
    """Median seconds per renderer over `runs` rounds; each round runs every renderer once, so a
    slow spell of the shared machine hits every variant alike rather than one of them."""
    if not renderers:
        return {}
    times: dict[str, list[float]] = {name: [] for name in renderers}
    order = list(renderers)
    for round_ in range(runs):
        # rotate who goes first: the first draw of a round pays for waking the driver
        for name in order[round_ % len(order):] + order[:round_ % len(order)]:
            once = renderers[name]
            start = time.perf_counter()
            once()
            times[name].append(time.perf_counter() - start)
        if progress:
            progress()
    return {name: statistics.median(t) for name, t in times.items()}
