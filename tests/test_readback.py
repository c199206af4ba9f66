"""The text readers: every target's emitted code, parsed with lark and run with NumPy, computes
what the interpreter computes; a mutated text (a swizzle, a parenthesis, a write mask, a matrix
layout, a packed component) does not; and the parse counts what the backends count."""
from __future__ import annotations

import dataclasses
import itertools
import re
import types
from pathlib import Path

import numpy as np
import pytest

import dsl
from backends import get_backend
from backends.clike import TextureCall
from backends.common import BackendError
from backends.readback import evaluate_stage_text, text_counts
from backends.readback_arb import ARB_OPS, ArbReadError
from backends.readback_clike import DIALECTS, ReadbackError
from dsl.host import prepare_inputs, user_inputs
from dsl.interp import evaluate
from dsl.ops import OPS, SAMPLING_OPS
from dsl.pipeline import build

ROOT = Path(__file__).resolve().parent.parent
SCENES = sorted(p.stem for p in (ROOT / "examples" / "scenes").glob("*.toml"))
TARGETS = ("glsl", "hlsl", "wgsl", "arb")
N = 256  # a multiple of 4: derivatives and implicit levels of detail are taken over 2x2 quads
# fp32 text against the fp32 interpreter: the C-like texts run the same ops in the same order, so
# they agree to the bit; ARB fuses and reorders (MAD, DPH, rows of matrices), a few ULP of O(1)
TOLERANCE = {"glsl": 0.0, "hlsl": 0.0, "wgsl": 0.0, "arb": 2e-6}


def scene(name: str) -> dsl.Scene:
    return dsl.load_scene(str(ROOT / "examples" / "scenes" / f"{name}.toml"))


def random_inputs(program, kind: str, n: int = N, seed: int = 7) -> dict:
    """In-domain inputs for one stage, as the interpreter takes them (derived uniforms computed)."""
    rng = np.random.default_rng(seed)
    given = {}
    for node in user_inputs(program, kind):
        role, name = node.attr
        t = node.type
        if role in ("attribute", "varying"):
            given[name] = rng.uniform(-1.0, 2.0, (n, t.size)) if name == "uv" else rng.normal(size=(n, t.size))
        elif role == "texture":
            given[name] = rng.uniform(0.0, 1.0, (8, 8, 4))
        elif name == "threshold_deg":
            given[name] = np.float64(rng.uniform(0.0, 60.0))
        else:
            given[name] = rng.uniform(0.1, 1.0, t.shape) if t.shape else np.float64(rng.uniform(0.1, 1.0))
    return prepare_inputs(program, kind, given)


@pytest.fixture(scope="module")
def programs(flagship):
    return {name: build(flagship, scene(name)) for name in SCENES}


@pytest.fixture(scope="module")
def emitted(programs):
    out = {}
    for name, program in programs.items():
        for target in TARGETS:
            backend = get_backend(target)
            try:
                out[name, target] = backend.emit(program, spirv_counts=False) if target != "arb" else backend.emit(program)
            except BackendError:
                assert (name, target) == ("height_map", "arb"), (name, target)  # 5 texture indirections > 4
    return out


def max_error(got: dict, want: dict) -> float:
    assert got.keys() == want.keys()
    worst = 0.0
    for name in want:
        assert got[name].shape == want[name].shape, (name, got[name].shape, want[name].shape)
        assert np.isfinite(got[name]).all(), f"{name}: the text computes NaN or infinity"
        worst = max(worst, float(np.abs(got[name].astype(np.float64) - want[name]).max()))
    return worst


# ----- the flagship's text computes the interpreter's values -------------------------------------

@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("scene_name", ["default", "beach", "everything"])
@pytest.mark.parametrize("kind", ["vertex", "fragment"])
def test_flagship_text_agrees_with_the_interpreter(programs, emitted, target, scene_name, kind):
    program = programs[scene_name]
    inputs = random_inputs(program, kind)
    want = evaluate(program.stage(kind), inputs, "fp32")
    got = evaluate_stage_text(target, emitted[scene_name, target], kind, inputs)
    assert all(v.dtype == np.float32 for v in got.values())
    assert max_error(got, want) <= TOLERANCE[target]


@pytest.mark.parametrize("target", TARGETS)
def test_fp64_text_agrees_with_the_fp64_interpreter(programs, emitted, target):
    program = programs["world_space"]
    inputs = random_inputs(program, "fragment", seed=11)
    want = evaluate(program.fragment, inputs, "fp64")
    got = evaluate_stage_text(target, emitted["world_space", target], "fragment", inputs, precision="fp64")
    assert all(v.dtype == np.float64 for v in got.values())
    assert max_error(got, want) < 1e-12


@pytest.mark.parametrize("name", SCENES)
def test_every_scene_and_target_text_agrees(programs, emitted, name):
    program = programs[name]
    for target in TARGETS:
        if (name, target) not in emitted:
            continue
        for kind in ("vertex", "fragment"):
            inputs = random_inputs(program, kind, n=64, seed=3)
            want = evaluate(program.stage(kind), inputs, "fp32")
            got = evaluate_stage_text(target, emitted[name, target], kind, inputs)
            assert max_error(got, want) <= TOLERANCE[target], (target, kind)


# ----- the parse is a second source of the counts ---------------------------------------------------

@pytest.mark.parametrize("name", SCENES)
def test_parsed_counts_equal_the_backends_counts(emitted, name):
    checked = 0
    for target in TARGETS:
        if (name, target) not in emitted:
            continue
        for kind, code in emitted[name, target].stages.items():
            own = {k: code.counts.as_dict()[k] for k in ("total", "alu", "tex", "temporaries")}
            assert text_counts(target, emitted[name, target], kind) == own, (target, kind)
            checked += 1
    assert checked >= 6


# ----- a mutated text is caught ------------------------------------------------------------------

def mutate(emitted, kind: str, pattern: str, replacement: str, count: int = 1):
    code = emitted.stages[kind]
    text, made = re.subn(pattern, replacement, code.text, count=count)
    assert made, f"the mutation {pattern!r} found nothing to change"
    return dataclasses.replace(emitted, stages={**emitted.stages, kind: dataclasses.replace(code, text=text)})


MUTATIONS = {
    "glsl": [("fragment", r"light\.xy \*", "light.yx *"),  # a swapped swizzle
             ("fragment", r"albedo\.xyz \* \(ambient \+ light_color \* diffuse\)",
              "albedo.xyz * ambient + light_color * diffuse"),  # dropped parentheses
             ("vertex", r"layout\(location = 0\) in vec3 position", "layout(location = 1) in vec3 position"),
             ("vertex", r"location = 0\) in vec3 position;\nlayout\(location = 1\) in vec3 normal;",
              "location = 1) in vec3 position;\nlayout(location = 0) in vec3 normal;"),  # swapped locations
             ("fragment", r"dot\(view, light\)", "dot(view, view)")],
    "hlsl": [("fragment", r"light\.xy \*", "light.yx *"),
             ("fragment", r"albedo\.xyz \* \(ambient \+ light_color \* diffuse\)",
              "albedo.xyz * ambient + light_color * diffuse"),
             ("vertex", r"column_major float4x4 model", "row_major float4x4 model"),  # matrix layout
             ("fragment", r"packoffset\(c1\.x\)", "packoffset(c0.y)")],  # a mis-packed cbuffer
    "wgsl": [("fragment", r"light\.xy \*", "light.yx *"),
             ("fragment", r"albedo\.xyz \* \(so_fragment_uniforms\.ambient \+ so_fragment_uniforms\.light_color \* "
                          r"diffuse\)", "albedo.xyz * so_fragment_uniforms.ambient + so_fragment_uniforms.light_color "
                                        "* diffuse"),
             ("vertex", r"@location\(0\) position", "@location(1) position"),
             ("vertex", r"@location\(0\) position: vec3<f32>,\n    @location\(1\) normal",
              "@location(1) position: vec3<f32>,\n    @location(0) normal")],
    "arb": [("fragment", r"MAD R1\.xy, R2\.xyyy", "MAD R1.x, R2.xyyy"),  # a narrowed write mask
            ("fragment", r"MUL R2\.w, view_ts\.z", "MUL R2.w, view_ts.y"),  # a swapped swizzle
            ("fragment", r"-strength\.x", "-strength.y"),  # a packed scalar read from an unused component
            ("vertex", r"DP4 result\.position\.x, view_proj\[0\]", "DP4 result.position.x, view_proj[1]"),
            ("fragment", r"MUL_SAT", "MUL")],  # a dropped saturation
}


@pytest.mark.parametrize("target,index", [(t, i) for t, ms in MUTATIONS.items() for i in range(len(ms))])
def test_a_mutated_text_is_caught(programs, emitted, target, index):
    kind, pattern, replacement = MUTATIONS[target][index]
    program = programs["default"]
    inputs = random_inputs(program, kind, seed=5)
    want = evaluate(program.stage(kind), inputs, "fp32")
    original = emitted["default", target]
    assert max_error(evaluate_stage_text(target, original, kind, inputs), want) <= TOLERANCE[target]
    mutated = mutate(original, kind, pattern, replacement)
    try:
        got = evaluate_stage_text(target, mutated, kind, inputs)
    except (ReadbackError, ArbReadError) as err:  # e.g. a location no declaration has
        assert re.match(r"shader\.\w+(:\d+)?", str(err)), err
        return
    diffs = [np.nan_to_num(np.abs(got[k].astype(np.float64) - want[k]), nan=np.inf).max() for k in want]
    assert max(diffs) > 1e-3, f"the mutation {pattern!r} -> {replacement!r} went unnoticed"


def test_hlsl_row_major_changes_only_the_vertex_result_through_the_matrix(programs, emitted):
    """The layout qualifier is read: row_major transposes the uploaded matrix, so mul(M, v) changes."""
    program = programs["default"]
    inputs = random_inputs(program, "vertex")
    inputs["model"] = np.eye(4)  # a symmetric matrix reads the same either way
    mutated = mutate(emitted["default", "hlsl"], "vertex", r"column_major float4x4 model", "row_major float4x4 model")
    got = evaluate_stage_text("hlsl", mutated, "vertex", inputs)
    assert max_error(got, evaluate(program.vertex, inputs, "fp32")) == 0.0


# ----- the readers' words match the writers' spellings --------------------------------------------

def _spelled_calls(template: str) -> list[tuple[str, int]]:
    """(function name, argument count) of the outermost call in a spelling template."""
    m = re.fullmatch(r"\(?(?:\{tex\}\.)?([A-Za-z_]\w*)\((.*)\)\)?", template)
    if m is None:
        return []
    args = [a for a in re.split(r",\s*", m.group(2)) if a]
    return [(m.group(1), len(args))]


@pytest.mark.parametrize("dialect", ["glsl", "hlsl", "wgsl"])
def test_every_spelled_builtin_reads_back_as_its_op(dialect):
    writer = get_backend(dialect).dialect
    reader = DIALECTS[dialect]
    checked = 0
    for name, row in OPS.items():
        spelling = row.spell.get(writer.name) or (row.spell.get("c") if not row.infix else None)
        if writer.vector_compare_key and writer.vector_compare_key in row.spell:
            spelling = row.spell[writer.vector_compare_key]
        for callee, _arity in _spelled_calls(spelling or ""):
            if callee in reader.types or "{args}" in spelling:  # a constructor, perhaps transposed: read as one
                continue
            assert callee in reader.builtins, f"{dialect} writes {name} as {callee}, which the reader does not know"
            meant = [op for op, _ in reader.builtins[callee]]
            if name == "saturate" and meant == ["clamp"]:  # GLSL's clamp(x, 0.0, 1.0): the same values
                x = (np.linspace(-2, 2, 41),)
                same = OPS["clamp"].numpy(None, None, x, (0.0,), (1.0,))[0] == OPS["saturate"].numpy(None, None, x)[0]
                assert same.all()
            else:
                assert name in meant, (dialect, name, callee)
            checked += 1
    extra = {"sample": 0, "sample_bias": 1, "sample_lod": 1, "sample_grad": 2}
    # texture_size and texel_fetch read back once the readers read integers
    for op, kind, stage in itertools.product(SAMPLING_OPS, ("2d", "cube", "3d", "2d_shadow"), ("fragment", "vertex")):
        node = types.SimpleNamespace(op=op, attr=None)  # what texture_call reads of the node
        call = TextureCall(node, kind, stage, "tex", "smp", ["uv"] + ["x"] * extra[op], ("uv", 10), ValueError)
        try:
            text = writer.texture_call(call)
        except ValueError:  # a form the target refuses (a bias in a vertex stage, a depth comparison's level)
            continue
        callee, arity = _spelled_calls(text.replace("tex.", "{tex}."))[0]
        assert reader.texture_calls[callee, arity][0] in (op, "sample_lod"), (dialect, op, kind, text)
        checked += 1
    assert checked > 40


def test_arb_mnemonics_mean_the_op_rows_that_name_them():
    for name, row in OPS.items():
        if row.arb in ARB_OPS:
            assert ARB_OPS[row.arb] == name, (row.arb, name)
    assert {row.arb for row in OPS.values() if row.arb} <= set(ARB_OPS) | {"RSQ", "LG2", "TEX", "TXB"}


# ----- bad text is a clear error --------------------------------------------------------------------

@pytest.mark.parametrize("target", TARGETS)
def test_unreadable_text_names_the_file_and_line(programs, emitted, target):
    code = emitted["default", target].stages["fragment"]
    lines = code.text.splitlines()
    broken = next(i for i, line in enumerate(lines) if re.search(r"(=|MUL|MAD) .*[;]", line) and "PARAM" not in line)
    lines[broken] = lines[broken].replace(";", " $;", 1)
    bad = dataclasses.replace(emitted["default", target],
                              stages={**emitted["default", target].stages,
                                      "fragment": dataclasses.replace(code, text="\n".join(lines) + "\n")})
    inputs = random_inputs(programs["default"], "fragment")
    with pytest.raises((ReadbackError, ArbReadError)) as err:
        evaluate_stage_text(target, bad, "fragment", inputs)
    assert f":{broken + 1}:" in str(err.value), str(err.value)


def test_a_missing_input_is_named(programs, emitted):
    inputs = random_inputs(programs["default"], "fragment")
    del inputs["strength"]
    for target in TARGETS:
        with pytest.raises((ReadbackError, ArbReadError), match="strength"):
            evaluate_stage_text(target, emitted["default", target], "fragment", inputs)


# ----- the readers' precedence against the writer's table (dsl.ops precedence) -------------------

INFIX = {name: row for name, row in OPS.items() if row.infix}  # + - * / < <= > >= == !=
ARITHMETIC = [name for name, row in INFIX.items() if not name.startswith(("l", "g", "e", "n"))]
NEG_PRECEDENCE = OPS["neg"].precedence


def _probe(dialect: str, expression: str) -> str:
    """A smallest file of the dialect whose one statement stores `expression`."""
    return {"glsl": "#version 330 core\nvoid main()\n{\n    float r = %s;\n}\n",
            "hlsl": "float f()\n{\n    float r = %s;\n}\n",
            "wgsl": "fn f() -> f32\n{\n    let r = %s;\n}\n"}[dialect] % expression


def _shape(tree) -> object:
    """A parse as nested tuples of rule names, with parentheses and names dropped: (add, (neg, a), b)."""
    from lark import Token

    if isinstance(tree, Token):
        return str(tree)
    kind = str(tree.data).rsplit("__", 1)[-1]
    if kind == "parenthesized":
        return _shape(tree.children[0])
    if kind == "name":
        return str(tree.children[0])
    return (kind, *(_shape(c) for c in tree.children))


def _read_expression(dialect: str, expression: str):
    from backends.readback_clike import parse

    tree = parse(dialect, _probe(dialect, expression))
    statement = next(t for t in tree.iter_subtrees_topdown() if str(t.data).rsplit("__", 1)[-1] in ("local", "let"))
    return _shape(statement.children[-1])


def _by_precedence(first: str, second: str):
    """How `a first b second c` groups by the op table: the tighter op first; equals associate left."""
    if OPS[second].precedence > OPS[first].precedence:
        return (first, "a", (second, "b", "c"))
    return (second, (first, "a", "b"), "c")


@pytest.mark.parametrize("dialect", ["glsl", "hlsl", "wgsl"])
def test_readers_group_infix_operators_as_the_op_table_says(dialect):
    """Every pair of infix operators, and unary minus before each, read back grouped as the op
    table's precedences say the writer meant them (`-a + b` is (-a) + b, never -(a + b))."""
    checked = 0
    for first in INFIX:
        for second in INFIX:
            if not ({first, second} & set(ARITHMETIC)):
                continue  # a comparison of comparisons is not well typed; the writer never writes one
            text = f"a {INFIX[first].infix} b {INFIX[second].infix} c"
            assert _read_expression(dialect, text) == _by_precedence(first, second), (dialect, text)
            checked += 1
        assert INFIX[first].precedence < NEG_PRECEDENCE
        text = f"-a {INFIX[first].infix} b"
        assert _read_expression(dialect, text) == (first, ("neg", "a"), "b"), (dialect, text)
        text = f"a {INFIX[first].infix} -b"
        assert _read_expression(dialect, text) == (first, "a", ("neg", "b")), (dialect, text)
    assert _read_expression(dialect, "-(a + b)") == ("neg", ("add", "a", "b"))
    assert checked == len(INFIX) ** 2 - (len(INFIX) - len(ARITHMETIC)) ** 2


def _nested_expressions(f):
    """Every arithmetic op nested in every other on either side, and minus on either operand: the
    values that tell one grouping from another (a, b, c distinct and of mixed sign)."""
    a, b, c = (f.varying(name, float) for name in ("pa", "pb", "pc"))
    fns = {"add": lambda x, y: x + y, "sub": lambda x, y: x - y, "mul": lambda x, y: x * y, "div": lambda x, y: x / y}
    values = []
    for outer in fns.values():
        for inner in fns.values():
            values += [outer(inner(a, b), c), outer(a, inner(b, c))]
        values += [outer(-a, b), outer(a, -b), -outer(a, b)]
    for compare in (lambda x, y: x < y, lambda x, y: x >= y, lambda x, y: x == y):
        values.append(dsl.select(compare(a + b, c * a), a - b, c / b))
    return values


def _grouping_program(index: int):
    """A program whose colour is the index-th nested expression alone: nothing is shared, so no
    temporary hides the nesting and the writer's parentheses are all there is."""
    def vertex(v, scene):
        v.position(dsl.vec4(v.attribute("position", dsl.vec3), 1.0))
        for name in ("pa", "pb", "pc"):
            v.out(name, v.attribute("attr_" + name, float))

    def fragment(f, scene):
        f.out("color", dsl.vec4(_nested_expressions(f)[index], 0.0, 0.0, 1.0))

    return dsl.Effect("groupings", vertex, fragment).trace(dsl.Scene(name="groupings", constants=()))


def test_written_groupings_read_back_as_traced():
    """The writer parenthesizes by the op table; the readers must read each nesting back as the
    traced program (not optimized, so nothing reorders it), to the bit, in every C-like dialect."""
    rng = np.random.default_rng(4)
    inputs = {name: rng.uniform(-3, 3, 64) for name in ("pa", "pb", "pc")}
    count = len(_nested_expressions(dsl.FragmentStage()))
    for index in range(count):
        program = _grouping_program(index)
        assert not [n for n in program.fragment.nodes() if n.op != "input" and len(
            [m for m in program.fragment.nodes() if n in m.args]) > 1 and n.op != "const"], "a value is shared"
        want = evaluate(program.fragment, inputs, "fp32")["color"]
        for target in ("glsl", "hlsl", "wgsl"):
            emitted = get_backend(target).emit(program, spirv_counts=False)
            assert not emitted.stages["fragment"].bindings["temporaries"], target
            got = evaluate_stage_text(target, emitted, "fragment", inputs)["color"]
            assert np.array_equal(got, want, equal_nan=True), (target, emitted.stages["fragment"].text)
