"""`shadeonce check` and shadeonce.testing.assert_backends_agree."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import backends
from dsl import DEFAULT_SCENE
from dsl.passes import guards
from dsl.passes.rewrite import rewrite_program
from dsl.pipeline import build
from shadeonce import cli
from shadeonce.check import Reference, compare, tolerance
from shadeonce.samples import fragment_batches
from shadeonce.testing import assert_backends_agree

from conftest import FLAGSHIP


def test_check_json(capsys):
    code = cli.main(["check", str(FLAGSHIP), "--json", "--samples", "3000", "--target", "glsl,wgsl,hlsl,arb"])
    out = json.loads(capsys.readouterr().out)
    assert out["samples"] >= 3000
    assert set(out["targets"]) == {"glsl", "wgsl", "hlsl", "arb"}
    for target, columns in out["targets"].items():
        driver = columns["driver"]
        assert driver["name"] and driver["max_abs_err"] < 1e-3, (target, driver)
        assert "text" in columns
    drivers_ok = all(c["driver"]["failed_samples"] == 0 for c in out["targets"].values())
    assert drivers_ok
    assert code == (0 if out["ok"] else 1)


def test_check_rejects_bad_sample_count(capsys):
    assert cli.main(["check", str(FLAGSHIP), "--samples", "0"]) == 1
    err = capsys.readouterr().err
    assert "--samples 0" in err and len(err.strip().splitlines()) == 1


def test_samples_cover_the_extremes(flagship):
    program = build(flagship, DEFAULT_SCENE)
    batches = fragment_batches(program, 1000, seed=3)
    assert sum(b.n for b in batches[:-1]) == 1000
    extreme = batches[-1]
    assert extreme.name == "extreme"
    view = extreme.given["view_ts"] / np.linalg.norm(extreme.given["view_ts"], axis=1, keepdims=True)
    assert (np.abs(view[:, 2]) < 2e-3).any()  # grazing
    assert (np.abs(view[:, 2]) == 1).any() and (np.abs(view[:, 0]) == 1).any()  # axis-aligned
    texels = extreme.given["normal_map"]
    assert set(np.unique(texels)) == {0.0, 1.0}
    # the same seed gives the same samples
    again = fragment_batches(program, 1000, seed=3)
    assert np.array_equal(again[0].given["view_ts"], batches[0].given["view_ts"])


def test_tolerance_grows_with_the_fp32_error():
    ref = np.array([[1.0, 0.0], [1.0, 0.0]])
    fp32 = np.array([[1.0, 0.0], [1.0 + 1e-3, 0.0]])
    tol = tolerance(ref, fp32, 40)
    assert tol[0, 0] < 1e-4 and tol[1, 0] > 8 * 1e-3 * 0.99


def test_assert_backends_agree_passes(flagship):
    report = assert_backends_agree(flagship, samples=1024, columns=("driver",))
    assert report["ok"] and set(report["targets"]) == set(backends.TARGETS)


def test_assert_backends_agree_names_the_worst_sample(flagship):
    program = build(flagship, DEFAULT_SCENE)
    emitted = backends.get_backend("wgsl").emit(program, spirv_counts=False)
    code = emitted.stages["fragment"]
    wrong_text = code.text.replace("ambient + ", "ambient * ", 1)
    assert wrong_text != code.text
    wrong = dataclasses.replace(emitted, stages=dict(emitted.stages, fragment=dataclasses.replace(code, text=wrong_text)),
                                files={".wgsl": wrong_text})
    with pytest.raises(AssertionError) as raised:
        assert_backends_agree(flagship, samples=1024, emitted={"wgsl": wrong}, columns=("driver",))
    message = str(raised.value)
    assert "wgsl driver" in message and "worst: wgsl driver: sample" in message
    assert "expected (" in message and "got (" in message and "ambient=(" in message


def _glsl(program):
    return {"glsl": backends.get_backend("glsl").emit(program, spirv_counts=False)}


def test_check_sees_a_pass_bug_through_the_traced_reference(flagship):
    """A planted simplifier bug (|x| -> x, an identity only for x >= 0) is emitted faithfully, so
    the optimized program cannot see it; the traced program can."""
    program = build(flagship, DEFAULT_SCENE)
    wrong = rewrite_program(program, {"abs": [lambda node: node.args[0]]})
    assert not any(n.op == "abs" for n in wrong.fragment.nodes())
    blind = compare(wrong, _glsl(wrong), samples=2048, columns=("driver",))
    assert blind.targets["glsl"]["driver"].failed == 0  # what check compared with before issue 13
    report = compare(wrong, _glsl(wrong), samples=2048, columns=("driver",),
                     reference=Reference.of(flagship, DEFAULT_SCENE))
    column = report.targets["glsl"]["driver"]
    assert column.failed > 0 and column.max_abs_err > 0.1
    right = compare(program, _glsl(program), samples=2048, columns=("driver",),
                    reference=Reference.of(flagship, DEFAULT_SCENE))
    assert right.ok


def test_check_sees_a_guard_that_changes_a_finite_result(flagship, monkeypatch):
    """The guard of before issue 13 (clamping dot(x, x) at fp16's 2^-14 in every precision)
    shortens view and light vectors below 0.0078: check must report it on the short ones."""
    monkeypatch.setattr(guards, "FLOOR", 2.0 ** -14)
    program = build(flagship, DEFAULT_SCENE)
    assert any(n.is_const and n.attr == (2.0 ** -14,) for n in program.fragment.nodes())
    report = compare(program, _glsl(program), samples=1024, columns=("driver",),
                     reference=Reference.of(flagship, DEFAULT_SCENE))
    column = report.targets["glsl"]["driver"]
    assert column.failed > 0
    assert all("extreme" in line for line in column.failures)  # the 1e-6 lengths: random ones are longer
    assert any("e-07" in line.split("view_ts=")[1].split(")")[0] or "e-07" in line.split("light_ts=")[1].split(")")[0]
               for line in column.failures)
