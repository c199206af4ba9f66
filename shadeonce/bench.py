"""`shadeonce bench`: per-fragment shading time of an effect on the real drivers, beside its counts.

Per target (GLSL and ARB on Mesa llvmpipe through OSMesa, HLSL as glslang's SPIR-V through
GL_ARB_gl_spirv on the same llvmpipe, WGSL through wgpu on the adapter common.choose_device
prefers: a GPU when there is one, else lavapipe), the fragment stage is compiled and linked
once and its inputs uploaded once; then only draws are timed. A draw is one triangle covering a
SIZE x SIZE RGBA32F target (depth test and blending off), every pixel shaded once, and one timed
query covers K draws, K chosen per program so that a query lasts at least --min-query-ms.

The timer is the driver's own (GL_TIME_ELAPSED, wgpu timestamp queries) when it accounts for the
draws: it is checked against the wall clock around the same draws plus the wait for them, and
where it covers under TIMER_COVERAGE of that time (llvmpipe's GL queries are taken on the
submitting thread, not in the rasterizer threads that shade), the wall clock is used and the
output says so.

Each repeat takes, per program, the least of --queries interleaved queries (the one the shared
machine disturbed least); a baseline program (a constant colour, same pipeline) is measured in
the same repeats and subtracted, which leaves the effect's own work per fragment. The figures are
medians over --repeats, with spread = (max - min) / median, and the ratio to a reference variant
is taken per repeat, so a slow spell of the machine cancels out of it. LP_NUM_THREADS (the
rasterizer threads of llvmpipe and lavapipe) and the target size are pinned and printed.

The inputs come from the effect's declared domains (dsl/domain.py, as `check` draws them): each
varying's values at the triangle's three corners, interpolated across it; uniforms from their
domains; textures TEXTURE_SIZE texels square of in-domain random texels.
"""
from __future__ import annotations

import json
import math
import os
import statistics
import sys
from typing import Callable, Mapping, Sequence

import numpy as np

import backends
from backends.common import DEVICE_ENV, choose_device
from dsl import Program
from dsl.domain import input_domain, random_value
from dsl.host import prepare_inputs, user_inputs
from dsl.interp import TextureData, mipmapped_textures

from . import compile as compiler

SIZE = 512
TEXTURE_SIZE = 256
THREADS = "1"  # one rasterizer thread: on a shared 2-core machine more threads mostly add noise
MIN_QUERY_MS = 50.0
REPEATS = 5
QUERIES = 5
TIMER_COVERAGE = 0.8
BASELINE = "(constant colour)"
WEAK_CORRELATION = 0.7  # |r| below this: the counts do not explain the measured time
MAX_DRAWS = 20000
MAX_QUERY_WALL_S = 1.0


# ----- the arithmetic of the figures ---------------------------------------------------------------

def own_work(totals: Sequence[float], baselines: Sequence[float]) -> list[float]:
    """Per repeat, a program's time less the baseline's of the same repeat."""
    if len(totals) != len(baselines):
        raise ValueError(f"{len(totals)} repeats of the program against {len(baselines)} of the baseline")
    return [t - b for t, b in zip(totals, baselines)]


def summary(values: Sequence[float]) -> tuple[float, float]:
    """(median, spread): spread = (max - min) / |median|, infinite when the median is 0."""
    median = statistics.median(values)
    width = max(values) - min(values)
    return median, (width / abs(median) if median else (0.0 if width == 0 else math.inf))


def per_repeat_ratios(values: Sequence[float], reference: Sequence[float]) -> list[float]:
    return [v / r if r else math.nan for v, r in zip(values, reference)]


def indistinguishable(ranges: Mapping[str, tuple[float, float]]) -> dict[str, list[str]]:
    """For each name, the others whose [min, max] range over the repeats overlaps its own: their
    order cannot be told from these measurements."""
    return {a: [b for b, (lo_b, hi_b) in ranges.items() if b != a and lo_b <= hi_a and lo_a <= hi_b]
            for a, (lo_a, hi_a) in ranges.items()}


def ranked_groups(ranges: Mapping[str, tuple[float, float, float]]) -> list[list[str]]:
    """Names by increasing median, in groups that cannot be ranked among themselves: a name joins
    the current group while its [min, max] range overlaps that of the group's first (fastest)
    member. ranges: name -> (median, min, max)."""
    groups: list[list[str]] = []
    for name in sorted(ranges, key=lambda n: (ranges[n][0], n)):
        if groups and ranges[name][1] <= ranges[groups[-1][0]][2]:
            groups[-1].append(name)
        else:
            groups.append([name])
    return groups


def pearson(xs: Sequence[float], ys: Sequence[float]) -> float | None:
    """Pearson's r; None with fewer than 3 pairs or when either side does not vary."""
    x, y = np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)
    if x.size != y.size:
        raise ValueError(f"{x.size} counts against {y.size} times")
    if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    dx, dy = x - x.mean(), y - y.mean()
    return float((dx @ dy) / math.sqrt(float(dx @ dx) * float(dy @ dy)))


COUNT_ORDER = ("total", "alu", "tex", "arb", "spirv_alu", "spirv_tex")  # ties go to the earlier


def alu_tex_fit(alu: Sequence[float], tex: Sequence[float], times: Sequence[float]) -> dict | None:
    """Least squares time = a + b alu + c tex: the multiple correlation r of that fit, and c / b,
    what one texture fetch costs in ALU instructions. None when it is not determined."""
    x = np.column_stack([np.ones(len(alu)), np.asarray(alu, float), np.asarray(tex, float)])
    y = np.asarray(times, dtype=np.float64)
    if len(y) < 4 or np.linalg.matrix_rank(x) < 3:
        return None
    coef, *_ = np.linalg.lstsq(x, y, rcond=None)
    r = pearson(x @ coef, y)
    return {"r": None if r is None else round(r, 3), "ns_per_alu": round(float(coef[1]), 4),
            "ns_per_tex": round(float(coef[2]), 4),
            "tex_in_alu": None if coef[1] == 0 else round(float(coef[2] / coef[1]), 2)}


def correlation(counts: Mapping[str, Mapping[str, float]], times: Mapping[str, float]) -> dict:
    """Pearson r of each count against the measured ns/fragment over the variants both have;
    which count explains the time best, whether even that one is weak, and the fit of time to
    ALU and TEX counts together (alu_tex_fit, on the target's own counts)."""
    names = [n for n in times if n in counts]
    kinds = [k for k in COUNT_ORDER if any(k in counts[n] for n in names)]
    kinds += sorted({k for n in names for k in counts[n]} - set(kinds))
    r = {k: pearson([counts[n][k] for n in names], [times[n] for n in names])
         for k in kinds if all(k in counts[n] for n in names)}
    known = {k: v for k, v in r.items() if v is not None}
    best = max(known, key=lambda k: known[k], default=None)
    fit = None
    if names and all("alu" in counts[n] and "tex" in counts[n] for n in names):
        fit = alu_tex_fit([counts[n]["alu"] for n in names], [counts[n]["tex"] for n in names],
                          [times[n] for n in names])
    return {"variants": len(names), "r": {k: (None if v is None else round(v, 3)) for k, v in r.items()},
            "best": best, "weak": best is None or known[best] < WEAK_CORRELATION, "alu_tex_fit": fit}


def draws_for(single_ns: float, min_query_ns: float) -> int:
    """K: draws in one query so that it lasts at least min_query_ns."""
    return int(min(MAX_DRAWS, max(1, math.ceil(min_query_ns / max(single_ns, 1.0)))))


# ----- the drivers ---------------------------------------------------------------------------------

def pin_threads(threads: str | None = None) -> dict:
    """LP_NUM_THREADS for llvmpipe and lavapipe, read when their first context is made: the
    value in force, and whether a driver had already started (then an earlier value rules)."""
    from backends import mesa, run_gl

    started = run_gl._CORE is not None or mesa._SHARED is not None
    if threads is not None and not started:
        os.environ["LP_NUM_THREADS"] = str(threads)
    else:
        os.environ.setdefault("LP_NUM_THREADS", THREADS)
    return {"LP_NUM_THREADS": os.environ["LP_NUM_THREADS"], "driver_started_before": started}


def bench_inputs(program: Program, seed: int = 0, texture_size: int = TEXTURE_SIZE,
                 given: Mapping[str, object] | None = None) -> dict[str, object]:
    """The fragment stage's exact inputs for a timed draw: varyings at the triangle's 3 corners,
    uniforms and textures from their domains, unless `given` has them."""
    rng = np.random.default_rng(seed)
    values: dict[str, object] = {}
    for node in user_inputs(program, "fragment"):
        role, name = node.attr
        if given is not None and name in given and role != "varying":
            values[name] = given[name]
            continue
        domain = input_domain(node)
        if node.type.is_texture:
            values[name] = rng.uniform(domain.low, domain.high, size=(texture_size, texture_size, 4))
        else:
            values[name] = random_value(domain, 3, rng)
    return prepare_inputs(program, "fragment", values)


def _index(binding: str) -> int:
    return int(binding.split("[", 1)[1].split("]", 1)[0])


class Driver:
    """One target's way to make timed draws: the effect's, the baseline's, and the driver's name."""

    def __init__(self, target: str, size: int, device: str | None):
        self.target, self.size = target, size
        if target == "wgsl":
            from backends import run_wgpu

            self.dev = run_wgpu.timing_device(device)
            self.name = run_wgpu.timing_driver_name(self.dev)
            self.query = run_wgpu.TIMESTAMP_TIMER if "timestamp-query" in self.dev.features else None
            self.cpu_device = self.dev.adapter.info.get("adapter_type") == "CPU"
            self.clocks = (run_wgpu.CPU_TIMER, run_wgpu.WALL_TIMER)
        else:
            from backends import run_gl

            # core GL runs on OSMesa or on an EGL device (a GPU's when there is one); ARB programs
            # need the compatibility profile, which only the OSMesa context here has
            devices = run_gl.gl_devices() if target != "arb" else run_gl.gl_devices()[:1]
            try:
                chosen = devices[choose_device(devices, device or os.environ.get(DEVICE_ENV) or None)]
            except ValueError as err:
                raise ValueError(f"{target}: {err}" + (" (ARB programs run on OSMesa only)" if target == "arb" else ""))
            self.context = None if target == "arb" else run_gl.gl_context(chosen)
            GL = (run_gl.mesa.context() if target == "arb" else self.context).GL
            renderer, version = GL.glGetString(GL.GL_RENDERER).decode(), GL.glGetString(GL.GL_VERSION).decode()
            kind = {"glsl": "GL 3.3 core", "arb": "ARB_fragment_program",
                    "hlsl": "GL_ARB_gl_spirv, HLSL through glslang SPIR-V"}[target]
            self.name = f"Mesa {renderer}, GL {version} ({chosen['name']}, {kind})"
            self.cpu_device = chosen["kind"] == "cpu"
            self.query = run_gl.TIMER if run_gl.has_timer_query(GL) else None
            self.clocks = (run_gl.CPU_TIMER, run_gl.WALL_TIMER)

    def baseline(self):
        from backends import run_gl

        if self.target == "wgsl":
            from backends import run_wgpu

            return run_wgpu.timed_wgsl_constant(self.dev, self.size, self.size)
        if self.target == "arb":
            return run_gl.timed_arb_constant(self.size, self.size)
        return {"glsl": run_gl.timed_glsl_constant, "hlsl": run_gl.timed_spirv_constant}[self.target](
            self.size, self.size, self.context)

    def draw(self, emitted, program: Program, inputs: Mapping[str, object]):
        from backends import run_gl

        code = emitted.stages["fragment"]
        b = code.bindings
        mipmapped = mipmapped_textures(program.fragment)
        size = self.size
        if self.target == "glsl":
            return run_gl.timed_glsl(code.text, b, inputs, size, size, mipmapped, context=self.context)
        if self.target == "wgsl":
            from backends import run_wgpu

            return run_wgpu.timed_wgsl(self.dev, emitted.files[".wgsl"], b, inputs, size, size, mipmapped)
        textures_of = lambda key: {key(t): TextureData(t["name"], inputs[t["name"]], t["name"] in mipmapped)  # noqa: E731
                                   for t in b["textures"]}
        if self.target == "arb":
            from backends.arb import fill_locals

            texcoords = {_index(d["binding"]): inputs[d["name"]] for d in b["inputs"]}
            return run_gl.timed_arb(code.text, texcoords, fill_locals(b, inputs),
                                    textures_of(lambda t: _index(t["binding"])), size, size)
        from backends.common import block_layout, uniform_block_bytes

        entry = b.get("entry_point", "ps_main")
        spirv = run_gl.compile_hlsl_for_gl(code.text, entry, "frag", len(b["textures"]))
        members = [(block_layout(u), u["offset"], inputs[u["name"]]) for u in b["uniforms"]]
        blocks = {int(b["uniforms"][0]["register"][1:]): uniform_block_bytes(members)} if members else {}
        varyings = [dict(d, location=i) for i, d in enumerate(b["inputs"])]
        return run_gl.timed_spirv(spirv, entry, varyings, blocks, textures_of(lambda t: int(t["register"][1:])),
                                  inputs, size, size, context=self.context)


def choose_timer(draw, count: int, query: str | None, cpu_device: bool,
                 wall_names: tuple[str, str]) -> tuple[str, str, str]:
    """Which of the draw's clocks times it: (method, name, why). The driver's timer query
    ("time") when it covers at least TIMER_COVERAGE of the wall clock of the same `count` draws
    (median of 3 pairs); on a CPU device, or when the query does not cover the draws there, the
    process's CPU time ("cpu"), which is the driver's work less the time other processes held
    the CPU; else the wall clock ("wall").
    wall_names: the names of the CPU-time and wall clocks."""
    cpu_name, wall_name = wall_names
    if query is not None and cpu_device:
        # a CPU driver's timer is the wall clock of one of its threads: it counts the time other
        # processes held the CPU, which the process's CPU time does not
        coverage = statistics.median((draw.time(count) or 0) / max(draw.wall(count), 1) for _ in range(3))
        return "cpu", cpu_name, (f"the device is the CPU: its {query} covered {coverage:.0%} of the wall-clock time "
                                 f"of the same draws, and a CPU driver's clock counts the time other processes held "
                                 f"the CPU, so the work is timed as the process's CPU time")
    if query is None:
        why = "the driver has no timer query"
    else:
        coverage = statistics.median((draw.time(count) or 0) / max(draw.wall(count), 1) for _ in range(3))
        if coverage >= TIMER_COVERAGE:
            return "time", query, f"it covers {coverage:.0%} of the wall-clock time of the same draws"
        why = f"{query} covered only {coverage:.0%} of the wall-clock time of the same draws on this driver"
    if cpu_device:
        return "cpu", cpu_name, why + "; the device is the CPU, so its work is the process's CPU time"
    return "wall", wall_name, why


def _checked(draw, what: str):
    image = draw.image()
    if not np.isfinite(image).all():
        raise compiler.UserError(f"{what}: the timed draw gives non-finite colours")
    return draw


def time_target(driver: Driver, draws: Mapping[str, object], repeats: int = REPEATS, queries: int = QUERIES,
                min_query_ms: float = MIN_QUERY_MS, progress: Callable[[], None] | None = None,
                method: str | None = None) -> dict:
    """Time every draw (and the baseline) of one target: {"timer", "timer_reason", "baseline":
    {...}, "programs": {name: {"per_repeat": ns per fragment of own work, "draws_per_query", ...}}}.
    `method` ("time", "cpu" or "wall") forces a clock instead of choose_timer's."""
    baseline = _checked(driver.baseline(), f"{driver.target} baseline")
    try:
        return _time_all({BASELINE: baseline, **draws}, driver, repeats, queries, min_query_ms, progress, method)
    finally:
        baseline.close()


def _time_all(everything, driver, repeats, queries, min_query_ms, progress, method) -> dict:
    for draw in everything.values():  # warm up: the first draws pay for compiling the shader variant
        draw.wall(2)
    first = list(everything.values())[min(1, len(everything) - 1)]  # the first program, not the baseline
    if method is None:
        single = statistics.median(first.wall(1) for _ in range(3))
        method, timer_name, reason = choose_timer(first, draws_for(single, min_query_ms * 1e6), driver.query,
                                                  driver.cpu_device, driver.clocks)
    else:
        timer_name = {"time": driver.query, "cpu": driver.clocks[0], "wall": driver.clocks[1]}[method]
        reason = "chosen by the caller"
        if timer_name is None:
            raise ValueError(f"{driver.target}: the driver has no timer query")

    def clock(draw, count: int) -> int:
        return getattr(draw, method)(count)

    fragments = driver.size * driver.size
    # K from the chosen clock, but a query never takes more than MAX_QUERY_WALL_S of wall time (a
    # timer that misses most of the work would otherwise ask for MAX_DRAWS draws)
    counts = {name: min(draws_for(statistics.median(clock(draw, 1) for _ in range(3)), min_query_ms * 1e6),
                        draws_for(statistics.median(draw.wall(1) for _ in range(3)), MAX_QUERY_WALL_S * 1e9))
              for name, draw in everything.items()}
    names = list(everything)
    per_draw: dict[str, list[float]] = {name: [] for name in names}
    for repeat in range(repeats):
        order = names[repeat % len(names):] + names[:repeat % len(names)]
        best = {name: math.inf for name in names}
        for _ in range(queries):
            for name in order:
                best[name] = min(best[name], clock(everything[name], counts[name]) / counts[name])
        for name in names:
            per_draw[name].append(best[name] / fragments)
        if progress:
            progress()
    base = per_draw[BASELINE]
    programs = {name: {"per_repeat": own_work(per_draw[name], base), "total_per_repeat": per_draw[name],
                       "draws_per_query": counts[name]} for name in names if name != BASELINE}
    return {"driver": driver.name, "timer": timer_name, "timer_reason": reason, "fragments": fragments,
            "width": driver.size, "height": driver.size,
            "baseline": {"per_repeat": base, "draws_per_query": counts[BASELINE]}, "programs": programs}


def figures(timed: dict, reference: str | None) -> dict[str, dict]:
    """Per program: ns_per_fragment (own work, median), spread, and with a reference the ratio
    to it per repeat (median, spread, range) and which other programs it cannot be told from."""
    out = {}
    ref = timed["programs"].get(reference) if reference else None
    for name, p in timed["programs"].items():
        ns, spread = summary(p["per_repeat"])
        row = {"ns_per_fragment": round(ns, 4), "spread": round(spread, 4), "repeats": len(p["per_repeat"]),
               "draws_per_query": p["draws_per_query"], "fragments": timed["fragments"],
               "total_ns_per_fragment": round(statistics.median(p["total_per_repeat"]), 4)}
        if ref is not None:
            ratios = per_repeat_ratios(p["per_repeat"], ref["per_repeat"])
            ratio, ratio_spread = summary(ratios)
            row.update({"ratio_to_reference": round(ratio, 4), "ratio_spread": round(ratio_spread, 4),
                        "ratio_range": [round(min(ratios), 4), round(max(ratios), 4)]})
        out[name] = row
    if ref is not None:
        ties = indistinguishable({n: tuple(r["ratio_range"]) for n, r in out.items()})
        for name, row in out.items():
            row["indistinguishable_from"] = ties[name]
    return out


def count_columns(counts: Mapping[str, Mapping[str, Mapping[str, int]]]) -> dict[str, dict[str, int]]:
    """Per target, from {target: {stage: counts}}, the fragment counts that may explain its time:
    the target's own total, alu and tex, ARB's total, and SPIR-V's ALU and TEX (of the GLSL)."""
    fragment = {t: stages["fragment"] for t, stages in counts.items()}
    shared = {"arb": fragment["arb"]["total"]} if "arb" in fragment else {}
    if "spirv_alu" in fragment.get("glsl", {}):
        shared.update(spirv_alu=fragment["glsl"]["spirv_alu"], spirv_tex=fragment["glsl"]["spirv_tex"])
    return {t: {"total": c["total"], "alu": c["alu"], "tex": c["tex"], **shared} for t, c in fragment.items()}


def fragment_counts(program: Program) -> dict[str, dict[str, int]]:
    return count_columns({t: {s: code.counts.as_dict() for s, code in backends.get_backend(t).emit(program).stages.items()}
                          for t in backends.TARGETS})


def measure(programs: Mapping[str, Program], targets: Sequence[str], reference: str | None = None,
            size: int = SIZE, repeats: int = REPEATS, queries: int = QUERIES, min_query_ms: float = MIN_QUERY_MS,
            given: Mapping[str, Mapping[str, object]] | None = None, device: str | None = None,
            seed: int = 0, progress: Callable[[], None] | None = None) -> dict:
    """Every program on every target: {"settings", "targets": {TARGET: {"driver", "timer", ...,
    "programs": {name: figures}} or {"error": one line}}}. A target that cannot run a program
    says so for that target; the others go on."""
    settings = pin_threads()
    settings.update({"width": size, "height": size, "fragments": size * size, "repeats": repeats,
                     "queries_per_repeat": queries, "min_query_ms": min_query_ms, "texture_size": TEXTURE_SIZE,
                     "device": device or os.environ.get(DEVICE_ENV) or None})
    out = {"settings": settings, "targets": {}}
    for target in targets:
        made = []
        try:
            driver = Driver(target, size, device)
            draws = {}
            for name, program in programs.items():
                inputs = bench_inputs(program, seed, given=(given or {}).get(name))
                emitted = backends.get_backend(target).emit(program)
                draws[name] = _checked(driver.draw(emitted, program, inputs), f"{target} {name}")
                made.append(draws[name])
            timed = time_target(driver, draws, repeats, queries, min_query_ms, progress)
        except compiler.UserError:
            raise
        except Exception as err:  # one target's refusal must not hide the others' figures
            out["targets"][target] = {"error": compiler.one_line(f"{type(err).__name__}: {err}")}
            continue
        finally:
            for draw in made:
                draw.close()
        out["targets"][target] = {k: v for k, v in timed.items() if k not in ("programs", "baseline")}
        out["targets"][target]["baseline_ns_per_fragment"] = round(statistics.median(timed["baseline"]["per_repeat"]), 4)
        out["targets"][target]["baseline_draws_per_query"] = timed["baseline"]["draws_per_query"]
        out["targets"][target]["programs"] = figures(timed, reference)
    return out


# ----- the command ---------------------------------------------------------------------------------

def add_arguments(parser) -> None:
    parser.add_argument("effect", nargs="?", help="the effect file (the flagship: examples/view_dependent_bump.py)")
    parser.add_argument("--scene", help="scene TOML file (default: examples/scenes/default.toml's settings)")
    parser.add_argument("--target", default="all", metavar="T", help="comma-separated targets, or all (default)")
    parser.add_argument("--reference", metavar="SCENE",
                        help="a scene TOML (or, for the flagship, a variant name of shadeonce/variants_catalog.py) "
                             "whose time the ratios are over (flagship default: plain_normal_map)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--repeats", type=int, default=REPEATS, help=f"repeats (median, spread; default {REPEATS})")
    parser.add_argument("--queries", type=int, default=QUERIES,
                        help=f"timed queries per program and repeat, the least kept (default {QUERIES})")
    parser.add_argument("--size", type=int, default=SIZE, help=f"target width and height in pixels (default {SIZE})")
    parser.add_argument("--min-query-ms", type=float, default=MIN_QUERY_MS,
                        help=f"shortest timed query; K draws per query follow from it (default {MIN_QUERY_MS:g})")
    parser.add_argument("--threads", help=f"LP_NUM_THREADS for llvmpipe and lavapipe (default: the environment's, "
                                          f"else {THREADS})")
    parser.add_argument("--device", help="the device to time: gpu, cpu, or part of its name (default: a GPU when "
                                         "there is one; also SHADEONCE_DEVICE)")
    parser.add_argument("--compile", action="store_true", help="time compilation instead (trace, passes, emit)")


def _reference_program(effect, args, program: Program) -> tuple[str | None, Program | None]:
    from .variants_catalog import BY_NAME, PLAIN

    flagship = os.path.abspath(args.effect) == os.path.abspath(str(compiler.FLAGSHIP))
    name = args.reference or (PLAIN if flagship else None)
    if name is None:
        return None, None
    if name in BY_NAME and flagship:
        from dsl.pipeline import build

        variant = BY_NAME[name]
        return name, build(effect, variant.scene, guards=variant.guards)
    if not os.path.isfile(name):
        raise compiler.UserError(f"--reference {name}: neither a scene file nor a variant of the flagship")
    return name, compiler.build_program(effect, compiler.load_scene_arg(name, effect), args.effect)


def settings_line(s: Mapping) -> str:
    """How the times were taken, in one sentence."""
    return (f"{s['width']}x{s['height']} target ({s['fragments']} fragments), LP_NUM_THREADS={s['LP_NUM_THREADS']}"
            + (" (a driver had started before: its value may rule)" if s["driver_started_before"] else "")
            + f"; median of {s['repeats']} repeats, each the least of {s['queries_per_repeat']} queries of K draws "
              f">= {s['min_query_ms']:g} ms, less a constant-colour baseline measured in the same repeats; "
              f"spread = (max - min) / median")


def table_text(report: dict) -> str:
    lines = [f"{report['effect']}, scene {report['scene']}: per-fragment time of the fragment stage",
             settings_line(report["settings"])]
    for target, t in report["targets"].items():
        if "error" in t:
            lines.append(f"{target}: not timed: {t['error']}")
            continue
        lines.append(f"{target}: {t['driver']}; timer: {t['timer']} ({t['timer_reason']})")
        lines.append(f"  baseline {t['baseline_ns_per_fragment']:.3f} ns/fragment (K = {t['baseline_draws_per_query']})")
        for name, p in t["programs"].items():
            text = (f"  {name}: {p['ns_per_fragment']:.3f} ns/fragment, spread {p['spread']:.1%}, K = "
                    f"{p['draws_per_query']}")
            if "ratio_to_reference" in p:
                text += (f"; {p['ratio_to_reference']:.3f} x {report['reference']} (spread {p['ratio_spread']:.1%})")
                if p.get("indistinguishable_from"):
                    text += f", not told apart from {', '.join(p['indistinguishable_from'])}"
            counts = report.get("counts", {}).get(name, {}).get(target)
            if counts:
                text += "; counts " + ", ".join(f"{k} {v}" for k, v in counts.items())
            lines.append(text)
    return "\n".join(lines) + "\n"


def run(args) -> int:
    if args.compile:
        try:
            from .compile_bench import run_compile_bench
        except ImportError as err:
            raise compiler.UserError(f"--compile: the compile-time benchmark (shadeonce/compile_bench.py) is not in "
                                     f"this build ({err})") from None
        return int(run_compile_bench(args) or 0)
    if not args.effect:
        raise compiler.UserError("an EFFECT file is needed (the flagship: examples/view_dependent_bump.py)")
    for flag, value, low in (("--repeats", args.repeats, 1), ("--queries", args.queries, 1), ("--size", args.size, 1)):
        if value < low:
            raise compiler.UserError(f"{flag} {value}: must be at least {low}")
    if not args.min_query_ms > 0:
        raise compiler.UserError(f"--min-query-ms {args.min_query_ms}: must be positive")
    if args.threads is not None:
        if not args.threads.isdigit() or int(args.threads) < 1:
            raise compiler.UserError(f"--threads {args.threads}: a whole number of threads, at least 1")
        pin_threads(args.threads)
    effect = compiler.load_effect(args.effect)
    program = compiler.build_program(effect, compiler.load_scene_arg(args.scene, effect), args.effect)
    targets = compiler.resolve_targets(args.target)
    reference, ref_program = _reference_program(effect, args, program)
    name = program.scene
    programs = {name: program}
    if ref_program is not None and reference != name:
        programs[reference] = ref_program
    result = measure(programs, targets, reference, args.size, args.repeats, args.queries, args.min_query_ms,
                     device=args.device)
    counts = {n: fragment_counts(p) for n, p in programs.items()}
    report = {"effect": program.name, "scene": program.scene, "reference": reference, "settings": result["settings"],
              "counts": counts, "targets": {}}
    for target, t in result["targets"].items():
        if "error" in t:
            report["targets"][target] = t
            continue
        row = {k: v for k, v in t.items() if k != "programs"}
        row.update(t["programs"][name])
        row["counts"] = counts[name][target]
        if reference is not None and reference != name:
            ref = t["programs"][reference]
            row["reference_ns_per_fragment"], row["reference_spread"] = ref["ns_per_fragment"], ref["spread"]
        row["programs"] = t["programs"]
        report["targets"][target] = row
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        sys.stdout.write(table_text(report))
    return 0
