"""The driver harnesses report which samples a fragment stage discarded, exactly (a stencil that
every surviving fragment writes, read back), and `shadeonce check` compares that mask with the
reference's on every driver column.

The mask of tests/language_effects.py's "discarding" effect (and of a four-channel variant, for
the SPIR-V routes that cannot write a vec3 through wgpu) equals the interpreter's on every driver:
GLSL and GLSL ES on llvmpipe, ARB on Mesa's ARB_fragment_program, WGSL, HLSL and Vulkan GLSL
SPIR-V on lavapipe, and HLSL SPIR-V on llvmpipe through GL_ARB_gl_spirv. The variant writes
transparent black, the targets' clear colour, on a quarter of the samples it keeps, so a mask
guessed from the colour would be wrong there. Planted targets, the emitted text whose discard
never happens or always does, are reported on the driver column: the first on every sample the
reference discards, the second on every one it keeps.
"""
from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest

from backends import get_backend
from dsl import DEFAULT_SCENE, Effect, max_, vec2, vec4
from dsl.interp import evaluate, mipmapped_textures
from dsl.pipeline import build
from shadeonce.check import DRIVERS, Reference, compare, driver_outputs, table
from shadeonce.cli import main
from shadeonce.stage_values import Layout

from language_effects import EFFECTS, effect_file, quad_vertex

SAMPLES = 300


def _discarding_rgba(f, scene):
    uv = f.varying("uv", vec2, range=(-1.0, 1.0))
    cutoff = f.uniform("cutoff", float, range=(-0.5, 0.5))
    f.discard((uv.x < cutoff) | (uv.y > 0.75))
    f.out("FragColor", vec4(uv.x, 1.0, 0.0, 1.0) * max_(uv.y, 0.0))  # the clear colour (0, 0, 0, 0) where uv.y <= 0


RGBA = Effect("discarding_rgba", quad_vertex, _discarding_rgba)
# (driver, effect): every driver on both effects, but Vulkan GLSL's SPIR-V and HLSL's on wgpu,
# which have no three-channel target for "discarding"'s vec3 (check's hlsl column runs that one
# on GL instead: "hlsl_gl")
ROUTES = [(d, e) for d in ("glsl", "glsl_es", "arb", "wgsl", "hlsl_gl") for e in ("discarding", "discarding_rgba")]
ROUTES += [("hlsl_wgpu", "discarding_rgba"), ("glsl_vk", "discarding_rgba")]


def _effect(name):
    return RGBA if name == "discarding_rgba" else EFFECTS[name]


def _emit(program, target):
    backend = get_backend(target)
    return backend.emit(program) if target == "arb" else backend.emit(program, spirv_counts=False)


def _driver_mask(route, program, inputs, n):
    """The (n,) discard mask check's runner of `route` reports, and the name of what ran it."""
    target = {"hlsl_gl": "hlsl", "hlsl_wgpu": "hlsl"}.get(route, route)
    notes = {"wgpu_refused": "this test runs HLSL on GL"} if route == "hlsl_gl" else {}
    got = DRIVERS[target](_emit(program, target), inputs, n, mipmapped_textures(program.fragment), notes,
                          every_output=True, discard=True)
    assert isinstance(got, tuple), "a harness asked for the mask gives (its result, the mask)"
    if route == "hlsl_wgpu":
        assert "wgpu_refused" not in notes, notes
    return driver_outputs(got, Layout.of(program.fragment), n), notes["name"]


@pytest.mark.parametrize("route,effect", ROUTES)
def test_the_driver_mask_is_the_interpreters(route, effect):
    program = build(_effect(effect), DEFAULT_SCENE)
    rng = np.random.default_rng(7)
    # two draws' worth of samples (run_gl and run_wgpu draw 512 x 256 points at a time), values
    # that fp32 holds exactly, so that every comparison is decided alike in fp32 and fp64
    n = 512 * 256 + 3000
    inputs = {"uv": rng.uniform(-1.0, 1.0, (n, 2)).astype(np.float32).astype(np.float64), "cutoff": 0.125}
    want = evaluate(program.fragment, inputs, "fp64", n=n)["discard"].reshape(n).astype(bool)
    outputs, name = _driver_mask(route, program, inputs, n)
    got = outputs["discard"]
    assert 0.3 * n < want.sum() < 0.8 * n  # both sides of the condition, in both draws
    assert want[:1000].any() and not want[-1000:].all()
    wrong = np.nonzero(got != want)[0]
    assert len(wrong) == 0, f"{name}: {len(wrong)} samples differ, first {wrong[:5]}"
    if effect == "discarding_rgba":  # kept with the clear colour: only the stencil tells them apart
        black = ~want & (np.abs(outputs["FragColor"]).max(axis=1) == 0.0)
        assert black.sum() > 0.05 * n


def _with_text(emitted, change):
    code = emitted.stages["fragment"]
    text = change(code.text)
    assert text != code.text
    return dataclasses.replace(emitted, stages={**emitted.stages, "fragment": dataclasses.replace(code, text=text)})


# the planted conditions still read what the original's did: glslang's HLSL front end drops a
# cbuffer that nothing reads, and wgpu's automatic layout with it, which the draw could not bind
def _never_discards(target, text):
    """The text whose discard never happens: its condition X made X && !X (ARB: its KIL removed)."""
    if target == "arb":
        return re.sub(r"^KIL [^;]*;\n", "", text, flags=re.M)
    return re.sub(r"if \((.*)\) \{(\s*)discard;", r"if ((\1) && !(\1)) {\2discard;", text)


def _always_discards(target, text):
    """The text that discards every sample: its condition X made X || !X (ARB: KIL a negative
    constant)."""
    if target == "arb":
        return re.sub(r"^KIL [^;]*;", "KIL -so_const[0].y;", text, flags=re.M)
    return re.sub(r"if \((.*)\) \{(\s*)discard;", r"if ((\1) || !(\1)) {\2discard;", text)


# (check's target, effect): each harness once, HLSL on both of its routes
PLANTED = [("glsl", "discarding"), ("glsl_es", "discarding"), ("arb", "discarding"), ("wgsl", "discarding"),
           ("hlsl", "discarding"), ("hlsl", "discarding_rgba"), ("glsl_vk", "discarding_rgba")]


def _driver_column(target, effect, change=None):
    program = build(_effect(effect), DEFAULT_SCENE)
    emitted = _emit(program, target)
    if change is not None:
        emitted = _with_text(emitted, lambda text: change(target, text))
    report = compare(program, {target: emitted}, SAMPLES, columns=("driver",),
                     reference=Reference.of(_effect(effect), DEFAULT_SCENE))
    return report, report.targets[target]["driver"]


def _reference_discards(effect):
    from dsl.host import prepare_inputs
    from shadeonce.samples import fragment_batches

    program = build(_effect(effect), DEFAULT_SCENE)
    gone = kept = 0
    for batch in fragment_batches(program, SAMPLES):
        mask = evaluate(program.fragment, prepare_inputs(program, "fragment", batch.given), "fp64",
                        n=batch.n)["discard"].reshape(batch.n).astype(bool)
        gone, kept = gone + int(mask.sum()), kept + int((~mask).sum())
    return gone, kept


@pytest.mark.parametrize("target,effect", PLANTED)
def test_a_right_target_passes_with_its_mask_compared(target, effect):
    report, column = _driver_column(target, effect)
    assert report.ok, table(report) + "\n".join(report.failures())
    assert "discard" in column.outputs and "no discard mask" not in column.note, column.note
    if target == "hlsl":  # the vec3 colour runs on GL, the vec4 one through wgpu: both harnesses
        assert ("GL_ARB_gl_spirv" in column.name) == (effect == "discarding"), column.name


# a planted text, the reference's samples it gets wrong (discarded, kept), and what the failure says
PLANTS = {"never": (_never_discards, 0, "the reference discards it, the target keeps it"),
          "always": (_always_discards, 1, "the reference keeps it, the target discards it")}


@pytest.mark.parametrize("plant", sorted(PLANTS))
@pytest.mark.parametrize("target,effect", PLANTED)
def test_a_target_that_never_or_always_discards_is_reported_on_every_sample_it_gets_wrong(target, effect, plant):
    change, side, says = PLANTS[plant]
    report, column = _driver_column(target, effect, change)
    wrong = _reference_discards(effect)[side]
    assert not report.ok and wrong > 50
    assert wrong - column.discard_unsure <= column.discard_failed <= wrong
    assert column.failures and all(line.startswith(f"{target} driver: discard sample") and says in line
                                   for line in column.failures), column.failures[:2]


def test_the_check_command_compares_every_driver_columns_mask(tmp_path, capsys):
    status = main(["check", str(effect_file(tmp_path, "discarding")), "--samples", "300", "--target", "all",
                   "--json"])
    out = capsys.readouterr()
    assert status == 0, out.err
    report = json.loads(out.out)["targets"]
    ran = {t: cols["driver"] for t, cols in report.items() if "driver" in cols and "unavailable" not in cols["driver"]}
    assert {"glsl", "glsl_es", "arb", "wgsl", "hlsl"} <= set(ran), report
    for target, column in ran.items():
        assert column["outputs"]["discard"]["failed_samples"] == 0, (target, column)
        assert "no discard mask" not in column.get("note", ""), (target, column)


def test_a_runner_that_reports_no_mask_is_said_so():
    program = build(EFFECTS["discarding"], DEFAULT_SCENE)

    def colours_only(code, inputs, n, mipmapped, notes):  # a harness that cannot read a stencil
        notes.setdefault("name", "interpreter fp32, colours only")
        return {"FragColor": evaluate(program.fragment, inputs, "fp32", n=n)["FragColor"]}

    report = compare(program, {"target": program}, SAMPLES, columns=("driver",),
                     reference=Reference.of(EFFECTS["discarding"], DEFAULT_SCENE), drivers={"target": colours_only})
    column = report.targets["target"]["driver"]
    assert report.ok and "the harness reports no discard mask" in column.note
    assert "discard" not in column.outputs
