"""Benchmark: issue 7's ground-truth sweep by horizon mapping, against first-hit ray marching.

Times the whole sweep (9 view x 9 light polar angles, 0 to 80 degrees, x 3 relative azimuths:
away from the light, side-on, toward it) on a fresh heightfield, so the three horizon maps are
included, then the ray-marching estimator on a few of the same cases, and prints the time per
case of each, their ratio, and how far the two estimates differ on those cases.

    .venv/bin/python benchmarks/groundtruth.py [--size 512] [--rms-slope 0.5] [--raymarch-cases 3]

With --physics it prints instead the figures the physics tests check (tests/test_groundtruth.py,
on the same 256x256 patches): furnace, Smith visible fraction, reciprocity, estimator agreement.
"""
from __future__ import annotations

import argparse
import math
import os
import time

from shadeonce.groundtruth import (
    SWEEP_POLAR_DEG, SWEEP_RELATIVE_AZIMUTH_DEG, Surface, direction, oren_nayar, projected_area_ratio,
    raymarch_reflectance, smith_reflectance, smith_visible_fraction, sweep_cases, truth_reflectance,
    truth_sweep, visible_fraction,
)


def physics_figures() -> None:
    """The worst case of each physics check, on the test suite's two patches."""
    patches = [Surface.random(256, 0.5, seed=1), Surface.random(256, 1.0, seed=3)]
    for surface in patches:
        furnace = max(abs(projected_area_ratio(surface, direction(t, a)) - 1)
                      for t in (0, 20, 40, 50, 60) for a in (0, 90, 200))
        furnace80 = max(abs(projected_area_ratio(surface, direction(t, a)) - 1)
                        for t in (70, 80) for a in (0, 90, 200))
        smith = max(abs(visible_fraction(surface, direction(t, a))
                        / smith_visible_fraction(direction(t, a)[2], surface.rms_slope_along(math.radians(a))) - 1)
                    for t in (50, 60, 70, 80) for a in (0, 135))
        print(f"rms slope {surface.rms_slope:.2f}: furnace max |ratio - 1| {100 * furnace:.3f}% up to 60 deg "
              f"({100 * furnace80:.3f}% at 70-80); visible fraction vs Smith 1/(1+Lambda) max {100 * smith:.3f}% "
              f"(50-80 deg)")
    sand = patches[0]
    pairs = [(direction(60, 180), direction(30, 0)), (direction(75, 0), direction(45, 0)),
             (direction(70, 90), direction(20, 0)), (direction(0, 0), direction(80, 0))]
    for label, estimate in [("truth", lambda v, l: truth_reflectance(sand, v, l)),
                            ("smith", lambda v, l: smith_reflectance(sand.rms_slope, v, l)),
                            ("oren-nayar", lambda v, l: oren_nayar(sand.oren_nayar_sigma, v, l))]:
        worst = max(abs((estimate(v, l) / l[2]) / (estimate(l, v) / v[2]) - 1) for v, l in pairs)
        print(f"reciprocity {label}: max {100 * worst:.2e}%")
    v, l = direction(60, 180), direction(40, 0)
    marched = (raymarch_reflectance(sand, v, l) / l[2]) / (raymarch_reflectance(sand, l, v) / v[2]) - 1
    print(f"reciprocity ray marching (view 60 toward, light 40): {100 * marched:+.3f}%")
    cases = [(patches[0], 60, 180, 60), (patches[0], 70, 0, 50), (patches[0], 75, 90, 75),
             (patches[0], 0, 0, 80), (patches[1], 60, 180, 60)]
    for surface, tv, av, tl in cases:
        horizon = truth_reflectance(surface, direction(tv, av), direction(tl, 0))
        marched = raymarch_reflectance(surface, direction(tv, av), direction(tl, 0))
        print(f"estimators, rms {surface.rms_slope:.1f}, view {tv} deg at azimuth {av}, light {tl} deg: "
              f"horizon {horizon:.4f}, ray marched {marched:.4f}, {100 * (marched / horizon - 1):+.2f}%")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=512, help="heightfield texels per side")
    parser.add_argument("--rms-slope", type=float, default=0.5)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--raymarch-cases", type=int, default=3)
    parser.add_argument("--physics", action="store_true", help="print the physics tests' figures instead")
    args = parser.parse_args()
    if args.physics:
        physics_figures()
        return

    started = time.perf_counter()
    surface = Surface.random(args.size, args.rms_slope, args.seed)
    made = time.perf_counter() - started

    started = time.perf_counter()
    swept = truth_sweep(surface)
    sweep_time = time.perf_counter() - started
    cases = swept.size
    per_case = sweep_time / cases

    # The baseline's cases: spread over the sweep, low angles included (where marching is slowest).
    chosen = [("toward_light", 60, 60), ("away_from_light", 70, 50), ("side_on", 80, 80),
              ("toward_light", 0, 80), ("away_from_light", 30, 30)][: args.raymarch_cases]
    index = {(name, tv, tl): (view, light) for name, tv, tl, view, light in sweep_cases()}
    azimuth_slot = list(SWEEP_RELATIVE_AZIMUTH_DEG)
    marched_times, differences = [], []
    for name, tv, tl in chosen:
        view, light = index[(name, tv, tl)]
        started = time.perf_counter()
        marched = raymarch_reflectance(surface, view, light)
        marched_times.append(time.perf_counter() - started)
        horizon = swept[SWEEP_POLAR_DEG.index(tv), SWEEP_POLAR_DEG.index(tl), azimuth_slot.index(name)]
        differences.append((name, tv, tl, horizon, marched))
    marched_per_case = sum(marched_times) / len(marched_times)

    print(f"heightfield {args.size}x{args.size}, rms slope {surface.rms_slope:.3f}, seed {args.seed} "
          f"(made in {made:.2f} s); {os.cpu_count()} cores visible, NumPy")
    print(f"horizon sweep: {len(SWEEP_POLAR_DEG)} view x {len(SWEEP_POLAR_DEG)} light polar angles x "
          f"{len(SWEEP_RELATIVE_AZIMUTH_DEG)} azimuths = {cases} cases in {sweep_time:.2f} s "
          f"({per_case * 1e3:.1f} ms per case, horizon maps included)")
    print(f"ray marching baseline: {len(chosen)} of the same cases, {surface.height.size} eye rays each, "
          f"{marched_per_case:.2f} s per case")
    print(f"ratio: ray marching / horizon = {marched_per_case / per_case:.0f}x per case; "
          f"the full sweep by ray marching would take about {marched_per_case * cases / 60:.1f} min")
    for name, tv, tl, horizon, marched in differences:
        print(f"  {name:16s} view {tv:2d} deg, light {tl:2d} deg: horizon {horizon:.4f}, "
              f"ray marched {marched:.4f}, difference {100 * (marched / horizon - 1):+.2f}%")


if __name__ == "__main__":
    main()
