"""Many variants at once: the process pool, the content-hash cache, byte-identical output whatever
the order or the number of workers, one-line failures that name their scene, and every example
scene emitted and validated for every target."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

import backends
from shadeonce import compile as compiler
from shadeonce import variants
from shadeonce.cli import main

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
SCENES = ROOT / "examples" / "scenes"
SOME = [SCENES / f"{name}.toml" for name in ("default", "beach", "flat", "per_vertex")]
SUFFIXES = {"glsl": [".vert", ".frag"], "hlsl": [".hlsl"], "wgsl": [".wgsl"], "arb": [".vp", ".fp"],
            "glsl_es": [".es.vert", ".es.frag"], "glsl_vk": [".vk.vert", ".vk.frag"]}


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def folder_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture
def steady_tree(monkeypatch):
    """Other work may edit the source tree while a test runs, which rightly stops results being
    stored; these tests are about the cache itself, so the tree is held at its import-time hash."""
    monkeypatch.setattr(variants, "source_tree_hash", lambda root=None: variants.TREE_HASH_AT_IMPORT)


def test_output_is_the_same_bytes_for_any_order_and_any_number_of_workers(capsys, tmp_path):
    one = tmp_path / "one"
    code, out, err = cli(capsys, "emit", FLAGSHIP, "--scene", *SOME, "--target", "wgsl,arb", "--no-validate",
                         "--jobs", "1", "--no-cache", "--out", one)
    assert code == 0, err
    two = tmp_path / "two"
    code, out2, err2 = cli(capsys, "emit", FLAGSHIP, "--scene", *reversed(SOME), "--target", "wgsl,arb",
                           "--no-validate", "--jobs", "2", "--no-cache", "--out", two)
    assert code == 0, err2
    first, second = folder_bytes(one), folder_bytes(two)
    assert first == second
    names = {f"view_dependent_bump{'' if s.stem == 'default' else '.' + s.stem}" for s in SOME}
    assert set(first) == {n + suffix for n in names
                          for suffix in (".wgsl", ".vp", ".fp", ".json", ".savings.txt", ".host.py", ".host.js")}
    assert out.replace(str(one), "X") == out2.replace(str(two), "X")  # the written paths, in sorted order
    progress = err2.splitlines()
    assert len(progress) == len(SOME) and all(line.startswith(f"[{i}/{len(SOME)}] ") for i, line in
                                              enumerate(progress, 1))
    assert {line.split()[1] for line in progress} == {s.stem for s in SOME}


def test_an_unchanged_variant_is_not_rebuilt(capsys, tmp_path, steady_tree):
    cache = tmp_path / "cache"
    scenes = SOME[:2]
    args = ["emit", FLAGSHIP, "--target", "wgsl", "--no-validate", "--cache", cache, "--jobs", "1"]
    code, _, err = cli(capsys, *args, "--scene", *scenes, "--out", tmp_path / "cold")
    assert code == 0, err
    assert "cached" not in err
    assert len(list(cache.rglob("*.json"))) == 2
    code, _, err = cli(capsys, *args, "--scene", *scenes, "--out", tmp_path / "warm")
    assert code == 0, err
    assert [line.endswith("done (cached)") for line in err.splitlines()] == [True, True]
    assert folder_bytes(tmp_path / "cold") == folder_bytes(tmp_path / "warm")
    # an edited scene is a new key: only that variant is rebuilt
    edited = tmp_path / "beach.toml"
    edited.write_text((SCENES / "beach.toml").read_text().replace("45.0", "30.0"))
    code, _, err = cli(capsys, *args, "--scene", scenes[0], edited, "--out", tmp_path / "edited")
    assert code == 0, err
    lines = sorted(err.splitlines(), key=lambda line: line.split()[1])
    assert lines[0].split()[1] == "beach" and "cached" not in lines[0]
    assert lines[1].split()[1] == "default" and lines[1].endswith("done (cached)")
    assert "threshold_deg = 30.0" in (tmp_path / "edited" / "view_dependent_bump.beach.savings.txt").read_text()


def test_the_cache_key_covers_the_traced_program_scene_targets_flags_and_code(tmp_path):
    def key(effect=FLAGSHIP, scene=SOME[1], targets=("wgsl", "arb"), validate=True, tree="tree-a"):
        job = variants.Job(str(effect), str(scene), targets, validate, True)
        return job.cache_key(tree, job.trace_digest())

    first = key()
    assert first == key()
    assert first != key(tree="tree-b")  # a change to shadeonce's own source
    assert first != key(targets=("wgsl",))
    assert first != key(validate=False)
    assert first != key(scene=SOME[2])
    copy = tmp_path / FLAGSHIP.name
    job = variants.Job(str(copy), str(SOME[1]), ("wgsl",), True, False)
    copy.write_bytes(FLAGSHIP.read_bytes())
    original = job.trace_digest()
    copy.write_bytes(FLAGSHIP.read_bytes() + b"\n# a comment changes nothing that is traced\n")
    assert job.trace_digest() == original
    edited = FLAGSHIP.read_text().replace('named("scale", ', 'named("scale_factor", ', 1)
    assert edited != FLAGSHIP.read_text()
    copy.write_text(edited)  # a renamed value is a different output
    assert job.trace_digest() != original
    before = variants.source_tree_hash()
    assert before == variants.source_tree_hash() and len(before) == 64
    tree = tmp_path / "tree"
    (tree / "dsl").mkdir(parents=True)
    (tree / "dsl" / "ops.py").write_text("A = 1\n")
    first = variants.source_tree_hash(tree)
    (tree / "dsl" / "ops.py").write_text("A = 2\n")
    assert variants.source_tree_hash(tree) != first


def test_a_changed_source_tree_is_not_stored(capsys, tmp_path, monkeypatch):
    monkeypatch.setattr(variants, "source_tree_hash", lambda root=None: "edited-while-running")
    cache = tmp_path / "cache"
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--scene", SOME[0], "--target", "wgsl", "--no-validate",
                       "--cache", cache, "--out", tmp_path / "out")
    assert code == 0, err
    assert not list(cache.rglob("*.json"))


def test_a_failing_variant_is_one_line_naming_its_scene_and_writes_nothing(capsys, tmp_path):
    bad = tmp_path / "sunset.toml"
    bad.write_text('name = "sunset"\n[constants]\nsun_height = 0.1\n')  # fails only when built
    out = tmp_path / "out"
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--scene", SOME[0], bad, SOME[2], "--target", "wgsl",
                       "--no-validate", "--jobs", "2", "--no-cache", "--out", out)
    assert code == 1
    errors = [line for line in err.splitlines() if not line.startswith("[")]
    assert len(errors) == 1 and "Traceback" not in err
    assert "scene sunset" in errors[0] and "sunset.toml" in errors[0] and "sun_height" in errors[0]
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_two_scenes_with_one_name_are_refused(capsys, tmp_path):
    twin = tmp_path / "other.toml"
    twin.write_text('name = "flat"\n[settings]\nperturb = "off"\n')
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--scene", SCENES / "flat.toml", twin, "--target", "wgsl",
                       "--no-validate", "--no-cache", "--out", tmp_path / "out")
    assert code == 1 and len(err.splitlines()) == 1
    assert "other.toml" in err and "'flat'" in err
    assert not (tmp_path / "out").exists()


def test_jobs_must_be_a_positive_number(capsys):
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--jobs", "0")
    assert code == 2 and len(err.splitlines()) == 1 and "--jobs" in err


def test_every_example_scene_emits_for_every_target_validated(capsys, tmp_path):
    """One pass over examples/scenes with the pool: glslangValidator (GLSL, HLSL), naga (WGSL) and
    Mesa's ARB assembler each accept every variant."""
    present = compiler.available_targets()
    assert present == list(backends.ALL_TARGETS), present
    scenes = sorted(SCENES.glob("*.toml"))
    out = tmp_path / "out"
    code, _, err = cli(capsys, "emit", FLAGSHIP, "--scene", *scenes, "--target", "all", "--jobs", "2",
                       "--no-cache", "--out", out)
    assert code == 0, err
    written = {p.name for p in out.iterdir()}
    for scene in scenes:
        name = compiler.load_scene_arg(str(scene)).name
        base = "view_dependent_bump" + ("" if name == "default" else f".{name}")
        expected = {base + s for t in present for s in SUFFIXES[t]} | {base + ".json", base + ".savings.txt"}
        assert expected <= written, (scene.name, sorted(expected - written))
        reflection = json.loads((out / f"{base}.json").read_text())
        assert list(reflection["targets"]) == present
        report = (out / f"{base}.savings.txt").read_text()
        for target in present:
            assert any(line.split()[:2] == [target, "fragment"] for line in
                       (l.strip() for l in report.splitlines())), (scene.name, target)
    assert os.cpu_count() is not None



SIBLING_EFFECT = """\
import os
from dsl import Effect, vec2, vec4, texture
import shade_helpers

def vertex(v, scene):
    v.position(vec4(v.attribute("position", vec2), 0.0, 1.0))
    v.out("uv", v.attribute("uv", vec2))

def fragment(f, scene):
    gain = float(os.environ.get("SHADEONCE_TEST_GAIN", "1.0"))
    f.out("color", texture(f.texture("albedo_map"), f.varying("uv", vec2)) * (shade_helpers.GAIN * gain))

effect = Effect("sibling", vertex, fragment)
"""


def test_a_changed_imported_module_or_environment_variable_is_not_served_from_the_cache(
        capsys, tmp_path, monkeypatch, steady_tree):
    """The effect imports a module beside it (no PYTHONPATH) and reads an environment variable;
    changing either gives new shaders although the effect file's bytes are the same."""
    folder = tmp_path / "effects"
    folder.mkdir()
    effect = folder / "sibling.py"
    effect.write_text(SIBLING_EFFECT)
    (folder / "shade_helpers.py").write_text("GAIN = 2.0\n")
    cache = tmp_path / "cache"
    scene = folder / "plain.toml"
    scene.write_text('name = "plain"\n')  # the default scene fixes the flagship's threshold_deg (issue 11)
    monkeypatch.delenv("SHADEONCE_TEST_GAIN", raising=False)

    def emitted(name: str) -> tuple[str, str]:
        out = tmp_path / name
        code, _, err = cli(capsys, "emit", effect, "--scene", scene, "--target", "wgsl", "--no-validate",
                           "--cache", cache, "--out", out)
        assert code == 0, err
        return (out / "sibling.plain.wgsl").read_text(), err

    first, _ = emitted("first")
    assert "2.0" in first
    again, _ = emitted("again")
    assert again == first
    (folder / "shade_helpers.py").write_text("GAIN = 3.0\n")
    changed_module, _ = emitted("module")
    assert "3.0" in changed_module and "2.0" not in changed_module
    monkeypatch.setenv("SHADEONCE_TEST_GAIN", "0.5")
    changed_env, _ = emitted("env")
    assert "1.5" in changed_env
    assert not any(name.startswith("shade_helpers") for name in __import__("sys").modules)
