"""Differential fuzzing (shadeonce/fuzzing.py): random well-typed programs through all four
targets, their validators and the parsed-text evaluator must agree with the interpreter. Every
failure hypothesis finds is shrunk, and kept below as an explicit @example."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from backends import get_backend
from backends.readback import evaluate_stage_text
from dsl import fuzz
from dsl.interp import evaluate
from dsl.ops import LEAVES, OPS
from dsl.pipeline import build
from shadeonce.fuzzing import SCENE, check_program

VALIDATE_EVERY = 8  # the validators run external tools (~0.3 s a program); every 8th program meets them


def test_recipes_reach_every_op():
    from dsl.ops import LANGUAGE_OPS
    wanted = set(OPS) - set(LEAVES) - LANGUAGE_OPS
    assert wanted <= fuzz.REACHED | {"saturate"}, wanted - fuzz.REACHED


# ----- bugs the fuzzer found, kept as regressions -------------------------------------------------

# backends/clike.py stripped the parentheses of operands of ops spelled as a parenthesized
# operator, so matmul(m4, matmul(m4, v)) was written `m4 * m4 * v` (a matrix-matrix product)
# and rcp(a + b) would have been `1.0 / a + b`
MATMUL_CHAIN = [("matmul", 0, 0, 0, 0), ("matmul", 0, 1, 0, 0), ("matmul", 0, 2, 0, 0)]
# backends/arb_alloc.py gathered an operand's other scalars around a negated group it kept in
# place, so DP3 read (-k, step, -a1) against (-k, -step, -a1): ARB negates whole operands only
NEGATED_GATHER = [('binary', 49692, 61742, 3184, 23927), ('reflect', 6913, 33427, 41229, 50068), ('derivative', 26858, 28860, 31077, 62560), ('binary', 32761, 3265, 27867, 61952), ('reflect', 22912, 65214, 39567, 62189), ('unary', 30149, 54719, 49658, 26705), ('cross', 27540, 34689, 15089, 51497), ('unary', 27174, 18472, 48135, 49105), ('swizzle', 60585, 61083, 12101, 7532), ('binary', 47776, 63591, 60779, 43793), ('const', 57099, 963, 7814, 56599), ('unary', 64303, 54222, 62731, 23614), ('binary', 33873, 63742, 24066, 58322), ('compare', 53895, 15045, 31456, 21420), ('binary', 58503, 52552, 9152, 60524), ('const', 17441, 27946, 35319, 43063), ('dot', 9749, 61015, 45352, 2654), ('construct', 47972, 12010, 40263, 32877), ('unary', 60778, 47134, 20330, 1048), ('unary', 49673, 9787, 33604, 58897), ('derivative', 17558, 4330, 32432, 55136), ('reflect', 4370, 42609, 22564, 14825), ('select', 57232, 63311, 9244, 36846), ('construct', 16964, 17868, 15838, 13737), ('texture', 14327, 14802, 8221, 8162), ('construct', 18896, 52558, 38412, 56256), ('normalize', 50080, 53065, 3999, 36731)]
NEGATED_GATHER_SEED = 1952717349
# a select whose condition the ARB lowering folded to a constant reached canonical_select, which
# refused it ("select on a const condition"); the lowering now resolves it with simplify.select_rules
CONSTANT_CHOICE = [('unary', 13303, 54017, 63337, 12603), ('matmul', 1588, 53075, 59465, 35664), ('derivative', 43980, 42672, 52462, 24192), ('binary', 11646, 46126, 50481, 59538), ('unary', 42187, 1836, 28886, 45245), ('binary', 26032, 19500, 11204, 20010), ('ternary', 24679, 48312, 34998, 48823), ('length', 27554, 38264, 11006, 22615), ('reflect', 49593, 15158, 50901, 45248), ('reflect', 32101, 240, 26816, 35023), ('unary', 20919, 50807, 20106, 17674), ('derivative', 3133, 55718, 3986, 61379), ('ternary', 29083, 30601, 60565, 54156), ('normalize', 1417, 52912, 60936, 59029), ('derivative', 50300, 8300, 33795, 24895), ('derivative', 33315, 11720, 31293, 50719), ('ternary', 37361, 21067, 43968, 28429), ('binary', 34925, 6056, 17293, 3878), ('const', 49290, 22386, 52262, 6923), ('unary', 18607, 34462, 45686, 1193)]
CONSTANT_CHOICE_SEED = 3350039443
# backends/arb.py wrote every colour output to result.color, so the last one won (now result.color[n])
TWO_COLOURS = [("unary", 0, 0, 0, 0), ("unary", 0, 0, 0, 0), ("unary", 0, 0, 0, 0)]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(recipe=fuzz.recipes, seed=st.integers(0, 2 ** 32 - 1))
@example(recipe=MATMUL_CHAIN, seed=0)
@example(recipe=TWO_COLOURS, seed=0)
@example(recipe=NEGATED_GATHER, seed=NEGATED_GATHER_SEED)
@example(recipe=CONSTANT_CHOICE, seed=CONSTANT_CHOICE_SEED)
def test_random_programs_agree_on_every_target(recipe, seed):
    check_program(recipe, seed)


def test_operands_of_parenthesized_operators_keep_their_parentheses():
    from dsl import Effect, mat4, trace, vec2, vec4

    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec2), 0.0, 1.0))
        v.out("a", v.attribute("attr_a", vec2))

    def fragment(f, scene):
        a = f.varying("a", vec2)
        m = f.uniform("m", mat4)
        f.out("color", m * (m * vec4(trace.apply("rcp", a.x + a.y), a, 1.0)))

    program = build(Effect("paren", vertex, fragment), SCENE)
    rng = np.random.default_rng(0)
    inputs = {"a": rng.uniform(0.5, 2, (8, 2)), "m": rng.uniform(-1, 1, (4, 4))}
    want = evaluate(program.fragment, inputs, "fp32")["color"]
    for target in ("glsl", "hlsl", "wgsl"):
        emitted = get_backend(target).emit(program, spirv_counts=False)
        assert " * m * " not in emitted.stages["fragment"].text
        got = evaluate_stage_text(target, emitted, "fragment", inputs)["color"]
        assert np.array_equal(got, want), target


def test_arb_writes_a_second_colour_output_through_draw_buffers():
    """Once refused (every colour went to result.color, so the last one won); now each output has
    its own result.color[n] under ARB_draw_buffers, and the read-back gives each its value."""
    program = build(fuzz.recipe_effect(TWO_COLOURS), SCENE)
    emitted = get_backend("arb").emit(program)
    text = emitted.stages["fragment"].text
    assert "OPTION ARB_draw_buffers;" in text and "result.color[0]" in text and "result.color[1]" in text
    given = fuzz.random_inputs(0, 16)
    inputs = {n.attr[1]: given[n.attr[1]] for n in program.fragment.inputs}
    got = evaluate_stage_text("arb", emitted, "fragment", inputs, n=16)
    want = evaluate(program.fragment, inputs, "fp32", n=16)
    for name in ("color", "extra"):
        np.testing.assert_allclose(got[name], want[name], rtol=1e-6)
    get_backend("arb").validate(emitted, "two_colours")  # Mesa's assembler takes it


@pytest.mark.parametrize("batch", range(2))
def test_random_programs_agree_and_validate(batch):
    """A fixed sweep of long recipes that also meet every target's validator (glslang, spirv-val,
    naga, Mesa's ARB assembler)."""
    rng = np.random.default_rng(100 + batch)
    for i in range(25):
        recipe = fuzz.random_recipe(rng, 8, 30)
        outcome = check_program(recipe, int(rng.integers(2 ** 32)), validate=i % (VALIDATE_EVERY // 2) == 0)
        assert all(v == "agrees" or k == "arb" for k, v in outcome.items()), outcome


# ----- the oracle itself: a planted mismatch must be reported ---------------------------------------

# a1 * 0.25 (CONSTANTS[5]): a constant every target writes as the literal 0.25
QUARTER = [("const", 0, 5, 0, 0), ("binary", 0, 2, 9, 1), ("binary", 0, 2, 9, 1)]
PLANTS = {"glsl": "0.2500001", "hlsl": "0.2500001", "wgsl": "0.2500001", "arb": "0.26"}


class _Planting:
    """A backend whose fragment text has one constant changed: a one-ulp change in the C-like
    texts (which must agree to the bit), 4% in ARB (whose oracle allows ARB_RTOL)."""

    def __init__(self, backend, old: str, new: str):
        self.backend, self.old, self.new = backend, old, new

    def __getattr__(self, name):
        return getattr(self.backend, name)

    def emit(self, program, **options):
        import dataclasses

        emitted = self.backend.emit(program, **options)
        code = emitted.stages["fragment"]
        assert self.old in code.text, code.text
        planted = dataclasses.replace(code, text=code.text.replace(self.old, self.new, 1))
        return dataclasses.replace(emitted, stages={**emitted.stages, "fragment": planted})


@pytest.mark.parametrize("target", ["glsl", "hlsl", "wgsl", "arb"])
def test_planted_mismatch_is_reported_by_the_oracle(monkeypatch, target):
    import shadeonce.fuzzing as fuzzing

    seed = 1  # odd: no derivatives or levels, so the ARB target takes part
    assert check_program(QUARTER, seed)[target] == "agrees"
    real = fuzzing.get_backend
    monkeypatch.setattr(fuzzing, "get_backend",
                        lambda t: _Planting(real(t), "0.25", PLANTS[t]) if t == target else real(t))
    with pytest.raises(AssertionError, match=f"^{target} text differs from the interpreter"):
        check_program(QUARTER, seed)


# ----- the grown language: branches, loops, ints, local arrays, functions ---------------------------

# the interpreter fetched only the channels a sample's swizzles read (here .w), not counting a
# branch that returns the whole sample, so that branch's lanes got NaN in x, y and z; the GLSL
# text reader, which has no such pruning, was right (benchmarks/fuzz.py --language, 5,000 programs)
BRANCH_RETURNS_SAMPLE = [('swizzle', 21160, 49844, 29343, 38423), ('texture', 18046, 55633, 42563, 29691),
                         ('branch', 8976, 39110, 5853, 47559)]
BRANCH_RETURNS_SAMPLE_SEED = 3347980944
# the same, in a longer program (a traced loop, a local array, a call, a gradient sample)
CALL_RETURNS_SAMPLE = [('integer', 3734, 18663, 58926, 52971), ('traced_loop', 22023, 2102, 53680, 54385), ('local_array', 35835, 26971, 33875, 1338), ('dot', 9598, 58388, 15334, 26292), ('texture_grad', 47440, 54931, 507, 37266), ('construct', 37462, 22407, 4954, 42566), ('call', 59383, 48254, 17822, 35923), ('matrix', 58729, 37640, 3703, 52586), ('construct', 8581, 22509, 53946, 62987), ('bool_logic', 16540, 7436, 49342, 54467), ('march', 56136, 12879, 10993, 64279), ('derivative', 27403, 12342, 3373, 18990), ('call', 25275, 31361, 17317, 46092), ('branch', 60044, 56925, 60147, 56246), ('ternary', 38743, 47928, 45313, 63292), ('loop', 48378, 49650, 10058, 9902), ('compare', 32054, 2845, 4739, 19989), ('construct', 37408, 28638, 64219, 37259), ('binary', 11576, 22638, 11687, 25874), ('branch', 39353, 26068, 37149, 37435), ('integer', 48825, 43217, 46775, 45577), ('swizzle', 19034, 52638, 52400, 29514)]
CALL_RETURNS_SAMPLE_SEED = 3888781757


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(recipe=fuzz.language_recipes, seed=st.integers(0, 2 ** 32 - 1))
@example(recipe=BRANCH_RETURNS_SAMPLE, seed=BRANCH_RETURNS_SAMPLE_SEED)
@example(recipe=CALL_RETURNS_SAMPLE, seed=CALL_RETURNS_SAMPLE_SEED)
def test_random_language_programs_agree_on_every_target(recipe, seed):
    """Programs with cond, fori_loop (constant and traced bounds), while_loop, int arithmetic and
    bit operations, local arrays with dynamic indices and a user function, through every target's
    text: the C-like texts to the bit, ARB within its tolerance or refused in one line."""
    check_program(recipe, seed)


def test_language_recipes_reach_every_language_op():
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(200):
        program = fuzz.recipe_effect(fuzz.random_recipe(rng, 3, 12, language=True)).trace(SCENE)
        seen |= {n.op for n in program.fragment.nodes()}
    assert fuzz.REACHED_BY_LANGUAGE <= seen, sorted(fuzz.REACHED_BY_LANGUAGE - seen)


# an output that a branch also reads was sunk into the branch by the interpreter, which then had no
# value for it at the top level (KeyError); found by benchmarks/fuzz.py --language
OUTPUT_READ_IN_A_BRANCH = [('length', 37447, 39413, 46425, 38353), ('call', 46231, 5680, 16050, 44048),
                           ('construct', 61068, 47440, 47811, 29450), ('texture_grad', 62660, 3371, 34255, 55743),
                           ('integer', 44231, 41276, 41864, 29550), ('cross', 55019, 54647, 46807, 33871),
                           ('texture', 27784, 15466, 64230, 23897), ('integer', 1769, 43896, 9168, 53038),
                           ('ternary', 60631, 835, 7817, 57091), ('branch', 3583, 16747, 28420, 34933),
                           ('branch', 57113, 50273, 24497, 31136)]


def test_an_output_a_branch_also_reads_stays_at_the_top_level():
    outcome = check_program(OUTPUT_READ_IN_A_BRANCH, 1916392284)
    assert {outcome[t] for t in ("glsl", "hlsl", "wgsl")} == {"agrees"}
