"""benchmarks/mutants.py's catalogue is not stale: every mutation's site is in the current tree
exactly once (or first after a unique anchor), changes it, and names test files that exist."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _mutants():
    spec = importlib.util.spec_from_file_location("benchmarks_mutants", ROOT / "benchmarks" / "mutants.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["benchmarks_mutants"] = module  # dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


MUTANTS = _mutants()


@pytest.mark.parametrize("mutation", MUTANTS.CATALOGUE, ids=lambda m: m.name)
def test_every_site_is_found_once(mutation):
    text = (ROOT / mutation.path).read_text()
    mutated = mutation.apply(text)
    assert mutated != text and len(mutated.splitlines()) == len(text.splitlines())
    for selection in mutation.tests:
        assert (ROOT / selection.split("::")[0]).is_file(), selection


def test_the_catalogue_spans_the_layers():
    names = [m.name for m in MUTANTS.CATALOGUE]
    assert len(names) == len(set(names)) and len(names) >= 30
    layers = {m.path.split("/")[0] for m in MUTANTS.CATALOGUE}
    assert layers >= {"dsl", "backends", "shadeonce"}
    files = {m.path for m in MUTANTS.CATALOGUE}
    for wanted in ("dsl/types.py", "dsl/ops.py", "dsl/ir.py", "dsl/interp.py", "dsl/scene.py", "backends/clike.py",
                   "backends/glsl.py", "backends/hlsl.py", "backends/wgsl.py", "backends/grammars/common.lark",
                   "shadeonce/check.py", "shadeonce/stability.py", "shadeonce/fuzzing.py", "shadeonce/compile.py"):
        assert wanted in files, wanted
    assert any(p.startswith("backends/arb") for p in files) and any(p.startswith("dsl/passes/") for p in files)


def test_a_stale_site_is_an_error_not_a_kill():
    mutation = MUTANTS.Mutation("planted", "x.py", "a = 1", "a = 2", ("tests/test_dsl.py",))
    assert mutation.apply("b = 0\na = 1\n") == "b = 0\na = 2\n"
    for text in ("b = 0\n", "a = 1\na = 1\n"):
        with pytest.raises(MUTANTS.SiteError):
            mutation.locate(text)
    anchored = MUTANTS.Mutation("planted", "x.py", "a = 1", "a = 2", ("tests/test_dsl.py",), after="def g")
    assert anchored.apply("def f\na = 1\ndef g\na = 1\n") == "def f\na = 1\ndef g\na = 2\n"
    with pytest.raises(MUTANTS.SiteError):
        anchored.locate("def g\ndef g\na = 1\n")
