"""The SPIR-V that naga makes of WGSL for Vulkan, for WGSL's counts: wgpu-py exposes none of
naga's backends, so a child process builds the render pipeline on lavapipe under GFXReconstruct's
capture layer (Debian gfxreconstruct), which records each VkShaderModule wgpu creates, and
`gfxrecon-extract` writes them out. wgpu translates per entry point when it builds a pipeline;
the modules are told apart by their OpEntryPoint (wgpu's own compute helpers have theirs).

The result is cached in this process by the request (WGSL text and vertex layout): a capture
takes a second or two, most of it the child's start.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

from .common import ToolMissing, ValidationError

LAYER = "VK_LAYER_LUNARG_gfxreconstruct"
_EXECUTION_MODELS = {0: "vertex", 4: "fragment"}  # SPIR-V's Vertex and Fragment execution models
_CACHE: dict[str, dict[str, bytes]] = {}
_ROOT = Path(__file__).resolve().parent.parent


def _missing() -> ToolMissing:
    return ToolMissing("gfxrecon-extract and GFXReconstruct's Vulkan layer not found (WGSL's counts capture "
                       "naga's SPIR-V with them): the project's setup installs Debian gfxreconstruct")


def entry_points(spirv: bytes) -> list[tuple[str, str]]:
    """(stage, name) of each OpEntryPoint of a SPIR-V module whose execution model is a vertex or
    fragment stage, read from the binary (opcode 15: model, function id, name as a literal string)."""
    if len(spirv) < 20 or struct.unpack_from("<I", spirv)[0] != 0x07230203:
        return []
    words = struct.unpack_from(f"<{len(spirv) // 4}I", spirv)
    found, at = [], 5
    while at < len(words):
        count, opcode = words[at] >> 16, words[at] & 0xFFFF
        if count == 0:
            break
        if opcode == 15 and words[at + 1] in _EXECUTION_MODELS:
            raw = struct.pack(f"<{count - 3}I", *words[at + 3: at + count])
            found.append((_EXECUTION_MODELS[words[at + 1]], raw.split(b"\0", 1)[0].decode()))
        at += count
    return found


def naga_spirv(wgsl: str, entries: dict[str, str], attributes: list[tuple[int, str, int]], colors,
               filename: str) -> dict[str, bytes]:
    """{stage: SPIR-V} that naga makes of `wgsl` for the entry points `entries` ({stage: name}) in
    a render pipeline whose vertex attributes are (location, wgpu format, stride in bytes) and
    with `colors` rgba32float targets (or a list of each target's format)."""
    request = json.dumps({"wgsl": wgsl, "entries": entries, "attributes": attributes, "colors": colors},
                         sort_keys=True)
    key = hashlib.sha256(request.encode()).hexdigest()
    if key in _CACHE:
        return _CACHE[key]
    extract = shutil.which("gfxrecon-extract")
    if extract is None:
        raise _missing()
    with tempfile.TemporaryDirectory(prefix="shadeonce-naga-") as folder:
        capture = Path(folder) / "capture.gfxr"
        env = dict(os.environ, VK_INSTANCE_LAYERS=LAYER, GFXRECON_CAPTURE_FILE=str(capture),
                   GFXRECON_CAPTURE_FILE_TIMESTAMP="false", GFXRECON_LOG_LEVEL="error",
                   PYTHONPATH=os.pathsep.join(p for p in (str(_ROOT), os.environ.get("PYTHONPATH")) if p))
        child = subprocess.run([sys.executable, "-m", "backends.naga_spirv"], input=request.encode(),
                               capture_output=True, env=env, cwd=folder, timeout=120)
        if child.returncode != 0:
            words = " ".join(line.strip() for line in child.stderr.decode("utf-8", "replace").splitlines()
                             if line.strip() and not line.startswith("[gfxrecon]"))
            raise ValidationError(f"{filename}: wgpu render pipeline under the capture layer: {words[-400:]}")
        if not capture.exists():
            raise _missing()
        shaders = Path(folder) / "shaders"
        done = subprocess.run([extract, "--dir", str(shaders), str(capture)], capture_output=True, timeout=120)
        found: dict[str, bytes] = {}
        for path in sorted(shaders.glob("*")) if shaders.is_dir() else []:
            code = path.read_bytes()
            for stage, name in entry_points(code):
                if entries.get(stage) == name:
                    found[stage] = code
        if set(found) != set(entries):
            words = (done.stdout + done.stderr).decode("utf-8", "replace").strip()
            raise ValidationError(f"{filename}: the capture holds no SPIR-V for "
                                  f"{', '.join(sorted(set(entries) - set(found)))} ({words or 'no words'})")
    _CACHE[key] = found
    return found


def _build_pipeline() -> None:
    """The child's part: the request from stdin, one render pipeline, which makes wgpu hand
    naga's SPIR-V of each entry point to the driver."""
    from .common import wgpu_device

    request = json.loads(sys.stdin.read())
    device = wgpu_device()
    module = device.create_shader_module(code=request["wgsl"])
    buffers = [{"array_stride": stride, "step_mode": "vertex",
                "attributes": [{"format": fmt, "offset": 0, "shader_location": location}]}
               for location, fmt, stride in request["attributes"]]
    device.create_render_pipeline(
        layout="auto",
        vertex={"module": module, "entry_point": request["entries"]["vertex"], "buffers": buffers},
        primitive={"topology": "triangle-list"},
        fragment={"module": module, "entry_point": request["entries"]["fragment"],
                  "targets": [{"format": f} for f in (request["colors"] if isinstance(request["colors"], list)
                                                      else ["rgba32float"] * request["colors"])]},
    )
    device.queue.submit([])


if __name__ == "__main__":
    _build_pipeline()
