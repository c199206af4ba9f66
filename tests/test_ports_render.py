"""The five ports on the real drivers, against the originals' formulas and the interpreter.

For each port (the tone map once per operator), every target is emitted as `shadeonce check`
emits it (ARB under --arb-limits native) and run where check runs it: GLSL, GLSL ES and ARB on
Mesa llvmpipe through OSMesa, WGSL, Vulkan GLSL and HLSL as SPIR-V on lavapipe through wgpu
(Vulkan GLSL and HLSL on llvmpipe through GL_ARB_gl_spirv where wgpu cannot run them: the shadow
map's border colour), the vertex stage through transform feedback, WGSL's through a compute entry
point (shadeonce/check_vertex.py). The inputs are random draws from the domains the
ports declare (tests/port_formulas.py's inputs_of), with the same adjustments tests/test_ports.py
makes so that every rule of the original is exercised (shadow-map coordinates on the map, bone
ids of each kind, an HDR buffer past 1); degenerate samples are check's business, not this file's.

Every output is compared with the NumPy formula of the original (tests/port_formulas.py, written
from the original, not from the port) and with the interpreter (the program as traced, fp64),
to 1e-5: a colour per component, relatively and absolutely as test_ports.close(); a vertex output
(positions in a scene's units, whose components cancel in matrix products) relatively to its
largest component. The GLSL ES writer stores a bounded texture read as mediump (the code says so
in a comment, and its counts give how many), which llvmpipe computes in fp16: such a stage is held
to check's MEDIUMP_TOLERANCE, and glsl_es_highp, the same code with every value highp, to 1e-5.

The parallax port discards. Every harness reports the mask (a stencil every kept fragment
writes); it must equal the formula's and the interpreter's, a discarded sample must have kept the
target's clear colour (0, 0, 0, 0), and colours are compared where the formula keeps the sample.

A target that cannot express a port refuses it in one line (REFUSED). A driver that cannot run a
stage on this machine is listed with the reason (NOT_YET, VERTEX_UNAVAILABLE: both empty today)
and asserted to fail for that reason, so that the test says so when it starts to run and the entry
can go.
`python tests/test_ports_render.py` prints each comparison's figures.
"""
from __future__ import annotations

import functools
import sys
import time
from dataclasses import dataclass

import numpy as np
import pytest

from backends.common import BackendError
from backends.run_wgpu import DriverUnavailable
from dsl import load_scene
from port_formulas import (EXAMPLES, TOLERANCE, hdr_buffer, inputs_of, parallax_fragment, parallax_vertex,
                           pbr_fragment, pbr_vertex, port, run, shadow_fragment, shadow_inputs, shadow_vertex,
                           skinning_fragment, skinning_ids, skinning_vertex, tonemap_fragment, tonemap_vertex)
from shadeonce import compile as compiler
from shadeonce.check import MEDIUMP_TOLERANCE
from shadeonce.testing import run_stage

N = 384  # samples per draw
TARGETS = ("glsl", "glsl_es", "glsl_es_highp", "glsl_vk", "hlsl", "wgsl", "arb")
STAGES = ("vertex", "fragment")


@dataclass(frozen=True)
class Case:
    port: str
    operator: str | None = None  # the tone map's setting: its default, or the scene file that sets it

    @property
    def id(self) -> str:
        return self.port if self.operator is None else f"{self.port}-{self.operator}"


CASES = [Case("pbr"), Case("parallax_occlusion"), Case("shadow_mapping"), Case("skinning"),
         Case("tonemap", "exposure"), Case("tonemap", "reinhard"), Case("tonemap", "aces")]

# (port, target): the words of its one-line refusal
REFUSED = {
    ("parallax_occlusion", "arb"): "a while_loop (a data-dependent loop: ARB has no branches) cannot be written",
    ("shadow_mapping", "arb"): "texture_size (ARB has no texture size query and no integer texel fetch)",
}


@dataclass(frozen=True)
class NotYet:
    stages: tuple[str, ...]
    reason: str
    words: str  # what the failure says today


# (port, target): stages that cannot run on this machine yet, and why; an entry whose stage starts
# to run fails the test until it is taken off. Empty since Vulkan GLSL and HLSL run the shadow
# map's border colour on llvmpipe through GL_ARB_gl_spirv and HLSL writes texture_size.
NOT_YET: dict[tuple[str, str], NotYet] = {}
# targets whose vertex stage has no harness, and why: none since WGSL's runs as a compute pass
VERTEX_UNAVAILABLE: dict[str, str] = {}

VERTEX_FORMULAS = {"pbr": pbr_vertex, "parallax_occlusion": parallax_vertex, "shadow_mapping": shadow_vertex,
                   "skinning": skinning_vertex, "tonemap": tonemap_vertex}

FIGURES: dict[tuple[str, str, str], dict] = {}  # (case, target, stage) -> what the comparison measured


# ----- the programs, their code and their inputs, each made once -------------------------------------

@functools.cache
def programs(case: Case):
    """(the program as traced, the program as built and emitted) for the case's scene."""
    effect = port(case.port)
    scene = effect.default_scene
    if case.operator is not None and case.operator != effect.settings["operator"].default:
        scene = load_scene(str(EXAMPLES / "scenes" / case.port / f"{case.operator}.toml"))
    assert case.operator is None or effect.settings_for(scene).operator == case.operator
    return effect.trace(scene), compiler.build_program(effect, scene, str(EXAMPLES / f"{case.port}.py"))


@functools.cache
def emitted(case: Case, target: str):
    """(the target's code, None) or (None, its one-line refusal), as check emits it."""
    done, refused = compiler.emit_available(programs(case)[1], [target], False, refusable=(target,),
                                            spirv_counts=False, arb_limits="native")
    return done.get(target), refused.get(target)


@dataclass
class Batch:
    given: dict  # the user's inputs of the stage
    formula: object  # the original's colour (n, 4), or {output: (n, k)} for the vertex stage
    interpreter: dict  # the traced program's outputs in fp64
    gone: np.ndarray | None = None  # where the original discards


@functools.cache
def fragment_batches(case: Case) -> list[Batch]:
    traced = programs(case)[0]
    given = inputs_of(traced, "fragment", 1, N)
    if case.port == "shadow_mapping":
        given = shadow_inputs(given, N)
    if case.port != "tonemap":
        batches = [given]
    else:  # hdr is a uniform: one draw with it on, one with it off
        given["hdrBuffer"] = hdr_buffer(70)
        batches = [dict(given, hdr=True), dict(given, hdr=False)]
    out = []
    for g in batches:
        interpreter = run(traced, "fragment", g)
        if case.port == "parallax_occlusion":
            colour, gone = parallax_fragment(g)
            out.append(Batch(g, colour, interpreter, gone))
        elif case.port == "tonemap":
            out.append(Batch(g, tonemap_fragment(g, case.operator), interpreter))
        else:
            formula = {"pbr": pbr_fragment, "shadow_mapping": shadow_fragment, "skinning": skinning_fragment}
            out.append(Batch(g, formula[case.port](g), interpreter))
    return out


@functools.cache
def vertex_batch(case: Case) -> Batch:
    traced = programs(case)[0]
    given = inputs_of(traced, "vertex", 8, N)
    if case.port == "skinning":
        given["boneIds"] = skinning_ids(np.random.default_rng(50), N)
    return Batch(given, VERTEX_FORMULAS[case.port](given), run(traced, "vertex", given))


# ----- running and comparing --------------------------------------------------------------------

def code_for(case: Case, target: str, stage: str):
    """The target's code for the case, or None where the target refuses the port or the stage
    cannot run here, after asserting that it refuses or fails for the stated reason."""
    code, refusal = emitted(case, target)
    words = REFUSED.get((case.port, target))
    if words is not None:
        assert refusal is not None, f"{target} now writes {case.port}: take it off REFUSED"
        assert words in refusal and "\n" not in refusal, refusal
        return None
    pending = NOT_YET.get((case.port, target))
    if pending is not None and stage in pending.stages:
        try:
            if refusal is not None:
                raise BackendError(refusal)
            run_stage(programs(case)[1], code, stage, batches_of(case, stage)[0].given, N)
        except (BackendError, DriverUnavailable) as err:
            assert pending.words in str(err) and "\n" not in str(err), str(err)
            return None
        pytest.fail(f"{target} now runs the {stage} stage of {case.id}: take it off NOT_YET ({pending.reason})")
    assert refusal is None, f"{target} refuses {case.id}: {refusal}"
    if stage == "vertex" and target in VERTEX_UNAVAILABLE:
        with pytest.raises(DriverUnavailable, match=VERTEX_UNAVAILABLE[target]):
            run_stage(programs(case)[1], code, stage, vertex_batch(case).given, N)
        return None
    return code


def batches_of(case: Case, stage: str) -> list[Batch]:
    return [vertex_batch(case)] if stage == "vertex" else fragment_batches(case)


def bound(want: np.ndarray, per: str, mediump: bool) -> np.ndarray:
    """The allowed |got - want|: 1e-5 relatively and absolutely, per component for a colour,
    relatively to the largest component for a vector in a scene's units; at least check's
    MEDIUMP_TOLERANCE for a stage with mediump values."""
    scale = np.abs(want) if per == "component" else np.abs(want).max(axis=1, keepdims=True)
    allowed = TOLERANCE * (1.0 + scale)
    if mediump:
        allowed = np.maximum(allowed, MEDIUMP_TOLERANCE * np.maximum(1.0, np.abs(want).max(axis=1, keepdims=True)))
    return allowed


def agree(got, want, per: str, mediump: bool, what: str) -> tuple[float, float]:
    """Assert got is within bound() of want; returns the largest |got - want| and its largest
    ratio to the bound."""
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    assert got.shape == want.shape, (what, got.shape, want.shape)
    err = np.abs(got - want)
    with np.errstate(invalid="ignore"):
        ratio = err / bound(want, per, mediump)
    ratio = np.where(np.isnan(ratio), np.inf, ratio)  # a NaN on either side is a disagreement
    err = np.where(np.isnan(err), np.inf, err)
    if (ratio > 1.0).any():
        i = int(np.unravel_index(ratio.argmax(), ratio.shape)[0])
        raise AssertionError(f"{what}: {int((ratio > 1).any(axis=1).sum())} of {len(got)} samples beyond tolerance; "
                             f"worst, sample {i}: expected {want[i].tolist()}, got {got[i].tolist()}")
    return float(err.max(initial=0.0)), float(ratio.max(initial=0.0))


def mediump_in(code, stage: str) -> bool:
    return bool(code.stages[stage].counts.extra.get("mediump"))


def worse(a: tuple, b: tuple) -> tuple:
    """agree()'s figures of two comparisons taken together: the larger of each."""
    return tuple(max(x, y) for x, y in zip(a, b))


def record(case: Case, target: str, stage: str, driver: str, samples: int, formula: tuple, interpreter: tuple):
    """Add one draw's figures (agree()'s, against the formula and the interpreter) to FIGURES."""
    key = (case.id, target, stage)
    before = FIGURES.setdefault(key, {"driver": driver, "samples": 0, "formula": (0.0, 0.0), "interpreter": (0.0, 0.0)})
    before["samples"] += samples
    before["formula"] = worse(before["formula"], formula)
    before["interpreter"] = worse(before["interpreter"], interpreter)


def render_fragment(case: Case, target: str, batches: list[Batch] | None = None) -> None:
    """The fragment stage on the target's driver against the formula and the interpreter, for
    each of `batches` (the case's own by default; a test plants wrong formulas in them)."""
    code = code_for(case, target, "fragment")
    if code is None:
        return
    program = programs(case)[1]
    mediump = mediump_in(code, "fragment")
    for k, batch in enumerate(batches or fragment_batches(case)):
        got, driver = run_stage(program, code, "fragment", batch.given, N)
        colour = got["FragColor"]
        keep = np.ones(N, dtype=bool)
        where = f"{case.id} on {target} ({driver}), batch {k}"
        if batch.gone is not None:
            assert "discard" in got, f"{where}: the harness reports no discard mask"
            gone = got["discard"]
            assert (colour[gone] == 0.0).all(), f"{where}: a sample the harness calls discarded has a colour"
            assert gone.tolist() == batch.gone.tolist(), f"{where}: the discard mask differs from the formula's"
            assert gone.tolist() == batch.interpreter["discard"][:, 0].tolist(), \
                f"{where}: the discard mask differs from the interpreter's"
            assert 0 < gone.sum() < N  # both sides of the discard are exercised
            keep = ~batch.gone
        shown = f"{where}: FragColor"
        record(case, target, "fragment", driver, int(keep.sum()),
               agree(colour[keep], batch.formula[keep], "component", mediump,
                     f"{shown} against the original's formula"),
               agree(colour[keep], batch.interpreter["FragColor"][keep], "component", mediump,
                     f"{shown} against the interpreter"))


def render_vertex(case: Case, target: str, batch: Batch | None = None) -> None:
    """Every output the emitted vertex stage writes, against the formula and the interpreter,
    on `batch` (the case's own by default; a test plants a wrong formula in it)."""
    code = code_for(case, target, "vertex")
    if code is None:
        return
    program = programs(case)[1]
    batch = batch or vertex_batch(case)
    want = batch.formula
    got, driver = run_stage(program, code, "vertex", batch.given, N)
    written = {out.name for out in program.vertex.outputs}
    assert set(got) == written
    # the optimized program writes what the fragment stage reads (pbr's TexCoords, parallax's
    # FragPos are left out): every output it writes is one of the original's, and it leaves out
    # none that the fragment stage reads
    assert written <= set(want), written - set(want)
    assert not (set(want) - written) & {node.attr[1] for node in program.fragment.inputs}
    mediump = mediump_in(code, "vertex")
    worst_formula = worst_interpreter = (0.0, 0.0)
    for name in sorted(written):
        expected = np.asarray(want[name], dtype=np.float64).reshape(N, -1)
        value = np.asarray(got[name], dtype=np.float64).reshape(N, -1)[:, :expected.shape[1]]  # ARB: 4 components
        shown = f"{case.id} on {target} ({driver}): vertex output {name}"
        worst_formula = worse(worst_formula, agree(value, expected, "vector", mediump,
                                                   f"{shown} against the original's formula"))
        worst_interpreter = worse(worst_interpreter, agree(value, batch.interpreter[name], "vector", mediump,
                                                           f"{shown} against the interpreter"))
    record(case, target, "vertex", driver, N, worst_formula, worst_interpreter)


# ----- the tests ------------------------------------------------------------------------------------

@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.id)
def test_the_fragment_stage_on_the_driver_equals_the_originals_formula(case, target):
    render_fragment(case, target)


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("case", [c for c in CASES if c.operator in (None, "exposure")], ids=lambda c: c.port)
def test_the_vertex_stage_on_the_driver_equals_the_originals_formula(case, target):
    render_vertex(case, target)


def test_the_lists_name_real_ports_and_targets():
    # every pair not listed must run (code_for asserts it); a listed pair must exist to be listed
    pairs = set(REFUSED) | set(NOT_YET)
    assert {p for p, _ in pairs} <= {c.port for c in CASES} and {t for _, t in pairs} <= set(TARGETS)
    assert not set(REFUSED) & set(NOT_YET)
    assert set(VERTEX_UNAVAILABLE) <= set(TARGETS)


def test_a_planted_wrong_formula_is_reported():
    # the skinning port's lit stage with the light direction's sign flipped: max(dot(n, -l), 0)
    case = Case("skinning")
    batch = fragment_batches(case)[0]
    wrong = skinning_fragment(dict(batch.given, lightDir=-np.asarray(batch.given["lightDir"])))
    assert np.isfinite(wrong).all()
    with pytest.raises(AssertionError, match="against the original's formula"):
        render_fragment(case, "glsl", [Batch(batch.given, wrong, batch.interpreter)])


def test_a_planted_wrong_vertex_formula_is_reported():
    # skinning with the bone weights' sign flipped
    case = Case("skinning")
    batch = vertex_batch(case)
    wrong = dict(batch.given, weights=-batch.given["weights"])
    with pytest.raises(AssertionError, match="against the original's formula"):
        render_vertex(case, "glsl", Batch(batch.given, skinning_vertex(wrong), batch.interpreter))


def test_a_planted_wrong_discard_is_reported():
    # the parallax formula discarding where the march starts outside [0, 1], not where it ends
    case = Case("parallax_occlusion")
    batch = fragment_batches(case)[0]
    start = batch.given["TexCoords"]
    planted = Batch(batch.given, batch.formula, batch.interpreter, ((start < 0) | (start > 1)).any(axis=1))
    assert planted.gone.tolist() != batch.gone.tolist()
    with pytest.raises(AssertionError, match="the discard mask differs from the formula's"):
        render_fragment(case, "glsl", [planted])


def test_a_pending_entry_that_runs_is_reported(monkeypatch):
    # a stage listed as unable to run here that runs: the list must shrink
    monkeypatch.setitem(NOT_YET, ("pbr", "glsl"), NotYet(("fragment",), "planted", "words no failure says"))
    with pytest.raises(pytest.fail.Exception, match="take it off NOT_YET"):
        render_fragment(Case("pbr"), "glsl")


# ----- the figures ----------------------------------------------------------------------------------

def why_not(case: Case, target: str, stage: str) -> str:
    refused, pending = REFUSED.get((case.port, target)), NOT_YET.get((case.port, target))
    if refused:
        return f"refuses: {emitted(case, target)[1]}"
    if pending and stage in pending.stages:
        return f"not yet: {pending.reason}"
    return f"unavailable: {VERTEX_UNAVAILABLE[target]}"


def main() -> None:
    start = time.perf_counter()
    for case in CASES:
        for target in TARGETS:
            render_fragment(case, target)
            if case.operator in (None, "exposure"):
                render_vertex(case, target)
    print(f"{'port':20} {'target':14} {'stage':8} {'vs formula: |err|':>17} {'err/tol':>7} "
          f"{'vs interpreter: |err|':>21} {'err/tol':>7} {'samples':>7}  driver")
    for (case_id, target, stage), f in sorted(FIGURES.items(), key=lambda kv: (kv[0][0], TARGETS.index(kv[0][1]))):
        (fe, fr), (ie, ir) = f["formula"], f["interpreter"]
        print(f"{case_id:20} {target:14} {stage:8} {fe:17.3g} {fr:7.3f} {ie:21.3g} {ir:7.3f} {f['samples']:7d}  "
              f"{f['driver']}")
    for case in CASES:
        for target in TARGETS:
            for stage in STAGES if case.operator in (None, "exposure") else ("fragment",):
                if (case.id, target, stage) not in FIGURES:
                    print(f"{case.id:20} {target:14} {stage:8} {why_not(case, target, stage)}")
    print(f"{time.perf_counter() - start:.1f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
