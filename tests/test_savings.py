"""What a scene saves against the uber-shader: `count --scene` beside the uber counts, and the
saving report `emit --scene` writes, with every removal attributed to the setting that causes it."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

import dsl
from dsl.pipeline import build
from shadeonce import compile as compiler
from shadeonce import savings
from shadeonce.cli import main

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
SCENES = ROOT / "examples" / "scenes"
FAST_TARGETS = "wgsl,arb"  # counts without spawning glslang: enough to check the arithmetic of the tables


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def report_for(scene_name: str, targets=("wgsl", "arb")) -> str:
    effect = compiler.load_effect(str(FLAGSHIP))
    scene = dsl.load_scene(str(SCENES / f"{scene_name}.toml"))
    program = build(effect, scene)
    uber = build(effect, effect.uber_scene())
    counts = compiler.counts_table(compiler.emit_targets(program, targets, validate=False))
    uber_counts = compiler.counts_table(compiler.emit_targets(uber, targets, validate=False))
    return savings.report_text(effect, scene, program, counts, uber, uber_counts)


def test_the_uber_scene_is_examples_everything():
    effect = compiler.load_effect(str(FLAGSHIP))
    on_disk, uber = dsl.load_scene(str(SCENES / "everything.toml")), effect.uber_scene()
    assert effect.settings_for(on_disk)._values == effect.settings_for(uber)._values
    assert uber.constants == () == on_disk.constants  # every constant a uniform
    assert all(effect.settings_for(uber).weights._values[f"weights.{w}"] for w in ("gloss", "bump", "highpass"))


# ----- count --scene ------------------------------------------------------------------------------

def test_count_json_puts_the_uber_counts_and_the_saving_beside_the_design_shape(capsys):
    code, out, err = cli(capsys, "count", FLAGSHIP, "--scene", SCENES / "flat.toml", "--target", FAST_TARGETS,
                         "--json")
    assert code == 0, err
    report = json.loads(out)
    assert list(report) == ["effect", "scene", "targets", "uber", "saved"]
    assert report["scene"] == "flat" and report["uber"]["scene"] == "everything"
    for target in ("wgsl", "arb"):
        for stage in ("vertex", "fragment"):
            mine, uber = report["targets"][target][stage], report["uber"]["targets"][target][stage]
            assert mine["total"] == mine["alu"] + mine["tex"]
            assert report["saved"][target][stage] == {k: uber[k] - mine[k] for k in savings.COUNT_KEYS}
        # plain normal mapping drops the gloss and coarse-normal fetches and the whole perturbation
        assert report["saved"][target]["fragment"]["tex"] == 2
        assert report["saved"][target]["fragment"]["alu"] > 10
    plain = json.loads(cli(capsys, "count", FLAGSHIP, "--scene", SCENES / "flat.toml", "--target", FAST_TARGETS,
                           "--json")[1])
    assert plain == report  # same input, same output


def test_count_of_the_uber_scene_saves_nothing(capsys):
    code, out, err = cli(capsys, "count", FLAGSHIP, "--scene", SCENES / "everything.toml", "--target", "arb",
                         "--json")
    assert code == 0, err
    report = json.loads(out)
    assert report["targets"] == report["uber"]["targets"]
    assert all(v == 0 for stages in report["saved"].values() for row in stages.values() for v in row.values())


def test_count_table_shows_uber_and_saved_columns(capsys):
    code, out, err = cli(capsys, "count", FLAGSHIP, "--scene", SCENES / "default.toml", "--target", "arb")
    assert code == 0, err
    lines = out.splitlines()
    assert "uber-shader: scene everything" in lines[0]
    header = lines[1].split()
    rows = [dict(zip(header, line.split())) for line in lines[2:]]
    assert [(r["target"], r["stage"]) for r in rows] == [("arb", "vertex"), ("arb", "fragment")]
    report = json.loads(cli(capsys, "count", FLAGSHIP, "--scene", SCENES / "default.toml", "--target", "arb",
                            "--json")[1])
    for r in rows:
        stage = r["stage"]
        assert int(r["uber_total"]) == report["uber"]["targets"]["arb"][stage]["total"]
        assert int(r["saved_total"]) == int(r["uber_total"]) - int(r["total"])


def test_count_without_scene_keeps_the_plain_shape_unless_asked(capsys):
    plain = json.loads(cli(capsys, "count", FLAGSHIP, "--target", "arb", "--json")[1])
    assert list(plain) == ["effect", "scene", "targets"]
    compared = json.loads(cli(capsys, "count", FLAGSHIP, "--target", "arb", "--json", "--uber")[1])
    assert list(compared) == ["effect", "scene", "targets", "uber", "saved"]


# ----- the saving report ---------------------------------------------------------------------------

def test_default_report_names_each_removal_and_its_setting():
    text = report_for("default")
    assert "  fragment texture gloss_map: removed, weights.gloss = false\n" in text
    assert "  fragment uniform threshold_deg: folded, [constants] threshold_deg = 0.0\n" in text
    for varying in ("view_ws", "light_ws", "normal_ws", "tangent_ws", "bitangent_ws"):
        assert f"  varying {varying}: removed, space = 'tangent'\n" in text
    assert "  varying view_ts: added, space = 'tangent'\n" in text
    assert "  front_facing_only" not in text  # the default does not differ from the uber there
    assert "weights.highpass = false: fragment -" in text  # the coarse normal fetch and its arithmetic
    assert "sample_bias" in text.split("weights.highpass = false:", 1)[1].splitlines()[0]


def test_per_vertex_report_moves_the_perturbation_to_a_varying():
    text = report_for("per_vertex")
    line = next(l for l in text.splitlines() if l.startswith("  varying perturb_ts:"))
    assert line.startswith("  varying perturb_ts: added, ") and "perturb = 'per_vertex'" in line
    assert "  fragment uniform strength: removed, perturb = 'per_vertex'\n" in text
    assert "  vertex uniform strength: added, perturb = 'per_vertex'\n" in text


def test_flat_report_needs_two_settings_for_the_gloss_map():
    text = report_for("flat")
    # the gloss weight alone cannot be put back (weights need a perturbation), so the search pairs them
    assert "  fragment texture gloss_map: removed, perturb = 'off' and weights.gloss = false\n" in text
    assert "  vertex uniform eye_pos: removed, perturb = 'off'\n" in text


def test_host_computed_uniforms_are_listed():
    text = report_for("height_map", targets=("wgsl",))
    assert "  so_pre0 = neg(height_scale): computed on the host\n" in text
    assert "  fragment texture height_map: added, normal_source = 'height_map'\n" in text
    assert report_for("everything").count("nothing") >= 3  # the uber-shader leaves nothing out


def test_counts_section_agrees_with_the_backends():
    text = report_for("flat", targets=("arb",))
    row = next(l.split() for l in text.splitlines() if l.startswith("  arb") and "fragment" in l)
    effect = compiler.load_effect(str(FLAGSHIP))
    mine = compiler.emit_targets(build(effect, dsl.load_scene(str(SCENES / "flat.toml"))), ["arb"], False)
    uber = compiler.emit_targets(build(effect, effect.uber_scene()), ["arb"], False)
    scene_total, uber_total = mine["arb"].stages["fragment"].counts.total, uber["arb"].stages["fragment"].counts.total
    assert row[2:5] == [str(scene_total), str(uber_total), str(uber_total - scene_total)]


TOY = '''from dsl import Effect, Setting, mat4, texture, vec2, vec3, vec4


def vertex(v, scene):
    v.position(v.uniform("view_proj", mat4) * vec4(v.attribute("position", vec3), 1.0))
    v.out("uv", v.attribute("uv", vec2))


def fragment(f, scene):
    uv = f.varying("uv", vec2)
    color = texture(f.texture("base"), uv)
    if scene.dusty:
        color = color * texture(f.texture("dust"), uv).x
    f.out("color", color * f.uniform("tint", vec4))


effect = Effect("toy", vertex, fragment, settings={"dusty": Setting(False, uber=True)})
'''


def test_attribution_is_searched_not_a_table_of_names(tmp_path):
    path = tmp_path / "toy.py"
    path.write_text(TOY)
    effect = compiler.load_effect(str(path))
    scene = dsl.scene.scene_from_dict({"name": "plain", "constants": {"tint": [1.0, 0.5, 0.5, 1.0]}})
    program, uber = build(effect, scene), build(effect, effect.uber_scene())
    counts = compiler.counts_table(compiler.emit_targets(program, ["arb"], False))
    uber_counts = compiler.counts_table(compiler.emit_targets(uber, ["arb"], False))
    text = savings.report_text(effect, scene, program, counts, uber, uber_counts)
    assert "  fragment texture dust: removed, dusty = false\n" in text
    assert "  fragment uniform tint: folded, [constants] tint = [1.0, 0.5, 0.5, 1.0]\n" in text
    assert "base" not in text.split("added (", 1)[0].split("left out", 1)[1]  # kept: not reported


@pytest.mark.parametrize("scene_name", ["default", "beach", "flat", "per_vertex", "world_space", "everything",
                                        "height_map"])
def test_report_golden(golden, scene_name):
    """The part of each report that is the program's interface, not the backends' counts (which other
    work improves): readable text under tests/golden/savings/."""
    text = report_for(scene_name, targets=("wgsl",))
    assert text == report_for(scene_name, targets=("wgsl",))  # deterministic
    golden(f"savings/{scene_name}.txt", text.split("instructions per target and stage", 1)[0])


def test_emit_scene_writes_the_report(capsys, tmp_path):
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--scene", SCENES / "beach.toml", "--target", FAST_TARGETS,
                       "--out", tmp_path / "out", "--no-validate", "--no-cache")
    assert code == 0, err
    text = (tmp_path / "out" / "view_dependent_bump.beach.savings.txt").read_text()
    assert text == report_for("beach")
    assert "  fragment uniform threshold_deg: folded, [constants] threshold_deg = 45.0\n" in text
    assert "  front_facing_only = true" in text and "fragment -1 (abs)" in text
    # without --scene: the default scene's settings and no report, as before
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--target", "wgsl", "--out", tmp_path / "plain", "--no-validate",
                       "--no-cache")
    assert code == 0, err
    assert not list((tmp_path / "plain").glob("*.savings.txt"))
