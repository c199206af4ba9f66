"""The engine packages and the HTML preview: what `emit --package` and `shadeonce preview --html`
write, the layout the WebGPU package takes from the reflection, the three package's mapping, and
the preview page drawn in headless Chromium against the interpreter's frame (2/255 on 99.9%)."""
from __future__ import annotations

import base64
import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from shadeonce import compile as compiler
from shadeonce.cli import main
from shadeonce.packages import PackageRefusal, package_files, webgpu
from shadeonce.packages.browser import run_page
from shadeonce.packages.snippets import module_text, snippet
from shadeonce.packages.view import View, reference_image

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
HEIGHT_MAP = ROOT / "examples" / "scenes" / "height_map.toml"


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def flagship_emitted():
    flagship = compiler.load_effect(str(FLAGSHIP))
    program = compiler.build_program(flagship, compiler.load_scene_arg(None, flagship))
    return program, compiler.emit_targets(program, ["wgsl", "glsl_es"], validate=False)


def test_emit_writes_both_packages_deterministically(tmp_path, capsys):
    for out in ("a", "b"):
        code, printed, err = cli(capsys, "emit", FLAGSHIP, "--target", "glsl", "--package", "three,webgpu",
                                 "--out", tmp_path / out, "--no-cache")
        assert code == 0, err
        assert "view_dependent_bump.three.js" in printed and "view_dependent_bump.webgpu.js" in printed
    for name in ("view_dependent_bump.three.js", "view_dependent_bump.webgpu.js"):
        first, second = (tmp_path / "a" / name).read_bytes(), (tmp_path / "b" / name).read_bytes()
        assert first == second
        check = subprocess.run(["node", "--check", str(tmp_path / "a" / name)], capture_output=True, text=True)
        assert check.returncode == 0, check.stderr  # a syntactically valid ES module


def test_unknown_package_is_one_line_and_writes_nothing(tmp_path, capsys):
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--package", "unity", "--out", tmp_path / "out")
    assert code == 1 and err.count("\n") == 1
    assert "--package unity" in err and "three, webgpu" in err
    assert not (tmp_path / "out").exists()


def test_a_package_refusal_names_the_package_and_scene(tmp_path, capsys):
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--scene", HEIGHT_MAP, "--package", "webgpu",
                       "--out", tmp_path / "out", "--no-cache")
    if code == 0:  # the package has host code for derived uniforms: then it must carry them
        text = (tmp_path / "out" / "view_dependent_bump.height_map.webgpu.js").read_text()
        assert "so_pre0" in text
        return
    assert err.count("\n") == 1 and "--package webgpu" in err and "height_map.toml" in err
    assert not (tmp_path / "out").exists()


def test_webgpu_layout_is_the_reflection(flagship_emitted):
    program, emitted = flagship_emitted
    info = webgpu.layout(emitted["wgsl"])
    reflected = {u["name"]: u for s in emitted["wgsl"].stages.values() for u in s.bindings["uniforms"]}
    members = {m["name"]: (b["binding"], m["offset"]) for b in info["uniformBuffers"] for m in b["members"]}
    assert members == {name: (u["binding"], u["offset"]) for name, u in reflected.items()}
    wgsl = emitted["wgsl"].files[".wgsl"]
    for buffer in info["uniformBuffers"]:
        assert buffer["size"] % 16 == 0
        assert f"@group(0) @binding({buffer['binding']}) var<uniform>" in wgsl
    for t in info["textures"]:
        assert re.search(rf"@group\(0\) @binding\({t['binding']}\) var {t['name']}: texture_2d<f32>", wgsl)
    assert [a["location"] for a in info["attributes"]] == list(range(len(info["attributes"])))


def test_three_package_keeps_the_shaders_and_maps_three_names(flagship_emitted):
    program, emitted = flagship_emitted
    text = package_files("three", program, emitted, "view_dependent_bump")["view_dependent_bump.three.js"]
    es = emitted["glsl_es"].stages
    body = es["fragment"].text.split("\n", 1)[1]  # three writes the #version line itself
    assert json.dumps(body) in text and "#version" not in json.dumps(body)
    assert "glslVersion: THREE.GLSL3" in text and "RawShaderMaterial" in text
    for mapped in ("object.matrixWorld", "camera.projectionMatrix, camera.matrixWorldInverse", "getNormalMatrix",
                   "setFromMatrixPosition(camera.matrixWorld)", "onBeforeRender"):
        assert mapped in text
    interface = json.loads(re.search(r"export const effectInterface = (\{.*?\n\});", text, re.S).group(1))
    assert interface["engine"] == ["model", "view_proj", "normal_matrix", "eye_pos"]
    assert [a["three"] for a in interface["attributes"]] == ["position", "normal", "tangent", "uv"]
    defaults = json.loads(re.search(r"export const defaults = (\{.*?\n\});", text, re.S).group(1))
    assert set(defaults) == {"model", "normal_matrix", "view_proj", "eye_pos", "light_pos", "strength", "ambient",
                             "light_color"}


def test_three_package_fills_what_the_engine_table_says_three_gives():
    from shadeonce.engines import MAPPINGS
    from shadeonce.packages.three import ATTRIBUTES, ENGINE_TYPES

    rows = {m.name: m for m in MAPPINGS["three"]}
    assert ATTRIBUTES == {"position": "position", "normal": "normal", "uv": "uv", "tangent": "tangent"}
    uniforms = {name for name, m in rows.items() if m.kind == "uniform"}
    assert set(ENGINE_TYPES) == uniforms - {"light_pos"}  # the application's light, not three's


def test_a_package_without_its_target_refuses(flagship_emitted):
    program, emitted = flagship_emitted
    with pytest.raises(PackageRefusal, match="glsl_es"):
        package_files("three", program, {"wgsl": emitted["wgsl"]}, "view_dependent_bump")


def test_snippets_become_modules():
    for name in ("webgpu", "three"):
        text = module_text(snippet(name), "case0.view_dependent_bump")
        assert f"from './case0.view_dependent_bump.{name}.js'" in text
        assert "export async function run({ canvas, mesh, images, uniforms, camera: view" in text
        assert text.index("import ") < text.index("export async function run")


def test_preview_page_draws_the_effect_in_chromium(tmp_path, capsys):
    """The page as written, opened in headless Chromium: both frames equal the interpreter's."""
    code, printed, err = cli(capsys, "preview", FLAGSHIP, "--html", tmp_path / "page", "--size", "128")
    assert code == 0, err
    html = (tmp_path / "page" / "index.html").read_text()
    assert 'type="range"' in html or "type: 'range'" in html
    sliders = json.loads(re.search(r"const SLIDERS = (\[.*?\]);", html).group(1))
    assert {s["uniform"] for s in sliders} == {"light_pos", "strength", "ambient", "light_color"}
    assert all(s["min"] <= s["value"] <= s["max"] for s in sliders)
    result = run_page("page/index.html?report", {"/page/": tmp_path / "page"})
    flagship = compiler.load_effect(str(FLAGSHIP))
    program = compiler.build_program(flagship, compiler.load_scene_arg(None, flagship))
    expected = np.round(np.clip(reference_image(program, View()), 0.0, 1.0) * 255.0)
    for path in ("webgpu", "webgl2"):
        assert path in result, f"the preview drew no {path} frame"
        frame = np.frombuffer(base64.b64decode(result[path]), dtype=np.uint8).reshape(128, 128, 4)
        diff = np.abs(frame.astype(np.float64) - expected).max(axis=2)
        assert (diff <= 2).mean() >= 0.999, f"{path}: worst {diff.max()}/255"


def test_preview_of_a_missing_effect_is_one_line(tmp_path, capsys):
    code, _, err = cli(capsys, "preview", tmp_path / "nope.py", "--html", tmp_path / "page")
    assert code == 1 and err.count("\n") == 1 and "nope.py" in err
    assert not (tmp_path / "page").exists()
