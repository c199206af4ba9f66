"""Benchmark: the error of ARB's inverse trigonometry, which backends/arb_lower.py builds from a
polynomial (ATAN_COEFFICIENTS), beside llvmpipe's own GLSL atan, asin, acos and atan2 (the
baseline, measured in the same run). Each function is written alone into a fragment stage and run
through `shadeonce.check.compare` against the fp64 interpreter (NumPy's arctan, arcsin, ...) on
random and extreme samples; the polynomial itself is also measured in fp64 on a dense grid.

Prints each function's largest absolute error on Mesa's ARB_fragment_program, on llvmpipe's GLSL,
and their ratio.

    .venv/bin/python benchmarks/arb_atan.py [--samples 65536]
"""
from __future__ import annotations

import argparse

import numpy as np

from backends import get_backend
from backends.arb_lower import ATAN_COEFFICIENTS
from dsl import DEFAULT_SCENE, Effect, acos, asin, atan, atan2, vec3, vec4
from dsl.pipeline import build
from shadeonce.check import Reference, compare

FUNCTIONS = {"atan": lambda w: atan(w * 8.0), "atan2": lambda w: atan2(w * 0.9 + 0.05, w.zxy * 0.9 - 0.03), "asin": lambda w: asin(w),
             "acos": lambda w: acos(w)}


def _vertex(v, scene):
    v.position(vec4(v.attribute("position", vec3), 1.0))
    v.out("wave", v.attribute("wave_in", vec3))


def polynomial_error() -> float:
    t = np.linspace(0.0, 1.0, 2_000_001)
    p = np.zeros_like(t)
    for c in reversed(ATAN_COEFFICIENTS):
        p = p * t * t + c
    return float(np.abs(t * p - np.arctan(t)).max())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--samples", type=int, default=65536)
    args = parser.parse_args()
    print(f"polynomial alone (fp64, 2e6 points of [0, 1]): max |error| {polynomial_error():.3g} rad")
    print(f"{'function':10} {'arb (Mesa)':>12} {'glsl (llvmpipe)':>16} {'ratio':>8}")
    for name, make in FUNCTIONS.items():
        def fragment(f, scene, make=make):
            f.out("color", vec4(make(f.varying("wave", vec3, range=(-1.0, 1.0))), 1.0))

        effect = Effect(f"arb_{name}", _vertex, fragment)
        program = build(effect, DEFAULT_SCENE)
        errors = {}
        for target in ("arb", "glsl"):
            backend = get_backend(target)
            emitted = backend.emit(program) if target == "arb" else backend.emit(program, spirv_counts=False)
            report = compare(program, {target: emitted}, samples=args.samples, columns=("driver",),
                             reference=Reference.of(effect, DEFAULT_SCENE))
            errors[target] = report.targets[target]["driver"].max_abs_err
        ratio = errors["arb"] / errors["glsl"] if errors["glsl"] else float("inf")
        print(f"{name:10} {errors['arb']:12.3g} {errors['glsl']:16.3g} {ratio:8.2f}")


if __name__ == "__main__":
    main()
