"""Differential fuzzing at scale: thousands of random programs (dsl/fuzz.py) through all four
targets and the parsed-text evaluator, checked against the interpreter (shadeonce/fuzzing.py).

    .venv/bin/python benchmarks/fuzz.py [--programs 5000] [--seed 0] [--validate-every 0] [--language]

Prints programs per second, how each target fared (agreed, refused by the ARB target) and every
failure with its recipe and seed, which tests/test_fuzz.py can keep as an @example.
"""
from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from dsl import fuzz  # noqa: E402
from shadeonce.fuzzing import check_program  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--programs", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--validate-every", type=int, default=0, help="run the validators on every k-th program")
    parser.add_argument("--language", action="store_true",
                        help="programs of the grown language too: branches, loops, ints, local arrays, functions")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    outcomes: collections.Counter = collections.Counter()
    failures = []
    start = time.perf_counter()
    for i in range(args.programs):
        recipe = fuzz.random_recipe(rng, 3, 31, language=args.language)
        seed = int(rng.integers(2 ** 32))
        validate = bool(args.validate_every) and i % args.validate_every == 0
        try:
            for target, result in check_program(recipe, seed, validate=validate).items():
                outcomes[f"{target} {'agrees' if result == 'agrees' else 'refused'}"] += 1
        except Exception as err:  # a failure of any kind is a finding: keep it
            failures.append((recipe, seed, f"{type(err).__name__}: {str(err).splitlines()[0][:300]}"))
    elapsed = time.perf_counter() - start
    print(f"{args.programs} programs in {elapsed:.1f} s: {args.programs / elapsed:.1f} programs/s, "
          f"{len(failures)} failures")
    for key in sorted(outcomes):
        print(f"  {key}: {outcomes[key]}")
    for recipe, seed, words in failures:
        print(f"FAILURE seed={seed} recipe={recipe}\n  {words}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
