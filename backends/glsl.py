"""The GLSL backend: #version 330 core vertex and fragment shaders, checked with glslangValidator.

Vertex attributes bind by `layout(location = i)` in declaration order; varyings match by name
between the two files; uniforms are plain (the application asks glGetUniformLocation); each
sampler2D gets a texture unit in declaration order (vertex stage first), which the reflection
gives, for the application to set with glUniform1i. The counts carry a SPIR-V column: what
glslangValidator and `spirv-opt -O` make of each file.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

from dsl.trace import names_of_program
from dsl.ir import Program

from . import clike
from .common import (Emitted, StageCode, ValidationError, compile_spirv, glslang_errors,
                     optimized_spirv_counts, run_tool)

KEYWORDS = """
attribute const uniform varying layout centroid flat smooth noperspective break continue do for while switch
case default if else in out inout float int void bool true false invariant discard return mat2 mat3 mat4
mat2x2 mat2x3 mat2x4 mat3x2 mat3x3 mat3x4 mat4x2 mat4x3 mat4x4 vec2 vec3 vec4 ivec2 ivec3 ivec4 bvec2 bvec3
bvec4 uint uvec2 uvec3 uvec4 lowp mediump highp precision sampler1D sampler2D sampler3D samplerCube
sampler1DShadow sampler2DShadow samplerCubeShadow sampler1DArray sampler2DArray sampler1DArrayShadow
sampler2DArrayShadow isampler1D isampler2D isampler3D isamplerCube isampler1DArray isampler2DArray usampler1D
usampler2D usampler3D usamplerCube usampler1DArray usampler2DArray sampler2DRect sampler2DRectShadow
isampler2DRect usampler2DRect samplerBuffer isamplerBuffer usamplerBuffer sampler2DMS isampler2DMS
usampler2DMS sampler2DMSArray isampler2DMSArray usampler2DMSArray struct
common partition active asm class union enum typedef template this packed goto inline noinline volatile
public static extern external interface long short double half fixed unsigned superp input output hvec2
hvec3 hvec4 dvec2 dvec3 dvec4 fvec2 fvec3 fvec4 sampler3DRect filter image1D image2D image3D imageCube
iimage1D iimage2D iimage3D iimageCube uimage1D uimage2D uimage3D uimageCube image1DArray image2DArray
iimage1DArray iimage2DArray uimage1DArray uimage2DArray image1DShadow image2DShadow image1DArrayShadow
image2DArrayShadow imageBuffer iimageBuffer uimageBuffer sizeof cast namespace using row_major patch sample
subroutine coherent restrict readonly writeonly resource buffer shared atomic_uint precise
"""
BUILTINS = """
radians degrees sin cos tan asin acos atan sinh cosh tanh asinh acosh atanh pow exp log exp2 log2 sqrt
inversesqrt abs sign floor trunc round roundEven ceil fract mod modf min max clamp mix step smoothstep isnan
isinf floatBitsToInt floatBitsToUint intBitsToFloat uintBitsToFloat fma frexp ldexp packUnorm2x16
packSnorm2x16 packUnorm4x8 packSnorm4x8 unpackUnorm2x16 unpackSnorm2x16 unpackUnorm4x8 unpackSnorm4x8
packHalf2x16 unpackHalf2x16 length distance dot cross normalize ftransform faceforward reflect refract
matrixCompMult outerProduct transpose determinant inverse lessThan lessThanEqual greaterThan greaterThanEqual
equal notEqual any all not textureSize textureQueryLod texture textureProj textureLod textureOffset texelFetch
texelFetchOffset textureProjOffset textureLodOffset textureProjLod textureProjLodOffset textureGrad
textureGradOffset textureProjGrad textureProjGradOffset textureGather textureGatherOffset texture1D
texture1DProj texture1DLod texture1DProjLod texture2D texture2DProj texture2DLod texture2DProjLod texture3D
texture3DProj texture3DLod texture3DProjLod textureCube textureCubeLod shadow1D shadow2D shadow1DProj
shadow2DProj shadow1DLod shadow2DLod dFdx dFdy fwidth noise1 noise2 noise3 noise4 EmitVertex EndPrimitive
main
"""

DIALECT = clike.Dialect(
    name="glsl",
    types={"float": "float", "vec2": "vec2", "vec3": "vec3", "vec4": "vec4", "bool": "bool", "bvec2": "bvec2",
           "bvec3": "bvec3", "bvec4": "bvec4", "mat3": "mat3", "mat4": "mat4", "texture2d": "sampler2D"},
    reserved=frozenset((KEYWORDS + BUILTINS).split()),
    texture_spell={"sample": "texture({tex}, {1})", "sample_bias": "texture({tex}, {1}, {2})",
                   "sample_lod": "textureLod({tex}, {1}, {2})"},
    # bias is a fragment-stage form of texture(); a vertex stage has no implicit level to bias
    vertex_texture_spell={"sample": "texture({tex}, {1})", "sample_lod": "textureLod({tex}, {1}, {2})"},
    declare="{type} {name} = {value};",
    splat="{type}({0})",
    vector_compare_key="glsl_vector",
    reserved_prefixes=("gl_",),
    reserved_infixes=("__",),
)

SUFFIXES = {"vertex": ".vert", "fragment": ".frag"}
# OpenGL SPIR-V (-G) accepts loose uniforms once they are given locations and bindings
SPIRV_ARGS = ["-G", "--auto-map-locations", "--auto-map-bindings"]


def _declarations(program: Program):
    """Final names and bindings of both files; varyings and uniforms are shared by name between them."""
    program_names = clike.Names(DIALECT)
    varyings = {}
    for out in clike.outputs_of(program.vertex, "varying"):
        varyings[out.name] = program_names.user(out.name, "varying")
    units: dict[str, int] = {}
    for stage in program.stages:
        for node in stage.inputs_of("texture"):
            units.setdefault(node.attr[1], len(units))
    uniforms: dict[str, str] = {}  # a uniform of both stages is one uniform of the linked program
    per_stage = {}
    for stage in program.stages:
        names = clike.Names(DIALECT, set(varyings.values()))
        inputs, unis, textures, outputs = [], [], [], []
        refs, texture_refs, lvalues = {}, {}, {}
        for node in stage.inputs:
            role, name = node.attr
            t = node.type
            if role == "varying":
                final = names.claim(varyings[name])
                inputs.append(clike.Declaration(role, name, final, DIALECT.type_name(t), t.name,
                                                f"in {final} (matched by name)"))
            elif role == "attribute":
                final = names.user(name, role)
                location = len(inputs)
                inputs.append(clike.Declaration(role, name, final, DIALECT.type_name(t), t.name,
                                                f"location {location}", {"location": location}))
            elif role == "uniform":
                final = uniforms.get(name) or names.user(name, role)
                uniforms.setdefault(name, names.claim(final))
                unis.append(clike.Declaration(role, name, final, DIALECT.type_name(t), t.name,
                                              f"uniform {final}"))
            else:
                final = uniforms.get(name) or names.user(name, role)
                uniforms.setdefault(name, names.claim(final))
                unit = units[name]
                textures.append(clike.Declaration(role, name, final, "sampler2D", t.name, f"texture unit {unit}",
                                                  {"unit": unit}))
                texture_refs[name] = (final, "")
            refs[name] = final
        color_location = 0
        for out in stage.outputs:
            t = out.node.type
            if out.role == "position":
                lvalues[out.name] = "gl_Position"
                outputs.append(clike.Declaration(out.role, out.name, "gl_Position", "vec4", t.name, "gl_Position"))
            elif out.role == "varying":
                lvalues[out.name] = varyings[out.name]
                outputs.append(clike.Declaration(out.role, out.name, varyings[out.name], DIALECT.type_name(t),
                                                 t.name, f"out {varyings[out.name]} (matched by name)"))
            else:
                final = names.user(out.name, "output")
                lvalues[out.name] = final
                outputs.append(clike.Declaration(out.role, out.name, final, DIALECT.type_name(t), t.name,
                                                 f"location {color_location}", {"location": color_location}))
                color_location += 1
        interface = clike.StageInterface(refs, texture_refs, lvalues)
        per_stage[stage.kind] = (names, interface, inputs, unis, textures, outputs)
    return per_stage


class GLSLBackend:
    """GLSL 330 core; emit(program) writes NAME.vert and NAME.frag."""

    name = "glsl"
    dialect = DIALECT

    @names_of_program
    def emit(self, program: Program, spirv_counts: bool = True) -> Emitted:
        """Both stages; with spirv_counts (the default) the counts include the SPIR-V column, which
        runs glslangValidator and spirv-opt; without it, emitting runs no external tool."""
        stages: dict[str, StageCode] = {}
        files: dict[str, str] = {}
        for kind, (names, interface, inputs, unis, textures, outputs) in _declarations(program).items():
            stage = program.stage(kind)
            body = clike.write_body(DIALECT, stage, interface, names.child(), self.name)
            text = clike.template(f"glsl{SUFFIXES[kind]}.j2").render(
                header=clike.header_comment(DIALECT, program.name, program.scene, f"GLSL 330 core {kind} shader"),
                inputs=inputs, uniforms=unis, textures=textures, outputs=outputs, body=body.statements,
                footer=clike.counts_comment(DIALECT, "main", body.counts),
            )
            counts = body.counts
            if spirv_counts:
                spirv = compile_spirv(text, "shader" + SUFFIXES[kind], SPIRV_ARGS)
                counts = counts.with_extra(optimized_spirv_counts(spirv, "shader" + SUFFIXES[kind]))
            files[SUFFIXES[kind]] = text
            stages[kind] = StageCode(SUFFIXES[kind], text, counts,
                                     clike.reflection(inputs, unis, textures, outputs, body.temporaries))
        return Emitted(self.name, stages, files)

    def validate(self, emitted: Emitted, basename: str = "shader") -> None:
        """glslangValidator on each file, then on the pair linked (varyings and uniforms agree)."""
        with tempfile.TemporaryDirectory(prefix="shadeonce-glsl-") as folder:
            filenames = []
            for suffix, text in emitted.files.items():
                filename = basename + suffix
                (Path(folder) / filename).write_text(text)
                filenames.append(filename)
                self._run([filename], folder, filename)
            self._run(["-l", *filenames], folder, " + ".join(filenames))

    @staticmethod
    def _run(args: list[str], folder: str, shown: str) -> None:
        result = run_tool("glslangValidator", args, cwd=folder)
        if result.returncode != 0:
            raise ValidationError(glslang_errors((result.stdout + result.stderr).decode("utf-8", "replace"), shown))


BACKEND = GLSLBackend()
