"""Textures of every kind and sampler state: the interpreter against NumPy formulas written here,
every target's driver against the interpreter (textures whose filtering and wrapping show), the
planted bugs the comparison must catch, the reflection's sampler state, refusals, and goldens."""
from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import backends
from backends import run_gl
from backends.common import BackendError
from dsl import DSLError, Effect, select, texel_fetch, texture, texture_size, to_float, to_int, vec2, vec4
from dsl import sampling
from dsl.interp import InterpError, evaluate
from dsl.pipeline import build
from shadeonce import compile as compiler
from shadeonce.check import compare
from texture_effects import EVERY_KIND, checker, quad_vertex, sampling as probe

ROOT = Path(__file__).resolve().parent.parent
SCHEMA = json.loads((ROOT / "docs" / "reflection.schema.json").read_text())
BORDER = (1.0, 0.5, 0.25, 1.0)


def _emit(program, target):
    backend = backends.get_backend(target)
    return backend.emit(program) if target == "arb" else backend.emit(program, spirv_counts=False)


def _driver_column(program, target, samples=256):
    report = compare(program, {target: _emit(program, target)}, samples=samples, columns=("driver",))
    return report.targets[target]["driver"]


# ----- the interpreter against formulas written here -----------------------------------------------

def _one(kind, filter, wrap, coords, texels, how="plain", border=BORDER, offset=None):
    effect = probe(kind, filter, wrap, border, how=how, offset=offset)
    program = build(effect)
    coords = np.asarray(coords, dtype=np.float64)
    coords = np.concatenate([coords, np.zeros((len(coords), 4 - coords.shape[1]))], axis=1)
    return evaluate(program.fragment, {"coord": coords, "probe": texels}, "fp64")["color"]


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "mirror", "border"])
def test_nearest_reads_the_texel_each_wrap_mode_names(wrap):
    texels = checker((4, 4, 4), np.random.default_rng(1))
    u = np.array([-1.3, -0.2, 0.1, 0.6, 0.99, 1.1, 1.7, 2.6])
    v = np.full_like(u, 0.4)
    got = _one("2d", "nearest", wrap, np.stack([u, v], axis=1), texels)
    i = np.floor(u * 4).astype(int)
    column = {"repeat": i % 4, "clamp": np.clip(i, 0, 3),
              "mirror": np.where((i // 4) % 2 == 0, i % 4, 3 - i % 4), "border": np.clip(i, 0, 3)}[wrap]
    want = texels[1, column]  # v = 0.4: row 1 of 4
    if wrap == "border":
        want = np.where(((i < 0) | (i > 3))[:, None], BORDER, want)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_bilinear_blends_the_border_into_the_edge_texels():
    texels = np.zeros((2, 2, 4))
    got = _one("2d", "linear", "border", [[0.0, 0.5], [-0.25, 0.5]], texels)
    # u = 0: halfway between the border (texel -1) and texel 0; u = -0.25: a quarter into the border
    np.testing.assert_allclose(got, [np.multiply(BORDER, 0.5), np.multiply(BORDER, 1.0)], atol=1e-12)


def test_cube_directions_pick_the_faces_of_gls_table():
    texels = np.zeros((6, 2, 2, 4))
    texels[:, :, :, 0] = np.arange(6)[:, None, None]  # red = face index
    axes = np.array([[1, 0.1, 0.2], [-1, 0.2, 0.1], [0.1, 1, 0.3], [0.2, -1, 0.1], [0.3, 0.1, 1], [0.1, 0.2, -1]])
    got = _one("cube", "nearest", "clamp", axes, texels)
    assert got[:, 0].tolist() == [0, 1, 2, 3, 4, 5]
    # +X: sc = -z, tc = -y; a direction toward -z, -y lands on the face's last column and last row
    texels[0] = 0.0
    texels[0, 1, 1, 1] = 1.0
    assert _one("cube", "nearest", "clamp", [[1.0, -0.5, -0.5]], texels)[0, 1] == 1.0


def test_shadow_compares_each_texel_before_filtering():
    depth = np.zeros((2, 2, 4))
    depth[:, :, 0] = [[0.2, 0.8], [0.2, 0.8]]
    # nearest: one texel; linear at the centre: two of the four texels pass (ref 0.5 <= 0.8)
    near = _one("2d_shadow", "nearest", "clamp", [[0.25, 0.5, 0.5], [0.75, 0.5, 0.5]], depth)
    mid = _one("2d_shadow", "linear", "clamp", [[0.5, 0.5, 0.5]], depth)
    assert near[:, 0].tolist() == [0.0, 1.0] and mid[0, 0] == pytest.approx(0.5)


def test_an_array_layer_rounds_as_gl_rounds_it():
    texels = np.zeros((3, 2, 2, 4))
    texels[:, :, :, 0] = np.arange(3)[:, None, None]
    got = _one("2d_array", "nearest", "repeat", [[0.5, 0.5, z] for z in (-4.0, 0.49, 0.5, 1.5, 9.0)], texels)
    assert got[:, 0].tolist() == [0, 0, 1, 2, 2]  # floor(z + 0.5), clamped to the layers


def test_mip_levels_are_chosen_by_gls_rules():
    texels = np.zeros((4, 4, 4))
    texels[:, :, 0] = np.arange(16).reshape(4, 4)  # at (0.3, 0.3): 5 at level 0, 2.5 at level 1, 7.5 at level 2
    lods = np.array([-1.0, 0.5, 0.51, 1.49, 1.5, 1.51, 7.0])
    coords = np.stack([np.full_like(lods, 0.3), np.full_like(lods, 0.3), np.zeros_like(lods), lods], axis=1)
    nearest = _one("2d", "nearest_mipmap_nearest", "repeat", coords, texels, how="lod")[:, 0]
    assert nearest.tolist() == [5, 5, 2.5, 2.5, 2.5, 7.5, 7.5]  # level 0 up to 0.5, then ceil(lambda + 0.5) - 1
    linear = _one("2d", "nearest_mipmap_linear", "repeat", coords[3:4], texels, how="lod")[0, 0]
    assert linear == pytest.approx(2.5 + 0.49 * (7.5 - 2.5))  # lambda 1.49: levels 1 and 2, 49% of the way


def test_texel_size_and_fetch_follow_the_level():
    def fragment(f, scene):
        coord = f.varying("coord", vec4)
        tex = f.texture("probe", kind="3d")
        size = texture_size(tex, 1)
        f.out("color", texel_fetch(tex, to_int(coord.xyz * 4.0), 0) + vec4(to_float(size), 0.0))

    program = build(Effect("fetch", quad_vertex, fragment))
    texels = checker((4, 8, 8, 4), np.random.default_rng(3))
    coords = np.array([[0.1, 0.3, 0.6, 0.0], [0.9, 0.0, 0.2, 0.0], [1.6, 0.0, 0.0, 0.0]])
    got = evaluate(program.fragment, {"coord": coords, "probe": texels}, "fp64")["color"]
    ix = (coords[:, :3] * 4).astype(int)
    want = np.array([texels[z, y, x] if x < 8 else np.zeros(4) for x, y, z in ix])
    want[:, :3] += [4, 4, 2]  # level 1 of 8 x 8 x 4: 4 x 4 x 2
    np.testing.assert_allclose(got, want, atol=1e-12)


# ----- every target's driver against the interpreter ---------------------------------------------------

CASES = [
    ("2d", None, "repeat", "plain", None), ("2d", "nearest", "border", "plain", None),
    ("2d", "linear", "mirror", "plain", None), ("2d", "nearest", "clamp", "plain", None),
    ("2d", "linear_mipmap_linear", "clamp", "lod", None), ("2d", "nearest_mipmap_nearest", "repeat", "lod", None),
    ("2d", "linear_mipmap_nearest", "mirror", "grad", None), ("2d", "linear", "clamp", "plain", (1, -2)),
    ("cube", "linear", "repeat", "plain", None), ("cube", "linear_mipmap_linear", "clamp", "lod", None),
    ("cube", "linear_mipmap_nearest", "repeat", "grad", None),
    ("3d", "linear", "mirror", "plain", None), ("3d", "nearest", "border", "plain", None),
    ("3d", "linear_mipmap_linear", "repeat", "lod", None), ("3d", "nearest", "repeat", "plain", (1, 0, -1)),
    ("2d_array", "linear", "repeat", "plain", None), ("2d_array", "nearest", "border", "plain", None),
    ("2d_array", "nearest_mipmap_nearest", "clamp", "lod", None), ("2d_array", "linear", "mirror", "plain", (2, 1)),
    ("2d_shadow", "linear", "clamp", "plain", None), ("2d_shadow", "nearest", "border", "plain", None),
    ("2d_shadow", "linear", "mirror", "plain", (1, 1)),
]
TARGETS = ["glsl", "glsl_es", "hlsl", "wgsl", "arb", "glsl_vk"]


def _case_id(case):
    kind, filter, wrap, how, offset = case
    return f"{kind}-{filter or 'default'}-{wrap}-{how}" + ("-offset" if offset else "")


def _expected_refusal(case, target) -> str | None:
    """What a target cannot express, in the words of its refusal."""
    kind, filter, wrap, how, offset = case
    if target == "arb":
        if how == "lod":
            return "no explicit level of detail"
        if how == "grad":
            return "no explicit gradients"
        if offset:
            return "texel offset"
        if kind == "2d_array":
            return "2D array"
    if target in ("wgsl", "glsl_es") and wrap == "border" and kind != "cube" and (filter or "linear").startswith("linear"):
        return "has no border colour"  # WebGPU's and WebGL2's samplers have none
    return None


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("case", CASES, ids=_case_id)
def test_driver_samples_as_the_interpreter_does(case, target):
    kind, filter, wrap, how, offset = case
    program = build(probe(kind, filter, wrap, BORDER, how=how, offset=offset))
    refusal = _expected_refusal(case, target)
    if refusal is not None:
        with pytest.raises(BackendError, match=refusal) as err:
            _emit(program, target)
        assert "\n" not in str(err.value) and "texture_effects.py:" in str(err.value)
        return
    column = _driver_column(program, target)
    if target in ("glsl_vk", "hlsl") and wrap == "border" and kind != "cube":
        # WebGPU has no border colour, so their SPIR-V runs on llvmpipe through GL_ARB_gl_spirv instead
        assert "GL_ARB_gl_spirv" in column.name and "no border colour" in column.note, (column.name, column.note)
    assert not column.unavailable, column.unavailable
    assert column.failed == 0, column.failures[:2]


# ----- the comparison catches what is planted ------------------------------------------------------

def test_an_interpreter_that_repeats_where_the_state_clamps_is_caught(monkeypatch):
    program = build(probe("2d", "linear", "clamp"))
    assert _driver_column(program, "glsl").failed == 0
    honest = sampling.wrap
    monkeypatch.setattr(sampling, "wrap", lambda i, size, mode: honest(i, size, "repeat" if mode == "clamp" else mode))
    column = _driver_column(program, "glsl")
    assert column.failed > 0 and "expected (" in column.failures[0]


def test_a_harness_that_ignores_the_state_is_caught(monkeypatch):
    program = build(probe("2d", "nearest", "border"))
    monkeypatch.setattr(run_gl, "_GL_WRAP", dict.fromkeys(run_gl._GL_WRAP, "GL_REPEAT"))
    assert _driver_column(program, "glsl").failed > 0


def test_a_comparison_turned_round_is_caught(monkeypatch):
    program = build(probe("2d_shadow", "nearest", "clamp"))
    honest = sampling.Sampler.level_sample

    def greater(self, level, coords, filter, offset, layer, ref):  # passes where ref > depth: GL_GREATER
        return 1.0 - honest(self, level, coords, filter, offset, layer, ref)

    monkeypatch.setattr(sampling.Sampler, "level_sample", greater)
    assert _driver_column(program, "glsl").failed > 0


# ----- issue 11's shadow map: sampled nearest, clamped to a white border -----------------------------

def _shadow_lookup(filter, wrap, border):
    def fragment(f, scene):
        coord = f.varying("coord", vec4, range=(-0.5, 1.5))  # past the map's edge, as a light frustum reaches
        depth_map = f.texture("shadowMap", filter=filter, wrap=wrap, border=border)
        closest = texture(depth_map, coord.xy).x
        lit = select(coord.z - 0.005 > closest, 0.0, 1.0)  # the tutorial's currentDepth - bias > closestDepth
        f.out("color", vec4(lit, lit, lit, 1.0))  # the port's FragColor; check compares `color`

    return build(Effect("shadow_lookup", quad_vertex, fragment))


def test_the_shadow_ports_depth_map_agrees_with_the_driver():
    program = _shadow_lookup("nearest", "border", (1.0, 1.0, 1.0, 1.0))
    for target in ("glsl", "glsl_es", "wgsl", "hlsl"):
        column = _driver_column(program, target, samples=1024)
        assert not column.unavailable and column.failed == 0, (target, column.failures[:2])
    # the state matters here: bilinear and repeating, as every texture sampled before, reads otherwise
    inputs = {"coord": np.random.default_rng(5).uniform(-0.5, 1.5, (4096, 4)),
              "shadowMap": np.random.default_rng(6).uniform(0.0, 1.0, (8, 8, 4))}
    declared = evaluate(program.fragment, inputs)["color"]
    default = evaluate(_shadow_lookup(None, "repeat", (0.0,) * 4).fragment, inputs)["color"]
    assert np.mean(declared[:, 0] != default[:, 0]) > 0.15  # a sixth of the samples lit otherwise


# ----- declarations, refusals, reflection, goldens ---------------------------------------------------

def test_a_bad_declaration_names_the_key_and_what_is_accepted():
    def fragment_of(**state):
        def fragment(f, scene):
            f.out("color", texture(f.texture("probe", **state), f.varying("coord", vec4).xy))
        return Effect("bad", quad_vertex, fragment)

    for state, words in (({"filter": "bilinear"}, "filter 'bilinear': accepted are nearest, linear"),
                         ({"wrap": "clamp_to_edge"}, "wrap 'clamp_to_edge': accepted are repeat, clamp"),
                         ({"border": (1, 2)}, "border (1, 2): accepted is an RGBA colour"),
                         ({"kind": "1d"}, "kind '1d': accepted are 2d, cube")):
        with pytest.raises(DSLError, match="texture probe: " + words.replace("(", r"\(").replace(")", r"\)")):
            build(fragment_of(**state))


def test_sampling_forms_a_kind_does_not_have_are_refused_at_the_line():
    def fragment(f, scene):
        f.out("color", texture(f.texture("sky", kind="cube"), f.varying("coord", vec4).xyz, offset=(1, 0, 0)))

    with pytest.raises(DSLError, match=r"test_textures.py:\d+: sample: a texturecube takes no texel offset"):
        build(Effect("bad", quad_vertex, fragment))

    def uv_for_a_cube(f, scene):
        f.out("color", texture(f.texture("sky", kind="cube"), vec2(0.5, 0.5)))

    with pytest.raises(DSLError, match=r"texturecube, vec3\), got \(texturecube, vec2"):
        build(Effect("bad", quad_vertex, uv_for_a_cube))


def test_texels_of_the_wrong_shape_name_the_texture():
    program = build(probe("cube", "linear", "clamp"))
    with pytest.raises(InterpError, match=r"texture probe: a cube texture is an array of shape \(6, S, S, 4\)"):
        evaluate(program.fragment, {"coord": np.zeros((4, 4)), "probe": np.zeros((8, 8, 4))})


def test_the_reflection_carries_each_textures_state():
    program = build(EVERY_KIND)
    emitted, refused = {}, {}
    for target in ("glsl", "glsl_es", "glsl_vk", "hlsl", "wgsl", "arb"):
        try:
            emitted[target] = _emit(program, target)
        except BackendError as err:
            refused[target] = str(err)
    assert set(refused) == {"arb"} and "cannot be" in refused["arb"]  # no offsets, arrays or gradients there
    data = compiler.reflection(program, emitted, refused)
    jsonschema.validate(data, SCHEMA)
    for target in emitted:
        states = {t["name"]: t["sampler_state"] for t in data["targets"][target]["stages"]["fragment"]["bindings"]
                  ["textures"]}
        assert states["flat_map"]["min_filter"] == "nearest" and states["flat_map"]["address_u"] == "clamp_to_edge"
        assert states["volume_map"]["mipmap_filter"] == "nearest" and states["volume_map"]["mipmaps"]
        assert states["sky_map"]["kind"] == "cube" and states["layer_map"]["kind"] == "2d_array"
        depth = states["depth_map"]
        assert depth["compare"] == "less_equal" and depth["border_color"] == [1.0, 1.0, 1.0, 1.0]
        # WebGPU and WebGL2 have no border: the WGSL and GLSL ES shaders read it, and the sampler clamps
        borderless = target in ("wgsl", "glsl_es")
        assert depth["address_u"] == ("clamp_to_edge" if borderless else "clamp_to_border")
        assert depth.get("border_in_shader", False) == borderless


def test_the_default_state_keeps_the_flagships_reflection(flagship):
    program = build(flagship, flagship.default_scene)
    data = compiler.reflection(program, {"glsl": _emit(program, "glsl")}, {})
    for t in data["targets"]["glsl"]["stages"]["fragment"]["bindings"]["textures"]:
        state = t["sampler_state"]
        assert (state["filter"], state["min_filter"], state["address_u"], state["kind"]) == \
            ("default", "linear", "repeat", "2d")


@pytest.mark.parametrize("target,suffix", [("glsl", ".frag"), ("hlsl", ".hlsl"), ("wgsl", ".wgsl"),
                                           ("glsl_vk", ".vk.frag")])
def test_every_kind_golden(golden, target, suffix):
    emitted = backends.get_backend(target).emit(build(EVERY_KIND), spirv_counts=False)
    backends.get_backend(target).validate(emitted)
    golden(f"{target}/every_kind{suffix}", emitted.files[suffix])


def test_every_kind_golden_arb(golden):
    """ARB: the kinds ARBfp1.0 has targets for (2D, CUBE, 3D, SHADOW2D with
    OPTION ARB_fragment_program_shadow, which Mesa implements), as plain fetches."""
    def fragment(f, scene):
        coord = f.varying("coord", vec4)
        flat = texture(f.texture("flat_map", filter="nearest", wrap="clamp"), coord.xy)
        sky = texture(f.texture("sky_map", kind="cube"), coord.xyz * 2.0 - 1.0)
        volume = texture(f.texture("volume_map", kind="3d", wrap="mirror"), coord.xyz)
        lit = texture(f.texture("depth_map", kind="2d_shadow", filter="nearest", wrap="border",
                                border=(1.0, 1.0, 1.0, 1.0)), coord.xyz)
        f.out("color", (flat + sky + volume) * lit)

    program = build(Effect("arb_kinds", quad_vertex, fragment))
    emitted = _emit(program, "arb")
    backends.get_backend("arb").validate(emitted)
    golden("arb/arb_kinds.fp", emitted.files[".fp"])
    column = _driver_column(program, "arb")
    assert not column.unavailable and column.failed == 0, column.failures[:2]


def _fetch_program(kind):
    def fragment(f, scene):
        coord = f.varying("coord", vec4, range=(-0.2, 1.2))
        tex = f.texture("probe", kind=kind, filter="nearest_mipmap_nearest")
        size = texture_size(tex, 1)
        where = coord.xy if kind == "2d" else coord.xyz
        texel = texel_fetch(tex, to_int(where * 4.0), 1)
        f.out("color", texel + vec4(to_float(size.x), to_float(size.y), 0.0, 0.0))

    return build(Effect(f"fetch_{kind}", quad_vertex, fragment))


@pytest.mark.parametrize("target", ["glsl", "wgsl"])
@pytest.mark.parametrize("kind", ["2d", "3d", "2d_array"])
def test_texture_size_and_texel_fetch_on_the_drivers(kind, target):
    program = _fetch_program(kind)
    if "ivec2" not in backends.get_backend(target).dialect.types:  # runs in full once they do
        pytest.xfail(f"{target} does not write integers yet (they are in the IR and the interpreter)")
    emitted = _emit(program, target)
    column = _driver_column(program, target)
    assert not column.unavailable and column.failed == 0, column.failures[:2]
    assert emitted.stages["fragment"].counts.tex >= 2


def test_a_texel_fetch_outside_the_level_reads_zero():
    program = _fetch_program("2d")
    texels = checker((8, 8, 4))
    coords = np.array([[0.6, 0.6, 0, 0], [1.1, 0.1, 0, 0], [-0.3, 0.5, 0, 0]])  # level 1 is 4 x 4; to_int truncates
    got = evaluate(program.fragment, {"coord": coords, "probe": texels}, "fp64")["color"]
    level = 0.5 * (texels[0::2] + texels[1::2])
    level = 0.5 * (level[:, 0::2] + level[:, 1::2])
    np.testing.assert_allclose(got[0], level[2, 2] + [4, 4, 0, 0])
    np.testing.assert_allclose(got[1:], [[4, 4, 0, 0], [4, 4, 0, 0]])


# ----- the readers of emitted text ------------------------------------------------------------------

@pytest.mark.parametrize("target", ["glsl", "hlsl", "wgsl", "arb"])
@pytest.mark.parametrize("case", CASES, ids=_case_id)
def test_text_reads_back_as_the_interpreter_samples(case, target):
    kind, filter, wrap, how, offset = case
    program = build(probe(kind, filter, wrap, BORDER, how=how, offset=offset))
    if _expected_refusal(case, target) is not None:
        return  # refused: test_driver_samples_as_the_interpreter_does checks the words
    report = compare(program, {target: _emit(program, target)}, samples=128, columns=("text",))
    column = report.targets[target]["text"]
    assert not column.unavailable and column.failed == 0, (column.unavailable, column.failures[:2])


@pytest.mark.parametrize("target,old,new", [("glsl", "ivec2(1, -2)", "ivec2(1, 2)"), ("hlsl", "int2(1, -2)", "int2(2, -2)"),
                                            ("wgsl", "vec2<i32>(1, -2)", "vec2<i32>(0, -2)")])
def test_a_reader_sees_a_changed_offset(target, old, new):
    import dataclasses

    program = build(probe("2d", "linear", "clamp", offset=(1, -2)))
    emitted = _emit(program, target)
    code = emitted.stages["fragment"]
    assert old in code.text
    stages = dict(emitted.stages, fragment=dataclasses.replace(code, text=code.text.replace(old, new)))
    report = compare(program, {target: dataclasses.replace(emitted, stages=stages)}, samples=128, columns=("text",))
    assert report.targets[target]["text"].failed > 0
