"""The WGSL backend: one file with entry points vs_main and fs_main, checked by naga through wgpu.

Everything binds explicitly in group 0: binding 0 is the vertex stage's uniform struct, binding 1
the fragment stage's, and texture k (in declaration order, vertex stage first) is binding 2 + 2k
with its sampler at 3 + 2k. Attributes and varyings take @location(i) in declaration order.
Validation runs naga's validator (`device.create_shader_module` on lavapipe) and then builds a
render pipeline, so that entry points, vertex buffers and the stage interface are checked too.
"""
from __future__ import annotations

import re

from dsl.passes.expand import expand_for
from dsl.trace import names_of_program
from dsl.ir import Program

from . import clike
from .common import (NAGA_BASIS, Emitted, StageCode, ValidationError, emulate_border, optimized_spirv_counts,
                     program_mipmapped, sampler_state, wgpu_device)
from .naga_spirv import naga_spirv

KEYWORDS = """
alias break case const const_assert continue continuing default diagnostic discard else enable false fn for
if let loop override requires return struct switch true var while
NULL Self abstract active alignas alignof as asm asm_fragment async attribute auto await become binding_array
cast catch class co_await co_return co_yield coherent column_major common compile compile_fragment concept
const_cast consteval constexpr constinit crate debugger decltype delete demote demote_to_helper do dynamic_cast
enum explicit export extends extern external fallthrough filter final finally friend from fxgroup get goto
groupshared highp impl implements import inline instanceof interface layout lowp macro macro_rules match
mediump meta mod module move mut mutable namespace new nil noexcept noinline nointerpolation noperspective null
nullptr of operator package packoffset partition pass patch pixelfragment precise precision premerge priv
protected pub public readonly ref regardless register reinterpret_cast require resource restrict self set
shared sizeof smooth snorm static static_assert static_cast std subroutine super target template this
thread_local throw trait try type typedef typeid typename typeof union unless unorm unsafe unsized use using
varying virtual volatile wgsl where with writeonly yield
"""
PREDECLARED = """
bool f16 f32 i32 u32 vec2 vec3 vec4 mat2x2 mat2x3 mat2x4 mat3x2 mat3x3 mat3x4 mat4x2 mat4x3 mat4x4 array atomic
ptr sampler sampler_comparison texture_1d texture_2d texture_2d_array texture_3d texture_cube
texture_cube_array texture_multisampled_2d texture_storage_1d texture_storage_2d texture_storage_2d_array
texture_storage_3d texture_depth_2d texture_depth_2d_array texture_depth_cube texture_depth_cube_array
texture_depth_multisampled_2d texture_external vec2f vec3f vec4f vec2i vec3i vec4i vec2u vec3u vec4u vec2h
vec3h vec4h mat2x2f mat3x3f mat4x4f
abs acos acosh all any arrayLength asin asinh atan atan2 atanh ceil clamp cos cosh countLeadingZeros
countOneBits countTrailingZeros cross degrees determinant distance dot dpdx dpdxCoarse dpdxFine dpdy
dpdyCoarse dpdyFine exp exp2 extractBits faceForward firstLeadingBit firstTrailingBit floor fma fract frexp
fwidth insertBits inverseSqrt ldexp length log log2 max min mix modf normalize pow quantizeToF16 radians
reflect refract reverseBits round saturate select sign sin sinh smoothstep sqrt step tan tanh transpose trunc
textureDimensions textureGather textureGatherCompare textureLoad textureNumLayers textureNumLevels
textureNumSamples textureSample textureSampleBias textureSampleCompare textureSampleCompareLevel
textureSampleGrad textureSampleLevel textureSampleBaseClampToEdge textureStore bitcast pack4x8snorm
pack4x8unorm pack2x16snorm pack2x16unorm pack2x16float unpack4x8snorm unpack4x8unorm unpack2x16snorm
unpack2x16unorm unpack2x16float storageBarrier workgroupBarrier
main vs_main fs_main
"""

DIALECT = clike.Dialect(
    name="wgsl",
    types={"float": "f32", "vec2": "vec2<f32>", "vec3": "vec3<f32>", "vec4": "vec4<f32>", "bool": "bool",
           "bvec2": "vec2<bool>", "bvec3": "vec3<bool>", "bvec4": "vec4<bool>", "mat3": "mat3x3<f32>",
           "mat4": "mat4x4<f32>", "texture2d": "texture_2d<f32>", "texturecube": "texture_cube<f32>",
           "texture3d": "texture_3d<f32>", "texture2darray": "texture_2d_array<f32>",
           "texture2dshadow": "texture_depth_2d"},
    reserved=frozenset((KEYWORDS + PREDECLARED).split()),
    declare="let {name} = {value};",
    splat="{type}({0})",
    # arithmetic mixes a scalar with a vector (WGSL's vector-scalar forms); comparisons do not
    splat_infix=frozenset({"<", "<=", ">", ">=", "==", "!="}),
    reserved_prefixes=("__",),
    texture_call=lambda call: texture_call(call),
)


def texture_call(call) -> str:
    """WGSL's texture builtins: a 2D array's layer is an i32 argument of its own (rounded as GL
    rounds it; WGSL clamps it to the layers), a depth comparison is textureSampleCompare
    (textureSampleCompareLevel, level 0, in a vertex stage) and has no other form."""
    op = call.node.op
    if op == "texture_size":  # textureDimensions is unsigned, and an array's layers are asked apart
        size = f"vec{3 if call.kind == '3d' else 2}<i32>(textureDimensions({call.tex}, {call.args[0]}))"
        return f"vec3<i32>({size}, i32(textureNumLayers({call.tex})))" if call.kind == "2d_array" else size
    if op == "texel_fetch":
        coord, level = call.args
        if call.kind == "2d_array":
            return f"textureLoad({call.tex}, {call.coord_part('xy')}, {call.coord_part('z')}, {level})"
        return f"textureLoad({call.tex}, {coord}, {level})"
    offset = call.offset_args("vec{n}<i32>")
    call.refuse_what_no_target_writes("WGSL", compare_levels=False)
    if call.kind == "2d_shadow":
        name = "textureSampleCompareLevel" if call.stage == "vertex" else "textureSampleCompare"
        return f"{name}({', '.join([call.tex, call.sampler, call.coord_part('xy'), call.coord_part('z')] + offset)})"
    name, extra = {"sample": ("textureSample", []), "sample_bias": ("textureSampleBias", call.args[1:]),
                   "sample_lod": ("textureSampleLevel", call.args[1:]),
                   "sample_grad": ("textureSampleGrad", call.args[1:])}[op]
    if op == "sample" and call.stage == "vertex":  # textureSample needs derivatives, which only fragments have
        name, extra = "textureSampleLevel", ["0.0"]
    coord = [call.args[0]]
    if call.kind == "2d_array":
        coord = [call.coord_part("xy"), f"i32(floor({call.coord_part('z')} + 0.5))"]
    return f"{name}({', '.join([call.tex, call.sampler] + coord + extra + offset)})"

SUFFIX = ".wgsl"
ENTRY = {"vertex": "vs_main", "fragment": "fs_main"}
# a fragment stage's builtin inputs: (expression, attribute)
BUILTIN_INPUTS = {"frag_coord": ("so_in.so_position", "@builtin(position)"),
                  "front_facing": ("so_front_facing", "@builtin(front_facing)")}
UNIFORMS = {"vertex": ("so_VertexUniforms", "so_vertex_uniforms", 0),
            "fragment": ("so_FragmentUniforms", "so_fragment_uniforms", 1)}
FIRST_TEXTURE_BINDING = 2
_ALIGN_SIZE = {"float": (4, 4), "vec2": (8, 8), "vec3": (16, 12), "vec4": (16, 16), "mat3": (16, 48),
               "mat4": (16, 64)}


def uniform_layout(types) -> list[int]:
    """Byte offsets of a uniform struct's members under WGSL's alignment rules."""
    offsets, cursor = [], 0
    for t in types:
        align, size = _ALIGN_SIZE[t.name]
        offset = -(-cursor // align) * align
        offsets.append(offset)
        cursor = offset + size
    return offsets


def _layout(program: Program) -> dict:
    globals_ = clike.Names(DIALECT, {"so_VertexInput", "so_Varyings", "so_FragmentOutput", "so_in", "so_out",
                                     *(n for u in UNIFORMS.values() for n in u[:2])})
    textures: dict[str, dict] = {}
    mipmapped = program_mipmapped(program)
    for stage in program.stages:
        for node in stage.inputs_of("texture"):
            name = node.attr[1]
            if name not in textures:
                final = globals_.user(name, "texture")
                binding = FIRST_TEXTURE_BINDING + 2 * len(textures)
                textures[name] = {"final": final, "sampler": globals_.fresh(f"so_sampler_{final}"),
                                  "binding": binding, "sampler_binding": binding + 1,
                                  "type": DIALECT.type_name(node.type),
                                  "sampler_type": "sampler_comparison" if node.type.name == "texture2dshadow"
                                  else "sampler",
                                  "state": sampler_state(node.type, name in mipmapped, border_in_shader=True)}
    varyings = [clike.Declaration("varying", out.name, DIALECT.mangle(out.name), DIALECT.type_name(out.node.type),
                                  out.node.type.name, f"@location({i})", {"location": i})
                for i, out in enumerate(clike.outputs_of(program.vertex, "varying"))]
    stages = {}
    for stage in program.stages:
        struct, variable, binding = UNIFORMS[stage.kind]
        refs, texture_refs, lvalues = {}, {}, {}
        inputs, uniforms, texture_decls, outputs, builtins = [], [], [], [], []
        uniform_nodes = stage.inputs_of("uniform")
        for node, offset in zip(uniform_nodes, uniform_layout([n.type for n in uniform_nodes])):
            name = node.attr[1]
            final = DIALECT.mangle(name)
            uniforms.append(clike.Declaration("uniform", name, final, DIALECT.type_name(node.type), node.type.name,
                                              f"@group(0) @binding({binding}) offset {offset}",
                                              {"group": 0, "binding": binding, "struct": struct, "offset": offset}))
            refs[name] = f"{variable}.{final}"
        for node in stage.inputs:
            role, name = node.attr
            if role == "texture":
                tex = textures[name]
                texture_decls.append(clike.Declaration(
                    role, name, tex["final"], tex["type"], node.type.name,
                    f"@group(0) @binding({tex['binding']}), sampler {tex['sampler']} "
                    f"@group(0) @binding({tex['sampler_binding']})",
                    {"group": 0, "binding": tex["binding"], "sampler": tex["sampler"],
                     "sampler_binding": tex["sampler_binding"], "sampler_state": tex["state"]}))
                texture_refs[name] = (tex["final"], tex["sampler"])
            elif role == "attribute":
                location = len(inputs)
                final = DIALECT.mangle(name)
                inputs.append(clike.Declaration(role, name, final, DIALECT.type_name(node.type), node.type.name,
                                                f"@location({location})", {"location": location}))
                refs[name] = f"so_in.{final}"
            elif role == "varying":
                decl = next(v for v in varyings if v.name == name)
                inputs.append(decl)
                refs[name] = f"so_in.{decl.final}"
            elif role == "builtin":  # f.frag_coord: the varyings' @builtin(position); f.front_facing: a parameter
                final, attribute = BUILTIN_INPUTS[name]
                builtins.append(clike.Declaration(role, name, final, DIALECT.type_name(node.type), node.type.name,
                                                  attribute))
                refs[name] = final
        if stage.kind == "vertex":
            outputs = [clike.Declaration("position", "position", "so_position", "vec4<f32>", "vec4",
                                         "@builtin(position)")] + varyings
        else:
            outputs = [clike.Declaration("color", out.name, DIALECT.mangle(out.name),
                                         DIALECT.type_name(out.node.type), out.node.type.name, f"@location({i})",
                                         {"location": i})
                       for i, out in enumerate(o for o in stage.outputs if o.role == "color")]
        for out in stage.outputs:
            decl = next(d for d in outputs if d.name == out.name and d.role == out.role)
            lvalues[out.name] = f"so_out.{decl.final}"
        parameters = "".join(f", {d.binding} {d.final}: {d.type}" for d in builtins if not d.final.startswith("so_in."))
        stages[stage.kind] = {"interface": clike.StageInterface(refs, texture_refs, lvalues), "inputs": inputs,
                              "builtins": builtins, "parameters": parameters,
                              "uniforms": uniforms, "textures": texture_decls, "outputs": outputs,
                              "struct": struct, "variable": variable, "binding": binding}
    return {"names": globals_, "textures": list(textures.values()), "varyings": varyings, "stages": stages}


class WGSLBackend:
    """WGSL; emit(program) writes NAME.wgsl with vs_main and fs_main."""

    name = "wgsl"
    dialect = DIALECT

    @names_of_program
    def emit(self, program: Program, spirv_counts: bool = True) -> Emitted:
        """Both stages in one file; with spirv_counts (the default) the counts include the SPIR-V
        that naga makes of it for Vulkan, after spirv-opt -O (backends/naga_spirv.py)."""
        program = expand_for(program, DIALECT.name)  # builtins HLSL/WGSL lack (inverse, mod, ...)
        program = emulate_border(program, self.name)  # WebGPU has no border colour
        layout = _layout(program)
        bodies = {s.kind: clike.write_body(DIALECT, s, layout["stages"][s.kind]["interface"],
                                           layout["names"].child(), self.name)
                  for s in program.stages}
        footer = "\n".join(clike.counts_comment(DIALECT, ENTRY[k], b.counts) for k, b in bodies.items())
        text = clike.template("wgsl.j2").render(
            header=clike.header_comment(DIALECT, program.name, program.scene, "WGSL"),
            vertex=layout["stages"]["vertex"], fragment=layout["stages"]["fragment"], textures=layout["textures"],
            varyings=layout["varyings"], vertex_body=bodies["vertex"].statements,
            fragment_body=bodies["fragment"].statements, footer=footer,
        )
        stages = {}
        for kind, body in bodies.items():
            info = layout["stages"][kind]
            bindings = clike.reflection(info["inputs"], info["uniforms"], info["textures"], info["outputs"],
                                        body.temporaries)
            bindings["entry_point"] = ENTRY[kind]
            if info["builtins"]:
                bindings["builtins"] = [d.reflection() for d in info["builtins"]]
            stages[kind] = StageCode(SUFFIX, text, body.counts, bindings)
        if spirv_counts:
            spirv = naga_spirv(text, dict(ENTRY), [(a["location"], _FORMAT[a["type"]], 4 * _SIZE[a["type"]])
                                                  for a in stages["vertex"].bindings["inputs"]],
                               len(stages["fragment"].bindings["outputs"]), "shader" + SUFFIX)
            for kind, code in stages.items():
                code.counts = code.counts.with_extra(
                    optimized_spirv_counts(spirv[kind], f"shader{SUFFIX} ({ENTRY[kind]})", NAGA_BASIS))
        return Emitted(self.name, stages, {SUFFIX: text})

    def validate(self, emitted: Emitted, basename: str = "shader") -> None:
        """naga's validator, then a render pipeline built from both entry points."""
        filename = basename + SUFFIX
        text = emitted.files[SUFFIX]
        device = _device()
        try:
            module = device.create_shader_module(code=text)
        except Exception as err:  # wgpu raises GPUValidationError with naga's report
            raise ValidationError(_naga_message(str(err), filename, "naga")) from None
        attributes = emitted.stages["vertex"].bindings["inputs"]
        colors = emitted.stages["fragment"].bindings["outputs"]
        buffers = [{"array_stride": 4 * _SIZE[a["type"]], "step_mode": "vertex",
                    "attributes": [{"format": _FORMAT[a["type"]], "offset": 0, "shader_location": a["location"]}]}
                   for a in attributes]
        try:
            device.create_render_pipeline(
                layout="auto",
                vertex={"module": module, "entry_point": ENTRY["vertex"], "buffers": buffers},
                primitive={"topology": "triangle-list"},
                fragment={"module": module, "entry_point": ENTRY["fragment"],
                          "targets": [{"format": "rgba32float"} for _ in colors]},
            )
        except Exception as err:
            raise ValidationError(_naga_message(str(err), filename, "wgpu render pipeline")) from None


_SIZE = {"float": 1, "vec2": 2, "vec3": 3, "vec4": 4}
_FORMAT = {"float": "float32", "vec2": "float32x2", "vec3": "float32x3", "vec4": "float32x4"}
_LINE = re.compile(r"wgsl:(\d+):(\d+)")


def _device():
    """The validator's device: no optional features, so code that needs one is refused."""
    return wgpu_device()


def _naga_message(report: str, filename: str, who: str) -> str:
    """naga's report on one line: FILE:LINE:COLUMN: who: its words."""
    lines = [line.strip() for line in report.splitlines() if line.strip()]
    words = [line for line in lines if line not in ("Validation Error", "Caused by:")
             and not line.startswith(("In wgpu", "┌─", "│", "="))
             and not re.match(r"^\d+ │", line)]
    match = _LINE.search(report)
    where = f"{filename}:{match.group(1)}:{match.group(2)}" if match else filename
    return f"{where}: {who}: {' '.join(words) or 'rejected without a message'}"


BACKEND = WGSLBackend()
