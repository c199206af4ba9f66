"""`shadeonce check` on effects that use the grown language (tests/language_effects.py): every
colour output compared by name, the discard mask compared both ways, inputs of every type.

A target that is right passes; a target that ignores discard, discards what the reference keeps,
or writes one output where another belongs, is reported. The planted targets are the
interpreter in fp32 on a changed program (independent of the backends, so the checker itself is
what is tested), and emitted text changed by hand and run on the real driver.
"""
from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest

from backends import get_backend
from dsl import DEFAULT_SCENE
from dsl.interp import evaluate
from dsl.pipeline import build
from shadeonce.check import DRIVERS, Reference, compare, table
from shadeonce.cli import main

from language_effects import EFFECTS, effect_file

SAMPLES = 400


def interpreter_target(program, change=None):
    """A runner as check's DRIVERS are: the interpreter in fp32 on `program`, its outputs then
    passed through `change` (a planted bug)."""
    def run(code, inputs, n, mipmapped, notes):
        notes.setdefault("name", "interpreter fp32" + (" (planted)" if change else ""))
        outputs = evaluate(program.fragment, inputs, "fp32", n=n)
        return change(outputs) if change else outputs
    return run


def _check(name, change=None, samples=SAMPLES):
    effect = EFFECTS[name]
    program = build(effect, DEFAULT_SCENE)
    return compare(program, {"target": program}, samples, columns=("driver",),
                   reference=Reference.of(effect, DEFAULT_SCENE), drivers={"target": interpreter_target(program, change)})


@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_a_right_target_passes_on_every_construct(name):
    report = _check(name)
    column = report.targets["target"]["driver"]
    assert report.ok, table(report) + "\n".join(report.failures())
    assert column.failed == 0 and column.worst_ratio < 1.0
    assert column.max_abs_err < 1e-5  # fp32 against fp64: compared, not skipped


def test_every_output_is_reported_by_name():
    report = _check("two_outputs")
    outputs = report.targets["target"]["driver"].as_dict()["outputs"]
    assert list(outputs) == ["FragColor", "BrightColor"]
    assert all(o["failed_samples"] == 0 for o in outputs.values())
    text = table(report)
    assert "FragColor" in text and "BrightColor" in text


def test_a_target_that_writes_one_output_into_another_is_reported_by_name():
    def swapped(outputs):  # the float output receives the first render target's red channel
        return {**outputs, "BrightColor": outputs["FragColor"][:, :1]}

    report = _check("two_outputs", swapped)
    column = report.targets["target"]["driver"]
    assert not report.ok
    assert column.outputs["BrightColor"].failed > 0 and column.outputs["FragColor"].failed == 0
    assert all(" BrightColor sample " in line for line in column.failures), column.failures[:2]


def _discards(n_samples=SAMPLES):
    effect = EFFECTS["discarding"]
    program = build(effect, DEFAULT_SCENE)
    from shadeonce.samples import fragment_batches
    from dsl.host import prepare_inputs

    total = 0
    for batch in fragment_batches(program, n_samples):
        total += int(evaluate(program.fragment, prepare_inputs(program, "fragment", batch.given), "fp64",
                              n=batch.n)["discard"].sum())
    return total


def test_a_target_that_ignores_discard_is_reported_on_every_discarded_sample():
    def keeps_all(outputs):
        return {**outputs, "discard": np.zeros_like(outputs["discard"])}

    report = _check("discarding", keeps_all)
    column = report.targets["target"]["driver"]
    assert not report.ok
    discarded = _discards()
    assert discarded > 50  # the samples reach both sides of the condition
    assert discarded - column.discard_unsure <= column.discard_failed <= discarded
    assert any("the reference discards it, the target keeps it" in line for line in column.failures)


def test_a_target_that_discards_what_the_reference_keeps_is_reported():
    def discards_all(outputs):
        return {**outputs, "discard": np.ones_like(outputs["discard"])}

    report = _check("discarding", discards_all)
    column = report.targets["target"]["driver"]
    assert not report.ok and column.discard_failed > 50
    assert any("the reference keeps it, the target discards it" in line for line in column.failures)


def test_colours_of_discarded_samples_are_not_compared():
    def garbage_where_discarded(outputs):
        colour = outputs["FragColor"].copy()
        colour[outputs["discard"][:, 0]] = np.nan
        return {**outputs, "FragColor": colour}

    report = _check("discarding", garbage_where_discarded)
    assert report.ok, "\n".join(report.failures())


def test_a_wrong_colour_where_the_sample_is_kept_is_still_reported():
    def wrong_where_kept(outputs):
        colour = outputs["FragColor"].copy()
        colour[~outputs["discard"][:, 0], 2] += 0.01
        return {**outputs, "FragColor": colour}

    report = _check("discarding", wrong_where_kept)
    column = report.targets["target"]["driver"]
    assert column.outputs["FragColor"].failed > 50 and column.discard_failed == 0


def test_glsl_with_its_render_targets_swapped_fails_on_the_driver():
    effect = EFFECTS["two_outputs"]
    program = build(effect, DEFAULT_SCENE)
    emitted = get_backend("glsl").emit(program, spirv_counts=False)
    planted = _with_text(emitted, lambda text: text.replace("location = 0", "location = 9")
                         .replace("location = 1", "location = 0").replace("location = 9", "location = 1"))
    clean = compare(program, {"glsl": emitted}, 300, columns=("driver",), drivers=DRIVERS)
    dirty = compare(program, {"glsl": planted}, 300, columns=("driver",), drivers=DRIVERS)
    assert clean.ok, "\n".join(clean.failures())
    assert not dirty.ok and dirty.targets["glsl"]["driver"].outputs["FragColor"].failed > 0


# the targets on main that express each effect today (--target all: the others refuse it in their
# column; a name list: the C-like writers do not yet write ints and arrays); the C-like targets join
# as their writers learn control flow, ints and aggregates
C_LIKE = {"glsl", "hlsl", "wgsl"}
EXPRESSED = {"two_outputs": ("all", C_LIKE | {"arb"}), "branch": ("all", C_LIKE | {"arb"}),
             "counted_loop": ("all", C_LIKE | {"arb"}), "int_uniforms": ("all", C_LIKE | {"arb"}),
             "bones": ("all", C_LIKE | {"arb"}), "march": ("all", C_LIKE), "lights": ("all", C_LIKE),
             "discarding": ("all", C_LIKE)}


@pytest.mark.parametrize("name", sorted(EXPRESSED))
def test_the_check_command_passes_on_the_targets_that_express_the_effect(name, tmp_path, capsys):
    targets, expressed = EXPRESSED[name]
    status = main(["check", str(effect_file(tmp_path, name)), "--samples", "300", "--target", targets, "--json"])
    out = capsys.readouterr()
    assert status == 0, out.err
    report = json.loads(out.out)
    compared = {t for t, cols in report["targets"].items() if "driver" in cols and "unavailable" not in cols["driver"]}
    assert expressed <= compared, report["targets"]
    if name == "bones":  # the vertex stage indexes its bone matrices by an int attribute
        assert "unavailable" not in report["targets"]["arb"]["vertex"]
    for target, cols in report["targets"].items():
        for kind, col in cols.items():
            assert "unavailable" not in col or not col["unavailable"].startswith("error"), (target, kind, col)


def _with_text(emitted, change):
    code = emitted.stages["fragment"]
    text = change(code.text)
    assert text != code.text
    return dataclasses.replace(emitted, stages={**emitted.stages, "fragment": dataclasses.replace(code, text=text)})


def test_arb_text_whose_kil_never_kills_is_reported_as_ignoring_discard():
    effect = EFFECTS["discarding"]
    program = build(effect, DEFAULT_SCENE)
    emitted = get_backend("arb").emit(program)
    # the KIL kept, on a value that is never negative: the discard is ignored
    planted = _with_text(emitted, lambda text: re.sub(r"^KIL [^;]*;", "KIL so_const[0].y;", text, flags=re.M))
    reference = Reference.of(effect, DEFAULT_SCENE)
    clean = compare(program, {"arb": emitted}, 300, columns=("text",), reference=reference)
    dirty = compare(program, {"arb": planted}, 300, columns=("text",), reference=reference)
    assert clean.ok, "\n".join(clean.failures())
    column = dirty.targets["arb"]["text"]
    assert not dirty.ok and column.discard_failed > 50
    assert all("the reference discards it, the target keeps it" in line for line in column.failures)


def test_a_pass_that_drops_the_discard_is_seen_through_the_traced_reference():
    effect = EFFECTS["discarding"]
    program = build(effect, DEFAULT_SCENE)
    fragment = dataclasses.replace(program.fragment,
                                   outputs=tuple(o for o in program.fragment.outputs if o.role != "discard"))
    dropped = dataclasses.replace(program, fragment=fragment)  # what a pass that loses the discard would build
    emitted = get_backend("arb").emit(dropped)
    assert "KIL" not in emitted.stages["fragment"].text
    report = compare(dropped, {"arb": emitted}, 300, columns=("text",), reference=Reference.of(effect, DEFAULT_SCENE))
    column = report.targets["arb"]["text"]
    assert not report.ok and column.discard_failed > 50


def test_a_writer_that_fails_on_an_effect_is_reported_in_its_column_and_the_others_go_on(tmp_path, capsys,
                                                                                          monkeypatch):
    wgsl = get_backend("wgsl")

    def broken(program, *args, **kwargs):
        raise KeyError("int")  # as a writer that has no spelling for a type yet

    monkeypatch.setattr(type(wgsl), "emit", broken)
    status = main(["check", str(effect_file(tmp_path, "two_outputs")), "--samples", "200", "--target", "all", "--json"])
    out = capsys.readouterr()
    report = json.loads(out.out)
    assert status == 1 and "Traceback" not in out.err
    assert report["targets"]["wgsl"]["text"]["unavailable"].startswith("error: the wgsl writer failed on this effect")
    assert "unavailable" not in report["targets"]["glsl"]["driver"]
