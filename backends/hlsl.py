"""The HLSL backend: one Shader Model 5 style file with entry points vs_main and ps_main.

Each stage's uniforms live in its own cbuffer (vertex register(b0), fragment register(b1)) with
explicit packoffsets, so the reflection's offsets are the code's own. The packing is std140's by
default: every member sits where a GLSL std140 block (and WGSL, and the glsl_vk target) puts it,
a float3 on a 16-byte boundary, which D3D accepts too (no member straddles a register) and which
the strict readers of the HLSL's SPIR-V require (naga, spirv-val for Vulkan, SPIRV-Cross);
`HLSLBackend(packing="d3d")` packs as tightly as D3D allows (a float3 right after a float, at
c0.y), which D3D and Metal accept and those readers refuse. Each texture is a
Texture2D with its SamplerState, registers t0.. and s0.. in declaration order (vertex stage
first). Matrices are declared `column_major`: a matrix uploaded column by column, as the DSL
stores it and as OpenGL takes it, is the M of `mul(M, v)`, so `mul(M, v)` computes the DSL's M * v.

HLSL asks a texture's size with GetDimensions, a method whose results are out-parameters, so a
statement; texture_size becomes a call of a small function written once per texture kind the
program asks (so_texture_size_2d, _2d_shadow, _cube, _3d, _2d_array: TEXTURE_SIZE_HELPERS), which
returns what the IR's texture_size gives: a level's width and height as int2, with the depth or
the array's layers as int3. The names are reserved, so no user's or writer's name takes them.

Validation is glslangValidator's HLSL front end to SPIR-V (with textures, samplers and buffers
shifted to distinct bindings), then spirv-val; the SPIR-V after `spirv-opt -O` gives the counts'
SPIR-V column.
"""
from __future__ import annotations

from dsl.passes.expand import expand_for
from dsl.trace import names_of_program
from dsl.ir import Program
from dsl.types import texture_kind

from . import clike
from .common import (Emitted, StageCode, compile_spirv, optimized_spirv_counts, program_mipmapped, sampler_state,
                     spirv_tool, std140_layout, std140_member)

KEYWORDS = """
AppendStructuredBuffer asm asm_fragment BlendState bool break Buffer ByteAddressBuffer case cbuffer centroid
class column_major compile compile_fragment CompileShader const continue ComputeShader ConsumeStructuredBuffer
default DepthStencilState DepthStencilView discard do double DomainShader dword else export extern false
float for fxgroup GeometryShader groupshared half Hullshader HullShader if in inline inout InputPatch int
interface line lineadj linear LineStream matrix min16float min10float min16int min12int min16uint namespace
nointerpolation noperspective NULL out OutputPatch packoffset pass pixelfragment PixelShader point PointStream
precise RasterizerState RenderTargetView return register row_major RWBuffer RWByteAddressBuffer
RWStructuredBuffer RWTexture1D RWTexture1DArray RWTexture2D RWTexture2DArray RWTexture3D sample sampler
SamplerState SamplerComparisonState shared snorm stateblock stateblock_state static string struct switch
StructuredBuffer tbuffer technique technique10 technique11 texture Texture1D Texture1DArray Texture2D
Texture2DArray Texture2DMS Texture2DMSArray Texture3D TextureCube TextureCubeArray true typedef triangle
triangleadj TriangleStream uint uniform unorm unsigned vector vertexfragment VertexShader void volatile while
auto case catch char const_cast delete dynamic_cast enum explicit friend goto long mutable new operator private
protected public reinterpret_cast short signed sizeof static_cast template this throw try typename union using
virtual sampler1D sampler2D sampler3D samplerCUBE texture1D texture2D texture3D textureCUBE
float1 float2 float3 float4 float1x1 float2x2 float3x3 float4x4 float2x3 float2x4 float3x2 float3x4 float4x2
float4x3 bool1 bool2 bool3 bool4 int1 int2 int3 int4 uint1 uint2 uint3 uint4 half1 half2 half3 half4
double1 double2 double3 double4
"""
INTRINSICS = """
abort abs acos all AllMemoryBarrier any asdouble asfloat asin asint asuint atan atan2 ceil clamp clip cos cosh
countbits cross D3DCOLORtoUBYTE4 ddx ddx_coarse ddx_fine ddy ddy_coarse ddy_fine degrees determinant distance
dot dst errorf EvaluateAttributeAtCentroid EvaluateAttributeAtSample EvaluateAttributeSnapped exp exp2
f16tof32 f32tof16 faceforward firstbithigh firstbitlow floor fma fmod frac frexp fwidth isfinite isinf isnan
ldexp length lerp lit log log10 log2 mad max min modf msad4 mul noise normalize pow printf radians rcp reflect
refract reversebits round rsqrt saturate sign sin sincos sinh smoothstep sqrt step tan tanh tex1D tex2D tex3D
texCUBE transpose trunc main vs_main ps_main
"""
# texture_size of each texture kind: (the helper's name, HLSL's texture type, GetDimensions'
# out-parameters after the level, before NumberOfLevels, which texture_size does not give)
TEXTURE_SIZE_HELPERS = {
    "2d": ("so_texture_size_2d", "Texture2D", ("width", "height")),
    "2d_shadow": ("so_texture_size_2d_shadow", "Texture2D<float>", ("width", "height")),
    "cube": ("so_texture_size_cube", "TextureCube", ("width", "height")),
    "3d": ("so_texture_size_3d", "Texture3D", ("width", "height", "depth")),
    "2d_array": ("so_texture_size_2d_array", "Texture2DArray", ("width", "height", "layers")),
}

DIALECT = clike.Dialect(
    name="hlsl",
    types={"float": "float", "vec2": "float2", "vec3": "float3", "vec4": "float4", "bool": "bool", "bvec2": "bool2",
           "bvec3": "bool3", "bvec4": "bool4", "mat3": "float3x3", "mat4": "float4x4", "texture2d": "Texture2D",
           "int": "int", "ivec2": "int2", "ivec3": "int3", "ivec4": "int4", "uint": "uint", "uvec2": "uint2",
           "uvec3": "uint3", "uvec4": "uint4",
           "texturecube": "TextureCube", "texture3d": "Texture3D", "texture2darray": "Texture2DArray",
           "texture2dshadow": "Texture2D<float>"},
    reserved=frozenset((KEYWORDS + INTRINSICS).split()) | {h[0] for h in TEXTURE_SIZE_HELPERS.values()},
    declare="{type} {name} = {value};",
    splat="(({type}){0})",  # HLSL constructors take every component; a cast widens a scalar
    matrix_constructor_by_rows=True,
    array_type=None,  # an array is a declarator, `float w[4]`, and is built by an initializer list
    reserved_prefixes=("SV_",),
    reserved_infixes=("__",),
    texture_call=lambda call: texture_call(call),
)


def texture_call(call) -> str:
    """HLSL's texture methods; a depth comparison is SampleCmp (SampleCmpLevelZero in a vertex
    shader) with the reference apart from the coordinate, and has no other form."""
    op = call.node.op
    if op == "texture_size":  # GetDimensions writes out-parameters: a statement, so a helper returns them
        return f"{TEXTURE_SIZE_HELPERS[call.kind][0]}({call.tex}, {call.args[0]})"
    if op == "texel_fetch":  # Load takes the level as the coordinate's last component
        coord, level = call.args
        return f"{call.tex}.Load(int{3 if call.kind == '2d' else 4}({coord}, {level}))"
    offset = call.offset_args("int{n}")
    call.refuse_what_no_target_writes("HLSL", compare_levels=False)
    if call.kind == "2d_shadow":
        method = "SampleCmpLevelZero" if call.stage == "vertex" else "SampleCmp"
        args = [call.sampler, call.coord_part("xy"), call.coord_part("z")] + offset
        return f"{call.tex}.{method}({', '.join(args)})"
    method, extra = {"sample": ("Sample", []), "sample_bias": ("SampleBias", call.args[1:]),
                     "sample_lod": ("SampleLevel", call.args[1:]), "sample_grad": ("SampleGrad", call.args[1:])}[op]
    if op == "sample" and call.stage == "vertex":  # no derivatives, so no implicit level: read level 0
        method, extra = "SampleLevel", ["0.0"]
    return f"{call.tex}.{method}({', '.join([call.sampler, clike.array_layer_rounded(call, 'float3')] + extra + offset)})"


def texture_size_helpers(program: Program) -> list[str]:
    """The functions texture_size calls, one per texture kind either stage asks the size of, in
    TEXTURE_SIZE_HELPERS' order (the same program, the same text)."""
    asked = {texture_kind(n.args[0].type) for stage in program.stages for n in stage.nodes() if n.op == "texture_size"}
    lines = []
    for kind, (name, texture_type, sizes) in TEXTURE_SIZE_HELPERS.items():
        if kind not in asked:
            continue
        outs = [f"so_{size}" for size in sizes]
        result = f"int{len(outs)}"
        lines += [f"{result} {name}({texture_type} so_texture, int so_level)", "{",
                  *(f"    uint {out};" for out in [*outs, "so_levels"]),
                  f"    so_texture.GetDimensions((uint)so_level, {', '.join(outs)}, so_levels);",
                  f"    return {result}(u{result}({', '.join(outs)}));", "}", ""]
    return lines


SUFFIX = ".hlsl"
ENTRY = {"vertex": ("vs_main", "vert"), "fragment": ("ps_main", "frag")}
# a fragment stage's builtin inputs: (expression, semantic)
BUILTIN_INPUTS = {"frag_coord": ("so_in.so_position", "SV_Position"),
                  "front_facing": ("so_front_facing", "SV_IsFrontFace")}
CBUFFER = {"vertex": ("so_VertexUniforms", 0), "fragment": ("so_FragmentUniforms", 1)}
ATTRIBUTE_SEMANTICS = {"position": "POSITION", "normal": "NORMAL", "tangent": "TANGENT", "color": "COLOR"}
# glslang puts t, s and b registers into one binding space; shift them apart
BINDING_ARGS = ["--shift-texture-binding", "0", "--shift-sampler-binding", "16", "--shift-cbuffer-binding", "32"]


PACKINGS = ("std140", "d3d")


def cbuffer_layout(types, packing: str = "std140") -> list[tuple[int, int]]:
    """(offset in bytes, size) of each member. "std140": std140's offsets, which also keep D3D's
    rule. "d3d": HLSL's tightest packing: a member never straddles a 16-byte register; a matrix
    starts a new register and fills whole registers, one per column."""
    if packing == "std140":
        return [(m["offset"], m["size"] if not t.is_matrix else t.shape[1] * 16)
                for t, m in zip(types, std140_layout(types).members)]
    if packing != "d3d":
        raise ValueError(f"packing {packing!r}: accepted: {', '.join(PACKINGS)}")
    layout, cursor = [], 0
    for t in types:
        if t.is_aggregate:
            raise ValueError(f"packing d3d lays out numbers, vectors and matrices; {t.name} is packed std140")
        if t.is_matrix:
            offset = -(-cursor // 16) * 16
            size = t.shape[1] * 16
        else:
            size = 4 * t.size
            offset = cursor if cursor % 16 + size <= 16 else -(-cursor // 16) * 16
        layout.append((offset, size))
        cursor = offset + size
    return layout


def packoffset(offset: int, t) -> str:
    register, component = divmod(offset, 16)
    return f"c{register}" if t.is_matrix or t.is_aggregate else f"c{register}.{'xyzw'[component // 4]}"


def _type_text(t) -> str:
    """The type as the reflection shows it: an array as `element[length]`."""
    return f"{DIALECT.type_name(t.element)}[{t.length}]" if t.is_array else DIALECT.type_name(t)


def _layout(program: Program, packing: str) -> dict:
    globals_ = clike.Names(DIALECT, {"so_VertexInput", "so_Varyings", "so_FragmentOutput", "so_in", "so_out",
                                     *(c for c, _ in CBUFFER.values())})
    textures: dict[str, dict] = {}  # by user name: one Texture2D and SamplerState for both stages
    mipmapped = program_mipmapped(program)
    for stage in program.stages:
        for node in stage.inputs_of("texture"):
            name = node.attr[1]
            if name not in textures:
                final = globals_.user(name, "texture")
                index = len(textures)
                textures[name] = {"final": final, "sampler": globals_.fresh(f"so_sampler_{final}"),
                                  "t": f"t{index}", "s": f"s{index}", "type": DIALECT.type_name(node.type),
                                  "sampler_type": "SamplerComparisonState" if node.type.name == "texture2dshadow"
                                  else "SamplerState", "state": sampler_state(node.type, name in mipmapped)}
    varyings = []
    for i, out in enumerate(clike.outputs_of(program.vertex, "varying")):
        varyings.append(clike.Declaration("varying", out.name, DIALECT.mangle(out.name),
                                          DIALECT.type_name(out.node.type), out.node.type.name,
                                          f"TEXCOORD{i}", {"semantic": f"TEXCOORD{i}"}, out.node.type))
    stages = {}
    for stage in program.stages:
        cbuffer, register = CBUFFER[stage.kind]
        refs, texture_refs, lvalues = {}, {}, {}
        inputs, uniforms, texture_decls, outputs, builtins = [], [], [], [], []
        uniform_nodes = stage.inputs_of("uniform")
        for node, (offset, size) in zip(uniform_nodes, cbuffer_layout([n.type for n in uniform_nodes], packing)):
            name = node.attr[1]
            final = globals_.user(name, "uniform")
            where = packoffset(offset, node.type)
            member = std140_member(node.type, offset)
            del member["type"]
            uniforms.append(clike.Declaration("uniform", name, final, _type_text(node.type), node.type.name,
                                              f"register(b{register}) packoffset({where})",
                                              {"cbuffer": cbuffer, "register": f"b{register}", **member,
                                               "packoffset": where, "size": size}, node.type))
            refs[name] = final
        texcoord = 0
        for node in stage.inputs:
            role, name = node.attr
            if role == "texture":
                tex = textures[name]
                texture_decls.append(clike.Declaration(
                    role, name, tex["final"], tex["type"], node.type.name,
                    f"register({tex['t']}), sampler {tex['sampler']} register({tex['s']})",
                    {"register": tex["t"], "sampler": tex["sampler"], "sampler_register": tex["s"],
                     "sampler_state": tex["state"]}))
                texture_refs[name] = (tex["final"], tex["sampler"])
            elif role == "attribute":
                semantic = ATTRIBUTE_SEMANTICS.get(name)
                if semantic is None:
                    semantic, texcoord = f"TEXCOORD{texcoord}", texcoord + 1
                final = DIALECT.mangle(name)
                inputs.append(clike.Declaration(role, name, final, DIALECT.type_name(node.type), node.type.name,
                                                semantic, {"semantic": semantic}))
                refs[name] = f"so_in.{final}"
            elif role == "varying":
                decl = next(v for v in varyings if v.name == name)
                inputs.append(decl)
                refs[name] = f"so_in.{decl.final}"
            elif role == "builtin":  # f.frag_coord: the varyings' SV_Position; f.front_facing: a parameter
                final, semantic = BUILTIN_INPUTS[name]
                builtins.append(clike.Declaration(role, name, final, DIALECT.type_name(node.type), node.type.name,
                                                  semantic, {"semantic": semantic}))
                refs[name] = final
        for i, out in enumerate(o for o in stage.outputs if o.role == "color"):
            outputs.append(clike.Declaration("color", out.name, DIALECT.mangle(out.name),
                                             DIALECT.type_name(out.node.type), out.node.type.name,
                                             f"SV_Target{i}", {"semantic": f"SV_Target{i}"}))
        if stage.kind == "vertex":
            outputs = [clike.Declaration("position", "position", "so_position", "float4", "vec4", "SV_Position",
                                         {"semantic": "SV_Position"})] + varyings
        for out in (o for o in stage.outputs if o.role != "discard"):  # discard is a statement
            decl = next(d for d in outputs if d.name == out.name and d.role == out.role)
            lvalues[out.name] = f"so_out.{decl.final}"
        buffers = []
        if uniforms:
            end = max(u.details["offset"] + u.details["size"] for u in uniforms)
            buffers.append({"name": cbuffer, "register": f"b{register}", "size": -(-end // 16) * 16,
                            "layout": packing, "members": [u.final for u in uniforms]})
        stages[stage.kind] = {"interface": clike.StageInterface(refs, texture_refs, lvalues), "inputs": inputs,
                              "buffers": buffers,
                              "uniforms": uniforms, "textures": texture_decls, "outputs": outputs,
                              "cbuffer": cbuffer, "register": f"b{register}", "builtins": builtins,
                              "parameters": "".join(f", {d.type} {d.final} : {d.binding}" for d in builtins
                                                    if not d.final.startswith("so_in."))}
    return {"names": globals_, "textures": list(textures.values()), "varyings": varyings, "stages": stages}


class HLSLBackend:
    """HLSL (Shader Model 5 style); emit(program) writes NAME.hlsl with vs_main and ps_main."""

    name = "hlsl"
    dialect = DIALECT

    def __init__(self, packing: str = "std140"):
        if packing not in PACKINGS:
            raise ValueError(f"packing {packing!r}: accepted: {', '.join(PACKINGS)}")
        self.packing = packing

    @names_of_program
    def emit(self, program: Program, spirv_counts: bool = True) -> Emitted:
        """Both stages in one file; with spirv_counts (the default) the counts include the SPIR-V
        column, which runs glslangValidator and spirv-opt."""
        program = expand_for(program, DIALECT.name)  # builtins HLSL/WGSL lack (inverse, mod, ...)
        program = clike.lower(program, DIALECT.name)
        layout = _layout(program, self.packing)
        bodies = {}
        shared: dict = {}  # the functions both entry points call are written once
        for stage in program.stages:
            info = layout["stages"][stage.kind]
            bodies[stage.kind] = clike.write_body(DIALECT, stage, info["interface"], layout["names"].child(),
                                                  self.name, shared=shared)
        footer = "\n".join(clike.counts_comment(DIALECT, ENTRY[k][0], b.counts) for k, b in bodies.items())
        structs = clike.struct_types([t for s in program.stages for t in clike.stage_types(s)])
        text = clike.template("hlsl.j2").render(
            header=clike.header_comment(DIALECT, program.name, program.scene, "HLSL, Shader Model 5 style"),
            structs=[line for t in structs for line in clike.c_struct_declaration(DIALECT, t)],
            vertex=layout["stages"]["vertex"], fragment=layout["stages"]["fragment"], textures=layout["textures"],
            varyings=layout["varyings"], vertex_body=bodies["vertex"].statements,
            fragment_body=bodies["fragment"].statements, footer=footer,
            functions=texture_size_helpers(program) + bodies["vertex"].functions + bodies["fragment"].functions,
        )
        stages = {}
        for kind, body in bodies.items():
            info = layout["stages"][kind]
            counts = body.counts
            if spirv_counts:
                spirv = self.compile(text, kind, "shader" + SUFFIX)
                counts = counts.with_extra(optimized_spirv_counts(spirv, f"shader{SUFFIX} ({ENTRY[kind][0]})"))
            bindings = clike.reflection(info["inputs"], info["uniforms"], info["textures"], info["outputs"],
                                        body.temporaries)
            bindings["entry_point"] = ENTRY[kind][0]
            bindings["uniform_buffers"] = info["buffers"]
            if info["builtins"]:
                bindings["builtins"] = [d.reflection() for d in info["builtins"]]
            stages[kind] = StageCode(SUFFIX, text, counts, bindings)
        return Emitted(self.name, stages, {SUFFIX: text})

    @staticmethod
    def compile(text: str, kind: str, filename: str) -> bytes:
        """SPIR-V of one entry point through glslang's HLSL front end."""
        entry, stage = ENTRY[kind]
        return compile_spirv(text, filename, ["-D", "-e", entry, "-S", stage, "-V", *BINDING_ARGS])

    def validate(self, emitted: Emitted, basename: str = "shader") -> None:
        """Each entry point compiled by glslang's HLSL front end, and its SPIR-V checked by spirv-val
        (for Vulkan 1.0's layout rules when the packing is std140)."""
        text = emitted.files[SUFFIX]
        env = ["--target-env", "vulkan1.0"] if self.packing == "std140" else []
        for kind in emitted.stages:
            spirv = self.compile(text, kind, basename + SUFFIX)
            spirv_tool("spirv-val", spirv, env, f"{basename}{SUFFIX} ({ENTRY[kind][0]})")


BACKEND = HLSLBackend()
