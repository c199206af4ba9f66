"""The passes: each keeps the interpreter's results, keeps the IR valid, and does what it claims.

(a) A property test over random well-typed expression graphs (DAGs: values are reused) built by
tracing from varyings, uniforms, constants and a texture with every float op that makes sense.
Each pass must keep the fp64 results wherever the original program computes only finite values
(the simplifier assumes finite math, as GPU compilers do) and those values are well conditioned
(a rewrite may round differently: where one rounding in fp64 moves the result by more than 1e-10,
as the normalize of a cross product of parallel vectors does, no rewrite can be held to it), and
dsl.ir.validate must pass after it. Hypothesis runs derandomized, so every run draws the same
examples; failures it found are kept as explicit @example.
(b) Unit tests of the rules the flagship relies on, of DCE and of specialization.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import dsl
from dsl import (Effect, FragmentStage, abs_, cos, dot, exp2, log2, mat4, normalize, pow_, saturate, sin, sqrt,
                 texture, vec2, vec3, vec4)
from dsl import fuzz
from dsl import ops as ops_table
from dsl.host import prepare_inputs, user_input_names
from dsl.interp import evaluate, evaluate_node_values
from dsl.ir import Node, const, topological, use_counts, validate
from dsl.passes import dce, fold, guards, optimize, simplify, specialize
from dsl.pipeline import build
from dsl.scene import Scene, SceneError
from dsl.types import VEC2
from shadeonce.stability import ill_conditioned

# ----- random programs: dsl/fuzz.py's recipes, shared with the differential fuzzer --------------

Recipe = fuzz.recipes


N = 64  # whole 2x2 quads, for derivatives and implicit levels of detail


def random_inputs(seed: int) -> dict:
    return fuzz.random_inputs(seed, N)


def finite_everywhere(stage, inputs) -> np.ndarray:
    """Samples where every value the original stage computes is finite."""
    ok = np.ones(N, dtype=bool)
    for node_id, components in evaluate_node_values(stage, inputs, "fp64").items():
        for c in components if isinstance(components, tuple) else ():
            c = np.asarray(c)
            if c.dtype.kind == "f":
                ok &= np.broadcast_to(np.isfinite(c), (N,))
    return ok


GUARD_MARGIN = 2.0 * guards.FLOOR  # the guards' clamps change nothing farther out than their floor


def away_from_guards(stage, inputs) -> np.ndarray:
    """Samples where no operand of a guardable op comes near its singularity, so the guard pass
    (which clamps such operands on purpose) must leave the results alone."""
    values = evaluate_node_values(stage, inputs, "fp64")
    ok = np.ones(N, dtype=bool)

    def far(components, test):
        nonlocal ok
        for c in components:
            ok &= np.broadcast_to(test(np.asarray(c, dtype=np.float64)), (N,))

    for node in stage.nodes():
        if node.op == "normalize":
            x = values[id(node.args[0])]
            far((sum(np.asarray(c, dtype=np.float64) ** 2 for c in x),), lambda v: v >= GUARD_MARGIN)
        elif node.op in ("div", "rcp"):
            far(values[id(node.args[-1])], lambda v: np.abs(v) >= GUARD_MARGIN)
        elif node.op in ("rsqrt", "log2", "pow"):
            far(values[id(node.args[0])], lambda v: v >= GUARD_MARGIN)
        elif node.op == "sqrt":
            far(values[id(node.args[0])], lambda v: v >= 0)
    if N % 4 == 0 and any(n.op in ("dfdx", "dfdy", "sample", "sample_bias") for n in stage.nodes()):
        # derivatives and implicit texture levels couple the four samples of a 2x2 quad
        ok = np.repeat(ok.reshape(-1, 4).all(axis=1), 4)
    return ok


def well_conditioned(stage, inputs) -> np.ndarray:
    """Samples whose fp64 results move by at most 1e-10 (relative to 1 + |result|) when every input
    and every op's result moves by two units of fp64 roundoff; a 2x2 quad as a whole where
    derivatives couple its samples."""
    ok = ~ill_conditioned(stage, inputs, N, "fp64", 1e-10, relative=True)
    if any(n.op in ("dfdx", "dfdy", "sample", "sample_bias") for n in stage.nodes()):
        ok = np.repeat(ok.reshape(-1, 4).all(axis=1), 4)
    return ok


def test_the_oracle_leaves_out_the_normalize_of_rounding_noise():
    """The kept counterexample: its samples are ill-conditioned, so the oracle compares none of them,
    while a well-conditioned program keeps every sample."""
    given = random_inputs(0)
    given["k"] = np.array(1.0)
    noise = fuzz.recipe_effect(NOISE).trace()
    compared = finite_everywhere(noise.fragment, given) & well_conditioned(noise.fragment, given)
    assert finite_everywhere(noise.fragment, given).sum() > N // 2 and not compared.any()
    plain = fuzz.recipe_effect(NOISE[:1] + [("normalize", 4, 0, 0, 0)]).trace()
    assert well_conditioned(plain.fragment, given).all()


def run_program(program, given) -> dict:
    names = user_input_names(program, "fragment")  # what is left after specialization and DCE
    return evaluate(program.fragment, prepare_inputs(program, "fragment", {k: given[k] for k in names}), "fp64",
                    n=N)  # a stage left with uniforms only still runs on N samples


def check_same_results(original, transformed, given, where, label):
    validate(transformed)
    expected = run_program(original, given)
    got = run_program(transformed, given)
    assert set(got) == set(expected)
    for name in expected:
        e, g = expected[name][where], got[name][where]
        close = np.isclose(g, e, rtol=1e-9, atol=1e-9)
        assert close.all(), (f"{label} changed {name}: {g[~close][:4]} instead of {e[~close][:4]}\n"
                             + dsl.program_text(original) + "\n--- after ---\n" + dsl.program_text(transformed))


K_VALUES = [0.0, 1.0, -1.0, 0.5, 2.0]  # what the scene fixes uniform k to: identities and absorbers


# normalize(cross(a, normalize(normalize(a)))): the normalize of rounding noise, which the simplifier
# (normalize(normalize(a)) -> normalize(a)) changes; an ill-conditioned result, left out by the oracle
NOISE = [("normalize", 1, 0, 0, 0), ("normalize", 4, 0, 0, 0), ("cross", 0, 3, 0, 0), ("normalize", 6, 0, 0, 0)]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(recipe=Recipe, seed=st.integers(0, 2 ** 32 - 1), k=st.sampled_from(K_VALUES))
@example(recipe=NOISE, seed=0, k=1.0)
def test_passes_keep_results_on_random_graphs(recipe, seed, k):
    check_recipe(recipe, seed, k)


@pytest.mark.parametrize("batch", range(4))
def test_passes_keep_results_on_a_fixed_sweep(batch):
    """Hypothesis favours small examples; this sweep adds 50 long recipes per batch, the same every run."""
    rng = np.random.default_rng(batch)
    for i in range(50):
        recipe = fuzz.random_recipe(rng, 8, 30)
        check_recipe(recipe, int(rng.integers(2 ** 32)), K_VALUES[i % len(K_VALUES)])


def check_recipe(recipe, seed, k):
    program = fuzz.recipe_effect(recipe).trace()
    validate(program)
    given = random_inputs(seed)
    given["k"] = np.array(k)
    where = finite_everywhere(program.fragment, given) & well_conditioned(program.fragment, given)
    scene = Scene(name="random", constants=(("k", k),))
    specialized = specialize(program, scene)
    candidates = {"specialize": specialized}
    unguarded = lambda p: optimize(p, guards=False)  # noqa: E731
    for name, run in (("fold", fold), ("simplify", simplify), ("dce", dce), ("optimize without guards", unguarded)):
        candidates[name] = run(program)
        candidates["specialize+" + name] = run(specialized)
    chained = specialized
    for name, run in (("fold", fold), ("simplify", simplify), ("dce", dce)):
        chained = run(chained)
        validate(chained)
    candidates["chain"] = chained
    for label, transformed in candidates.items():
        check_same_results(program, transformed, given, where, label)
    near_guards = where & away_from_guards(program.fragment, given)
    for label, transformed in (("optimize", optimize(program)), ("specialize+optimize", optimize(specialized))):
        check_same_results(program, transformed, given, near_guards, label)


def test_random_graphs_are_dags():
    """The recipe builder reuses values, so the property test sees shared nodes, not only trees."""
    recipe = [("binary", 7, 0, 0, 1), ("binary", 7, 2, 1, 1), ("normalize", 2, 0, 0, 0), ("dot", 9, 9, 0, 0)]
    program = fuzz.recipe_effect(recipe).trace()
    counts = use_counts(program.fragment)
    shared = [n for n in program.fragment.nodes() if not n.is_input and counts[id(n)] > 1]
    assert shared, dsl.program_text(program)


def test_property_builder_covers_the_float_ops():
    """Every float op of the table is reachable from the recipe builder."""
    seen = set()
    for kind in set(fuzz.KINDS):
        for p1 in range(16):
            for p3 in range(3):
                f = FragmentStage()
                b = fuzz.Builder(f)
                b.step(kind, p1, p1, p1 + 1, p3)
                b.step("select", p1, 0, 1, 0)
                seen |= {n.op for n in topological([v.node for v in b.values + b.bools])}
    wanted = set(ops_table.OPS) - {"input", "const"} - ops_table.LANGUAGE_OPS
    assert wanted <= seen, sorted(wanted - seen)


# ----- (b) unit tests ----------------------------------------------------------------------------

def fragment_program(build_color, constants=()):
    """A program whose fragment stage is build_color(f); the vertex stage writes the varyings read."""
    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec3), 1.0))
        v.out("l", v.attribute("light", vec3))
        v.out("n", v.attribute("normal", vec3))
        v.out("uv", v.attribute("texcoord", vec2))

    def fragment(f, scene):
        f.out("color", build_color(f))

    return Effect("unit", vertex, fragment).trace(Scene(name="unit", constants=constants))


def fragment_color(program) -> Node:
    return program.fragment.output("color").node


def test_light_projection_with_flat_normal_folds_to_components():
    def color(f):
        light = normalize(f.varying("l", vec3))
        flat_normal = vec3(0.0, 0.0, 1.0)
        return vec4(light - flat_normal * dot(flat_normal, light), 1.0)

    program = fragment_program(color)
    optimized = optimize(program, check=True, guards=False)
    light = normalize(FragmentStage().varying("l", vec3)).node
    # vec4(vec3(l.xy, 0.0), 1.0), its constants merged into one
    expected = Node.make("construct", (Node.make("swizzle", (light,), attr=(0, 1)), const((0.0, 1.0), VEC2)))
    assert fragment_color(optimized) is expected, dsl.program_text(optimized)
    assert fragment_color(simplify(fold(program))) is expected


def test_flagship_light_projection_folds(flagship):
    program = optimize(specialize(flagship.trace(flagship.default_scene), flagship.default_scene), check=True, guards=False)
    nodes = program.fragment.nodes()
    ops = [n.op for n in nodes]
    assert "cross" not in ops and "sub" in ops
    light = next(n for n in nodes if n.op == "normalize" and n.args[0].attr == ("varying", "light_ts"))
    assert any(n.op == "swizzle" and n.args[0] is light and n.attr == (0, 1) for n in nodes)
    # no dot product with the flat normal is left: it became view.z
    assert not any(n.op == "dot" and any(a.is_const for a in n.args) for n in nodes)


def single(build, *types):
    """Optimize one expression over varyings of `types` (named x0, x1, ...)."""
    f = FragmentStage()
    args = [f.varying(f"x{i}", t) for i, t in enumerate(types)]
    f.out("color", vec4(build(*args), 0.0) if build(*args).type.size == 3 else build(*args))
    program = dsl.Program("unit", "unit", dsl.Stage("vertex", (), ()), f.stage())
    return simplify(fold(program)).fragment.output("color").node, args


def test_dot_with_constant_axis_becomes_a_component():
    node, (x,) = single(lambda x: vec4(dot(x, vec3(0.0, 1.0, 0.0))), vec3)
    assert node is x.yyyy.node  # vec4(x.y): the splat of one component is a swizzle
    node, (x,) = single(lambda x: vec4(dot(vec4(0.0, 0.0, 0.0, -2.0), x)), vec4)
    part = node.args[0]
    assert part.op == "mul" and part.args[0] is x.w.node and part.args[1].attr == (-2.0,)


def test_swizzle_of_constructor_is_its_part():
    node, (x, y) = single(lambda x, y: vec4(vec4(x, y, 1.0, 2.0).yx, vec4(x, y, 1.0, 2.0).w, x), float, float)
    assert node.args[:2] == (y.node, x.node)
    assert node.args[2].is_const and node.args[2].attr == (2.0,)


@pytest.mark.parametrize("expr", [lambda x: x * 1.0, lambda x: 1.0 * x, lambda x: x + 0.0, lambda x: 0.0 + x,
                                  lambda x: x - 0.0, lambda x: x / 1.0, lambda x: -(-x), lambda x: normalize(normalize(x)) * 0.0 + x])
def test_identities_disappear(expr):
    node, (x,) = single(expr, vec4)
    assert node is x.node


def test_x_minus_x_is_zero():
    node, (x,) = single(lambda x: x - x, vec4)
    assert node.is_const and node.attr == (0.0,) * 4


def test_x_times_zero_is_zero():
    node, (x,) = single(lambda x: x * 0.0 + 1.0, vec4)
    assert node.is_const and node.attr == (1.0,) * 4


def test_constant_folding_uses_the_table(monkeypatch):
    node, _ = single(lambda x: vec4(exp2(3.0), sqrt(2.0), cos(0.5) * 2.0, pow_(2.0, 0.5)), float)
    assert node.is_const
    assert node.attr == (8.0, float(np.sqrt(2.0)), float(np.cos(0.5) * 2.0), float(np.power(2.0, 0.5)))
    # folding calls the op table's own function: change the row and the folded value follows
    row = ops_table.OPS["exp2"]
    monkeypatch.setitem(ops_table.OPS, "exp2", replace(row, numpy=ops_table.elementwise(lambda x: x + 100.0)))
    node, _ = single(lambda x: vec4(exp2(3.25)), float)
    assert node.attr == (103.25,) * 4


def test_folding_leaves_non_finite_results_for_run_time():
    node, _ = single(lambda x: vec4(log2(0.0) + x), float)
    assert any(n.op == "log2" for n in topological([node]))


def test_not_finite_is_not_folded_into_range_rules():
    node, (x,) = single(lambda x: saturate(abs_(sin(x))), vec4)
    assert node.op == "abs"  # |sin x| already lies in [0, 1]


def test_dce_drops_unused_inputs_and_varyings_across_stages():
    def vertex(v, scene):
        position = v.attribute("position", vec3)
        v.position(v.uniform("view_proj", mat4) * vec4(position, 1.0))
        v.out("uv", v.attribute("uv", vec2))
        v.out("unused", normalize(v.attribute("normal", vec3)) * v.uniform("only_for_unused", float))

    def fragment(f, scene):
        f.varying("unused", vec3)  # declared, never used
        tint = f.uniform("tint", vec3)
        f.out("color", vec4(tint * 0.0 + texture(f.texture("albedo"), f.varying("uv", vec2)).rgb, 1.0))

    program = optimize(Effect("dead", vertex, fragment).trace(), check=True)
    assert [n.attr[1] for n in program.fragment.inputs] == ["albedo", "uv"]
    assert [o.name for o in program.vertex.outputs] == ["position", "uv"]
    assert [n.attr[1] for n in program.vertex.inputs] == ["position", "view_proj", "uv"]
    notes = "\n".join(program.notes)
    assert "fragment: uniform tint no longer affects any output" in notes
    assert "fragment: varying unused no longer affects any output" in notes
    assert "vertex: varying unused is not read by the fragment stage" in notes
    assert "vertex: attribute normal no longer affects any output" in notes
    assert "vertex: uniform only_for_unused no longer affects any output" in notes


def test_specialize_replaces_scene_constants():
    def color(f):
        return vec4(f.varying("n", vec3) * f.uniform("gain", float), f.uniform("alpha", float))

    program = fragment_program(color)
    scene = Scene(name="fixed", constants=(("alpha", 0.5), ("gain", 1.0)))
    specialized = specialize(program, scene)
    validate(specialized)
    color_node = optimize(specialized).fragment.output("color").node
    assert color_node.op == "construct" and color_node.args[1].attr == (0.5,)
    assert color_node.args[0].attr == ("varying", "n")  # n * 1.0 is n
    assert "uniform gain fixed to 1.0 by [constants]" in specialized.notes
    assert [n.attr[1] for n in optimize(specialized).fragment.inputs] == ["n"]


def test_specialize_vector_constant():
    program = fragment_program(lambda f: vec4(f.uniform("tint", vec3), 1.0))
    node = fold(specialize(program, Scene(name="s", constants=(("tint", (0.25, 0.5, 1.0)),)))).fragment \
        .output("color").node
    assert node.is_const and node.attr == (0.25, 0.5, 1.0, 1.0)


def test_specialize_rejects_unknown_constant_naming_the_scene_file():
    program = fragment_program(lambda f: vec4(f.uniform("gain", float)))
    scene = Scene(name="bad", constants=(("gian", 1.0),), source="examples/scenes/bad.toml")
    with pytest.raises(SceneError) as err:
        specialize(program, scene)
    message = str(err.value)
    assert message.startswith("examples/scenes/bad.toml: [constants] gian:")
    assert "no uniform gian" in message and "gain" in message


def test_specialize_rejects_wrong_size_naming_the_scene_file():
    program = fragment_program(lambda f: vec4(f.uniform("tint", vec3), 1.0))
    scene = Scene(name="bad", constants=(("tint", (1.0, 2.0)),), source="scenes/tint.toml")
    with pytest.raises(SceneError, match=r"^scenes/tint.toml: \[constants\] tint: .*vec3.*3 numbers"):
        specialize(program, scene)


def test_passes_are_pure(flagship):
    program = flagship.trace(flagship.default_scene)
    before = dsl.program_text(program)
    optimize(specialize(program, flagship.default_scene))
    assert dsl.program_text(program) == before


def test_optimize_twice_changes_nothing(flagship):
    once = build(flagship, flagship.default_scene)
    assert dsl.program_text(optimize(once)) == dsl.program_text(once)


def test_select_with_a_constant_condition_per_component_picks_each_component():
    def color(f):
        a, b = f.varying("l", vec3), f.varying("n", vec3)
        return vec4(dsl.select(vec3(1.0, -1.0, 1.0) > vec3(0.0, 0.0, 0.0), a, b), 1.0)

    program = fragment_program(color)
    optimized = optimize(program, guards=False)
    ops = {n.op for n in optimized.fragment.nodes()}
    assert "select" not in ops and "gt" not in ops, dsl.program_text(optimized)
    rng = np.random.default_rng(3)
    given = {"l": rng.normal(size=(8, 3)), "n": rng.normal(size=(8, 3))}
    got = evaluate(optimized.fragment, given, "fp64", n=8)["color"]
    np.testing.assert_array_equal(got[:, :3], np.c_[given["l"][:, 0], given["n"][:, 1], given["l"][:, 2]])


def test_the_range_of_a_clamp_reaches_down_to_its_lower_bound():
    """clamp(0, a, a) is a, which may be negative: its range is not [0, ...], so abs() of it stays
    (found by the property test: abs(clamp(k, a1, a1)) with k fixed to 0 lost its abs)."""
    from dsl.passes.ranges import value_range
    f = FragmentStage()
    a = f.varying("a", float)
    node = dsl.clamp(0.0, a, a).node
    assert value_range(node)[0] == -float("inf")
