"""Headless Chromium renders every example effect's example view (shadeonce/packages/view.py)
through the three.js package, the WebGPU package (their documented snippets, docs/engines.md) and
raw WebGL2 on the glsl_es files, and each frame is compared with the interpreter's: at most 2/255
on 99.9% of pixels. A path an effect cannot take is reported as its one-line refusal; a Chromium
that does not start fails the test. Every emitted WGSL is also validated by Dawn/Tint beside naga.
"""
from __future__ import annotations

import json
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

import backends
from backends.common import BackendError, ValidationError
from shadeonce import compile as compiler
from shadeonce.packages import PackageRefusal, frames, webgpu
from shadeonce.packages.browser import WEB
from shadeonce.packages.view import View, ViewGap, reference_image

from example_cases import CASES, IDS

TOLERANCE = 2  # of 255
SHARE = 0.999  # of the pixels within TOLERANCE
BROWSER_TARGETS = ("wgsl", "glsl_es")


def variants():
    """(effect file, scene file or None): the flagship with every example scene, the other
    example effects with their default scene (tests/example_cases.py)."""
    return CASES


def variant_id(effect: Path, scene: Path | None) -> str:
    return IDS[CASES.index((effect, scene))]


def mismatch(frame: np.ndarray, reference: np.ndarray) -> tuple[float, int]:
    """The share of pixels within TOLERANCE of the reference (8-bit), and the largest difference."""
    expected = np.round(np.clip(reference, 0.0, 1.0) * 255.0)
    diff = np.abs(frame.astype(np.float64) - expected).max(axis=2)
    return float((diff <= TOLERANCE).mean()), int(diff.max())


def build(effect: Path, scene: Path | None):
    loaded = compiler.load_effect(str(effect))
    program = compiler.build_program(loaded, compiler.load_scene_arg(None if scene is None else str(scene), loaded),
                                     str(effect))
    emitted, refused = {}, {}
    for target in BROWSER_TARGETS:
        try:
            emitted.update(compiler.emit_targets(program, [target], validate=False))
        except compiler.UserError as err:
            refused[target] = str(err)
    return program, emitted, refused


@pytest.fixture(scope="module")
def rendered():
    """Every case in one Chromium page: {(variant, path): frame, refusal text or page error}, the
    references, and a planted bug (a swizzle changed in the WebGPU package's shader)."""
    cases, results, references = [], {}, {}
    view = View()
    for effect, scene in variants():
        vid = variant_id(effect, scene)
        try:
            program, emitted, refused = build(effect, scene)
        except compiler.UserError as err:  # fails this variant's tests, not the others'
            results.update({(vid, path): f"does not build: {err}" for path in frames.PATHS})
            continue
        try:
            references[vid] = reference_image(program, view)
        except ViewGap as gap:  # an effect whose interface the example plane cannot feed: said, not drawn
            results.update({(vid, path): f"not drawn: {gap}" for path in frames.PATHS})
            continue
        name = compiler.output_name(program)
        for path in frames.PATHS:
            target = frames.NEEDS[path]
            if target in refused:
                results[(vid, path)] = f"refused: {refused[target]}"
                continue
            case_id = f"{vid}.{path}".replace(".", "_")
            try:
                frames.case_files(case_id, path, program, emitted, name, view)
            except (PackageRefusal, BackendError, ValidationError) as err:
                results[(vid, path)] = f"refused: {err}"
                continue
            cases.append((case_id, path, program, emitted, name, view))
            results[(vid, path)] = case_id
    flagship, emitted, _ = build(compiler.FLAGSHIP, None)
    wrong = dict(emitted)
    wgsl = emitted["wgsl"]
    text = wgsl.files[".wgsl"]
    assert "light.xy" in text
    wrong["wgsl"] = type(wgsl)(wgsl.target, wgsl.stages, {".wgsl": text.replace("light.xy", "light.yx", 1)})
    cases.append(("planted_bug", "webgpu", flagship, wrong, "view_dependent_bump", view))
    # the three package's mapping broken: the model's 3x3 where its inverse transpose belongs
    cases.append(("planted_mapping_bug", "three", flagship, emitted, "view_dependent_bump", view,
                  ("new THREE.Matrix3().getNormalMatrix(object.matrixWorld)",
                   "new THREE.Matrix3().setFromMatrix4(object.matrixWorld)")))
    # a user's slip: no geometry.computeTangents(); the package says so instead of drawing wrong
    cases.append(("no_tangents", "three", flagship, emitted, "view_dependent_bump", view,
                  ("geometry.computeTangents();", "")))
    frames_by_id = frames.render(cases)
    out = {key: (value if value.startswith(("refused:", "not drawn:", "does not build:")) else frames_by_id[value])
           for key, value in results.items()}
    planted = {"shader": frames_by_id["planted_bug"], "mapping": frames_by_id["planted_mapping_bug"],
               "no_tangents": frames_by_id["no_tangents"]}
    return out, references, planted, reference_image(flagship, view)


@pytest.mark.parametrize("path", frames.PATHS)
@pytest.mark.parametrize("effect,scene", CASES, ids=IDS)
def test_browser_frame_matches_interpreter(rendered, effect, scene, path):
    results, references, _, _ = rendered
    vid = variant_id(effect, scene)
    got = results[(vid, path)]
    if isinstance(got, str) and got.startswith(("refused:", "not drawn:")):
        # the path cannot take this effect, or the example mesh lacks one of its attributes: a
        # one-line reason that names what is missing is the answer, and it is reported
        assert "\n" not in got and len(got) > len("not drawn: ")
        warnings.warn(f"{vid} through {path}: {got}")
        return
    assert not isinstance(got, str), f"{vid} through {path}: the page reports: {got}"
    share, worst = mismatch(got, references[vid])
    assert share >= SHARE, (f"{vid} through {path}: {100 * share:.2f}% of pixels within {TOLERANCE}/255 "
                            f"(needs {100 * SHARE}%), worst {worst}/255")


@pytest.mark.parametrize("bug", ["shader", "mapping"])
def test_browser_comparison_catches_a_planted_bug(rendered, bug):
    """A swizzle changed in the WebGPU package's WGSL; the three package's normal matrix taken
    from the model's 3x3 (the example's model scales non-uniformly, so they differ)."""
    _, _, planted, reference = rendered
    wrong = planted[bug]
    assert not isinstance(wrong, str), wrong
    share, worst = mismatch(wrong, reference)
    assert share < SHARE and worst > 10 * TOLERANCE


def test_three_package_names_a_missing_tangent_attribute(rendered):
    _, _, planted, _ = rendered
    answer = planted["no_tangents"]
    assert isinstance(answer, str), "a geometry without tangents drew a frame"
    assert "no attribute tangent" in answer and "computeTangents" in answer


def test_reference_is_lit_and_covers_the_frame():
    program, _, _ = build(compiler.FLAGSHIP, None)
    image = reference_image(program, View())
    assert (image[..., 3] > 0).all()  # the plane covers every pixel: no edge where rasterization rules differ
    assert 0.1 < image[..., :3].mean() < 0.9 and image[..., :3].std() > 0.02


# ----- Dawn/Tint beside naga ------------------------------------------------------------------------

DAWN = WEB / "drivers" / "dawn_validate.mjs"
FORMATS = webgpu.FORMATS


def dawn(shaders: list[dict]) -> dict[str, dict]:
    result = subprocess.run(["node", str(DAWN)], input=json.dumps(shaders), capture_output=True, text=True,
                            timeout=120, cwd=WEB)
    assert result.returncode == 0, f"dawn_validate.mjs: {result.stderr.strip()}"
    return {r["name"]: r for r in map(json.loads, result.stdout.splitlines())}


def wgsl_case(name: str, emitted) -> dict:
    vertex = emitted.stages["vertex"].bindings
    return {"name": name, "code": emitted.files[".wgsl"],
            "attributes": [{"location": a["location"], "format": FORMATS[a["type"]]} for a in vertex["inputs"]],
            "color_targets": len([o for o in emitted.stages["fragment"].bindings["outputs"] if o["role"] == "color"])}


def test_dawn_validates_every_emitted_wgsl():
    shaders = []
    for effect, scene in variants():
        program, emitted, refused = build(effect, scene)
        if "wgsl" in refused:
            warnings.warn(f"{variant_id(effect, scene)}: {refused['wgsl']}")
            continue
        backends.get_backend("wgsl").validate(emitted["wgsl"], variant_id(effect, scene))  # naga
        shaders.append(wgsl_case(variant_id(effect, scene), emitted["wgsl"]))
    answers = dawn(shaders)
    assert set(answers) == {s["name"] for s in shaders}
    failed = {name: a["messages"] for name, a in answers.items() if not a["ok"]}
    assert not failed, f"Dawn/Tint rejects: {failed}"


def test_dawn_rejects_a_planted_bug():
    _, emitted, _ = build(compiler.FLAGSHIP, None)
    case = wgsl_case("wrong", emitted["wgsl"])
    case["code"] = case["code"].replace("light.xy *", "light.xyz *", 1)
    answer = dawn([case])["wrong"]
    assert not answer["ok"] and any(m["type"] == "error" and m["line"] > 0 for m in answer["messages"])
