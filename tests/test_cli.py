"""The command line: help, count, emit, eval, the previews, and every user mistake reported as one
line that names the file, line, key or input, with nothing left in the output folder."""
from __future__ import annotations

import json
import os
import runpy
import subprocess
import sys
import tomllib
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

import dsl
from dsl.host import prepare_inputs, user_input_names, user_inputs
from dsl.interp import evaluate
from dsl.pipeline import build
from shadeonce import compile as compiler
from shadeonce import preview
from shadeonce.cli import COMMANDS, main

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
SCENES = ROOT / "examples" / "scenes"
SUFFIXES = {"glsl": [".vert", ".frag"], "hlsl": [".hlsl"], "wgsl": [".wgsl"], "arb": [".vp", ".fp"],
            "glsl_es": [".es.vert", ".es.frag"], "glsl_vk": [".vk.vert", ".vk.frag"]}

GOOD_VERTEX = '''from dsl import Effect, mat4, texture, vec2, vec3, vec4


def vertex(v, scene):
    position = v.attribute("position", vec3)
    v.position(v.uniform("view_proj", mat4) * vec4(position, 1.0))
    v.out("uv", v.attribute("uv", vec2))

'''


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code: int, err: str, *names: str) -> str:
    assert code != 0
    lines = err.splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got:\n{err}"
    assert "Traceback" not in err
    for name in names:
        assert name in lines[0], f"{name!r} not named in: {lines[0]}"
    return lines[0]


def targets_present() -> list[str]:
    present = compiler.available_targets()
    assert present, "no backend module exists under backends/: emit and count have nothing to run"
    return present


def fragment_inputs(program, n: int = 16, seed: int = 7) -> dict[str, np.ndarray]:
    """Random inputs for the fragment stage, by the user-facing names of its specialized inputs."""
    rng = np.random.default_rng(seed)
    made = {}
    for node in user_inputs(program, "fragment"):
        name, role, t = node.attr[1], node.attr[0], node.type
        if t.is_texture:
            made[name] = rng.random((8, 8, 4))
        elif role == "varying":
            made[name] = rng.normal(size=(n, t.size)) + (0.5 if name == "uv" else 0.0)
        else:
            made[name] = rng.random(t.shape) if t.shape else np.float64(rng.random())
    return made


def flagship_program(scene=dsl.DEFAULT_SCENE):
    return build(compiler.load_effect(str(FLAGSHIP)), scene)


# ----- help -----------------------------------------------------------------------------------

def test_no_arguments_lists_the_commands_and_the_flagship_command(capsys):
    code, out, err = cli(capsys)
    assert code == 0 and err == ""
    for command in COMMANDS:
        assert f"  {command} " in out
    assert "shadeonce emit examples/view_dependent_bump.py --target all --out out" in out


def test_python_dash_m_runs_the_same_command_line():
    env = dict(os.environ)
    help_run = subprocess.run([sys.executable, "-m", "shadeonce"], cwd=ROOT, capture_output=True, text=True,
                              env=env, timeout=120)
    assert help_run.returncode == 0, help_run.stderr
    assert "shadeonce emit examples/view_dependent_bump.py" in help_run.stdout
    bad = subprocess.run([sys.executable, "-m", "shadeonce", "count", "no/such/effect.py"], cwd=ROOT,
                         capture_output=True, text=True, env=env, timeout=120)
    assert_one_line_error(bad.returncode, bad.stderr, "no/such/effect.py", "no such effect file")
    assert bad.stdout == ""


def test_default_scene_file_is_the_built_in_default():
    scene = compiler.load_scene_arg(str(SCENES / "default.toml"))
    assert {k: getattr(scene, k) for k in dsl.scene.scene_fields() if k != "source"} == \
        {k: getattr(dsl.DEFAULT_SCENE, k) for k in dsl.scene.scene_fields() if k != "source"}
    assert compiler.load_scene_arg(None).name == "default"
    with open(SCENES / "default.toml", "rb") as fh:  # exactly DESIGN.md's keys, every one spelled out
        assert sorted(tomllib.load(fh)) == ["constants", "front_facing_only", "light", "name", "normal_source",
                                            "perturb", "space", "weights"]


# ----- count ----------------------------------------------------------------------------------

def test_count_json_follows_the_design(capsys):
    present = targets_present()
    code, out, err = cli(capsys, "count", FLAGSHIP, "--target", "all", "--json")
    assert code == 0, err
    report = json.loads(out)
    assert list(report) == ["effect", "scene", "targets"]
    assert report["effect"] == "view_dependent_bump" and report["scene"] == "default"
    assert list(report["targets"]) == present
    for target, stages in report["targets"].items():
        assert list(stages) == ["vertex", "fragment"], target
        for stage, row in stages.items():
            assert list(row)[:4] == ["total", "alu", "tex", "temporaries"], (target, stage)
            assert all(isinstance(row[k], int) and row[k] >= 0 for k in ("total", "alu", "tex", "temporaries"))
            assert row["total"] == row["alu"] + row["tex"], (target, stage)
        assert stages["fragment"]["tex"] >= 2, target  # the normal map and the albedo map
    assert cli(capsys, "count", FLAGSHIP, "--target", "all", "--json")[1] == out  # same input, same bytes


def test_count_table_has_a_row_per_target_and_stage(capsys):
    present = targets_present()
    code, out, err = cli(capsys, "count", FLAGSHIP, "--target", ",".join(present))
    assert code == 0, err
    lines = out.splitlines()
    assert lines[1].split()[:6] == ["target", "stage", "total", "alu", "tex", "temporaries"]
    rows = [line.split() for line in lines[2:]]
    assert [(r[0], r[1]) for r in rows] == [(t, s) for t in present for s in ("vertex", "fragment")]
    report = json.loads(cli(capsys, "count", FLAGSHIP, "--target", ",".join(present), "--json")[1])
    for r in rows:
        assert int(r[2]) == report["targets"][r[0]][r[1]]["total"]


# ----- emit -----------------------------------------------------------------------------------

def test_emit_writes_every_present_target_and_the_reflection_file(capsys, tmp_path):
    present = targets_present()
    out = tmp_path / "out"
    code, stdout, err = cli(capsys, "emit", FLAGSHIP, "--target", "all", "--out", out)
    assert code == 0, err
    expected = {"view_dependent_bump" + s for t in present for s in SUFFIXES[t]} | {
        "view_dependent_bump" + s for s in (".json", ".host.py", ".host.js")}
    assert {p.name for p in out.iterdir()} == expected
    assert sorted(stdout.split()) == sorted(str(out / name) for name in expected)
    reflection = json.loads((out / "view_dependent_bump.json").read_text())
    assert list(reflection["targets"]) == present
    counts = json.loads(cli(capsys, "count", FLAGSHIP, "--target", "all", "--json")[1])["targets"]
    for target, entry in reflection["targets"].items():
        assert entry["files"] == ["view_dependent_bump" + s for s in SUFFIXES[target]]
        for stage in ("vertex", "fragment"):
            assert entry["stages"][stage]["counts"] == counts[target][stage]
            assert entry["stages"][stage]["bindings"], (target, stage)
    assert reflection["notes"] == list(flagship_program().notes)
    again = tmp_path / "again"
    assert cli(capsys, "emit", FLAGSHIP, "--target", "all", "--out", again)[0] == 0
    for name in expected:  # deterministic: same input, same bytes
        assert (again / name).read_bytes() == (out / name).read_bytes(), name


def test_emit_names_files_after_a_non_default_scene(capsys, tmp_path):
    target = targets_present()[0]
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--scene", SCENES / "beach.toml", "--target", target,
                       "--out", tmp_path, "--no-validate")
    assert code == 0, err
    assert {p.name for p in tmp_path.iterdir()} == \
        {"view_dependent_bump.beach" + s for s in SUFFIXES[target]} | {
            "view_dependent_bump.beach" + s for s in (".json", ".savings.txt", ".host.py", ".host.js")}
    assert json.loads((tmp_path / "view_dependent_bump.beach.json").read_text())["scene"] == "beach"


def test_emit_into_an_existing_folder_keeps_its_other_files(capsys, tmp_path):
    target = targets_present()[0]
    (tmp_path / "keep.txt").write_text("mine\n")
    assert cli(capsys, "emit", FLAGSHIP, "--target", target, "--out", tmp_path, "--no-validate")[0] == 0
    assert (tmp_path / "keep.txt").read_text() == "mine\n"
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


# ----- eval -----------------------------------------------------------------------------------

@pytest.mark.parametrize("precision", ["fp32", "fp64"])
def test_eval_round_trip_matches_the_interpreter(capsys, tmp_path, precision):
    program = flagship_program()
    given = fragment_inputs(program)
    np.savez(tmp_path / "in.npz", **given)
    code, _, err = cli(capsys, "eval", FLAGSHIP, "--inputs", tmp_path / "in.npz", "--out", tmp_path / "out.npz",
                       "--precision", precision)
    assert code == 0, err
    with np.load(tmp_path / "out.npz") as got:
        assert got.files == ["color"]
        color = got["color"]
    want = evaluate(program.fragment, prepare_inputs(program, "fragment", given), precision)["color"]
    assert color.dtype == want.dtype and color.shape == (16, 4)
    np.testing.assert_array_equal(color, want)
    first = (tmp_path / "out.npz").read_bytes()
    assert cli(capsys, "eval", FLAGSHIP, "--inputs", tmp_path / "in.npz", "--out", tmp_path / "out.npz",
               "--precision", precision)[0] == 0
    assert (tmp_path / "out.npz").read_bytes() == first


def test_eval_computes_host_derived_uniforms(capsys, tmp_path):
    scene = dsl.load_scene(str(SCENES / "everything.toml"))
    program = flagship_program(scene)
    given = fragment_inputs(program)
    assert "threshold_deg" in given and set(given) == set(user_input_names(program, "fragment"))
    np.savez(tmp_path / "in.npz", **given)
    code, _, err = cli(capsys, "eval", FLAGSHIP, "--scene", SCENES / "everything.toml",
                       "--inputs", tmp_path / "in.npz", "--out", tmp_path / "out.npz")
    assert code == 0, err
    want = evaluate(program.fragment, prepare_inputs(program, "fragment", given), "fp32")["color"]
    with np.load(tmp_path / "out.npz") as got:
        np.testing.assert_array_equal(got["color"], want)


# ----- user mistakes --------------------------------------------------------------------------

def _line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line)


def test_missing_effect_file(capsys, tmp_path):
    out = tmp_path / "out"
    code, _, err = cli(capsys, "emit", tmp_path / "nothere.py", "--out", out)
    assert_one_line_error(code, err, "nothere.py", "no such effect file")
    assert not out.exists()


def test_effect_file_without_effect(capsys, tmp_path):
    path = tmp_path / "empty_effect.py"
    path.write_text("answer = 42\n")
    out = tmp_path / "out"
    code, _, err = cli(capsys, "emit", path, "--out", out)
    assert_one_line_error(code, err, "empty_effect.py", "effect")
    assert not out.exists()


def test_type_error_in_an_effect_names_its_file_and_line(capsys, tmp_path):
    source = GOOD_VERTEX + '''def fragment(f, scene):
    uv = f.varying("uv", vec2)
    albedo = texture(f.texture("albedo_map"), uv)
    f.out("color", albedo + uv)  # vec4 + vec2


effect = Effect("mistyped", vertex, fragment)
'''
    path = tmp_path / "mistyped.py"
    path.write_text(source)
    out = tmp_path / "out"
    code, _, err = cli(capsys, "emit", path, "--out", out)
    line = _line_of(source, "albedo + uv")
    assert_one_line_error(code, err, f"mistyped.py:{line}", "vec4", "vec2")
    assert not out.exists()


def test_python_error_in_an_effect_names_its_file_and_line(capsys, tmp_path):
    source = GOOD_VERTEX + '''def fragment(f, scene):
    f.out("color", texture(f.texture("albedo_map"), uv_not_defined))


effect = Effect("broken", vertex, fragment)
'''
    path = tmp_path / "broken.py"
    path.write_text(source)
    out = tmp_path / "out"
    code, _, err = cli(capsys, "emit", path, "--out", out)
    assert_one_line_error(code, err, f"broken.py:{_line_of(source, 'uv_not_defined')}", "NameError")
    assert not out.exists()


def test_scene_with_an_unknown_key(capsys, tmp_path):
    scene = tmp_path / "odd.toml"
    scene.write_text('name = "odd"\nsunshine = true\n')
    out = tmp_path / "out"
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--scene", scene, "--out", out)
    assert_one_line_error(code, err, "odd.toml", "sunshine")
    assert not out.exists()


def test_unknown_target(capsys, tmp_path):
    out = tmp_path / "out"
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--target", "glsl,metal", "--out", out)
    assert_one_line_error(code, err, "metal", "glsl, hlsl, wgsl, arb")
    assert not out.exists()


def test_a_failure_leaves_an_existing_output_folder_as_it_was(capsys, tmp_path):
    (tmp_path / "view_dependent_bump.json").write_text("old\n")
    code, _, err = cli(capsys, "emit", tmp_path / "nothere.py", "--out", tmp_path)
    assert_one_line_error(code, err, "nothere.py")
    assert [p.name for p in tmp_path.iterdir()] == ["view_dependent_bump.json"]
    assert (tmp_path / "view_dependent_bump.json").read_text() == "old\n"


def _bad_inputs(kind: str, given: dict) -> dict:
    bad = dict(given)
    if kind == "missing":
        del bad["strength"]
    elif kind == "extra":
        bad["sunshine"] = np.zeros(3)
    elif kind == "shape":
        bad["view_ts"] = np.zeros((16, 2))
    elif kind == "texture":
        bad["albedo_map"] = np.zeros((8, 8, 3))
    return bad


@pytest.mark.parametrize("kind, names", [
    ("missing", ["strength", "expects exactly", "light_color"]),
    ("extra", ["sunshine", "expects exactly"]),
    ("shape", ["view_ts", "(16, 3)", "(16, 2)"]),
    ("texture", ["albedo_map", "(H, W, 4)"]),
])
def test_eval_rejects_inputs_that_do_not_fit(capsys, tmp_path, kind, names):
    given = fragment_inputs(flagship_program())
    np.savez(tmp_path / "in.npz", **_bad_inputs(kind, given))
    code, _, err = cli(capsys, "eval", FLAGSHIP, "--inputs", tmp_path / "in.npz", "--out", tmp_path / "out.npz")
    assert_one_line_error(code, err, "in.npz", *names)
    assert [p.name for p in tmp_path.iterdir()] == ["in.npz"]


def test_eval_missing_inputs_file(capsys, tmp_path):
    code, _, err = cli(capsys, "eval", FLAGSHIP, "--inputs", tmp_path / "none.npz", "--out", tmp_path / "out.npz")
    assert_one_line_error(code, err, "none.npz")
    assert list(tmp_path.iterdir()) == []


def test_a_malformed_command_line_is_one_line_too(capsys):
    code, _, err = cli(capsys, "eval", FLAGSHIP, "--precision", "fp8", "--inputs", "a.npz", "--out", "b.npz")
    assert_one_line_error(code, err, "--precision", "fp8")


# ----- the previews of the main job -------------------------------------------------------------

def test_previews_show_the_note_s_prediction(tmp_path, capsys):
    assert preview.main(["--out", str(tmp_path), "--width", "40", "--height", "24"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2
    means = {}
    for line in lines:
        path, figures = line.split(": ", 1)
        image = matplotlib.image.imread(path)
        assert image.shape[:2] == (24, 40 * 2 + preview.GAP)
        plain, effect = (float(part.rsplit(" ", 1)[1]) for part in figures.split(", "))
        means[Path(path).name] = (plain, effect)
    toward, away = means["preview_toward_light.png"], means["preview_away_from_light.png"]
    assert toward[1] < toward[0]  # toward the sun the sand darkens
    assert away[1] > away[0]  # away from it the sand brightens


# ----- the README -----------------------------------------------------------------------------

def test_readme_shows_the_current_flagship_and_its_glsl():
    generator = runpy.run_path(str(ROOT / "scripts" / "update_readme.py"))
    text = (ROOT / "README.md").read_text()
    assert generator["rewrite"](text) == text, "README.md is stale: run .venv/bin/python scripts/update_readme.py"


def test_readme_gives_the_two_commands_that_ci_runs():
    text = (ROOT / "README.md").read_text()
    block = text.split("## The two commands", 1)[1].split("```sh\n", 1)[1].split("```", 1)[0]
    commands = [line.split("#")[0].strip() for line in block.splitlines()]
    assert commands == ["bash scripts/main.sh", "bash scripts/test.sh"]
    assert "scripts/test.sh" in (ROOT / ".ci" / "run").read_text()
    for script in ("setup.sh", "main.sh", "test.sh"):
        check = subprocess.run(["bash", "-n", str(ROOT / "scripts" / script)], capture_output=True, text=True)
        assert check.returncode == 0, check.stderr
