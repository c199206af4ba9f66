"""Tracing: what the DSL builds from Python operators, and how it reports a user's mistakes.

Every mistake must raise DSLError whose message starts with this file and the line where the
bad value was made, names the types involved and says what would have been accepted.
"""
from __future__ import annotations

import os
import sys

import numpy as np
import pytest

import dsl
from dsl import (DSLError, Effect, FragmentStage, VertexStage, abs_, dot, mat3, mat4, normalize, saturate, select,
                 texture, vec2, vec3, vec4)
from dsl.interp import evaluate
from dsl.ir import program_text, stage_text


def shown(path: str) -> str:
    """A path as DSLError shows it: relative to the working directory unless that climbs out."""
    rel = os.path.relpath(path)
    return path if rel.startswith("..") else rel


HERE = shown(os.path.abspath(__file__))


def line() -> int:
    """The line this is called from."""
    return sys._getframe(1).f_lineno


def fragment_inputs():
    f = FragmentStage()
    return f, {
        "v3": f.varying("v3", vec3), "v2": f.varying("v2", vec2), "v4": f.varying("v4", vec4),
        "s": f.uniform("s", float), "m4": f.uniform("m4", mat4), "m3": f.uniform("m3", mat3),
        "tex": f.texture("tex"),
    }


def assert_user_error(make, *words):
    """make() is a one-line lambda holding the mistake; the error must point at that line."""
    with pytest.raises(DSLError) as err:
        make()
    message = str(err.value)
    prefix = f"{HERE}:{make.__code__.co_firstlineno}: "
    assert message.startswith(prefix), f"{message!r} does not start with {prefix!r}"
    for word in words:
        assert word in message, f"{word!r} not in {message!r}"
    assert "\n" not in message
    return message


# ----- type and shape mistakes -------------------------------------------------------------------

def test_add_of_different_sizes():
    f, x = fragment_inputs()
    assert_user_error(lambda: x["v3"] + x["v2"], "add", "vec3, vec2", "accepted", "vectors of one size")


def test_dot_of_different_sizes():
    f, x = fragment_inputs()
    assert_user_error(lambda: dot(x["v3"], x["v4"]), "dot", "vec3, vec4", "same size")


def test_swizzle_past_the_end():
    f, x = fragment_inputs()
    assert_user_error(lambda: x["v3"].w, ".w", "3 components", "vec3")
    assert_user_error(lambda: x["v2"].rgb, ".rgb", "2 components", "vec2")
    assert_user_error(lambda: x["s"].y, ".y", "float")


def test_swizzle_mixing_letter_sets():
    f, x = fragment_inputs()
    assert_user_error(lambda: x["v3"].xg, ".xg", "mixes letter sets", "xyzw, rgba, stpq")


def test_swizzle_of_a_matrix():
    f, x = fragment_inputs()
    assert_user_error(lambda: x["m4"].xyz, "mat4")


def test_constructor_with_too_few_components():
    f, x = fragment_inputs()
    assert_user_error(lambda: vec4(x["v3"]), "vec4(vec3)", "4 components in all", "one scalar to repeat")
    assert_user_error(lambda: vec2(x["v3"]), "vec2(vec3)", "2 components")
    assert_user_error(lambda: vec3(x["v2"], x["v2"]), "vec3(vec2, vec2)")


def test_python_truth_of_a_traced_value():
    f, x = fragment_inputs()

    def effect_with_if():
        if x["s"] > 0.5: return x["v3"]  # noqa: E701 - the mistake and its line in one place

    message = assert_user_error(lambda: bool(x["v3"]), "vec3", "truth value", "select(cond, a, b)")
    assert "scene setting" in message
    with pytest.raises(DSLError) as err:
        effect_with_if()
    assert str(err.value).startswith(f"{HERE}:{effect_with_if.__code__.co_firstlineno + 1}: ")
    assert "bool" in str(err.value)


def test_normalize_of_a_float():
    f, x = fragment_inputs()
    assert_user_error(lambda: normalize(x["s"]), "normalize", "got float", "vec2, vec3 or vec4")


def test_texture_with_vec3_uv():
    f, x = fragment_inputs()
    assert_user_error(lambda: texture(x["tex"], x["v3"]), "texture2d, vec3", "texture2d, vec2")


def test_matrix_times_wrong_vector():
    f, x = fragment_inputs()
    assert_user_error(lambda: x["m4"] * x["v3"], "mat4, vec3", "(mat4, vec4) or (mat3, vec3)")
    assert_user_error(lambda: x["m3"] @ x["v4"], "mat3, vec4")


def test_not_a_shader_value():
    f, x = fragment_inputs()
    assert_user_error(lambda: x["v3"] + "one", "'one'", "str", "use a number or a traced value")


def test_mistake_in_an_effect_points_at_the_effect_line():
    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec3), 1.0))

    def fragment(f, scene):
        n = f.varying("n", vec3)
        f.out("color", vec4(n + f.varying("uv", vec2), 1.0))  # the bad line

    effect = Effect("bad", vertex, fragment)
    with pytest.raises(DSLError) as err:
        effect.trace()
    assert str(err.value).startswith(f"{HERE}:{fragment.__code__.co_firstlineno + 2}: add: operands (vec3, vec2)")


# ----- stage interface mistakes -------------------------------------------------------------------

def writes(**varyings):
    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec3), 1.0))
        for name, value_type in varyings.items():
            v.out(name, v.attribute("a_" + name, value_type))
    return vertex


def test_varying_read_but_not_written():
    where = {}

    def fragment(f, scene):
        tint = f.varying("tint", vec3); where["line"] = line()  # noqa: E702
        f.out("color", vec4(tint, 1.0))

    with pytest.raises(DSLError) as err:
        Effect("e", writes(uv=vec2), fragment).trace()
    message = str(err.value)
    assert message.startswith(f"{HERE}:{where['line']}: ")
    assert "reads varying tint" in message and "does not write" in message and "written: uv" in message


def test_varying_type_mismatch_between_stages():
    where = {}

    def fragment(f, scene):
        uv = f.varying("uv", vec3); where["line"] = line()  # noqa: E702
        f.out("color", vec4(uv, 1.0))

    with pytest.raises(DSLError) as err:
        Effect("e", writes(uv=vec2), fragment).trace()
    message = str(err.value)
    assert message.startswith(f"{HERE}:{where['line']}: ")
    assert "varying uv is read as vec3 but written as vec2" in message


def test_duplicate_output():
    f, x = fragment_inputs()
    f.out("color", x["v4"])
    assert_user_error(lambda: f.out("color", x["v4"]), "output color is written twice")


def test_duplicate_varying_output():
    v = VertexStage()
    uv = v.attribute("uv", vec2)
    v.out("uv", uv)
    assert_user_error(lambda: v.out("uv", uv), "vertex output uv is written twice")


def test_fragment_output_must_be_a_float_vector():
    f, x = fragment_inputs()
    assert_user_error(lambda: f.out("color", x["v3"].x > 0.0), "must be a float, vec2, vec3 or vec4", "got bool")


@pytest.mark.parametrize("name", ["so_secret", "class", "lambda", "2d", "has space", "_x", ""])
def test_bad_input_names(name):
    f = FragmentStage()
    assert_user_error(lambda: f.uniform(name, float), repr(name), "not a Python keyword", "'so_'")


def test_same_name_two_ways():
    f = FragmentStage()
    f.varying("uv", vec2)
    assert_user_error(lambda: f.uniform("uv", vec3), "uv is declared as varying vec2 and again as uniform vec3")


def test_redeclaring_an_input_the_same_way_is_the_same_input():
    f = FragmentStage()
    assert f.varying("uv", vec2).node is f.varying("uv", vec2).node
    assert len(f.stage().inputs) == 1


# ----- what tracing builds ----------------------------------------------------------------------

def run(value, **inputs):
    """Evaluate one traced vec4 in fp64 as the output of a stage reading `inputs`."""
    f = FragmentStage()
    for name, array in inputs.items():  # the same declaration gives the same (hash-consed) input
        if array.ndim == 2:
            f.varying(name, (None, float, vec2, vec3, vec4)[array.shape[1]])
        else:
            f.uniform(name, float)
    f.out("color", value)
    stage = f.stage()
    given = {n.attr[1]: inputs[n.attr[1]] for n in stage.inputs}
    return evaluate(stage, given, "fp64")["color"]


@pytest.fixture
def a4():
    f = FragmentStage()
    return f.varying("a", vec4)


A = np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0]])


@pytest.mark.parametrize("swizzle, indices", [
    ("xyz", (0, 1, 2)), ("rgb", (0, 1, 2)), ("zyx", (2, 1, 0)), ("xxxx", (0, 0, 0, 0)), ("stp", (0, 1, 2)),
    ("wzyx", (3, 2, 1, 0)), ("ba", (2, 3)), ("q", (3,)), ("yy", (1, 1)),
])
def test_swizzle_spellings(a4, swizzle, indices):
    value = getattr(a4, swizzle)
    assert value.node.op == "swizzle" and value.node.attr == indices
    assert value.type.name == ("float", "vec2", "vec3", "vec4")[len(indices) - 1]
    padded = vec4(value, *([0.0] * (4 - len(indices)))) if len(indices) < 4 else value
    assert np.array_equal(run(padded, a=A)[:, :len(indices)], A[:, list(indices)])


def test_whole_swizzle_and_index(a4):
    assert a4.xyzw.node.attr == (0, 1, 2, 3)
    assert a4[2].node is a4.z.node  # hash-consed: the same swizzle
    assert a4.rgba.node is a4.xyzw.node


def test_scalar_swizzle_splats():
    f = FragmentStage()
    s = f.uniform("s", float)
    assert s.x.node is s.node
    assert s.xxxx.type.name == "vec4"
    assert np.array_equal(run(s.xxxx, s=np.array(2.5)), [[2.5] * 4])


def test_broadcasting(a4):
    assert (a4 + 1.0).type.name == "vec4"
    assert (2.0 * a4.xyz).type.name == "vec3"
    assert (a4.xy - a4.x).type.name == "vec2"
    assert (a4.xyz < 0.5).type.name == "bvec3"
    assert (a4.x >= a4.y).type.name == "bool"
    assert select(a4.xyz > 2.5, a4.xyz, 0.0).type.name == "vec3"
    got = run(vec4(a4.xyz * 2.0 - a4.w, 1.0 / a4.x), a=A)
    assert np.allclose(got, np.column_stack([A[:, :3] * 2 - A[:, 3:], 1 / A[:, 0]]))
    got = run(vec4(select(a4.xyz > 2.5, a4.xyz, -1.0), 0.0), a=A)
    assert np.array_equal(got[:, :3], np.where(A[:, :3] > 2.5, A[:, :3], -1.0))


def test_constructors(a4):
    assert vec4(a4.xyz, 1.0).node.op == "construct"
    assert vec4(a4.xyz, 1.0).type.name == "vec4"
    half = vec3(0.5).node
    assert half.op == "construct" and len(half.args) == 3 and half.args[0] is half.args[1] is half.args[2]
    assert half.args[0].is_const and half.args[0].attr == (0.5,)
    assert vec2(a4.x).node.args == (a4.x.node, a4.x.node)
    assert vec3(a4.xyz).node is a4.xyz.node  # one part of the right size is itself
    got = run(vec4(a4.zw, vec2(a4.x, 9.0)), a=A)
    assert np.array_equal(got, np.column_stack([A[:, 2], A[:, 3], A[:, 0], np.full(2, 9.0)]))
    assert np.array_equal(run(vec4(a4.xyz, 1.0), a=A), np.column_stack([A[:, :3], np.ones(2)]))


def test_builtins_have_their_types(a4):
    assert dot(a4, a4).type.name == "float"
    assert normalize(a4.xyz).type.name == "vec3"
    assert saturate(a4.xy).type.name == "vec2"
    assert abs_(a4.x).type.name == "float"
    assert abs(a4).node.op == "abs"
    assert (-a4).node.op == "neg"


def test_hash_consing_shares_equal_expressions():
    def trace_once():
        f = FragmentStage()
        n = f.varying("n", vec3)
        light = f.uniform("light", vec3)
        return saturate(dot(normalize(n), light)) * 2.0 + 1.0

    first, second = trace_once(), trace_once()
    assert first.node is second.node
    assert first.node.args[0].args[0] is second.node.args[0].args[0]
    f = FragmentStage()
    n = f.varying("n", vec3)
    assert (n + 1.0).node is not (n + 2.0).node
    assert (n * 1.0).node is not (1.0 * n).node  # operand order is part of identity


def test_constants_keep_zero_signs_apart():
    f = FragmentStage()
    n = f.varying("n", vec3)
    assert (n * 0.0).node is not (n * -0.0).node


def test_ir_text_form_is_stable():
    def trace_once():
        f = FragmentStage()
        n = f.varying("n", vec3)
        s = f.uniform("s", float)
        f.out("color", vec4(normalize(n).zyx * s, dot(n, n)))
        return f.stage()

    text = stage_text(trace_once())
    assert text == stage_text(trace_once())
    assert text == (
        "stage fragment\n"
        "  in varying n: vec3\n"
        "  in uniform s: float\n"
        "  %0: vec3 = normalize n\n"
        "  %1: vec3 = swizzle .zyx %0\n"
        "  %2: vec3 = mul %1, s\n"
        "  %3: float = dot n, n\n"
        "  %4: vec4 = construct %2, %3\n"
        "  out color color = %4\n"
    )


def test_ir_text_with_locations_names_this_file():
    f = FragmentStage()
    n = f.varying("n", vec3)
    made = line(); f.out("color", vec4(abs_(n) - 0.25, 1.0))  # noqa: E702
    text = stage_text(f.stage(), with_locations=True)
    assert f"= abs n    # {HERE}:{made}\n" in text


def test_flagship_traces_to_a_valid_program(flagship):
    program = flagship.trace(flagship.default_scene)
    dsl.validate(program)
    text = program_text(program)
    assert text.startswith("program view_dependent_bump scene default\nstage vertex\n")
    assert "in uniform threshold_deg: float" in text  # tracing alone does not specialize
    assert program_text(flagship.trace(flagship.default_scene)) == text
