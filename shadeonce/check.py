"""`shadeonce check`: each target's emitted fragment stage, read back and run on a real driver, against the fp64 interpreter; and its vertex stage (shadeonce/check_vertex.py).

For every target two columns: "text", the emitted text parsed and evaluated in fp32 NumPy
(backends.readback.evaluate_stage_text), and "driver", the emitted code run on a software GPU:
GLSL on Mesa llvmpipe (OSMesa, 3.3 core), ARB on Mesa's ARB_fragment_program (OSMesa
compatibility context), WGSL on lavapipe through wgpu, HLSL compiled by glslang to SPIR-V and
run through wgpu (naga) on lavapipe, Vulkan GLSL's SPIR-V through wgpu too; where wgpu cannot
(naga refuses HLSL's cbuffer packing; WebGPU has no border colour) the SPIR-V runs on Mesa
llvmpipe through GL_ARB_gl_spirv (the driver's name says which and why). Every driver reports
the discard mask exactly, from a stencil (backends/run_gl.py, run_wgpu.py). The reference is the
interpreter in fp64 on the same inputs (shadeonce/samples.py: random in-domain batches plus an
extreme batch), run on the program as traced (Reference): before any pass, so without folding,
simplification, guards or preshading, with the scene's [constants] given as the uniforms they fix.
A bug in a pass, or a guard that changes a result, is then an error like any backend's. Where the
traced program is not finite (a texture read no API defines, at a coordinate that is not finite
or out of fp32's reach of a texel, is NaN in the interpreter: dsl/interp.py, Context.sample), or where the operand of a guard's clamp lies below fp32's smallest
normal (in the fp64 or fp32 run of the optimized program: a zero vector normalized, the degenerate
case a guard exists for, or a length below fp32's normal range), there is no value to compare with: near it the guard normalizes rounding noise, whose
direction each target's operation order decides. There a target must give a finite colour
wherever the optimized program does in fp64, and nothing more is asked.

Tolerance, per sample i and output component: |got - ref| <= OPS * 4u * (1 + |ref_i|) + K * e32_i,
with u = 2^-24 (fp32's unit roundoff), OPS the number of operations of the stage, K = 8, and e32_i the
error of the interpreter's own fp32 run of the reference (the traced program) on that sample. The reasoning:
* every fp32 operation a conforming implementation performs is within 4u relatively of the exact
  result: +, -, * and dot products correctly rounded or fused (<= 1u per rounding, GLSL 4.x
  section 4.7.1 allows a*b+c fused), inversesqrt and RSQ at 2 ULP (GLSL's bound; ARB_fragment_program
  leaves RSQ/RCP to the implementation and Mesa computes them in full fp32 (~2^-22 relative at worst),
  texture filtering in fp32 (llvmpipe blends rgba32float with fp32 weights: a texture of texels 0
  and 1 sampled anywhere reads back the exact bilinear weight to ~1e-7, far finer than the 8 bits of
  weight GL requires), so OPS * 4u * (1 + |ref|) bounds the rounding a well-conditioned sample sees;
* where the formula amplifies rounding (normalizing a perturbed normal that nearly cancels the map's
  normal; saturate and max at their kinks are continuous and do not), the amplification is the
  same for every implementation that evaluates the same formula, and the fp32 interpreter
  measures it on that very sample: e32_i. Its per-op bound is 0.5u where a driver's is up to 2u or
  4u, and a driver may order a dot product differently, so K = 8 covers the ratio with a factor 2
  to spare.
An op whose precision the specifications leave loose (asin, acos, atan, atan2: 4096 ULP in Vulkan's
table) counts in OPS as the roundings its ULPs make (stage_ops), so only a stage using one is looser.
A wrong swizzle, operator, binding or packed component makes errors of order one, far above.
A sample where one of the reference's comparisons lies within fp32 rounding of its threshold
(shadeonce/thresholds.py) is compared like any other, but beyond tolerance it is counted apart,
"near a threshold", and not failed: a correct fp32 target may take the other side of it there.
A difference above tolerance makes the command exit 1, with one line per failing sample (at most
MAX_REPORTED per target and column) giving the sample's index, batch, inputs and both values.

Every colour output is compared (any name, float to vec4, render targets in order), side by side
in one matrix (shadeonce/stage_values.py: Layout), and each is reported by name where there are
several. A stage that discards is compared on its mask both ways: a sample the reference discards
must be discarded by the target, one it keeps must be kept, except where the reference's own fp32
run decides otherwise, the condition lies near its threshold or the sample has no value; colours
are compared only where the reference keeps the sample. The driver harnesses read the mask from
a stencil that every fragment they keep writes (backends/run_gl.py, backends/run_wgpu.py). A
harness that reads back render target 0 only, or reports no discard mask, leaves the rest
uncompared and says so in its column's note.
"""
from __future__ import annotations

import inspect
import json
import math
import sys
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Mapping

import numpy as np

import backends
from backends.common import Emitted, ToolMissing, ValidationError, block_layout, texture_for, uniform_block_bytes
from backends.run_wgpu import DriverUnavailable
from dsl.host import prepare_inputs
from dsl.interp import TextureData, evaluate, evaluate_node_values, mipmapped_textures
from dsl.ir import Program
from dsl.ops import LOOSE_PRECISION_ULPS
from dsl.passes.guards import clamped_samples

from . import compile as compiler
from .samples import Batch, fragment_batches
from .thresholds import near_threshold
from .stage_values import PER_SAMPLE, Layout, constant_value, discarded, show_value, zero_value

UNIT_ROUNDOFF = 2.0 ** -24
FLT_MIN = 2.0 ** -126  # fp32's smallest normal: a clamped operand below it is the degenerate case
PER_OP = 4.0  # units of roundoff one conforming fp32 operation may add
K = 8.0
MAX_REPORTED = 10
DEFAULT_SAMPLES = 100_000


def add_arguments(parser) -> None:
    compiler.add_effect_arguments(parser)
    compiler.add_target_argument(parser)
    compiler.add_arb_limits_argument(parser)
    parser.add_argument("--samples", type=int, default=DEFAULT_SAMPLES, metavar="N",
                        help=f"random in-domain samples (default {DEFAULT_SAMPLES}); the extreme cases come on top")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random samples (default 0)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


# ----- drivers ----------------------------------------------------------------------------------

def _index(binding: str) -> int:
    return int(binding.split("[", 1)[1].split("]", 1)[0])


def _textures_of(bindings, inputs, mipmapped, key) -> dict[int, TextureData]:
    return {key(t): texture_for(t, inputs[t["name"]], t["name"] in mipmapped) for t in bindings["textures"]}


def reads_every_output(run: Callable) -> bool:
    """Does this harness (or runner) take every_output=True, to give {output name: (n, size)} for
    every render target instead of target 0 as one (n, 4) array?"""
    return _takes(run, "every_output")


def _takes(run: Callable, keyword: str) -> bool:
    try:
        return keyword in inspect.signature(run).parameters
    except (TypeError, ValueError):
        return False


def _every_output(run: Callable, *args, every_output: bool = False, discard: bool = False):
    """run(*args), asking it for every render target, and for the discard mask of a stage that can
    discard (a harness then gives (its result, the mask)), where the caller wants them and it can."""
    asked = {"every_output": every_output and reads_every_output(run), "discard": discard and _takes(run, "discard")}
    return run(*args, **{key: True for key, wanted in asked.items() if wanted})


def _run_glsl(emitted: Emitted, inputs, n, mipmapped, notes, every_output: bool = False, discard: bool = False):
    from backends import run_gl

    code = emitted.stages["fragment"]
    notes.setdefault("name", run_gl.driver_name())
    return _every_output(run_gl.run_glsl_fragment, code.text, code.bindings, inputs, n, mipmapped,
                         every_output=every_output, discard=discard)


def _run_wgsl(emitted: Emitted, inputs, n, mipmapped, notes, every_output: bool = False, discard: bool = False):
    from backends import run_wgpu

    code = emitted.stages["fragment"]
    notes.setdefault("name", run_wgpu.driver_name())
    return _every_output(run_wgpu.run_wgsl_fragment, code.text, code.bindings, inputs, n, mipmapped,
                         every_output=every_output, discard=discard)


def hlsl_varyings(inputs: list[dict]) -> list[dict]:
    """The fragment inputs with the location glslang gives each: the varyings struct declares
    them in TEXCOORD order, which is not the order the fragment stage reads them in."""
    def texcoord(d: dict) -> int:
        semantic = d.get("semantic", d["binding"])
        if not semantic.startswith("TEXCOORD"):
            raise ValueError(f"HLSL input {d['name']}: semantic {semantic} is not a TEXCOORDn")
        return int(semantic[len("TEXCOORD"):])

    order = sorted(texcoord(d) for d in inputs)
    return [dict(d, location=order.index(texcoord(d))) for d in inputs]


def _once(notes: dict, key: str, make: Callable):
    """What `make` builds for one target, made on its first batch and kept in the target's notes:
    the HLSL is compiled by glslang (and spirv-opt) once per check, not once per batch."""
    if key not in notes:
        notes[key] = make()
    return notes[key]


def _run_hlsl(emitted: Emitted, inputs, n, mipmapped, notes, every_output: bool = False, discard: bool = False):
    from backends import run_gl, run_wgpu
    from backends.hlsl import BACKEND as HLSL

    code = emitted.stages["fragment"]
    b = code.bindings
    entry = b.get("entry_point", "ps_main")
    varyings = hlsl_varyings(b["inputs"])
    members = [(block_layout(u), u["offset"], inputs[u["name"]]) for u in b["uniforms"]]

    def on_wgpu():
        module = _once(notes, "module", lambda: run_wgpu.load_module(
            HLSL.compile(code.text, "fragment", "shader.hlsl"), "shader.hlsl"))
        resources = run_wgpu.Resources()
        if members:  # glslang: b<r> at binding 32 + r, t<i> at i, s<i> at 16 + i (backends/hlsl.py)
            resources.uniforms.append((32 + int(b["uniforms"][0]["register"][1:]), uniform_block_bytes(members)))
        for t in b["textures"]:
            i = int(t["register"][1:])
            s = None if run_wgpu.never_sampled(code.text, t["sampler"]) else 16 + int(t["sampler_register"][1:])
            resources.textures.append((i, s, texture_for(t, inputs[t["name"]], t["name"] in mipmapped)))
        return _every_output(run_wgpu.run_fragment, module, entry, varyings, resources, inputs, n,
                             every_output=every_output, discard=discard)

    def on_gl():
        spirv = _once(notes, "spirv", lambda: run_gl.compile_hlsl_for_gl(code.text, entry, "frag", len(b["textures"])))
        blocks = {int(b["uniforms"][0]["register"][1:]): uniform_block_bytes(members)} if members else {}
        textures = _textures_of(b, inputs, mipmapped, lambda t: int(t["register"][1:]))
        return _every_output(run_gl.run_spirv_fragment, spirv, entry, varyings, blocks, textures, inputs, n,
                             every_output=every_output, discard=discard)

    return _wgpu_else_gl(notes, ", HLSL through glslang SPIR-V", on_wgpu, on_gl)


def _wgpu_else_gl(notes: dict, what: str, on_wgpu: Callable, on_gl: Callable, gl_can: bool = True):
    """on_wgpu() (lavapipe through wgpu); where wgpu cannot run the code (DriverUnavailable: naga
    refuses HLSL's cbuffer packing, WebGPU has no border colour) and GL can, on_gl() (llvmpipe
    through GL_ARB_gl_spirv) from then on, with wgpu's reason kept for the column's note."""
    from backends import run_gl, run_wgpu

    if "wgpu_refused" not in notes:
        try:
            notes.setdefault("name", run_wgpu.driver_name() + what)
            return on_wgpu()
        except run_wgpu.DriverUnavailable as err:
            if not gl_can:
                raise
            notes["wgpu_refused"] = str(err)
            notes.pop("name", None)
    notes.setdefault("name", run_gl.driver_name().replace("GL 3.3 core", "GL_ARB_gl_spirv") + what)
    return on_gl()


def arb_stage_inputs(bindings, inputs, mipmapped, per_sample: bool = True):
    """An ARB stage's inputs as its program binds them, from the IR's: per-vertex or per-fragment
    values by vertex.attrib / fragment.texcoord index (per_sample=False: none, as when a vertex
    program writes the fragment program's), program.local values, textures by unit."""
    from backends.arb import fill_locals

    by_index = {_index(d["binding"]): inputs[d["name"]] for d in bindings["inputs"]} if per_sample else {}
    textures = _textures_of(bindings, inputs, mipmapped, lambda t: _index(t["binding"]))
    return by_index, fill_locals(bindings, inputs), textures


def _run_arb(emitted: Emitted, inputs, n, mipmapped, notes, every_output: bool = False, discard: bool = False):
    from backends import run_gl

    code = emitted.stages["fragment"]
    notes.setdefault("name", run_gl.driver_name().replace("GL 3.3 core", "ARB_fragment_program"))
    texcoords, locals_, textures = arb_stage_inputs(code.bindings, inputs, mipmapped)
    return _every_output(run_gl.run_arb_fragment, code.text, texcoords, locals_, textures, n, every_output=every_output,
                         discard=discard)


def _run_glsl_vk(emitted: Emitted, inputs, n, mipmapped, notes, every_output: bool = False, discard: bool = False):
    from backends import get_backend, run_gl, run_wgpu

    code = emitted.stages["fragment"]
    spirv = _once(notes, "spirv", lambda: get_backend(emitted.target).compile(code.text, "fragment"))
    return _wgpu_else_gl(
        notes, ", Vulkan GLSL through glslang SPIR-V",
        lambda: _every_output(run_wgpu.run_vulkan_fragment, spirv, code.bindings, inputs, n, mipmapped,
                              every_output=every_output, discard=discard),
        lambda: _every_output(run_gl.run_vulkan_spirv_fragment, spirv, code.bindings, inputs, n, mipmapped,
                              every_output=every_output, discard=discard),
        gl_can=run_gl.takes_vulkan_spirv(code.bindings))


# glsl_es runs on llvmpipe as GL runs GLSL (ARB_ES3_compatibility); Mesa computes its mediump
# values in fp16, so that column is held to MEDIUMP_TOLERANCE (below)
DRIVERS: dict[str, Callable] = {"glsl": _run_glsl, "hlsl": _run_hlsl, "wgsl": _run_wgsl, "arb": _run_arb,
                                "glsl_es": _run_glsl, "glsl_es_highp": _run_glsl, "glsl_vk": _run_glsl_vk,
                                "glsl_vk_separate": _run_glsl_vk}
# what an engine tolerates (issue 12: 2/255 of a colour's magnitude), for a stage with mediump values
MEDIUMP_TOLERANCE = 2.0 / 255.0


def _text_evaluator():
    """backends.readback.evaluate_stage_text, or None with the reason it is unavailable."""
    try:
        from backends.readback import evaluate_stage_text
    except ImportError as err:
        return None, f"backends.readback is not available ({err})"
    return evaluate_stage_text, ""


# ----- the reference ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Reference:
    """The fragment stage as traced for the scene, before any pass, and the scene's [constants]
    (specialization is a pass too: here they are the uniforms' values). Inputs that the passes
    removed, because they no longer affect the colour, get zeros."""

    program: Program
    constants: Mapping[str, object] = field(default_factory=dict)

    @classmethod
    def of(cls, effect, scene) -> "Reference":
        return cls(effect.trace(scene), scene.constant_map)

    def inputs(self, given: Mapping[str, object], n: int) -> dict:
        out = {}
        for node in self.program.fragment.inputs:
            role, name = node.attr
            if name in given:
                out[name] = given[name]
            elif name in self.constants:
                out[name] = constant_value(node.type, self.constants[name])
            else:
                out[name] = zero_value(node.type, role, n)
        return out

    def outputs(self, given: Mapping[str, object], n: int, precision: str) -> dict[str, np.ndarray]:
        return evaluate(self.program.fragment, self.inputs(given, n), precision, n=n)

def _stacked(stage, values: Mapping[int, tuple], layout: Layout, n: int) -> np.ndarray:
    """The colour outputs of one evaluate_node_values run, side by side as `layout` says."""
    columns = []
    for name, _start, _size in layout.outputs:
        columns += [np.broadcast_to(np.asarray(c, dtype=np.float64), (n,)) for c in values[id(stage.output(name).node)]]
    return np.stack(columns, axis=1)


def references(reference: Reference | None, program: Program, batch: Batch, inputs):
    """(fp64 reference colour, its fp32 run, which samples have a value to compare with, which must
    at least be finite: those where `program` is finite in fp64 and in fp32). The colour is every
    colour output side by side (Layout). The
    reference is the traced program (without one, `program`). A sample has no value where the
    traced program is not finite, or where the operand of one of `program`'s clamps lies below
    fp32's smallest normal in fp64 or fp32: the degenerate case, or a length below fp32's normal
    range; there the reference colour is `program`'s in fp64, and only its finiteness is checked."""
    layout = Layout.of(program.fragment)
    runs = {p: evaluate_node_values(program.fragment, inputs, p, n=batch.n) for p in ("fp64", "fp32")}
    ours, ours32 = (_stacked(program.fragment, runs[p], layout, batch.n) for p in ("fp64", "fp32"))
    valued = ~(clamped_samples(program.fragment, runs["fp64"], batch.n, FLT_MIN)
               | clamped_samples(program.fragment, runs["fp32"], batch.n, FLT_MIN))
    finite_required = np.isfinite(ours).all(axis=1) & np.isfinite(ours32).all(axis=1)
    if reference is None:
        return ours, ours32, valued, finite_required
    traced = layout.stack(reference.outputs(batch.given, batch.n, "fp64"), batch.n)
    traced32 = layout.stack(reference.outputs(batch.given, batch.n, "fp32"), batch.n)
    valued &= np.isfinite(traced).all(axis=1)
    return np.where(valued[:, None], traced, ours), traced32, valued, finite_required


def discard_references(reference: Reference | None, program: Program, batch: Batch, inputs):
    """(where the reference discards, where that is unsure): the traced program's discard output
    in fp64 (without a reference, `program`'s), unsure where its fp32 run decides otherwise, a
    condition within rounding of its threshold, on which a conforming fp32 target may go either way."""
    if reference is None:
        runs = [evaluate(program.fragment, inputs, p, n=batch.n) for p in ("fp64", "fp32")]
    else:
        runs = [reference.outputs(batch.given, batch.n, p) for p in ("fp64", "fp32")]
    gone, gone32 = (discarded(r, batch.n) for r in runs)
    return gone, gone != gone32


# ----- comparison -------------------------------------------------------------------------------

@dataclass
class OutputFigures:
    """One output's share of a column: its largest error, its ratio to tolerance, failed samples."""

    max_abs_err: float = 0.0
    worst_ratio: float = 0.0
    failed: int = 0
    compared: bool = False  # False: the harness did not read it back

    def as_dict(self) -> dict:
        if not self.compared:
            return {"unavailable": "not read back"}
        return {"max_abs_err": self.max_abs_err, "worst_err_over_tolerance": self.worst_ratio,
                "failed_samples": self.failed}


@dataclass
class Column:
    """One target's text or driver results over all batches."""

    name: str = ""
    max_abs_err: float = 0.0
    worst_ratio: float = 0.0  # largest error / tolerance
    failures: list[str] = field(default_factory=list)
    failed: int = 0
    worst: str = ""  # the failure line of the sample furthest beyond tolerance
    worst_failed_ratio: float = 0.0
    unavailable: str = ""
    note: str = ""
    # per output, for a stage with several outputs or a discard (empty for one plain output)
    outputs: dict[str, OutputFigures] = field(default_factory=dict)
    # the discard mask: samples whose discarding differs from the reference's, and those where the
    # reference's fp32 and fp64 runs disagree (a condition within rounding: not compared)
    discard_failed: int = 0
    discard_unsure: int = 0
    near_threshold: int = 0  # beyond tolerance, but near a threshold (shadeonce/thresholds.py): not failed

    def as_dict(self) -> dict:
        d = {"max_abs_err": self.max_abs_err, "worst_err_over_tolerance": self.worst_ratio,
             "failed_samples": self.failed, "near_threshold_samples": self.near_threshold}
        if self.name:
            d = {"name": self.name, **d}
        if self.outputs:
            d["outputs"] = {name: o.as_dict() for name, o in self.outputs.items()}
            if "discard" in self.outputs:
                d["outputs"]["discard"] = {"failed_samples": self.discard_failed,
                                           "unsure_samples": self.discard_unsure}
        if self.unavailable:
            d = {"unavailable": self.unavailable}
        if self.note:
            d["note"] = self.note
        return d

    def add_note(self, note: str) -> None:
        if note and note not in self.note:
            self.note = f"{self.note}; {note}" if self.note else note


def stage_ops(program: Program) -> int:
    """OPS of the tolerance: each operation counts once, one whose precision the specifications
    leave loose (dsl.ops.LOOSE_PRECISION_ULPS, e.g. atan's 4096 ULP) as many times as its ULPs
    (an ULP of fp32 is at most 2u) make PER_OP roundings."""
    return sum(max(1, int(LOOSE_PRECISION_ULPS.get(node.op, 0) * 2 // PER_OP))
               for node in program.fragment.nodes() if not node.is_input and not node.is_const)


def tolerance(ref: np.ndarray, fp32: np.ndarray, ops: int) -> np.ndarray:
    """The per-sample, per-component bound of the module docstring."""
    floor = ops * PER_OP * UNIT_ROUNDOFF * (1.0 + np.abs(ref).max(axis=1, keepdims=True))
    return floor + K * np.abs(fp32 - ref)


def _describe(batch: Batch, inputs: Mapping, i: int, program: Program) -> str:
    parts = []
    for node in program.fragment.inputs:
        role, name = node.attr
        value = inputs[name]
        if role in PER_SAMPLE:
            parts.append(f"{name}={show_value(value, i, batch.n)}")
        elif role == "uniform":
            parts.append(f"{name}={show_value(value)}")
        else:
            parts.append(f"{name}=texture {'x'.join(map(str, np.asarray(value).shape[:2]))}")
    return " ".join(parts)


def _fmt(a) -> str:
    return "(" + ", ".join(f"{x:.9g}" for x in a) + ")"


def _shown(row: np.ndarray, layout: Layout | None) -> str:
    """A sample's colour outputs: as one vector for a plain stage, else name=vector for each."""
    if layout is None or layout.plain:
        return _fmt(row)
    return " ".join(f"{name}={_fmt(row[start:start + size])}" for name, start, size in layout.outputs)


def _compare(column: Column, target: str, kind: str, got: np.ndarray, ref: np.ndarray, tol: np.ndarray,
             batch: Batch, inputs, offset: int, program: Program, near: np.ndarray | None = None,
             layout: Layout | None = None) -> None:
    """Compare one batch into `column`; a sample of `near` (near a threshold) beyond tolerance is
    counted in column.near_threshold and left out of the failures and the error figures."""
    got = np.asarray(got, dtype=np.float64).reshape(ref.shape)
    with np.errstate(invalid="ignore"):
        err = np.abs(got - ref)
        err = np.where(np.isnan(got) | np.isnan(ref), np.where(np.isnan(got) & np.isnan(ref), 0.0, np.inf), err)
        # no value to compare with (an infinite tolerance): only a non-finite colour is an error;
        # a NaN tolerance asks nothing
        unvalued = ~np.isfinite(tol)
        lost = np.isinf(tol) & ~np.isfinite(got)
        err = np.where(unvalued, np.where(lost, np.inf, 0.0), err)
    with np.errstate(invalid="ignore"):
        ratio = np.where(unvalued, err, err / tol)  # unvalued: 0, or inf for a lost colour
    if near is not None:
        apart = near & (ratio > 1.0).any(axis=1) & np.isfinite(got).all(axis=1)  # a lost colour still fails
        column.near_threshold += int(apart.sum())
        err, ratio = np.where(apart[:, None], 0.0, err), np.where(apart[:, None], 0.0, ratio)
    column.max_abs_err = max(column.max_abs_err, float(err.max(initial=0.0)))
    column.worst_ratio = max(column.worst_ratio, float(ratio.max(initial=0.0)))
    bad = np.nonzero((ratio > 1.0).any(axis=1))[0]
    column.failed += len(bad)
    if layout is not None and not layout.plain:
        for name, start, size in layout.outputs:
            figures = column.outputs.setdefault(name, OutputFigures())
            part, part_ratio = err[:, start:start + size], ratio[:, start:start + size]
            figures.max_abs_err = max(figures.max_abs_err, float(part.max(initial=0.0)))
            figures.worst_ratio = max(figures.worst_ratio, float(part_ratio.max(initial=0.0)))
            figures.failed += int((part_ratio > 1.0).any(axis=1).sum())
            figures.compared |= bool((~np.isnan(tol[:, start:start + size])).any())

    def line(i):
        j = int(ratio[i].argmax())
        which = "" if layout is None or layout.plain else f" {layout.of_column(j)}"
        return (f"{target} {kind}:{which} sample {offset + i} ({batch.name} #{i}): expected {_shown(ref[i], layout)} "
                f"got {_shown(got[i], layout)}, |err| {err[i].max():.3g} > tolerance {tol[i][err[i].argmax()]:.3g}; "
                f"inputs: {_describe(batch, inputs, i, program)}")

    for i in bad[:max(0, MAX_REPORTED - len(column.failures))]:
        column.failures.append(line(i))
    if len(bad):
        ratios = ratio[bad].max(axis=1)
        if ratios.max() > column.worst_failed_ratio:
            column.worst_failed_ratio = float(ratios.max())
            column.worst = line(bad[int(ratios.argmax())])


def _compare_discard(column: Column, target: str, kind: str, got: np.ndarray, want: np.ndarray, unsure: np.ndarray,
                     batch: Batch, inputs, offset: int, program: Program) -> None:
    """A sample the reference discards must be discarded by the target, and one it keeps kept,
    except where the reference's own fp32 run decides otherwise (`unsure`)."""
    column.outputs.setdefault("discard", OutputFigures())
    wrong = (got != want) & ~unsure
    bad = np.nonzero(wrong)[0]
    column.failed += len(bad)
    column.discard_failed += len(bad)
    column.discard_unsure += int(unsure.sum())

    def line(i):
        says = "discards" if want[i] else "keeps"
        does = "discards" if got[i] else "keeps"
        return (f"{target} {kind}: discard sample {offset + i} ({batch.name} #{i}): the reference {says} it, "
                f"the target {does} it; inputs: {_describe(batch, inputs, i, program)}")

    for i in bad[:max(0, MAX_REPORTED - len(column.failures))]:
        column.failures.append(line(i))
    if len(bad) and column.worst_failed_ratio < math.inf:
        column.worst_failed_ratio = math.inf
        column.worst = line(bad[0])


@dataclass
class Report:
    effect: str
    scene: str
    samples: int
    targets: dict[str, dict[str, Column]]
    seconds: float = 0.0
    without_value: int = 0  # samples the reference gives no value (references()): only finiteness asked

    @property
    def ok(self) -> bool:
        return all(c.failed == 0 and not (c.unavailable and c.unavailable.startswith("error"))
                   for cols in self.targets.values() for c in cols.values())

    def failures(self) -> list[str]:
        return [line for cols in self.targets.values() for c in cols.values() for line in c.failures]

    def as_dict(self) -> dict:
        return {"ok": self.ok, "effect": self.effect, "scene": self.scene, "samples": self.samples,
                "samples_without_value": self.without_value, "seconds": round(self.seconds, 2),
                "tolerance": f"ops * {PER_OP:g} * 2^-24 * (1 + |ref|) + {K:g} * |fp32 interpreter - fp64|",
                "targets": {t: {k: c.as_dict() for k, c in cols.items()} for t, cols in self.targets.items()}}


def driver_outputs(got, layout: Layout, n: int) -> dict:
    """A harness's result as {output name: (n, k) array}, with "discard" ((n,) bool) where it
    reports one. A harness that returns one (n, 4) array gives render target 0: the first output;
    one asked for the discard mask returns (that result, the mask)."""
    if isinstance(got, tuple):
        result, mask = got
        return {**driver_outputs(result, layout, n), "discard": np.asarray(mask, dtype=bool).reshape(n)}
    if isinstance(got, Mapping):
        return dict(got)
    return {layout.names[0]: np.asarray(got, dtype=np.float64).reshape(n, -1)}


def _judge(col: Column, target: str, kind: str, outputs: Mapping, ref: np.ndarray, tol: np.ndarray, gone, unsure,
           layout: Layout, batch: Batch, inputs, offset: int, program: Program, near: np.ndarray | None) -> None:
    """One target's outputs for one batch: the discard mask, then every colour output where the
    reference keeps the sample (a discarded fragment has no colour)."""
    tol = tol.copy()
    missing = layout.missing(outputs)
    if missing:  # a harness that reads back fewer render targets: those are not compared, and said so
        col.add_note(f"{', '.join(missing)} not read back by the harness: not compared")
        tol[:, layout.columns(missing)] = np.nan
    if gone is not None:
        if kind == "text" and "discard" not in outputs:  # a reader gives the mask of any text that discards
            outputs = {**outputs, "discard": np.zeros((batch.n, 1), dtype=bool)}
        if "discard" in outputs:
            got_gone = discarded(outputs, batch.n)
            _compare_discard(col, target, kind, got_gone, gone, unsure, batch, inputs, offset, program)
            tol[got_gone] = np.nan  # counted above where it is wrong; no colour to compare
        else:
            col.add_note("the harness reports no discard mask: colours compared where the reference keeps the sample")
        tol[gone | unsure] = np.nan
    got = layout.stack(outputs, batch.n)
    _compare(col, target, kind, got, ref, tol, batch, inputs, offset, program, near, layout)


def compare(program: Program, emitted: Mapping[str, Emitted], samples: int = DEFAULT_SAMPLES, seed: int = 0,
            columns=("text", "driver"), reference: Reference | None = None,
            drivers: Mapping[str, Callable] | None = None) -> Report:
    """Every target of `emitted` against the fp64 interpreter on fragment_batches(program, samples):
    of `reference` (the program as traced; see Reference) where that is finite, else of `program`
    itself (None: `program` everywhere, which checks the backends alone). Every colour output is
    compared, and the discard mask where the stage discards. `drivers` replaces DRIVERS (a
    runner per target, called as DRIVERS' are)."""
    start = time.perf_counter()
    batches = fragment_batches(program, samples, seed)
    ops = stage_ops(program)
    mipmapped = mipmapped_textures(program.fragment)
    evaluate_text, text_missing = _text_evaluator()
    report = Report(program.name, program.scene, sum(b.n for b in batches),
                    {t: {c: Column() for c in columns} for t in emitted})
    notes = {t: {} for t in emitted}
    layout = Layout.of(program.fragment)
    if reference is not None and Layout.of(reference.program.fragment).discard:  # a pass must not drop it
        layout = replace(layout, discard=True)
    offset = 0
    for batch in batches:
        inputs = prepare_inputs(program, "fragment", batch.given)
        ref, fp32, valued, finite_required = references(reference, program, batch, inputs)
        report.without_value += int((~valued).sum())
        near = near_threshold(reference.program.fragment if reference is not None else program.fragment,
                              reference.inputs(batch.given, batch.n) if reference is not None else inputs,
                              batch.n, ops, K, PER_OP, UNIT_ROUNDOFF) & valued
        with np.errstate(invalid="ignore"):
            tol = np.where(valued[:, None], tolerance(ref, fp32, ops), np.inf)
            # no value, or no fp32 arithmetic that gets one: only a lost colour is an error
            tol = np.where(np.isnan(tol).any(axis=1, keepdims=True), np.inf, tol)
        tol[~finite_required & np.isinf(tol).any(axis=1)] = np.nan  # not even finiteness asked
        gone, unsure = discard_references(reference, program, batch, inputs) if layout.discard else (None, None)
        if unsure is not None:
            # a condition within rounding of its threshold: either side is right; a sample without
            # a value (a texture read no API defines): its condition compares NaN, nothing is asked
            unsure = unsure | near | ~valued

        def judge(col: Column, target: str, kind: str, outputs: Mapping, tol: np.ndarray) -> None:
            _judge(col, target, kind, outputs, ref, tol, gone, unsure, layout, batch, inputs, offset, program, near)

        for target, code in emitted.items():
            cols = report.targets[target]
            # mediump values: fp16 on llvmpipe and in the reader, so both columns take an engine's 2/255
            target_tol = tol
            if isinstance(code, Emitted) and code.stages["fragment"].counts.extra.get("mediump"):
                target_tol = np.maximum(tol, MEDIUMP_TOLERANCE * np.maximum(1.0, np.abs(ref).max(axis=1, keepdims=True)))
            if "text" in cols:
                col = cols["text"]
                if evaluate_text is None:
                    col.unavailable = text_missing
                elif target not in backends.KNOWN_TARGETS:  # backends/readback.py reads every target
                    col.unavailable = f"no text reader for {target} (backends/readback.py)"
                elif not col.unavailable:
                    try:
                        got = evaluate_text(target, code, "fragment", inputs, "fp32")
                        judge(col, target, "text", got, target_tol)
                    except Exception as err:  # a reader that cannot read the text is a failure to report
                        col.unavailable = f"error: {type(err).__name__}: {err}"
            if "driver" in cols:
                col = cols["driver"]
                if col.unavailable:
                    continue
                try:
                    run = (drivers or DRIVERS)[target]
                    got = _every_output(run, code, inputs, batch.n, mipmapped, notes[target],
                                        every_output=not layout.plain, discard=layout.discard)
                except ToolMissing:
                    raise
                except ValidationError as err:
                    col.unavailable = f"error: {err}"
                    continue
                except DriverUnavailable as err:  # it cannot run this code at all: say why, compare nothing
                    col.unavailable = str(err)
                    continue
                col.name = notes[target].get("name", "")
                if "wgpu_refused" in notes[target]:
                    col.add_note(notes[target]["wgpu_refused"])
                judge(col, target, "driver", driver_outputs(got, layout, batch.n), target_tol)
        offset += batch.n
    report.seconds = time.perf_counter() - start
    return report


def table(report: Report) -> str:
    without = f" ({report.without_value} without a value to compare: only finiteness asked there)" \
        if report.without_value else ""
    lines = [f"{report.effect} ({report.scene}): {report.samples} samples{without}, reference: the traced program "
             f"in fp64, {report.seconds:.1f} s",
             f"{'target':16} {'column':7} {'max |err|':>11} {'err/tol':>8} {'failed':>7}  driver"]
    for target, cols in report.targets.items():
        for kind, c in cols.items():
            if c.unavailable:
                lines.append(f"{target:16} {kind:7} {'-':>11} {'-':>8} {'-':>7}  unavailable: {c.unavailable}")
                continue
            lines.append(f"{target:16} {kind:7} {c.max_abs_err:11.3g} {c.worst_ratio:8.3f} {c.failed:7d}  {c.name}")
            for name, o in sorted(c.outputs.items(), key=lambda item: item[0] == "discard"):
                if name == "discard":
                    unsure = f" ({c.discard_unsure} within rounding of the condition or without a value, not compared)" \
                        if c.discard_unsure else ""
                    lines.append(f"{'':16} {'discard':7} {'':11} {'':8} {c.discard_failed:7d}  mask{unsure}")
                elif not o.compared:
                    lines.append(f"{'':16} {'output':7} {'-':>11} {'-':>8} {'-':>7}  {name}: not read back")
                else:
                    lines.append(f"{'':16} {'output':7} {o.max_abs_err:11.3g} {o.worst_ratio:8.3f} {o.failed:7d}  "
                                 f"{name}")
            if c.note:
                lines.append(f"{'':17}note: {c.note}")
            if c.near_threshold:
                lines.append(f"{'':17}near a threshold: {c.near_threshold} samples beyond tolerance where a "
                             f"comparison lies within fp32 rounding of its threshold; set apart, not failed")
    differs = any(c.failed for cols in report.targets.values() for c in cols.values())
    lines.append("ok: all within tolerance" if report.ok else "FAILED: differences above tolerance" if differs
                 else "FAILED: a column above is an error")
    return "\n".join(lines) + "\n"


def run(args) -> int:
    if args.samples < 1:
        raise compiler.UserError(f"--samples {args.samples}: give a positive number of samples")
    from dsl.passes import specialize

    from .check_vertex import DEFAULT_VERTICES, compare_vertex

    effect = compiler.load_effect(args.effect)
    scene = compiler.load_scene_arg(args.scene, effect)
    program = compiler.build_program(effect, scene, args.effect)
    targets = compiler.resolve_targets(args.target)
    refusable = compiler.refusable_targets(args.target)
    emitted, refused, broken = {}, {}, {}
    for target in targets:  # one at a time: a writer that fails on this effect leaves the others checked
        try:
            # no SPIR-V counts: check shows none, and they cost a glslang run per stage and a capture for WGSL
            done, no = compiler.emit_available(program, [target], False, refusable, spirv_counts=False,
                                               arb_limits=args.arb_limits)
        except (compiler.UserError, ToolMissing):
            raise
        except Exception as err:  # a bug in a writer, not the user's mistake: its column says so, exit 1
            if target not in refusable:
                raise
            broken[target] = f"error: the {target} writer failed on this effect: {type(err).__name__}: {err}"
            continue
        emitted.update(done)
        refused.update(no)
    try:
        reference = Reference.of(effect, scene)  # traced once, for both stages' columns
        report = compare(program, emitted, args.samples, args.seed, reference=reference)
        traced = specialize(reference.program, scene)  # the scene's constants folded, no other pass
        for target, column in compare_vertex(program, traced, emitted, min(args.samples, DEFAULT_VERTICES),
                                             args.seed).items():
            report.targets[target]["vertex"] = column
    except ToolMissing as err:
        raise compiler.UserError(str(err)) from None
    for target, reason in refused.items():  # its own column says so; the other targets were checked
        report.targets[target] = {"text": Column(unavailable=f"refused: {reason}")}
    for target, reason in broken.items():
        report.targets[target] = {"text": Column(unavailable=reason)}
    for line in report.failures():
        sys.stderr.write(line + "\n")
    if args.json:
        sys.stdout.write(json.dumps(report.as_dict(), indent=2) + "\n")
    else:
        sys.stdout.write(table(report))
    return 0 if report.ok else 1
