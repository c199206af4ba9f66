"""texture_size on every C-like target: HLSL's helper around GetDimensions validates, runs on the
driver and matches the interpreter and a formula written here (textures of several shapes, asked
at several levels, of every kind); each text reader reads its language's query back (GLSL's
textureSize, WGSL's textureDimensions with and without a level and textureNumLayers, HLSL's
GetDimensions with and without one); planted wrong sizes are caught. The shadow-mapping port,
whose border-clamped shadow map WebGPU cannot sample, runs on GL_ARB_gl_spirv for glsl_vk and hlsl."""
from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest

import backends
from backends import run_gl
from backends.readback import evaluate_stage_text
from backends.readback_clike import ReadbackError
from dsl import Effect, texture_size, to_float, to_int, vec4
from dsl.interp import evaluate
from dsl.pipeline import build
from shadeonce.check import DRIVERS, compare
from texture_effects import quad_vertex, sampling as probe

TARGETS = ["glsl", "hlsl", "wgsl", "glsl_vk"]
# texels (..., H, W, 4) per kind, none square where the kind allows, so a width read as a height
# shows: mipmapped ones (powers of two) asked at each level of their chain, others at level 0 only
# (a level a texture lacks has no defined size on the drivers)
SHAPES = {"2d": [(8, 16), (16, 2), (1, 8), (5, 3)], "2d_shadow": [(4, 16)], "cube": [(6, 8, 8), (6, 5, 5)],
          "3d": [(4, 8, 16), (2, 16, 4), (3, 5, 7)], "2d_array": [(3, 4, 16), (5, 8, 2), (3, 5, 7)]}
LEVELS = np.array([0, 1, 2, 3, 4])


def _mipmapped(shape: tuple[int, ...], kind: str) -> bool:
    sides = shape[-2:] + ((shape[0],) if kind == "3d" else ())
    return all(s & (s - 1) == 0 for s in sides)


def _size_program(kind: str, mipmapped: bool = True):
    """A fragment that writes texture_size(probe, level) as floats, the level read from the varying
    coord's x (each sample its own level), the third component 0 where the kind has none."""
    def fragment(f, scene):
        coord = f.varying("coord", vec4, range=(0.0, 5.0))
        tex = f.texture("probe", kind=kind, filter="nearest_mipmap_nearest" if mipmapped else "nearest")
        size = to_float(texture_size(tex, to_int(coord.x)))
        third = size.z if kind in ("3d", "2d_array") else 0.0
        f.out("color", vec4(size.x, size.y, third, 1.0))

    return build(Effect(f"size_{kind}", quad_vertex, fragment))


def _expected(kind: str, shape: tuple[int, ...], levels: np.ndarray) -> np.ndarray:
    """What GL, D3D and WebGPU report: a level's width and height, each the base halved per level
    and never below 1, then the 3D texture's depth (halved alike) or the array's layers (unhalved)."""
    halved = lambda s: np.maximum(1, s >> levels)  # noqa: E731
    if kind == "3d":
        depth, height, width = shape
        return np.stack([halved(width), halved(height), halved(depth), np.ones_like(levels)], axis=1)
    height, width = shape[-2:]
    third = np.full_like(levels, shape[0]) if kind == "2d_array" else np.zeros_like(levels)
    return np.stack([halved(width), halved(height), third, np.ones_like(levels)], axis=1)


def _inputs(levels: np.ndarray, shape: tuple[int, ...]) -> dict:
    coord = np.zeros((len(levels), 4))
    coord[:, 0] = levels + 0.5  # to_int truncates: level i
    return {"coord": coord, "probe": np.random.default_rng(len(shape)).uniform(size=(*shape, 4))}


def _levels_of(shape: tuple[int, ...], kind: str) -> np.ndarray:
    """The levels the texture holds: its mip chain's, or level 0 alone."""
    if not _mipmapped(shape, kind):
        return LEVELS[:1]
    sides = shape[-2:] + ((shape[0],) if kind == "3d" else ())
    return LEVELS[LEVELS <= int(np.log2(max(sides)))]


def _emit(program, target: str):
    return backends.get_backend(target).emit(program, spirv_counts=False)


@functools.lru_cache(maxsize=None)
def _validated(kind: str, mipmapped: bool, target: str):
    """The size program's code for one target, validated once for every shape of the kind."""
    emitted = _emit(_size_program(kind, mipmapped), target)
    backends.get_backend(target).validate(emitted)
    return emitted


def _driver(emitted, target: str, inputs: dict, mipmapped: bool = True) -> np.ndarray:
    return np.asarray(DRIVERS[target](emitted, inputs, len(inputs["coord"]), {"probe"} if mipmapped else set(), {}),
                      dtype=np.float64)


CASES = [(kind, shape) for kind, shapes in SHAPES.items() for shape in shapes]


@pytest.mark.parametrize("kind,shape", CASES, ids=[f"{k}-{'x'.join(map(str, s))}" for k, s in CASES])
def test_every_target_reports_each_levels_size_on_the_driver_and_in_its_text(kind, shape):
    mipmapped = _mipmapped(shape, kind)
    program = _size_program(kind, mipmapped)
    levels = _levels_of(shape, kind)
    inputs = _inputs(levels, shape)
    want = _expected(kind, shape, levels)
    np.testing.assert_array_equal(evaluate(program.fragment, inputs, "fp64")["color"], want)
    for target in TARGETS:
        emitted = _validated(kind, mipmapped, target)
        np.testing.assert_array_equal(_driver(emitted, target, inputs, mipmapped), want, err_msg=f"{target} driver")
        got = evaluate_stage_text(target, emitted, "fragment", inputs)["color"]
        np.testing.assert_array_equal(got, want, err_msg=f"{target} text")


def test_hlsl_writes_one_helper_per_kind_asked_and_names_no_user_can_take():
    from backends.hlsl import DIALECT, TEXTURE_SIZE_HELPERS

    text = _emit(_size_program("2d_array"), "hlsl").files[".hlsl"]
    assert text.count("so_texture.GetDimensions(") == 1
    assert "int3 so_texture_size_2d_array(Texture2DArray so_texture, int so_level)" in text
    assert "so_texture_size_2d(" not in text  # only the kinds a stage asks
    assert all(DIALECT.is_reserved(name) for name, _type, _sizes in TEXTURE_SIZE_HELPERS.values())


def _planted(emitted, old: str, new: str):
    code = emitted.stages["fragment"]
    assert old in code.text, old
    text = code.text.replace(old, new)
    stages = dict(emitted.stages, fragment=dataclasses.replace(code, text=text))
    return dataclasses.replace(emitted, stages=stages, files={code.suffix: text})


@pytest.mark.parametrize("kind,old,new", [
    ("2d", "GetDimensions((uint)so_level, so_width, so_height", "GetDimensions((uint)so_level, so_height, so_width"),
    ("3d", "so_width, so_height, so_depth, so_levels", "so_width, so_height, so_levels, so_depth"),
    ("2d_array", "GetDimensions((uint)so_level,", "GetDimensions((uint)(so_level + 1),"),
])
def test_a_wrong_hlsl_helper_is_caught_by_the_driver_and_the_reader(kind, old, new):
    """Planted: width and height swapped; the depth and NumberOfLevels swapped (the reader refuses
    to read a level count as a depth); the level off by one."""
    program = _size_program(kind)
    shape = SHAPES[kind][0]
    levels = _levels_of(shape, kind)
    inputs = _inputs(levels, shape)
    want = _expected(kind, shape, levels)
    wrong = _planted(_emit(program, "hlsl"), old, new)
    assert not np.array_equal(_driver(wrong, "hlsl", inputs), want)
    try:
        got = evaluate_stage_text("hlsl", wrong, "fragment", inputs)["color"]
    except ReadbackError as err:
        assert "so_levels" in str(err) or "so_depth" in str(err), err
    else:
        assert not np.array_equal(got, want)


def _read(target: str, program, old: str, new: str, inputs: dict) -> np.ndarray:
    return evaluate_stage_text(target, _planted(_emit(program, target), old, new), "fragment", inputs)["color"]


def test_the_readers_read_each_form_of_the_query():
    """The forms the writers do not write: WGSL's textureDimensions without a level (level 0),
    HLSL's GetDimensions without a level or a level count; and GLSL's textureSize at a literal level."""
    shape = (3, 4, 16)
    levels = np.array([0, 1, 2])
    inputs = _inputs(levels, shape)
    at_zero = np.repeat(_expected("2d_array", shape, np.array([0])), len(levels), axis=0)
    program = _size_program("2d_array")
    got = _read("wgsl", program, "textureDimensions(probe, so_to_int_0)", "textureDimensions(probe)", inputs)
    np.testing.assert_array_equal(got, at_zero)
    got = _read("hlsl", program, "GetDimensions((uint)so_level, so_width, so_height, so_layers, so_levels)",
                "GetDimensions(so_width, so_height, so_layers)", inputs)
    np.testing.assert_array_equal(got, at_zero)
    got = _read("glsl", program, "textureSize(probe, int(coord.x))", "textureSize(probe, 1)", inputs)
    np.testing.assert_array_equal(got, np.repeat(_expected("2d_array", shape, np.array([1])), len(levels), axis=0))


@pytest.mark.parametrize("target,old,new,words", [
    ("wgsl", "textureNumLayers(probe)", "textureNumLayers(probe) + textureNumLayers(probe)", None),
    ("hlsl", "uint3(so_width, so_height, so_layers)", "uint3(so_width, so_height, so_levels)", "so_levels"),
    ("hlsl", "uint so_height;", "float so_height;", "uint variables"),
])
def test_the_readers_refuse_or_differ_on_what_the_query_does_not_give(target, old, new, words):
    """A doubled layer count differs; NumberOfLevels read as a size, and an out-parameter that is no
    uint, are refused (texture_size's row gives neither)."""
    shape = (3, 4, 16)
    levels = np.array([0, 1])
    inputs = _inputs(levels, shape)
    program = _size_program("2d_array")
    if words is None:
        assert not np.array_equal(_read(target, program, old, new, inputs), _expected("2d_array", shape, levels))
        return
    with pytest.raises(ReadbackError, match=words):
        _read(target, program, old, new, inputs)


def test_num_layers_of_a_texture_without_layers_is_refused():
    program = _size_program("2d")
    with pytest.raises(ReadbackError, match="layers"):
        _read("wgsl", program, "textureDimensions(probe, i32(so_in.coord.x))", "vec2<u32>(textureNumLayers(probe))",
              _inputs(np.array([0]), (8, 16)))


def test_the_readers_count_a_query_as_a_texture_op():
    """The parse as a second source of the counts: each query is the one texture op the IR counts
    (HLSL's in its helper, the GetDimensions call)."""
    from backends.readback import text_counts

    program = _size_program("2d")
    for target in ("glsl", "wgsl", "hlsl"):
        emitted = _emit(program, target)
        assert text_counts(target, emitted, "fragment")["tex"] == emitted.stages["fragment"].counts.tex == 1, target


# ----- a border colour, which WebGPU lacks: Vulkan GLSL and HLSL run on GL_ARB_gl_spirv ----------------

@pytest.mark.parametrize("target", ["glsl_vk", "hlsl"])
def test_a_border_clamped_texture_runs_on_gl_spirv_and_a_lost_border_is_caught(target, monkeypatch):
    program = build(probe("2d", "nearest", "border", (1.0, 0.5, 0.25, 1.0)))
    emitted = _emit(program, target)
    column = compare(program, {target: emitted}, samples=256, columns=("driver",)).targets[target]["driver"]
    assert not column.unavailable and column.failed == 0, (column.unavailable, column.failures[:2])
    assert "GL_ARB_gl_spirv" in column.name and "no border colour" in column.note
    monkeypatch.setattr(run_gl, "_GL_WRAP", dict(run_gl._GL_WRAP, border="GL_CLAMP_TO_EDGE"))
    column = compare(program, {target: emitted}, samples=256, columns=("driver",)).targets[target]["driver"]
    assert column.failed > 0


def test_separate_samplers_keep_wgpus_refusal():
    """GL's SPIR-V takes combined image samplers only: glsl_vk_separate's border cannot run anywhere here."""
    program = build(probe("2d", "nearest", "border"))
    emitted = _emit(program, "glsl_vk_separate")
    assert not run_gl.takes_vulkan_spirv(emitted.stages["fragment"].bindings)
    column = compare(program, {"glsl_vk_separate": emitted}, samples=64, columns=("driver",)).targets[
        "glsl_vk_separate"]["driver"]
    assert "no border colour" in column.unavailable


def test_the_shadow_mapping_port_checks_on_every_target_that_can_express_it(capsys):
    """Issue 11: its textureSize and its border-clamped shadow map, on every C-like target; ARB
    refuses the size query in one line."""
    import json
    from pathlib import Path

    from shadeonce.cli import main

    path = Path(__file__).resolve().parent.parent / "examples" / "shadow_mapping.py"
    code = main(["check", str(path), "--target", "all", "--samples", "512", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0
    for target in ("glsl", "hlsl", "wgsl", "glsl_vk"):
        driver = report["targets"][target]["driver"]
        assert "unavailable" not in driver and driver["failed_samples"] == 0, (target, driver)
        if target != "glsl_vk":
            assert report["targets"][target]["text"]["failed_samples"] == 0, target
    for target in ("hlsl", "glsl_vk"):
        assert "GL_ARB_gl_spirv" in report["targets"][target]["driver"]["name"], target
    assert "texture size query" in report["targets"]["arb"]["text"]["unavailable"]
