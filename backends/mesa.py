"""Mesa's own ARB assembler and rasterizer, through OSMesa and PyOpenGL.

Assembles `!!ARBvp1.0` / `!!ARBfp1.0` text with glProgramStringARB (an error comes back as Mesa's
message with its position turned into a line number), reads the counts Mesa reports with
glGetProgramivARB, and the native limits. Running programs is backends/run_gl.py's
(run_arb_fragment), which uses this module's context and assembler.

PYOPENGL_PLATFORM must be "osmesa" before PyOpenGL is first imported; this module sets it
when nothing else has chosen a platform, and refuses loudly if another platform was chosen.
"""
from __future__ import annotations

import os
import re

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

from dataclasses import dataclass
from typing import Mapping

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


_NATIVE_LIMITS: dict[str, dict[str, int]] = {}


def native_limits(kind: str) -> dict[str, int]:
    """The running Mesa's GL_MAX_PROGRAM_NATIVE_* limits for "vertex" or "fragment" programs,
    queried once per process."""
    if kind not in _NATIVE_LIMITS:
        _NATIVE_LIMITS[kind] = _query_native_limits(kind)
    return dict(_NATIVE_LIMITS[kind])


def _query_native_limits(kind: str) -> dict[str, int]:
    ctx = context()
    target = ctx.fp.GL_FRAGMENT_PROGRAM_ARB if kind == "fragment" else ctx.vp.GL_VERTEX_PROGRAM_ARB
    limits = _query(ctx, target, _LIMIT_NAMES)
    if kind == "fragment":
        limits.update(_query(ctx, target, _FRAGMENT_LIMIT_NAMES))
    return limits

