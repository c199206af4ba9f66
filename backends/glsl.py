"""The GLSL backends: three profiles of one writer, each a vertex and a fragment shader checked
with glslangValidator.

- `glsl`: #version 330 core. Vertex attributes bind by `layout(location = i)` in declaration
  order; varyings match by name between the two files; uniforms are plain (the application asks
  glGetUniformLocation); each sampler2D gets a texture unit in declaration order (vertex stage
  first), which the reflection gives, for the application to set with glUniform1i.
- `glsl_es`: #version 300 es for WebGL2, three.js and mobile. The same interface, with
  precision statements (highp by default) and `mediump` on the temporaries whose value the
  interval analysis (dsl.passes.ranges over dsl.domain's input bounds) keeps small and that feed
  no op that would magnify fp16's rounding. Attributes keep the user's names, since an engine
  binds them by name; a varying that meets an attribute of the same name yields (`so_varying_uv`).
  The optional target `glsl_es_highp` (files NAME.es-highp.vert/.frag) is the same with every
  value highp, for a user who wants the desktop's results to the last bit.
- `glsl_vk`: #version 450 for Vulkan. Each stage's uniforms are one std140 block (set 0, binding
  0 for the vertex stage, 1 for the fragment stage), textures follow from binding 2, every input
  and output has a location. Textures are combined image samplers; the optional target
  `glsl_vk_separate` (`--target glsl_vk_separate`, files NAME.vks.vert/.vks.frag) gives each a
  texture2D and a sampler instead, as naga's GLSL front end (Bevy) needs.

The profiles differ only in the `Profile` data below. The counts carry a SPIR-V column: what
glslangValidator and `spirv-opt -O` make of each file; glsl_es's also count mediump values.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

from dsl.passes.expand import expand_for
from dsl.passes.rewrite import rewrite_program
from dsl.trace import Value, names_of_program, not_equal, select
from dsl.domain import input_domain
from dsl.ir import Node, Program, Stage, const
from dsl.types import FLOAT, like
from dsl.passes.ranges import domain_range

from . import clike
from .common import (BORDERLESS, Emitted, StageCode, ValidationError, compile_spirv, emulate_border, glslang_errors,
                     program_mipmapped, sampler_state,
                     optimized_spirv_counts, run_tool, spirv_tool,
                     std140_layout)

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
           "bvec3": "bvec3", "bvec4": "bvec4", "mat3": "mat3", "mat4": "mat4", "texture2d": "sampler2D",
           "texturecube": "samplerCube", "texture3d": "sampler3D", "texture2darray": "sampler2DArray",
           "texture2dshadow": "sampler2DShadow"},
    reserved=frozenset((KEYWORDS + BUILTINS).split()),
    declare="{type} {name} = {value};",
    splat="{type}({0})",
    vector_compare_key="glsl_vector",
    reserved_prefixes=("gl_",),
    reserved_infixes=("__",),
    texture_call=lambda call: texture_call(call),
)

# the separate image type of each combined sampler type (glsl_vk_separate), and its sampler's type
SEPARATE_IMAGE = {"sampler2D": ("texture2D", "sampler"), "samplerCube": ("textureCube", "sampler"),
                  "sampler3D": ("texture3D", "sampler"), "sampler2DArray": ("texture2DArray", "sampler"),
                  "sampler2DShadow": ("texture2D", "samplerShadow")}


def texture_call(call) -> str:
    """GLSL's texture functions: texture, textureLod, textureGrad, each with Offset, for every kind
    (a shadow sampler's coordinate carries its reference as the third component)."""
    op = call.node.op
    if op == "texture_size":
        return f"textureSize({call.tex}, {call.args[0]})"
    if op == "texel_fetch":
        return f"texelFetch({call.tex}, {', '.join(call.args)})"
    call.refuse_what_no_target_writes("GLSL", compare_levels=True)
    extra = call.args[1:]  # a bias, a level or two gradients
    name = {"sample": "texture", "sample_bias": "texture", "sample_lod": "textureLod",
            "sample_grad": "textureGrad"}[op]
    args = [call.tex, clike.array_layer_rounded(call, "vec3")]
    if call.offset is None:
        return f"{name}({', '.join(args + extra)})"
    offset = call.offset_args("ivec{n}")
    # textureOffset(s, P, offset, bias): the bias comes last; the others take the offset last
    tail = offset + extra if op == "sample_bias" else extra + offset
    return f"{name}Offset({', '.join(args + tail)})"


# fp16's unit roundoff is 2^-11: a value within this bound stored in mediump is off by at most
# 2^-10, below what an 8-bit colour shows; ops that divide by a value, take its root or compare
# it would magnify that error near zero or at an edge, so a value that one follows stays highp
MEDIUMP_BOUND = 2.0
MAGNIFYING_OPS = frozenset({"normalize", "rsqrt", "rcp", "div", "sqrt", "length", "log2", "pow", "exp2",
                            "floor", "fract", "step", "smoothstep", "lt", "le", "gt", "ge", "eq", "ne",
                            "dfdx", "dfdy", "sample", "sample_bias", "sample_lod", "sample_grad",
                            # issue 10 point 5: steep, periodic or jumping functions, and inverses
                            "exp", "log", "tan", "asin", "acos", "atan", "atan2", "mod", "trunc", "round",
                            "ceil", "inverse", "determinant"})


@dataclass(frozen=True)
class Profile:
    """What one GLSL target writes differently: data read by the shared declaration code."""

    target: str
    title: str  # "GLSL 330 core": the header comment's words
    version: str  # the first line of both files
    suffixes: dict[str, str]  # stage -> file suffix
    spirv_args: tuple[str, ...] | None  # glslangValidator's arguments for the counts' SPIR-V; None: none
    precision: bool = False  # ES: precision statements
    mediump: bool = False  # ES: mediump temporaries where mediump_nodes allows
    attributes_keep_names: bool = False  # a varying yields its name to an attribute, not the reverse
    vulkan: bool = False  # uniform blocks with set/binding, locations on every input and output
    separate_samplers: bool = False  # Vulkan: texture2D + sampler instead of sampler2D
    spirv_val_args: tuple[str, ...] | None = None  # validation also runs spirv-val on glslang -V's SPIR-V


DESKTOP = Profile("glsl", "GLSL 330 core", "#version 330 core", {"vertex": ".vert", "fragment": ".frag"},
                  # OpenGL SPIR-V (-G) accepts loose uniforms once they are given locations and bindings
                  ("-G", "--auto-map-locations", "--auto-map-bindings"))
# glslang makes SPIR-V of ES 3.10 and later only, so ES 3.00 has no SPIR-V column
ES = Profile("glsl_es", "GLSL ES 3.00", "#version 300 es", {"vertex": ".es.vert", "fragment": ".es.frag"}, None,
             precision=True, mediump=True, attributes_keep_names=True)
ES_HIGHP = replace(ES, target="glsl_es_highp", title="GLSL ES 3.00, highp only", mediump=False,
                   suffixes={"vertex": ".es-highp.vert", "fragment": ".es-highp.frag"})
VULKAN = Profile("glsl_vk", "GLSL 450 for Vulkan", "#version 450", {"vertex": ".vk.vert", "fragment": ".vk.frag"},
                 ("-V", "--target-env", "vulkan1.0"), attributes_keep_names=True, vulkan=True,
                 spirv_val_args=("--target-env", "vulkan1.0"))
VULKAN_SEPARATE = replace(VULKAN, target="glsl_vk_separate", title="GLSL 450 for Vulkan, separate samplers",
                          suffixes={"vertex": ".vks.vert", "fragment": ".vks.frag"}, separate_samplers=True)
BUILTIN_INPUTS = {"frag_coord": "gl_FragCoord", "front_facing": "gl_FrontFacing"}
UNIFORM_BLOCKS = {"vertex": ("so_VertexUniforms", 0), "fragment": ("so_FragmentUniforms", 1)}
FIRST_TEXTURE_BINDING = 2


def mediump_nodes(stage: Stage, temporaries: list[Node]) -> set[int]:
    """Ids of the fragment stage's temporaries that fp16 holds well enough: bounded by
    MEDIUMP_BOUND over the stage's input domain, and with no op downstream (through any chain of
    users) that magnifies rounding: a normal rounded to fp16 can cancel to zero before a
    normalize. The vertex stage stays highp (positions and transforms). Anything unsure is highp."""
    if stage.kind != "fragment":
        return set()
    memo: dict = {}
    users: dict[int, list[Node]] = {}
    for node in stage.nodes():
        for arg in node.args:
            users.setdefault(id(arg), []).append(node)
    magnifies: dict[int, bool] = {}
    for node in reversed(stage.nodes()):  # users come after their operands
        magnifies[id(node)] = any(u.op in MAGNIFYING_OPS or u.type.is_bool or magnifies[id(u)]
                                  for u in users.get(id(node), []))
    chosen = set()
    for node in temporaries:
        if node.type.is_bool or node.type.is_matrix or magnifies[id(node)]:
            continue
        low, high = domain_range(node, lambda n: input_domain(n).range(), memo)
        if -MEDIUMP_BOUND <= low and high <= MEDIUMP_BOUND:
            chosen.add(id(node))
    return chosen


@dataclass
class _StageDeclarations:
    names: clike.Names
    interface: clike.StageInterface
    inputs: list = field(default_factory=list)
    uniforms: list = field(default_factory=list)
    textures: list = field(default_factory=list)
    outputs: list = field(default_factory=list)
    buffers: list = field(default_factory=list)  # reflection of the stage's uniform blocks
    builtins: list = field(default_factory=list)  # fragment inputs the pipeline gives (gl_FragCoord, ...)


def _declarations(program: Program, profile: Profile) -> dict[str, _StageDeclarations]:
    """Final names and bindings of both files; varyings and uniforms are shared by name between them."""
    program_names = clike.Names(DIALECT)
    if profile.attributes_keep_names:  # an engine binds attributes by name: they come first
        for node in program.vertex.inputs_of("attribute"):
            program_names.user(node.attr[1], "attribute")
    varyings = {}
    for out in clike.outputs_of(program.vertex, "varying"):
        varyings[out.name] = program_names.user(out.name, "varying")
    varying_locations = {name: i for i, name in enumerate(varyings)}
    units: dict[str, int] = {}
    mipmapped = program_mipmapped(program)
    for stage in program.stages:
        for node in stage.inputs_of("texture"):
            units.setdefault(node.attr[1], len(units))
    uniforms: dict[str, str] = {}  # a uniform of both stages is one uniform of the linked program
    per_stage = {}
    for stage in program.stages:
        names = clike.Names(DIALECT, set(varyings.values()))
        decls = _StageDeclarations(names, clike.StageInterface({}, {}, {}))
        refs, texture_refs, lvalues = decls.interface.inputs, decls.interface.textures, decls.interface.outputs
        for node in stage.inputs:
            role, name = node.attr
            t = node.type
            if role == "varying":
                final = names.claim(varyings[name])
                if profile.vulkan:
                    location = varying_locations[name]
                    decls.inputs.append(clike.Declaration(role, name, final, DIALECT.type_name(t), t.name,
                                                          f"location {location}", {"location": location}))
                else:
                    decls.inputs.append(clike.Declaration(role, name, final, DIALECT.type_name(t), t.name,
                                                          f"in {final} (matched by name)"))
            elif role == "attribute":
                final = names.claim(DIALECT.mangle(name)) if profile.attributes_keep_names else names.user(name, role)
                location = len(decls.inputs)
                decls.inputs.append(clike.Declaration(role, name, final, DIALECT.type_name(t), t.name,
                                                      f"location {location}", {"location": location}))
            elif role == "uniform":
                final = uniforms.get(name) or names.user(name, role)
                uniforms.setdefault(name, names.claim(final))
                decls.uniforms.append(clike.Declaration(role, name, final, DIALECT.type_name(t), t.name,
                                                        f"uniform {final}"))
            elif role == "builtin":  # f.frag_coord, f.front_facing
                final = BUILTIN_INPUTS[name]
                decls.builtins.append(clike.Declaration(role, name, final, DIALECT.type_name(t), t.name, final))
            else:
                final = uniforms.get(name) or names.user(name, role)
                uniforms.setdefault(name, names.claim(final))
                unit = units[name]
                state = sampler_state(t, name in mipmapped, border_in_shader=profile.target in BORDERLESS)
                decls.textures.append(_texture(profile, names, name, final, t, unit, state))
                texture_refs[name] = (decls.textures[-1].details.get("expression", final), "")
            refs[name] = final
        if profile.vulkan:
            _uniform_block(stage.kind, decls)
        color_location = 0
        for out in stage.outputs:
            t = out.node.type
            if out.role == "position":
                lvalues[out.name] = "gl_Position"
                decls.outputs.append(clike.Declaration(out.role, out.name, "gl_Position", "vec4", t.name,
                                                       "gl_Position"))
            elif out.role == "varying":
                final = varyings[out.name]
                lvalues[out.name] = final
                if profile.vulkan:
                    location = varying_locations[out.name]
                    decls.outputs.append(clike.Declaration(out.role, out.name, final, DIALECT.type_name(t), t.name,
                                                           f"location {location}", {"location": location}))
                else:
                    decls.outputs.append(clike.Declaration(out.role, out.name, final, DIALECT.type_name(t), t.name,
                                                           f"out {final} (matched by name)"))
            else:
                final = names.user(out.name, "output")
                lvalues[out.name] = final
                decls.outputs.append(clike.Declaration(out.role, out.name, final, DIALECT.type_name(t), t.name,
                                                       f"location {color_location}", {"location": color_location}))
                color_location += 1
        per_stage[stage.kind] = decls
    return per_stage


def _texture(profile: Profile, names: clike.Names, name: str, final: str, t, unit: int,
             state: dict) -> clike.Declaration:
    """A texture's declaration: a texture unit (GL), or set 0 bindings from FIRST_TEXTURE_BINDING (Vulkan)."""
    combined = DIALECT.type_name(t)
    if not profile.vulkan:
        return clike.Declaration("texture", name, final, combined, t.name, f"texture unit {unit}",
                                 {"unit": unit, "sampler_state": state})
    if not profile.separate_samplers:
        binding = FIRST_TEXTURE_BINDING + unit
        return clike.Declaration("texture", name, final, combined, t.name, f"set 0 binding {binding}",
                                 {"set": 0, "binding": binding, "sampler_state": state})
    binding = FIRST_TEXTURE_BINDING + 2 * unit
    sampler = names.fresh(f"so_sampler_{final}")
    image, sampler_type = SEPARATE_IMAGE[combined]
    return clike.Declaration("texture", name, final, image, t.name,
                             f"set 0 binding {binding}, sampler {sampler} set 0 binding {binding + 1}",
                             {"set": 0, "binding": binding, "sampler": sampler, "sampler_binding": binding + 1,
                              "sampler_type": sampler_type, "expression": f"{combined}({final}, {sampler})",
                              "sampler_state": state})


def _uniform_block(kind: str, decls: _StageDeclarations) -> None:
    """The stage's uniforms as one std140 block: offsets and strides into each declaration."""
    if not decls.uniforms:
        return
    block, binding = UNIFORM_BLOCKS[kind]
    layout = std140_layout([d.dsl_type for d in decls.uniforms])
    for d, member in zip(decls.uniforms, layout.members):
        d.binding = f"set 0 binding {binding} offset {member['offset']}"
        d.details.update({"block": block, "set": 0, "binding": binding, **member})
    decls.buffers.append({"name": block, "set": 0, "binding": binding, "size": layout.size,
                          "layout": "std140", "members": [d.final for d in decls.uniforms]})


def _declaration_lines(profile: Profile, kind: str, decls: _StageDeclarations, mediump_count: int) -> list[str]:
    """The declarations between the header and main(), in the profile's spelling."""
    lines = []
    if profile.precision:
        lines += ["precision highp float;", "precision highp int;", "precision highp sampler2D;"]
        # ES 3.00 gives these sampler types no default precision
        lines += [f"precision highp {kind};" for kind in ("samplerCube", "sampler3D", "sampler2DArray", "sampler2DShadow")
                  if any(d.type == kind for d in decls.textures)]
        if mediump_count:
            lines.append(f"// {mediump_count} temporaries are mediump: bounded values from which no division, "
                         f"root or comparison follows")
        lines.append("")
    for d in decls.inputs:
        layout = f"layout(location = {d.details['location']}) " if "location" in d.details else ""
        lines.append(f"{layout}in {d.type} {d.final};")
    if profile.vulkan and decls.uniforms:
        buffer = decls.buffers[0]
        lines.append(f"layout(std140, set = 0, binding = {buffer['binding']}) uniform {buffer['name']}")
        lines.append("{")
        lines += [f"    {d.type} {d.final};  // offset {d.details['offset']}" for d in decls.uniforms]
        lines.append("};")
    else:
        lines += [f"uniform {d.type} {d.final};" for d in decls.uniforms]
    for d in decls.textures:
        if not profile.vulkan:
            lines.append(f"uniform {d.type} {d.final};  // texture unit {d.details['unit']}")
        elif "sampler" in d.details:
            lines.append(f"layout(set = 0, binding = {d.details['binding']}) uniform {d.type} {d.final};")
            lines.append(f"layout(set = 0, binding = {d.details['sampler_binding']}) uniform "
                         f"{d.details['sampler_type']} {d.details['sampler']};")
        else:
            lines.append(f"layout(set = 0, binding = {d.details['binding']}) uniform {d.type} {d.final};")
    for d in decls.outputs:
        if d.role == "position":
            continue
        if "location" in d.details:
            lines.append(f"layout(location = {d.details['location']}) out {d.type} {d.final};")
        else:
            lines.append(f"out {d.type} {d.final};")
    return lines


def _bool_select_through_floats(node: Node) -> Node | None:
    """GLSL's mix() takes no bool operands without GL_EXT_shader_integer_mix, and ?: takes only a
    scalar condition: a select of bools becomes a select of 0.0 and 1.0 compared with 0.0."""
    if not node.type.is_bool:
        return None
    cond, if_true, if_false = (Value(a) for a in node.args)
    size = node.type.size
    one, zero = (Value(const((x,) * size, like(FLOAT, size))) for x in (1.0, 0.0))
    with_floats = select(cond, select(if_true, one, zero), select(if_false, one, zero))
    return not_equal(with_floats, zero).node


class GLSLBackend:
    """One GLSL profile; emit(program) writes NAME + the profile's vertex and fragment suffixes."""

    dialect = DIALECT

    def __init__(self, profile: Profile = DESKTOP):
        self.profile = profile
        self.name = profile.target
        self.suffixes = profile.suffixes

    @names_of_program
    def emit(self, program: Program, spirv_counts: bool = True) -> Emitted:
        """Both stages; with spirv_counts (the default) the counts include the SPIR-V column, which
        runs glslangValidator and spirv-opt; without it, emitting runs no external tool."""
        program = expand_for(program, DIALECT.name)  # what GLSL lacks: abs and sign of a uint
        program = rewrite_program(program, {"select": [_bool_select_through_floats]})
        profile = self.profile
        if profile.target in BORDERLESS:  # WebGL2 has no border colour: the shader reads it
            program = emulate_border(program, profile.target)
        stages: dict[str, StageCode] = {}
        files: dict[str, str] = {}
        for kind, decls in _declarations(program, profile).items():
            stage = program.stage(kind)
            suffix = profile.suffixes[kind]
            mediump = mediump_nodes(stage, clike.temporaries(stage)) if profile.mediump else set()
            body = clike.write_body(DIALECT, stage, decls.interface, decls.names.child(), self.name,
                                    **({"qualifiers": {i: "mediump" for i in mediump}} if mediump else {}))
            text = clike.template("glsl.j2").render(
                version=profile.version,
                header=clike.header_comment(DIALECT, program.name, program.scene, f"{profile.title} {kind} shader"),
                declarations=_declaration_lines(profile, kind, decls, len(mediump)), body=body.statements,
                footer=clike.counts_comment(DIALECT, "main", body.counts),
            )
            counts = body.counts
            if profile.precision:
                counts = counts.with_extra({"mediump": len(mediump), "highp": body.counts.temporaries - len(mediump)})
            if spirv_counts and profile.spirv_args is not None:
                spirv = compile_spirv(text, "shader" + suffix, list(profile.spirv_args))
                counts = counts.with_extra(optimized_spirv_counts(spirv, "shader" + suffix))
            files[suffix] = text
            bindings = clike.reflection(decls.inputs, decls.uniforms, decls.textures, decls.outputs, body.temporaries)
            if profile.precision:
                bindings["precision"] = {"default": "highp",
                                         "mediump": [name for name, _ in body.temporaries if name in body.qualified]}
            bindings["uniform_buffers"] = decls.buffers
            if decls.builtins:
                bindings["builtins"] = [d.reflection() for d in decls.builtins]
            stages[kind] = StageCode(suffix, text, counts, bindings)
        return Emitted(self.name, stages, files)

    def compile(self, text: str, kind: str, filename: str = "shader") -> bytes:
        """SPIR-V of one stage (Vulkan profile: for the runner and for spirv-val)."""
        return compile_spirv(text, filename + self.profile.suffixes[kind], list(self.profile.spirv_args or ()))

    def validate(self, emitted: Emitted, basename: str = "shader") -> None:
        """glslangValidator on each file, then on the pair linked (varyings and uniforms agree);
        Vulkan: each file compiled to SPIR-V and that checked by spirv-val for Vulkan 1.0."""
        vulkan = self.profile.spirv_val_args is not None
        with tempfile.TemporaryDirectory(prefix="shadeonce-glsl-") as folder:
            filenames = []
            for suffix, text in emitted.files.items():
                filename = basename + suffix
                (Path(folder) / filename).write_text(text)
                filenames.append(filename)
                if not vulkan:
                    self._run([filename], folder, filename)
                    continue
                self._run([*self.profile.spirv_args, "-o", "stage.spv", filename], folder, filename)
                spirv_tool("spirv-val", (Path(folder) / "stage.spv").read_bytes(), list(self.profile.spirv_val_args),
                           filename)
            linking = [*self.profile.spirv_args, "-o", "linked.spv"] if vulkan else []
            self._run([*linking, "-l", *filenames], folder, " + ".join(filenames))

    @staticmethod
    def _run(args: list[str], folder: str, shown: str) -> None:
        result = run_tool("glslangValidator", args, cwd=folder)
        if result.returncode != 0:
            raise ValidationError(glslang_errors((result.stdout + result.stderr).decode("utf-8", "replace"), shown))


BACKEND = GLSLBackend(DESKTOP)
BACKENDS = {"glsl": BACKEND, "glsl_es": GLSLBackend(ES), "glsl_es_highp": GLSLBackend(ES_HIGHP),
            "glsl_vk": GLSLBackend(VULKAN), "glsl_vk_separate": GLSLBackend(VULKAN_SEPARATE)}
