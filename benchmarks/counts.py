"""The flagship's instruction counts per target, side by side with the published anchors.

Run: .venv/bin/python benchmarks/counts.py

For the fragment stage of the default scene (and of the scenes issue 5 names), prints our counts
with the guards the domain needs (the default) and without them (the note's formula as written,
which is what cgc and a hand-written program compute), next to NVIDIA cgc 3.1 (-profile arbfp1),
a careful hand-written ARB program, the note's own guess, and Slang 2026.12's GLSL, as ratios.
Also times trace + optimize + emit of all four targets without validation (warm, median of 20).
"""
from __future__ import annotations

import runpy
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from backends import TARGETS, get_backend  # noqa: E402
from dsl import load_scene  # noqa: E402
from dsl.pipeline import build  # noqa: E402

# published or hand-derived anchors for the same programs (ARB totals exclude END)
ANCHORS = {
    "default": {"cgc": 26, "hand": 21, "note": 30},
    "default, front_facing_only": {"cgc": 25, "hand": 20},
    "flat": {"cgc": 15, "hand": 13},
    "per_vertex": {"cgc": 16, "hand": 14},
}
SLANG_GLSL = {"alu": 19, "tex": 2}


def emit(program, target):
    backend = get_backend(target)
    if target in ("glsl", "hlsl", "wgsl"):
        return backend.emit(program, spirv_counts=(target != "wgsl"))
    return backend.emit(program)


def main() -> int:
    effect = runpy.run_path(str(ROOT / "examples" / "view_dependent_bump.py"))["effect"]
    default = load_scene(str(ROOT / "examples" / "scenes" / "default.toml"))
    scenes = {
        "default": default,
        "default, front_facing_only": replace(default, name="front_facing", front_facing_only=True),
        "flat": load_scene(str(ROOT / "examples" / "scenes" / "flat.toml")),
        "per_vertex": load_scene(str(ROOT / "examples" / "scenes" / "per_vertex.toml")),
    }
    print("ARB fragment program, total instructions without END (temporaries)")
    print(f"{'scene':28} {'ours':>10} {'unguarded':>10} {'cgc 3.1':>8} {'hand':>6} {'unguarded/cgc':>14} {'unguarded/hand':>15}")
    for label, scene in scenes.items():
        guarded = emit(build(effect, scene), "arb").stages["fragment"].counts
        bare = emit(build(effect, replace(scene, guards=False)), "arb").stages["fragment"].counts
        a = ANCHORS[label]
        print(f"{label:28} {guarded.total:>6} ({guarded.temporaries}) {bare.total:>6} ({bare.temporaries})"
              f" {a['cgc']:>8} {a['hand']:>6} {bare.total / a['cgc']:>14.2f} {bare.total / a['hand']:>15.2f}")
    print(f"the note guessed about {ANCHORS['default']['note']} instructions for the whole program")
    print()
    print("default scene, fragment stage, per target: emitted-code ALU + TEX (SPIR-V after spirv-opt -O)")
    print(f"{'target':8} {'guarded':>22} {'unguarded':>22}")
    for target in TARGETS:
        row = []
        for scene in (default, replace(default, guards=False)):
            c = emit(build(effect, scene), target).stages["fragment"].counts.as_dict()
            spirv = f" ({c['spirv_alu']}+{c['spirv_tex']})" if "spirv_alu" in c else ""
            row.append(f"{c['alu']}+{c['tex']}{spirv}")
        print(f"{target:8} {row[0]:>22} {row[1]:>22}")
    bare = emit(build(effect, replace(default, guards=False)), "glsl").stages["fragment"].counts.as_dict()
    print(f"Slang 2026.12 GLSL for the same effect: {SLANG_GLSL['alu']}+{SLANG_GLSL['tex']} SPIR-V; "
          f"ours unguarded {bare['spirv_alu']}+{bare['spirv_tex']}, ratio {bare['spirv_alu'] / SLANG_GLSL['alu']:.2f}")
    print()
    times = []
    for i in range(22):
        start = time.perf_counter()
        program = build(effect, default)
        for target in TARGETS:
            backend = get_backend(target)
            backend.emit(program, spirv_counts=False) if target != "arb" else backend.emit(program)
        if i >= 2:  # warm
            times.append(time.perf_counter() - start)
    median = statistics.median(times) * 1000
    print(f"trace + optimize + emit all four targets, no validation, warm median of 20: {median:.1f} ms "
          f"(target 50 ms, ratio {median / 50:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
