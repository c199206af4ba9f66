"""Counts that compare across targets (docs/counts.md): the SPIR-V's executable ops after
spirv-opt -O as the primary count, naga's SPIR-V for WGSL, the IR's operations beside them, a
refused target in its row, and ARB held to the spec's or to Mesa's native limits."""
from __future__ import annotations

import json
import re
import struct
from pathlib import Path

import pytest

from backends import get_backend
from backends.common import NAGA_BASIS, optimized_spirv_counts, spirv_op_counts
from backends.mesa import native_limits
from backends.naga_spirv import entry_points, naga_spirv
from dsl import Effect, Scene, mat4, normalize, texture, vec2, vec3, vec4
from dsl.pipeline import build
from shadeonce.cli import main

ROOT = Path(__file__).resolve().parent.parent
GGX = ROOT / "examples" / "ggx_spheres.py"
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
NAGA_TOOL_ID = 28  # the Khronos SPIR-V registry's generator id of naga (glslang's is 8)


def cli(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


LISTING = """\
; SPIR-V
               OpCapability Shader
               OpName %main "main"
               OpDecorate %out Location 0
      %float = OpTypeFloat 32
    %float_1 = OpConstant %float 1
        %out = OpVariable %_ptr_Output_v4float Output
       %main = OpFunction %void None %3
          %5 = OpLabel
          %6 = OpLoad %v4float %in
          %7 = OpVectorShuffle %v3float %6 %6 0 1 2
          %8 = OpExtInst %v3float %1 Normalize %7
          %9 = OpMatrixTimesVector %v4float %m %6
         %10 = OpFAdd %v4float %9 %6
         %11 = OpFOrdLessThan %bool %x %float_1
               OpSelectionMerge %12 None
               OpBranchConditional %11 %13 %12
         %13 = OpLabel
               OpKill
         %12 = OpLabel
         %14 = OpImageSampleImplicitLod %v4float %s %uv
         %15 = OpPhi %float %a %5 %b %13
               OpStore %out %14
               OpReturn
               OpFunctionEnd
"""


def test_executable_ops_are_the_documented_ones():
    # normalize, the matrix product, the add, the compare, the conditional branch and the kill are
    # executable; the load, shuffle, labels, merge, phi, store, return and declarations are not
    assert spirv_op_counts(LISTING) == {"spirv_alu": 6, "spirv_tex": 1}
    planted = LISTING.replace("         %10 = OpFAdd", "         %10 = OpCopyObject")
    assert spirv_op_counts(planted) == {"spirv_alu": 5, "spirv_tex": 1}


def test_the_count_table_leads_with_the_spirv_count_and_keeps_the_ir_count(capsys):
    code, out, err = cli(capsys, "count", GGX, "--json")
    assert code == 0, err
    report = json.loads(out)
    bases = {t: {s: row["basis"] for s, row in stages.items()} for t, stages in report["targets"].items()}
    assert bases["glsl"] == bases["hlsl"] == bases["glsl_vk"] == {"vertex": "glslang+spirv-opt",
                                                                   "fragment": "glslang+spirv-opt"}
    assert bases["wgsl"] == {"vertex": NAGA_BASIS, "fragment": NAGA_BASIS}
    assert bases["glsl_es"] == {"vertex": "ir", "fragment": "ir"}
    for target, stages in report["targets"].items():
        for stage, row in stages.items():
            assert row["total"] == row["alu"] + row["tex"], (target, stage)
            assert row["ir_total"] == row["ir_alu"] + row["ir_tex"], (target, stage)
            if row["basis"] != "ir":
                assert (row["alu"], row["tex"]) == (row["spirv_alu"], row["spirv_tex"]), (target, stage)
    # HLSL's SPIR-V is shorter than the IR here: the primary count is not the IR's under another name
    hlsl = report["targets"]["hlsl"]["fragment"]
    assert hlsl["total"] < hlsl["ir_total"], hlsl
    # the refused ARB keeps its row with its reason
    assert "arb" in report["refused"] and "ARBfp1.0" in report["refused"]["arb"]
    code, table, err = cli(capsys, "count", GGX)
    header = table.splitlines()[1].split()
    assert header[:9] == ["target", "stage", "total", "alu", "tex", "temporaries", "basis", "ir_total", "ir_alu"]
    assert "spirv_alu" not in header
    assert any(line.startswith("arb") and "refused: arb fragment program" in line for line in table.splitlines())


def test_flagship_count_table(capsys, golden):
    """The flagship's counts, every target: ARB's instructions, and SPIR-V equal to the IR's."""
    code, out, err = cli(capsys, "count", FLAGSHIP)
    assert code == 0, err
    golden("counts/view_dependent_bump.txt", out)


def test_ggx_count_table(capsys, golden):
    code, out, err = cli(capsys, "count", GGX)
    assert code == 0, err
    golden("counts/ggx_spheres.txt", out)


def _one_product(extra_multiply: bool):
    def vertex(v, scene):
        position = v.attribute("position", vec3)
        v.position(v.uniform("view_proj", mat4) * vec4(position, 1.0))
        v.out("uv", v.attribute("uv", vec2))
        if extra_multiply:
            v.out("gain", position.x)

    def fragment(f, scene):
        uv = f.varying("uv", vec2)
        colour = texture(f.texture("albedo_map"), uv)
        tint = f.uniform("tint", vec3)
        if extra_multiply:
            tint = tint * f.varying("gain", float)  # a varying: no preshader can take it to the host
        f.out("color", vec4(normalize(colour.xyz * tint), 1.0))

    return build(Effect("one_product", vertex, fragment), Scene(constants=()))


def test_wgsl_counts_naga_spirv():
    emitted = get_backend("wgsl").emit(_one_product(False))
    text = emitted.files[".wgsl"]
    spirv = naga_spirv(text, {"vertex": "vs_main", "fragment": "fs_main"},
                       [(i["location"], {"vec2": "float32x2", "vec3": "float32x3"}[i["type"]],
                         {"vec2": 8, "vec3": 12}[i["type"]]) for i in emitted.stages["vertex"].bindings["inputs"]],
                       1, "one_product.wgsl")
    for stage, code in spirv.items():
        generator = struct.unpack_from("<I", code, 8)[0]  # the id belongs in the upper half; naga writes it whole
        assert NAGA_TOOL_ID in (generator, generator >> 16), (stage, hex(generator))  # naga made it, not glslang
        assert entry_points(code) == [(stage, {"vertex": "vs_main", "fragment": "fs_main"}[stage])]
        counted = optimized_spirv_counts(code, stage, NAGA_BASIS)
        mine = emitted.stages[stage].counts.as_dict()
        assert (mine["alu"], mine["tex"], mine["basis"]) == (counted["spirv_alu"], counted["spirv_tex"], NAGA_BASIS)
    fragment = emitted.stages["fragment"].counts.as_dict()
    assert fragment["tex"] == 1 and fragment["alu"] >= 2, fragment
    # one more multiplication in the WGSL is one more op in naga's SPIR-V
    more = get_backend("wgsl").emit(_one_product(True)).stages["fragment"].counts.as_dict()
    assert more["alu"] == fragment["alu"] + 1, (more, fragment)


def test_no_validate_counts_the_ir(tmp_path):
    assert main(["emit", str(GGX), "--target", "wgsl,glsl", "--no-validate", "--out", str(tmp_path)]) == 0
    stages = json.loads((tmp_path / "ggx_spheres.json").read_text())["targets"]["wgsl"]["stages"]
    assert {s["counts"]["basis"] for s in stages.values()} == {"ir"}


def test_arb_limits_spec_refuses_what_native_accepts(capsys, tmp_path):
    code, out, err = cli(capsys, "count", GGX, "--target", "arb")
    assert code == 1 and len(err.splitlines()) == 1, err
    assert re.search(r"\b\d+ alu exceed the 48 allowed by ARBfp1\.0 \(\d+ too many\)", err) and "--arb-limits native" in err, err
    code, out, err = cli(capsys, "count", GGX, "--target", "arb", "--arb-limits", "native", "--json")
    assert code == 0, err
    fragment = json.loads(out)["targets"]["arb"]["fragment"]
    limits = native_limits("fragment")
    assert 48 < fragment["alu"] <= limits["alu"] and fragment["basis"] == "arb", (fragment, limits)
    assert native_limits("fragment") is not native_limits("fragment")  # a copy of the cached query
    code, out, err = cli(capsys, "emit", GGX, "--target", "arb", "--arb-limits", "native", "--out", tmp_path / "n")
    assert code == 0, err
    assert (tmp_path / "n" / "ggx_spheres.fp").read_text().startswith("!!ARBfp1.0")
    code, out, err = cli(capsys, "emit", GGX, "--target", "arb", "--out", tmp_path / "s")
    assert code == 1 and "ARBfp1.0" in err and not (tmp_path / "s").exists(), err
    code, out, err = cli(capsys, "count", GGX, "--arb-limits", "exact")
    assert code == 2 and "--arb-limits" in err, err


def test_native_refusal_names_mesas_limits():
    from backends.arb import check_limits
    from backends.common import BackendError

    counts = get_backend("arb").emit(_one_product(False)).stages["fragment"].counts
    limits = {"alu": counts.alu - 1}  # a Mesa that allowed one ALU instruction fewer
    with pytest.raises(BackendError, match=r"exceed the \d+ allowed by Mesa's native ARBfp1\.0 limits \(1 too many\)$"):
        check_limits("fragment", counts, limits, "one_product (bare)", "native")
    check_limits("fragment", counts, {"alu": counts.alu}, "one_product (bare)", "native")


def test_savings_table_keeps_a_refused_target_in_its_row():
    from shadeonce.savings import counts_lines

    row = {"total": 3, "alu": 2, "tex": 1, "temporaries": 1}
    counts = {"glsl": {"fragment": row}, "hlsl": {"fragment": row}}
    uber = {"glsl": {"fragment": dict(row, total=5, alu=4)}}
    lines = counts_lines(counts, uber, {"arb": "arb fragment program of x (y): 65 alu exceed the 48 allowed"})
    assert any(line.split()[:3] == ["glsl", "fragment", "3"] and line.split()[3:5] == ["5", "2"] for line in lines)
    assert any(line.split()[:5] == ["hlsl", "fragment", "3", "refused", "-"] for line in lines), lines
    assert lines[-1].split(None, 2) == ["arb", "refused:", "arb fragment program of x (y): 65 alu exceed the 48 allowed"]


LOOP_EFFECT = """from dsl import Effect, fori_loop, mat4, texture, to_float, to_int, vec2, vec3, vec4, while_loop


def vertex(v, scene):
    v.position(v.uniform("view_proj", mat4) * vec4(v.attribute("position", vec3), 1.0))
    v.out("uv", v.attribute("uv", vec2))


def fragment(f, scene):
    uv, step, albedo = f.varying("uv", vec2), f.uniform("step", vec2), f.texture("albedo_map")
    blur = fori_loop(0, 4, lambda i, acc: acc + texture(albedo, uv + step * to_float(i)), vec4(0.0))
    lights = fori_loop(0, to_int(f.uniform("light_count", float)), lambda i, acc: acc * 0.5 + to_float(i), 0.0)
    depth = while_loop(lambda d: d < texture(albedo, uv * d).x, lambda d: d + 0.125, 0.0)
    f.out("color", blur * lights + depth)


effect = Effect("loops", vertex, fragment)
"""


def test_loops_report_per_iteration_and_trip_count(tmp_path):
    from dsl.loops import loop_counts
    from shadeonce.compile import load_effect

    path = tmp_path / "loops.py"
    path.write_text(LOOP_EFFECT)
    program = build(load_effect(str(path)), Scene(constants=()))
    rows = {row["loop"] + ("" if row["trip_count"] is None else "4"): row for row in loop_counts(program.fragment)}
    # blur: to_float, mul, add, sample, add; lights: mul, to_float, add; the march: the test's
    # mul, sample, lt (swizzles are free) and the body's add
    assert rows["for4"] == {"loop": "for", "line": f"{path}:11", "alu_per_iteration": 4, "tex_per_iteration": 1,
                            "trip_count": 4, "trip": "constant bounds"}
    assert (rows["for"]["alu_per_iteration"], rows["for"]["tex_per_iteration"], rows["for"]["trip"]) == \
        (3, 0, "traced bound")
    assert (rows["while"]["alu_per_iteration"], rows["while"]["tex_per_iteration"], rows["while"]["trip"]) == \
        (3, 1, "data-dependent exit")


def test_the_count_table_lists_the_loops_whatever_the_targets_refuse(tmp_path, capsys):
    path = tmp_path / "loops.py"
    path.write_text(LOOP_EFFECT)
    code, out, err = cli(capsys, "count", path, "--json")
    assert code == 0, err
    report = json.loads(out)
    assert [row["trip"] for row in report["loops"]["fragment"]] == ["constant bounds", "traced bound",
                                                                    "data-dependent exit"], report["loops"]
    assert report["loops"]["fragment"][0] == {"loop": "for", "line": f"{path}:11", "alu_per_iteration": 4,
                                              "tex_per_iteration": 1, "trip_count": 4, "trip": "constant bounds"}
    code, table, err = cli(capsys, "count", path)
    assert code == 0, err
    assert table.splitlines()[-3:] == [
        f"loop: fragment for at {path}:11: 4 alu + 1 tex IR ops per iteration, 4 iterations (constant bounds)",
        f"loop: fragment for at {path}:12: 3 alu + 0 tex IR ops per iteration, trip count unknown (traced bound)",
        f"loop: fragment while at {path}:13: 3 alu + 1 tex IR ops per iteration, trip count unknown "
        f"(data-dependent exit)"]
