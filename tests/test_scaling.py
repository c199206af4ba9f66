"""Compile cost (issue 14, item 6): effects of any size compile without recursion, ARB refuses
what exceeds its limits in one line, `emit --no-validate` runs no external tool and imports only
what it needs, `check` compiles a target once, `bench --compile` reports every phase."""
from __future__ import annotations

import json
import re
import subprocess
import sys
import types
from pathlib import Path

import pytest

import backends.clike as clike
import backends.common as common
from dsl.pipeline import build
from dsl.scene import Scene
from shadeonce import cli, compile_bench
from shadeonce import compile as compiler

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
CLIKE = ["glsl", "hlsl", "wgsl"]
BENCH = Scene(name="bench", constants=())
DEFAULT_LIMIT = 1000  # CPython's default recursion limit


@pytest.fixture
def default_recursion_limit():
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(DEFAULT_LIMIT)
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def deepest_parentheses(text: str) -> int:
    depth = deepest = 0
    for c in text:
        depth += (c == "(") - (c == ")")
        deepest = max(deepest, depth)
    return deepest


def test_a_100000_node_chain_emits_for_every_clike_target_and_arb_refuses_it(default_recursion_limit):
    program = build(compile_bench.chain_effect(100_000), BENCH)
    assert len(program.fragment.nodes()) >= 100_000
    emitted = compiler.emit_targets(program, CLIKE, validate=False, spirv_counts=False)
    for target in CLIKE:
        fragment = emitted[target].stages["fragment"]
        assert fragment.counts.alu >= 100_000 - 10, target  # every step is written, none lost
        # each statement nests at most MAX_INLINE_DEPTH values: no compiler meets a 50,000-deep expression
        longest = max(fragment.text.splitlines(), key=len)
        assert deepest_parentheses(longest) <= clike.MAX_INLINE_DEPTH + 2, target
    with pytest.raises(compiler.UserError) as refused:
        compiler.emit_targets(program, ["arb"], validate=False)
    message = str(refused.value)
    assert "\n" not in message
    assert re.search(r"at least \d{5} instructions exceed the 72 allowed by ARBfp1\.0", message), message


def test_a_chain_of_normalizes_emits_for_every_target(default_recursion_limit):
    program = build(compile_bench.normalize_chain_effect(2_000), BENCH)  # ~14 times the old limit of ~140
    emitted = compiler.emit_targets(program, CLIKE, validate=False, spirv_counts=False)
    assert all(emitted[t].stages["fragment"].counts.alu > 2_000 for t in CLIKE)
    with pytest.raises(compiler.UserError, match=r"at least \d+ instructions exceed the 72 allowed"):
        compiler.emit_targets(program, ["arb"], validate=False)


def test_the_recursion_check_can_fail(default_recursion_limit, monkeypatch):
    """The planted bug: without the nesting bound the writer recurses once per chain step."""
    monkeypatch.setattr(clike, "MAX_INLINE_DEPTH", 10 ** 9)
    program = build(compile_bench.chain_effect(4_000), BENCH)
    with pytest.raises(RecursionError):
        compiler.emit_targets(program, ["glsl"], validate=False, spirv_counts=False)


def test_a_deep_chain_split_into_temporaries_is_valid_code_for_each_validator():
    """The temporaries the nesting bound adds compile: glslangValidator for GLSL and HLSL, naga for WGSL."""
    program = build(compile_bench.chain_effect(400), BENCH)
    emitted = compiler.emit_targets(program, CLIKE, validate=True)
    assert all("so_add_" in emitted[t].stages["fragment"].text for t in CLIKE)


def test_arb_still_writes_a_chain_that_fits(default_recursion_limit):
    program = build(compile_bench.chain_effect(60), BENCH)
    emitted = compiler.emit_targets(program, ["arb"], validate=True)
    assert emitted["arb"].stages["fragment"].text.count("MAD") == 30  # one MAD per x*a+b step


# ----- process cost ---------------------------------------------------------------------------------

def test_emit_no_validate_runs_no_external_tool(tmp_path, monkeypatch):
    ran = []

    def refuse(name, *args, **kwargs):
        ran.append(name)
        raise AssertionError(f"--no-validate ran {name}")

    monkeypatch.setattr(common, "run_tool", refuse)
    monkeypatch.setattr(subprocess, "Popen", lambda *a, **k: refuse(a[0][0] if a and a[0] else "a process"))
    out = tmp_path / "out"
    code = cli.main(["emit", str(FLAGSHIP), "--target", "all", "--no-validate", "--no-cache", "--jobs", "1",
                     "--out", str(out)])
    assert code == 0 and ran == []
    reflection = json.loads((out / "view_dependent_bump.json").read_text())
    assert reflection["spirv_counts"] == compiler.SPIRV_LEFT_OUT
    counts = reflection["targets"]["glsl"]["stages"]["fragment"]["counts"]
    assert "spirv_alu" not in counts and counts["total"] > 0


def test_emit_with_validation_keeps_the_spirv_column(tmp_path):
    out = tmp_path / "out"
    assert cli.main(["emit", str(FLAGSHIP), "--target", "glsl", "--no-cache", "--jobs", "1", "--out", str(out)]) == 0
    reflection = json.loads((out / "view_dependent_bump.json").read_text())
    assert "spirv_counts" not in reflection
    assert reflection["targets"]["glsl"]["stages"]["fragment"]["counts"]["spirv_alu"] > 0


def test_a_command_imports_only_its_own_module(tmp_path):
    script = ("import sys; from shadeonce.cli import main; "
              f"code = main(['emit', {str(FLAGSHIP)!r}, '--target', 'glsl', '--no-validate', '--out', {str(tmp_path)!r}]); "
              "heavy = sorted(m for m in ('matplotlib', 'wgpu', 'OpenGL', 'lark', 'shadeonce.tradeoff', "
              "'shadeonce.preview', 'shadeonce.check', 'shadeonce.stability') if m in sys.modules); "
              "print(code, heavy)")
    run = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split("\n")[-2] == "0 []", run.stdout


def test_the_one_line_summaries_are_the_modules_docstrings():
    import importlib

    for name, path in cli.COMMANDS.items():
        assert cli.summary(name) == cli.module_summary(importlib.import_module(path)), name


# ----- check compiles once, bench --compile ---------------------------------------------------------

def test_check_compiles_the_hlsl_once_for_all_batches(monkeypatch):
    from shadeonce import check

    program = build(compiler.load_effect(str(FLAGSHIP)), Scene())
    emitted = compiler.emit_targets(program, ["hlsl"], validate=False, spirv_counts=False)
    ran = []
    tool = common.run_tool
    monkeypatch.setattr(common, "run_tool", lambda name, *a, **k: ran.append(name) or tool(name, *a, **k))
    report = check.compare(program, emitted, samples=3 * 32_768, columns=("driver",))
    assert report.ok
    batches = len(check.fragment_batches(program, 3 * 32_768, 0))
    assert batches >= 3
    assert len(ran) <= 4, ran  # HLSL to SPIR-V, spirv-opt, the pass-through vertex stage: once each


def test_bench_compile_reports_every_phase_as_json(capsys):
    args = types.SimpleNamespace(effect=str(FLAGSHIP), scene=None, target="glsl,arb", json=True, compile_repeats=3)
    assert compile_bench.run_compile_bench(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["effect"] == "view_dependent_bump" and data["scene"] == "default"
    phases = data["phases"]
    assert list(phases) == ["trace", "specialize", "fold", "simplify", "guards", "preshade", "dce", "emit glsl",
                            "emit arb"]
    for phase in phases.values():
        assert phase["median_s"] > 0 and phase["spread"] >= 0 and phase["repeats"] == 3


def test_bench_compile_refuses_bad_input_in_one_line():
    args = types.SimpleNamespace(effect="no/such/effect.py", scene=None, target="glsl", json=False,
                                 compile_repeats=3)
    with pytest.raises(compiler.UserError, match="no/such/effect.py: no such effect file"):
        compile_bench.run_compile_bench(args)
    args.effect, args.compile_repeats = str(FLAGSHIP), 0
    with pytest.raises(compiler.UserError, match="--compile-repeats 0"):
        compile_bench.run_compile_bench(args)


def test_phase_times_measure_with_the_given_clock():
    """A clock that advances one second per reading: every phase takes exactly one tick."""
    ticks = iter(range(10 ** 6))
    times = compile_bench.phase_times(compile_bench.chain_effect(20), BENCH, ["glsl"], 2,
                                      clock=lambda: float(next(ticks)))
    assert set(times) >= {"trace", "fold", "emit glsl"}
    assert all(values == [1.0, 1.0] for values in times.values())


def test_scaling_slope_of_a_known_power_law():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import compile_scaling
    finally:
        sys.path.pop(0)
    assert compile_scaling.slope([(10, 1.0), (100, 10.0), (1000, 100.0)]) == pytest.approx(1.0)
    assert compile_scaling.slope([(10, 1.0), (100, 100.0)]) == pytest.approx(2.0)


# ----- the interpreter's reuse of buffers and textures ----------------------------------------------

def _random_inputs(stage, n: int, seed: int) -> dict:
    import numpy as np

    rng = np.random.default_rng(seed)
    inputs = {}
    for node in stage.inputs:
        role, name = node.attr
        t = node.type
        if t.is_texture:
            inputs[name] = rng.uniform(size=(8, 8, 4))
        elif role == "uniform":
            inputs[name] = rng.uniform(-1.0, 1.0, size=t.shape)
        else:
            inputs[name] = rng.uniform(-1.0, 1.0, size=(n, t.size))
    return inputs


@pytest.mark.parametrize("precision", ["fp16", "fp32", "fp64"])
@pytest.mark.parametrize("which", ["flagship", "assorted", "lights"])
def test_in_place_evaluation_gives_the_same_bits_as_keeping_every_value(which, precision):
    """evaluate() overwrites arrays nothing reads again and fetches only the channels swizzles pick;
    evaluate_node_values() keeps every value (no reuse, every channel): the outputs must be equal bit for bit."""
    import numpy as np

    from dsl.interp import _plan, evaluate, evaluate_node_values
    from small_effects import ASSORTED

    effect = {"flagship": compiler.load_effect(str(FLAGSHIP)), "assorted": ASSORTED,
              "lights": compile_bench.lights_effect(5)}[which]
    stage = build(effect, Scene(name="any", constants=())).fragment
    inputs = _random_inputs(stage, 64, seed=3)
    reused = evaluate(stage, inputs, precision)
    kept = evaluate_node_values(stage, inputs, precision)
    assert _plan(stage).reuse or which == "assorted"  # the flagship and the lights do reuse buffers
    for out in stage.outputs:
        expected = np.stack([np.broadcast_to(c, (64,)) for c in kept[id(out.node)]], axis=1)
        assert np.array_equal(reused[out.name].view(np.uint8), expected.astype(reused[out.name].dtype).view(np.uint8))
    again = evaluate(stage, inputs, precision)  # the inputs were not overwritten
    assert all(np.array_equal(again[k].view(np.uint8), reused[k].view(np.uint8)) for k in reused)


def test_a_texture_changed_in_place_is_sampled_anew():
    import numpy as np

    from dsl.interp import evaluate

    stage = build(compiler.load_effect(str(FLAGSHIP)), Scene()).fragment
    inputs = _random_inputs(stage, 16, seed=5)
    first = evaluate(stage, inputs, "fp64")["color"]
    assert np.array_equal(evaluate(stage, inputs, "fp64")["color"], first)
    inputs["albedo_map"] *= 0.5  # the same array object, other texels
    second = evaluate(stage, inputs, "fp64")["color"]
    assert np.allclose(second[:, 3], first[:, 3] * 0.5)
