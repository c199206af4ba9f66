"""Input domains are declared by the effect (a kind and/or a range), narrowed by a scene's
[ranges], and never read from an input's name; check, stability and the guards use them."""
from __future__ import annotations

import numpy as np
import pytest

from dsl import DSLError, Effect, Scene, SceneError, mat4, texture, vec2, vec3, vec4
from dsl.domain import input_domain
from dsl.host import user_inputs
from dsl.passes.guards import find_guards
from dsl.pipeline import build
from dsl.trace import in_trace_of
from shadeonce.samples import fragment_batches
from shadeonce.testing import assert_backends_agree


def pass_through(uv_kind=None, name="coord"):
    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec2), 0.0, 1.0))
        v.out(name, v.attribute("uv", vec2))

    def fragment(f, scene):
        coord = f.varying(name, vec2) if uv_kind is None else f.varying(name, vec2, kind=uv_kind)
        f.out("color", texture(f.texture("image"), coord) * f.uniform("gain", float, range=(0.0, 2.0)))

    return Effect("pass_through", vertex, fragment)


def fragment_domain(program, name):
    node = next(n for n in program.fragment.inputs if n.attr[1] == name)
    with in_trace_of(program):
        return input_domain(node)


def test_a_domain_comes_from_the_declaration_never_from_the_name():
    named_uv = build(pass_through(name="uv"), Scene())
    assert fragment_domain(named_uv, "uv").typical == (-10.0, 10.0)  # the type's default, whatever its name
    declared = build(pass_through(uv_kind="texcoord"), Scene())
    assert fragment_domain(declared, "coord").typical == (0.0, 1.0)
    assert fragment_domain(declared, "gain").range() == (0.0, 2.0)
    assert fragment_domain(declared, "image").range() == (0.0, 1.0)  # a texture: its role's default
    for batch in fragment_batches(declared, 2000, seed=1):
        if batch.name.startswith("random"):
            assert 0.0 <= batch.given["coord"].min() and batch.given["coord"].max() <= 1.0
        assert 0.0 <= np.min(batch.given["gain"]) and np.max(batch.given["gain"]) <= 2.0


def test_a_pass_through_fetch_through_any_varying_name_passes_check():
    report = assert_backends_agree(pass_through(uv_kind="texcoord"), Scene(), samples=2048,
                                   targets=["glsl", "wgsl", "arb"])
    assert set(report["targets"]) == {"glsl", "wgsl", "arb"}


@pytest.mark.parametrize("declare, words", [
    (lambda f: f.uniform("tint", vec4, kind="shiny"), ["uniform tint", "kind='shiny'", "'colour'", "'texcoord'"]),
    (lambda f: f.uniform("m", mat4, kind="colour"), ["kind='colour' is for float, vec3, vec4, not mat4"]),
    (lambda f: f.uniform("gain", float, range=(2.0, 1.0)), ["range=(2.0, 1.0)", "low <= high"]),
    (lambda f: f.uniform("tint", vec3, kind="colour", range=(0.0, 2.0)), ["leaves kind='colour'"]),
    (lambda f: (f.uniform("gain", float, range=(0.0, 1.0)), f.uniform("gain", float, range=(0.0, 2.0))),
     ["declared with another domain"]),
])
def test_a_bad_declaration_is_one_line_naming_the_effect_line(declare, words):
    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec2), 0.0, 1.0))

    def fragment(f, scene):
        declare(f)
        f.out("color", vec4(1.0, 1.0, 1.0, 1.0))

    with pytest.raises(DSLError) as err:
        Effect("bad", vertex, fragment).trace(Scene())
    message = str(err.value)
    assert "\n" not in message and message.split(":", 1)[0].endswith("test_domains.py"), message
    for word in words:
        assert word in message, message


def test_scene_ranges_narrow_the_domain_and_the_guards_follow(flagship):
    wide = Scene(name="wide", source="wide.toml")
    narrow = Scene(name="narrow", ranges=(("threshold_deg", (0.0, 45.0)),), source="narrow.toml")
    wide_guards = [g.op for g in find_guards(flagship.trace(wide))]
    narrow_guards = [g.op for g in find_guards(flagship.trace(narrow))]
    # SCALE divides by cos(threshold): a denominator near 0 only when the threshold nears 90 degrees
    assert "div" in wide_guards and "div" not in narrow_guards
    assert fragment_domain(flagship.trace(narrow), "threshold_deg").range() == (0.0, 45.0)
    program = build(flagship, narrow)
    for batch in fragment_batches(program, 500, seed=2):
        assert 0.0 <= np.min(batch.given["threshold_deg"]) <= np.max(batch.given["threshold_deg"]) <= 45.0
    with pytest.raises(SceneError, match=r"wider.toml: \[ranges\] threshold_deg: \[0.0, 120.0\] must narrow "
                                         r"the declared range \[0.0, 90.0\]"):
        flagship.trace(Scene(ranges=(("threshold_deg", (0.0, 120.0)),), source="wider.toml"))
    with pytest.raises(SceneError, match=r"typo.toml: \[ranges\] strenght: the effect has no input strenght"):
        flagship.trace(Scene(ranges=(("strenght", (0.0, 1.0)),), source="typo.toml"))


def test_scene_ranges_are_read_from_the_file(tmp_path):
    from dsl import load_scene

    path = tmp_path / "s.toml"
    path.write_text('[ranges]\nstrength = [0, 2]\n')
    assert load_scene(str(path)).ranges == (("strength", (0.0, 2.0)),)
    path.write_text('[ranges]\nstrength = [2, 0]\n')
    with pytest.raises(SceneError, match=r"s.toml: \[ranges\] strength = \[2, 0\]: accepted is \[low, high\]"):
        load_scene(str(path))


def test_the_flagship_declares_what_the_guards_rely_on(flagship):
    program = flagship.trace(flagship.default_scene)
    with in_trace_of(program):
        domains = {n.attr[1]: input_domain(n) for n in user_inputs(program, "vertex")}
    assert domains["normal"].unit == (0, 1, 2) and domains["tangent"].handedness
    assert domains["model"].invertible and domains["model"].affine
    assert domains["view_proj"].invertible and not domains["view_proj"].affine
