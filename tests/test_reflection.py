"""The reflection file (NAME.json) against docs/reflection.schema.json for every example scene and
every target, its buffer sizes taken by wgpu as they are, and the host code of derived uniforms
(NAME.host.py run by Python, NAME.host.js by Node.js) against the interpreter."""
from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import dsl
from dsl import (Effect, abs_, clamp, cos, cross, dot, exp2, floor, fract, length, log2, max_, min_, mix, normalize,
                 pow_, reflect, saturate, select, sign, sin, smoothstep, sqrt, step, texture, vec2, vec3, vec4)
from dsl.domain import random_inputs
from dsl.host import derived_value, user_inputs
from dsl.pipeline import build
from shadeonce import compile as compiler
from shadeonce.cli import main
from shadeonce.hostcode import host_files
from builtin_effects import HOST_BUILTINS
from small_effects import PLAIN, quad_vertex

ROOT = Path(__file__).resolve().parent.parent
SCHEMA = json.loads((ROOT / "docs" / "reflection.schema.json").read_text())
SCENES = sorted((ROOT / "examples" / "scenes").glob("*.toml"))
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"


@pytest.fixture(scope="module")
def emitted_dir(tmp_path_factory):
    """Every example scene of every example effect, every target (the optional one too), unvalidated."""
    out = tmp_path_factory.mktemp("reflection")
    for effect in sorted((ROOT / "examples").glob("*.py")):
        scenes = ["--scene", *map(str, SCENES)] if effect == FLAGSHIP else []  # the scenes set the flagship's keys
        code = main(["emit", str(effect), *scenes, "--target", "all,glsl_es_highp,glsl_vk_separate", "--no-validate",
                     "--jobs", "2", "--no-cache", "--out", str(out)])
        assert code == 0
    return out


def test_every_reflection_file_passes_the_schema(emitted_dir):
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    files = sorted(emitted_dir.glob("*.json"))
    assert len(files) == len(SCENES) + len(list((ROOT / "examples").glob("*.py"))) - 1
    for path in files:
        data = json.loads(path.read_text())
        jsonschema.validate(data, SCHEMA)
        refused = set(data.get("refused", {}))  # --target all: a target that cannot express the effect
        # GGX's 65 ALU instructions exceed ARBfp1.0's 48, and ARB has no texture size query (the
        # shadow-mapping port's textureSize); HLSL writes that query as a helper around GetDimensions
        assert refused <= {"arb"}, data.get("refused")
        if path.stem == "shadow_mapping":
            assert "texture_size" in data["refused"]["arb"] and "\n" not in data["refused"]["arb"]
            assert "so_texture_size_2d(" in (emitted_dir / "shadow_mapping.hlsl").read_text()
        assert set(data["targets"]) | refused == set(compiler.available_targets()) | {"glsl_es_highp",
                                                                                     "glsl_vk_separate"}
        for name in data["host_code"].values():
            assert (emitted_dir / name).is_file(), name


def test_the_schema_refuses_an_incomplete_file(emitted_dir):
    """Planted faults: a buffered uniform without its offset; a texture without its sampler state."""
    data = json.loads((emitted_dir / "view_dependent_bump.json").read_text())
    uniform = data["targets"]["glsl_vk"]["stages"]["fragment"]["bindings"]["uniforms"][0]
    del uniform["offset"]
    with pytest.raises(jsonschema.ValidationError, match="offset"):
        jsonschema.validate(data, SCHEMA)
    data = json.loads((emitted_dir / "view_dependent_bump.json").read_text())
    del data["targets"]["glsl_es"]["stages"]["fragment"]["bindings"]["textures"][0]["sampler_state"]
    with pytest.raises(jsonschema.ValidationError, match="sampler_state"):
        jsonschema.validate(data, SCHEMA)


def test_buffers_and_textures_say_where_everything_is(emitted_dir):
    data = json.loads((emitted_dir / "view_dependent_bump.everything.json").read_text())
    for target in ("glsl_vk", "hlsl", "wgsl"):
        fragment = data["targets"][target]["stages"]["fragment"]["bindings"]
        (buffer,) = fragment["uniform_buffers"]
        members = {u["name"]: (u["offset"], u["size"]) for u in fragment["uniforms"]}
        assert members["ambient"] == (16, 12) and members["so_pre0"] == (44, 4), (target, members)
        assert buffer["size"] == 48
        vertex = data["targets"][target]["stages"]["vertex"]["bindings"]
        model = next(u for u in vertex["uniforms"] if u["name"] == "model")
        assert (model["matrix_stride"], model["matrix_order"], model["size"]) == (16, "column_major", 64)
    es = data["targets"]["glsl_es"]["stages"]["fragment"]["bindings"]
    assert all(u["buffer"] is None for u in es["uniforms"]) and es["uniform_buffers"] == []
    states = {t["name"]: t["sampler_state"] for t in es["textures"]}
    # the high-pass weight samples normal_map at a coarser level: mipmaps there, none elsewhere
    assert states["normal_map"]["mipmap_filter"] == "linear" and states["normal_map"]["mipmaps"]
    assert states["albedo_map"]["mipmap_filter"] == "none" and states["albedo_map"]["address_u"] == "repeat"
    assert [t["unit"] for t in es["textures"]] == list(range(len(es["textures"])))
    arb = data["targets"]["arb"]["stages"]["fragment"]["bindings"]
    for u in arb["uniforms"]:  # program.local[i].c is byte 16 i + 4 c
        first = u["binding"][0]
        index = int(first.split("[")[1].split("]")[0])
        component = "xyzw".index(first[-1]) if first.count(".") > 1 else 0
        assert u["offset"] == 16 * index + 4 * component


def test_wgsl_buffer_sizes_are_what_wgpu_binds(emitted_dir):
    """A uniform buffer of exactly the reflected size binds to the pipeline wgpu builds from the WGSL."""
    import wgpu

    from backends import run_wgpu

    data = json.loads((emitted_dir / "view_dependent_bump.json").read_text())
    text = (emitted_dir / "view_dependent_bump.wgsl").read_text()
    dev = run_wgpu.device()
    module = dev.create_shader_module(code=text)
    stages = data["targets"]["wgsl"]["stages"]
    layouts = [{"array_stride": 4 * {"float": 1, "vec2": 2, "vec3": 3, "vec4": 4}[d["type"]],
                "attributes": [{"format": {"vec2": "float32x2", "vec3": "float32x3", "vec4": "float32x4"}[d["type"]],
                                "offset": 0, "shader_location": d["location"]}]} for d in stages["vertex"]["bindings"]["inputs"]]
    pipeline = dev.create_render_pipeline(layout="auto", vertex={"module": module, "entry_point": "vs_main",
                                                                 "buffers": layouts},
                                          fragment={"module": module, "entry_point": "fs_main",
                                                    "targets": [{"format": "rgba8unorm"}]})
    entries = []
    for stage in stages.values():
        for buffer in stage["bindings"]["uniform_buffers"]:
            data_buffer = dev.create_buffer(size=buffer["size"], usage=wgpu.BufferUsage.UNIFORM)
            entries.append({"binding": buffer["binding"], "resource": {"buffer": data_buffer, "offset": 0,
                                                                       "size": buffer["size"]}})
    for t in stages["fragment"]["bindings"]["textures"]:
        tex = dev.create_texture(size=(1, 1, 1), format="rgba8unorm", usage=wgpu.TextureUsage.TEXTURE_BINDING)
        entries += [{"binding": t["binding"], "resource": tex.create_view()},
                    {"binding": t["sampler_binding"], "resource": dev.create_sampler()}]
    dev.create_bind_group(layout=pipeline.get_bind_group_layout(0), entries=sorted(entries, key=lambda e: e["binding"]))


# ----- host code ------------------------------------------------------------------------------------

def _host_ops_fragment(f, scene):
    """Uniform-only arithmetic of many ops, hoisted into derived uniforms, then used per pixel."""
    a, b, c = f.uniform("gain", float), f.uniform("axis", vec3), f.uniform("frame", dsl.mat3)
    turned = normalize(c * b) * cos(a) + cross(b, vec3(0.0, 1.0, 0.0)) * sin(a)
    wave = smoothstep(0.0, 2.0, abs_(a)) + step(0.5, fract(a)) - floor(a * 0.5) + sign(a) * exp2(-abs_(a))
    shaped = reflect(turned, normalize(b)) * clamp(a, -1.0, 1.0) + mix(b, turned, saturate(a))
    extra = sqrt(length(b) + 1.0) + log2(dot(b, b) + 2.0) + pow_(abs_(a) + 1.0, 0.5) + max_(a, 0.25) - min_(a, 0.75)
    chosen = select(a > 0.0, shaped, turned)
    uv = f.varying("quad_uv", vec2)
    f.out("color", vec4(chosen * extra + wave, 1.0) * texture(f.texture("base_map"), uv))


HOST_OPS = Effect("host_ops", quad_vertex, _host_ops_fragment)


def _programs(flagship):
    programs = [build(flagship, dsl.load_scene(str(s))) for s in SCENES]
    programs = [p for p in programs if p.derived] + [build(HOST_OPS, PLAIN), build(HOST_BUILTINS, PLAIN)]
    assert len(programs) >= 3 and all(p.derived for p in programs)
    return programs


def _samples(program, count: int = 8):
    """Random user uniforms feeding the derived ones, in the shapes `shadeonce eval` takes."""
    from dsl.trace import in_trace_of

    nodes = {n.attr[1]: n for kind in ("vertex", "fragment") for n in user_inputs(program, kind)
             if n.attr[0] == "uniform"}  # a derived uniform of either stage (range reduction: eye_pos)
    rng = np.random.default_rng(5)
    out = []
    for _ in range(count):
        with in_trace_of(program):  # the domains the effect declared
            values = random_inputs(list(nodes.values()), 1, rng)
        out.append({k: np.asarray(v, dtype=np.float64) for k, v in values.items()})
    return out


def _close(got, want) -> bool:
    got, want = np.asarray(got, dtype=np.float64).reshape(-1), np.asarray(want, dtype=np.float64).reshape(-1)
    return bool(np.allclose(got, want, rtol=1e-12, atol=1e-12, equal_nan=True))


def test_python_host_code_computes_what_the_interpreter_does(flagship, tmp_path):
    for program in _programs(flagship):
        namespace: dict = {}
        exec(compile(host_files(program, "x")[".host.py"], f"{program.scene}.host.py", "exec"), namespace)
        assert set(namespace["DERIVED"]) == {name for name, _ in program.derived}
        for given in _samples(program):
            got = namespace["derive"](given)
            for name, _ in program.derived:
                assert _close(got[name], derived_value(program, name, given)), (program.name, program.scene, name)


def test_planted_host_code_bug_is_caught(flagship):
    program = build(HOST_OPS, PLAIN)
    text = host_files(program, "x")[".host.py"]
    assert "np.cos(" in text
    namespace: dict = {}
    exec(compile(text.replace("np.cos(", "np.sin(", 1), "bug.host.py", "exec"), namespace)
    given = _samples(program, 1)[0]
    got = namespace["derive"](given)
    assert not all(_close(got[name], derived_value(program, name, given)) for name, _ in program.derived)


def test_javascript_host_code_computes_what_the_interpreter_does(flagship, tmp_path):
    node = shutil.which("node") or shutil.which("nodejs")
    assert node, "Node.js is missing: scripts/setup.sh installs Debian's nodejs"
    cases = []
    for i, program in enumerate(_programs(flagship)):
        (tmp_path / f"host{i}.mjs").write_text(host_files(program, "x")[".host.js"])
        for given in _samples(program, 4):
            # matrices as nested [row][column] arrays, as the Python side takes them; vectors as arrays
            cases.append({"module": f"./host{i}.mjs", "given": {k: v.tolist() for k, v in given.items()},
                          "want": {name: np.asarray(derived_value(program, name, given)).reshape(-1).tolist()
                                   for name, _ in program.derived}})
    (tmp_path / "cases.json").write_text(json.dumps(cases))
    (tmp_path / "run.mjs").write_text("""
import { readFileSync } from 'node:fs';
const cases = JSON.parse(readFileSync(new URL('./cases.json', import.meta.url)));
const out = [];
for (const c of cases) {
  const { derive } = await import(c.module);
  const got = derive(c.given);
  out.push(Object.fromEntries(Object.entries(got).map(([k, v]) => [k, [].concat(v)])));
}
console.log(JSON.stringify(out));
""")
    result = subprocess.run([node, "run.mjs"], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    for case, got in zip(cases, json.loads(result.stdout), strict=True):
        for name, want in case["want"].items():
            assert _close(got[name], want) or all(math.isnan(w) for w in want), (case["module"], name, got[name], want)


# ----- engine conventions ---------------------------------------------------------------------------

def test_engine_tables_cover_the_flagship_and_match_the_docs(flagship):
    from shadeonce.engines import MAPPINGS, engines_markdown

    docs = (ROOT / "docs" / "engines.md").read_text()
    begin = docs.index("\n", docs.index("<!-- engines-table:begin")) + 1
    assert docs[begin:docs.index("<!-- engines-table:end -->")] == engines_markdown(), \
        "docs/engines.md is out of date: rewrite its table from shadeonce.engines.engines_markdown()"
    program = build(flagship, flagship.default_scene)
    builtins = {n.attr[1] for n in program.vertex.inputs if n.attr[0] in ("attribute", "uniform")}
    builtins |= {o.name for o in program.fragment.outputs}
    for engine, rows in MAPPINGS.items():
        assert builtins <= {row.name for row in rows}, (engine, sorted(builtins - {row.name for row in rows}))
