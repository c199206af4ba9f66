"""Inputs for comparing backends: in-domain random samples plus extreme ones, per fragment stage.

Samples come in batches; a batch is one draw, so its uniforms and textures are shared and its
varyings are per sample. Random batches draw every input from dsl/domain.py (the same domain
the stability analysis and the guard pass use). The extreme batch crosses axis-aligned and
grazing directions for every interpolated vec3 varying (the view and the light: (+-1, 0, 0),
(0, 0, 1), 1e-3 off the surface, ...) at lengths from 1e-6 to 1e6, reads textures at texel
centres and edges of a map whose texels are exactly 0 and 1, and sets uniforms to their domain's
ends. A stage that takes derivatives or an implicit level of detail gets each sample four
times, as one 2x2 quad, so neighbours in a quad agree (a point per sample has no neighbours
on a driver either).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from dsl.domain import input_domain, random_value
from dsl.host import user_inputs
from dsl.ir import Program
from dsl.ops import DERIVATIVE_OPS
from dsl.trace import in_program_scope
from dsl.interp import mipmapped_textures
from dsl.sampling import texel_shape
from dsl.types import texture_kind

BATCH = 32768  # samples per random batch: one draw of a 512 x 64 target


@dataclass
class Batch:
    name: str  # "random 0", "extreme"
    given: dict  # the user's inputs for the stage (dsl.host.prepare_inputs takes them)
    n: int


def needs_quads(program: Program) -> bool:
    stage = program.fragment
    mipmapped = mipmapped_textures(stage)  # an implicit level of detail is taken across quads too
    return any(node.op in DERIVATIVE_OPS or node.op == "sample_bias" or
               node.op == "sample" and node.args[0].attr[1] in mipmapped for node in stage.nodes())


def _directions() -> np.ndarray:
    axes = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    grazing = [(1, 0, 1e-3), (0, 1, 1e-3), (-1, 0, 1e-3), (0.7071, 0.7071, 1e-4), (1, 0, -1e-3),
               (1, 1, 1), (1e-3, 0, 1)]
    d = np.array(axes + grazing, dtype=np.float64)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _uniform_extremes(domain):
    lo, hi = domain.low, domain.high
    ends = [v for v in (lo, hi) if math.isfinite(v)]
    if not ends:
        ends = list(domain.typical)
    return ends


@in_program_scope
def extreme_batch(program: Program, rng: np.random.Generator) -> Batch:
    nodes = user_inputs(program, "fragment")
    vectors = [n for n in nodes if n.attr[0] == "varying" and input_domain(n).interpolated_vector]
    directions = _directions()
    lengths = np.array([1e-6, 1e-2, 1.0, 100.0, 1e6])  # any length a scene's units give, short and long
    per_vector = [(d, s) for d in range(len(directions)) for s in range(len(lengths))]
    # every pair of directions for the first two vectors; lengths cycle so all of them appear
    combos = list(itertools.product(range(len(directions)), repeat=min(2, len(vectors)) or 1))
    uv_points = np.array([[0.5 / 8, 0.5 / 8], [0.0, 0.0], [0.5, 0.5], [1.0 - 0.5 / 8, 3.5 / 8]])
    n = len(combos) * len(uv_points)
    given: dict = {}
    for node in nodes:
        role, name = node.attr
        if role == "builtin":
            continue  # where the driver draws the sample (with_window_inputs)
        domain = input_domain(node)
        t = node.type
        if role == "varying":
            if node in vectors[:2]:
                k = vectors.index(node)
                idx = np.repeat([c[k] for c in combos], len(uv_points))
                m = len(lengths)
                length = lengths[np.arange(n) % m] if k == 0 else lengths[(np.arange(n) // m) % m]
                given[name] = directions[idx] * length[:, None]
            elif node in vectors:
                given[name] = directions[np.arange(n) % len(directions)] * 1.0
            elif t.size == 2 and t.is_float:
                given[name] = np.tile(uv_points, (len(combos), 1))
            else:
                given[name] = random_value(domain, n, rng)
        elif role == "texture":
            # 8x8 texels, each channel exactly 0 or 1 (a normal map's most extreme normals)
            bits = ((np.arange(64)[:, None] >> np.arange(4)[None, :]) & 1).reshape(8, 8, 4).astype(np.float64)
            given[name] = np.ascontiguousarray(np.broadcast_to(bits, texel_shape(texture_kind(t))))
        elif t.is_matrix or t.size > 1 and domain.unit or not (t.is_float or t.is_int):
            given[name] = random_value(domain, 1, rng)  # bools, arrays and structs: in-domain at random
        else:
            ends = _uniform_extremes(domain)
            value = ends[-1]
            if t.is_int:  # the largest whole number in the domain
                value = int(math.floor(min(value, 2 ** 31 - 1)))
                given[name] = np.full(t.shape, value, dtype=np.int64)
            else:
                given[name] = np.full(t.shape, value, dtype=np.float64) if t.shape else np.float64(value)
    del per_vector
    return Batch("extreme", given, n)


@in_program_scope
def random_batch(program: Program, n: int, rng: np.random.Generator, name: str) -> Batch:
    given = {node.attr[1]: random_value(input_domain(node), n, rng) for node in user_inputs(program, "fragment")
             if node.attr[0] != "builtin"}
    return Batch(name, given, n)


# the drivers' targets are this wide (backends/run_gl.py, run_wgpu.py): sample i of a draw is pixel (i % 512, i // 512)
POINTS_WIDTH = 512


def window_inputs(n: int) -> dict[str, np.ndarray]:
    """frag_coord and front_facing of n samples as every driver harness draws them: one point per
    sample, sample i at column i % POINTS_WIDTH and row i // POINTS_WIDTH counted from the origin
    of the target's API (GL's lower left, Vulkan's and WebGPU's upper left), at depth 0.5 with
    clip w = 1; a point is front-facing."""
    i = np.arange(n)
    coord = np.stack([i % POINTS_WIDTH + 0.5, i // POINTS_WIDTH + 0.5, np.full(n, 0.5), np.ones(n)], axis=1)
    return {"frag_coord": coord, "front_facing": np.ones(n, dtype=bool)}


def with_window_inputs(batch: Batch, program: Program) -> Batch:
    """The batch with the stage's builtin inputs (dsl.effect: f.frag_coord, f.front_facing) filled in."""
    builtins = {n.attr[1] for n in program.fragment.inputs if n.attr[0] == "builtin"}
    if not builtins:
        return batch
    window = window_inputs(batch.n)
    return Batch(batch.name, {**batch.given, **{k: window[k] for k in builtins}}, batch.n)


def _as_quads(batch: Batch, program: Program) -> Batch:
    per_sample = {n.attr[1] for n in user_inputs(program, "fragment") if n.attr[0] == "varying"}
    given = {k: (np.repeat(np.asarray(v), 4, axis=0) if k in per_sample else v) for k, v in batch.given.items()}
    return Batch(batch.name, given, batch.n * 4)


def fragment_batches(program: Program, samples: int, seed: int = 0) -> list[Batch]:
    """At least `samples` random samples in batches of up to BATCH, then the extreme batch."""
    rng = np.random.default_rng(seed)
    quads = needs_quads(program)
    wanted = -(-samples // 4) if quads else samples
    batches = []
    for i, start in enumerate(range(0, wanted, BATCH)):
        batches.append(random_batch(program, min(BATCH, wanted - start), rng, f"random {i}"))
    batches.append(extreme_batch(program, rng))
    batches = [_as_quads(b, program) for b in batches] if quads else batches
    return [with_window_inputs(b, program) for b in batches]
