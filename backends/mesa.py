"""Mesa's own ARB assembler and rasterizer, through OSMesa and PyOpenGL.

Assembles `!!ARBvp1.0` / `!!ARBfp1.0` text with glProgramStringARB (an error comes back as Mesa's
message with its position turned into a line number), reads the counts Mesa reports with
glGetProgramivARB, and runs a fragment program: one point per sample, each pixel of a tiny
RGBA32F framebuffer, with that sample's fragment.texcoord[i] values, program.local values set
and textures uploaded as GL_RGBA32F with GL_LINEAR filtering and GL_REPEAT wrapping.

PYOPENGL_PLATFORM must be "osmesa" before PyOpenGL is first imported; this module sets it
when nothing else has chosen a platform, and refuses loudly if another platform was chosen.
"""
from __future__ import annotations

import os
import re

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from .common import ToolMissing, ValidationError

_GL = None  # the loaded modules, after the first successful context


def _load():
    global _GL
    if _GL is not None:
        return _GL
    if os.environ.get("PYOPENGL_PLATFORM") != "osmesa":
        raise ToolMissing(f"PYOPENGL_PLATFORM is {os.environ.get('PYOPENGL_PLATFORM')!r}; Mesa's ARB assembler "
                          f"is reached through OSMesa: set PYOPENGL_PLATFORM=osmesa before PyOpenGL is imported")
    try:
        from OpenGL import GL, arrays, osmesa
        from OpenGL.GL.ARB import fragment_program as fp
        from OpenGL.GL.ARB import vertex_program as vp
    except Exception as err:  # the library itself is missing: say which package installs it
        raise ToolMissing(f"OSMesa through PyOpenGL is unavailable ({err}); the setup installs Debian libosmesa6 "
                          f"and PyPI PyOpenGL") from None
    _GL = (GL, arrays, osmesa, fp, vp)
    return _GL


class MesaContext:
    """One OSMesa compatibility-profile context, current while in use; ARB programs need it."""

    def __init__(self, width: int = 64, height: int = 64):
        GL, arrays, osmesa, fp, vp = _load()
        self.GL, self.osmesa, self.fp, self.vp = GL, osmesa, fp, vp
        self.ctx = osmesa.OSMesaCreateContextExt(osmesa.OSMESA_RGBA, 24, 0, 0, None)
        if not self.ctx:
            raise ToolMissing("OSMesaCreateContextExt failed: Mesa's libOSMesa (Debian libosmesa6) did not start")
        self.width, self.height = width, height
        self._buffer = arrays.GLfloatArray.zeros((height, width, 4))
        if not osmesa.OSMesaMakeCurrent(self.ctx, self._buffer, GL.GL_FLOAT, width, height):
            raise ToolMissing("OSMesaMakeCurrent failed")

    def make_current(self) -> None:
        self.osmesa.OSMesaMakeCurrent(self.ctx, self._buffer, self.GL.GL_FLOAT, self.width, self.height)

    def close(self) -> None:
        if self.ctx:
            self.osmesa.OSMesaDestroyContext(self.ctx)
            self.ctx = None


_SHARED: MesaContext | None = None


def context() -> MesaContext:
    """The process's shared OSMesa context, made current."""
    global _SHARED
    if _SHARED is None:
        _SHARED = MesaContext()
    _SHARED.make_current()
    return _SHARED


def _target(ctx: MesaContext, text: str):
    head = text.lstrip().split("\n", 1)[0].strip()
    if head == "!!ARBfp1.0":
        return ctx.fp.GL_FRAGMENT_PROGRAM_ARB
    if head == "!!ARBvp1.0":
        return ctx.vp.GL_VERTEX_PROGRAM_ARB
    raise ValidationError(f"an ARB program starts with !!ARBvp1.0 or !!ARBfp1.0, this one with {head!r}")


def error_line(text: str, position: int) -> int:
    """The 1-based line of a byte offset into the program text."""
    return text.encode()[:max(position, 0)].count(b"\n") + 1


@dataclass
class ProgramInfo:
    """What Mesa reports about an assembled program (GL_PROGRAM_*_ARB); `limits` are the
    GL_MAX_PROGRAM_NATIVE_* values of the running Mesa for the same program kind."""

    kind: str  # "vertex" or "fragment"
    counts: dict[str, int]
    limits: dict[str, int]


_COUNT_NAMES = {
    "instructions": "GL_PROGRAM_INSTRUCTIONS_ARB",
    "native_instructions": "GL_PROGRAM_NATIVE_INSTRUCTIONS_ARB",
    "temporaries": "GL_PROGRAM_TEMPORARIES_ARB",
    "native_temporaries": "GL_PROGRAM_NATIVE_TEMPORARIES_ARB",
    "parameters": "GL_PROGRAM_PARAMETERS_ARB",
    "native_parameters": "GL_PROGRAM_NATIVE_PARAMETERS_ARB",
    "attributes": "GL_PROGRAM_ATTRIBS_ARB",
    "native_attributes": "GL_PROGRAM_NATIVE_ATTRIBS_ARB",
}
_FRAGMENT_COUNT_NAMES = {
    "alu": "GL_PROGRAM_ALU_INSTRUCTIONS_ARB",
    "tex": "GL_PROGRAM_TEX_INSTRUCTIONS_ARB",
    "indirections": "GL_PROGRAM_TEX_INDIRECTIONS_ARB",
}
_LIMIT_NAMES = {
    "instructions": "GL_MAX_PROGRAM_NATIVE_INSTRUCTIONS_ARB",
    "temporaries": "GL_MAX_PROGRAM_NATIVE_TEMPORARIES_ARB",
    "parameters": "GL_MAX_PROGRAM_NATIVE_PARAMETERS_ARB",
    "attributes": "GL_MAX_PROGRAM_NATIVE_ATTRIBS_ARB",
}
_FRAGMENT_LIMIT_NAMES = {
    "alu": "GL_MAX_PROGRAM_NATIVE_ALU_INSTRUCTIONS_ARB",
    "tex": "GL_MAX_PROGRAM_NATIVE_TEX_INSTRUCTIONS_ARB",
    "indirections": "GL_MAX_PROGRAM_NATIVE_TEX_INDIRECTIONS_ARB",
}


def _enum(ctx: MesaContext, name: str):
    for module in (ctx.fp, ctx.vp, ctx.GL):
        if hasattr(module, name):
            return getattr(module, name)
    raise AttributeError(name)


def _query(ctx: MesaContext, target, names: Mapping[str, str]) -> dict[str, int]:
    return {key: int(ctx.fp.glGetProgramivARB(target, _enum(ctx, name))) for key, name in names.items()}


def assemble(text: str, filename: str = "<arb>") -> tuple[int, ProgramInfo]:
    """Load the program into Mesa; ValidationError names the file, line and Mesa's message."""
    ctx = context()
    GL, fp = ctx.GL, ctx.fp
    target = _target(ctx, text)
    kind = "fragment" if target == fp.GL_FRAGMENT_PROGRAM_ARB else "vertex"
    program = int(fp.glGenProgramsARB(1))
    fp.glBindProgramARB(target, program)
    source = text.encode()
    while GL.glGetError():
        pass
    try:
        fp.glProgramStringARB(target, fp.GL_PROGRAM_FORMAT_ASCII_ARB, len(source), source)
    except GL.GLError:
        pass  # the error position and string say what went wrong
    position = int(GL.glGetIntegerv(fp.GL_PROGRAM_ERROR_POSITION_ARB))
    if position != -1:
        message = (GL.glGetString(fp.GL_PROGRAM_ERROR_STRING_ARB) or b"").decode(errors="replace").strip()
        fp.glDeleteProgramsARB(1, [program])
        said = re.match(r"line (\d+), char \d+: (?:error: )?(.*)", message)
        # Mesa's own line is exact; its byte position points at the token before the mistake
        line = int(said.group(1)) if said else error_line(text, position)
        message = said.group(2) if said else message
        shown = text.split("\n")[line - 1].strip() if line - 1 < len(text.split("\n")) else ""
        raise ValidationError(f"{filename}:{line}: Mesa's ARB assembler: {message} (at: {shown!r})")
    counts = _query(ctx, target, _COUNT_NAMES)
    limits = _query(ctx, target, _LIMIT_NAMES)
    if kind == "fragment":
        counts.update(_query(ctx, target, _FRAGMENT_COUNT_NAMES))
        limits.update(_query(ctx, target, _FRAGMENT_LIMIT_NAMES))
    return program, ProgramInfo(kind, counts, limits)


def program_info(text: str, filename: str = "<arb>") -> ProgramInfo:
    """Assemble, read Mesa's counts, and free the program."""
    program, info = assemble(text, filename)
    context().fp.glDeleteProgramsARB(1, [program])
    return info


def native_limits(kind: str) -> dict[str, int]:
    """The running Mesa's GL_MAX_PROGRAM_NATIVE_* limits for "vertex" or "fragment" programs."""
    ctx = context()
    target = ctx.fp.GL_FRAGMENT_PROGRAM_ARB if kind == "fragment" else ctx.vp.GL_VERTEX_PROGRAM_ARB
    limits = _query(ctx, target, _LIMIT_NAMES)
    if kind == "fragment":
        limits.update(_query(ctx, target, _FRAGMENT_LIMIT_NAMES))
    return limits


def run_fragment(text: str, texcoords: Mapping[int, np.ndarray], locals_: Mapping[int, Sequence[float]],
                 textures: Mapping[int, np.ndarray], filename: str = "<arb>") -> np.ndarray:
    """Run an ARB fragment program on N samples; returns result.color as an (N, 4) float array.

    texcoords: unit -> (N, k) values of fragment.texcoord[unit]; locals_: index -> 4 floats of
    program.local[index]; textures: unit -> (H, W, 4) texels (row i is v = (i + 0.5) / H).
    """
    ctx = context()
    GL, fp = ctx.GL, ctx.fp
    n = max((len(np.asarray(v)) for v in texcoords.values()), default=1)
    width = min(n, 64)
    height = -(-n // width)
    program, _info = assemble(text, filename)
    fbo = GL.glGenFramebuffers(1)
    colour = GL.glGenRenderbuffers(1)
    names = []
    try:
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, fbo)
        GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, colour)
        GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_RGBA32F, width, height)
        GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, colour)
        if GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER) != GL.GL_FRAMEBUFFER_COMPLETE:
            raise ValidationError("Mesa: the RGBA32F framebuffer is incomplete")
        GL.glViewport(0, 0, width, height)
        GL.glClampColor(GL.GL_CLAMP_FRAGMENT_COLOR, GL.GL_FALSE)
        GL.glClampColor(GL.GL_CLAMP_READ_COLOR, GL.GL_FALSE)
        GL.glDisable(GL.GL_DEPTH_TEST)
        GL.glDisable(GL.GL_BLEND)
        GL.glDisable(GL.GL_DITHER)
        GL.glClearColor(0, 0, 0, 0)
        GL.glClear(GL.GL_COLOR_BUFFER_BIT)
        GL.glMatrixMode(GL.GL_PROJECTION)
        GL.glLoadIdentity()
        GL.glMatrixMode(GL.GL_MODELVIEW)
        GL.glLoadIdentity()
        for unit, texels in sorted(textures.items()):
            texels = np.ascontiguousarray(texels, dtype=np.float32)
            name = GL.glGenTextures(1)
            names.append(name)
            GL.glActiveTexture(GL.GL_TEXTURE0 + unit)
            GL.glBindTexture(GL.GL_TEXTURE_2D, name)
            GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR)
            GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAG_FILTER, GL.GL_LINEAR)
            GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_WRAP_S, GL.GL_REPEAT)
            GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_WRAP_T, GL.GL_REPEAT)
            GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA32F, texels.shape[1], texels.shape[0], 0, GL.GL_RGBA,
                            GL.GL_FLOAT, texels)
        GL.glActiveTexture(GL.GL_TEXTURE0)
        fp.glBindProgramARB(fp.GL_FRAGMENT_PROGRAM_ARB, program)
        for index, value in sorted(locals_.items()):
            x, y, z, w = (float(c) for c in value)
            fp.glProgramLocalParameter4fARB(fp.GL_FRAGMENT_PROGRAM_ARB, index, x, y, z, w)
        GL.glEnable(fp.GL_FRAGMENT_PROGRAM_ARB)
        coords = {unit: np.asarray(v, dtype=np.float64).reshape(n, -1) for unit, v in texcoords.items()}
        GL.glBegin(GL.GL_POINTS)
        for i in range(n):
            for unit, values in coords.items():
                row = list(values[i]) + [0.0] * (4 - values.shape[1])
                if values.shape[1] < 4:
                    row[3] = 1.0
                GL.glMultiTexCoord4f(GL.GL_TEXTURE0 + unit, *row[:4])
            px, py = i % width, i // width
            GL.glVertex2f((px + 0.5) / width * 2 - 1, (py + 0.5) / height * 2 - 1)
        GL.glEnd()
        GL.glFinish()
        pixels = GL.glReadPixels(0, 0, width, height, GL.GL_RGBA, GL.GL_FLOAT)
        out = np.asarray(pixels, dtype=np.float64).reshape(height, width, 4).reshape(-1, 4)[:n]
        return out
    finally:
        GL.glDisable(fp.GL_FRAGMENT_PROGRAM_ARB)
        GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
        GL.glDeleteFramebuffers(1, [fbo])
        GL.glDeleteRenderbuffers(1, [colour])
        if names:
            GL.glDeleteTextures(names)
        fp.glDeleteProgramsARB(1, [program])
