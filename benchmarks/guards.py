"""What the guards cost per target, before and after issue 13, next to no guards at all.

Run: .venv/bin/python benchmarks/guards.py

Before issue 13 the guard pass clamped at fp16's smallest normal (2^-14) in every precision; now
it clamps at the smallest normal of the precision the value is computed in (FLT_MIN, which the
interpreter reads as HALF_MIN in fp16), so a guard only changes the degenerate case. Both are
built in this same run (the old floor by setting dsl.passes.guards.FLOOR), for the flagship's
scenes and the GGX spheres, and the fragment and vertex totals of every target are printed for:
no guards, the old floor, the new floor, with the guards' cost (new - none) and the ratio of the
new count to the old. Issue 6's budget: at most +2 ARB fragment instructions on the flagship.
"""
from __future__ import annotations

import runpy
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from dsl import load_scene  # noqa: E402
from dsl.passes import guards  # noqa: E402
from dsl.pipeline import build  # noqa: E402
from shadeonce.stability import target_counts  # noqa: E402

OLD_FLOOR = 2.0 ** -14
CASES = [("view_dependent_bump", scene) for scene in ("default", "world_space", "per_vertex", "flat", "everything")]
CASES.append(("ggx_spheres", "ggx_spheres"))


def counts(effect, scene, guarded: bool, floor: float):
    saved = guards.FLOOR
    guards.FLOOR = floor
    try:
        return target_counts(build(effect, scene, guards=guarded))
    finally:
        guards.FLOOR = saved


def main() -> None:
    print(f"{'effect/scene':32} {'target':6} {'stage':8} {'none':>5} {'old':>5} {'new':>5} {'cost':>5} {'new/old':>8}")
    for effect_name, scene_name in CASES:
        effect = runpy.run_path(str(ROOT / "examples" / f"{effect_name}.py"))["effect"]
        scene = load_scene(str(ROOT / "examples" / "scenes" / f"{scene_name}.toml"))
        none, _ = counts(effect, scene, False, guards.FLOOR)
        old, _ = counts(effect, scene, True, OLD_FLOOR)
        new, missing = counts(effect, scene, True, guards.FLOOR)
        for target in sorted(set(none) | set(missing)):
            if target not in new or target not in none:
                print(f"{effect_name + '/' + scene_name:32} {target:6} refused: {missing.get(target, '')[:70]}")
                continue
            for stage in ("fragment", "vertex"):
                n, o, w = none[target][stage], old[target][stage], new[target][stage]
                print(f"{effect_name + '/' + scene_name:32} {target:6} {stage:8} {n:5d} {o:5d} {w:5d} {w - n:+5d} "
                      f"{w / o:8.2f}")


if __name__ == "__main__":
    main()
