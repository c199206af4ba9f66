"""`shadeonce bench` (shadeonce/bench.py): its JSON on the real drivers for a tiny effect and a small
target, and the pure parts it rests on: the baseline subtraction and ratios, the device
choice, the correlation of counts with time. Nothing here asserts on a time."""
from __future__ import annotations

import json
import math
import types

import numpy as np
import pytest

from backends.common import choose_device
from backends.run_wgpu import adapter_devices
from shadeonce import bench, cli

# tests/small_effects.py's TEXTURED (a texture times a uniform tint), as an effect file
TINY = "from small_effects import TEXTURED as effect\n"


def _tiny(tmp_path):
    path = tmp_path / "tinted.py"
    path.write_text(TINY)
    scene = tmp_path / "plain.toml"
    scene.write_text('name = "plain"\n')
    return path, scene


def test_bench_json_gives_every_target_its_figures(tmp_path, capsys):
    path, scene = _tiny(tmp_path)
    status = cli.main(["bench", str(path), "--scene", str(scene), "--json", "--size", "32", "--repeats", "2", "--queries", "1",
                       "--min-query-ms", "1", "--target", "glsl,hlsl,wgsl,arb"])
    out, err = capsys.readouterr()
    assert status == 0, err
    report = json.loads(out)
    assert report["effect"] == "textured" and report["scene"] == "plain" and report["reference"] is None
    assert report["settings"]["width"] == report["settings"]["height"] == 32
    assert report["settings"]["LP_NUM_THREADS"].isdigit()
    assert list(report["targets"]) == ["glsl", "hlsl", "wgsl", "arb"]
    for target, row in report["targets"].items():
        assert "error" not in row, (target, row.get("error"))
        for key in ("driver", "timer", "ns_per_fragment", "spread", "repeats", "draws_per_query", "fragments",
                    "baseline_ns_per_fragment", "counts"):
            assert key in row, (target, key)
        assert row["driver"] and row["timer"]
        assert row["fragments"] == 32 * 32 and row["repeats"] == 2 and row["draws_per_query"] >= 1
        assert math.isfinite(row["ns_per_fragment"]) and row["spread"] >= 0
        assert row["baseline_ns_per_fragment"] > 0
        assert row["counts"]["tex"] == 1 and row["counts"]["arb"] >= 2


def test_an_egl_device_runs_the_same_timing_and_arb_refuses_it_in_one_line(tmp_path, capsys):
    """Mesa's EGL software device stands in for a GPU's: only the context differs from OSMesa's."""
    path, scene = _tiny(tmp_path)
    status = cli.main(["bench", str(path), "--scene", str(scene), "--json", "--size", "16", "--repeats", "1",
                       "--queries", "1", "--min-query-ms", "1", "--target", "glsl,arb", "--device", "EGL software"])
    out, err = capsys.readouterr()
    assert status == 0, err
    targets = json.loads(out)["targets"]
    assert "EGL software device" in targets["glsl"]["driver"] and math.isfinite(targets["glsl"]["ns_per_fragment"])
    assert "OSMesa only" in targets["arb"]["error"] and "\n" not in targets["arb"]["error"]


def test_bench_refuses_bad_numbers_in_one_line(tmp_path, capsys):
    path, scene = _tiny(tmp_path)
    assert cli.main(["bench", str(path), "--repeats", "0"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--repeats 0" in err
    assert cli.main(["bench", str(path), "--scene", str(scene), "--reference", "no_such_variant"]) == 1
    assert "no_such_variant" in capsys.readouterr().err


def test_the_baseline_is_subtracted_per_repeat_and_ratios_are_taken_per_repeat():
    timed = {"fragments": 100, "programs": {
        "plain": {"per_repeat": bench.own_work([12.0, 14.0, 13.0], [2.0, 4.0, 3.0]), "total_per_repeat": [12.0, 14.0, 13.0],
                  "draws_per_query": 5},
        "note": {"per_repeat": bench.own_work([22.0, 26.0, 23.0], [2.0, 4.0, 3.0]), "total_per_repeat": [22.0, 26.0, 23.0],
                 "draws_per_query": 3},
        "same": {"per_repeat": bench.own_work([12.5, 13.5, 13.0], [2.0, 4.0, 3.0]), "total_per_repeat": [12.5, 13.5, 13.0],
                 "draws_per_query": 5}}}
    assert timed["programs"]["plain"]["per_repeat"] == [10.0, 10.0, 10.0]
    rows = bench.figures(timed, "plain")
    assert rows["plain"]["ns_per_fragment"] == 10.0 and rows["plain"]["spread"] == 0.0
    assert rows["note"]["ns_per_fragment"] == 20.0
    assert rows["note"]["spread"] == pytest.approx((22 - 20) / 20)
    assert rows["note"]["ratio_to_reference"] == 2.0 and rows["note"]["ratio_range"] == [2.0, 2.2]
    # 10.5, 9.5, 10 over plain's 10: a range that holds 1, so it cannot be ranked against plain
    assert rows["same"]["ratio_range"] == [0.95, 1.05]
    assert rows["same"]["indistinguishable_from"] == ["plain"]
    assert rows["note"]["indistinguishable_from"] == []
    with pytest.raises(ValueError):
        bench.own_work([1.0, 2.0], [1.0])


def test_summary_is_median_and_relative_range():
    assert bench.summary([3.0, 1.0, 2.0]) == (2.0, 1.0)
    assert bench.summary([-1.0, 1.0, 0.0])[1] == math.inf
    assert bench.draws_for(10e6, 50e6) == 5 and bench.draws_for(60e6, 50e6) == 1


def test_a_gpu_is_chosen_before_the_cpu_and_an_override_wins():
    devices = [{"name": "llvmpipe (LLVM 15)", "kind": "cpu", "api": "Vulkan"},
               {"name": "Intel UHD 630", "kind": "integrated-gpu", "api": "OpenGL"},
               {"name": "Intel UHD 630", "kind": "integrated-gpu", "api": "Vulkan"},
               {"name": "NVIDIA RTX 4070", "kind": "discrete-gpu", "api": "Vulkan"}]
    assert choose_device(devices) == 3
    assert choose_device(devices[:3]) == 2  # Vulkan before OpenGL on the same GPU
    assert choose_device(devices[:1]) == 0
    assert choose_device(devices, "cpu") == 0
    assert choose_device(devices, "gpu") == 3
    assert choose_device(devices, "intel") == 2
    assert choose_device(devices, "LLVMPIPE") == 0
    with pytest.raises(ValueError, match="matches none of"):
        choose_device(devices, "radeon")
    with pytest.raises(ValueError):
        choose_device([])


def test_wgpu_adapters_are_described_by_their_kind_and_api():
    adapters = [types.SimpleNamespace(info={"device": "llvmpipe", "adapter_type": "CPU", "backend_type": "Vulkan"}),
                types.SimpleNamespace(info={"device": "Radeon 780M", "adapter_type": "IntegratedGPU",
                                            "backend_type": "Vulkan"})]
    described = adapter_devices(adapters)
    assert [d["kind"] for d in described] == ["cpu", "integrated-gpu"]
    assert choose_device(described) == 1


def test_pearson_matches_numpy_and_the_report_names_the_best_count():
    rng = np.random.default_rng(1)
    x = rng.uniform(10, 30, 12)
    y = 0.5 * x + rng.normal(0, 1, 12)
    assert bench.pearson(x, y) == pytest.approx(float(np.corrcoef(x, y)[0, 1]), abs=1e-12)
    assert bench.pearson(x, -y) == pytest.approx(-bench.pearson(x, y))
    assert bench.pearson([1, 2], [3, 4]) is None and bench.pearson([1, 1, 1], [1, 2, 3]) is None
    names = [f"v{i}" for i in range(12)]
    counts = {n: {"arb": float(x[i]), "tex": float(i % 2)} for i, n in enumerate(names)}
    report = bench.correlation(counts, {n: float(y[i]) for i, n in enumerate(names)})
    assert report["best"] == "arb" and not report["weak"] and report["variants"] == 12
    noise = bench.correlation(counts, {n: float(rng.normal()) for n in names})
    assert noise["weak"]


def test_the_alu_tex_fit_recovers_known_costs():
    alu = [10, 14, 20, 25, 12, 30]
    tex = [2, 2, 3, 2, 4, 3]
    times = [1.0 + 0.2 * a + 1.5 * t for a, t in zip(alu, tex)]
    fit = bench.alu_tex_fit(alu, tex, times)
    assert fit["ns_per_alu"] == pytest.approx(0.2) and fit["ns_per_tex"] == pytest.approx(1.5)
    assert fit["tex_in_alu"] == pytest.approx(7.5) and fit["r"] == pytest.approx(1.0)
    assert bench.alu_tex_fit([1, 2, 3, 4], [1, 1, 1, 1], [1, 2, 3, 4]) is None  # tex never varies


def test_variants_whose_ranges_overlap_are_grouped_not_ranked():
    ranges = {"plain": (1.0, 1.0, 1.0), "masking": (1.02, 0.99, 1.05), "note": (1.2, 1.18, 1.22),
              "tangential": (1.21, 1.19, 1.24), "highpass": (2.1, 2.05, 2.15)}
    assert bench.ranked_groups(ranges) == [["plain", "masking"], ["note", "tangential"], ["highpass"]]
