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
dsl.interp.TextureData when the stage samples with a bias or an explicit level. Asked for the
discard mask (discard=True, for a stage that can discard), a run also attaches a stencil that
every fragment the shader keeps sets to 1, and returns which samples' pixels stayed 0.

`render_glsl` draws both emitted stages on triangles instead (the full pipeline), for the plane
test of tests/test_drivers.py.
"""
from __future__ import annotations

import ctypes
import functools
import os
import re

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

from typing import Mapping, Sequence

import numpy as np

from dsl.interp import TextureData

from . import mesa
from .common import (ToolMissing, ValidationError, compile_spirv, component_count, component_kind, spirv_tool,
                     texture_for, words_by_output)

POINTS_WIDTH = 512  # samples per row of the target; a draw holds POINTS_WIDTH * POINTS_HEIGHT samples
POINTS_HEIGHT = 256
_GLSL_TYPES = {"float": "float", "vec2": "vec2", "vec3": "vec3", "vec4": "vec4", "int": "int", "uint": "uint",
               **{f"{p}vec{k}": f"{p}vec{k}" for p in "iu" for k in (2, 3, 4)}}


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
    """An RGBA32F framebuffer object of width x height (with `attachments` colour targets), bound
    while alive. With `stencil`, an 8-bit stencil attachment too, cleared to 0 with every colour
    clear, into which each fragment that survives its shader writes 1 (stencil test always
    passing, REPLACE): `kept()` reads back exactly which pixels a fragment reached."""

    def __init__(self, GL, width: int, height: int, attachments: int = 1, stencil: bool = False):
        self.GL = GL
        self.width, self.height = width, height
        self.background = (0.0, 0.0, 0.0, 0.0)
        self.fbo = GL.glGenFramebuffers(1)
        self.colours = [GL.glGenRenderbuffers(1) for _ in range(attachments)]
        self.colour = self.colours[0]
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.fbo)
        for k, colour in enumerate(self.colours):
            GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, colour)
            GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_RGBA32F, width, height)
            GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0 + k, GL.GL_RENDERBUFFER, colour)
        if attachments > 1:
            GL.glDrawBuffers(attachments, [GL.GL_COLOR_ATTACHMENT0 + k for k in range(attachments)])
        self.stencil = GL.glGenRenderbuffers(1) if stencil else None
        if stencil:
            GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, self.stencil)
            GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_STENCIL_INDEX8, width, height)
            GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_STENCIL_ATTACHMENT, GL.GL_RENDERBUFFER,
                                         self.stencil)
        if GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER) != GL.GL_FRAMEBUFFER_COMPLETE:
            raise ValidationError("Mesa: the RGBA32F framebuffer" + (" with its stencil" if stencil else "")
                                  + " is incomplete")
        GL.glViewport(0, 0, width, height)
        GL.glDisable(GL.GL_DEPTH_TEST)
        GL.glDisable(GL.GL_BLEND)
        GL.glDisable(GL.GL_DITHER)
        if stencil:  # the depth test is off, so a fragment that reaches the tests takes the zpass op
            GL.glEnable(GL.GL_STENCIL_TEST)
            GL.glStencilFunc(GL.GL_ALWAYS, 1, 0xFF)
            GL.glStencilOp(GL.GL_KEEP, GL.GL_KEEP, GL.GL_REPLACE)
        else:
            GL.glDisable(GL.GL_STENCIL_TEST)

    def clear(self) -> None:
        GL = self.GL
        GL.glClearColor(*self.background)
        if self.stencil is None:
            GL.glClear(GL.GL_COLOR_BUFFER_BIT)
            return
        GL.glClearStencil(0)
        GL.glStencilMask(0xFF)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT | GL.GL_STENCIL_BUFFER_BIT)

    def kept(self) -> np.ndarray:
        """(height * width,) bool, row 0 first: the pixels a fragment was written to since the last
        clear (the stencil's 1s), as opposed to those whose fragment was discarded."""
        GL = self.GL
        GL.glFinish()
        GL.glPixelStorei(GL.GL_PACK_ALIGNMENT, 1)
        stencil = GL.glReadPixels(0, 0, self.width, self.height, GL.GL_STENCIL_INDEX, GL.GL_UNSIGNED_BYTE)
        return np.frombuffer(stencil, dtype=np.uint8).reshape(-1) != 0

    def read(self, attachment: int = 0) -> np.ndarray:
        """The target as (height * width, 4) float64, row 0 first (the bottom row in GL terms)."""
        GL = self.GL
        GL.glFinish()
        if len(self.colours) > 1:
            GL.glReadBuffer(GL.GL_COLOR_ATTACHMENT0 + attachment)
        pixels = GL.glReadPixels(0, 0, self.width, self.height, GL.GL_RGBA, GL.GL_FLOAT)
        return np.asarray(pixels, dtype=np.float64).reshape(-1, 4)

    def close(self) -> None:
        GL = self.GL
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
        GL.glDeleteFramebuffers(1, [self.fbo])
        GL.glDeleteRenderbuffers(len(self.colours), self.colours)
        if self.stencil is not None:  # the context is shared: the next draw tests no stencil
            GL.glDisable(GL.GL_STENCIL_TEST)
            GL.glDeleteRenderbuffers(1, [self.stencil])


def points_target(GL, n: int, attachments: int = 1, stencil: bool = False) -> _Target:
    """A target with a pixel for each of n samples, up to POINTS_WIDTH x POINTS_HEIGHT per draw."""
    return _Target(GL, POINTS_WIDTH, min(POINTS_HEIGHT, -(-n // POINTS_WIDTH)), attachments, stencil)


def draw_points(GL, target: _Target, n: int, bind_batch):
    """The n samples as 1-pixel points, as many per draw as the target has pixels;
    bind_batch(start, stop) binds one batch's vertex data. Returns the (n, 4) colours, or with
    several colour targets a (targets, n, 4) array; on a target with a stencil, (those colours,
    the (n,) bool mask of the samples whose fragment was discarded)."""
    count = len(target.colours)
    out = np.empty((count, n, 4))
    discarded = np.zeros(n, dtype=bool)
    for start, stop in batches(n, target.width * target.height):
        bind_batch(start, stop)
        target.clear()
        GL.glDrawArrays(GL.GL_POINTS, 0, stop - start)
        for k in range(count):
            out[k, start:stop] = target.read(k)[:stop - start]
        if target.stencil is not None:
            discarded[start:stop] = ~target.kept()[:stop - start]
    colours = out[0] if count == 1 else out
    return colours if target.stencil is None else (colours, discarded)


def outputs_by_name(outputs: Sequence[Mapping], images) -> dict[str, np.ndarray]:
    """{output name: (n, size)}: each colour output read from the target at its location."""
    return {o["name"]: images[o.get("location", i)][:, :component_count(o["type"])] for i, o in enumerate(outputs)}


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
        self.buffers += [_attribute_buffer(self.GL, i + 1, c[start:stop], c.dtype.kind in "iu")
                         for i, c in enumerate(self.columns)]

    def close(self) -> None:
        for i in range(len(self.columns) + 1):
            self.GL.glDisableVertexAttribArray(i)
        self._delete()


_GL_WRAP = {"repeat": "GL_REPEAT", "clamp": "GL_CLAMP_TO_EDGE", "mirror": "GL_MIRRORED_REPEAT",
            "border": "GL_CLAMP_TO_BORDER"}
_GL_TARGET = {"2d": "GL_TEXTURE_2D", "2d_shadow": "GL_TEXTURE_2D", "cube": "GL_TEXTURE_CUBE_MAP",
              "3d": "GL_TEXTURE_3D", "2d_array": "GL_TEXTURE_2D_ARRAY"}


def gl_filters(texture: TextureData) -> tuple[str, str]:
    """(min filter, mag filter) GL enum names for the texture's sampler state and levels."""
    state = texture.sampler
    texel = state.texel_filter.upper()
    mip = state.mipmap
    if mip == "auto":
        mip = "linear" if len(texture.levels) > 1 else None
    minify = f"GL_{texel}" if mip is None else f"GL_{texel}_MIPMAP_{mip.upper()}"
    return minify, f"GL_{texel}"


def upload_texture(GL, unit: int, texture: TextureData) -> int:
    """A texture on `unit` with the interpreter's sampling rules, its kind's target and its sampler
    state set as texture-object state (filters, wraps, border colour; a shadow texture is
    GL_DEPTH_COMPONENT32F from the red channel, compared LEQUAL); returns its name."""
    name = GL.glGenTextures(1)
    kind = texture.kind
    target = getattr(GL, _GL_TARGET[kind])
    GL.glActiveTexture(GL.GL_TEXTURE0 + unit)
    GL.glBindTexture(target, name)
    minify, magnify = gl_filters(texture)
    wrap = getattr(GL, _GL_WRAP[texture.sampler.wrap])
    GL.glTexParameteri(target, GL.GL_TEXTURE_MIN_FILTER, getattr(GL, minify))
    GL.glTexParameteri(target, GL.GL_TEXTURE_MAG_FILTER, getattr(GL, magnify))
    for axis in (GL.GL_TEXTURE_WRAP_S, GL.GL_TEXTURE_WRAP_T, GL.GL_TEXTURE_WRAP_R):
        GL.glTexParameteri(target, axis, wrap)
    GL.glTexParameterfv(target, GL.GL_TEXTURE_BORDER_COLOR, np.asarray(texture.sampler.border, dtype=np.float32))
    GL.glTexParameteri(target, GL.GL_TEXTURE_BASE_LEVEL, 0)
    GL.glTexParameteri(target, GL.GL_TEXTURE_MAX_LEVEL, len(texture.levels) - 1)
    if kind == "cube":  # the interpreter filters across face edges, as Vulkan always does
        GL.glEnable(GL.GL_TEXTURE_CUBE_MAP_SEAMLESS)
    if kind == "2d_shadow":
        GL.glTexParameteri(target, GL.GL_TEXTURE_COMPARE_MODE, GL.GL_COMPARE_REF_TO_TEXTURE)
        GL.glTexParameteri(target, GL.GL_TEXTURE_COMPARE_FUNC, GL.GL_LEQUAL)
    GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
    for level, texels in enumerate(texture.levels):
        data = np.ascontiguousarray(texels, dtype=np.float32)
        if kind == "2d_shadow":
            depth = np.ascontiguousarray(data[:, :, 0])
            GL.glTexImage2D(target, level, GL.GL_DEPTH_COMPONENT32F, data.shape[1], data.shape[0], 0,
                            GL.GL_DEPTH_COMPONENT, GL.GL_FLOAT, depth)
        elif kind == "cube":
            for face in range(6):
                GL.glTexImage2D(GL.GL_TEXTURE_CUBE_MAP_POSITIVE_X + face, level, GL.GL_RGBA32F, data.shape[2],
                                data.shape[1], 0, GL.GL_RGBA, GL.GL_FLOAT, np.ascontiguousarray(data[face]))
        elif kind in ("3d", "2d_array"):
            GL.glTexImage3D(target, level, GL.GL_RGBA32F, data.shape[2], data.shape[1], data.shape[0], 0,
                            GL.GL_RGBA, GL.GL_FLOAT, data)
        else:
            GL.glTexImage2D(target, level, GL.GL_RGBA32F, data.shape[1], data.shape[0], 0, GL.GL_RGBA,
                            GL.GL_FLOAT, data)
    return name


def _per_sample(values, n: int, size: int, kind: str = "float") -> np.ndarray:
    """(n, size) float32, or int32 / uint32 for an int or uint attribute (glVertexAttribIPointer)."""
    if kind in ("int", "uint"):
        ints = np.asarray(values).reshape(n, size).astype(np.int64)
        return np.ascontiguousarray(ints, dtype=np.int32 if kind == "int" else np.uint32)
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


def _link_shaders(GL, vs: int, fs: int | None, shown: str, kind: str, before_link=None) -> int:
    """A program of two compiled shaders (which it frees); ValidationError with Mesa's log."""
    program = GL.glCreateProgram()
    shaders = [vs] if fs is None else [vs, fs]  # a vertex stage alone: transform feedback
    for shader in shaders:
        GL.glAttachShader(program, shader)
    if before_link is not None:
        before_link(program)
    GL.glLinkProgram(program)
    for shader in shaders:
        GL.glDeleteShader(shader)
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
        flat = "flat " if component_kind(v["type"]) != "float" else ""  # an int varying is not interpolated
        lines.append(f"layout(location = {i + 1}) in {_GLSL_TYPES[v['type']]} so_in_{i};")
        lines.append(f"{flat}out {_GLSL_TYPES[v['type']]} {v['final_name']};")
    lines += ["void main()", "{", "    gl_Position = vec4(so_pixel, 0.0, 1.0);"]
    lines += [f"    {v['final_name']} = so_in_{i};" for i, v in enumerate(varyings)]
    lines += ["}", ""]
    return "\n".join(lines)


def set_uniforms(GL, program: int, declarations: Sequence[dict], values: Mapping[str, object],
                 filename: str) -> None:
    """glUniform* for each declared uniform, by its final name; matrices as the DSL stores them
    ([row][column] arrays, uploaded with transpose so GLSL's column-major M * v is the DSL's)."""
    for d in declarations:
        if "element" in d or "fields" in d or component_kind(d["type"]) != "float":
            _set_uniform(GL, program, d["final_name"], d, values[d["name"]], filename)
            continue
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


def _set_uniform(GL, program: int, gl_name: str, layout: Mapping, value, filename: str) -> None:
    """One uniform of any type by the names GL gives its parts: `lights[2].color`, element by
    element and field by field (`layout`: the reflection's entry, whose `element` and `fields`
    describe arrays and structs); ints with glUniform*i, uints with glUniform*ui, bools as ints."""
    if "element" in layout:
        for i in range(layout["length"]):
            _set_uniform(GL, program, f"{gl_name}[{i}]", layout["element"], value[i], filename)
        return
    if "fields" in layout:
        for position, f in enumerate(layout["fields"]):
            part = value[f["name"]] if isinstance(value, Mapping) else value[position]
            _set_uniform(GL, program, f"{gl_name}.{f.get('final_name', f['name'])}", f, part, filename)
        return
    location = GL.glGetUniformLocation(program, gl_name)
    if location < 0:
        return  # dropped by the compiler, unused
    t = layout["type"]
    kind, size = component_kind(t), component_count(t)
    if t in ("mat3", "mat4"):
        getattr(GL, f"glUniformMatrix{t[-1]}fv")(location, 1, GL.GL_TRUE, np.asarray(value, np.float32).reshape(-1))
    elif kind == "float":
        getattr(GL, f"glUniform{size}fv")(location, 1, np.asarray(value, np.float32).reshape(-1))
    elif kind == "uint":
        getattr(GL, f"glUniform{size}uiv")(location, 1, np.asarray(value).astype(np.int64).astype(np.uint32).reshape(-1))
    else:
        getattr(GL, f"glUniform{size}iv")(location, 1, np.asarray(value).astype(np.int64).astype(np.int32).reshape(-1))


def _textures(GL, program: int, declarations: Sequence[dict], values: Mapping[str, object],
              mipmapped: set[str]) -> list[int]:
    names = []
    for d in declarations:
        texture = texture_for(d, values[d["name"]], d["name"] in mipmapped)
        names.append(upload_texture(GL, d["unit"], texture))
        location = GL.glGetUniformLocation(program, d["final_name"])
        if location >= 0:
            GL.glUniform1i(location, d["unit"])
    GL.glActiveTexture(GL.GL_TEXTURE0)
    return names


def _attribute_buffer(GL, location: int, data: np.ndarray, integer: bool = False) -> int:
    """An attribute's buffer: floats, or (integer) int32/uint32 read as integers by glVertexAttribIPointer."""
    data = np.ascontiguousarray(data, dtype=data.dtype if integer else np.float32)
    buffer = GL.glGenBuffers(1)
    GL.glBindBuffer(GL.GL_ARRAY_BUFFER, buffer)
    GL.glBufferData(GL.GL_ARRAY_BUFFER, data.nbytes, data, GL.GL_STREAM_DRAW)
    GL.glEnableVertexAttribArray(location)
    if integer:
        kind = GL.GL_INT if data.dtype == np.int32 else GL.GL_UNSIGNED_INT
        GL.glVertexAttribIPointer(location, data.shape[1], kind, 0, ctypes.c_void_p(0))
    else:
        GL.glVertexAttribPointer(location, data.shape[1], GL.GL_FLOAT, GL.GL_FALSE, 0, ctypes.c_void_p(0))
    return buffer


def run_glsl_fragment(fragment_text: str, bindings: Mapping, inputs: Mapping[str, object], n: int,
                      mipmapped: set[str] = frozenset(), output: str = "color",
                      filename: str = "shader.frag", every_output: bool = False, discard: bool = False):
    """Run an emitted GLSL fragment shader on n samples: `inputs` are the stage's exact inputs
    (as dsl.interp.evaluate takes them), `bindings` its reflection. Returns (n, 4) float64 of
    the target at location 0; with every_output, {output name: (n, size)} of every render target.
    With discard, (that result, the (n,) bool mask of the samples the shader discarded), read
    from a stencil that every surviving fragment writes (_Target)."""
    ctx = core_context()
    GL = ctx.GL
    varyings = [d for d in bindings["inputs"] if d["role"] == "varying"]
    version = fragment_text.split("\n", 1)[0]  # an ES fragment shader links with an ES vertex shader only
    program = link(GL, passthrough_vertex_glsl(varyings, version), fragment_text,
                   filenames=("passthrough.vert", filename))
    colours = [o for o in bindings["outputs"] if o["role"] == "color"]
    target = points_target(GL, n, len(colours), discard)
    columns = [_per_sample(inputs[v["name"]], n, component_count(v["type"]), component_kind(v["type"]))
               for v in varyings]
    attributes = _SampleAttributes(GL, target, columns)
    textures = []
    try:
        GL.glUseProgram(program)
        set_uniforms(GL, program, bindings["uniforms"], inputs, filename)
        textures = _textures(GL, program, bindings["textures"], inputs, mipmapped)
        images = draw_points(GL, target, n, attributes.bind)
        images, discarded = images if discard else (images, None)
        if every_output:
            result = outputs_by_name(colours, images if len(colours) > 1 else [images])
        else:
            result = images if len(colours) == 1 else images[0]
        return (result, discarded) if discard else result
    finally:
        attributes.close()
        if textures:
            GL.glDeleteTextures(textures)
        GL.glUseProgram(0)
        GL.glDeleteProgram(program)
        target.close()


def run_glsl_vertex(vertex_text: str, bindings: Mapping, inputs: Mapping[str, object], n: int,
                    filename: str = "shader.vert", blocks: Mapping[int, bytes] = (),
                    mipmapped: set[str] = frozenset()) -> dict[str, np.ndarray]:
    """Run an emitted GLSL vertex shader on n vertices and capture every output with transform
    feedback (rasterization discarded): {output name: (n, size) float64}, the clip position under
    its IR name "position". `inputs` are the stage's exact inputs, `bindings` its reflection
    (attributes found by name, loose uniforms set by name, textures on their units); `blocks`
    fills uniform buffers by binding."""
    ctx = core_context()
    GL = ctx.GL
    outputs = list(bindings["outputs"])
    names = [o["final_name"].encode() for o in outputs]
    pointers = (ctypes.c_char_p * len(names))(*names)

    def capture(program: int) -> None:
        GL.glTransformFeedbackVaryings(program, len(names), ctypes.cast(pointers, ctypes.POINTER(ctypes.POINTER(
            GL.GLchar))), GL.GL_INTERLEAVED_ATTRIBS)

    program = _link_shaders(GL, _compile(GL, GL.GL_VERTEX_SHADER, vertex_text, filename), None, filename,
                            "GLSL (transform feedback)", capture)
    sizes = [component_count(o["type"]) for o in outputs]
    stride = sum(sizes)
    buffers, textures = [], []
    captured = GL.glGenBuffers(1)
    try:
        GL.glUseProgram(program)
        set_uniforms(GL, program, bindings["uniforms"], inputs, filename)
        textures = _textures(GL, program, bindings.get("textures", []), inputs, mipmapped)
        for binding, data in dict(blocks).items():
            block = GL.glGenBuffers(1)
            buffers.append(block)
            GL.glBindBuffer(GL.GL_UNIFORM_BUFFER, block)
            GL.glBufferData(GL.GL_UNIFORM_BUFFER, len(data), data, GL.GL_STATIC_DRAW)
            GL.glBindBufferBase(GL.GL_UNIFORM_BUFFER, binding, block)
        for d in bindings["inputs"]:
            location = GL.glGetAttribLocation(program, d["final_name"])
            if location >= 0:
                kind = component_kind(d["type"])
                column = _per_sample(inputs[d["name"]], n, component_count(d["type"]), kind)
                buffers.append(_attribute_buffer(GL, location, column, kind in ("int", "uint")))
        GL.glBindBuffer(GL.GL_TRANSFORM_FEEDBACK_BUFFER, captured)
        GL.glBufferData(GL.GL_TRANSFORM_FEEDBACK_BUFFER, n * stride * 4, None, GL.GL_STREAM_READ)
        GL.glBindBufferBase(GL.GL_TRANSFORM_FEEDBACK_BUFFER, 0, captured)
        GL.glEnable(GL.GL_RASTERIZER_DISCARD)
        GL.glBeginTransformFeedback(GL.GL_POINTS)
        GL.glDrawArrays(GL.GL_POINTS, 0, n)
        GL.glEndTransformFeedback()
        GL.glDisable(GL.GL_RASTERIZER_DISCARD)
        GL.glFinish()
        words = np.frombuffer(GL.glGetBufferSubData(GL.GL_TRANSFORM_FEEDBACK_BUFFER, 0, n * stride * 4),
                              dtype=np.uint32).reshape(n, stride)
    finally:
        GL.glDisable(GL.GL_RASTERIZER_DISCARD)
        for location in range(len(bindings["inputs"]) + 1):
            GL.glDisableVertexAttribArray(location)
        GL.glDeleteBuffers(len(buffers) + 1, [*buffers, captured])
        if textures:
            GL.glDeleteTextures(textures)
        GL.glUseProgram(0)
        GL.glDeleteProgram(program)
    return words_by_output(words, outputs)  # an int varying captures ints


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
            kind = component_kind(d["type"])
            column = _per_sample(attributes[d["name"]], count, component_count(d["type"]), kind)
            buffers.append(_attribute_buffer(GL, d["location"], column, kind in ("int", "uint")))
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
                     textures: Mapping[int, TextureData], n: int, filename: str = "shader.fp",
                     colours: int = 1, background: Sequence[float] = (0.0, 0.0, 0.0, 0.0), discard: bool = False):
    """An ARB fragment program on n samples, through backends/mesa.py's context and assembler:
    fragment.texcoord[unit] from `texcoords` ((n, k) arrays), program.local[i] from `locals_`,
    texture[unit] from `textures`. The points go in vertex arrays, batched, so 100,000 samples
    take a fraction of a second. Returns (n, 4) float64; a program writing `colours` > 1
    result.color[k] (ARB_draw_buffers) gives (colours, n, 4). A discarded sample keeps
    `background`; with discard, (those colours, the (n,) bool mask of the samples KIL killed),
    read from the target's stencil (the framebuffer object's: the context's own buffer has none)."""
    ctx = mesa.context()
    GL, fp = ctx.GL, ctx.fp
    program, _info = mesa.assemble(text, filename)
    target = points_target(GL, n, colours, discard)
    target.background = tuple(float(c) for c in background)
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


def run_arb_vertex(text: str, attributes: Mapping[int, np.ndarray], locals_: Mapping[int, Sequence[float]],
                   n: int, filename: str = "shader.vp") -> dict[str, np.ndarray]:
    """An ARB vertex program on n vertices, through backends/mesa.py's context: vertex.attrib[i]
    from `attributes` ((n, k) arrays), program.local[i] from `locals_`. Each vertex is drawn as a
    point on a pixel of its own: the program's result.position goes to a spare texcoord and a
    spare attribute places the point; a fragment program copies one result.texcoord[k] to the
    colour per draw. Returns {"result.position": (n, 4), "result.texcoord[k]": (n, 4), ...}."""
    ctx = mesa.context()
    GL, fp, vp = ctx.GL, ctx.fp, ctx.vp
    used = sorted({int(k) for k in re.findall(r"result\.texcoord\[(\d+)\]", text)})
    spare_coord = max(used, default=-1) + 1
    spare_attrib = max([*attributes, *map(int, re.findall(r"vertex\.attrib\[(\d+)\]", text))], default=-1) + 1
    head, body = text.split("\n", 1)
    body = body.replace("result.position", "so_clip_position")
    body = re.sub(r"^END$", f"MOV result.position, so_pixel;\nMOV result.texcoord[{spare_coord}], so_clip_position;"
                  f"\nEND", body, flags=re.M)
    captured = f"{head}\nTEMP so_clip_position;\nATTRIB so_pixel = vertex.attrib[{spare_attrib}];\n{body}"
    vertex_program, _ = mesa.assemble(captured, filename)
    outputs = {"result.position": spare_coord, **{f"result.texcoord[{k}]": k for k in used}}
    results: dict[str, np.ndarray] = {}
    for name, coord in outputs.items():
        copy, _ = mesa.assemble(f"!!ARBfp1.0\nMOV result.color, fragment.texcoord[{coord}];\nEND\n", "copy.fp")
        target = points_target(GL, n)
        arrays: list[np.ndarray] = []
        try:
            GL.glClampColor(GL.GL_CLAMP_FRAGMENT_COLOR, GL.GL_FALSE)
            GL.glClampColor(GL.GL_CLAMP_READ_COLOR, GL.GL_FALSE)
            GL.glPointSize(1.0)
            fp.glBindProgramARB(vp.GL_VERTEX_PROGRAM_ARB, vertex_program)
            for index, value in sorted(locals_.items()):
                fp.glProgramLocalParameter4fARB(vp.GL_VERTEX_PROGRAM_ARB, index, *(float(c) for c in value))
            fp.glBindProgramARB(fp.GL_FRAGMENT_PROGRAM_ARB, copy)
            GL.glEnable(vp.GL_VERTEX_PROGRAM_ARB)
            GL.glEnable(fp.GL_FRAGMENT_PROGRAM_ARB)
            GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)

            def bind_batch(start: int, stop: int) -> None:
                arrays[:] = [np.ascontiguousarray(np.hstack([pixel_centres(stop - start, target.width, target.height),
                                                             np.zeros((stop - start, 1), np.float32),
                                                             np.ones((stop - start, 1), np.float32)]))]
                GL.glVertexAttribPointer(spare_attrib, 4, GL.GL_FLOAT, GL.GL_FALSE, 0, arrays[0])
                GL.glEnableVertexAttribArray(spare_attrib)
                for index, data in attributes.items():
                    arrays.append(np.ascontiguousarray(np.asarray(data, dtype=np.float32).reshape(n, -1)[start:stop]))
                    GL.glVertexAttribPointer(index, arrays[-1].shape[1], GL.GL_FLOAT, GL.GL_FALSE, 0, arrays[-1])
                    GL.glEnableVertexAttribArray(index)

            results[name] = draw_points(GL, target, n, bind_batch)
        finally:
            for index in (spare_attrib, *attributes):
                GL.glDisableVertexAttribArray(index)
            GL.glDisable(vp.GL_VERTEX_PROGRAM_ARB)
            GL.glDisable(fp.GL_FRAGMENT_PROGRAM_ARB)
            fp.glDeleteProgramsARB(1, [copy])
            target.close()
    fp.glDeleteProgramsARB(1, [vertex_program])
    return results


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


@functools.lru_cache(maxsize=64)  # the same pass-through vertex stage serves every batch of a check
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
                       inputs: Mapping[str, object], n: int, filename: str = "shader.hlsl", discard: bool = False):
    """A SPIR-V fragment entry point on n samples through GL_ARB_gl_spirv: `varyings`
    [{"name", "type", "location"}], uniform buffers by binding, textures by unit. (n, 4) float64;
    with discard, (those colours, the (n,) bool mask of the discarded samples, from a stencil)."""
    ctx = core_context()
    GL = ctx.GL
    vertex_spirv = compile_glsl_spirv(passthrough_vertex_spirv_source(varyings), "passthrough.vert")
    vs = _spirv_shader(GL, GL.GL_VERTEX_SHADER, vertex_spirv, "main", "passthrough.vert")
    fs = _spirv_shader(GL, GL.GL_FRAGMENT_SHADER, fragment_spirv, entry, filename)
    program = _link_shaders(GL, vs, fs, f"passthrough.vert + {filename}", "SPIR-V")
    target = points_target(GL, n, stencil=discard)
    columns = [_per_sample(inputs[v["name"]], n, component_count(v["type"])) for v in varyings]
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


def takes_vulkan_spirv(bindings: Mapping) -> bool:
    """Can run_vulkan_spirv_fragment run this Vulkan GLSL stage? GL's SPIR-V samples combined
    image samplers only (a sampler2D at one binding, which is its texture unit), so a stage with
    separate textures and samplers (glsl_vk_separate) cannot run here."""
    return all(t.get("sampler_binding", t["binding"]) == t["binding"] for t in bindings["textures"])


def run_vulkan_spirv_fragment(spirv: bytes, bindings: Mapping, inputs: Mapping[str, object], n: int,
                              mipmapped: set[str] = frozenset(), filename: str = "shader.vk.frag",
                              discard: bool = False):
    """A Vulkan GLSL fragment stage's SPIR-V (glslangValidator -V) on n samples through
    GL_ARB_gl_spirv, for what wgpu cannot run (a border colour: WebGPU has none, GL has). Mesa
    takes the module as glslang wrote it for Vulkan: its set-0 bindings are GL's, a uniform
    block's binding its uniform buffer binding and a sampler's its texture unit. (n, 4) float64,
    or with discard (those colours, the (n,) bool mask of the discarded samples)."""
    from .common import block_layout, uniform_block_bytes

    if not takes_vulkan_spirv(bindings):
        raise ValueError(f"{filename}: separate textures and samplers: GL's SPIR-V takes combined ones only")
    blocks = {}
    for buffer in bindings.get("uniform_buffers", []):
        members = [(block_layout(u), u["offset"], inputs[u["name"]]) for u in bindings["uniforms"]
                   if u["binding"] == buffer["binding"]]
        blocks[buffer["binding"]] = uniform_block_bytes(members)
    textures = {t["binding"]: texture_for(t, inputs[t["name"]], t["name"] in mipmapped) for t in bindings["textures"]}
    varyings = [d for d in bindings["inputs"] if d["role"] == "varying"]
    return run_spirv_fragment(spirv, "main", varyings, blocks, textures, inputs, n, filename, discard=discard)


# ----- timing: programs linked once, drawn as one triangle covering the target ----------------------

# clip-space corners of one triangle that covers [-1, 1]^2: every pixel of the target is shaded
# once, with no diagonal seam along which two triangles would both shade a quad's pixels
FULLSCREEN_TRIANGLE = np.array([[-1.0, -1.0], [3.0, -1.0], [-1.0, 3.0]], dtype=np.float32)
TIMER = "GL_TIME_ELAPSED (ARB_timer_query)"
WALL_TIMER = "wall clock (perf_counter) around the draws and glFinish"
CPU_TIMER = ("CPU time of the process (CLOCK_PROCESS_CPUTIME_ID: every thread, the rasterizer's among them) "
             "around the draws and glFinish")
CONSTANT_GLSL = ("#version 330 core\n// shadeonce: the timing baseline, a constant colour\n"
                 "layout(location = 0) out vec4 color;\nvoid main()\n{\n    color = vec4(0.25, 0.5, 0.75, 1.0);\n}\n")
CONSTANT_ARB = "!!ARBfp1.0\n# shadeonce: the timing baseline, a constant colour\nMOV result.color, {0.25, 0.5, 0.75, 1.0};\nEND\n"
CONSTANT_SPIRV_SOURCE = ("#version 450\nlayout(location = 0) out vec4 color;\n"
                         "void main()\n{\n    color = vec4(0.25, 0.5, 0.75, 1.0);\n}\n")


def time_elapsed_ns(GL, draw, count: int) -> int:
    """Nanoseconds the driver spent on `count` calls of draw(), by one GL_TIME_ELAPSED query."""
    query = int(GL.glGenQueries(1)[0])
    try:
        GL.glBeginQuery(GL.GL_TIME_ELAPSED, query)
        for _ in range(count):
            draw()
        GL.glEndQuery(GL.GL_TIME_ELAPSED)
        elapsed = ctypes.c_uint64()
        GL.glGetQueryObjectui64v(query, GL.GL_QUERY_RESULT, ctypes.byref(elapsed))
        return int(elapsed.value)
    finally:
        GL.glDeleteQueries(1, [query])


def has_timer_query(GL) -> bool:
    count = GL.glGetIntegerv(GL.GL_NUM_EXTENSIONS)
    names = {GL.glGetStringi(GL.GL_EXTENSIONS, i).decode() for i in range(int(count))}
    return "GL_ARB_timer_query" in names


class TimedDraw:
    """A fragment program ready to draw over a width x height RGBA32F target: linked, uniforms
    set and textures uploaded once; `time(count)` is the driver's nanoseconds for `count` draws
    (one GPU timer query), `wall(count)` the same by the wall clock, `image()` one draw read
    back, to check it."""

    def __init__(self, context, width: int, height: int):
        self.context, self.GL = context, context.GL
        self.width, self.height = width, height
        self.textures: list[tuple[int, int]] = []  # (unit, texture name)
        self.buffers: list[int] = []
        self.context.make_current()
        self.target = _Target(self.GL, width, height)

    def activate(self) -> None:
        GL = self.GL
        self.context.make_current()
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, self.target.fbo)
        GL.glViewport(0, 0, self.width, self.height)
        for unit, name in self.textures:
            GL.glActiveTexture(GL.GL_TEXTURE0 + unit)
            GL.glBindTexture(GL.GL_TEXTURE_2D, name)
        GL.glActiveTexture(GL.GL_TEXTURE0)

    def draw(self) -> None:
        self.GL.glDrawArrays(self.GL.GL_TRIANGLES, 0, 3)

    def time(self, count: int) -> int:
        self.activate()
        return time_elapsed_ns(self.GL, self.draw, count)

    def wall(self, count: int, clock=None) -> int:
        """Nanoseconds by the wall clock (or `clock`) around `count` draws and the glFinish that
        waits for them."""
        import time

        clock = clock or time.perf_counter_ns
        self.activate()
        self.GL.glFinish()
        start = clock()
        for _ in range(count):
            self.draw()
        self.GL.glFinish()
        return clock() - start

    def cpu(self, count: int) -> int:
        """The process's CPU nanoseconds (all its threads, the driver's rasterizer threads among
        them) for `count` draws: what a CPU driver spends, less the time others held the CPU."""
        import time

        return self.wall(count, time.process_time_ns)

    def image(self) -> np.ndarray:
        self.activate()
        self.target.clear()
        self.draw()
        return self.target.read().reshape(self.height, self.width, 4)

    def close(self) -> None:
        self.context.make_current()
        if self.textures:
            self.GL.glDeleteTextures([name for _unit, name in self.textures])
        for b in self.buffers:
            self.GL.glDeleteBuffers(1, [b])
        self.target.close()


class _CoreDraw(TimedDraw):
    """A core-profile program with its own vertex array object: the triangle's corners at
    attribute 0 and each varying's three corner values at attributes 1, 2, ..."""

    def __init__(self, program: int, corners: Sequence[np.ndarray], width: int, height: int, context=None):
        super().__init__(context or core_context(), width, height)
        GL = self.GL
        self.program = program
        self.vao = GL.glGenVertexArrays(1)
        GL.glBindVertexArray(self.vao)
        self.buffers = [_attribute_buffer(GL, i, c) for i, c in enumerate([FULLSCREEN_TRIANGLE, *corners])]
        GL.glUseProgram(program)

    def activate(self) -> None:
        super().activate()
        self.GL.glBindVertexArray(self.vao)
        self.GL.glUseProgram(self.program)

    def close(self) -> None:
        super().close()
        GL = self.GL
        GL.glUseProgram(0)
        GL.glBindVertexArray(self.context.vao)
        GL.glDeleteVertexArrays(1, [self.vao])
        GL.glDeleteProgram(self.program)


def timed_glsl(fragment_text: str, bindings: Mapping, inputs: Mapping[str, object], width: int, height: int,
               mipmapped: set[str] = frozenset(), filename: str = "shader.frag", context=None) -> TimedDraw:
    """An emitted GLSL fragment shader over the whole target; each varying of `inputs` holds its
    values at the triangle's three corners ((3, k) arrays), interpolated across it. `context`:
    a core context (gl_context's choice; default the OSMesa one)."""
    context = context or core_context()
    context.make_current()
    GL = context.GL
    varyings = [d for d in bindings["inputs"] if d["role"] == "varying"]
    program = link(GL, passthrough_vertex_glsl(varyings), fragment_text, filenames=("passthrough.vert", filename))
    corners = [_per_sample(inputs[v["name"]], 3, component_count(v["type"])) for v in varyings]
    draw = _CoreDraw(program, corners, width, height, context)
    set_uniforms(GL, program, bindings["uniforms"], inputs, filename)
    draw.textures = [(d["unit"], name) for d, name in
                     zip(bindings["textures"], _textures(GL, program, bindings["textures"], inputs, mipmapped))]
    return draw


def timed_glsl_constant(width: int, height: int, context=None) -> TimedDraw:
    """The timing baseline: a constant colour over the whole target, in the same pipeline."""
    return timed_glsl(CONSTANT_GLSL, {"inputs": [], "uniforms": [], "textures": []}, {}, width, height,
                      filename="constant.frag", context=context)


def timed_spirv(fragment_spirv: bytes, entry: str, varyings: Sequence[dict], uniform_blocks: Mapping[int, bytes],
                textures: Mapping[int, TextureData], inputs: Mapping[str, object], width: int, height: int,
                filename: str = "shader.hlsl", context=None) -> TimedDraw:
    """A SPIR-V fragment entry point (HLSL through glslang) over the whole target, through
    GL_ARB_gl_spirv; varyings as in timed_glsl, uniform buffers by binding, textures by unit."""
    context = context or core_context()
    context.make_current()
    GL = context.GL
    vertex_spirv = compile_glsl_spirv(passthrough_vertex_spirv_source(varyings), "passthrough.vert")
    vs = _spirv_shader(GL, GL.GL_VERTEX_SHADER, vertex_spirv, "main", "passthrough.vert")
    fs = _spirv_shader(GL, GL.GL_FRAGMENT_SHADER, fragment_spirv, entry, filename)
    program = _link_shaders(GL, vs, fs, f"passthrough.vert + {filename}", "SPIR-V")
    corners = [_per_sample(inputs[v["name"]], 3, component_count(v["type"])) for v in varyings]
    draw = _SpirvDraw(program, corners, width, height, context)
    for binding, data in sorted(uniform_blocks.items()):
        ubo = GL.glGenBuffers(1)
        GL.glBindBuffer(GL.GL_UNIFORM_BUFFER, ubo)
        GL.glBufferData(GL.GL_UNIFORM_BUFFER, len(data), data, GL.GL_STATIC_DRAW)
        draw.buffers.append(ubo)
        draw.blocks.append((binding, ubo))
    draw.textures = [(unit, upload_texture(GL, unit, tex)) for unit, tex in sorted(textures.items())]
    GL.glActiveTexture(GL.GL_TEXTURE0)
    return draw


class _SpirvDraw(_CoreDraw):
    def __init__(self, *args):
        super().__init__(*args)
        self.blocks: list[tuple[int, int]] = []

    def activate(self) -> None:
        super().activate()
        for binding, ubo in self.blocks:
            self.GL.glBindBufferBase(self.GL.GL_UNIFORM_BUFFER, binding, ubo)


def timed_spirv_constant(width: int, height: int, context=None) -> TimedDraw:
    spirv = compile_glsl_spirv(CONSTANT_SPIRV_SOURCE, "constant.frag")
    return timed_spirv(spirv, "main", [], {}, {}, {}, width, height, "constant.frag", context)


class _ArbDraw(TimedDraw):
    """An ARB fragment program in Mesa's compatibility context; the fixed-function vertex stage
    hands each texcoord set's corner values on (identity matrices), interpolated across."""

    def __init__(self, text: str, texcoords: Mapping[int, np.ndarray], locals_: Mapping[int, Sequence[float]],
                 textures: Mapping[int, TextureData], width: int, height: int, filename: str):
        ctx = mesa.context()
        super().__init__(ctx, width, height)
        GL, fp = self.GL, ctx.fp
        self.fp = fp
        self.program, _info = mesa.assemble(text, filename)
        fp.glBindProgramARB(fp.GL_FRAGMENT_PROGRAM_ARB, self.program)
        for index, value in sorted(locals_.items()):
            fp.glProgramLocalParameter4fARB(fp.GL_FRAGMENT_PROGRAM_ARB, index, *(float(c) for c in value))
        self.textures = [(unit, upload_texture(GL, unit, tex)) for unit, tex in sorted(textures.items())]
        GL.glActiveTexture(GL.GL_TEXTURE0)
        self.coords = {}
        for unit, values in texcoords.items():
            v = np.asarray(values, dtype=np.float64).reshape(3, -1)
            full = np.zeros((3, 4), dtype=np.float32)
            full[:, 3] = 1.0
            full[:, :v.shape[1]] = v
            self.coords[unit] = full

    def activate(self) -> None:
        super().activate()
        GL, fp = self.GL, self.fp
        GL.glClampColor(GL.GL_CLAMP_FRAGMENT_COLOR, GL.GL_FALSE)
        GL.glClampColor(GL.GL_CLAMP_READ_COLOR, GL.GL_FALSE)
        for unit in range(8):  # the texture matrix would transform texcoords: keep it identity
            GL.glActiveTexture(GL.GL_TEXTURE0 + unit)
            GL.glMatrixMode(GL.GL_TEXTURE)
            GL.glLoadIdentity()
            GL.glClientActiveTexture(GL.GL_TEXTURE0 + unit)
            GL.glDisableClientState(GL.GL_TEXTURE_COORD_ARRAY)
        GL.glActiveTexture(GL.GL_TEXTURE0)
        for matrix in (GL.GL_PROJECTION, GL.GL_MODELVIEW):
            GL.glMatrixMode(matrix)
            GL.glLoadIdentity()
        fp.glBindProgramARB(fp.GL_FRAGMENT_PROGRAM_ARB, self.program)
        GL.glEnable(fp.GL_FRAGMENT_PROGRAM_ARB)
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, 0)
        GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
        GL.glVertexPointer(2, GL.GL_FLOAT, 0, FULLSCREEN_TRIANGLE)
        for unit, full in self.coords.items():
            GL.glClientActiveTexture(GL.GL_TEXTURE0 + unit)
            GL.glEnableClientState(GL.GL_TEXTURE_COORD_ARRAY)
            GL.glTexCoordPointer(4, GL.GL_FLOAT, 0, full)
        GL.glClientActiveTexture(GL.GL_TEXTURE0)

    def close(self) -> None:
        GL = self.GL
        self.context.make_current()
        GL.glDisable(self.fp.GL_FRAGMENT_PROGRAM_ARB)
        self.fp.glDeleteProgramsARB(1, [self.program])
        super().close()


def timed_arb(text: str, texcoords: Mapping[int, np.ndarray], locals_: Mapping[int, Sequence[float]],
              textures: Mapping[int, TextureData], width: int, height: int, filename: str = "shader.fp") -> TimedDraw:
    """An emitted ARB fragment program over the whole target: fragment.texcoord[unit] from the
    corner values of `texcoords` ((3, k) arrays), program.local[i] from `locals_`."""
    return _ArbDraw(text, texcoords, locals_, textures, width, height, filename)


def timed_arb_constant(width: int, height: int) -> TimedDraw:
    return _ArbDraw(CONSTANT_ARB, {}, {}, {}, width, height, "constant.fp")


# ----- a core context on an EGL device: a GPU's when there is one ------------------------------------

_EGL_SOFTWARE = "EGL_MESA_device_software"
_EGL_CONTEXTS: dict = {}


def _egl():
    """libEGL and the device-enumeration entry points, or None where they are missing."""
    try:
        lib = ctypes.CDLL("libEGL.so.1")
    except OSError:
        return None
    lib.eglGetProcAddress.restype = ctypes.c_void_p
    lib.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    EGLint = ctypes.c_int32

    def proc(name, restype, *args):
        address = lib.eglGetProcAddress(name.encode())
        return ctypes.CFUNCTYPE(restype, *args)(address) if address else None

    query_devices = proc("eglQueryDevicesEXT", ctypes.c_uint, EGLint, ctypes.POINTER(ctypes.c_void_p),
                         ctypes.POINTER(EGLint))
    query_string = proc("eglQueryDeviceStringEXT", ctypes.c_char_p, ctypes.c_void_p, EGLint)
    display = proc("eglGetPlatformDisplayEXT", ctypes.c_void_p, ctypes.c_uint, ctypes.c_void_p,
                   ctypes.POINTER(EGLint))
    if not (query_devices and query_string and display):
        return None
    return lib, query_devices, query_string, display


def egl_devices() -> list[dict]:
    """The EGL devices, as common.choose_device takes them: Mesa's software device is the CPU,
    any other (a DRM device) a GPU. Empty where libEGL has no device enumeration."""
    found = _egl()
    if found is None:
        return []
    _lib, query_devices, query_string, _display = found
    devices = (ctypes.c_void_p * 16)()
    count = ctypes.c_int32()
    if not query_devices(16, devices, ctypes.byref(count)):
        return []
    out = []
    for i in range(count.value):
        extensions = (query_string(devices[i], 0x3055) or b"").decode()  # EGL_EXTENSIONS
        software = _EGL_SOFTWARE in extensions.split()
        node = query_string(devices[i], 0x3377) if "EGL_EXT_device_drm" in extensions else None  # DRM_DEVICE_FILE
        name = "EGL software device (llvmpipe)" if software else f"EGL device {(node or b'?').decode()}"
        out.append({"name": name, "kind": "cpu" if software else "gpu", "api": "EGL", "index": i})
    return out


class EglContext:
    """A 3.3 core-profile context on EGL device `index`, surfaceless (every draw goes to its own
    FBO). PyOpenGL's GL entry points reach it as they reach the OSMesa context: both are Mesa's,
    dispatched through its shared table to the current context. Only this creation differs from
    CoreContext; the timing code is the same."""

    def __init__(self, index: int):
        found = _egl()
        if found is None:
            raise ToolMissing("libEGL with EGL_EXT_device_enumeration is missing (Debian libegl-mesa0)")
        lib, query_devices, _query_string, display = found
        EGLint = ctypes.c_int32
        devices = (ctypes.c_void_p * 16)()
        count = EGLint()
        query_devices(16, devices, ctypes.byref(count))
        self.lib = lib
        self.display = ctypes.c_void_p(display(0x313F, devices[index], None))  # EGL_PLATFORM_DEVICE_EXT
        lib.eglInitialize.argtypes = [ctypes.c_void_p, ctypes.POINTER(EGLint), ctypes.POINTER(EGLint)]
        if not lib.eglInitialize(self.display, None, None) or not lib.eglBindAPI(0x30A2):  # EGL_OPENGL_API
            raise ToolMissing(f"EGL device {index}: eglInitialize or eglBindAPI(EGL_OPENGL_API) failed")
        config, found_configs = ctypes.c_void_p(), EGLint()
        lib.eglChooseConfig.argtypes = [ctypes.c_void_p, ctypes.POINTER(EGLint), ctypes.POINTER(ctypes.c_void_p),
                                        EGLint, ctypes.POINTER(EGLint)]
        lib.eglChooseConfig(self.display, (EGLint * 3)(0x3040, 0x0008, 0x3038), ctypes.byref(config), 1,
                            ctypes.byref(found_configs))  # EGL_RENDERABLE_TYPE: EGL_OPENGL_BIT
        lib.eglCreateContext.restype = ctypes.c_void_p
        lib.eglCreateContext.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.POINTER(EGLint)]
        # EGL_CONTEXT_MAJOR_VERSION 3, MINOR 3, PROFILE_MASK core
        self.ctx = ctypes.c_void_p(lib.eglCreateContext(self.display, config if found_configs.value else None, None,
                                                        (EGLint * 7)(0x3098, 3, 0x30FB, 3, 0x30FD, 1, 0x3038)))
        if not self.ctx.value:
            raise ToolMissing(f"EGL device {index}: no 3.3 core context")
        lib.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
        GL, _arrays, _osmesa, _fp, _vp = mesa._load()
        self.GL = GL
        self.make_current()
        self.vao = GL.glGenVertexArrays(1)
        GL.glBindVertexArray(self.vao)
        self.renderer = GL.glGetString(GL.GL_RENDERER).decode()

    def make_current(self) -> None:
        if not self.lib.eglMakeCurrent(self.display, None, None, self.ctx):
            raise ToolMissing("eglMakeCurrent failed for the EGL device context")


def gl_devices() -> list[dict]:
    """Where core GL can run: OSMesa (llvmpipe) first, then the EGL devices."""
    return [{"name": "OSMesa (llvmpipe)", "kind": "cpu", "api": "OSMesa", "index": None}] + egl_devices()


def gl_context(device: dict):
    """The core context on one of gl_devices(): OSMesa's, or one made once per EGL device."""
    if device["index"] is None:
        return core_context()
    if device["index"] not in _EGL_CONTEXTS:
        core_context()  # PyOpenGL resolves the ARB program functions under OSMesa first (core_context)
        _EGL_CONTEXTS[device["index"]] = EglContext(device["index"])
    context = _EGL_CONTEXTS[device["index"]]
    context.make_current()
    return context
