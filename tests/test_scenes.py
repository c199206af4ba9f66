"""Scenes: the file format's errors, and specialization keeping what every example scene computes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dsl import SceneError, load_scene
from dsl.host import prepare_inputs, user_inputs
from dsl.interp import evaluate
from dsl.pipeline import build

SCENES = sorted((Path(__file__).resolve().parent.parent / "examples" / "scenes").glob("*.toml"))


def write(tmp_path, text: str) -> str:
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("text, words", [
    ('colour = "red"\n', ["unknown key 'colour'", "accepted keys"]),
    ('space = "screen"\n', ["space = 'screen'", "'tangent'", "'world'"]),
    ('front_facing_only = "yes"\n', ["front_facing_only", "true or false"]),
    ('[weights]\nshiny = true\n', ["weights.shiny", "gloss, bump, highpass"]),
    ('[weights]\ngloss = 1\n', ["weights.gloss", "true or false"]),
    ('perturb = "off"\n[weights]\ngloss = true\n', ["perturb = 'off'", "weights"]),
    ('normal_source = "height_map"\n[weights]\nhighpass = true\n', ["weights.highpass", "height_map"]),
    ('[constants]\nstrength = "big"\n', ["[constants] strength", "number"]),
    ('[constants]\nstrength = inf\n', ["[constants] strength", "finite"]),
    ('space = \n', ["not valid TOML"]),
])
def test_scene_errors_name_file_and_key(tmp_path, text, words):
    path = write(tmp_path, text)
    with pytest.raises(SceneError) as err:
        load_scene(path)
    message = str(err.value)
    assert message.startswith(path + ":") and "\n" not in message
    for word in words:
        assert word in message, message


def test_constant_for_unknown_uniform_is_an_error(tmp_path, flagship):
    path = write(tmp_path, '[constants]\nstrenght = 1.0\n')
    with pytest.raises(SceneError, match=r"strenght: the effect has no uniform strenght; its uniforms: .*strength"):
        build(flagship, load_scene(path))


def test_constant_of_wrong_size_is_an_error(tmp_path, flagship):
    path = write(tmp_path, '[constants]\nambient = [0.1, 0.2]\n')
    with pytest.raises(SceneError, match=r"ambient: uniform ambient is a vec3, which takes an array of 3 numbers"):
        build(flagship, load_scene(path))


def test_missing_scene_file(tmp_path):
    with pytest.raises(SceneError, match="no such scene file"):
        load_scene(str(tmp_path / "nope.toml"))


def random_inputs(nodes, n: int, rng) -> dict:
    """Inputs for a stage: unit-ish vectors, textures in [0, 1], uniforms of their shapes."""
    values = {}
    for node in nodes:
        role, name = node.attr
        t = node.type
        if t.is_texture:
            values[name] = rng.uniform(0, 1, (8, 8, 4))
        elif name == "uv":  # 2x2 quads one texel of the 8x8 maps apart: level of detail 0, so a bias reaches coarser levels
            corner = np.repeat(rng.uniform(0, 1, (n // 4, 2)), 4, axis=0)
            values[name] = corner + np.tile([[0, 0], [1, 0], [0, 1], [1, 1]], (n // 4, 1)) / 8.0
        elif role in ("varying", "attribute"):
            values[name] = rng.normal(size=(n, t.size))
        elif name == "threshold_deg":
            values[name] = np.float64(rng.uniform(0, 80))
        elif t.is_matrix:
            values[name] = rng.normal(size=t.shape) + 2 * np.eye(t.shape[0])
        elif t.size == 1:
            values[name] = np.float64(rng.uniform(0.2, 2))
        else:
            values[name] = rng.uniform(0.1, 1, t.shape)
    return values


@pytest.mark.parametrize("scene_path", SCENES, ids=lambda p: p.stem)
def test_specialized_scene_computes_what_the_unspecialized_trace_does(scene_path, flagship):
    """Folding the scene's constants, preshading and dropping dead code change nothing computed."""
    scene = load_scene(str(scene_path))
    general = flagship.trace(scene)  # constants still uniforms
    special = build(flagship, scene, check=True)
    rng = np.random.default_rng(7)
    constants = scene.constant_map
    for kind in ("vertex", "fragment"):
        stage = general.stage(kind)
        given = random_inputs(stage.inputs, 64, rng)
        given.update({k: np.asarray(v, dtype=np.float64) for k, v in constants.items() if k in given})
        expected = evaluate(stage, given, "fp64")
        user = {n.attr[1]: given[n.attr[1]] for n in user_inputs(special, kind)}
        got = evaluate(special.stage(kind), prepare_inputs(special, kind, user), "fp64")
        for out in special.stage(kind).outputs:
            np.testing.assert_allclose(got[out.name], expected[out.name], rtol=1e-9, atol=1e-9,
                                       err_msg=f"{scene.name} {kind} {out.name}")
        if kind == "fragment" and "strength" in given and scene.perturb != "off":
            # the comparison is not vacuous: these inputs see the perturbation
            flat = evaluate(stage, dict(given, strength=np.float64(0.0)), "fp64")["color"]
            assert not np.allclose(flat, expected["color"]), f"{scene.name}: the inputs do not see the perturbation"


@pytest.mark.parametrize("scene_path", SCENES, ids=lambda p: p.stem)
def test_scene_inputs_are_only_what_the_scene_needs(scene_path, flagship):
    scene = load_scene(str(scene_path))
    program = build(flagship, scene)
    fragment = {n.attr[1] for n in user_inputs(program, "fragment")}
    assert ("gloss_map" in fragment) == scene.weights.gloss
    assert ("height_map" in fragment) == (scene.normal_source == "height_map")
    assert ("normal_map" in fragment) == (scene.normal_source == "normal_map")
    assert ("view_ts" in fragment or "view_ws" in fragment) == (scene.perturb == "per_pixel")
    for name in scene.constant_map:
        assert name not in fragment
    vertex_outputs = {o.name for o in program.vertex.outputs}
    fragment_varyings = {n.attr[1] for n in program.fragment.inputs_of("varying")}
    assert vertex_outputs - {"position"} == fragment_varyings


# ----- every scene key is read: it changes what the effect computes, or it is refused ----------------

def _pool(program, kind: str, n: int, case: str) -> dict:
    """The same value for a name in every variant: drawn from its domain with a seed of its own."""
    import zlib

    from dsl.domain import random_value, input_domain

    out = {}
    for node in user_inputs(program, kind):
        name = node.attr[1]
        rng = np.random.default_rng(zlib.crc32(name.encode()))
        out[name] = random_value(input_domain(node), n, rng, max_length=10.0)
        if name == "strength":
            out[name] = np.float64(1.5)
    if case == "degenerate" and kind == "vertex":  # every vertex exactly where the eye is: views of length zero
        out["position"] = np.zeros((n, 3))
        out["eye_pos"] = out["model"][:3, 3].copy()  # model * (0, 0, 0, 1), with no rounding
    if case == "far" and kind == "vertex":  # a point light 100 km up: beyond half precision's range
        out["light_pos"] = np.array([3e4, -2e4, 1e5, 1.0])
    return out


def _colour(program, case: str = "plain", n: int = 64) -> np.ndarray:
    """Vertex stage on 2n vertices, each fragment halfway between vertex i and i + n (as a
    rasterizer interpolates), then the fragment stage: the colour the whole pipeline computes,
    in fp64 (case "far": the fragment stage in fp16, as a half-precision shader runs it)."""
    vertex_given = _pool(program, "vertex", 2 * n, case)
    varyings = evaluate(program.vertex, prepare_inputs(program, "vertex", vertex_given), "fp64")
    fragment_given = _pool(program, "fragment", n, case)
    for name, values in varyings.items():
        if name != "position":
            mid = 0.5 * (values[:n] + values[n:])
            fragment_given[name] = mid[:, 0] if mid.shape[1] == 1 else mid
    fragment_given = {k: fragment_given[k] for k in (node.attr[1] for node in user_inputs(program, "fragment"))}
    precision = "fp16" if case == "far" else "fp64"
    with np.errstate(all="ignore"):
        colour = evaluate(program.fragment, prepare_inputs(program, "fragment", fragment_given), precision)["color"]
    return colour.astype(np.float64)


# keys whose effect is invisible on ordinary inputs by design, and the inputs that show it
SHOWN_BY = {"guards": "degenerate",  # a guard changes nothing finite: seen where the view has no length
            "range_reduction": "far"}  # exact in fp64 and fp32: seen in fp16, with a light beyond its range


def _variants():
    """(label, scene table, which inputs show it) for every accepted non-default value of every key."""
    from dsl.scene import CHOICES, DEFAULT, WEIGHTS

    out = []
    for key, accepted in CHOICES.items():
        out += [(f"{key}={value}", {key: value}, SHOWN_BY.get(key, "plain"))
                for value in accepted if value != getattr(DEFAULT, key)]
    out += [(f"weights.{w}", {"weights": {w: True}}, "plain") for w in WEIGHTS]
    out += [("front_facing_only", {"front_facing_only": True}, "plain"),
            ("guards", {"guards": False}, SHOWN_BY["guards"]),
            ("constants", {"constants": {"strength": 0.25}}, "plain")]
    return out


@pytest.mark.parametrize("label,table,case", _variants(), ids=[v[0] for v in _variants()])
def test_every_scene_key_changes_the_colour(flagship, label, table, case):
    """A key that is accepted and then ignored would leave the pipeline's colour as it was."""
    from dsl.scene import scene_from_dict

    base = _colour(build(flagship, scene_from_dict({}, "base.toml")), case)
    changed = _colour(build(flagship, scene_from_dict(table, "variant.toml")), case)
    same = np.isclose(changed, base, rtol=1e-9, atol=1e-12, equal_nan=True).all()
    assert not same, f"{label}: the colour is the default scene's"


REFUSED = [({"perturb": "off", "weights": {"gloss": True}}, "weights"),
           ({"perturb": "off", "view_light": "tangential"}, "view_light"),
           ({"masking": "per_vertex", "space": "world"}, "masking"),
           ({"normalize": "per_vertex", "space": "world"}, "normalize"),
           ({"normal_source": "height_map", "weights": {"highpass": True}}, "highpass")]


@pytest.mark.parametrize("table,word", REFUSED, ids=[w for _, w in REFUSED])
def test_impossible_combinations_are_refused(table, word):
    from dsl.scene import scene_from_dict

    with pytest.raises(SceneError) as err:
        scene_from_dict(table, "combo.toml")
    assert str(err.value).startswith("combo.toml: ") and word in str(err.value)


def test_every_scene_key_is_covered(flagship):
    """Every field of Scene has a variant above (name names files only; source is where it came from)."""
    from dsl.scene import scene_fields, scene_from_dict

    tables = [t for _, t, _ in _variants()] + [t for t, _ in REFUSED]
    covered = {k for t in tables for k in t}
    assert set(scene_fields()) - {"name", "source"} <= covered, set(scene_fields()) - covered
    named = build(flagship, scene_from_dict({"name": "dusk"}, "x.toml"))
    assert named.scene == "dusk"
