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


def test_the_cache_key_covers_effect_scene_targets_flags_and_code(tmp_path):
    job = variants.Job(str(FLAGSHIP), str(SOME[1]), ("wgsl", "arb"), True, True)
    key = job.cache_key("tree-a")
    assert key == variants.Job(str(FLAGSHIP), str(SOME[1]), ("wgsl", "arb"), True, True).cache_key("tree-a")
    assert key != job.cache_key("tree-b")  # a change to shadeonce's own source
    assert key != variants.Job(str(FLAGSHIP), str(SOME[1]), ("wgsl",), True, True).cache_key("tree-a")
    assert key != variants.Job(str(FLAGSHIP), str(SOME[1]), ("wgsl", "arb"), False, True).cache_key("tree-a")
    assert key != variants.Job(str(FLAGSHIP), str(SOME[2]), ("wgsl", "arb"), True, True).cache_key("tree-a")
    copy = tmp_path / "effect.py"
    copy.write_bytes(FLAGSHIP.read_bytes() + b"\n# edited\n")
    assert key != variants.Job(str(copy), str(SOME[1]), ("wgsl", "arb"), True, True).cache_key("tree-a")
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
    twin.write_text('name = "flat"\nperturb = "off"\n')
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

