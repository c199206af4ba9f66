"""The HLSL backend: golden files that glslang's HLSL front end compiles and spirv-val accepts,
cbuffer packing checked against glslang's own offsets, the strict readers of its SPIR-V (naga,
spirv-val for Vulkan 1.0, SPIRV-Cross to GLSL ES) on every example scene, reserved names,
refusals and counts."""
from __future__ import annotations

import re
import tempfile
from pathlib import Path

import pytest

from backends import run_wgpu
from backends.common import BackendError, ValidationError, run_tool, spirv_tool, tool_failure
from backends.hlsl import BACKEND, ENTRY, HLSLBackend, cbuffer_layout
from dsl.pipeline import build
from dsl.types import FLOAT, MAT3, MAT4, VEC2, VEC3, VEC4
from example_cases import CASES, IDS, example_program
from small_effects import VERTEX_BIAS_LINE, ASSORTED, PLAIN, RESERVED, TEXTURED, VERTEX_BIAS


def _emit_checked(program):
    emitted = BACKEND.emit(program)
    BACKEND.validate(emitted, program.name)
    return emitted


def test_flagship_golden(golden, flagship):
    emitted = _emit_checked(build(flagship, flagship.default_scene))
    assert set(emitted.files) == {".hlsl"}
    golden("hlsl/view_dependent_bump.hlsl", emitted.files[".hlsl"])


def test_textured_golden(golden):
    golden("hlsl/textured.hlsl", _emit_checked(build(TEXTURED, PLAIN)).files[".hlsl"])


def test_assorted_golden(golden):
    text = _emit_checked(build(ASSORTED, PLAIN)).files[".hlsl"]
    for spelled in ("lerp(", "smoothstep(", "pow(", "reflect(", "ddx(", "ddy(", "frac(", ".SampleBias(",
                    ".SampleLevel(", " ? "):
        assert spelled in text, spelled
    golden("hlsl/assorted.hlsl", text)


def test_output_is_deterministic(flagship):
    first = BACKEND.emit(build(flagship, flagship.default_scene), spirv_counts=False)
    second = BACKEND.emit(build(flagship, flagship.default_scene), spirv_counts=False)
    assert first.files == second.files


def test_flagship_interface(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene), spirv_counts=False)
    text = emitted.files[".hlsl"]
    assert "cbuffer so_VertexUniforms : register(b0)" in text and "cbuffer so_FragmentUniforms : register(b1)" in text
    assert "so_Varyings vs_main(so_VertexInput so_in)" in text and "so_FragmentOutput ps_main(so_Varyings so_in)" in text
    assert "float4 color : SV_Target0;" in text and "float4 so_position : SV_Position;" in text
    assert "mul(model, float4(so_in.position, 1.0))" in text
    semantics = {d["name"]: d["binding"] for d in emitted.stages["vertex"].bindings["inputs"]}
    assert semantics == {"position": "POSITION", "normal": "NORMAL", "tangent": "TANGENT", "uv": "TEXCOORD0"}
    textures = emitted.stages["fragment"].bindings["textures"]
    assert [(t["name"], t["register"], t["sampler_register"]) for t in textures] == [
        ("normal_map", "t0", "s0"), ("albedo_map", "t1", "s1")]
    for t in textures:
        assert f"Texture2D {t['final_name']} : register({t['register']});" in text
        assert f"SamplerState {t['sampler']} : register({t['sampler_register']});" in text


def test_cbuffer_offsets_are_glslangs(flagship):
    """The packoffsets we write and reflect are the offsets glslang lays the cbuffers out with."""
    program = build(flagship, flagship.default_scene)
    emitted = BACKEND.emit(program, spirv_counts=False)
    for kind, struct in (("vertex", "so_VertexUniforms"), ("fragment", "so_FragmentUniforms")):
        listing = spirv_tool("spirv-dis", BACKEND.compile(emitted.files[".hlsl"], kind, "t.hlsl"), [], "t").stdout
        offsets = [int(m) for m in re.findall(rf"OpMemberDecorate %{struct} \d+ Offset (\d+)", listing.decode())]
        assert offsets == [u["offset"] for u in emitted.stages[kind].bindings["uniforms"]], kind


def test_cbuffer_layout_rules():
    types = [FLOAT, VEC3, VEC3, VEC2, MAT3, FLOAT, VEC4, MAT4]
    # std140 (the default): a float3 starts a register, a float2 an 8-byte boundary
    assert cbuffer_layout(types) == [
        (0, 4), (16, 12), (32, 12), (48, 8), (64, 48), (112, 4), (128, 16), (144, 64)]
    # d3d: a float3 after a float fits the rest of the register; a matrix starts a fresh one
    assert cbuffer_layout(types, "d3d") == [
        (0, 4), (4, 12), (16, 12), (32, 8), (48, 48), (96, 4), (112, 16), (128, 64)]
    for packing in ("std140", "d3d"):  # D3D's rule either way: no member straddles a 16-byte register
        for offset, size in cbuffer_layout(types, packing):
            assert size > 16 or offset // 16 == (offset + size - 1) // 16, (packing, offset, size)
    with pytest.raises(ValueError, match="accepted: std140, d3d"):
        cbuffer_layout(types, "tight")


# ----- the strict readers of the HLSL's SPIR-V ----------------------------------------------------

def strict_readers_refusal(text: str, kind: str) -> str | None:
    """None when naga (through wgpu), spirv-val for Vulkan 1.0 and SPIRV-Cross to GLSL ES 3.00 (whose
    output glslangValidator then compiles as ES) all take the entry point's SPIR-V; else the
    first refusal's words."""
    spirv = BACKEND.compile(text, kind, "shader.hlsl")
    try:
        spirv_tool("spirv-val", spirv, ["--target-env", "vulkan1.0"], f"shader.hlsl ({ENTRY[kind][0]})")
        run_wgpu.load_module(spirv, f"shader.hlsl ({ENTRY[kind][0]})")
    except (ValidationError, run_wgpu.DriverUnavailable) as err:
        return str(err)
    with tempfile.TemporaryDirectory(prefix="shadeonce-cross-") as folder:
        Path(folder, "in.spv").write_bytes(spirv)
        crossed = run_tool("spirv-cross", ["--es", "--version", "300", "--output", f"out.{ENTRY[kind][1]}", "in.spv"],
                           cwd=folder)
        if crossed.returncode != 0:
            return f"spirv-cross: {tool_failure(crossed)}"
        compiled = run_tool("glslangValidator", [f"out.{ENTRY[kind][1]}"], cwd=folder)
        if compiled.returncode != 0:
            return f"glslangValidator on SPIRV-Cross's GLSL ES: {tool_failure(compiled)}"
    return None


@pytest.mark.parametrize("effect,scene", CASES, ids=IDS)
def test_strict_readers_take_every_example(effect, scene):
    emitted = BACKEND.emit(example_program(effect, scene), spirv_counts=False)
    BACKEND.validate(emitted, "example")
    for kind in ("vertex", "fragment"):
        assert strict_readers_refusal(emitted.files[".hlsl"], kind) is None, kind


def test_strict_readers_refuse_d3d_packing(flagship):
    """The planted bug: D3D's tight packing (ambient at c0.y) is what the strict readers refuse."""
    emitted = HLSLBackend("d3d").emit(build(flagship, flagship.default_scene), spirv_counts=False)
    assert "float3 ambient : packoffset(c0.y);" in emitted.files[".hlsl"]
    refusal = strict_readers_refusal(emitted.files[".hlsl"], "fragment")
    assert refusal is not None and "spirv-val" in refusal and "offset 4" in refusal, refusal


def test_buffer_reflection(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene), spirv_counts=False)
    fragment = emitted.stages["fragment"].bindings
    assert fragment["uniform_buffers"] == [{"name": "so_FragmentUniforms", "register": "b1", "size": 48,
                                            "layout": "std140", "members": ["strength", "ambient", "light_color"]}]
    assert [(u["name"], u["packoffset"], u["matrix_stride"]) for u in fragment["uniforms"]] == [
        ("strength", "c0.x", 0), ("ambient", "c1.x", 0), ("light_color", "c2.x", 0)]
    vertex = emitted.stages["vertex"].bindings
    assert [u["matrix_stride"] for u in vertex["uniforms"] if u["type"] in ("mat3", "mat4")] == [16, 16, 16]


def test_reserved_names_are_mangled():
    emitted = _emit_checked(build(RESERVED, PLAIN))
    text = emitted.files[".hlsl"]
    finals = {d["name"]: d["final_name"] for s in emitted.stages.values()
              for group in ("inputs", "uniforms", "textures", "outputs") for d in s.bindings[group]}
    for name in ("sample", "point", "line", "texture"):
        assert finals[name] == "so_" + name, name
        assert not re.search(rf"\b{name} [:;=]", text), name
    assert finals["var"] == "var" and finals["input"] == "input" and finals["mix"] == "mix"  # not HLSL words
    assert "float3 so_dot = " in text


def test_op_without_spelling_is_refused():
    with pytest.raises(BackendError) as err:
        BACKEND.emit(build(VERTEX_BIAS, PLAIN), spirv_counts=False)
    message = str(err.value)
    assert "'sample_bias'" in message and "hlsl" in message and re.match(rf"(.*/)?small_effects\.py:{VERTEX_BIAS_LINE}: ", message)


def test_validation_error_names_file_and_line(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene), spirv_counts=False)
    lines = emitted.files[".hlsl"].splitlines()
    broken = next(i for i, line in enumerate(lines) if "float3 n = " in line)
    lines[broken] = lines[broken].replace("=", "= undeclared_thing +", 1)
    emitted.files[".hlsl"] = "\n".join(lines) + "\n"
    with pytest.raises(ValidationError) as err:
        BACKEND.validate(emitted, "broken")
    assert str(err.value).startswith(f"broken.hlsl:{broken + 1}: glslangValidator:") and "undeclared_thing" in str(err.value)


def test_flagship_counts_and_spirv_target(flagship):
    emitted = BACKEND.emit(build(flagship, flagship.default_scene, guards=False))
    frag = emitted.stages["fragment"].counts
    assert frag.extra["spirv_tex"] == 2 and frag.extra["spirv_alu"] <= 17, frag.as_dict()
    assert frag.tex == emitted.files[".hlsl"].count(".Sample(") == 2
    text = emitted.files[".hlsl"].rstrip()
    assert text.endswith(f"// ps_main: approximately {frag.total} instruction slots used ({frag.tex} texture, "
                         f"{frag.alu} arithmetic), {frag.temporaries} temporaries")
