"""`shadeonce bench --compile`: how long compiling takes, phase by phase (trace, each pass, each
target's emit), warm, as medians with their spread; and the effects whose size is a parameter
(a dependent chain of x*a+b steps, a chain of normalizes, N lights summed as they come or all
live at once) that the scaling benchmark
(benchmarks/compile_scaling.py) and tests/test_scaling.py grow.

Emit is the writer alone: no validator, no SPIR-V counts (external processes, not compiling).
"""
from __future__ import annotations

import json
import statistics
import sys
import time
from typing import Callable

from dsl import Effect, max_, normalize, dot, mat4, vec3, vec4

# ----- effects whose size is a parameter ----------------------------------------------------------


def _quad_vertex(v, scene):
    corner = v.attribute("position", vec3)
    v.position(v.uniform("view_proj", mat4) * vec4(corner, 1.0))
    v.out("seed", corner)


def chain_effect(nodes: int) -> Effect:
    """A dependent chain of x*a+b steps with about `nodes` IR nodes (two per step): nothing folds,
    nothing is shared, every step needs the one before."""
    steps = max(1, nodes // 2)

    def fragment(f, scene):
        x = f.varying("seed", vec3).x
        gain, offset = f.uniform("gain", float), f.uniform("offset", float)
        for _ in range(steps):
            x = x * gain + offset
        f.out("color", vec4(x, x, x, 1.0))

    return Effect(f"mad_chain_{steps}", _quad_vertex, fragment)


def normalize_chain_effect(steps: int) -> Effect:
    """`steps` dependent normalize(v + drift): each becomes several nodes (dot, rsqrt, mul, guards)."""

    def fragment(f, scene):
        v = f.varying("seed", vec3)
        drift = f.uniform("drift", vec3)
        for _ in range(steps):
            v = normalize(v + drift)
        f.out("color", vec4(v, 1.0))

    return Effect(f"normalize_chain_{steps}", _quad_vertex, fragment)


def lights_effect(lights: int) -> Effect:
    """Diffuse lighting from `lights` directional lights, each with its own direction and colour."""

    def fragment(f, scene):
        normal = normalize(f.varying("seed", vec3))
        lit = f.uniform("ambient", vec3)
        for i in range(lights):
            light = normalize(f.uniform(f"light_dir_{i}", vec3))
            lit = lit + f.uniform(f"light_color_{i}", vec3) * max_(dot(normal, light), 0.0)
        f.out("color", vec4(lit, 1.0))

    return Effect(f"lights_{lights}", _quad_vertex, fragment)


def live_lights_effect(lights: int) -> Effect:
    """lights_effect with every light's diffuse term computed before any is summed: all of them
    are live at once, so the ARB allocator needs registers in proportion to the lights."""

    def fragment(f, scene):
        normal = normalize(f.varying("seed", vec3))
        terms = [max_(dot(normal, normalize(f.uniform(f"light_dir_{i}", vec3))), 0.0) for i in range(lights)]
        lit = f.uniform("ambient", vec3)
        for i in reversed(range(lights)):
            lit = lit + f.uniform(f"light_color_{i}", vec3) * terms[i]
        f.out("color", vec4(lit, 1.0))

    return Effect(f"live_lights_{lights}", _quad_vertex, fragment)


# ----- timing the phases ----------------------------------------------------------------------------

def emit_writer(target: str, limits: bool = True) -> Callable:
    """The target's writer alone, program -> Emitted: no validator, no SPIR-V column; limits=False
    lets ARB write a program past its instruction limits (the scaling benchmark times its growth)."""
    from backends import get_backend

    from .compile import emit_one

    backend = get_backend(target)
    if not limits and hasattr(backend, "emit_unlimited"):
        return backend.emit_unlimited
    return lambda program: emit_one(backend, program, spirv_counts=False)


def phase_times(effect: Effect, scene, targets: list[str], repeats: int, limits: bool = True,
                clock: Callable[[], float] = time.perf_counter) -> dict[str, list[float]]:
    """Seconds of each phase per repeat, after one warm-up run: trace, specialize, every pass of
    dsl.passes.PIPELINE, then each target's emit of the optimized program."""
    from dsl.passes import PIPELINE, specialize
    from dsl.trace import in_trace_of

    writers = {target: emit_writer(target, limits) for target in targets}
    times: dict[str, list[float]] = {}

    def timed(label, work, *args):
        start = clock()
        result = work(*args)
        times.setdefault(label, []).append(clock() - start)
        return result

    for _ in range(repeats + 1):
        program = timed("trace", effect.trace, scene)
        with in_trace_of(program):
            program = timed("specialize", specialize, program, scene)
            for name, run in PIPELINE:
                if name == "guards" and not scene.guards:
                    continue
                program = timed(name, run, program)
        for target, write in writers.items():
            timed(f"emit {target}", write, program)
    return {label: values[1:] for label, values in times.items()}  # the first run only warms


def summary(values: list[float]) -> dict[str, float]:
    """median seconds and spread = (max - min) / median, as `shadeonce bench` reports shading time."""
    median = statistics.median(values)
    return {"median_s": median, "spread": (max(values) - min(values)) / median if median > 0 else 0.0,
            "repeats": len(values)}


# ----- shadeonce bench --compile --------------------------------------------------------------------

def add_compile_arguments(parser) -> None:
    """`bench --compile` shares EFFECT, --scene, --target and --json with `bench`; its own option:"""
    parser.add_argument("--compile-repeats", metavar="R", type=int, default=9,
                        help="warm repeats of every compile phase (default: 9); the median and spread are reported")


def run_compile_bench(args) -> int:
    """Time trace, each pass and each target's emit for args.effect / args.scene / args.target,
    warm; print a table, or with args.json {"effect", "scene", "phases": {PHASE: {"median_s",
    "spread", "repeats"}}}."""
    from . import compile as compiler

    repeats = getattr(args, "compile_repeats", 9)
    if repeats < 1:
        raise compiler.UserError(f"--compile-repeats {repeats}: accepted is a whole number of at least 1")
    targets = compiler.resolve_targets(getattr(args, "target", None) or "all")
    effect = compiler.load_effect(args.effect)
    scene = compiler.load_scene_arg(getattr(args, "scene", None))
    compiler.build_program(effect, scene, args.effect)  # a user's mistake is one line, before timing
    try:
        phases = {label: summary(values) for label, values in phase_times(effect, scene, targets, repeats).items()}
    except Exception as err:
        from backends.common import BackendError

        if isinstance(err, BackendError):
            raise compiler.UserError(str(err)) from None
        raise
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps({"effect": effect.name, "scene": scene.name, "phases": phases}, indent=2) + "\n")
        return 0
    total = sum(p["median_s"] for p in phases.values())
    print(f"compile time of {effect.name} (scene {scene.name}), warm, median of {repeats} repeats")
    print(f"  {'phase':16s} {'median ms':>10s} {'spread':>8s} {'share':>7s}")
    for label, p in phases.items():
        print(f"  {label:16s} {p['median_s'] * 1e3:10.3f} {p['spread'] * 100:7.1f}% {p['median_s'] / total * 100:6.1f}%")
    print(f"  {'all phases':16s} {total * 1e3:10.3f}")
    return 0
