"""The trade-off report (shadeonce/tradeoff.py) and the render command, on small sizes."""
from __future__ import annotations

import json
import math

import matplotlib.image
import numpy as np
import pytest

import backends
from shadeonce import cli, tradeoff
from shadeonce import tradeoff_timing as timing
from shadeonce.compile import FLAGSHIP, load_effect
from shadeonce.groundtruth import Surface
from shadeonce.variants_catalog import BY_NAME, MASKING_DEFAULTS, PLAIN, REFERENCE, VARIANTS


@pytest.fixture(scope="module")
def effect():
    return load_effect(str(FLAGSHIP))


@pytest.fixture(scope="module")
def small_beach():
    return tradeoff.beach(16, 10)


def test_every_variant_builds_and_emits_for_every_target(effect):
    names = {v.name for v in VARIANTS}
    assert {"plain_normal_map", "note_per_pixel", "note_per_vertex", "tangential"} <= names
    for variant in VARIANTS:
        counts = tradeoff.counts_of(tradeoff.build_variant(effect, variant))
        assert set(counts) == set(backends.TARGETS)
        for target, stages in counts.items():
            assert stages["fragment"]["total"] > 0, (variant.name, target)


def test_a_perturbing_variant_costs_more_fragment_instructions_than_plain(effect):
    plain = tradeoff.counts_of(tradeoff.build_variant(effect, BY_NAME[PLAIN]))
    note = tradeoff.counts_of(tradeoff.build_variant(effect, BY_NAME[REFERENCE]))
    for target in backends.TARGETS:
        assert note[target]["fragment"]["total"] > plain[target]["fragment"]["total"]


def test_the_exact_error_is_zero_for_the_reference_and_positive_for_plain(effect, small_beach):
    reference = BY_NAME[REFERENCE]
    ref_colours = tradeoff.beach_colours(tradeoff.build_variant(effect, reference), reference, small_beach, "fp64")
    again = tradeoff.beach_colours(tradeoff.build_variant(effect, reference), reference, small_beach, "fp64")
    assert tradeoff.colour_error(again, ref_colours) == (0.0, 0.0)
    plain = BY_NAME[PLAIN]
    rms, worst = tradeoff.colour_error(tradeoff.beach_colours(tradeoff.build_variant(effect, plain), plain,
                                                              small_beach), ref_colours)
    assert 0.0 < rms <= worst


def test_per_vertex_varyings_interpolate_the_vertex_stage_exactly_where_it_is_linear(effect, small_beach):
    # view_ts = eye - P is linear in P, so the interpolated value is the analytic one
    variant = BY_NAME[REFERENCE]
    program = tradeoff.build_variant(effect, variant)
    hits = small_beach.hits[0]
    varyings = tradeoff.interpolated_varyings(program, variant, hits, small_beach.eye, small_beach.sun,
                                              small_beach.forwards[0])
    np.testing.assert_allclose(varyings["view_ts"], small_beach.eye[None, :] - hits, rtol=1e-5, atol=1e-5)


def test_the_gain_fit_recovers_a_known_gain():
    rng = np.random.default_rng(3)
    variant = rng.uniform(0.05, 1.0, 243)
    noise = rng.normal(0.0, 0.05, 243)
    noise -= noise.mean()
    truth = 1.7 * variant * np.exp(noise)
    gain, before, after = tradeoff.fit_gain(variant, truth)
    assert gain == pytest.approx(1.7, rel=1e-9)
    assert after == pytest.approx(float(np.sqrt(np.mean(noise ** 2))), rel=1e-9)
    assert before > after


def test_the_masking_fit_recovers_known_uniforms():
    views, lights = tradeoff.sweep_directions()
    plain = np.random.default_rng(4).uniform(0.05, 1.0, len(views))
    known = np.array([0.05, 0.6, 0.1])
    truth = plain * np.exp2(tradeoff.masking_features(views, lights) @ known)
    fitted = tradeoff.fit_masking(plain, truth)
    np.testing.assert_allclose(list(fitted.values()), known, atol=1e-4)


def test_the_masking_fit_over_patches_keeps_the_albedo_margin_their_spread_asks_for():
    """Two patches whose truth albedos differ by 1% leave 2% - 1% for the fit's albedo excess."""
    views, lights = tradeoff.sweep_directions()
    a_views, a_lights, a_weights = tradeoff.albedo_cases()
    rng = np.random.default_rng(5)
    known = np.array([0.3, 0.6, 0.1])
    plain_albedo = rng.uniform(0.05, 1.0, len(a_views))
    sweeps, albedo = [], []
    for scale in (1.0, 1.01):  # the two patches' truths differ by 1% in every view
        plain = rng.uniform(0.05, 1.0, len(views))
        sweeps.append((plain, plain * np.exp2(tradeoff.masking_features(views, lights) @ known)))
        albedo.append((plain_albedo, tradeoff.albedos(plain_albedo, a_weights) * scale))
    fitted = tradeoff.fit_masking_patches(sweeps, albedo)
    np.testing.assert_allclose(list(fitted.values())[1:], known[1:], atol=1e-4)
    assert fitted["masking_bias"] < known[0]
    factor = np.exp2(tradeoff.masking_features(a_views, a_lights) @ np.array(list(fitted.values())))
    excess = max(float(np.max(tradeoff.albedos(p * factor, a_weights) / t)) for p, t in albedo) - 1
    assert excess == pytest.approx(0.02 - 0.01, abs=2e-3)
    one = tradeoff.fit_masking_patches(sweeps[:1], albedo[:1])  # one patch: no spread, the whole 2%
    assert one["masking_bias"] > fitted["masking_bias"]


def test_the_masking_shader_is_the_model_the_fit_assumes(effect):
    # masking_per_vertex's R over cases must be plain's R times 2^(features . uniforms)
    surface = Surface.random(32, 0.5, seed=2)
    normal_map = surface.normal_map_texture()
    views, lights = tradeoff.sweep_directions()
    pick = slice(0, len(views), 7)
    views, lights = views[pick], lights[pick]
    r = {}
    for name in (PLAIN, "masking_per_vertex"):
        variant = BY_NAME[name]
        program = tradeoff.build_variant(effect, variant)
        r[name] = tradeoff.patch_reflectance(program, variant, normal_map,
                                             tradeoff.case_varyings(program, variant, views, lights))
    factor = np.exp2(tradeoff.masking_features(views, lights) @ np.array(list(MASKING_DEFAULTS.values())))
    np.testing.assert_allclose(r["masking_per_vertex"], r[PLAIN] * factor, rtol=2e-5, atol=1e-6)


def test_a_flat_patch_has_lambert_albedo_and_no_reciprocity_error(effect):
    flat = np.full((16, 16, 4), 0.5)
    flat[..., 2] = 1.0
    flat[..., 3] = 1.0
    variant = BY_NAME[PLAIN]
    program = tradeoff.build_variant(effect, variant)
    views, lights, weights = tradeoff.albedo_cases()
    r = tradeoff.patch_reflectance(program, variant, flat, tradeoff.case_varyings(program, variant, views, lights))
    np.testing.assert_allclose(tradeoff.albedos(r, weights), 1.0, rtol=1e-4)
    sv, sl = tradeoff.sweep_directions()
    sweep = tradeoff.patch_reflectance(program, variant, flat, tradeoff.case_varyings(program, variant, sv, sl))
    assert tradeoff.reciprocity_error(sweep.reshape(9, 9, 3)) < 1e-4


def test_the_report_has_the_promised_shape(effect, tmp_path):
    variants = [BY_NAME[PLAIN], BY_NAME[REFERENCE], BY_NAME["masking_per_vertex"]]
    report = tradeoff.measure(effect, variants, roughness=(0.5,), timing=False, progress=False, patch_size=32,
                              exact_size=(16, 10))
    json.loads(json.dumps(report))  # JSON-ready
    rows = {r["name"]: r for r in report["variants"]}
    assert list(rows) == [v.name for v in variants]
    for row in rows.values():
        for key in ("rms_err_exact", "rms_log_err_truth", "rms_log_err_truth_fitted", "gain", "albedo_max"):
            assert math.isfinite(row[key]), key
        for target in backends.TARGETS:
            assert row["counts"][target]["fragment"]["total"] > 0
            assert row["time"][target] is None and row["time_reason"][target]
    assert rows[REFERENCE]["rms_err_exact"] == 0.0
    assert rows[PLAIN]["rms_err_exact"] > 0.0
    references = {r["name"]: r for r in report["references"]}
    assert set(references) == {"oren_nayar", "smith_microfacet"}
    for ref in references.values():
        assert all(math.isfinite(ref[k]) for k in ("rms_log_err_truth", "albedo_excess", "reciprocity_err"))
        assert ref["reciprocity_err"] < 1e-6  # both models are reciprocal by construction
    # Smith's model describes the very statistics the random patch is drawn from
    assert references["smith_microfacet"]["rms_log_err_truth"] < rows[PLAIN]["rms_log_err_truth"]
    assert rows[PLAIN]["rms_log_err_truth"] > 0.0
    assert report["target"]["met"] in (True, False)
    assert "0.5" in report["masking_fit"]
    assert tradeoff.table_text(report).count("\n") >= len(variants) + 2
    tradeoff.write_plot(report, str(tmp_path / "plot.png"))  # without times: the measured panel says so
    assert matplotlib.image.imread(tmp_path / "plot.png").shape[2] in (3, 4)


def test_the_pareto_front_keeps_only_undominated_points():
    points = [(13, 0.3, "a"), (14, 0.09, "b"), (23, 0.29, "c"), (29, 0.08, "d")]
    assert [p[2] for p in tradeoff.pareto(points)] == ["a", "b", "d"]


def test_a_frame_renders_on_every_frame_driver(effect):
    variant = BY_NAME[PLAIN]
    program = tradeoff.build_variant(effect, variant)
    textures = tradeoff.beach(16, 10).textures
    inputs = timing.frame_inputs(program, textures, tradeoff.effect_uniforms(), False, False)
    for target in timing.FRAME_TARGETS:  # frame_renderer checks the frame is finite and lit
        once = timing.frame_renderer(target, backends.get_backend(target).emit(program), program, inputs)
        assert once().shape == (timing.FRAME, timing.FRAME, 4)


def test_shading_times_fill_every_row_and_correlate_the_counts(effect):
    """A small run of the harness over three variants: every target times every variant,
    plain's ratio to itself is 1 in every repeat, and each target gets its correlation."""
    names = [PLAIN, REFERENCE, "masking_per_vertex"]
    programs = {n: tradeoff.build_variant(effect, BY_NAME[n]) for n in names}
    rows = [{"name": n, "counts": tradeoff.counts_of(p)} for n, p in programs.items()]
    given = dict(tradeoff.beach(16, 10).textures)
    given.update(tradeoff.effect_uniforms())
    report = timing.shading_times(rows, programs, given, PLAIN, repeats=2, size=32, queries=1, min_query_ms=1.0)
    for target in timing.TIMED_TARGETS:
        t = report["targets"][target]
        assert "error" not in t, t.get("error")
        assert t["driver"] and t["timer"] and t["correlation"]["variants"] == 3
        assert set(t["correlation"]["r"]) >= {"arb", "total", "alu", "tex"}
        for row in rows:
            assert math.isfinite(row["time"][target]["ns_per_fragment"]), (row["name"], target)
        plain = rows[0]["time"][target]
        assert plain["ratio_to_reference"] == 1.0 and plain["ratio_range"] == [1.0, 1.0]
    text = tradeoff.table_text({"effect": "e", "headline_roughness": 0.5, "variants": [], "target": {"met": None, "reason": "x"},
                                "timing": report})
    assert "Pearson r" in text and "LP_NUM_THREADS" in text


def test_the_label_placer_never_overlaps_two_labels_or_a_label_and_a_point():
    rng = np.random.default_rng(2)
    # a tight cluster (what equal-cost variants make) plus scattered points
    anchors = [tuple(p) for p in np.concatenate([rng.normal(100, 4, (12, 2)), rng.uniform(0, 400, (10, 2))])]
    sizes = [(10.0 + 5 * (i % 3), 12.0) for i in range(len(anchors))]
    corners = tradeoff.place_labels(anchors, sizes, marker=5.0)
    boxes = [(x, y, w, h) for (x, y), (w, h) in zip(corners, sizes)]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not tradeoff._overlap(a, b), (a, b)
        for x, y in anchors:
            assert not tradeoff._overlap(a, (x - 5, y - 5, 10, 10)), (a, (x, y))
    assert tradeoff._overlap((0, 0, 2, 2), (1, 1, 2, 2)) and not tradeoff._overlap((0, 0, 1, 1), (1, 0, 1, 1))


def test_the_arb_frame_shows_what_the_glsl_frame_shows(effect):
    """The timed ARB frame is the same picture: both programs on llvmpipe, compared pixel by pixel."""
    variant = BY_NAME["masking_per_vertex"]
    program = tradeoff.build_variant(effect, variant)
    inputs = timing.frame_inputs(program, tradeoff.beach(16, 10).textures, tradeoff.effect_uniforms(), False, False)
    frames = {t: timing.frame_renderer(t, backends.get_backend(t).emit(program), program, inputs)()
              for t in ("glsl", "arb")}
    assert float(np.abs(frames["glsl"] - frames["arb"]).max()) < 1e-3


def test_fit_command_needs_one_material(capsys):
    assert cli.main(["tradeoff", str(FLAGSHIP), "--fit"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--roughness" in err and "--height-map" in err


def test_fit_command_reads_a_height_map(tmp_path, capsys):
    path = tmp_path / "sand.npz"
    np.savez(path, height=Surface.random(32, 0.4, seed=5).height)
    assert cli.main(["tradeoff", str(FLAGSHIP), "--fit", "--height-map", str(path), "--json",
                     "--variants", "plain_normal_map,masking_per_vertex"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert [v["name"] for v in result["variants"]] == ["plain_normal_map", "masking_per_vertex"]
    assert set(result["masking"]) == set(MASKING_DEFAULTS)
    bad = tmp_path / "bad.npz"
    np.savez(bad, heights=np.zeros((8, 8)))
    assert cli.main(["tradeoff", str(FLAGSHIP), "--fit", "--height-map", str(bad)]) == 1
    assert "no array `height`" in capsys.readouterr().err


def test_render_writes_the_grid_and_both_views(tmp_path, capsys):
    out = tmp_path / "beach.png"
    assert cli.main(["render", str(FLAGSHIP), "--out", str(out), "--width", "32", "--height", "20",
                     "--sun-elevation", "15"]) == 0
    grid = matplotlib.image.imread(out)
    assert grid.shape[0] == 4 * 20 + 3 * 4 and grid.shape[1] == 2 * 32 + 4
    for name in ("beach_toward_light.png", "beach_away_from_light.png"):
        assert matplotlib.image.imread(tmp_path / name).shape[:2] == (20, 32)
    printed = capsys.readouterr().out
    toward, away = (float(x.split()[-1].rstrip(",")) for x in
                    [printed.split("ground truth")[1].split("toward")[1].split(",")[0],
                     printed.split("ground truth")[1].split("away")[1].splitlines()[0]])
    assert away > toward  # the note's observation, made by the ground truth
    assert cli.main(["render", str(FLAGSHIP), "--out", str(tmp_path / "x.png"), "--sun-elevation", "95"]) == 1
