"""Run emitted GLSL and ARB fragment programs on Mesa llvmpipe through OSMesa, on chosen inputs.

GLSL runs in an OSMesa 3.3 core-profile context (OSMesaCreateContextAttribs) into an RGBA32F
framebuffer object; ARB programs run in Mesa's compatibility context, the one backends/mesa.py
makes and assembles into. To feed arbitrary per-fragment inputs, each sample is one GL_POINTS
vertex of size 1 at the centre of its own pixel of a W x H target, carrying the sample's
varyings as vertex attributes through a pass-through vertex stage written here: a point has a
single vertex, so every attribute reaches the fragment unchanged (the rasterizer's plane
equations have zero slopes). Uniforms are set by the names the reflection gives, textures are
uploaded as GL_RGBA32F with the interpreter's rules: GL_LINEAR, GL_REPEAT, row i of the array is
texel row i (glTexImage2D's first row is v = 0), and GL_LINEAR_MIPMAP_LINEAR over the levels of
dsl.interp.TextureData when the stage samples with a bias or an explicit level.

`render_glsl` draws both emitted stages on triangles instead (the full pipeline), for the plane
test of tests/test_drivers.py.
"""
from __future__ import annotations

import ctypes
import os

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

from typing import Mapping, Sequence

import numpy as np

from dsl.interp import TextureData

from . import mesa
from .common import ToolMissing, ValidationError, compile_spirv, spirv_tool

POINTS_WIDTH = 512  # samples per row of the target; a draw holds POINTS_WIDTH * POINTS_HEIGHT samples
POINTS_HEIGHT = 256
_GLSL_TYPES = {"float": "float", "vec2": "vec2", "vec3": "vec3", "vec4": "vec4"}
_SIZES = {"float": 1, "vec2": 2, "vec3": 3, "vec4": 4, "mat3": 9, "mat4": 16}


class CoreContext:
    """One OSMesa 3.3 core-profile context with a vertex array object bound (core GL needs one)."""

    def __init__(self):
        GL, arrays, osmesa, _fp, _vp = mesa._load()
        self.GL, self.osmesa = GL, osmesa
        attribs = [osmesa.OSMESA_FORMAT, osmesa.OSMESA_RGBA, osmesa.OSMESA_DEPTH_BITS, 0,
                   osmesa.OSMESA_PROFILE, osmesa.OSMESA_CORE_PROFILE,
                   osmesa.OSMESA_CONTEXT_MAJOR_VERSION, 3, osmesa.OSMESA_CONTEXT_MINOR_VERSION, 3, 0]
        self.ctx = osmesa.OSMesaCreateContextAttribs(attribs, None)
        if not self.ctx:
            raise ToolMissing("OSMesaCreateContextAttribs found no 3.3 core profile: Mesa's libOSMesa "
                              "(Debian libosmesa6) is missing or too old")
        # the window-system buffer is never drawn to: every run renders into its own FBO
        self._buffer = arrays.GLfloatArray.zeros((1, 1, 4))
        self.make_current()
        self.vao = GL.glGenVertexArrays(1)
        GL.glBindVertexArray(self.vao)
        self.renderer = GL.glGetString(GL.GL_RENDERER).decode()

    def make_current(self) -> None:
        if not self.osmesa.OSMesaMakeCurrent(self.ctx, self._buffer, self.GL.GL_FLOAT, 1, 1):
            raise ToolMissing("OSMesaMakeCurrent failed for the core-profile context")


_CORE: CoreContext | None = None


def core_context() -> CoreContext:
    """The process's 3.3 core context, made current."""
    global _CORE
    if _CORE is None:
        # PyOpenGL resolves an extension's entry points on first use, against the current
        # context; the ARB program functions resolve to nothing under a core context, so
        # resolve them in Mesa's compatibility context before the core context exists
        compat = mesa.context()
        for name in ("glGenProgramsARB", "glBindProgramARB", "glProgramStringARB", "glGetProgramivARB",
                     "glProgramLocalParameter4fARB", "glDeleteProgramsARB"):
            bool(getattr(compat.fp, name))
        _CORE = CoreContext()
    _CORE.make_current()
    return _CORE


def driver_name() -> str:
    return f"Mesa {core_context().renderer} (OSMesa, GL 3.3 core)"


# ----- shared pieces ----------------------------------------------------------------------------

def pixel_centres(n: int, width: int, height: int) -> np.ndarray:
    """Clip-space (x, y) of the centre of pixel i % width, i // width, for i < n."""
    i = np.arange(n)
    x = ((i % width) + 0.5) / width * 2.0 - 1.0
    y = ((i // width) + 0.5) / height * 2.0 - 1.0
    return np.stack([x, y], axis=1).astype(np.float32)


def batches(n: int, per_draw: int):
    for start in range(0, n, per_draw):
        yield start, min(n, start + per_draw)


class _Target:
    """An RGBA32F framebuffer object of width x height, bound while alive."""

    def __init__(self, GL, width: int, height: int):
        self.GL = GL
        self.width, self.height = width, height
        self.fbo = GL.glGenFramebuffers(1)
        self.colour = GL.glGenRenderbuffers(1)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, self.colour)
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_RGBA32F, width, height)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, self.colour)
        if GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER) != GL.GL_FRAMEBUFFER_COMPLETE:
            raise ValidationError("Mesa: the RGBA32F framebuffer is incomplete")
        GL.glViewport(0, 0, width, height)
        GL.glDisable(GL.GL_DEPTH_TEST)
        GL.glDisable(GL.GL_BLEND)
        GL.glDisable(GL.GL_DITHER)

    def clear(self) -> None:
        GL = self.GL
        GL.glClearColor(0, 0, 0, 0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT)

    def read(self) -> np.ndarray:
        """The target as (height * width, 4) float64, row 0 first (the bottom row in GL terms)."""
        GL = self.GL
        GL.glFinish()
        pixels = GL.glReadPixels(0, 0, self.width, self.height, GL.GL_RGBA, GL.GL_FLOAT)
        return np.asarray(pixels, dtype=np.float64).reshape(-1, 4)

    def close(self) -> None:
        GL = self.GL
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
        GL.glDeleteFramebuffers(1, [self.fbo])
        GL.glDeleteRenderbuffers(1, [self.colour])


def points_target(GL, n: int) -> _Target:
    """A target with a pixel for each of n samples, up to POINTS_WIDTH x POINTS_HEIGHT per draw."""
    return _Target(GL, POINTS_WIDTH, min(POINTS_HEIGHT, -(-n // POINTS_WIDTH)))


def draw_points(GL, target: _Target, n: int, bind_batch) -> np.ndarray:
    """The n samples as 1-pixel points, as many per draw as the target has pixels;
    bind_batch(start, stop) binds one batch's vertex data. Returns the (n, 4) colours."""
    out = np.empty((n, 4))
    for start, stop in batches(n, target.width * target.height):
        bind_batch(start, stop)
        target.clear()
        GL.glDrawArrays(GL.GL_POINTS, 0, stop - start)
        out[start:stop] = target.read()[:stop - start]
    return out


class _SampleAttributes:
    """Vertex attribute 0 is each point's pixel centre, attributes 1.. the samples' varyings
    (`columns`, (n, k) arrays), uploaded one batch at a time."""

    def __init__(self, GL, target: _Target, columns: Sequence[np.ndarray]):
        self.GL, self.target, self.columns = GL, target, columns
        self.buffers: list[int] = []

    def _delete(self) -> None:
        for b in self.buffers:
            self.GL.glDeleteBuffers(1, [b])
        self.buffers = []

    def bind(self, start: int, stop: int) -> None:
        self._delete()
        self.buffers = [_attribute_buffer(self.GL, 0, pixel_centres(stop - start, self.target.width,
                                                                    self.target.height))]
        self.buffers += [_attribute_buffer(self.GL, i + 1, c[start:stop]) for i, c in enumerate(self.columns)]

    def close(self) -> None:
        for i in range(len(self.columns) + 1):
            self.GL.glDisableVertexAttribArray(i)
        self._delete()


def upload_texture(GL, unit: int, texture: TextureData) -> int:
    """GL_RGBA32F texture on `unit` with the interpreter's sampling rules; returns its name."""
    name = GL.glGenTextures(1)
    GL.glActiveTexture(GL.GL_TEXTURE0 + unit)
    GL.glBindTexture(GL.GL_TEXTURE_2D, name)
    mipmapped = len(texture.levels) > 1
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER,
                       GL.GL_LINEAR_MIPMAP_LINEAR if mipmapped else GL.GL_LINEAR)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAG_FILTER, GL.GL_LINEAR)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_WRAP_S, GL.GL_REPEAT)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_WRAP_T, GL.GL_REPEAT)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_BASE_LEVEL, 0)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAX_LEVEL, len(texture.levels) - 1)
    GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
    for level, texels in enumerate(texture.levels):
        data = np.ascontiguousarray(texels, dtype=np.float32)
        GL.glTexImage2D(GL.GL_TEXTURE_2D, level, GL.GL_RGBA32F, data.shape[1], data.shape[0], 0, GL.GL_RGBA,
                        GL.GL_FLOAT, data)
    return name


def _per_sample(values, n: int, size: int) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(values, dtype=np.float64).reshape(n, size), dtype=np.float32)


# ----- GLSL -------------------------------------------------------------------------------------

def _compile(GL, kind, text: str, filename: str) -> int:
    shader = GL.glCreateShader(kind)
    GL.glShaderSource(shader, text)
    GL.glCompileShader(shader)
    if not GL.glGetShaderiv(shader, GL.GL_COMPILE_STATUS):
        log = GL.glGetShaderInfoLog(shader).decode(errors="replace")
        GL.glDeleteShader(shader)
        raise ValidationError(f"{filename}: Mesa's GLSL compiler: {' '.join(log.split())}")
    return shader


def link(GL, vertex_text: str, fragment_text: str, attribute_locations: Mapping[str, int] = (),
         filenames=("shader.vert", "shader.frag")) -> int:
    """A linked GL program of the two texts; attributes without a layout get the given locations."""
    vs = _compile(GL, GL.GL_VERTEX_SHADER, vertex_text, filenames[0])
    fs = _compile(GL, GL.GL_FRAGMENT_SHADER, fragment_text, filenames[1])

    def bind(program: int) -> None:
        for name, location in dict(attribute_locations).items():
            GL.glBindAttribLocation(program, location, name)
        GL.glBindFragDataLocation(program, 0, "color")

    return _link_shaders(GL, vs, fs, " + ".join(filenames), "GLSL", bind)


def _link_shaders(GL, vs: int, fs: int, shown: str, kind: str, before_link=None) -> int:
    """A program of two compiled shaders (which it frees); ValidationError with Mesa's log."""
    program = GL.glCreateProgram()
    GL.glAttachShader(program, vs)
    GL.glAttachShader(program, fs)
    if before_link is not None:
        before_link(program)
    GL.glLinkProgram(program)
    GL.glDeleteShader(vs)
    GL.glDeleteShader(fs)
    if not GL.glGetProgramiv(program, GL.GL_LINK_STATUS):
        log = GL.glGetProgramInfoLog(program).decode(errors="replace")
        GL.glDeleteProgram(program)
        raise ValidationError(f"{shown}: Mesa's {kind} linker: {' '.join(log.split())}")
    return program


def passthrough_vertex_glsl(varyings: Sequence[dict], version: str = "#version 330 core") -> str:
    """A GLSL vertex stage that places each point and hands its attributes on unchanged; with
    version "#version 300 es" it links with GLSL ES fragment shaders (ARB_ES3_compatibility)."""
    lines = [version, *(["precision highp float;"] if version.endswith(" es") else []),
             "// shadeonce: one point per sample, varyings passed through",
             "layout(location = 0) in vec2 so_pixel;"]
    for i, v in enumerate(varyings):
        lines.append(f"layout(location = {i + 1}) in {_GLSL_TYPES[v['type']]} so_in_{i};")
        lines.append(f"out {_GLSL_TYPES[v['type']]} {v['final_name']};")
    lines += ["void main()", "{", "    gl_Position = vec4(so_pixel, 0.0, 1.0);"]
    lines += [f"    {v['final_name']} = so_in_{i};" for i, v in enumerate(varyings)]
    lines += ["}", ""]
    return "\n".join(lines)


def set_uniforms(GL, program: int, declarations: Sequence[dict], values: Mapping[str, object],
                 filename: str) -> None:
    """glUniform* for each declared uniform, by its final name; matrices as the DSL stores them
    ([row][column] arrays, uploaded with transpose so GLSL's column-major M * v is the DSL's)."""
    for d in declarations:
        location = GL.glGetUniformLocation(program, d["final_name"])
        value = np.asarray(values[d["name"]], dtype=np.float32)
        if location < 0:
            continue  # the compiler dropped an unused uniform: nothing to set
        t = d["type"]
        if t == "float":
            GL.glUniform1f(location, float(value))
        elif t in ("vec2", "vec3", "vec4"):
            getattr(GL, f"glUniform{t[-1]}fv")(location, 1, value.reshape(-1))
        elif t == "mat3":
            GL.glUniformMatrix3fv(location, 1, GL.GL_TRUE, value.reshape(-1))
        elif t == "mat4":
            GL.glUniformMatrix4fv(location, 1, GL.GL_TRUE, value.reshape(-1))
        else:
            raise ValidationError(f"{filename}: uniform {d['name']} of type {t} cannot be set")


def _textures(GL, program: int, declarations: Sequence[dict], values: Mapping[str, object],
              mipmapped: set[str]) -> list[int]:
    names = []
    for d in declarations:
        texture = values[d["name"]]
        if not isinstance(texture, TextureData):
            texture = TextureData(d["name"], texture, d["name"] in mipmapped)
        names.append(upload_texture(GL, d["unit"], texture))
        location = GL.glGetUniformLocation(program, d["final_name"])
        if location >= 0:
            GL.glUniform1i(location, d["unit"])
    GL.glActiveTexture(GL.GL_TEXTURE0)
    return names


def _attribute_buffer(GL, location: int, data: np.ndarray) -> int:
    data = np.ascontiguousarray(data, dtype=np.float32)
    buffer = GL.glGenBuffers(1)
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, buffer)
    GL.glBufferData(GL.GL_ARRAY_BUFFER, data.nbytes, data, GL.GL_STREAM_DRAW)
    GL.glEnableVertexAttribArray(location)
    GL.glVertexAttribPointer(location, data.shape[1], GL.GL_FLOAT, GL.GL_FALSE, 0, ctypes.c_void_p(0))
    return buffer


def run_glsl_fragment(fragment_text: str, bindings: Mapping, inputs: Mapping[str, object], n: int,
                      mipmapped: set[str] = frozenset(), output: str = "color",
                      filename: str = "shader.frag") -> np.ndarray:
    """Run an emitted GLSL fragment shader on n samples: `inputs` are the stage's exact inputs
    (as dsl.interp.evaluate takes them), `bindings` its reflection. Returns (n, 4) float64."""
    ctx = core_context()
    GL = ctx.GL
    varyings = [d for d in bindings["inputs"] if d["role"] == "varying"]
    version = fragment_text.split("\n", 1)[0]  # an ES fragment shader links with an ES vertex shader only
    program = link(GL, passthrough_vertex_glsl(varyings, version), fragment_text,
                   filenames=("passthrough.vert", filename))
    target = points_target(GL, n)
    columns = [_per_sample(inputs[v["name"]], n, _SIZES[v["type"]]) for v in varyings]
    attributes = _SampleAttributes(GL, target, columns)
    textures = []
    try:
        GL.glUseProgram(program)
        set_uniforms(GL, program, bindings["uniforms"], inputs, filename)
        textures = _textures(GL, program, bindings["textures"], inputs, mipmapped)
        return draw_points(GL, target, n, attributes.bind)
    finally:
        attributes.close()
        if textures:
            GL.glDeleteTextures(textures)
        GL.glUseProgram(0)
        GL.glDeleteProgram(program)
        target.close()


def render_glsl(vertex_text: str, fragment_text: str, vertex_bindings: Mapping, fragment_bindings: Mapping,
                attributes: Mapping[str, np.ndarray], triangles: np.ndarray, uniforms: Mapping[str, object],
                width: int, height: int, mipmapped: set[str] = frozenset()) -> np.ndarray:
    """Both emitted stages on indexed triangles: returns the (height, width, 4) colour target,
    row 0 at the bottom (window y = 0), pixels not covered left at 0."""
    ctx = core_context()
    GL = ctx.GL
    program = link(GL, vertex_text, fragment_text)
    target = _Target(GL, width, height)
    buffers, textures = [], []
    try:
        GL.glUseProgram(program)
        set_uniforms(GL, program, vertex_bindings["uniforms"] + fragment_bindings["uniforms"], uniforms,
                     "shader.vert + shader.frag")
        textures = _textures(GL, program, vertex_bindings["textures"] + fragment_bindings["textures"], uniforms,
                             mipmapped)
        count = len(next(iter(attributes.values())))
        for d in vertex_bindings["inputs"]:
            buffers.append(_attribute_buffer(GL, d["location"],
                                             _per_sample(attributes[d["name"]], count, _SIZES[d["type"]])))
        index = np.ascontiguousarray(triangles, dtype=np.uint32).reshape(-1)
        target.clear()
        GL.glDrawElements(GL.GL_TRIANGLES, index.size, GL.GL_UNSIGNED_INT, index)
        return target.read().reshape(height, width, 4)
    finally:
        for d in vertex_bindings["inputs"]:
            GL.glDisableVertexAttribArray(d["location"])
        for b in buffers:
            GL.glDeleteBuffers(1, [b])
        if textures:
            GL.glDeleteTextures(textures)
        GL.glUseProgram(0)
        GL.glDeleteProgram(program)
        target.close()


# ----- ARB, in Mesa's compatibility context ---------------------------------------------------------

def run_arb_fragment(text: str, texcoords: Mapping[int, np.ndarray], locals_: Mapping[int, Sequence[float]],
                     textures: Mapping[int, TextureData], n: int, filename: str = "shader.fp") -> np.ndarray:
    """An ARB fragment program on n samples, through backends/mesa.py's context and assembler:
    fragment.texcoord[unit] from `texcoords` ((n, k) arrays), program.local[i] from `locals_`,
    texture[unit] from `textures`. The points go in vertex arrays, batched, so 100,000 samples
    take a fraction of a second. Returns (n, 4) float64."""
    ctx = mesa.context()
    GL, fp = ctx.GL, ctx.fp
    program, _info = mesa.assemble(text, filename)
    target = points_target(GL, n)
    names = []
    try:
        GL.glClampColor(GL.GL_CLAMP_FRAGMENT_COLOR, GL.GL_FALSE)
        GL.glClampColor(GL.GL_CLAMP_READ_COLOR, GL.GL_FALSE)
        for matrix in (GL.GL_PROJECTION, GL.GL_MODELVIEW):
            GL.glMatrixMode(matrix)
            GL.glLoadIdentity()
        GL.glPointSize(1.0)
        names = [upload_texture(GL, unit, tex) for unit, tex in sorted(textures.items())]
        GL.glActiveTexture(GL.GL_TEXTURE0)
        for unit in sorted(textures):  # the texture matrix would transform texcoords: keep it identity
            GL.glActiveTexture(GL.GL_TEXTURE0 + unit)
            GL.glMatrixMode(GL.GL_TEXTURE)
            GL.glLoadIdentity()
        GL.glActiveTexture(GL.GL_TEXTURE0)
        GL.glMatrixMode(GL.GL_MODELVIEW)
        fp.glBindProgramARB(fp.GL_FRAGMENT_PROGRAM_ARB, program)
        for index, value in sorted(locals_.items()):
            x, y, z, w = (float(c) for c in value)
            fp.glProgramLocalParameter4fARB(fp.GL_FRAGMENT_PROGRAM_ARB, index, x, y, z, w)
        GL.glEnable(fp.GL_FRAGMENT_PROGRAM_ARB)
        coords = {}
        for unit, values in texcoords.items():
            v = np.asarray(values, dtype=np.float64).reshape(n, -1)
            full = np.zeros((n, 4), dtype=np.float32)
            full[:, 3] = 1.0
            full[:, :v.shape[1]] = v
            coords[unit] = full
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
        GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
        arrays = []  # client arrays must outlive the draw that reads them

        def bind_batch(start: int, stop: int) -> None:
            arrays[:] = [pixel_centres(stop - start, target.width, target.height)]
            GL.glVertexPointer(2, GL.GL_FLOAT, 0, arrays[0])
            for unit, full in coords.items():
                arrays.append(np.ascontiguousarray(full[start:stop]))
                GL.glClientActiveTexture(GL.GL_TEXTURE0 + unit)
                GL.glEnableClientState(GL.GL_TEXTURE_COORD_ARRAY)
                GL.glTexCoordPointer(4, GL.GL_FLOAT, 0, arrays[-1])

        return draw_points(GL, target, n, bind_batch)
    finally:
        for unit in texcoords:
            GL.glClientActiveTexture(GL.GL_TEXTURE0 + unit)
            GL.glDisableClientState(GL.GL_TEXTURE_COORD_ARRAY)
        GL.glClientActiveTexture(GL.GL_TEXTURE0)
        GL.glDisableClientState(GL.GL_VERTEX_ARRAY)
        GL.glDisable(fp.GL_FRAGMENT_PROGRAM_ARB)
        if names:
            GL.glDeleteTextures(names)
        fp.glDeleteProgramsARB(1, [program])
        target.close()


def render_arb(vertex_text: str, fragment_text: str, vertex_locals: Mapping[int, Sequence[float]],
               fragment_locals: Mapping[int, Sequence[float]], attributes: Mapping[int, np.ndarray],
               textures: Mapping[int, TextureData], triangles: np.ndarray, width: int, height: int) -> np.ndarray:
    """Both emitted ARB programs on indexed triangles, in Mesa's compatibility context:
    vertex.attrib[i] from `attributes` ((count, k) arrays), program.local[i] of each program from
    its locals (arb.fill_locals), texture[unit] from `textures`. Returns the (height, width, 4)
    colour target, row 0 at the bottom, pixels not covered left at 0."""
    ctx = mesa.context()
    GL, fp, vp = ctx.GL, ctx.fp, ctx.vp
    vertex_program, _ = mesa.assemble(vertex_text, "shader.vp")
    fragment_program, _ = mesa.assemble(fragment_text, "shader.fp")
    target = _Target(GL, width, height)
    names = []
    arrays = {unit: np.ascontiguousarray(a, dtype=np.float32) for unit, a in attributes.items()}
    try:
        GL.glClampColor(GL.GL_CLAMP_FRAGMENT_COLOR, GL.GL_FALSE)
        GL.glClampColor(GL.GL_CLAMP_READ_COLOR, GL.GL_FALSE)
        names = [upload_texture(GL, unit, tex) for unit, tex in sorted(textures.items())]
        GL.glActiveTexture(GL.GL_TEXTURE0)
        for kind, program, locals_ in ((vp.GL_VERTEX_PROGRAM_ARB, vertex_program, vertex_locals),
                                       (fp.GL_FRAGMENT_PROGRAM_ARB, fragment_program, fragment_locals)):
            fp.glBindProgramARB(kind, program)
            for index, value in sorted(locals_.items()):
                fp.glProgramLocalParameter4fARB(kind, index, *(float(c) for c in value))
            GL.glEnable(kind)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
        for index, data in arrays.items():  # generic attributes: vertex.attrib[index]
            GL.glVertexAttribPointer(index, data.shape[1], GL.GL_FLOAT, GL.GL_FALSE, 0, data)
            GL.glEnableVertexAttribArray(index)
        index = np.ascontiguousarray(triangles, dtype=np.uint32).reshape(-1)
        target.clear()
        GL.glDrawElements(GL.GL_TRIANGLES, index.size, GL.GL_UNSIGNED_INT, index)
        return target.read().reshape(height, width, 4)
    finally:
        for index in arrays:
            GL.glDisableVertexAttribArray(index)
        GL.glDisable(vp.GL_VERTEX_PROGRAM_ARB)
        GL.glDisable(fp.GL_FRAGMENT_PROGRAM_ARB)
        if names:
            GL.glDeleteTextures(names)
        fp.glDeleteProgramsARB(2, [vertex_program, fragment_program])
        target.close()


# ----- SPIR-V (HLSL through glslang), through GL_ARB_gl_spirv ------------------------------------------

# glslang's HLSL front end writes Vulkan SPIR-V with separate textures and samplers; GL's SPIR-V
# takes combined ones. Giving t<i> and s<i> the same binding i lets spirv-opt merge each pair into
# one sampled image on binding i (texture unit i); b<r> becomes uniform buffer binding r.
HLSL_GL_ARGS = ["-D", "-V", "--shift-texture-binding", "0", "--shift-sampler-binding", "0",
                "--shift-cbuffer-binding", "0"]


def compile_hlsl_for_gl(text: str, entry: str, stage: str, texture_count: int,
                        filename: str = "shader.hlsl") -> bytes:
    """SPIR-V of one HLSL entry point that Mesa's GL_ARB_gl_spirv takes."""
    spirv = compile_spirv(text, filename, [*HLSL_GL_ARGS, "-e", entry, "-S", stage])
    if texture_count:
        pairs = " ".join(f"0:{i}" for i in range(texture_count))
        spirv = spirv_tool("spirv-opt", spirv, [f"--convert-to-sampled-image={pairs}", "-o", "opt.spv"],
                           filename).stdout
    return spirv


def compile_glsl_spirv(text: str, filename: str) -> bytes:
    return compile_spirv(text, filename, ["-G"])


def passthrough_vertex_spirv_source(varyings: Sequence[dict]) -> str:
    """GLSL 450 for glslang -G: a point per sample, varyings to the locations the fragment reads."""
    lines = ["#version 450", "layout(location = 0) in vec2 so_pixel;"]
    for i, v in enumerate(varyings):
        t = _GLSL_TYPES[v["type"]]
        lines.append(f"layout(location = {i + 1}) in {t} so_in_{i};")
        lines.append(f"layout(location = {v['location']}) out {t} so_out_{i};")
    lines += ["void main()", "{", "    gl_Position = vec4(so_pixel, 0.0, 1.0);", "    gl_PointSize = 1.0;"]
    lines += [f"    so_out_{i} = so_in_{i};" for i in range(len(varyings))]
    lines += ["}", ""]
    return "\n".join(lines)


def _spirv_shader(GL, kind, spirv: bytes, entry: str, filename: str) -> int:
    from OpenGL.GL.ARB import gl_spirv

    shader = GL.glCreateShader(kind)
    GL.glShaderBinary(1, [shader], gl_spirv.GL_SHADER_BINARY_FORMAT_SPIR_V_ARB, spirv, len(spirv))
    gl_spirv.glSpecializeShaderARB(shader, entry.encode(), 0, None, None)
    if not GL.glGetShaderiv(shader, GL.GL_COMPILE_STATUS):
        log = GL.glGetShaderInfoLog(shader).decode(errors="replace")
        GL.glDeleteShader(shader)
        raise ValidationError(f"{filename}: Mesa's SPIR-V front end: {' '.join(log.split()) or 'rejected'}")
    return shader


def run_spirv_fragment(fragment_spirv: bytes, entry: str, varyings: Sequence[dict],
                       uniform_blocks: Mapping[int, bytes], textures: Mapping[int, TextureData],
                       inputs: Mapping[str, object], n: int, filename: str = "shader.hlsl") -> np.ndarray:
    """A SPIR-V fragment entry point on n samples through GL_ARB_gl_spirv: `varyings`
    [{"name", "type", "location"}], uniform buffers by binding, textures by unit. (n, 4) float64."""
    ctx = core_context()
    GL = ctx.GL
    vertex_spirv = compile_glsl_spirv(passthrough_vertex_spirv_source(varyings), "passthrough.vert")
    vs = _spirv_shader(GL, GL.GL_VERTEX_SHADER, vertex_spirv, "main", "passthrough.vert")
    fs = _spirv_shader(GL, GL.GL_FRAGMENT_SHADER, fragment_spirv, entry, filename)
    program = _link_shaders(GL, vs, fs, f"passthrough.vert + {filename}", "SPIR-V")
    target = points_target(GL, n)
    columns = [_per_sample(inputs[v["name"]], n, _SIZES[v["type"]]) for v in varyings]
    attributes = _SampleAttributes(GL, target, columns)
    names, ubos = [], []
    try:
        GL.glUseProgram(program)
        for binding, data in sorted(uniform_blocks.items()):
            ubo = GL.glGenBuffers(1)
            ubos.append(ubo)
            GL.glBindBuffer(GL.GL_UNIFORM_BUFFER, ubo)
            GL.glBufferData(GL.GL_UNIFORM_BUFFER, len(data), data, GL.GL_STATIC_DRAW)
            GL.glBindBufferBase(GL.GL_UNIFORM_BUFFER, binding, ubo)
        names = [upload_texture(GL, unit, tex) for unit, tex in sorted(textures.items())]
        GL.glActiveTexture(GL.GL_TEXTURE0)
        return draw_points(GL, target, n, attributes.bind)
    finally:
        attributes.close()
        for b in ubos:
            GL.glDeleteBuffers(1, [b])
        if names:
            GL.glDeleteTextures(names)
        GL.glUseProgram(0)
        GL.glDeleteProgram(program)
        target.close()
