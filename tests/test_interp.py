"""The NumPy interpreter against things it does not share code with.

The flagship fragment stage is checked against the note's formula written here in plain
float64 NumPy (its own bilinear sampler included); the texture convention of DESIGN.md, mipmaps,
derivatives in 2x2 quads, fp16 arithmetic and input errors are checked with tiny hand-made cases.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import dsl
from dsl import FragmentStage, dFdx, dFdy, texture, texture_lod, vec2, vec4
from dsl.host import prepare_inputs
from dsl.interp import InterpError, evaluate
from dsl.pipeline import build


# ----- an independent reference of the note's effect --------------------------------------------

def reference_sample(texels: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """DESIGN.md's convention, written out per corner: texel (i, j) sits at ((j + .5)/W, (i + .5)/H)."""
    h, w, _ = texels.shape
    out = np.zeros((len(uv), 4))
    px = uv[:, 0] * w - 0.5
    py = uv[:, 1] * h - 0.5
    left = np.floor(px)
    upper = np.floor(py)
    for di in (0, 1):
        for dj in (0, 1):
            weight_x = (px - left) if dj else (1 - (px - left))
            weight_y = (py - upper) if di else (1 - (py - upper))
            rows = (upper.astype(int) + di) % h
            cols = (left.astype(int) + dj) % w
            out += (weight_x * weight_y)[:, None] * texels[rows, cols]
    return out


def unit(a: np.ndarray) -> np.ndarray:
    return a / np.sqrt(np.einsum("ij,ij->i", a, a))[:, None]


def reference_color(inputs: dict, threshold_deg: float = 0.0) -> np.ndarray:
    """The note: SCALE, LIGHTPROJ, PERTURB, renormalize, diffuse + ambient, all in float64."""
    flat_normal = np.array([0.0, 0.0, 1.0])
    view = unit(inputs["view_ts"].astype(np.float64))
    light = unit(inputs["light_ts"].astype(np.float64))
    uv = inputs["uv"].astype(np.float64)
    bump = reference_sample(inputs["normal_map"], uv)[:, :3] * 2 - 1
    scale = np.clip(1 - np.abs(view @ flat_normal) / math.cos(math.radians(threshold_deg)), 0, 1)
    light_proj = light - np.outer(light @ flat_normal, flat_normal)
    perturb = (inputs["strength"] * scale * np.einsum("ij,ij->i", view, light))[:, None] * light_proj
    normal = unit(bump + perturb)
    albedo = reference_sample(inputs["albedo_map"], uv)
    diffuse = np.maximum(np.einsum("ij,ij->i", normal, light), 0)
    rgb = albedo[:, :3] * (inputs["ambient"] + np.outer(diffuse, inputs["light_color"]))
    return np.concatenate([rgb, albedo[:, 3:]], axis=1)


def random_directions(rng, n: int, grazing: bool) -> np.ndarray:
    d = unit(rng.normal(size=(n, 3)))
    d[:, 2] = np.abs(d[:, 2])
    if grazing:  # nearly in the tangent plane: the note's worst case
        d[:, 2] = rng.choice([1e-4, -1e-4, 3e-5, 1e-3], size=n)
    return d * rng.uniform(0.5, 20.0, size=(n, 1))  # varyings arrive unnormalized


def flagship_inputs(rng, n: int, grazing_view: bool, grazing_light: bool) -> dict:
    normals = unit(rng.normal(size=(8 * 16, 3)))
    normals[:, 2] = np.abs(normals[:, 2]) + 0.4  # a normal map's normals lean out of the surface
    normals = unit(normals).reshape(8, 16, 3)
    normal_map = np.concatenate([normals * 0.5 + 0.5, rng.uniform(size=(8, 16, 1))], axis=2)
    return {
        "uv": rng.uniform(-1.5, 2.5, size=(n, 2)),
        "view_ts": random_directions(rng, n, grazing_view),
        "light_ts": random_directions(rng, n, grazing_light),
        "normal_map": normal_map,
        "albedo_map": rng.uniform(size=(16, 8, 4)),
        "strength": np.array(rng.uniform(0.0, 2.0)),
        "ambient": rng.uniform(0, 0.3, size=3),
        "light_color": rng.uniform(0.5, 1.5, size=3),
    }


@pytest.fixture(scope="module")
def flagship_fragment(flagship):
    return build(flagship, flagship.default_scene).fragment


CASES = [(seed, gv, gl) for seed in range(3) for gv, gl in ((False, False), (True, False), (False, True), (True, True))]


@pytest.mark.parametrize("precision, tolerance", [("fp64", 1e-12), ("fp32", 1e-5)])
@pytest.mark.parametrize("seed, grazing_view, grazing_light", CASES)
def test_flagship_matches_independent_formula(flagship_fragment, precision, tolerance, seed, grazing_view,
                                              grazing_light):
    rng = np.random.default_rng(seed)
    inputs = flagship_inputs(rng, 2000, grazing_view, grazing_light)
    expected = reference_color(inputs)
    got = evaluate(flagship_fragment, inputs, precision)["color"]
    assert got.dtype == dsl.interp.DTYPES[precision]
    assert got.shape == (2000, 4)
    error = np.abs(got.astype(np.float64) - expected).max()
    assert error <= tolerance, f"{precision}: largest difference {error:.3g} > {tolerance}"


def test_reference_sees_the_perturbation(flagship_fragment):
    """The comparison above would be weak if the perturbation did not matter: it does."""
    rng = np.random.default_rng(7)
    inputs = flagship_inputs(rng, 500, True, False)
    unperturbed = reference_color({**inputs, "strength": np.array(0.0)})
    perturbed = evaluate(flagship_fragment, {**inputs, "strength": np.array(1.0)}, "fp64")["color"]
    assert np.abs(perturbed - unperturbed).max() > 0.05


def test_threshold_uniform_matches_formula(flagship):
    """A scene that leaves threshold_deg a uniform: SCALE divides by cos(threshold)."""
    scene = dsl.scene.Scene(name="threshold", constants=())
    program = build(flagship, scene)
    rng = np.random.default_rng(3)
    inputs = flagship_inputs(rng, 1000, False, False)
    given = prepare_inputs(program, "fragment", {**inputs, "threshold_deg": np.array(40.0)})
    got = evaluate(program.fragment, given, "fp64")["color"]
    assert np.abs(got - reference_color(inputs, 40.0)).max() <= 1e-12


# ----- textures -------------------------------------------------------------------------------------

def sampling_stage(lod: bool = False) -> dsl.Stage:
    f = FragmentStage()
    uv = f.varying("uv", vec2)
    tex = f.texture("tex")
    f.out("color", texture_lod(tex, uv, f.uniform("lod", float)) if lod else texture(tex, uv))
    return f.stage()


def texture_of(values) -> np.ndarray:
    """A single-channel-looking texture: the value repeated in R, G, B, A."""
    values = np.asarray(values, dtype=np.float64)
    return np.repeat(values[:, :, None], 4, axis=2)


def test_texel_centres_follow_rows_and_columns():
    tex = texture_of([[0.0, 0.1, 0.2], [0.3, 0.4, 0.5]])  # H = 2, W = 3
    uv = np.array([[(j + 0.5) / 3, (i + 0.5) / 2] for i in range(2) for j in range(3)])
    got = evaluate(sampling_stage(), {"uv": uv, "tex": tex}, "fp64")["color"][:, 0]
    assert np.allclose(got, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], atol=1e-15, rtol=0)


def test_bilinear_between_centres_and_repeat_wrapping():
    tex = texture_of([[0.0, 1.0], [0.5, 0.25]])
    uv = np.array([
        [0.5, 0.25],    # halfway between (0, 0) and (0, 1) along u
        [0.25, 0.5],    # halfway between rows 0 and 1 along v, column 0
        [0.5, 0.5],     # the middle of all four
        [0.0, 0.25],    # u = 0 lies between column 1 (wrapped) and column 0
        [1.25, 1.25],   # one period on: the centre of texel (0, 0)
        [-0.75, 0.25],  # one period back: texel (0, 0) too
    ])
    got = evaluate(sampling_stage(), {"uv": uv, "tex": tex}, "fp64")["color"][:, 0]
    expected = [0.5, 0.25, (0.0 + 1.0 + 0.5 + 0.25) / 4, 0.5, 0.0, 0.0]
    assert np.allclose(got, expected, atol=1e-15, rtol=0)


def test_channels_stay_apart():
    tex = np.zeros((1, 1, 4))
    tex[0, 0] = [0.1, 0.2, 0.3, 0.4]
    got = evaluate(sampling_stage(), {"uv": np.array([[0.3, 0.9]]), "tex": tex}, "fp64")["color"]
    assert np.allclose(got, [[0.1, 0.2, 0.3, 0.4]], atol=1e-15)


def test_explicit_lod_reads_mip_levels():
    rng = np.random.default_rng(0)
    texels = rng.uniform(size=(4, 4, 4))
    level1 = texels.reshape(2, 2, 2, 2, 4).mean(axis=(1, 3))  # 2x2 box filter
    level2 = texels.mean(axis=(0, 1))
    stage = sampling_stage(lod=True)
    uv = np.array([[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]])  # level 1's texel centres

    def at(lod):
        return evaluate(stage, {"uv": uv, "tex": texels, "lod": np.array(lod)}, "fp64")["color"]

    assert np.allclose(at(1.0), level1.reshape(4, 4), atol=1e-15)
    assert np.allclose(at(2.0), np.tile(level2, (4, 1)), atol=1e-15)
    assert np.allclose(at(9.0), np.tile(level2, (4, 1)), atol=1e-15)  # clamped to the last level
    assert np.allclose(at(1.5), 0.5 * (level1.reshape(4, 4) + level2), atol=1e-15)  # trilinear
    assert np.allclose(at(-3.0), reference_sample(texels, uv), atol=1e-15)  # clamped to the base


def test_mipmapped_texture_needs_power_of_two():
    with pytest.raises(InterpError, match="tex.*power-of-two.*3x4"):
        evaluate(sampling_stage(lod=True), {"uv": np.zeros((1, 2)), "tex": np.zeros((3, 4, 4)),
                                            "lod": np.array(0.0)})


def test_texture_shape_error_names_texture():
    with pytest.raises(InterpError, match=r"texture tex.*\(H, W, 4\).*\(2, 2, 3\)"):
        evaluate(sampling_stage(), {"uv": np.zeros((1, 2)), "tex": np.zeros((2, 2, 3))})


# ----- derivatives ------------------------------------------------------------------------------------

def test_derivatives_in_quads():
    f = FragmentStage()
    p = f.varying("p", float)
    f.out("color", vec4(dFdx(p), dFdy(p), dFdx(p * p), 0.0))
    stage = f.stage()
    # two quads; sample 4q + (x + 2y) is pixel (x, y) of quad q
    p_values = np.array([1.0, 3.0, 10.0, 17.0, 0.0, 0.5, 2.0, 2.0])
    got = evaluate(stage, {"p": p_values}, "fp64")["color"]
    assert np.array_equal(got[:, 0], [2, 2, 7, 7, 0.5, 0.5, 0, 0])
    assert np.array_equal(got[:, 1], [9, 14, 9, 14, 2, 1.5, 2, 1.5])
    assert np.array_equal(got[:, 2], [8, 8, 189, 189, 0.25, 0.25, 0, 0])


def test_derivatives_need_whole_quads():
    f = FragmentStage()
    f.out("color", vec4(dFdx(f.varying("p", float))))
    with pytest.raises(InterpError, match="multiple of 4"):
        evaluate(f.stage(), {"p": np.zeros(6)}, "fp32")


# ----- precision -------------------------------------------------------------------------------

def test_fp16_computes_in_float16():
    f = FragmentStage()
    a = f.varying("a", float)
    f.out("color", vec4((a + 1.0) - 1.0))
    stage = f.stage()
    tiny = np.array([1e-4, 2.0 ** -12, 0.25, 3.0])
    fp16 = evaluate(stage, {"a": tiny}, "fp16")["color"][:, 0]
    fp32 = evaluate(stage, {"a": tiny}, "fp32")["color"][:, 0]
    assert fp16.dtype == np.float16
    # float16 has 10 fraction bits: 1 + 1e-4 and 1 + 2**-12 round back to 1
    expected16 = (np.float16(tiny) + np.float16(1)) - np.float16(1)
    assert np.array_equal(fp16, expected16)
    assert fp16[0] == 0 and fp16[1] == 0 and fp16[3] == 3
    assert fp32[0] != 0 and fp32[1] == 2.0 ** -12


def _every_op_stage():
    """One fragment stage that reaches every op of the table (dsl/fuzz.py's builder, each kind with
    many picks), every value an output, so the interpreter computes all of them."""
    from dsl import fuzz

    f = FragmentStage()
    builder = fuzz.Builder(f)
    for kind in sorted(set(fuzz.KINDS)):
        for p1 in range(16):
            for p3 in range(3):
                builder.step(kind, p1, p1, p1 + 1, p3)
    builder.step("select", 0, 0, 1, 0)
    for i, value in enumerate(builder.values):
        f.out(f"o{i}", fuzz.as_vec4(value))
    return f.stage(), fuzz.random_inputs(3, 64)


def test_fp16_rounds_after_every_op_kind():
    """In fp16 every value the interpreter computes is a float16, whatever op made it: a fetch,
    a derivative, a constant, a constructor, a matrix product. One op that hands on its fp32 (or
    fp64) result would give the next ops more precision than a half-precision GPU has."""
    from dsl.interp import evaluate_node_values
    from dsl.ops import OPS

    stage, given = _every_op_stage()
    values = evaluate_node_values(stage, {n.attr[1]: given[n.attr[1]] for n in stage.inputs}, "fp16")
    checked = set()
    for node in stage.nodes():
        if node.type.is_bool or node.type.is_texture:
            continue
        kinds = {np.asarray(c).dtype for c in values[id(node)]}
        assert kinds == {np.dtype(np.float16)}, (node.op, kinds)
        checked.add(node.op)
    from dsl.ops import LANGUAGE_OPS
    float_ops = {name for name in OPS if name not in ("lt", "le", "gt", "ge", "eq", "ne")} - LANGUAGE_OPS
    assert float_ops <= checked, sorted(float_ops - checked)


def test_fp16_fetch_is_rounded_before_it_is_used():
    """A texel of 1/3 read in fp16 is float16(1/3) = float16(0.33325) before the next op sees it,
    so texel - 0.33325 is exactly 0; read as an fp32 value it would be 8e-5 (times 4096: 0.33)."""
    assert np.float16(1.0 / 3.0) == np.float16(0.33325)
    f = FragmentStage()
    texel = texture(f.texture("t"), f.varying("uv", vec2)).x
    f.out("color", vec4((texel - 0.33325) * 4096.0))
    inputs = {"t": np.full((2, 2, 4), 1.0 / 3.0), "uv": np.full((4, 2), 0.5)}
    assert np.array_equal(evaluate(f.stage(), inputs, "fp16")["color"][:, 0], np.zeros(4))
    assert (evaluate(f.stage(), inputs, "fp32")["color"][:, 0] > 0.3).all()


def test_fp16_flagship_is_close_but_not_exact(flagship_fragment):
    inputs = flagship_inputs(np.random.default_rng(5), 400, False, False)
    expected = reference_color(inputs)
    got = evaluate(flagship_fragment, inputs, "fp16")["color"]
    error = np.abs(got.astype(np.float64) - expected).max()
    assert got.dtype == np.float16
    assert 1e-5 < error < 2e-2


# ----- input errors ---------------------------------------------------------------------------------

def test_missing_input_lists_expected_names(flagship_fragment):
    inputs = flagship_inputs(np.random.default_rng(0), 4, False, False)
    del inputs["strength"]
    with pytest.raises(InterpError) as err:
        evaluate(flagship_fragment, inputs)
    message = str(err.value)
    assert "missing strength" in message
    for name in ("uv", "view_ts", "light_ts", "normal_map", "albedo_map", "ambient", "light_color", "strength"):
        assert name in message.split("expects exactly:")[1]


def test_unknown_input_is_named(flagship_fragment):
    inputs = flagship_inputs(np.random.default_rng(0), 4, False, False)
    inputs["threshold_deg"] = np.array(10.0)  # folded away by the default scene
    with pytest.raises(InterpError, match="unknown threshold_deg; the fragment stage expects exactly: uv, "):
        evaluate(flagship_fragment, inputs)


@pytest.mark.parametrize("name, value, pattern", [
    ("view_ts", np.zeros((4, 2)), r"input view_ts: a varying vec3 takes shape \(4, 3\), got \(4, 2\)"),
    ("ambient", np.zeros(4), r"input ambient: a uniform vec3 takes shape \(3,\), got \(4,\)"),
    ("strength", np.zeros(1), r"input strength: a uniform float takes shape \(\), got \(1,\)"),
])
def test_wrong_shape_names_input(flagship_fragment, name, value, pattern):
    inputs = flagship_inputs(np.random.default_rng(0), 4, False, False)
    inputs[name] = value
    with pytest.raises(InterpError, match=pattern):
        evaluate(flagship_fragment, inputs)


def test_disagreeing_sample_counts():
    f = FragmentStage()
    f.out("color", vec4(f.varying("a", float) + f.varying("b", float)))
    with pytest.raises(InterpError, match=r"disagree on the number of samples: \[3, 5\]"):
        evaluate(f.stage(), {"a": np.zeros(3), "b": np.zeros(5)})


def test_unknown_precision():
    f = FragmentStage()
    f.out("color", vec4(f.varying("a", float)))
    with pytest.raises(InterpError, match="fp16, fp32 and fp64"):
        evaluate(f.stage(), {"a": np.zeros(3)}, "fp8")


def test_sampling_at_a_uniform_coordinate():
    f = FragmentStage()
    f.varying("unused", float)
    f.out("color", texture(f.texture("tex"), vec2(0.25, 0.75)))
    tex = texture_of([[0.0, 1.0], [0.5, 0.25]])
    got = evaluate(f.stage(), {"unused": np.zeros(3), "tex": tex}, "fp32")["color"]
    assert got.shape == (3, 4) and np.allclose(got, 0.5)
