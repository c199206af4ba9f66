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
    ('colour = "red"\n', ["unknown key 'colour'", "accepted keys", "[settings]"]),
    ('space = "world"\n', ["unknown key 'space'", "[settings]"]),  # an effect's key outside [settings]
    ('[settings]\ncolour = "red"\n', ["[settings] unknown key 'colour'", "space", "weights.gloss"]),
    ('[settings]\nspace = "screen"\n', ["space = 'screen'", "'tangent'", "'world'"]),
    ('[settings]\nfront_facing_only = "yes"\n', ["front_facing_only", "true or false"]),
    ('[settings.weights]\nshiny = true\n', ["weights.shiny", "weights.gloss, weights.bump, weights.highpass"]),
    ('[settings.weights]\ngloss = 1\n', ["weights.gloss", "true or false"]),
    ('[settings]\nperturb = "off"\n[settings.weights]\ngloss = true\n', ["perturb = 'off'", "weights"]),
    ('[settings]\nnormal_source = "height_map"\n[settings.weights]\nhighpass = true\n',
     ["weights.highpass", "height_map"]),
    ('[constants]\nstrength = "big"\n', ["[constants] strength", "number"]),
    ('[constants]\nstrength = inf\n', ["[constants] strength", "finite"]),
    ('space = \n', ["not valid TOML"]),
])
def test_scene_errors_name_file_and_key(tmp_path, text, words, flagship):
    path = write(tmp_path, text)
    with pytest.raises(SceneError) as err:
        flagship.settings_for(load_scene(path))  # the generic keys are read, the effect's are checked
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
        if kind == "fragment" and "strength" in given and flagship.settings_for(scene).perturb != "off":
            # the comparison is not vacuous: these inputs see the perturbation
            flat = evaluate(stage, dict(given, strength=np.float64(0.0)), "fp64")["color"]
            assert not np.allclose(flat, expected["color"]), f"{scene.name}: the inputs do not see the perturbation"


@pytest.mark.parametrize("scene_path", SCENES, ids=lambda p: p.stem)
def test_scene_inputs_are_only_what_the_scene_needs(scene_path, flagship):
    program = build(flagship, load_scene(str(scene_path)))
    scene = flagship.settings_for(load_scene(str(scene_path)))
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


TONEMAP = """\
from dsl import Effect, Setting, texture, vec2, vec4

def vertex(v, scene):
    v.position(vec4(v.attribute("position", vec2), 0.0, 1.0))
    v.out("uv", v.attribute("uv", vec2))

def fragment(f, scene):
    hdr = texture(f.texture("hdr_buffer"), f.varying("uv", vec2)).rgb * f.uniform("exposure", float)
    mapped = hdr / (hdr + 1.0) if scene.tonemap == "reinhard" else hdr
    f.out("FragColor", vec4(mapped, 1.0))

effect = Effect("tonemap", vertex, fragment, settings={"tonemap": Setting("reinhard", ("reinhard", "none"))})
"""


def test_a_user_effect_works_without_a_scene_and_reads_its_own_settings(tmp_path, capsys):
    """Issue 11: no --scene fixes nothing for a user effect (not the flagship's threshold_deg), and a
    scene file carries the effect's own keys in [settings]; an unknown or ill-typed one is one line."""
    from shadeonce.cli import main

    effect = tmp_path / "tonemap.py"
    effect.write_text(TONEMAP)
    out = tmp_path / "out"
    assert main(["emit", str(effect), "--target", "wgsl,glsl", "--no-validate", "--out", str(out)]) == 0
    plain = (out / "tonemap.wgsl").read_text()
    assert "exposure" in plain and " / " in plain.split("fn fs_main", 1)[1]
    scene = tmp_path / "linear.toml"
    scene.write_text('[settings]\ntonemap = "none"\n[constants]\nexposure = 2.0\n')
    assert main(["emit", str(effect), "--scene", str(scene), "--target", "wgsl", "--no-validate",
                 "--no-cache", "--out", str(out)]) == 0
    linear = (out / "tonemap.linear.wgsl").read_text().split("fn fs_main", 1)[1]
    assert "exposure" not in linear and " / " not in linear
    savings_text = (out / "tonemap.linear.savings.txt").read_text()
    assert "tonemap = 'none'" in savings_text and "space" not in savings_text
    capsys.readouterr()
    for text, words in [('[settings]\ntonemap = "aces"\n', ["tonemap = 'aces'", "'reinhard', 'none'"]),
                        ('[settings]\nexposure = 1.0\n', ["unknown key 'exposure'", "accepted keys: tonemap"]),
                        ('tonemap = "none"\n', ["unknown key 'tonemap'", "[settings]"])]:
        scene.write_text(text)
        code = main(["emit", str(effect), "--scene", str(scene), "--target", "wgsl", "--no-validate",
                     "--no-cache", "--out", str(tmp_path / "bad")])
        err = capsys.readouterr().err
        assert code == 1 and len(err.splitlines()) == 1 and str(scene) in err, err
        for word in words:
            assert word in err, err
        assert not (tmp_path / "bad").exists()


def test_preshade_false_keeps_the_users_uniforms_and_the_result(flagship):
    """Issue 11: preshaders belong to the user. The uber scene moves 1 / cos(threshold) to the host
    as so_pre*; with preshade = false the shader reads threshold_deg itself, and the colour is the same."""
    from dsl import Scene
    from dsl.scene import scene_from_dict

    everything = flagship.uber_scene()
    kept = scene_from_dict({"name": "kept", "preshade": False, "settings": dict(everything.settings)}, "kept.toml")
    hoisted, own = build(flagship, everything), build(flagship, kept)
    assert hoisted.derived and not own.derived
    own_uniforms = {n.attr[1] for n in own.fragment.inputs if n.attr[0] == "uniform"}
    assert "threshold_deg" in own_uniforms and not any(u.startswith("so_pre") for u in own_uniforms)
    rng = np.random.default_rng(3)
    given = random_inputs(flagship.trace(everything).fragment.inputs, 64, rng)
    colours = []
    for program in (hoisted, own):
        user = {n.attr[1]: given[n.attr[1]] for n in user_inputs(program, "fragment")}
        colours.append(evaluate(program.fragment, prepare_inputs(program, "fragment", user), "fp64")["color"])
    np.testing.assert_allclose(colours[0], colours[1], rtol=1e-12, atol=1e-12)
    assert isinstance(kept, Scene) and not kept.preshade


# ----- every scene key is read: it changes what the effect computes, or it is refused ----------------

def _pool(program, kind: str, n: int, case: str) -> dict:
    """The same value for a name in every variant: drawn from its domain with a seed of its own."""
    import zlib

    from dsl.domain import random_value, input_domain

    from dsl.trace import in_trace_of

    out = {}
    for node in user_inputs(program, kind):
        name = node.attr[1]
        rng = np.random.default_rng(zlib.crc32(name.encode()))
        with in_trace_of(program):  # the domains the effect declared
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


# keys whose effect is invisible on ordinary inputs by design, and the inputs that show it; the
# generic keys that keep every colour by design (preshade, ranges) show in the program instead
SHOWN_BY = {"guards": "degenerate",  # a guard changes nothing finite: seen where the view has no length
            "range_reduction": "far",  # exact in fp64 and fp32: seen in fp16, with a light beyond its range
            "preshade": "program", "ranges": "program"}


def _variants():
    """(label, scene table, which inputs show it) for every accepted non-default value of every key:
    the flagship's own settings and the generic keys."""
    import runpy

    from conftest import FLAGSHIP

    declared = runpy.run_path(str(FLAGSHIP))["effect"].settings
    out = []
    for key, setting in declared.items():
        accepted = setting.choices if setting.choices is not None else (not setting.default,)
        out += [(f"{key}={value}", {"settings": {key: value}}, SHOWN_BY.get(key, "plain"))
                for value in accepted if value != setting.default]
    out += [("guards", {"guards": False}, SHOWN_BY["guards"]),
            ("preshade", {"preshade": False}, SHOWN_BY["preshade"]),
            ("ranges", {"ranges": {"threshold_deg": [0.0, 45.0]}}, SHOWN_BY["ranges"]),
            ("constants", {"constants": {"strength": 0.25}}, "plain")]
    return out


@pytest.mark.parametrize("label,table,case", _variants(), ids=[v[0] for v in _variants()])
def test_every_scene_key_changes_the_colour(flagship, label, table, case):
    """A key that is accepted and then ignored would leave the pipeline's colour (or, for a key that
    keeps every colour by design, the program) as it was."""
    from dsl import program_text
    from dsl.scene import scene_from_dict

    base_program = build(flagship, scene_from_dict({}, "base.toml"))
    changed_program = build(flagship, scene_from_dict(table, "variant.toml"))
    if case == "program":
        assert program_text(changed_program) != program_text(base_program), f"{label}: the program is the same"
        return
    base = _colour(base_program, case)
    changed = _colour(changed_program, case)
    same = np.isclose(changed, base, rtol=1e-9, atol=1e-12, equal_nan=True).all()
    assert not same, f"{label}: the colour is the default scene's"


REFUSED = [({"perturb": "off", "weights.gloss": True}, "weights"),
           ({"perturb": "off", "view_light": "tangential"}, "view_light"),
           ({"masking": "per_vertex", "space": "world"}, "masking"),
           ({"normalize": "per_vertex", "space": "world"}, "normalize"),
           ({"normal_source": "height_map", "weights.highpass": True}, "highpass")]


@pytest.mark.parametrize("table,word", REFUSED, ids=[w for _, w in REFUSED])
def test_impossible_combinations_are_refused(flagship, table, word):
    from dsl.scene import scene_from_dict

    with pytest.raises(SceneError) as err:
        flagship.settings_for(scene_from_dict({"settings": table}, "combo.toml"))
    assert str(err.value).startswith("combo.toml: ") and word in str(err.value)


def test_every_scene_key_is_covered(flagship):
    """Every generic key and every setting the flagship declares has a variant above (name names
    files only; settings holds the flagship's own keys)."""
    from dsl.scene import GENERIC_KEYS, scene_from_dict

    tables = [t for _, t, _ in _variants()]
    covered = {k for t in tables for k in t} | {k for t in tables for k in t.get("settings", {})}
    wanted = (set(GENERIC_KEYS) - {"name", "settings"}) | set(flagship.settings)
    assert wanted <= covered, wanted - covered
    named = build(flagship, scene_from_dict({"name": "dusk"}, "x.toml"))
    assert named.scene == "dusk"
