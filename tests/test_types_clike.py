"""The C-like writers on the language's types (issue 10 points 1, 2 and 8): ints, uints, bools,
uniform arrays and structs, local arrays, several render targets, int attributes and flat varyings.

Each effect in tests/types_effects.py is emitted for every C-like target and accepted by that
target's own validator (glslangValidator, spirv-val, naga); its fragment stage runs on the real
drivers (llvmpipe through GL, lavapipe through wgpu) and as parsed text, and equals the
interpreter. C's integer rules are checked on exact inputs against plain Python arithmetic (an
independent reference), and a planted bug (an index left unclamped) must be caught."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import backends
from backends import run_gl, run_wgpu
from backends.common import std140_layout
from backends.readback import evaluate_stage_text
from dsl import Scene
from dsl.domain import input_domain, random_value
from dsl.interp import evaluate
from dsl.pipeline import build
from dsl.trace import in_trace_of
from dsl.types import FLOAT, VEC2, VEC3, array_type, struct_type, BOOL, INT
from shadeonce.check import DRIVERS
from shadeonce.testing import assert_backends_agree

from types_effects import AGGREGATES, C_RULES, EFFECTS, INTEGERS, LOGIC, SKINNED, TARGETS

C_LIKE = ("glsl", "glsl_es", "glsl_vk", "hlsl", "wgsl")
ROOT = Path(__file__).resolve().parents[1]


def _emit(effect, target: str):
    program = build(effect, Scene())
    backend = backends.get_backend(target)
    emitted = backend.emit(program, spirv_counts=False)
    return program, backend, emitted


@pytest.mark.parametrize("target", C_LIKE)
@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_each_effect_is_accepted_by_the_targets_validator(name, target):
    _program, backend, emitted = _emit(EFFECTS[name], target)
    backend.validate(emitted, name)
    for text in emitted.files.values():
        assert "GL_EXT_shader_integer_mix" not in text


@pytest.mark.parametrize("name", ["integers", "logic", "aggregates", "targets", "skinned"])
def test_each_effect_runs_on_the_drivers_and_as_text_as_the_interpreter_says(name):
    assert_backends_agree(EFFECTS[name], Scene(), samples=512, targets=list(C_LIKE))


def _random_inputs(program, n: int, seed: int = 3) -> dict:
    rng = np.random.default_rng(seed)
    with in_trace_of(program):
        return {node.attr[1]: random_value(input_domain(node), n, rng) for node in program.fragment.inputs}


@pytest.mark.parametrize("effect", [TARGETS, AGGREGATES], ids=["targets", "aggregates"])
def test_every_render_target_is_read_back_and_equals_the_interpreter(effect):
    n = 300
    program = build(effect, Scene())
    inputs = _random_inputs(program, n)
    expected = evaluate(program.fragment, inputs, "fp32", n=n)
    colours = [o for o in program.fragment.outputs if o.role == "color"]
    for target, run in (("glsl", run_gl.run_glsl_fragment), ("wgsl", run_wgpu.run_wgsl_fragment)):
        code = backends.get_backend(target).emit(program, spirv_counts=False).stages["fragment"]
        got = run(code.text, code.bindings, inputs, n, every_output=True)
        assert list(got) == [o.name for o in colours]
        for out in colours:
            want = np.asarray(expected[out.name], dtype=np.float64).reshape(n, -1)
            assert got[out.name].shape == want.shape == (n, out.node.type.size), (target, out.name)
            np.testing.assert_allclose(got[out.name], want, rtol=1e-5, atol=1e-5, err_msg=f"{target} {out.name}")


def test_several_outputs_bind_at_locations_0_1_2_in_every_target():
    for target, pattern in (("glsl", r"layout\(location = (\d)\) out (\w+) (\w+);"),
                            ("hlsl", r"(\w+) (\w+) : SV_Target(\d);"), ("wgsl", r"@location\((\d)\) (\w+): ")):
        _program, _backend, emitted = _emit(TARGETS, target)
        text = emitted.stages["fragment"].text
        found = re.findall(pattern, text)
        names = [m[2] if target == "glsl" else m[1] if target == "hlsl" else m[1] for m in found]
        if target == "wgsl":  # the varyings' struct comes first; the outputs' struct last
            names = names[-4:]
        assert names == ["color", "coverage", "motion", "normal"], (target, found)
    # WebGPU has no three-channel target: the vec3 output is written as vec4 and says so
    wgsl = _emit(TARGETS, "wgsl")[2].stages["fragment"].bindings["outputs"]
    assert [o.get("written_as") for o in wgsl] == [None, None, None, "vec4"]


# ----- C's integer rules, on exact inputs, against Python's own arithmetic ---------------------------

DIVIDENDS = [-7, 7, -7, 7, 13, -13, 0, 5, -2147483647, 1]
DIVISORS = [2, -2, -2, 3, 4, 5, 1, 33, 3, -1]
TABLE = [10.0, 20.0, 30.0, 40.0]


def _wrap(x: int) -> int:
    return (x + 2 ** 31) % 2 ** 32 - 2 ** 31


def _c_reference() -> np.ndarray:
    """C's truncating / and %, shifts by the count modulo 32 (arithmetic >> on int), and an index
    clamped to the array, written with Python ints, independent of dsl.ops."""
    rows = []
    for a, b in zip(DIVIDENDS, DIVISORS):
        quotient = abs(a) // abs(b) * (1 if (a < 0) == (b < 0) else -1)
        remainder = a - b * quotient
        count = b % 32
        shifted = _wrap(_wrap(a << count) + (a >> count))
        rows.append([quotient, remainder, shifted, TABLE[min(max(b, 0), 3)]])
    return np.array(rows, dtype=np.float64)


def _c_inputs() -> dict:
    return {"dividend": np.array(DIVIDENDS), "divisor": np.array(DIVISORS), "table": np.array(TABLE)}


def _drivers(program, targets, inputs, n, texts=None):
    """{target: (n, 4)} of each target's driver column and its text reader."""
    out = {}
    for target in targets:
        emitted = backends.get_backend(target).emit(program, spirv_counts=False)
        if texts is not None and target in texts:
            code = emitted.stages["fragment"]
            emitted.stages["fragment"] = type(code)(code.suffix, texts[target](code.text), code.counts, code.bindings)
            emitted.files[code.suffix] = emitted.stages["fragment"].text
        out[target] = np.asarray(DRIVERS[target](emitted, inputs, n, set(), {}), dtype=np.float64)
        if target in ("glsl", "hlsl", "wgsl"):
            out[target + " text"] = evaluate_stage_text(target, emitted, "fragment", inputs)["color"]
    return out


def test_integer_division_remainder_shifts_and_clamped_indices_follow_c_in_every_target():
    program = build(C_RULES, Scene())
    inputs = _c_inputs()
    n = len(DIVIDENDS)
    want = _c_reference()
    interpreted = np.asarray(evaluate(program.fragment, inputs, "fp64", n=n)["color"], dtype=np.float64)
    np.testing.assert_array_equal(interpreted, want)
    as_fp32 = want.astype(np.float32).astype(np.float64)  # what to_float of a large int rounds to in fp32
    for column, got in _drivers(program, C_LIKE, inputs, n).items():
        np.testing.assert_array_equal(np.asarray(got, dtype=np.float64).reshape(n, 4), as_fp32, err_msg=column)


def test_an_index_left_unclamped_is_caught():
    """The planted bug: GLSL without the clamp reads past the array for divisors -2, 33 and -1.
    The text reader refuses the read (the IR's own clamp must not hide it), and llvmpipe, which
    does not clamp by itself, gives another value than C_RULES's reference."""
    from backends.readback_clike import ReadbackError

    program = build(C_RULES, Scene())
    inputs = _c_inputs()
    n = len(DIVIDENDS)
    unclamped = {"glsl": lambda text: re.sub(r"table\[clamp\((\w+), 0, 3\)\]", r"table[\1]", text)}
    emitted = backends.get_backend("glsl").emit(program, spirv_counts=False)
    assert "table[clamp(" in emitted.stages["fragment"].text
    with pytest.raises(ReadbackError, match="index -2 is outside float\\[4\\]"):
        _drivers(program, ["glsl"], inputs, n, unclamped)
    planted = emitted.stages["fragment"]
    text = unclamped["glsl"](planted.text)
    got = run_gl.run_glsl_fragment(text, planted.bindings, inputs, n)
    assert not np.array_equal(got[:, 3], _c_reference()[:, 3])


def test_int_attributes_and_flat_varyings_reach_the_vertex_stage():
    """An ivec4 attribute (glVertexAttribIPointer) indexing a uniform mat4 array, and an int
    varying captured by transform feedback, equal the interpreter's vertex stage."""
    program = build(SKINNED, Scene())
    n = 64
    rng = np.random.default_rng(5)
    with in_trace_of(program):
        inputs = {node.attr[1]: random_value(input_domain(node), n, rng) for node in program.vertex.inputs}
    inputs["bone_ids"] = rng.integers(-2, 7, size=(n, 4))  # out of range both ways: clamped
    expected = evaluate(program.vertex, inputs, "fp32", n=n)
    code = backends.get_backend("glsl").emit(program, spirv_counts=False).stages["vertex"]
    assert "flat out int bone;" in code.text
    got = run_gl.run_glsl_vertex(code.text, code.bindings, inputs, n)
    for name in ("position", "bone", "quad_uv"):
        np.testing.assert_allclose(got[name], np.asarray(expected[name], np.float64).reshape(n, -1), rtol=1e-5,
                                   atol=1e-5, err_msg=name)


def test_flat_varyings_are_declared_flat_in_every_target():
    texts = {t: "\n".join(_emit(SKINNED, t)[2].files.values()) for t in ("glsl", "hlsl", "wgsl")}
    assert "flat out int bone;" in texts["glsl"] and "flat in int bone;" in texts["glsl"]
    assert "nointerpolation int bone : TEXCOORD1;" in texts["hlsl"]
    assert "@interpolate(flat) bone: i32" in texts["wgsl"]


# ----- layouts: std140 in every buffer, and the names a port keeps -----------------------------------

LIGHT = struct_type("Light", (("position", VEC3), ("color", VEC3), ("on", BOOL)))


def test_std140_offsets_and_strides_of_arrays_and_structs():
    layout = std140_layout([FLOAT, array_type(FLOAT, 3), LIGHT, array_type(LIGHT, 2), VEC2, INT]).members
    assert [m["offset"] for m in layout] == [0, 16, 64, 96, 160, 168]
    assert layout[1]["array_stride"] == 16 and layout[1]["size"] == 48  # each float in its own 16 bytes
    assert [(f["name"], f["offset"]) for f in layout[2]["fields"]] == [("position", 0), ("color", 16), ("on", 28)]
    assert layout[3]["array_stride"] == 32 and layout[3]["size"] == 64


def test_every_buffered_target_reflects_the_same_std140_offsets():
    offsets = {}
    for target in ("glsl_vk", "hlsl", "wgsl"):
        uniforms = _emit(AGGREGATES, target)[2].stages["fragment"].bindings["uniforms"]
        offsets[target] = {u["name"]: (u["offset"], u.get("array_stride", 0)) for u in uniforms}
    assert offsets["glsl_vk"] == offsets["hlsl"] == offsets["wgsl"]
    assert offsets["wgsl"]["gains"] == (128, 16) and offsets["wgsl"]["lights"] == (0, 32)


def test_uniform_arrays_and_structs_keep_their_names():
    for target, spelled in (("glsl", ["uniform Light lights[4];", "uniform float gains[4];", "struct Light"]),
                            ("hlsl", ["Light lights[4] : packoffset(c0);", "bool masks[3] : packoffset(c12);"]),
                            ("wgsl", ["lights: array<so_uniform_Light, 4>,", "gains: array<vec4<f32>, 4>,",
                                      "on: u32,"])):
        text = "\n".join(_emit(AGGREGATES, target)[2].files.values())
        for words in spelled:
            assert words in text, (target, words)


def test_out_of_range_indices_are_clamped_in_every_target_unless_constant():
    for target, clamp in (("glsl", "clamp("), ("hlsl", "clamp("), ("wgsl", "clamp(")):
        text = _emit(AGGREGATES, target)[2].stages["fragment"].text
        assert re.search(r"lights\[(so_clamp_\d+|clamp\()", text), target
        assert clamp in text
    text = _emit(TARGETS, "glsl")[2].stages["fragment"].text
    assert "clamp(" not in text


# ----- golden files: small effects of each kind, readable and reviewed ------------------------------

@pytest.mark.parametrize("effect", [INTEGERS, LOGIC, AGGREGATES], ids=["integers", "logic", "aggregates"])
def test_type_goldens(effect, golden):
    for target in ("glsl", "hlsl", "wgsl"):
        _program, _backend, emitted = _emit(effect, target)
        for suffix, text in emitted.files.items():
            golden(f"{target}/{effect.name}{suffix}", text)


@pytest.mark.parametrize("effect", [TARGETS, SKINNED], ids=["targets", "skinned"])
def test_wgsl_counts_build_the_pipeline_with_each_targets_format_and_int_attributes(effect):
    """naga's SPIR-V (the WGSL counts' basis) comes from a render pipeline, which must take a
    float or vec2 output's own target format and an ivec4 attribute's sint32x4."""
    emitted = backends.get_backend("wgsl").emit(build(effect, Scene()))
    for code in emitted.stages.values():
        counts = code.counts.as_dict()
        assert counts["basis"] == "naga+spirv-opt" and counts["spirv_alu"] > 0


def test_the_reflection_of_each_effect_passes_the_schema_and_a_bad_stride_does_not():
    import json

    import jsonschema

    from shadeonce.reflection import reflection

    schema = json.loads((ROOT / "docs" / "reflection.schema.json").read_text())
    for name, effect in EFFECTS.items():
        program = build(effect, Scene())
        emitted = {t: backends.get_backend(t).emit(program, spirv_counts=False) for t in C_LIKE}
        jsonschema.validate(json.loads(json.dumps(reflection(program, emitted, name))), schema)
    program = build(AGGREGATES, Scene())
    document = json.loads(json.dumps(reflection(program, {"wgsl": _emit(AGGREGATES, "wgsl")[2]}, "aggregates")))
    falloff = next(u for u in document["targets"]["wgsl"]["stages"]["fragment"]["bindings"]["uniforms"]
                   if u["name"] == "falloff")
    falloff["fields"][0]["array_stride"] = 4  # std140 never packs an array's elements tighter than 16 bytes
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(document, schema)
