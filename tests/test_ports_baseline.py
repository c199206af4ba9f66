"""The hand-written GLSL baseline of docs/ports.md (benchmarks/ports_glsl/) against the ports.

docs/ports.md sets each port's counts beside those of the same shader written by hand in GLSL 330.
That comparison is fair only if the hand shader is the same shader, so here each one must
validate with glslangValidator (each stage, and the two linked), declare the port's interface, be
counted by benchmarks/ports.py's code with the figures docs/ports.md shows, and compute what the
port computes: both of its stages run on Mesa llvmpipe (GL 3.3 core; the fragment stage on a batch
of one-pixel points, the vertex stage through transform feedback) on in-domain inputs, and must
agree with the port's interpreter (the program as traced, fp64) to 1e-5. A planted bug in a hand
shader must be reported.

The driver is fed by the reflection of the port's own GLSL emitted with preshading off, which
names the uniforms as the user does; the interface test below shows that those names and types
are the hand shader's too.
"""
from __future__ import annotations

import re
import runpy
from pathlib import Path

import numpy as np
import pytest

from backends import get_backend, run_gl
from backends.common import compile_spirv, optimized_spirv_counts, program_mipmapped, run_tool
from backends.glsl import DESKTOP
from dsl.interp import evaluate
from dsl.passes import optimize
from port_formulas import N, PORTS, TOLERANCE, close, inputs_of, program_of, run, skinning_ids

ROOT = Path(__file__).resolve().parent.parent
HAND = ROOT / "benchmarks" / "ports_glsl"
SUFFIXES = {"vertex": ".vert", "fragment": ".frag"}
BENCHMARK = runpy.run_path(str(ROOT / "benchmarks" / "ports.py"), run_name="ports_benchmark")


def hand_text(name: str, stage: str) -> str:
    return (HAND / f"{name}{SUFFIXES[stage]}").read_text()


# ----- it compiles, and it is counted as docs/ports.md says -------------------------------------------

@pytest.mark.parametrize("name", PORTS)
def test_the_hand_glsl_validates_alone_and_linked(name):
    files = [str(HAND / f"{name}{suffix}") for suffix in SUFFIXES.values()]
    for args in ([files[0]], [files[1]], ["-l", *files]):
        done = run_tool("glslangValidator", args)
        assert done.returncode == 0, (args, (done.stdout + done.stderr).decode())


@pytest.mark.parametrize("name", PORTS)
def test_the_hand_glsl_is_counted_as_docs_ports_md_says(name):
    counts = BENCHMARK["hand_counts"](name)
    for stage, suffix in SUFFIXES.items():
        # the glsl target's SPIR-V count, made here from its parts: glslang with DESKTOP's arguments
        ops = optimized_spirv_counts(compile_spirv(hand_text(name, stage), "hand" + suffix,
                                                   list(DESKTOP.spirv_args)), "hand" + suffix)
        assert counts[stage] == {"total": ops["spirv_alu"] + ops["spirv_tex"], "alu": ops["spirv_alu"],
                                 "tex": ops["spirv_tex"]}
    assert counts["fragment"]["total"] > 0
    # the full-screen pass of the tone map only copies; every other vertex stage transforms
    assert counts["vertex"]["total"] > 0 or name == "tonemap"
    row = BENCHMARK["hand_row"](name, counts)
    assert row in (ROOT / "docs" / "ports.md").read_text().splitlines(), \
        f"docs/ports.md lacks {row!r}: run .venv/bin/python benchmarks/ports.py > docs/ports.md"


# ----- it has the port's interface --------------------------------------------------------------------

_DECLARATION = re.compile(r"^\s*(?:layout\s*\([^)]*\)\s*)?(?:flat\s+)?(in|out|uniform)\s+(\w+)\s+(\w+)\s*"
                          r"(?:\[(\w+)\])?\s*;", re.M)
_CONSTANT = re.compile(r"const\s+int\s+(\w+)\s*=\s*(\d+)\s*;")


def declarations(text: str) -> dict[str, dict[str, str]]:
    """{"in" | "out" | "uniform": {name: type}} of a GLSL stage, an array's type as `vec3[4]`."""
    constants = dict(_CONSTANT.findall(text))
    found: dict[str, dict[str, str]] = {"in": {}, "out": {}, "uniform": {}}
    for qualifier, type_name, name, length in _DECLARATION.findall(text):
        found[qualifier][name] = type_name + (f"[{constants.get(length, length)}]" if length else "")
    return found


@pytest.mark.parametrize("name", PORTS)
def test_the_hand_glsl_declares_the_ports_interface(name):
    program = program_of(name, "traced")
    vertex, fragment = (declarations(hand_text(name, stage)) for stage in SUFFIXES)
    for stage, hand in (("vertex", vertex), ("fragment", fragment)):
        port_stage = getattr(program, stage)
        want_in, want_uniform = {}, {}
        for node in port_stage.inputs:
            role, input_name = node.attr
            if role in ("attribute", "varying"):
                want_in[input_name] = node.type.name
            else:
                want_uniform[input_name] = "sampler2D" if role == "texture" else node.type.name
        assert hand["uniform"] == want_uniform, stage
        if stage == "vertex":
            assert hand["in"] == want_in
        else:  # a varying the original declares and the port does not read (pbr's TexCoords) may stay
            assert want_in.items() <= hand["in"].items()
            assert hand["in"].items() <= vertex["out"].items()
    written = {o.name: o.node.type.name for o in program.vertex.outputs if o.role != "position"}
    assert vertex["out"] == written
    assert fragment["out"] == {"FragColor": "vec4"}


# ----- it computes what the port computes, on llvmpipe -------------------------------------------------

def reflection(program) -> dict:
    """{stage: bindings} of the port's GLSL emitted without preshading: the user's uniform names."""
    emitted = get_backend("glsl").emit(optimize(program, check=True, preshade=False), spirv_counts=False)
    return {stage: emitted.stages[stage].bindings for stage in SUFFIXES}


def fragment_inputs(name: str, program, seed: int) -> dict:
    """In-domain inputs, narrowed where test_ports.py narrows them to exercise the port's rules."""
    inputs = inputs_of(program, "fragment", seed)
    rng = np.random.default_rng(seed)
    if name == "shadow_mapping":  # on the map, most in front of the far plane; a map wider than high
        inputs["FragPosLightSpace"] = np.c_[rng.uniform(-1.2, 1.2, (N, 2)), rng.uniform(-1.0, 1.1, N),
                                            np.ones(N)] * rng.uniform(0.5, 4.0, (N, 1))
        inputs["shadowMap"] = rng.uniform(0.0, 1.0, (8, 16, 4))
    if name == "tonemap":  # HDR colours, past 1
        inputs["hdrBuffer"] = rng.uniform(0.0, 8.0, (8, 8, 4))
    return inputs


def hand_fragment(text: str, program, inputs: dict) -> np.ndarray:
    """The hand fragment stage's colour on llvmpipe for each sample; (0, 0, 0, 0) where it discards."""
    bindings = reflection(program)["fragment"]
    return run_gl.run_glsl_fragment(text, bindings, inputs, N, program_mipmapped(program), filename="hand.frag")


def assert_same_fragment(got: np.ndarray, program, inputs: dict) -> None:
    want = run(program, "fragment", inputs)
    kept = np.ones(N, dtype=bool)
    if "discard" in want:
        kept = ~np.asarray(want["discard"], dtype=bool).reshape(N)
        assert 0 < kept.sum() < N  # both sides of the discard are exercised
        assert (got[:, 3] != 0).tolist() == kept.tolist()  # the port's colours are opaque
    close(got, want["FragColor"], where=kept)


FRAGMENT_CASES = [(name, seed) for name in PORTS for seed in (1, 2)]


@pytest.mark.parametrize("name, seed", FRAGMENT_CASES)
def test_the_hand_fragment_stage_equals_the_port_on_llvmpipe(name, seed):
    program = program_of(name, "traced")
    inputs = fragment_inputs(name, program, seed)
    for hdr in ((True, False) if name == "tonemap" else (None,)):
        if hdr is not None:
            inputs["hdr"] = hdr
        assert_same_fragment(hand_fragment(hand_text(name, "fragment"), program, inputs), program, inputs)


@pytest.mark.parametrize("operator, value", [("reinhard", 1), ("aces", 2)])
def test_the_hand_tone_maps_other_operators_equal_the_ports_settings(operator, value):
    program = program_of("tonemap", "traced", {"operator": operator})
    version, rest = hand_text("tonemap", "fragment").split("\n", 1)
    text = f"{version}\n#define OPERATOR {value}\n{rest}"
    inputs = fragment_inputs("tonemap", program, 3)
    inputs["hdr"] = True
    assert_same_fragment(hand_fragment(text, program, inputs), program, inputs)


def vertex_inputs(name: str, program, seed: int) -> dict:
    inputs = inputs_of(program, "vertex", seed)
    if name == "skinning":  # unused slots, ids past the bones and real bones, each well represented
        inputs["boneIds"] = skinning_ids(np.random.default_rng(seed), N)
    return inputs


def close_vectors(got, want, what: str) -> None:
    """Each sample's vector within TOLERANCE of its length (at least 1): a vertex output such as
    TBN * position is a difference of terms as long as the position, which fp32 rounds at that
    scale, so a short result carries the long terms' rounding."""
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    err = np.abs(got - want).max(axis=1)
    allowed = TOLERANCE * np.maximum(1.0, np.linalg.norm(want, axis=1))
    bad = np.nonzero(~(err <= allowed))[0]
    assert len(bad) == 0, (f"{what}: {len(bad)} of {len(want)} samples differ by more than {TOLERANCE} of their "
                           f"length; sample {bad[0]}: got {got[bad[0]].tolist()}, want {want[bad[0]].tolist()}"
                           if len(bad) else "")


def assert_same_vertex(text: str, name: str, program, inputs: dict) -> None:
    bindings = reflection(program)["vertex"]
    got = run_gl.run_glsl_vertex(text, bindings, inputs, N, filename="hand.vert")
    want = evaluate(program.vertex, inputs, "fp64")
    assert {o["name"] for o in bindings["outputs"]} <= set(want)
    for output in bindings["outputs"]:
        close_vectors(got[output["name"]], np.asarray(want[output["name"]]).reshape(N, -1),
                      f"{name} vertex output {output['name']}")


@pytest.mark.parametrize("name", PORTS)
def test_the_hand_vertex_stage_equals_the_port_on_llvmpipe(name):
    program = program_of(name, "traced")
    assert_same_vertex(hand_text(name, "vertex"), name, program, vertex_inputs(name, program, 11))


# ----- the comparisons can fail --------------------------------------------------------------------------

def test_a_planted_bug_in_a_hand_fragment_stage_is_reported():
    text = hand_text("pbr", "fragment")
    planted = text.replace("const float PI = 3.14159265359;", "const float PI = 3.0;")
    assert planted != text
    program = program_of("pbr", "traced")
    inputs = fragment_inputs("pbr", program, 1)
    with pytest.raises(AssertionError, match="Not equal to tolerance"):
        assert_same_fragment(hand_fragment(planted, program, inputs), program, inputs)


def test_a_planted_bug_in_a_hand_vertex_stage_is_reported():
    # the -1 rule read as "skip bone 0": every vertex that names bone 0 is skinned wrongly
    text = hand_text("skinning", "vertex")
    planted = text.replace("if (bone == -1)", "if (bone == 0)")
    assert planted != text
    program = program_of("skinning", "traced")
    with pytest.raises(AssertionError, match="samples differ by more than"):
        assert_same_vertex(planted, "skinning", program, vertex_inputs("skinning", program, 11))
