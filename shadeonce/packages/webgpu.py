"""`emit --package webgpu`: NAME.webgpu.js, an ES module that builds a WebGPU render pipeline of the
emitted WGSL, with its bind-group layout, vertex buffers and uniform buffers made from the
reflection file's @group/@binding/@location and byte offsets, and that binds textures and
samplers by the effect's names.

The module has no dependency. Its `createEffect(device, {format})` returns an object with
`set({name: value})` (uniforms by the effect's names; matrices column-major as WebGPU, WebGL and
three.js hold them, a mat3 as 9 numbers), `setTexture(name, view, sampler?)` and
`draw(pass, buffers, {vertexCount | indexBuffer, indexCount})`. Derived uniforms (preshaders)
are computed from the user's in `set`, by the generated host code. docs/engines.md shows it in use.
"""
from __future__ import annotations

from typing import Mapping

from dsl import Program

from . import PackageRefusal, defaults, js, js_table, template
from ..hostcode import javascript_host_code

FORMATS = {"float": "float32", "vec2": "float32x2", "vec3": "float32x3", "vec4": "float32x4"}
COMPONENTS = {"float": 1, "vec2": 2, "vec3": 3, "vec4": 4}
_SIZE = {"float": 4, "vec2": 8, "vec3": 12, "vec4": 16, "mat3": 48, "mat4": 64}


VIEW_DIMENSIONS = {"2d": "2d", "2d_shadow": "2d", "cube": "cube", "3d": "3d", "2d_array": "2d-array"}


def _address(mode: str | None) -> str:
    """The reflection's address mode in WebGPU's words (its WGSL reflection never says clamp_to_border:
    the shader reads the border itself)."""
    return {"clamp_to_edge": "clamp-to-edge", "mirror_repeat": "mirror-repeat"}.get(mode, mode or "repeat")


def layout(emitted) -> dict:
    """What the module builds from the reflection: attributes, uniform buffers, textures."""
    stages = emitted.stages
    vertex, fragment = stages["vertex"].bindings, stages["fragment"].bindings
    attributes = [{"name": a["name"], "location": a["location"], "format": FORMATS[a["type"]],
                   "stride": 4 * COMPONENTS[a["type"]]} for a in vertex["inputs"]]
    buffers: dict[int, dict] = {}
    for kind, bindings in (("vertex", vertex), ("fragment", fragment)):
        sizes = {b["binding"]: b["size"] for b in bindings.get("uniform_buffers", [])}
        for u in bindings["uniforms"]:
            buffer = buffers.setdefault(u["binding"], {"group": u["group"], "binding": u["binding"], "stages": [],
                                                       "size": 0, "members": []})
            if kind not in buffer["stages"]:
                buffer["stages"].append(kind)
            if all(m["name"] != u["name"] for m in buffer["members"]):
                # a matrix's columns: 16 bytes apart in WGSL's uniform layout, unless the reflection says
                buffer["members"].append({"name": u["name"], "type": u["type"], "offset": u["offset"],
                                          "matrixStride": u.get("matrix_stride") or 16})
            end = -(-(u["offset"] + _SIZE[u["type"]]) // 16) * 16
            buffer["size"] = max(buffer["size"], sizes.get(u["binding"], 0), end)
    textures: dict[str, dict] = {}
    for kind, bindings in (("vertex", vertex), ("fragment", fragment)):
        for t in bindings["textures"]:
            state = t.get("sampler_state", {})
            kind = state.get("kind", "2d")
            sampler = {"addressModeU": _address(state.get("address_u")), "addressModeV": _address(state.get("address_v")),
                       "addressModeW": _address(state.get("address_w")),
                       "magFilter": state.get("mag_filter", "linear"), "minFilter": state.get("min_filter", "linear"),
                       # WebGPU has no "none": one mip level, which nearest reads
                       "mipmapFilter": {"none": "nearest"}.get(state.get("mipmap_filter"), state.get("mipmap_filter",
                                                                                                     "linear"))}
            if kind == "2d_shadow":
                sampler["compare"] = "less-equal"
            entry = textures.setdefault(t["name"], {"name": t["name"], "group": t["group"], "binding": t["binding"],
                                                    "samplerBinding": t["sampler_binding"], "sampler": sampler,
                                                    "mipmaps": bool(state.get("mipmaps", False)), "stages": [],
                                                    "viewDimension": VIEW_DIMENSIONS[kind],
                                                    "sampleType": "depth" if kind == "2d_shadow" else "float",
                                                    "samplerType": "comparison" if kind == "2d_shadow"
                                                    else "filtering"})
            entry["stages"].append(kind)
    return {"entryPoints": {"vertex": vertex.get("entry_point", "vs_main"),
                            "fragment": fragment.get("entry_point", "fs_main")},
            "attributes": attributes, "uniformBuffers": [buffers[b] for b in sorted(buffers)],
            "textures": list(textures.values()),
            "colorTargets": len([o for o in fragment["outputs"] if o["role"] == "color"])}


def files(program: Program, emitted: Mapping, name: str) -> dict[str, str]:
    wgsl = emitted["wgsl"]
    info = layout(wgsl)
    if any(b["group"] != 0 for b in info["uniformBuffers"] + info["textures"]):
        raise PackageRefusal("the WGSL binds outside @group(0), which this package does not lay out")
    text = template("webgpu.js.j2").render(
        effect=program.name, scene=program.scene, wgsl_file=name + ".wgsl", wgsl=js(wgsl.files[".wgsl"]),
        layout=js(info), defaults=js_table(defaults(program)),
        derived=javascript_host_code(program, f"{program.name}, scene {program.scene}"))
    return {name + ".webgpu.js": text}
