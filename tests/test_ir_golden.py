"""The flagship's IR text, traced and optimized for the default scene, as golden files.

The text form is the contract every backend starts from; a change in tracing or in a pass
shows up here as a readable diff (rerun with --update-golden and review it).
"""
from __future__ import annotations

import os
import subprocess
import sys

import dsl
from dsl.ir import program_text
from dsl.pipeline import build

from conftest import FLAGSHIP, ROOT


def test_flagship_ir(golden, flagship):
    program = build(flagship, dsl.DEFAULT_SCENE, check=True)
    golden("ir/view_dependent_bump.txt", program_text(program))


def test_flagship_traced_ir(golden, flagship):
    program = flagship.trace(dsl.DEFAULT_SCENE)
    golden("ir/view_dependent_bump.traced.txt", program_text(program))


def test_flagship_ir_with_locations(golden):
    # A node keeps the location where it was first made, and nodes are shared process-wide, so
    # a fresh interpreter is what makes the locations depend on the effect file alone.
    script = (
        "import runpy, dsl\n"
        "from dsl.pipeline import build\n"
        f"effect = runpy.run_path({os.path.relpath(FLAGSHIP, ROOT)!r})['effect']\n"
        "print(dsl.program_text(build(effect, dsl.DEFAULT_SCENE), with_locations=True), end='')\n"
    )
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "# examples/view_dependent_bump.py:" in done.stdout
    golden("ir/view_dependent_bump.locations.txt", done.stdout)
