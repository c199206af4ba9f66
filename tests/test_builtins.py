"""The builtins of issue 10 point 5: the interpreter and the constant folder against formulas
written here independently (NumPy's own functions, np.linalg), every target's text and driver
against the interpreter, refusals in one line, planted bugs caught, and golden files."""
from __future__ import annotations

import math

import numpy as np
import pytest

import backends
import dsl
from dsl import DEFAULT_SCENE, DSLError, Scene, mat3, mat4, vec3, vec4
from dsl.effect import FragmentStage
from dsl.interp import evaluate
from dsl.ir import Node, Output, Stage, const
from dsl.passes.fold import fold_node
from dsl.pipeline import build
from dsl.types import FLOAT
from backends.common import BackendError
from shadeonce.check import Reference, compare

from builtin_effects import (ANGLES, BUILTINS, BUILTINS_ARB, BUILTINS_ARB_MATRIX, FACING, FLOATS,
                             INTEGERS, MATRICES, WINDOW)
from test_drivers import corrupt

NO_PRESHADE = Scene(name="no_preshade", constants=(), preshade=False)
N = 257
RNG = np.random.default_rng(10)

# op -> (DSL builtin, operand ranges, an independent formula, relative tolerance)
FLOAT_FUNCTIONS = {
    "exp": (dsl.exp, [(-20.0, 20.0)], lambda x: np.power(np.e, x), 1e-13),
    "log": (dsl.log, [(1e-6, 1e6)], lambda x: np.log2(x) / np.log2(np.e), 1e-13),
    "tan": (dsl.tan, [(-1.5, 1.5)], lambda x: np.sin(x) / np.cos(x), 1e-12),
    "asin": (dsl.asin, [(-1.0, 1.0)], lambda x: np.arctan2(x, np.sqrt(1.0 - x * x)), 1e-12),
    "acos": (dsl.acos, [(-1.0, 1.0)], lambda x: np.arctan2(np.sqrt(1.0 - x * x), x), 1e-12),
    "atan": (dsl.atan, [(-50.0, 50.0)], lambda x: np.arcsin(x / np.sqrt(1.0 + x * x)), 1e-12),
    "atan2": (dsl.atan2, [(-5.0, 5.0), (-5.0, 5.0)], lambda y, x: np.array([math.atan2(a, b) for a, b in zip(y, x)]),
              1e-13),
    # GLSL's mod: the remainder with the divisor's sign (Python's % on floats is the same)
    "mod": (dsl.mod, [(-40.0, 40.0), (-3.0, 3.0)], lambda x, y: np.array([a % b for a, b in zip(x, y)]), 1e-9),
    "fma": (dsl.fma, [(-4.0, 4.0)] * 3, lambda a, b, c: np.add(np.multiply(a, b), c), 1e-15),
    "trunc": (dsl.trunc, [(-9.0, 9.0)], lambda x: np.fix(x), 0.0),
    "round": (dsl.round_, [(-9.0, 9.0)], lambda x: np.round(x), 0.0),
    "ceil": (dsl.ceil, [(-9.0, 9.0)], lambda x: -np.floor(-x), 0.0),
}


def _stage(build_outputs, names_types):
    """A fragment stage over per-sample varyings, its outputs of any type (the interpreter takes them)."""
    f = FragmentStage()
    values = [f.varying(name, t) for name, t in names_types]
    outputs = tuple(Output(f"out{i}", "color", dsl.trace.lift(v).node) for i, v in enumerate(build_outputs(*values)))
    return Stage("fragment", tuple(v.node for v in values), outputs)


def _uniform(ranges):
    return [RNG.uniform(lo, hi, size=N) for lo, hi in ranges]


@pytest.mark.parametrize("op", sorted(FLOAT_FUNCTIONS))
def test_interpreter_agrees_with_an_independent_formula(op):
    builtin, ranges, formula, rtol = FLOAT_FUNCTIONS[op]
    operands = _uniform(ranges)
    stage = _stage(lambda *v: [builtin(*v)], [(f"x{i}", float) for i in range(len(ranges))])
    got = evaluate(stage, {f"x{i}": x for i, x in enumerate(operands)}, "fp64")["out0"][:, 0]
    want = formula(*operands)
    np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * 1e-3)


def test_atan2_is_undefined_only_where_both_operands_are_zero():
    # GLSL leaves atan(0, 0) undefined (ARB's polynomial gives NaN, llvmpipe an angle): NaN in the
    # interpreter, so check compares nothing there; a zero on one side only keeps its angle
    y = np.array([0.0, -0.0, 0.0, -0.0, 0.0, 1.0, -0.0, 0.0])
    x = np.array([0.0, -0.0, -0.0, 0.0, -2.0, 0.0, -3.0, 5.0])
    stage = _stage(lambda a, b: [dsl.atan2(a, b)], [("y", float), ("x", float)])
    for precision in ("fp64", "fp32", "fp16"):
        got = evaluate(stage, {"y": y, "x": x}, precision)["out0"][:, 0].astype(np.float64)
        assert np.isnan(got[:4]).all(), precision
        np.testing.assert_allclose(got[4:], np.arctan2(y[4:], x[4:]), rtol=1e-3)


def test_round_takes_halves_to_even_and_trunc_ceil_mod_their_signs():
    x = np.array([0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 2.4999, -2.5001, 3.7, -3.7])
    stage = _stage(lambda v: [dsl.round_(v), dsl.trunc(v), dsl.ceil(v), dsl.mod(v, -2.0), dsl.mod(v, 2.0)],
                   [("x", float)])
    out = evaluate(stage, {"x": x}, "fp64")
    assert out["out0"][:, 0].tolist() == [0.0, 2.0, 2.0, -0.0, -2.0, -2.0, 2.0, -3.0, 4.0, -4.0]
    assert out["out1"][:, 0].tolist() == [0.0, 1.0, 2.0, -0.0, -1.0, -2.0, 2.0, -2.0, 3.0, -3.0]
    assert out["out2"][:, 0].tolist() == [1.0, 2.0, 3.0, -0.0, -1.0, -2.0, 3.0, -2.0, 4.0, -3.0]
    assert np.all(out["out3"][:, 0] <= 0) and np.all(out["out4"][:, 0] >= 0)  # the divisor's sign


INT_MIN, INT_MAX, UINT_MAX = -2 ** 31, 2 ** 31 - 1, 2 ** 32 - 1


def _c_abs(x: int) -> int:
    """C's abs on a 32-bit int: the most negative one has no positive and stays itself."""
    return x if x == INT_MIN else abs(x)


@pytest.mark.parametrize("kind", ["int", "uint"])
def test_integer_min_max_abs_clamp_sign_follow_c(kind):
    ivec = dsl.ivec3 if kind == "int" else dsl.uvec3
    lo, hi = (INT_MIN, INT_MAX) if kind == "int" else (0, UINT_MAX)
    edges = [lo, hi, 0, 1, lo + 1, hi - 1]
    a = np.array(edges + list(RNG.integers(lo, hi, 3 * 20, endpoint=True)), dtype=np.int64)
    a = a[: len(a) // 3 * 3].reshape(-1, 3)
    b = RNG.integers(lo, hi, a.shape, endpoint=True)
    dtype = np.int32 if kind == "int" else np.uint32
    stage = _stage(lambda x, y: [dsl.min_(x, y), dsl.max_(x, y), dsl.abs_(x), dsl.clamp(x, y, y + 5 if kind == "uint"
                                                                                        else y), dsl.sign(x)],
                   [("x", ivec), ("y", ivec)])
    from dsl.interp import evaluate_node_values
    values = evaluate_node_values(stage, {"x": a.astype(dtype), "y": b.astype(dtype)}, "fp32")
    got = {o.name: np.stack([np.asarray(c, dtype=np.int64) for c in values[id(o.node)]], axis=1)
           for o in stage.outputs}
    pairs = list(zip(a.reshape(-1).tolist(), b.reshape(-1).tolist()))
    wrap = (lambda v: (v - INT_MIN) % 2 ** 32 + INT_MIN) if kind == "int" else (lambda v: v % 2 ** 32)
    want_clamp_hi = [wrap(y + 5) if kind == "uint" else y for _, y in pairs]
    assert got["out0"].reshape(-1).tolist() == [min(x, y) for x, y in pairs]
    assert got["out1"].reshape(-1).tolist() == [max(x, y) for x, y in pairs]
    assert got["out2"].reshape(-1).tolist() == [_c_abs(x) if kind == "int" else x for x, _ in pairs]
    assert got["out3"].reshape(-1).tolist() == [min(max(x, y), h) for (x, y), h in zip(pairs, want_clamp_hi)]
    assert got["out4"].reshape(-1).tolist() == [(x > 0) - (x < 0) for x, _ in pairs]


def test_abs_and_sign_of_a_uint_expand_to_what_glsl_has():
    """GLSL's abs and sign take no uint: the writers get u and min(u, 1u), the same values."""
    from dsl.passes.expand import expand_for

    def fragment(f, scene):
        u = f.uniform("count", dsl.uint)
        wave = f.varying("wave", vec3)
        f.out("color", vec4(wave * dsl.to_float(dsl.abs_(u) + dsl.sign(u) * 2), 1.0))

    program = build(dsl.Effect("unsigned", BUILTINS.vertex, fragment), NO_PRESHADE)
    expanded = expand_for(program, "glsl")
    ops = {n.op for n in expanded.fragment.nodes()}
    assert "abs" not in ops and "sign" not in ops and "min" in ops
    for count in (0, 1, 7, UINT_MAX):
        given = {"count": np.uint32(count), "wave": np.ones((1, 3))}
        before, after = (evaluate(p.fragment, given, "fp64")["color"] for p in (program, expanded))
        assert before.tolist() == after.tolist()


def _matrices(n, count, conditioned=True):
    m = RNG.normal(size=(count, n, n))
    return m + (n * np.eye(n) if conditioned else 0.0)


def _columns_inputs(m):
    """Per-sample matrices as the varyings c0.. of their columns."""
    n = m.shape[1]
    return {f"c{j}": m[:, :, j] for j in range(n)}


@pytest.mark.parametrize("n", [3, 4])
def test_matrix_ops_agree_with_numpy(n):
    vec = vec3 if n == 3 else vec4
    ctor = mat3 if n == 3 else mat4
    a, b = _matrices(n, N), _matrices(n, N, conditioned=False)
    v = RNG.normal(size=(N, n))

    def outputs(*values):
        cols_a, cols_b, x = values[:n], values[n:2 * n], values[-1]
        ma, mb = ctor(*cols_a), ctor(*cols_b)
        return [dsl.inverse(ma) * x, dsl.determinant(mb), dsl.transpose(mb) * x, (ma * mb) * x,
                dsl.outer(x, cols_b[0]) * cols_b[1], ma[n - 1], mb * x]

    names = [(f"c{j}", vec) for j in range(n)] + [(f"d{j}", vec) for j in range(n)] + [("x", vec)]
    stage = _stage(outputs, names)
    inputs = {**_columns_inputs(a), **{f"d{j}": b[:, :, j] for j in range(n)}, "x": v}
    out = evaluate(stage, inputs, "fp64")
    mv = lambda m, x: np.einsum("sij,sj->si", m, x)  # noqa: E731
    np.testing.assert_allclose(out["out0"], mv(np.linalg.inv(a), v), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(out["out1"][:, 0], np.linalg.det(b), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(out["out2"], mv(np.transpose(b, (0, 2, 1)), v), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out["out3"], mv(a @ b, v), rtol=1e-10, atol=1e-10)
    outer = np.einsum("si,sj->sij", v, b[:, :, 0])
    np.testing.assert_allclose(out["out4"], mv(outer, b[:, :, 1]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out["out5"], a[:, :, n - 1], rtol=0, atol=0)
    np.testing.assert_allclose(out["out6"], mv(b, v), rtol=1e-12, atol=1e-12)


def test_mat3_of_mat4_is_the_upper_left_block():
    m = _matrices(4, N)
    stage = _stage(lambda *c: [mat3(mat4(*c[:4])) * c[4]], [(f"c{j}", vec4) for j in range(4)] + [("x", vec3)])
    v = RNG.normal(size=(N, 3))
    got = evaluate(stage, {**_columns_inputs(m), "x": v}, "fp64")["out0"]
    np.testing.assert_allclose(got, np.einsum("sij,sj->si", m[:, :3, :3], v), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("op", sorted(FLOAT_FUNCTIONS))
def test_constant_folder_uses_the_op_table(op):
    builtin, ranges, formula, rtol = FLOAT_FUNCTIONS[op]
    operands = [float(x[0]) for x in _uniform(ranges)]
    node = Node.make(op, [const(x, FLOAT) for x in operands])
    folded = fold_node(node)
    assert folded is not None and folded.is_const
    np.testing.assert_allclose(folded.attr[0], formula(*(np.array([x]) for x in operands))[0], rtol=rtol,
                               atol=rtol * 1e-3)


def test_constant_matrix_inverse_folds():
    m = _matrices(3, 1)[0]
    columns = [const(tuple(m[:, j]), dsl.types.VEC3) for j in range(3)]
    built = fold_node(Node.make("columns", columns))
    inverse = fold_node(Node.make("inverse", [built]))
    np.testing.assert_allclose(np.array(inverse.attr).reshape(3, 3).T, np.linalg.inv(m), rtol=1e-12)


def test_matrix_constructor_mistakes_name_the_line():
    with pytest.raises(DSLError) as err:
        mat4(vec3(1.0), vec3(1.0), vec3(1.0), vec3(1.0))
    assert str(err.value).startswith("tests/test_builtins.py:")
    assert "mat4(vec3, vec3, vec3, vec3)" in str(err.value) and "4 vec4 columns" in str(err.value)


# ----- every target against the interpreter ---------------------------------------------------------

def emit(program, target):
    if target == "arb" and program.name == ANGLES.name:  # four polynomials: past ARBfp1.0's 72 instructions
        from backends.arb import ArbBackend
        return ArbBackend(limits="native").emit(program)
    backend = backends.get_backend(target)
    return backend.emit(program) if target == "arb" else backend.emit(program, spirv_counts=False)


CLIKE = ("glsl", "glsl_es", "glsl_vk", "hlsl", "wgsl")
CASES = [(effect, scene, target) for effect in (FLOATS, ANGLES, MATRICES) for target in CLIKE
         for scene in ((DEFAULT_SCENE, NO_PRESHADE) if effect is MATRICES else (DEFAULT_SCENE,))]
CASES += [(BUILTINS_ARB, DEFAULT_SCENE, "arb"), (BUILTINS_ARB_MATRIX, DEFAULT_SCENE, "arb"),
          (BUILTINS_ARB_MATRIX, NO_PRESHADE, "arb")]
CASES += [(WINDOW, DEFAULT_SCENE, t) for t in CLIKE + ("arb",)] + [(FACING, DEFAULT_SCENE, t) for t in CLIKE]
# integer min/max/abs/clamp/sign: ARB computes ints as floats; the C-like targets spell ints once the
# integer types reach their writers (then INTEGERS belongs here for them too)
CASES += [(INTEGERS, DEFAULT_SCENE, "arb"), (ANGLES, DEFAULT_SCENE, "arb")]  # the angles under Mesa's own limits


@pytest.mark.parametrize("effect,scene,target", CASES,
                         ids=[f"{e.name}-{s.name}-{t}" for e, s, t in CASES])
def test_every_target_agrees_with_the_interpreter(effect, scene, target):
    program = build(effect, scene)
    emitted = emit(program, target)
    backends.get_backend(target).validate(emitted, effect.name)
    columns = ("text", "driver") if target in backends.TARGETS else ("driver",)
    # against the program as traced, so a pass (a preshader's derived matrix) is checked too
    report = compare(program, {target: emitted}, samples=1024, columns=columns, reference=Reference.of(effect, scene))
    for name in columns:
        column = report.targets[target][name]
        assert not column.unavailable, column.unavailable
        assert column.failed == 0, column.failures[:3]


@pytest.mark.parametrize("target,old,new", [
    ("hlsl", "floor(", "ceil("),  # mod expanded with the wrong rounding: fmod's, not GLSL's
    ("wgsl", "transpose(mat4x4<f32>(", "(mat4x4<f32>("),  # the cofactor rows taken as columns
    ("glsl", "trunc(", "floor("),  # toward zero is not downward for negative values
    ("arb", "CMP ", "MAD "),  # trunc's choice between floor(x) and -floor(-x)
    ("wgsl", "so_in.so_position", "so_in.so_position.yxzw"),  # the window position's axes swapped
    ("glsl", "gl_FragCoord", "gl_FragCoord.yxzw"),
    ("hlsl", "so_front_facing ?", "!so_front_facing ?"),  # front and back swapped
])
def test_a_planted_bug_in_a_builtin_is_caught(target, old, new):
    effect = {"hlsl": FLOATS, "wgsl": MATRICES, "glsl": FLOATS, "arb": BUILTINS_ARB}[target]
    effect = {"so_in.so_position": WINDOW, "gl_FragCoord": WINDOW, "so_front_facing ?": FACING}.get(old, effect)
    program = build(effect, NO_PRESHADE if target != "arb" else DEFAULT_SCENE)
    emitted = corrupt(emit(program, target), old, new)
    report = compare(program, {target: emitted}, samples=1024, columns=("driver",))
    assert report.targets[target]["driver"].failed > 0


# ----- refusals --------------------------------------------------------------------------------------

def test_arb_inverse_trigonometry_is_within_its_polynomial_error():
    """ARB has no atan: backends/arb_lower.py builds atan, atan2, asin and acos from one polynomial
    on [0, 1] (2.5e-7 rad at most, benchmarks/arb_atan.py); the lowered IR, run in fp64 on every
    octant, against NumPy's own functions."""
    from backends.arb_lower import FRAGMENT_MATH
    from dsl.passes.rewrite import Rewriter

    stage = _stage(lambda x, y: [dsl.atan(x), dsl.atan2(y, x), dsl.asin(dsl.sin(x)), dsl.acos(dsl.cos(x))],
                   [("x", float), ("y", float)])
    lowered = Rewriter(FRAGMENT_MATH).stage(stage)
    assert not {"atan", "atan2", "asin", "acos"} & {n.op for n in lowered.nodes()}
    x = np.concatenate([RNG.uniform(-50, 50, 20000), np.linspace(-3, 3, 20001), [0.0, 1.0, -1.0]])
    y = RNG.uniform(-50, 50, x.size)
    got = evaluate(lowered, {"x": x, "y": y}, "fp64")
    wants = [np.arctan(x), np.arctan2(y, x), np.arcsin(np.sin(x)), np.arccos(np.cos(x))]
    for i, want in enumerate(wants):
        assert np.abs(got[f"out{i}"][:, 0] - want).max() <= 3e-7, i


def test_arb_refuses_a_matrix_it_cannot_multiply_and_the_other_targets_go_on():
    def fragment(f, scene):
        shear = f.varying("shear", vec4)
        frame = f.uniform("frame", mat4)
        f.out("color", dsl.inverse(mat4(shear, shear.yzwx, shear.zwxy, shear.wxyz) * frame) * shear)

    effect = dsl.Effect("uniform_times_varying_inverse", BUILTINS.vertex, fragment)
    program = build(effect, DEFAULT_SCENE)
    with pytest.raises(BackendError) as err:
        emit(program, "arb")
    line = fragment.__code__.co_firstlineno + 3
    assert str(err.value).startswith(f"tests/test_builtins.py:{line}: columns of a mat4 cannot be written for the arb")
    for target in ("glsl", "hlsl", "wgsl"):
        backends.get_backend(target).validate(emit(program, target), effect.name)


def test_arb_vertex_program_refuses_tan():
    def vertex(v, scene):
        corner = v.attribute("corner", dsl.vec2)
        v.position(vec4(dsl.tan(corner), 0.0, 1.0))
        v.out("wave", vec3(corner, 0.0))
        v.out("shear", vec4(0.0))

    effect = dsl.Effect("vertex_tan", vertex, FLOATS.fragment)
    with pytest.raises(BackendError) as err:
        emit(build(effect, DEFAULT_SCENE), "arb")
    assert "tan has no lowering for the arb target (ARBvp1.0)" in str(err.value)


def test_the_window_inputs_are_where_the_harness_draws_each_sample():
    """f.frag_coord of sample i is pixel (i % 512, i // 512) at depth 0.5, on every driver; the
    interpreter is given the same, so a shader that shows them shows the pixel grid."""
    from shadeonce.samples import window_inputs

    given = window_inputs(1030)
    assert given["frag_coord"][513].tolist() == [1.5, 1.5, 0.5, 1.0]
    assert given["front_facing"].all()
    program = build(WINDOW, DEFAULT_SCENE)
    inputs = {"wave": np.zeros((1030, 3)), **{k: given[k] for k in ("frag_coord",)}}
    colour = evaluate(program.fragment, inputs, "fp64")["color"]
    np.testing.assert_allclose(colour[513, :2], [0.0015, 0.0015])


def test_arb_refuses_front_facing():
    with pytest.raises(BackendError) as err:
        emit(build(FACING, DEFAULT_SCENE), "arb")
    assert "f.front_facing cannot be written for the arb target: ARBfp1.0 has no front-facing" in str(err.value)
    assert str(err.value).startswith("tests/builtin_effects.py:")


# ----- golden files ------------------------------------------------------------------------------------

@pytest.mark.parametrize("target,suffixes", [("glsl", (".vert", ".frag")), ("hlsl", (".hlsl",)),
                                             ("wgsl", (".wgsl",))])
def test_builtins_golden(golden, target, suffixes):
    emitted = emit(build(BUILTINS, NO_PRESHADE), target)
    for suffix in suffixes:
        golden(f"{target}/builtins{suffix}", emitted.files[suffix])


@pytest.mark.parametrize("effect", [BUILTINS_ARB, BUILTINS_ARB_MATRIX], ids=lambda e: e.name)
def test_builtins_arb_golden(golden, effect):
    emitted = emit(build(effect, DEFAULT_SCENE if effect is BUILTINS_ARB else NO_PRESHADE), "arb")
    for suffix in (".vp", ".fp"):
        golden(f"arb/{effect.name}{suffix}", emitted.files[suffix])
