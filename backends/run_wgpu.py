"""Run emitted WGSL (and SPIR-V, e.g. HLSL through glslang) fragment stages through wgpu on lavapipe.

lavapipe is Mesa's CPU Vulkan driver; wgpu-py hands it WGSL or SPIR-V bytes, both checked by
naga first. Per-fragment inputs arrive as in backends/run_gl.py: one point per sample at the
centre of its own pixel of an rgba32float target, its varyings as vertex attributes of a
pass-through vertex module written here (a point has one vertex, so values reach the fragment
unchanged). Uniforms are written into one uniform buffer at the reflection's byte offsets
(matrices column by column, each column padded to 16 bytes as WGSL and HLSL lay them out);
textures are rgba32float (the device asks for `float32-filterable`) with a linear, repeating
sampler, and mip levels from dsl.interp.TextureData with a linear mipmap filter when the stage
samples with a bias or an explicit level. Asked for the discard mask (discard=True), a run
also writes a stencil8 attachment wherever a fragment survives and reads its stencil aspect back.

naga holds SPIR-V to WGSL's uniform layout rules: a vec3 member must start at a multiple of 16
bytes. HLSL's tight "d3d" packing puts a float3 right after a float (packoffset c0.y), which D3D
and glslang accept but naga refuses (the default std140 packing does not); `load_module` reports
that refusal as a DriverUnavailable with naga's words, and the caller decides what to do
(shadeonce/check.py runs HLSL's SPIR-V on Mesa through GL_ARB_gl_spirv instead, backends/run_gl.py).
Vulkan GLSL's SPIR-V (glsl_vk) runs here too, after the section at the end splits its combined
image samplers.
"""
from __future__ import annotations

import re
from typing import Mapping, Sequence

import numpy as np

from dsl.interp import TextureData

from .common import (ValidationError, block_layout, component_count, component_kind, texture_for, uniform_block_bytes,
                     words_by_output, wgpu_device)

POINTS_WIDTH = 512
POINTS_HEIGHT = 256
_WGSL_TYPES = {"float": "f32", "vec2": "vec2<f32>", "vec3": "vec3<f32>", "vec4": "vec4<f32>", "int": "i32",
               "uint": "u32", **{f"{p}vec{k}": f"vec{k}<{w}>" for p, w in (("i", "i32"), ("u", "u32")) for k in (2, 3, 4)}}
_FORMATS = {"float": "float32", "vec2": "float32x2", "vec3": "float32x3", "vec4": "float32x4", "int": "sint32",
            "uint": "uint32", **{f"{p}vec{k}": f"{w}32x{k}" for p, w in (("i", "sint"), ("u", "uint")) for k in (2, 3, 4)}}
# a render target per colour output, with as many float channels as it has (WebGPU has no 3-channel
# format: a vec3 output is written as vec4 by backends/wgsl.py and the fourth channel ignored)
_TARGET_FORMATS = {1: "r32float", 2: "rg32float", 3: "rgba32float", 4: "rgba32float"}
_TEXEL_CHANNELS = {"r32float": 1, "rg32float": 2, "rgba32float": 4}


def _vertex_dtype(t: str):
    return {"i": np.int32, "u": np.uint32}.get(t[0] if t not in ("int", "uint") else t[0], np.float32)


class DriverUnavailable(RuntimeError):
    """The driver cannot run this code at all (not a numeric disagreement): names why."""


def device():
    """A wgpu device on lavapipe with float32 textures filterable (the interpreter filters them)."""
    return wgpu_device(("float32-filterable",))


def driver_name() -> str:
    info = device().adapter.info
    return f"{info.get('device', 'unknown')} ({info.get('backend_type', '?')}, wgpu)"


def load_module(code, filename: str):
    """A shader module from WGSL text or SPIR-V bytes; naga's refusal is a DriverUnavailable."""
    try:
        return device().create_shader_module(code=code)
    except Exception as err:  # GPUValidationError carries naga's report
        words = [line.strip() for line in str(err).splitlines()
                 if line.strip() and not line.strip().startswith(("┌", "│", "Caused by", "In wgpu"))
                 and not line.strip()[0].isdigit()]
        raise DriverUnavailable(f"{filename}: naga (wgpu) rejects it: {' '.join(dict.fromkeys(words))}") from None


def passthrough_vertex_wgsl(varyings: Sequence[dict]) -> str:
    """A vertex module that places each point and passes its varyings on to @location(i)."""
    fields_in = ["    @location(0) so_pixel: vec2<f32>,"]
    fields_out = ["    @builtin(position) so_position: vec4<f32>,"]
    copies = []
    for i, v in enumerate(varyings):
        t = _WGSL_TYPES[v["type"]]
        flat = "@interpolate(flat) " if v["type"][0] in "iu" else ""  # int varyings are never interpolated
        fields_in.append(f"    @location({i + 1}) v{i}: {t},")
        fields_out.append(f"    @location({v['location']}) {flat}v{i}: {t},")
        copies.append(f"    so_out.v{i} = so_in.v{i};")
    return "\n".join([
        "// shadeonce: one point per sample, varyings passed through",
        "struct so_PointIn {", *fields_in, "}",
        "struct so_PointOut {", *fields_out, "}",
        "@vertex", "fn vs_main(so_in: so_PointIn) -> so_PointOut {",
        # depth 0.5 (clip z 0.5 here, 0 in GL's [-1, 1]), so f.frag_coord.z is what run_gl gives
        "    var so_out: so_PointOut;", "    so_out.so_position = vec4<f32>(so_in.so_pixel, 0.5, 1.0);",
        *copies, "    return so_out;", "}", ""])


_WGPU_ADDRESS = {"repeat": "repeat", "clamp": "clamp-to-edge", "mirror": "mirror-repeat",
                 "border": "clamp-to-edge"}  # WebGPU has no border: the WGSL backend emulates it in the shader


def _layers(texture: TextureData, texels: np.ndarray) -> tuple[int, int, int]:
    """(width, height, depth or layers) of one level of a texture of its kind."""
    if texture.kind in ("2d", "2d_shadow"):
        return texels.shape[1], texels.shape[0], 1
    return texels.shape[2], texels.shape[1], texels.shape[0]


def _write_levels(dev, tex, texture: TextureData, channels: int) -> None:
    for level, texels in enumerate(texture.levels):
        data = np.ascontiguousarray(texels[..., :channels], dtype=np.float32)
        w, h, d = _layers(texture, data)
        dev.queue.write_texture({"texture": tex, "mip_level": level, "origin": (0, 0, 0)}, data.tobytes(),
                                {"offset": 0, "bytes_per_row": w * 4 * channels, "rows_per_image": h}, (w, h, d))


_DEPTH_COPY = """
@group(0) @binding(0) var so_source: texture_2d<f32>;
@vertex fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let corner = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(corner * 2.0 - 1.0, 0.0, 1.0);
}
@fragment fn fs_main(@builtin(position) p: vec4<f32>) -> @builtin(frag_depth) f32 {
    return textureLoad(so_source, vec2<i32>(p.xy), 0).r;
}
"""


def _depth_texture(dev, texture: TextureData):
    """A depth32float texture holding the red channel of each level. WebGPU cannot copy into a
    depth32float texture, so each level is drawn: a full-screen triangle writes frag_depth from an
    r32float copy of the level (textureLoad, exact), with depth compare always."""
    import wgpu

    w, h, _ = _layers(texture, texture.levels[0])
    depth = dev.create_texture(size=(w, h, 1), format="depth32float", mip_level_count=len(texture.levels),
                               usage=wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.RENDER_ATTACHMENT)
    module = dev.create_shader_module(code=_DEPTH_COPY)
    pipeline = dev.create_render_pipeline(
        layout="auto", vertex={"module": module, "entry_point": "vs_main"},
        primitive={"topology": "triangle-list"},
        depth_stencil={"format": "depth32float", "depth_write_enabled": True, "depth_compare": "always"},
        fragment={"module": module, "entry_point": "fs_main", "targets": []})
    encoder = dev.create_command_encoder()
    keep = []
    for level, texels in enumerate(texture.levels):
        lw, lh, _ = _layers(texture, texels)
        source = dev.create_texture(size=(lw, lh, 1), format="r32float",
                                    usage=wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_DST)
        data = np.ascontiguousarray(texels[..., 0], dtype=np.float32)
        dev.queue.write_texture({"texture": source, "mip_level": 0, "origin": (0, 0, 0)}, data.tobytes(),
                                {"offset": 0, "bytes_per_row": lw * 4, "rows_per_image": lh}, (lw, lh, 1))
        group = dev.create_bind_group(layout=pipeline.get_bind_group_layout(0),
                                      entries=[{"binding": 0, "resource": source.create_view()}])
        view = depth.create_view(base_mip_level=level, mip_level_count=1)
        rpass = encoder.begin_render_pass(color_attachments=[], depth_stencil_attachment={
            "view": view, "depth_clear_value": 0.0, "depth_load_op": "clear", "depth_store_op": "store"})
        rpass.set_pipeline(pipeline)
        rpass.set_bind_group(0, group)
        rpass.draw(3)
        rpass.end()
        keep += [source, group, view]
    dev.queue.submit([encoder.finish()])
    return depth


_VIEW = {"2d": "2d", "2d_shadow": "2d", "cube": "cube", "3d": "3d", "2d_array": "2d-array"}


def _texture(dev, texture: TextureData):
    """The texture of its kind with all its levels, and a sampler with its state."""
    import wgpu

    kind = texture.kind
    if texture.sampler.wrap == "border" and kind != "cube":  # a cube filters across faces: wrap is unused
        raise DriverUnavailable(f"texture {texture.name}: WebGPU has no border colour, so wgpu cannot sample "
                                f"with clamp to border (the WGSL backend emulates it in the shader; SPIR-V "
                                f"cannot run on wgpu)")
    if kind == "2d_shadow":
        tex = _depth_texture(dev, texture)
    else:
        tex = dev.create_texture(size=_layers(texture, texture.levels[0]), format="rgba32float",
                                 dimension="3d" if kind == "3d" else "2d",
                                 usage=wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_DST,
                                 mip_level_count=len(texture.levels))
        _write_levels(dev, tex, texture, 4)
    state = texture.sampler
    mip = state.mipmap
    if mip == "auto":
        mip = "linear" if len(texture.levels) > 1 else None
    address = _WGPU_ADDRESS[state.wrap]
    extra = {"compare": "less-equal"} if kind == "2d_shadow" else {}
    sampler = dev.create_sampler(address_mode_u=address, address_mode_v=address, address_mode_w=address,
                                 mag_filter=state.texel_filter, min_filter=state.texel_filter,
                                 mipmap_filter=mip or "nearest", lod_max_clamp=32.0 if mip else 0.0, **extra)
    return tex, sampler, _VIEW[kind]


class Resources:
    """What a draw binds in group 0: uniform buffers by binding and textures with their samplers."""

    def __init__(self):
        self.uniforms: list[tuple[int, bytes]] = []
        self.textures: list[tuple[int, int, TextureData]] = []  # (texture binding, sampler binding, data)

    def entries(self, dev):
        import wgpu

        entries, keep = [], []
        for binding, data in self.uniforms:
            buffer = dev.create_buffer_with_data(data=data, usage=wgpu.BufferUsage.UNIFORM)
            keep.append(buffer)
            entries.append({"binding": binding, "resource": {"buffer": buffer, "offset": 0, "size": len(data)}})
        for binding, sampler_binding, texture in self.textures:
            tex, sampler, dimension = _texture(dev, texture)
            keep += [tex, sampler]
            entries.append({"binding": binding, "resource": tex.create_view(dimension=dimension)})
            if sampler_binding is not None:  # None: the shader never samples it (textureLoad only)
                entries.append({"binding": sampler_binding, "resource": sampler})
        return sorted(entries, key=lambda e: e["binding"]), keep


# the discard mask: a pipeline that can discard also writes STENCIL_KEPT into a stencil8 attachment
# cleared to 0, wherever a fragment survives its shader (WebGPU copies the stencil aspect of
# stencil8 out; of depth24plus-stencil8 wgpu refuses it)
STENCIL_KEPT = 1
STENCIL_STATE = {"format": "stencil8", "depth_write_enabled": False, "depth_compare": "always",
                 **{face: {"compare": "always", "pass_op": "replace"} for face in ("stencil_front", "stencil_back")}}


def _render(dev, pipeline, resources: Resources, vertex_buffers: list[np.ndarray], count: int, width: int,
            height: int, index: np.ndarray | None = None, formats: Sequence[str] = ("rgba32float",),
            stencil: bool = False):
    """The draw's colour target as (height, width, 4), row 0 at window y = 0; with several
    `formats`, a list of them, one per render target (missing channels 0). With `stencil` (a
    pipeline of STENCIL_STATE), (those images, the (height, width) bool of the pixels a fragment
    was written to, rows in the same order)."""
    import wgpu

    targets = [dev.create_texture(size=(width, height, 1), format=f,
                                  usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
               for f in formats]
    entries, _keep = resources.entries(dev)
    encoder = dev.create_command_encoder()
    extra = {}
    if stencil:
        mask = dev.create_texture(size=(width, height, 1), format="stencil8",
                                  usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
        extra["depth_stencil_attachment"] = {"view": mask.create_view(), "stencil_load_op": "clear",
                                             "stencil_store_op": "store", "stencil_clear_value": 0}
    rpass = encoder.begin_render_pass(color_attachments=[{
        "view": target.create_view(), "load_op": "clear", "store_op": "store", "clear_value": (0, 0, 0, 0)}
        for target in targets], **extra)
    rpass.set_pipeline(pipeline)
    if stencil:
        rpass.set_stencil_reference(STENCIL_KEPT)
    if entries:
        rpass.set_bind_group(0, dev.create_bind_group(layout=pipeline.get_bind_group_layout(0), entries=entries))
    buffers = []
    for slot, data in enumerate(vertex_buffers):
        dtype = data.dtype if isinstance(data, np.ndarray) and data.dtype in (np.int32, np.uint32) else np.float32
        buffer = dev.create_buffer_with_data(data=np.ascontiguousarray(data, dtype=dtype).tobytes(),
                                             usage=wgpu.BufferUsage.VERTEX)
        buffers.append(buffer)
        rpass.set_vertex_buffer(slot, buffer)
    if index is not None:
        ibuf = dev.create_buffer_with_data(data=np.ascontiguousarray(index, dtype=np.uint32).tobytes(),
                                           usage=wgpu.BufferUsage.INDEX)
        rpass.set_index_buffer(ibuf, "uint32")
        rpass.draw_indexed(index.size)
    else:
        rpass.draw(count)
    rpass.end()
    dev.queue.submit([encoder.finish()])
    images = []
    for target, f in zip(targets, formats):
        channels = _TEXEL_CHANNELS[f]
        data = dev.queue.read_texture({"texture": target, "mip_level": 0, "origin": (0, 0, 0)},
                                      {"offset": 0, "bytes_per_row": width * 4 * channels, "rows_per_image": height},
                                      (width, height, 1))
        # WebGPU's framebuffer row 0 is the top; flip so row 0 is window y = 0 as in GL
        texels = np.frombuffer(data, dtype=np.float32).reshape(height, width, channels)[::-1].astype(np.float64)
        images.append(np.concatenate([texels, np.zeros((height, width, 4 - channels))], axis=2))
    images = images[0] if len(formats) == 1 and tuple(formats) == ("rgba32float",) else images
    if not stencil:
        return images
    data = dev.queue.read_texture({"texture": mask, "mip_level": 0, "origin": (0, 0, 0), "aspect": "stencil-only"},
                                  {"offset": 0, "bytes_per_row": width, "rows_per_image": height}, (width, height, 1))
    return images, np.frombuffer(data, dtype=np.uint8).reshape(height, width)[::-1] == STENCIL_KEPT


def _buffer_layout(location: int, t: str) -> dict:
    return {"array_stride": 4 * component_count(t), "step_mode": "vertex",
            "attributes": [{"format": _FORMATS[t], "offset": 0, "shader_location": location}]}


def _columns(inputs: Mapping[str, object], varyings: Sequence[dict], n: int) -> list[np.ndarray]:
    """Each varying's (n, k) values: float32, or int32 / uint32 for an int or uint varying."""
    columns = []
    for v in varyings:
        dtype = _vertex_dtype(v["type"])
        raw = np.asarray(inputs[v["name"]]).reshape(n, component_count(v["type"]))
        columns.append(raw.astype(np.int64).astype(dtype) if dtype != np.float32 else raw.astype(np.float64))
    return columns


def run_fragment(fragment_module, entry_point: str, varyings: Sequence[dict], resources: Resources,
                 inputs: Mapping[str, object], n: int, outputs: Sequence[Mapping] | None = None,
                 discard: bool = False):
    """Run a fragment entry point on n samples. `varyings`: [{"name", "type", "location"}] as the
    fragment stage reads them; `inputs[name]` their (n, k) values. Returns (n, 4) float64 of
    the one target; with `outputs` (the reflection's colour outputs, in location order), a
    render target for each and {output name: (n, size)}. With discard, (that result, the (n,)
    bool mask of the samples the shader discarded), from a stencil each kept fragment writes."""
    dev = device()
    vertex_module = load_module(passthrough_vertex_wgsl(varyings), "passthrough.wgsl")
    layouts = [_buffer_layout(0, "vec2")] + [_buffer_layout(i + 1, v["type"]) for i, v in enumerate(varyings)]
    formats = [_TARGET_FORMATS[component_count(o["type"])] for o in outputs] if outputs is not None else ["rgba32float"]
    try:
        pipeline = dev.create_render_pipeline(
            layout="auto",
            vertex={"module": vertex_module, "entry_point": "vs_main", "buffers": layouts},
            primitive={"topology": "point-list"},
            **({"depth_stencil": STENCIL_STATE} if discard else {}),
            fragment={"module": fragment_module, "entry_point": entry_point,
                      "targets": [{"format": f} for f in formats]})
    except Exception as err:
        words = " ".join(str(err).split())
        if "incompatible with the shader Float32x3" in words:  # a vec3 output of SPIR-V (HLSL, Vulkan GLSL)
            raise DriverUnavailable("WebGPU has no three-channel colour target, and this shader writes a vec3 "
                                    "colour (the WGSL backend writes it as a vec4; SPIR-V from GLSL or HLSL "
                                    "keeps it)") from None
        raise ValidationError(f"wgpu render pipeline: {words}") from None
    columns = _columns(inputs, varyings, n)
    width, height = POINTS_WIDTH, min(POINTS_HEIGHT, -(-n // POINTS_WIDTH))
    outs = [np.empty((n, 4)) for _ in formats]
    discarded = np.zeros(n, dtype=bool)
    for start in range(0, n, width * height):
        stop = min(n, start + width * height)
        i = np.arange(stop - start)
        # sample i at column i % width and row i // width counted from the top, WebGPU's and
        # Vulkan's origin, so that its @builtin(position) is what GL's gl_FragCoord is in run_gl
        # (shadeonce.samples.window_inputs); _render's rows come bottom first, hence the flip back
        x = ((i % width) + 0.5) / width * 2.0 - 1.0
        y = 1.0 - ((i // width) + 0.5) / height * 2.0
        pixels = np.stack([x, y], axis=1)
        images = _render(dev, pipeline, resources, [pixels] + [c[start:stop] for c in columns], stop - start,
                         width, height, formats=formats, stencil=discard)
        if discard:
            images, kept = images
            discarded[start:stop] = ~kept[::-1].reshape(-1)[:stop - start]
        for out, image in zip(outs, images if isinstance(images, list) else [images]):
            out[start:stop] = image[::-1].reshape(-1, 4)[:stop - start]
    result = outs[0] if outputs is None else \
        {o["name"]: out[:, :component_count(o["type"])] for o, out in zip(outputs, outs)}
    return (result, discarded) if discard else result


def wgsl_resources(bindings: Sequence[Mapping], inputs: Mapping[str, object], mipmapped: set[str]) -> Resources:
    """Group 0 of emitted WGSL stages (backends/wgsl.py's reflection), filled from the inputs."""
    resources = Resources()
    for b in bindings:
        members = [(block_layout(u), u["offset"], inputs[u["name"]]) for u in b["uniforms"]]
        if members:
            resources.uniforms.append((b["uniforms"][0]["binding"], uniform_block_bytes(members)))
        for t in b["textures"]:
            data = inputs[t["name"]]
            resources.textures.append((t["binding"], t["sampler_binding"],
                                       texture_for(t, data, t["name"] in mipmapped)))
    return resources


def never_sampled(text: str, sampler: str) -> bool:
    """Is the sampler named only where it is declared? A layout="auto" pipeline leaves out a sampler
    the code never uses (a texture read with texel fetches and size queries only), so the draw may
    bind none for it either."""
    return len(re.findall(rf"\b{re.escape(sampler)}\b", text)) == 1


def run_wgsl_fragment(text: str, bindings: Mapping, inputs: Mapping[str, object], n: int,
                      mipmapped: set[str] = frozenset(), filename: str = "shader.wgsl", every_output: bool = False,
                      discard: bool = False):
    """The emitted WGSL's fs_main on n samples (inputs as dsl.interp.evaluate takes them): (n, 4)
    of the target at location 0, or with every_output {output name: (n, size)} of every target;
    with discard, (that result, the (n,) bool mask of the discarded samples: run_fragment)."""
    module = load_module(text, filename)
    varyings = [d for d in bindings["inputs"] if d["role"] == "varying"]
    colours = [o for o in bindings["outputs"] if o["role"] == "color"]
    plain = not every_output and len(colours) == 1 and colours[0]["type"] == "vec4"  # one RGBA32F target
    resources = wgsl_resources([bindings], inputs, mipmapped)
    unused = {t["sampler_binding"] for t in bindings["textures"] if never_sampled(text, t["sampler"])}
    resources.textures = [(b, None if s in unused else s, d) for b, s, d in resources.textures]
    result = run_fragment(module, bindings.get("entry_point", "fs_main"), varyings, resources, inputs, n,
                          None if plain else colours, discard)
    result, discarded = result if discard else (result, None)
    result = result if plain or every_output else _first(result, colours)
    return (result, discarded) if discard else result


def _first(result, colours) -> np.ndarray:
    """The location-0 target as (n, 4) from run_fragment's result of either shape."""
    if isinstance(result, dict):
        first = result[colours[0]["name"]]
        return np.concatenate([first, np.zeros((first.shape[0], 4 - first.shape[1]))], axis=1)
    return result


def render_wgsl(text: str, vertex_bindings: Mapping, fragment_bindings: Mapping,
                attributes: Mapping[str, np.ndarray], triangles: np.ndarray, uniforms: Mapping[str, object],
                width: int, height: int, mipmapped: set[str] = frozenset()) -> np.ndarray:
    """Both emitted entry points on indexed triangles: (height, width, 4), row 0 at window y = 0."""
    dev = device()
    module = load_module(text, "shader.wgsl")
    inputs = vertex_bindings["inputs"]
    pipeline = dev.create_render_pipeline(
        layout="auto",
        vertex={"module": module, "entry_point": vertex_bindings.get("entry_point", "vs_main"),
                "buffers": [_buffer_layout(d["location"], d["type"]) for d in inputs]},
        primitive={"topology": "triangle-list"},
        fragment={"module": module, "entry_point": fragment_bindings.get("entry_point", "fs_main"),
                  "targets": [{"format": "rgba32float"}]})
    resources = wgsl_resources([vertex_bindings, fragment_bindings], uniforms, mipmapped)
    return _render(dev, pipeline, resources, [attributes[d["name"]] for d in inputs], 0, width, height,
                   index=np.asarray(triangles).reshape(-1))


# ----- Vulkan GLSL's SPIR-V (glsl_vk) on lavapipe --------------------------------------------------
# naga reads SPIR-V but not combined image samplers, which Vulkan GLSL uses by default. SPIRV-Tools'
# `--split-combined-image-sampler --resolve-binding-conflicts` (the passes Dawn runs for the same
# reason) turn each sampler2D at binding b into a texture2D and a sampler; the renumbering gives
# the k-th texture binding FIRST + 2k and its sampler the next, the separate-sampler layout of
# backends/glsl.py, so the reflection's uniform blocks keep their bindings.

def split_combined_samplers(spirv: bytes, filename: str) -> bytes:
    """The same module with separate images and samplers, for naga (refusing what naga misreads)."""
    from .common import spirv_tool

    refuse_depth_levels(spirv, filename)
    return spirv_tool("spirv-opt", spirv, ["--split-combined-image-sampler", "--resolve-binding-conflicts",
                                           "-o", "opt.spv"], filename).stdout


def refuse_depth_levels(spirv: bytes, filename: str) -> None:
    """naga's SPIR-V reader turns every depth comparison into WGSL's, which compares at the
    implicit level or level 0: one with a bias, an explicit level or gradients would run as
    something else, so it cannot run here (DriverUnavailable, not a mismatch)."""
    from .common import spirv_tool

    text = spirv_tool("spirv-dis", spirv, ["--raw-id"], filename).stdout.decode()
    for line in text.splitlines():
        words = line.split()
        if any(w.startswith("OpImageSampleDref") for w in words) and any(
                w.startswith(("Bias", "Lod", "Grad")) for w in words):
            raise DriverUnavailable(f"{filename}: a depth comparison with a bias, a level or gradients: naga "
                                    f"(wgpu) compares at level 0 only, so this driver cannot run it")


def vulkan_resources(bindings: Sequence[Mapping], inputs: Mapping[str, object], mipmapped: set[str]) -> Resources:
    """Set 0 of emitted Vulkan GLSL stages (backends/glsl.py's reflection) after the split: each
    stage's std140 block at its binding, textures in declaration order from the first texture
    binding, two bindings each."""
    resources = Resources()
    textures: dict[str, tuple[int, int, TextureData]] = {}
    for b in bindings:
        for buffer in b.get("uniform_buffers", []):
            members = [(block_layout(u), u["offset"], inputs[u["name"]]) for u in b["uniforms"]]
            resources.uniforms.append((buffer["binding"], uniform_block_bytes(members)))
        for t in b["textures"]:
            data = inputs[t["name"]]
            data = texture_for(t, data, t["name"] in mipmapped)
            textures.setdefault(t["name"], (t["binding"], t.get("sampler_binding", t["binding"]), data))
    first = min((binding for binding, _, _ in textures.values()), default=0)
    for k, (binding, sampler_binding, data) in enumerate(sorted(textures.values(), key=lambda e: e[0])):
        if sampler_binding == binding:  # combined: where the split put it
            binding, sampler_binding = first + 2 * k, first + 2 * k + 1
        resources.textures.append((binding, sampler_binding, data))
    return resources


def sampling_bindings(spirv: bytes, filename: str) -> set[int]:
    """The bindings of the samplers the module samples with. A sampler combined with an image only
    for OpImage to take the image back out (a size query or a texel fetch of a sampler2D, after the
    split) samples nothing, and a layout="auto" pipeline leaves it out (never_sampled, for SPIR-V)."""
    from .common import spirv_tool

    text = spirv_tool("spirv-dis", spirv, ["--raw-id"], filename).stdout.decode()
    lines = [line.split() for line in text.splitlines() if line.strip()]
    binding = {w[1]: int(w[3]) for w in lines if len(w) >= 4 and w[0] == "OpDecorate" and w[2] == "Binding"}
    loaded = {w[0]: w[4] for w in lines if len(w) >= 5 and w[1] == "=" and w[2] == "OpLoad"}
    combined = {w[0]: loaded.get(w[5]) for w in lines if len(w) >= 6 and w[1] == "=" and w[2] == "OpSampledImage"}
    sampling = set()
    for w in lines:
        op, operands = (w[2], w[3:]) if len(w) > 2 and w[1] == "=" else (w[0], w[1:])
        if op != "OpImage":
            sampling.update(combined[x] for x in operands if x in combined)
    return {binding[v] for v in sampling if v in binding}


def run_vulkan_fragment(spirv: bytes, bindings: Mapping, inputs: Mapping[str, object], n: int,
                        mipmapped: set[str] = frozenset(), filename: str = "shader.vk.frag", discard: bool = False):
    """A Vulkan GLSL fragment stage's SPIR-V (glslangValidator -V) on n samples through wgpu:
    (n, 4), or with discard (those colours, the (n,) bool mask of the discarded samples)."""
    split = split_combined_samplers(spirv, filename)
    module = load_module(split, filename)
    varyings = [d for d in bindings["inputs"] if d["role"] == "varying"]
    resources = vulkan_resources([bindings], inputs, mipmapped)
    sampling = sampling_bindings(split, filename)
    resources.textures = [(b, s if s in sampling else None, d) for b, s, d in resources.textures]
    return run_fragment(module, "main", varyings, resources, inputs, n, discard=discard)


def render_vulkan(vertex_spirv: bytes, fragment_spirv: bytes, vertex_bindings: Mapping, fragment_bindings: Mapping,
                  attributes: Mapping[str, np.ndarray], triangles: np.ndarray, uniforms: Mapping[str, object],
                  width: int, height: int, mipmapped: set[str] = frozenset()) -> np.ndarray:
    """Both Vulkan GLSL stages' SPIR-V on indexed triangles: (height, width, 4), row 0 at window
    y = 0. wgpu gives SPIR-V WebGPU's clip space (y up), as it does WGSL."""
    dev = device()
    vertex = load_module(split_combined_samplers(vertex_spirv, "shader.vk.vert"), "shader.vk.vert")
    fragment = load_module(split_combined_samplers(fragment_spirv, "shader.vk.frag"), "shader.vk.frag")
    inputs = vertex_bindings["inputs"]
    pipeline = dev.create_render_pipeline(
        layout="auto",
        vertex={"module": vertex, "entry_point": "main",
                "buffers": [_buffer_layout(d["location"], d["type"]) for d in inputs]},
        primitive={"topology": "triangle-list"},
        fragment={"module": fragment, "entry_point": "main", "targets": [{"format": "rgba32float"}]})
    resources = vulkan_resources([vertex_bindings, fragment_bindings], uniforms, mipmapped)
    return _render(dev, pipeline, resources, [attributes[d["name"]] for d in inputs], 0, width, height,
                   index=np.asarray(triangles).reshape(-1))


# ----- timing: a pipeline built once, drawn as one triangle covering the target -----------------------

TIMESTAMP_TIMER = "wgpu timestamp queries (timestamp-query, written at the render pass's beginning and end)"
CPU_TIMER = ("CPU time of the process (CLOCK_PROCESS_CPUTIME_ID: every thread, the rasterizer's among them) "
             "around queue.submit and a 16-byte read-back that waits for the work")
WALL_TIMER = ("wall clock (perf_counter) around queue.submit and a 16-byte read-back, which waits for the "
              "submitted work (wgpu-py's on_submitted_work_done fails on this wgpu-native)")
CONSTANT_WGSL = ("// shadeonce: the timing baseline, a constant colour\n@fragment\n"
                 "fn fs_main() -> @location(0) vec4<f32> {\n    return vec4<f32>(0.25, 0.5, 0.75, 1.0);\n}\n")
FULLSCREEN_TRIANGLE = np.array([[-1.0, -1.0], [3.0, -1.0], [-1.0, 3.0]], dtype=np.float32)
_ADAPTER_KINDS = {"DiscreteGPU": "discrete-gpu", "IntegratedGPU": "integrated-gpu", "VirtualGPU": "virtual-gpu",
                  "CPU": "cpu"}
_TIMING: dict = {}


def adapter_devices(adapters) -> list[dict]:
    """choose_device's view of wgpu adapters: name, kind and API of each."""
    return [{"name": a.info.get("device", "?"), "kind": _ADAPTER_KINDS.get(a.info.get("adapter_type", ""), "unknown"),
             "api": a.info.get("backend_type", "?")} for a in adapters]


def timing_device(override: str | None = None):
    """A device for timing on the adapter common.choose_device prefers (a GPU before lavapipe),
    with timestamp queries when the adapter has them; made once per override."""
    import os

    from .common import DEVICE_ENV, choose_device

    override = override or os.environ.get(DEVICE_ENV) or None
    if override in _TIMING:
        return _TIMING[override]
    device()  # sets XDG_RUNTIME_DIR and fails loudly when wgpu has no adapter at all
    import wgpu

    adapters = wgpu.gpu.enumerate_adapters_sync()
    try:
        chosen = adapters[choose_device(adapter_devices(adapters), override)]
    except ValueError as err:
        raise DriverUnavailable(f"wgpu: {err}") from None
    features = [f for f in ("float32-filterable", "timestamp-query") if f in chosen.features]
    dev = chosen.request_device_sync(required_features=features)
    _TIMING[override] = dev
    return dev


def timing_driver_name(dev) -> str:
    info = dev.adapter.info
    return (f"{info.get('device', 'unknown')}, {info.get('description', '')} "
            f"({info.get('adapter_type', '?')}, {info.get('backend_type', '?')}, wgpu)")


class TimedPass:
    """A fragment entry point ready to draw over a width x height rgba32float target, pipeline,
    bind group and buffers made once. `time(count)`: the driver's nanoseconds for `count` draws
    in one render pass by timestamp queries (None without the feature); `wall(count)`: the same
    by the wall clock around submit and wait; `image()`: one draw read back."""

    def __init__(self, dev, fragment_module, entry_point: str, varyings: Sequence[dict], resources: Resources,
                 inputs: Mapping[str, object], width: int, height: int):
        import wgpu

        self.dev, self.width, self.height = dev, width, height
        vertex_module = dev.create_shader_module(code=passthrough_vertex_wgsl(varyings))
        layouts = [_buffer_layout(0, "vec2")] + [_buffer_layout(i + 1, v["type"]) for i, v in enumerate(varyings)]
        try:
            self.pipeline = dev.create_render_pipeline(
                layout="auto",
                vertex={"module": vertex_module, "entry_point": "vs_main", "buffers": layouts},
                primitive={"topology": "triangle-list"},
                fragment={"module": fragment_module, "entry_point": entry_point,
                          "targets": [{"format": "rgba32float"}]})
        except Exception as err:
            raise ValidationError(f"wgpu render pipeline: {' '.join(str(err).split())}") from None
        entries, self._keep = resources.entries(dev)
        self.bind_group = (dev.create_bind_group(layout=self.pipeline.get_bind_group_layout(0), entries=entries)
                           if entries else None)
        columns = [FULLSCREEN_TRIANGLE] + [
            np.asarray(inputs[v["name"]], dtype=np.float64).reshape(3, component_count(v["type"])) for v in varyings]
        self.vertex_buffers = [dev.create_buffer_with_data(data=np.ascontiguousarray(c, dtype=np.float32).tobytes(),
                                                           usage=wgpu.BufferUsage.VERTEX) for c in columns]
        self.target = dev.create_texture(size=(width, height, 1), format="rgba32float",
                                         usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC)
        self.view = self.target.create_view()
        self.timestamps = "timestamp-query" in dev.features
        self.fence = dev.create_buffer(size=16, usage=wgpu.BufferUsage.COPY_SRC | wgpu.BufferUsage.COPY_DST)
        if self.timestamps:
            self.query_set = dev.create_query_set(type="timestamp", count=2)
            self.resolved = dev.create_buffer(size=16, usage=wgpu.BufferUsage.QUERY_RESOLVE | wgpu.BufferUsage.COPY_SRC)

    def _submit(self, count: int, timed: bool) -> None:
        encoder = self.dev.create_command_encoder()
        extra = {}
        if timed:
            extra["timestamp_writes"] = {"query_set": self.query_set, "beginning_of_pass_write_index": 0,
                                         "end_of_pass_write_index": 1}
        rpass = encoder.begin_render_pass(color_attachments=[{
            "view": self.view, "load_op": "clear", "store_op": "store", "clear_value": (0, 0, 0, 0)}], **extra)
        rpass.set_pipeline(self.pipeline)
        if self.bind_group is not None:
            rpass.set_bind_group(0, self.bind_group)
        for slot, buffer in enumerate(self.vertex_buffers):
            rpass.set_vertex_buffer(slot, buffer)
        for _ in range(count):
            rpass.draw(3)
        rpass.end()
        if timed:
            encoder.resolve_query_set(self.query_set, 0, 2, self.resolved, 0)
        self.dev.queue.submit([encoder.finish()])

    def time(self, count: int) -> int | None:
        if not self.timestamps:
            return None
        self._submit(count, True)
        start, end = np.frombuffer(self.dev.queue.read_buffer(self.resolved), dtype=np.uint64)
        return int(end) - int(start)  # WebGPU's timestamps are nanoseconds

    def wall(self, count: int, clock=None) -> int:
        import time

        clock = clock or time.perf_counter_ns
        self.dev.queue.read_buffer(self.fence)
        start = clock()
        self._submit(count, False)
        self.dev.queue.read_buffer(self.fence)
        return clock() - start

    def cpu(self, count: int) -> int:
        """The process's CPU nanoseconds for `count` draws: what a CPU adapter (lavapipe) spends."""
        import time

        return self.wall(count, time.process_time_ns)

    def image(self) -> np.ndarray:
        self._submit(1, False)
        data = self.dev.queue.read_texture({"texture": self.target, "mip_level": 0, "origin": (0, 0, 0)},
                                           {"offset": 0, "bytes_per_row": self.width * 16, "rows_per_image": self.height},
                                           (self.width, self.height, 1))
        return np.frombuffer(data, dtype=np.float32).reshape(self.height, self.width, 4)[::-1].astype(np.float64)

    def close(self) -> None:
        self.target.destroy()


def timed_wgsl(dev, text: str, bindings: Mapping, inputs: Mapping[str, object], width: int, height: int,
               mipmapped: set[str] = frozenset(), filename: str = "shader.wgsl") -> TimedPass:
    """The emitted WGSL's fs_main over the whole target on `dev`; each varying's (3, k) corner values."""
    try:
        module = dev.create_shader_module(code=text)
    except Exception as err:
        raise DriverUnavailable(f"{filename}: naga (wgpu) rejects it: {' '.join(str(err).split())}") from None
    varyings = [d for d in bindings["inputs"] if d["role"] == "varying"]
    return TimedPass(dev, module, bindings.get("entry_point", "fs_main"), varyings,
                     wgsl_resources([bindings], inputs, mipmapped), inputs, width, height)


def timed_wgsl_constant(dev, width: int, height: int) -> TimedPass:
    return timed_wgsl(dev, CONSTANT_WGSL, {"inputs": [], "uniforms": [], "textures": []}, {}, width, height,
                      filename="constant.wgsl")


# ----- a WGSL vertex stage, called from a compute entry point -------------------------------------
# WebGPU has no transform feedback, and a vertex entry point may not write storage buffers. A
# compute entry point may call any function of the module, so the harness appends one (below the
# emitted text, which is kept as written) that reads each vertex's attributes from a storage
# buffer, calls the emitted vertex function and stores every field of its result. Only the
# `@vertex` attribute is removed: the function becomes an ordinary one, its body the emitted code.
# The WGSL spec (#builtin-attr, #location-attr) allows @builtin and @location on an entry point's
# parameters and result and on members of a structure, so the input and output structs keep theirs
# (they are no compute stage input: the compute entry point takes only its invocation id). On an
# ordinary function's parameter they are a shader-creation error (naga: "Functions that are not
# entry points cannot have `@location` or `@builtin` attributes on their arguments"), so a builtin
# parameter (vertex_index, instance_index; backends/wgsl.py writes none today) loses its attribute
# and the harness passes the value: the vertex's number, instance 0. The harness's buffers are in
# @group(1), which the emitted code never uses (backends/wgsl.py binds everything in group 0).

WGSL_VERTEX_ROUTE = "WGSL vertex function called from a compute entry point"
_VERTEX_SIGNATURE = re.compile(r"@vertex\s+fn\s+(\w+)\s*\(((?:[^()]|\([^()]*\))*)\)\s*->\s*(\w+)")
_BITCAST_FROM_WORD = {"f32": "bitcast<f32>({})", "i32": "bitcast<i32>({})", "u32": "{}"}
_WORD_DTYPES = {"f32": np.float32, "i32": np.int32, "u32": np.uint32}


def _scalar_of(t: str) -> str:
    """A numeric type name's WGSL scalar: f32, i32 or u32."""
    return {"float": "f32", "int": "i32", "uint": "u32"}[component_kind(t)]


def _vertex_function(text: str, entry_point: str) -> tuple[str, list[tuple[str, str, str]], str]:
    """The module with `entry_point` made an ordinary function: (text, its parameters as
    (name, type, builtin or ""), the name of its result struct)."""
    found = next((m for m in _VERTEX_SIGNATURE.finditer(text) if m.group(1) == entry_point), None)
    if found is None:
        raise ValidationError(f"shader.wgsl: no `@vertex fn {entry_point}(...) -> Struct` to call")
    parameters = []
    for part in (p.strip() for p in found.group(2).split(",") if p.strip()):
        builtin = re.match(r"@builtin\((\w+)\)\s*", part)
        if part.startswith("@") and builtin is None:
            raise ValidationError(f"shader.wgsl: {entry_point}'s parameter `{part}`: the harness fills only "
                                  f"the attributes' struct and builtin parameters")
        name, _, type_ = part[builtin.end() if builtin else 0:].partition(":")
        parameters.append((name.strip(), type_.strip(), builtin.group(1) if builtin else ""))
    plain = ", ".join(f"{n}: {t}" for n, t, _ in parameters)
    signature = f"fn {entry_point}({plain}) -> {found.group(3)}"
    return text[:found.start()] + signature + text[found.end():], parameters, found.group(3)


def vertex_compute_wgsl(text: str, bindings: Mapping, n: int) -> str:
    """The emitted module with its vertex entry point called, vertex by vertex, from a compute
    entry point `so_check_vertices`: attributes read from @group(1) @binding(0) (32-bit words, each
    vertex's attributes one after another in the reflection's order), every output written to
    @group(1) @binding(1) in the reflection's order, the clip position first."""
    entry_point = bindings.get("entry_point", "vs_main")
    module, parameters, _ = _vertex_function(text, entry_point)
    attributes = bindings["inputs"]
    stride_in = sum(component_count(a["type"]) for a in attributes)
    stride_out = sum(component_count(o["type"]) for o in bindings["outputs"])
    lines = ["", "// shadeonce check: the vertex function above on each vertex, outputs to a storage buffer"]
    if attributes:
        lines.append("@group(1) @binding(0) var<storage, read> so_check_attributes: array<u32>;")
    lines += ["@group(1) @binding(1) var<storage, read_write> so_check_outputs: array<u32>;",
              "", "@compute @workgroup_size(64)",
              "fn so_check_vertices(@builtin(global_invocation_id) so_check_id: vec3<u32>) {",
              "    let so_check_vertex = so_check_id.x;",
              f"    if (so_check_vertex >= {n}u) {{", "        return;", "    }"]
    arguments = []
    for name, type_, builtin in parameters:
        if builtin == "vertex_index":
            arguments.append("so_check_vertex")
        elif builtin == "instance_index":
            arguments.append("0u")
        elif builtin:
            raise ValidationError(f"shader.wgsl: the vertex function's @builtin({builtin}) parameter has no "
                                  f"value in a compute entry point")
        else:  # the attributes' struct
            lines.append(f"    var so_check_in: {type_};")
            word = 0
            for a in attributes:
                scalar, size = _scalar_of(a["type"]), component_count(a["type"])
                words = [_BITCAST_FROM_WORD[scalar].format(f"so_check_attributes[so_check_vertex * {stride_in}u + "
                                                           f"{word + c}u]") for c in range(size)]
                value = words[0] if size == 1 else f"vec{size}<{scalar}>({', '.join(words)})"
                lines.append(f"    so_check_in.{a['final_name']} = {value};")
                word += size
            arguments.append("so_check_in")
    lines.append(f"    let so_check_out = {entry_point}({', '.join(arguments)});")
    word = 0
    for o in bindings["outputs"]:
        scalar, size = _scalar_of(o["type"]), component_count(o["type"])
        for c in range(size):
            field = f"so_check_out.{o['final_name']}" + (f"[{c}]" if size > 1 else "")
            value = field if scalar == "u32" else f"bitcast<u32>({field})"
            lines.append(f"    so_check_outputs[so_check_vertex * {stride_out}u + {word + c}u] = {value};")
        word += size
    lines += ["}", ""]
    return module + "\n".join(lines)


def run_wgsl_vertex(text: str, bindings: Mapping, inputs: Mapping[str, object], n: int,
                    mipmapped: set[str] = frozenset(), filename: str = "shader.wgsl") -> dict[str, np.ndarray]:
    """The emitted WGSL's vertex function on n vertices, through a compute entry point on lavapipe
    (vertex_compute_wgsl): {output name: (n, size) float64}, the clip position under "position";
    int outputs as their integer values. Uniforms and textures bind as the fragment harness binds them."""
    import wgpu

    dev = device()
    module = load_module(vertex_compute_wgsl(text, bindings, n), filename + " (vertex function, compute)")
    try:
        pipeline = dev.create_compute_pipeline(layout="auto",
                                               compute={"module": module, "entry_point": "so_check_vertices"})
    except Exception as err:
        raise ValidationError(f"wgpu compute pipeline: {' '.join(str(err).split())}") from None
    columns = []
    for a in bindings["inputs"]:
        dtype = _WORD_DTYPES[_scalar_of(a["type"])]
        raw = np.asarray(inputs[a["name"]]).reshape(n, component_count(a["type"]))
        columns.append((raw.astype(np.int64) if dtype != np.float32 else raw.astype(np.float64)).astype(dtype)
                       .view(np.uint32))
    stride_out = sum(component_count(o["type"]) for o in bindings["outputs"])
    outputs = dev.create_buffer(size=4 * n * stride_out, usage=wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC)
    harness = [{"binding": 1, "resource": {"buffer": outputs, "offset": 0, "size": 4 * n * stride_out}}]
    if columns:
        words = np.ascontiguousarray(np.concatenate(columns, axis=1), dtype=np.uint32)
        attributes = dev.create_buffer_with_data(data=words.tobytes(), usage=wgpu.BufferUsage.STORAGE)
        harness.append({"binding": 0, "resource": {"buffer": attributes, "offset": 0, "size": words.nbytes}})
    entries, _keep = wgsl_resources([bindings], inputs, mipmapped).entries(dev)
    encoder = dev.create_command_encoder()
    cpass = encoder.begin_compute_pass()
    cpass.set_pipeline(pipeline)
    cpass.set_bind_group(0, dev.create_bind_group(layout=pipeline.get_bind_group_layout(0), entries=entries))
    cpass.set_bind_group(1, dev.create_bind_group(layout=pipeline.get_bind_group_layout(1),
                                                  entries=sorted(harness, key=lambda e: e["binding"])))
    cpass.dispatch_workgroups(-(-n // 64))
    cpass.end()
    dev.queue.submit([encoder.finish()])
    words = np.frombuffer(dev.queue.read_buffer(outputs), dtype=np.uint32).reshape(n, stride_out)
    return words_by_output(words, bindings["outputs"])


def wgsl_vertex_driver_name() -> str:
    return f"{WGSL_VERTEX_ROUTE}, {driver_name()}"
