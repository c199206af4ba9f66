"""Variants per second for the example scenes: one worker and all workers, cold cache and warm cache.

Each variant is what `shadeonce emit --scene S` builds: trace, specialize, optimize, emit every
target, validate each (glslangValidator, naga on lavapipe, Mesa's ARB assembler), the reflection
file and the saving report. A cold run starts from an empty cache folder; the warm run repeats it
with the cache the cold run filled. A scene that does not build is named and left out.

    .venv/bin/python benchmarks/variants.py [--jobs N] [--repeat R] [--no-validate]
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from shadeonce import compile as compiler  # noqa: E402
from shadeonce import variants  # noqa: E402

FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"


def buildable_scenes(targets: list[str]) -> list[str]:
    scenes = []
    for path in sorted((ROOT / "examples" / "scenes").glob("*.toml")):
        try:
            variants.build_variant(variants.Job(str(FLAGSHIP), str(path), tuple(targets), False, False))
        except compiler.UserError as err:
            print(f"left out {path.name}: {err}", file=sys.stderr)
            continue
        scenes.append(str(path))
    return scenes


def timed(scenes: list[str], targets: list[str], jobs: int, cache: Path, validate: bool) -> tuple[float, int]:
    """Wall time of one `shadeonce emit --scene ...` process, and how many variants came from the cache.
    A fresh process each time: it hashes the source tree it runs, as a user's command would."""
    with tempfile.TemporaryDirectory(prefix="shadeonce-bench-out-") as out:
        command = [sys.executable, "-m", "shadeonce", "emit", str(FLAGSHIP), "--scene", *scenes,
                   "--target", ",".join(targets), "--jobs", str(jobs), "--cache", str(cache), "--out", out]
        if not validate:
            command.append("--no-validate")
        start = time.perf_counter()
        result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
        elapsed = time.perf_counter() - start
    if result.returncode != 0:
        raise SystemExit(f"benchmark: {' '.join(command[:4])} ... failed: {result.stderr.strip().splitlines()[-1]}")
    return elapsed, sum(line.endswith("(cached)") for line in result.stderr.splitlines())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="'all workers' (default: CPUs)")
    parser.add_argument("--repeat", type=int, default=1, help="runs per configuration; the best is shown")
    parser.add_argument("--no-validate", action="store_true")
    args = parser.parse_args(argv)
    targets = compiler.available_targets()
    scenes = buildable_scenes(targets)
    n = len(scenes)
    print(f"{n} example scenes x targets {','.join(targets)}, validate={not args.no_validate}, "
          f"{os.cpu_count()} CPUs")
    rates: dict[tuple[int, str], float] = {}
    notes: dict[tuple[int, str], str] = {}
    for jobs in (1, args.jobs):
        best_cold, best_warm, warm_hits = float("inf"), float("inf"), 0
        for _ in range(args.repeat):
            for _attempt in range(3):  # an edit to the source tree while measuring rightly empties the cache
                with tempfile.TemporaryDirectory(prefix="shadeonce-bench-cache-") as folder:
                    cold, _ = timed(scenes, targets, jobs, Path(folder), not args.no_validate)
                    warm, hits = timed(scenes, targets, jobs, Path(folder), not args.no_validate)
                if hits == n:
                    break
                print(f"{jobs} worker(s): {hits}/{n} cached on the warm run (the source tree changed); again",
                      file=sys.stderr)
            best_cold, best_warm, warm_hits = min(best_cold, cold), min(best_warm, warm), hits
        rates[jobs, "cold"], rates[jobs, "warm"] = n / best_cold, n / best_warm
        notes[jobs, "cold"], notes[jobs, "warm"] = f"{best_cold:.2f} s", f"{best_warm:.3f} s, {warm_hits}/{n} cached"
    print(f"{'':>10}  {'1 worker':>24}  {f'{args.jobs} workers':>24}  {'ratio':>7}")
    for kind in ("cold", "warm"):
        one, many = rates[1, kind], rates[args.jobs, kind]
        print(f"{kind + ' cache':>10}  {f'{one:.2f}/s ({notes[1, kind]})':>24}  "
              f"{f'{many:.2f}/s ({notes[args.jobs, kind]})':>24}  {many / one:>6.2f}x")
    print(f"{'warm/cold':>10}  {rates[1, 'warm'] / rates[1, 'cold']:>23.1f}x  "
          f"{rates[args.jobs, 'warm'] / rates[args.jobs, 'cold']:>23.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
