"""Guards are invisible on every finite result (issue 13).

(a) For random programs from the fuzzer (dsl/fuzz.py) and for every example effect and scene: on
every sample where the unguarded program is finite in fp64 and no guarded operand is below the
smallest normal of the precision it is computed in (the degenerate case, the only one a guard
may change), the guarded program computed in fp32 is within 2 ulps of the unguarded one in fp32,
and in fp16 within 2 ulps of fp16.
(b) The GGX spheres (examples/ggx_spheres.py) keep their highlights at roughness 0.05 to 0.14 with
guards on: on the interpreter and on Mesa llvmpipe against a NumPy formula written here, within
2e-4 on a 48x48 image's pixels, 1e-3 next to the peak (fp32's own cancellation in D's denominator,
the same without guards) and 1e-12 in fp64. The guard of before issue 13 (clamping at fp16's
2^-14 in every precision), planted, loses them.
"""
from __future__ import annotations

import math
import runpy

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import backends
from dsl import fuzz
from dsl.domain import PRECISIONS
from dsl.host import prepare_inputs, user_input_names
from dsl.interp import evaluate, evaluate_node_values
from dsl.passes import guards, optimize
from dsl.pipeline import build
from dsl.scene import load_scene
from shadeonce.check import DRIVERS
from shadeonce.samples import fragment_batches

from conftest import ROOT

N = 64
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
SCENES = sorted((ROOT / "examples" / "scenes").glob("*.toml"))
GGX = ROOT / "examples" / "ggx_spheres.py"


def _colours(program, inputs, precision, n):
    return {k: v.astype(np.float64) for k, v in evaluate(program.fragment, inputs, precision, n=n).items()}


def host_clamped(program, given) -> bool:
    """Does a guard inside a uniform the host derives meet its degenerate case, an operand below
    fp32's smallest normal? The host computes in fp64, where such a vector still has a direction,
    but the value is a uniform: the whole batch is then the degenerate case."""
    from dsl.ir import Output, Stage, topological

    read = {node.attr[1] for node in program.fragment.inputs}  # the fragment stage's own derived uniforms
    for name, expression in program.derived:
        if name not in read:
            continue
        inputs = tuple(node for node in topological([expression]) if node.is_input)
        probe = Stage("fragment", inputs, (Output(name, "color", expression),))
        values = evaluate_node_values(probe, {node.attr[1]: given[node.attr[1]] for node in inputs}, "fp64", n=1)
        if guards.clamped_samples(probe, values, 1, PRECISIONS["fp32"].smallest_normal).any():
            return True
    return False


def assert_guards_invisible(guarded, unguarded, given, n, label):
    """The property of (a) for one program and one batch of user inputs."""
    if host_clamped(guarded, given):
        return 0
    inputs = {k: given[k] for k in user_input_names(unguarded, "fragment")}
    plain = prepare_inputs(unguarded, "fragment", inputs)
    safe = prepare_inputs(guarded, "fragment", {k: given[k] for k in user_input_names(guarded, "fragment")})
    finite64 = np.ones(n, dtype=bool)
    for colour in _colours(unguarded, plain, "fp64", n).values():
        finite64 &= np.isfinite(colour).all(axis=1)
    compared = 0
    for precision in ("fp32", "fp16"):
        values = evaluate_node_values(guarded.fragment, safe, precision, n=n)
        ok = finite64 & ~guards.clamped_samples(guarded.fragment, values, n, PRECISIONS[precision].smallest_normal)
        if any(node.op in ("dfdx", "dfdy", "sample", "sample_bias") for node in guarded.fragment.nodes()) and n % 4 == 0:
            ok = np.repeat(ok.reshape(-1, 4).all(axis=1), 4)  # a 2x2 quad shares its derivatives
        want = _colours(unguarded, plain, precision, n)
        got = _colours(guarded, safe, precision, n)
        dtype = PRECISIONS[precision].dtype
        # a discard decision made from a NaN colour's values is no finite result: compared where the colours are finite
        coloured = np.ones(n, dtype=bool)
        for name, w in want.items():
            if name != "discard":
                coloured &= np.isfinite(w).all(axis=1)
        for name, w in want.items():
            rows = ok & np.isfinite(w).all(axis=1) & (coloured if name == "discard" else True)
            ulp = np.spacing(np.abs(w[rows]).astype(dtype)).astype(np.float64)
            err = np.abs(got[name][rows] - w[rows])
            assert (err <= 2 * ulp).all(), (f"{label} {precision} {name}: guarded {got[name][rows][err > 2 * ulp][:3]} "
                                            f"unguarded {w[rows][err > 2 * ulp][:3]}")
            compared += int(rows.sum())
    return compared


def check_recipe(recipe, seed):
    program = fuzz.recipe_effect(recipe).trace()
    given = fuzz.random_inputs(seed, N)
    assert_guards_invisible(optimize(program), optimize(program, guards=False), given, N, "recipe")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(recipe=fuzz.recipes, seed=st.integers(0, 2 ** 32 - 1))
def test_guards_invisible_on_random_programs(recipe, seed):
    check_recipe(recipe, seed)


def test_guards_invisible_on_a_fixed_sweep_with_short_vectors():
    """Long recipes, and inputs scaled down so that guarded lengths reach 1e-6 and below."""
    rng = np.random.default_rng(13)
    guarded_ops = 0
    for i in range(40):
        recipe = fuzz.random_recipe(rng, 8, 30)
        program = fuzz.recipe_effect(recipe).trace()
        given = fuzz.random_inputs(int(rng.integers(2 ** 32)), N)
        for key in ("a2", "a3", "a4", "u3"):
            given[key] = given[key] * 10.0 ** rng.uniform(-8, 2, given[key].shape[:1] + (1,) * (given[key].ndim - 1))
        guarded = optimize(program)
        guarded_ops += len(guards.clamps(guarded.fragment))
        assert_guards_invisible(guarded, optimize(program, guards=False), given, N, f"recipe {i}")
    assert guarded_ops > 20  # the sweep does exercise guards


def test_the_property_reports_a_guard_that_clamps_too_high(monkeypatch):
    """The planted guard of before issue 13 (2^-14 in every precision) changes fp32 results."""
    monkeypatch.setattr(guards, "FLOOR", 2.0 ** -14)
    with pytest.raises(AssertionError, match="fp32"):
        test_guards_invisible_on_a_fixed_sweep_with_short_vectors()


# the scenes of examples/scenes/ are the flagship's, but for each other example's own (named after it)
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
PAIRS = [(effect, scene) for effect in EXAMPLES for scene in SCENES
         if effect == FLAGSHIP or scene.stem == effect.stem]


def test_every_example_has_a_scene():
    assert {effect for effect, _ in PAIRS} == set(EXAMPLES) and len(EXAMPLES) >= 2


@pytest.mark.parametrize("effect_path, scene_path", PAIRS, ids=lambda p: p.stem)
def test_guards_invisible_on_every_example(effect_path, scene_path):
    effect = runpy.run_path(str(effect_path))["effect"]
    scene = load_scene(str(scene_path))
    guarded = build(effect, scene)
    unguarded = build(effect, scene, guards=False)
    compared = 0
    for batch in fragment_batches(guarded, 2000, seed=5):
        compared += assert_guards_invisible(guarded, unguarded, batch.given, batch.n, f"{effect_path.stem}/{batch.name}")
    assert compared > 1000


# ----- (b) the GGX spheres ----------------------------------------------------------------------------

LIGHT = np.array([0.5, 0.6, 1.0]) / np.linalg.norm([0.5, 0.6, 1.0])
VIEW = np.array([0.0, 0.0, 1.0])
ALBEDO, METALLIC = np.array([0.5, 0.0, 0.0]), 0.0  # LearnOpenGL's red spheres, dielectric
AMBIENT, LIGHT_COLOR = np.array([0.03, 0.03, 0.03]), np.array([4.0, 4.0, 4.0])


def sphere_normals() -> np.ndarray:
    """A 48x48 image of a unit sphere seen along +z, and 400 normals around the highlight (where
    n = h, 0 to 0.02 radians away), which pixels of an image this size would step over."""
    x, y = np.meshgrid(np.linspace(-0.98, 0.98, 48), np.linspace(-0.98, 0.98, 48))
    inside = x * x + y * y < 0.98 ** 2
    image = np.stack([x[inside], y[inside], np.sqrt(1 - x[inside] ** 2 - y[inside] ** 2)], axis=1)
    h = (LIGHT + VIEW) / np.linalg.norm(LIGHT + VIEW)
    u = np.cross(h, [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(h, u)
    rng = np.random.default_rng(0)
    angle = np.r_[0.0, rng.uniform(0, 0.02, 399)]
    phi = rng.uniform(0, 2 * math.pi, 400)
    near = (np.cos(angle)[:, None] * h + np.sin(angle)[:, None] * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * w))
    return np.concatenate([image, near])


def ggx_formula(n, v, l, roughness):
    """LearnOpenGL's Cook-Torrance GGX in NumPy, fp64, independent of the DSL."""
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    h = (v + l) / np.linalg.norm(v + l, axis=-1, keepdims=True)
    n_dot_v = np.maximum(n @ v, 0.0)
    n_dot_l = np.maximum(n @ l, 0.0)
    n_dot_h = np.maximum(n @ h, 0.0)
    a2 = roughness ** 4
    d = a2 / (math.pi * (n_dot_h ** 2 * (a2 - 1) + 1) ** 2)
    k = (roughness + 1) ** 2 / 8
    g = n_dot_v / (n_dot_v * (1 - k) + k) * n_dot_l / (n_dot_l * (1 - k) + k)
    f0 = 0.04 * (1 - METALLIC) + ALBEDO * METALLIC
    f = f0 + (1 - f0) * np.clip(1 - max(h @ v, 0.0), 0, 1) ** 5
    specular = f * (d * g / (4 * n_dot_v * n_dot_l + 1e-4))[:, None]
    diffuse = (1 - f) * (1 - METALLIC) * ALBEDO / math.pi
    lit = AMBIENT * ALBEDO + (diffuse + specular) * LIGHT_COLOR * n_dot_l[:, None]
    return (lit / (lit + 1)) ** (1 / 2.2)


def ggx_inputs(roughness: float) -> dict:
    normals = sphere_normals()
    k = len(normals)
    return {"normal_ws": normals, "view_ws": np.tile(VIEW * 5.0, (k, 1)), "light_ws": np.tile(LIGHT * 3.0, (k, 1)),
            "albedo": ALBEDO, "metallic": np.float64(METALLIC), "roughness": np.float64(roughness),
            "ambient": AMBIENT, "light_color": LIGHT_COLOR}


def _ggx(guarded: bool):
    effect = runpy.run_path(str(GGX))["effect"]
    return build(effect, load_scene(str(ROOT / "examples" / "scenes" / "ggx_spheres.toml")), guards=guarded)


@pytest.fixture(scope="module")
def ggx_program():
    return _ggx(True)


@pytest.fixture(scope="module")
def ggx_unguarded():
    return _ggx(False)


IMAGE = slice(0, -400)  # sphere_normals(): the image's pixels, then the highlight's neighbourhood
NEAR = slice(-400, None)


def ggx_colours(program, roughness, on_driver=True):
    given = ggx_inputs(roughness)
    inputs = prepare_inputs(program, "fragment", given)
    n = len(given["normal_ws"])
    colours = {p: evaluate(program.fragment, inputs, p, n=n)["color"][:, :3].astype(np.float64) for p in ("fp64", "fp32")}
    if on_driver:
        emitted = backends.get_backend("glsl").emit(program, spirv_counts=False)
        colours["glsl driver"] = np.asarray(DRIVERS["glsl"](emitted, inputs, n, set(), {}), dtype=np.float64)[:, :3]
    return colours, ggx_formula(given["normal_ws"], VIEW, LIGHT, roughness)


@pytest.mark.parametrize("roughness", [0.05, 0.08, 0.11, 0.14])
def test_ggx_spheres_keep_their_highlights(ggx_program, ggx_unguarded, roughness):
    assert any(n.op == "max" for n in ggx_program.fragment.nodes())  # D's denominator is guarded
    colours, want = ggx_colours(ggx_program, roughness)
    assert want[NEAR, 0].max() > 0.98 and colours["glsl driver"][NEAR, 0].max() > 0.98  # tone-mapped nearly white
    assert np.abs(colours["fp64"] - want).max() < 1e-12
    for run in ("fp32", "glsl driver"):
        assert np.abs(colours[run][IMAGE] - want[IMAGE]).max() < 2e-4, run
        # at n.h ~ 1, (n.h)^2 (a^2 - 1) + 1 cancels in fp32, with or without guards: 4e-4 at 0.05
        assert np.abs(colours[run][NEAR] - want[NEAR]).max() < 1e-3, run
    plain, _ = ggx_colours(ggx_unguarded, roughness, on_driver=False)
    spacing = np.spacing(np.abs(plain["fp32"]).astype(np.float32)).astype(np.float64)
    assert (np.abs(colours["fp32"] - plain["fp32"]) <= 2 * spacing).all()


def test_the_old_guard_takes_the_highlights_away(monkeypatch):
    """The planted guard of before issue 13, to show the test above can fail."""
    monkeypatch.setattr(guards, "FLOOR", 2.0 ** -14)
    program = _ggx(True)
    colours, want = ggx_colours(program, 0.05, on_driver=False)
    assert np.abs(colours["fp64"] - want).max() > 0.5


def test_a_host_derived_guard_at_its_degenerate_case_is_excused_and_only_there():
    """normalize(u) of a uniform is hoisted to the host (fp64): with |u|^2 below FLT_MIN the guard
    clamps and the batch is the degenerate case; with an ordinary u the comparison is made."""
    from dsl import Effect, normalize, vec2, vec4
    from dsl import vec3 as vec3_

    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec2), 0.0, 1.0))
        v.out("a1", v.attribute("a1", float))

    def fragment(f, scene):
        f.out("color", vec4(normalize(f.uniform("u", vec3_)) * f.varying("a1", float), 1.0))

    program = Effect("host_guard", vertex, fragment).trace()
    guarded, unguarded = optimize(program), optimize(program, guards=False)
    assert guarded.derived, "the normalize should be computed on the host"
    tiny = {"u": np.array([1e-25, 2e-25, -1e-25]), "a1": np.linspace(0.5, 1.5, 8)}
    assert host_clamped(guarded, tiny)
    assert assert_guards_invisible(guarded, unguarded, tiny, 8, "tiny") == 0
    ordinary = {"u": np.array([0.25, -0.5, 2.0]), "a1": np.linspace(0.5, 1.5, 8)}
    assert not host_clamped(guarded, ordinary)
    assert assert_guards_invisible(guarded, unguarded, ordinary, 8, "ordinary") > 0
