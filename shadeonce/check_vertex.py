"""`shadeonce check`'s vertex column: each target's emitted vertex stage on a real driver against
the program as traced, in fp64.

The vertex stage has no pixels to read back, so its outputs are captured with transform feedback
on Mesa llvmpipe (GL 3.3 core, rasterization discarded): every output, the clip position
included, for every sample. GLSL and GLSL ES run as emitted. HLSL and Vulkan GLSL are compiled
by glslang to SPIR-V and translated back to GLSL 330 by SPIRV-Cross (Debian `spirv-cross`), which
keeps their arithmetic as written; the outputs are matched by location. WebGPU has no transform
feedback, and a vertex stage may not write storage buffers, so WGSL's vertex entry point runs as an
ordinary function called by a compute entry point that the harness appends to the emitted module
on lavapipe (run_wgpu.run_wgsl_vertex): the function's body is the emitted code. An
ARB vertex program has no varyings for transform feedback to name: each vertex is drawn as a point
on a pixel of its own and each result register read back as its colour (run_gl.run_arb_vertex).

The reference is the program as traced and specialized to the scene: before any optimizing
pass and without guards, evaluated in fp64, so a bug in a pass or a guard that changes a result
shows here. A sample where that reference is not finite is not compared (the guarded program
is allowed to differ there). The tolerance is check.tolerance's, with the vertex stage's own
operation count.
"""
from __future__ import annotations

import re
import subprocess
import tempfile
from pathlib import Path
from typing import Mapping

import numpy as np

from backends.common import Emitted, ToolMissing, ValidationError, block_layout, uniform_block_bytes
from dsl.domain import input_domain, random_value
from dsl.host import prepare_inputs, user_inputs
from dsl.interp import evaluate, mipmapped_textures
from dsl.ir import Program
from dsl.trace import in_trace_of

from .check import Column, MAX_REPORTED, tolerance

DEFAULT_VERTICES = 4096
UNAVAILABLE: dict[str, str] = {}  # target -> why its vertex stage cannot run here (every target runs today)


def vertex_inputs(program: Program, n: int, seed: int) -> dict:
    """n in-domain vertices: every user input of the vertex stage from its declared domain."""
    rng = np.random.default_rng([seed, 11])
    with in_trace_of(program):
        return {node.attr[1]: random_value(input_domain(node), n, rng) for node in user_inputs(program, "vertex")}


def vertex_ops(program: Program) -> int:
    return sum(1 for node in program.vertex.nodes() if not node.is_input and not node.is_const)


def _spirv_cross_glsl(spirv: bytes) -> str:
    """SPIR-V back to GLSL 330 with SPIRV-Cross, for transform feedback."""
    with tempfile.TemporaryDirectory(prefix="shadeonce-xfb-") as folder:
        path = Path(folder) / "shader.spv"
        path.write_bytes(spirv)
        try:
            done = subprocess.run(["spirv-cross", str(path), "--version", "330", "--no-es"], capture_output=True,
                                  text=True, timeout=60)
        except FileNotFoundError:
            raise ToolMissing("spirv-cross is not installed (Debian spirv-cross; scripts/setup.sh installs it)") \
                from None
    if done.returncode != 0:
        raise ValidationError(f"spirv-cross: {' '.join(done.stderr.split())}")
    return done.stdout


_INPUT = re.compile(r"layout\(location = (\d+)\) in \w+ (\w+);")
_OUTPUT = re.compile(r"^(?:layout\(location = \d+\) )?out \w+ (\w+);", re.M)
_BLOCK = re.compile(r"layout\(binding = (\d+), std140\) uniform \w+")


def _translated(code, spirv: bytes) -> tuple[str, dict, dict[int, bytes]]:
    """The SPIR-V's GLSL, bindings in run_gl.run_glsl_vertex's form, and the uniform buffer's
    bytes by binding. glslang gives attributes and varyings locations in the order the stage
    declares them, and SPIRV-Cross writes its outputs in location order."""
    text = _spirv_cross_glsl(spirv)
    b = code.bindings
    attributes = {int(m.group(1)): m.group(2) for m in _INPUT.finditer(text)}
    declared = [d for d in b["inputs"]]  # the stage's inputs in declaration order
    inputs = [dict(d, final_name=attributes[i]) for i, d in enumerate(declared)]
    outputs = [dict(o, final_name="gl_Position") for o in b["outputs"] if o["role"] == "position"]
    varyings = [o for o in b["outputs"] if o["role"] != "position"]
    outputs += [dict(o, final_name=name) for o, name in zip(varyings, _OUTPUT.findall(text))]
    blocks = {}
    found = _BLOCK.search(text)
    if found is not None and b["uniforms"]:
        members = [(u["type"], u["offset"], None) for u in b["uniforms"]]
        blocks[int(found.group(1))] = members
    textures = []  # SPIRV-Cross names an HLSL texture and its sampler as one combined sampler
    for unit, t in enumerate(b.get("textures", [])):
        combined = f"SPIRV_Cross_Combined{t['final_name']}{t.get('sampler', '')}"
        textures.append(dict(t, unit=unit, final_name=combined if re.search(rf"\b{combined}\b", text)
                             else t["final_name"]))
    return text, {"inputs": inputs, "outputs": outputs, "uniforms": [], "textures": textures}, blocks


def _run(target: str, emitted: Emitted, inputs: Mapping, n: int, mipmapped: set[str] = frozenset()) -> tuple[dict, str]:
    from backends import run_gl

    code = emitted.stages["vertex"]
    if target in ("glsl", "glsl_es", "glsl_es_highp"):
        return (run_gl.run_glsl_vertex(code.text, code.bindings, inputs, n, mipmapped=mipmapped),
                run_gl.driver_name() + ", transform feedback")
    if target in ("hlsl", "glsl_vk", "glsl_vk_separate"):
        from backends import get_backend

        suffix = ".hlsl" if target == "hlsl" else ""
        spirv = get_backend(target).compile(code.text, "vertex", "shader" + suffix)
        text, bindings, layouts = _translated(code, spirv)
        blocks = {binding: uniform_block_bytes([(block_layout(u) if "element" in u or "fields" in u else t, offset,
                                                  inputs[u["name"]]) for (t, offset, _), u
                                                 in zip(members, code.bindings["uniforms"])])
                  for binding, members in layouts.items()}
        return (run_gl.run_glsl_vertex(text, bindings, inputs, n, blocks=blocks, mipmapped=mipmapped),
                run_gl.driver_name() + ", glslang SPIR-V through SPIRV-Cross, transform feedback")
    if target == "wgsl":
        from backends import run_wgpu

        try:
            return (run_wgpu.run_wgsl_vertex(code.text, code.bindings, inputs, n, mipmapped=mipmapped),
                    run_wgpu.wgsl_vertex_driver_name())
        except run_wgpu.DriverUnavailable as err:
            raise ValidationError(str(err)) from None
    if target == "arb":
        from .check import arb_stage_inputs

        attributes, locals_, _ = arb_stage_inputs(code.bindings, inputs, set())
        got = run_gl.run_arb_vertex(code.text, attributes, locals_, n)
        return ({o["name"]: got[o["binding"]] for o in code.bindings["outputs"]},
                run_gl.driver_name().replace("GL 3.3 core", "ARB_vertex_program") + ", outputs drawn as points")
    raise ToolMissing(UNAVAILABLE.get(target, f"no vertex runner for {target}"))


def compare_vertex(program: Program, reference: Program, emitted: Mapping[str, Emitted],
                   vertices: int = DEFAULT_VERTICES, seed: int = 0) -> dict[str, Column]:
    """A "vertex" column per target: every vertex output against `reference` (the traced program)."""
    user = vertex_inputs(reference, vertices, seed)  # the traced stage declares every input the optimized one reads
    ref_inputs = prepare_inputs(reference, "vertex", user)
    ref = evaluate(reference.vertex, ref_inputs, "fp64")
    fp32 = evaluate(reference.vertex, ref_inputs, "fp32")
    inputs = prepare_inputs(program, "vertex", {n.attr[1]: user[n.attr[1]] for n in user_inputs(program, "vertex")})
    ops = vertex_ops(reference)
    columns: dict[str, Column] = {}
    for target, result in emitted.items():
        column = Column()
        columns[target] = column
        if target in UNAVAILABLE:
            column.unavailable = UNAVAILABLE[target]
            continue
        try:
            got, column.name = _run(target, result, inputs, vertices, mipmapped_textures(program.vertex))
        except ToolMissing as err:
            column.unavailable = str(err)
            continue
        except ValidationError as err:
            column.unavailable = f"error: {err}"
            continue
        for out in program.vertex.outputs:
            want = np.asarray(ref[out.name], dtype=np.float64).reshape(vertices, -1)
            # an ARB result register has four components whatever the output's size
            have = np.asarray(got[out.name], dtype=np.float64).reshape(vertices, -1)[:, :want.shape[1]]
            low = np.asarray(fp32[out.name], dtype=np.float64).reshape(want.shape)
            finite = np.isfinite(want).all(axis=1)
            with np.errstate(invalid="ignore"):
                err = np.where(finite[:, None], np.abs(have - want), 0.0)
                err = np.where(np.isnan(err), np.inf, err)
            tol = tolerance(np.where(finite[:, None], want, 0.0), np.where(finite[:, None], low, 0.0), ops)
            column.max_abs_err = max(column.max_abs_err, float(err.max()))
            column.worst_ratio = max(column.worst_ratio, float((err / tol).max()))
            bad = np.nonzero((err > tol).any(axis=1))[0]
            column.failed += len(bad)
            for i in bad[:max(0, MAX_REPORTED - len(column.failures))]:
                column.failures.append(f"{target} vertex: {out.name} of vertex {i}: expected {want[i].tolist()} "
                                       f"got {have[i].tolist()}, |err| {err[i].max():.3g} > tolerance "
                                       f"{tol[i][err[i].argmax()]:.3g}")
    return columns
