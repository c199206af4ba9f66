"""Shading time for the trade-off report, and full frames of the beach on the real drivers.

`shading_times` runs shadeonce/bench.py's harness over every variant: per target (GLSL, ARB and
HLSL's SPIR-V on llvmpipe through OSMesa, WGSL through wgpu), each variant's fragment stage
drawn over a 512x512 target with the beach's sand textures and the report's uniforms, less a
constant-colour baseline, as ns per fragment and as a ratio to plain normal mapping taken per
repeat, with its spread; variants whose ratio ranges overlap are marked as not told apart. Beside
the times: Pearson's r of each instruction count against them, per target.

`frame_renderer` draws both emitted stages of a variant on the beach plane (1024x1024, the full
pipeline), which tests/test_tradeoff.py uses to check the ARB frame against the GLSL one.
"""
from __future__ import annotations

import math
import os
import tempfile
from typing import Callable, Mapping

import numpy as np

from dsl import Program
from dsl.host import prepare_inputs, user_inputs
from dsl.interp import mipmapped_textures

from . import preview

FRAME = 1024
TIMED_TARGETS = ("glsl", "hlsl", "wgsl", "arb")
FRAME_TARGETS = ("glsl", "wgsl", "arb")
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
        raise ValueError(f"target {target}: no full-pipeline frame renderer")
    image = once()
    if not np.isfinite(image).all() or float(np.abs(image[..., :3]).max()) == 0.0:
        raise RuntimeError(f"{target}: the frame of {program.scene} came out empty or not finite")
    return once


def shading_times(rows: list[dict], programs: Mapping[str, Program], given: Mapping[str, object], reference: str,
                  repeats: int, progress: Callable[[], None] | None = None, **harness) -> dict:
    """Fill each row's "time" ({target: figures or None}) and "time_reason", and return the
    report's "timing": the settings, and per target its driver, timer, baseline and the
    correlation of the counts with the measured ns/fragment. `harness`: bench.measure's size,
    queries and min_query_ms, for a small run."""
    from . import bench

    result = bench.measure(programs, TIMED_TARGETS, reference, repeats=repeats,
                           given={name: given for name in programs}, progress=progress, **harness)
    timing = {"settings": result["settings"], "reference": reference, "targets": {}}
    counts = {row["name"]: bench.count_columns(row["counts"]) for row in rows}
    for target, t in result["targets"].items():
        figures = t.get("programs", {})
        if "error" in t:
            timing["targets"][target] = {"error": t["error"]}
        else:
            times = {name: f["ns_per_fragment"] for name, f in figures.items()}
            timing["targets"][target] = {
                **{k: t[k] for k in ("driver", "timer", "timer_reason", "fragments", "width", "height",
                                     "baseline_ns_per_fragment")},
                "correlation": bench.correlation({n: c[target] for n, c in counts.items()}, times),
                "ranking": bench.ranked_groups({n: (f["ratio_to_reference"], *f["ratio_range"])
                                                for n, f in figures.items() if "ratio_range" in f})}
        for row in rows:
            f = figures.get(row["name"])
            row.setdefault("time", {})[target] = None if f is None else {
                k: f[k] for k in ("ns_per_fragment", "spread", "ratio_to_reference", "ratio_spread", "ratio_range",
                                  "indistinguishable_from", "draws_per_query")}
            if f is None:
                row.setdefault("time_reason", {})[target] = t.get("error", "not timed")
    return timing
