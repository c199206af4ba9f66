"""Constants and constant matrices in every dialect, against the interpreter, not only goldens.

A scene that fixes a matrix uniform makes it a constant matrix in the IR (column-major, as the
interpreter stores it); each writer spells it its own way (GLSL and WGSL by columns, HLSL's
float3x3(...) by rows, ARB as rows of DP3/DP4 operands). A writer that transposes one of them,
or drops a sign or a component of a constant vector, computes something else. The emitted text
is run by the readers and by the real drivers (llvmpipe, lavapipe, Mesa's ARB assembler), and
compared with dsl.interp on the same inputs; golden files alone would only say the text changed.
"""
from __future__ import annotations

import numpy as np
import pytest

from backends import get_backend
from backends.readback import evaluate_stage_text
from dsl import Effect, Scene, vec3, vec4
from dsl.host import prepare_inputs, user_input_names
from dsl.interp import evaluate, mipmapped_textures
from dsl.pipeline import build
from dsl.types import MAT3, MAT4
from shadeonce.check import DRIVERS

TARGETS = ("glsl", "hlsl", "wgsl", "arb")
N = 64
# no symmetry, no repeated entry, both signs: a transposed or reordered matrix cannot compute the same
M3 = tuple(float(x) for x in (0.5, -1.25, 2.0, 3.0, 0.75, -0.5, -2.5, 1.5, 0.25))
M4 = tuple(float(x) for x in (1.0, -0.5, 0.25, 2.0, 0.125, 1.5, -3.0, 0.5, -1.0, 0.75, 2.5, -0.25, 0.375, -2.0,
                              1.25, 0.625))
SCALE = (0.5, -2.0, 3.25)  # a constant vector whose components all differ, one negative
OFFSET = (-1e-3, 7.0, -0.0625, 0.5)


def _vertex(v, scene):
    p = v.attribute("position", vec3)
    tilt = v.uniform("tilt", MAT4)
    v.position(tilt * vec4(p, 1.0))
    v.out("a", v.attribute("attr_a", vec3))
    v.out("b", v.attribute("attr_b", vec4))


def _fragment(f, scene):
    a = f.varying("a", vec3)
    b = f.varying("b", vec4)
    turned = f.uniform("turn", MAT3) * (a * vec3(*SCALE))
    moved = f.uniform("move", MAT4) * b + vec4(*OFFSET)
    f.out("color", vec4(turned, 0.0) + moved * 0.5 - vec4(-0.75, 0.0, 1.0, -2.0))


EFFECT = Effect("constants", _vertex, _fragment)
SCENE = Scene(name="constants", constants=(("move", M4), ("tilt", M4), ("turn", M3)))


@pytest.fixture(scope="module")
def program():
    program = build(EFFECT, SCENE)
    consts = [n for n in program.fragment.nodes() if n.is_const and n.type.is_matrix]
    assert {n.type for n in consts} == {MAT3, MAT4}, "the scene's matrices should be constants of the program"
    return program


@pytest.fixture(scope="module")
def emitted(program):
    return {t: get_backend(t).emit(program) if t == "arb" else get_backend(t).emit(program, spirv_counts=False)
            for t in TARGETS}


def _inputs(program, kind: str, seed: int = 2) -> dict:
    rng = np.random.default_rng(seed)
    given = {"attr_a": rng.uniform(-2, 2, (N, 3)), "attr_b": rng.uniform(-2, 2, (N, 4)),
             "position": rng.uniform(-1, 1, (N, 3)), "a": rng.uniform(-2, 2, (N, 3)), "b": rng.uniform(-2, 2, (N, 4))}
    return prepare_inputs(program, kind, {k: given[k] for k in user_input_names(program, kind)})


def test_the_matrices_are_not_symmetric():
    for values, rows in ((M3, 3), (M4, 4)):
        m = np.array(values).reshape(rows, rows)
        assert not np.allclose(m, m.T) and len(set(values)) == len(values)


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("kind", ["vertex", "fragment"])
def test_constant_matrices_and_vectors_read_back_as_the_interpreter_computes(program, emitted, target, kind):
    inputs = _inputs(program, kind)
    want = evaluate(program.stage(kind), inputs, "fp32")
    got = evaluate_stage_text(target, emitted[target], kind, inputs)
    for name in want:
        err = np.abs(got[name].astype(np.float64) - want[name]).max()
        assert err <= (0.0 if target != "arb" else 1e-5), (target, kind, name, err)


@pytest.mark.parametrize("target", TARGETS)
def test_constant_matrices_and_vectors_on_the_drivers(program, emitted, target):
    """The drivers read the text as each language defines it, independently of our readers."""
    inputs = _inputs(program, "fragment", seed=3)
    want = evaluate(program.fragment, inputs, "fp64")["color"]
    got = np.asarray(DRIVERS[target](emitted[target], inputs, N, mipmapped_textures(program.fragment), {}))
    err = np.abs(got - want).max()
    assert err <= 1e-5 * (1 + np.abs(want).max()), (target, err)
