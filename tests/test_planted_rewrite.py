"""The rewrite rules (dsl/passes/simplify.py, fold.py, rewrite.py) on operands of either sign.

dsl/fuzz.py's recipes draw inputs of mixed sign but constant axes of one sign only, so a rule
that drops the sign of a negated axis (dot(x, (0, -1, 0)) -> x.y) or applies an identity that
holds only for x >= 0 (|a * b| -> a * b) goes unseen there. Here random expressions are built
from operands that are negative, positive and mixed per sample, and from constants that are
signed axis vectors, signed splats and mixed vectors; simplify and the whole optimizer (guards
off: they are measured elsewhere) must keep every fp64 result where the original is finite.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dsl
from dsl import (Effect, abs_, clamp, cos, dot, max_, min_, mix, normalize, saturate, select, sin, vec3, vec4)
from dsl.host import prepare_inputs, user_input_names
from dsl.interp import evaluate
from dsl.ir import validate
from dsl.passes import fold, optimize, simplify

N = 48
AXES = [tuple(float(s) if i == k else 0.0 for i in range(3)) for k in range(3) for s in (1.0, -1.0, 2.0, -0.5)]
SPLATS = [0.0, 1.0, -1.0, 0.5, -0.5, 2.0, -2.0, -0.0]
MIXED = [(1.0, -1.0, 0.0), (-1.0, 0.0, 1.0), (0.0, -2.0, 0.0), (-1.0, -1.0, -1.0), (0.25, -0.75, 3.0)]
CONSTANTS = AXES + [(s, s, s) for s in SPLATS] + MIXED


def _operands(f):
    """vec3 varyings of each sign pattern: all negative, all positive, mixed per component and per sample."""
    return [f.varying(name, vec3) for name in ("neg", "pos", "mixed", "other")]


def _given(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    mixed = rng.uniform(-2, 2, (N, 3))
    mixed[:N // 4] = np.abs(mixed[:N // 4])  # some samples all positive, some all negative
    mixed[N // 4:N // 2] = -np.abs(mixed[N // 4:N // 2])
    return {"neg": -rng.uniform(0.1, 2, (N, 3)), "pos": rng.uniform(0.1, 2, (N, 3)), "mixed": mixed,
            "other": rng.uniform(-2, 2, (N, 3))}


UNARY = [lambda x: -x, abs_, saturate, normalize, sin, cos, lambda x: x.zyx, lambda x: vec3(x.x, -x.y, x.z),
         lambda x: vec3(dot(x, x), x.y, 0.0)]
BINARY = [lambda a, b: a + b, lambda a, b: a - b, lambda a, b: a * b, lambda a, b: a / b, min_, max_,
          lambda a, b: vec3(dot(a, b)), lambda a, b: select(a > b, a, b), lambda a, b: mix(a, b, 0.25),
          lambda a, b: clamp(a, -1.0, b)]

Step = st.tuples(st.integers(0, 3), st.integers(0, 2 ** 16), st.integers(0, 2 ** 16), st.integers(0, 2 ** 16))
Recipe = st.lists(Step, min_size=1, max_size=12)


def _effect(recipe) -> Effect:
    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec3), 1.0))
        for name in ("neg", "pos", "mixed", "other"):
            v.out(name, v.attribute("attr_" + name, vec3))

    def fragment(f, scene):
        values = _operands(f)
        for kind, p0, p1, p2 in recipe:
            a = values[p0 % len(values)]
            c = CONSTANTS[p2 % len(CONSTANTS)]
            b = vec3(*c) if kind in (1, 3) else values[p2 % len(values)]
            if kind == 0:
                value = UNARY[p1 % len(UNARY)](a)
            else:
                first, second = (a, b) if (p1 // len(BINARY)) % 2 else (b, a)
                value = BINARY[p1 % len(BINARY)](first, second)
            values.append(value)
        f.out("color", vec4(values[-1], 1.0))

    return Effect("signed", vertex, fragment)


def _check(recipe, seed: int) -> None:
    program = _effect(recipe).trace(dsl.Scene(name="signed", constants=()))
    given = _given(seed)
    want = evaluate(program.fragment, given, "fp64")["color"]
    finite = np.isfinite(want).all(axis=1)
    for label, transformed in (("simplify", simplify(fold(program))), ("optimize", optimize(program, guards=False))):
        validate(transformed)
        names = user_input_names(transformed, "fragment")  # what specialization and DCE left
        inputs = prepare_inputs(transformed, "fragment", {k: given[k] for k in names})
        got = evaluate(transformed.fragment, inputs, "fp64", n=N)["color"]
        close = np.isclose(got[finite], want[finite], rtol=1e-9, atol=1e-9)
        assert close.all(), (f"{label} changed the result: {got[finite][~close.all(axis=1)][:3]} instead of "
                             f"{want[finite][~close.all(axis=1)][:3]}\n{dsl.program_text(program)}\n--- after ---\n"
                             f"{dsl.program_text(transformed)}")


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(recipe=Recipe, seed=st.integers(0, 2 ** 16))
def test_rewrite_rules_keep_results_on_signed_operands(recipe, seed):
    _check(recipe, seed)


@pytest.mark.parametrize("axis", range(len(AXES)), ids=lambda i: "(" + ",".join(f"{x:g}" for x in AXES[i]) + ")")
def test_rewrite_dot_with_every_signed_axis(axis):
    """dot(x, e) and dot(e, x) for every axis of either sign and length: a component, scaled."""
    for operand in range(4):
        _check([(1, operand, 6, axis), (1, operand, 6 + len(BINARY), axis)], seed=axis)


@pytest.mark.parametrize("operand", range(4), ids=["negative", "positive", "mixed", "other"])
def test_rewrite_abs_and_saturate_of_products_and_sums(operand):
    """|a * b|, |a + b|, saturate(a - b) and max(a, 0) on negative and mixed operands."""
    for p1 in (2, 0, 1):  # mul, add, sub of two varyings, then abs and saturate of the result
        _check([(2, operand, p1, operand + 1), (0, 4, 1, 0)], seed=operand)
        _check([(2, operand, p1, operand + 1), (0, 4, 2, 0)], seed=operand)
    _check([(3, operand, 5, len(AXES))], seed=operand)  # max(a, 0.0 splat)


REPRESENTATIVE = [CONSTANTS.index(c) for c in ((0.0, -1.0, 0.0), (2.0, 0.0, 0.0), (-0.5, -0.5, -0.5),
                                                 (2.0, 2.0, 2.0), (0.0, 0.0, 0.0), (0.25, -0.75, 3.0))]


@pytest.mark.parametrize("binary", range(len(BINARY)))
def test_rewrite_every_binary_form_with_signed_constants_on_either_side(binary):
    for c in REPRESENTATIVE:
        for order in (0, len(BINARY)):  # the constant first, then second
            for operand in range(4):
                _check([(1, operand, binary + order, c)], seed=binary)


@pytest.mark.parametrize("unary", range(len(UNARY)))
def test_rewrite_every_unary_form_of_every_other_form(unary):
    """u(v(x)) and u(a op b): a rule for u that looks through its operand (-(a - b) -> b - a,
    saturate(sin x) -> sin x only if sin were non-negative) meets every operand form."""
    for operand in range(4):
        for inner in range(len(UNARY)):
            _check([(0, operand, inner, 0), (0, 4, unary, 0)], seed=unary)
        for binary in range(len(BINARY)):
            _check([(2, operand, binary, operand + 1), (0, 4, unary, 0)], seed=unary)
