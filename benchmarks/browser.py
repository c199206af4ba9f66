"""Benchmark: what the browser tests cost. Times one headless Chromium page that draws nothing (the
baseline: start-up, page load, answer), the same page drawing the flagship's default scene once
through each browser path (webgpu, three, webgl2), and every example scene through all three as
tests/test_browser.py does; and, beside them, the interpreter's reference frames of those scenes.

Prints seconds (median of --runs) and each figure's ratio to the empty page's, measured in the
same run.

    .venv/bin/python benchmarks/browser.py [--runs 3]
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from shadeonce import compile as compiler
from shadeonce.packages import frames
from shadeonce.packages.browser import run_page
from shadeonce.packages.view import View, reference_image

ROOT = Path(__file__).resolve().parent.parent
SCENES = sorted((ROOT / "examples" / "scenes").glob("*.toml"))
EMPTY_PAGE = "<!doctype html><script>fetch('/result', {method: 'POST', body: '{}'});</script>\n"


def median_seconds(runs: int, work) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args(argv)
    effect = compiler.load_effect(str(compiler.FLAGSHIP))
    built = []
    for scene in SCENES:
        program = compiler.build_program(effect, compiler.load_scene_arg(str(scene)))
        built.append((program, compiler.emit_targets(program, ["wgsl", "glsl_es"], validate=False)))
    view = View()
    default = next(b for b, s in zip(built, SCENES) if s.stem == "default")

    def cases(programs):
        return [(f"c{i}_{path}", path, program, emitted, compiler.output_name(program), view)
                for i, (program, emitted) in enumerate(programs) for path in frames.PATHS]

    with tempfile.TemporaryDirectory() as folder:
        (Path(folder) / "index.html").write_text(EMPTY_PAGE)
        empty = median_seconds(args.runs, lambda: run_page("empty/index.html", {"/empty/": Path(folder)}))
    one = median_seconds(args.runs, lambda: frames.render(cases([default])))
    every = median_seconds(args.runs, lambda: frames.render(cases(built)))
    references = median_seconds(args.runs, lambda: [reference_image(p, view) for p, _ in built])
    rows = [("empty page (baseline)", empty), (f"default scene, {len(frames.PATHS)} paths", one),
            (f"{len(built)} scenes x {len(frames.PATHS)} paths, one page", every),
            (f"interpreter references of {len(built)} scenes", references)]
    print(f"{'what':<40} {'seconds':>8} {'x empty page':>13}")
    for label, seconds in rows:
        print(f"{label:<40} {seconds:8.2f} {seconds / empty:13.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
