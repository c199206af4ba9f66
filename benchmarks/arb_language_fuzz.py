"""Differential fuzzing of the arb target on the grown language: random recipes with branches,
counted, traced and data-dependent loops, integers, local arrays, bool logic and function calls
(dsl/fuzz.py's language steps), emitted as ARB assembly, read back by the text evaluator
(backends/readback_arb.py) and compared with the interpreter in fp64.

    .venv/bin/python benchmarks/arb_language_fuzz.py [--programs 1000] [--seed 0] [--validate-every 10]

Prints programs per second, how many agreed, how many the target refused and why (grouped by the
refusal's words), and every mismatch or crash with its recipe and seed (shadeonce/arb_fuzzing.py
says which samples are compared).
"""
from __future__ import annotations

import argparse
import collections
import sys
import time
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from dsl import fuzz  # noqa: E402
from shadeonce.arb_fuzzing import check_arb_language  # noqa: E402


def refusal_kind(outcome: str) -> str:
    words = outcome.split(": ", 2)[-1]
    return words.split(" (")[0][:70]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--programs", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--validate-every", type=int, default=10, help="Mesa assembles every k-th program (0: none)")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    tally: collections.Counter = collections.Counter()
    failures = []
    start = time.perf_counter()
    for i in range(args.programs):
        recipe = fuzz.random_recipe(rng, 3, 15, language=True)
        seed = int(rng.integers(2 ** 31))
        try:
            validate = bool(args.validate_every) and i % args.validate_every == 0
            outcome = check_arb_language(recipe, seed, validate=validate)
        except Exception:  # noqa: BLE001  (a mismatch or a crash: both are reported with the recipe)
            failures.append((recipe, seed, traceback.format_exc(limit=3)))
            tally["FAILED"] += 1
            continue
        tally["agrees" if outcome == "agrees" else "refused: " + refusal_kind(outcome)] += 1
    seconds = time.perf_counter() - start
    print(f"{args.programs} programs in {seconds:.1f} s ({args.programs / seconds:.1f} per second), seed {args.seed}")
    for key, count in sorted(tally.items(), key=lambda kv: (-kv[1], kv[0])):
        print(f"{count:>6}  {key}")
    for recipe, seed, words in failures:
        print(f"---- recipe={recipe!r} seed={seed}\n{words}")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
