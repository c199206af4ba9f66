"""Benchmark: the whole process of `shadeonce emit EFFECT --target glsl --no-validate`, as a user
runs it, beside baselines measured in the same run: `python -c pass` (the interpreter alone) and
`python -c "import numpy"` (the one heavy library every command needs: the DSL's op table and the
interpreter are NumPy). Target (issue 14): under 0.3 s.

Each command runs --runs times after one warm-up run; the medians are printed with their ratio
to `python -c pass`. Bytecode caches are allowed to be written (PYTHONDONTWRITEBYTECODE is
removed from the environment), as on a user's machine: without them every run compiles
shadeonce's sources again. `shadeonce` alone (the overview) is timed too.

    .venv/bin/python benchmarks/compile_process.py [--runs 9]
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET_S = 0.3


def wall(command: list[str], runs: int, env: dict) -> list[float]:
    subprocess.run(command, cwd=ROOT, env=env, check=True, capture_output=True)  # warm: caches, page cache
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(command, cwd=ROOT, env=env, check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=9)
    args = parser.parse_args()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    python = sys.executable
    with tempfile.TemporaryDirectory(prefix="shadeonce-bench-") as out:
        rows = [
            ("python -c pass", [python, "-c", "pass"]),
            ("python -c 'import numpy'", [python, "-c", "import numpy"]),
            ("shadeonce (overview)", [python, "-m", "shadeonce"]),
            ("shadeonce emit --target glsl --no-validate",
             [python, "-m", "shadeonce", "emit", "examples/view_dependent_bump.py", "--target", "glsl",
              "--no-validate", "--out", out]),
        ]
        results = [(label, wall(command, args.runs, env)) for label, command in rows]
    base = statistics.median(results[0][1])
    print(f"whole-process wall time, median of {args.runs} runs after one warm-up (target {TARGET_S} s for emit)")
    print(f"  {'command':45s} {'median s':>9s} {'spread':>8s} {'x pass':>7s}")
    for label, times in results:
        median = statistics.median(times)
        spread = (max(times) - min(times)) / median
        print(f"  {label:45s} {median:9.3f} {spread * 100:7.1f}% {median / base:7.2f}")
    emit = statistics.median(results[-1][1])
    print(f"emit: {emit:.3f} s, {'meets' if emit < TARGET_S else 'misses'} the {TARGET_S} s target; "
          f"{emit - statistics.median(results[1][1]):.3f} s above importing numpy")
    return 0


if __name__ == "__main__":
    sys.exit(main())
