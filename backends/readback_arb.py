"""Read emitted ARB assembly back: parse it with lark and run it with NumPy, sample by sample.

This runs the text that was written, not the IR it came from, so a wrong swizzle, write mask,
packed component or register reuse shows up as a numeric difference. Instructions follow the
ARB_vertex_program / ARB_fragment_program specs: RSQ and LG2 take the absolute value of their
operand, RCP/RSQ/EX2/LG2/POW/SIN/COS are scalar and replicate, CMP picks by `src0 < 0`, LRP is
`t * a + (1 - t) * b`, and _SAT clamps the result to [0, 1]. Parsing also counts the program
(instructions without END, ALU, texture, temporaries) as a second source for the backend's counts.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Mapping

import numpy as np
from lark import Lark, Token, Tree

from dsl.interp import TextureData

_GRAMMARS = Path(__file__).resolve().parent / "grammars"
_SWIZZLE = re.compile(r"^([xyzw]{1,4}|[rgba]{1,4})$")
_SCALAR_OPS = {"RCP", "RSQ", "EX2", "LG2", "POW", "SIN", "COS"}
TEXTURE_OPS = {"TEX", "TXB", "TXP", "KIL"}


class ArbReadError(ValueError):
    """The text does not parse, or uses something the reader does not know: names the line."""


@lru_cache(maxsize=1)
def parser() -> Lark:
    return Lark.open(str(_GRAMMARS / "arb.lark"), parser="lalr", propagate_positions=True)


@dataclass
class Operand:
    name: str  # a declared name, a binding ("fragment.texcoord[1]") or "" for a literal
    swizzle: tuple[int, ...] = (0, 1, 2, 3)
    negate: bool = False
    literal: tuple[float, ...] | None = None


@dataclass
class Instruction:
    opcode: str
    saturate: bool
    dst: str
    mask: tuple[int, ...]
    srcs: list[Operand]
    texture: int | None
    line: int


@dataclass
class ArbProgram:
    kind: str  # "fragment" or "vertex"
    instructions: list[Instruction]
    temps: list[str]
    aliases: dict[str, str] = field(default_factory=dict)
    bindings: dict[str, str] = field(default_factory=dict)  # ATTRIB / OUTPUT / PARAM name -> binding
    params: dict[str, list] = field(default_factory=dict)  # PARAM name -> list of binding or literal entries

    @property
    def counts(self) -> dict[str, int]:
        tex = sum(1 for i in self.instructions if i.opcode in TEXTURE_OPS)
        alu = len(self.instructions) - tex
        return {"total": alu + tex, "alu": alu, "tex": tex, "temporaries": len(self.temps)}


def _components(letters: str) -> tuple[int, ...]:
    table = "xyzw" if letters[0] in "xyzw" else "rgba"
    idx = tuple(table.index(c) for c in letters)
    return idx if len(idx) > 1 else idx * 4


def _split_ref(tree: Tree) -> tuple[str, str | None]:
    """`R0.xyz` -> ("R0", "xyz"); `program.local[2].x` -> ("program.local[2]", "x")."""
    parts: list[str] = []
    for child in tree.children:
        if isinstance(child, Token) and child.type == "NAME":
            parts.append("." + str(child))
        elif isinstance(child, Token) and child.type == "INT":
            parts.append(f"[{child}]")
    text = "".join(parts)[1:]
    head, dot, last = text.rpartition(".")
    if dot and _SWIZZLE.match(last) and not last.startswith("["):
        return head, last
    return text, None


def _literal(tree: Tree) -> tuple[float, ...]:
    values = []
    for signed in tree.children:
        toks = signed.children
        value = float(toks[-1])
        values.append(-value if len(toks) == 2 else value)
    if len(values) == 1:
        return (values[0],) * 4
    return tuple(values + [0.0, 0.0, 0.0, 1.0][len(values):])


def parse(text: str, filename: str = "<arb>") -> ArbProgram:
    try:
        tree = parser().parse(text)
    except Exception as err:  # lark's errors carry line and column
        line = getattr(err, "line", "?")
        raise ArbReadError(f"{filename}:{line}: cannot read ARB assembly: {str(err).splitlines()[0]}") from None
    header = tree.children[0]
    program = ArbProgram("fragment" if "fp" in str(header) else "vertex", [], [])
    for stmt in tree.children[1:]:
        kind = stmt.data
        if kind == "temp":
            program.temps.extend(str(t) for t in stmt.children)
        elif kind in ("attrib", "output"):
            program.bindings[str(stmt.children[0])] = _split_ref(stmt.children[1])[0]
        elif kind == "alias":
            program.aliases[str(stmt.children[0])] = str(stmt.children[1])
        elif kind == "param":
            value = stmt.children[1]
            program.params[str(stmt.children[0])] = [_literal(value) if value.data == "vector"
                                                     else _split_ref(value)[0]]
        elif kind == "param_array":
            name = str(stmt.children[0])
            items = [c for c in stmt.children[1:] if isinstance(c, Tree)]
            program.params[name] = [_literal(v) if v.data == "vector" else _split_ref(v)[0] for v in items]
        elif kind == "instruction":
            program.instructions.append(_instruction(stmt, filename))
        elif kind in ("option", "address"):
            continue
    return program


def _instruction(stmt: Tree, filename: str) -> Instruction:
    opcode_tok = stmt.children[0]
    opcode = str(opcode_tok)
    saturate = opcode.endswith("_SAT")
    base = opcode[:-4] if saturate else opcode
    dst_name, mask = _split_ref(stmt.children[1])
    srcs: list[Operand] = []
    target = None
    for child in stmt.children[2:]:
        if isinstance(child, Token) and child.type == "TARGET":
            target = str(child)
            continue
        negate = any(isinstance(c, Token) and c.type == "NEG" for c in child.children)
        body = [c for c in child.children if isinstance(c, Tree)][0]
        if body.data == "vector":
            srcs.append(Operand("", negate=negate, literal=_literal(body)))
        else:
            name, swz = _split_ref(body)
            srcs.append(Operand(name, _components(swz) if swz else (0, 1, 2, 3), negate))
    texture = None
    if base in ("TEX", "TXB", "TXP"):
        tex_ref = srcs.pop()
        m = re.fullmatch(r"texture\[(\d+)\]", tex_ref.name)
        if not m or target != "2D":
            raise ArbReadError(f"{filename}:{opcode_tok.line}: {base} needs texture[i], 2D")
        texture = int(m.group(1))
    mask_idx = tuple("xyzw".index(c) if c in "xyzw" else "rgba".index(c) for c in mask) if mask else (0, 1, 2, 3)
    return Instruction(base, saturate, dst_name, mask_idx, srcs, texture, opcode_tok.line)


# ----- running -----------------------------------------------------------------------------

def run(program: ArbProgram, bindings: Mapping[str, object], n: int, dtype=np.float32) -> dict[str, np.ndarray]:
    """Execute on n samples. `bindings` maps binding strings to values: "fragment.texcoord[0]" or
    "vertex.attrib[0]" -> (n, 4), "program.local[3]" / "program.env[0]" -> (4,), "texture[0]" ->
    TextureData (or an (H, W, 4) array). Returns every written result binding -> (n, 4)."""
    regs: dict[str, np.ndarray] = {}

    def resolve(name: str) -> str:
        while name in program.aliases:
            name = program.aliases[name]
        return name

    def binding_value(binding: str) -> np.ndarray:
        if binding not in bindings:
            raise ArbReadError(f"the program reads {binding}, which was not given")
        value = np.asarray(bindings[binding], dtype=dtype)
        return np.broadcast_to(value, (n, 4))

    def read(op: Operand) -> np.ndarray:
        if op.literal is not None:
            value = np.broadcast_to(np.asarray(op.literal, dtype=dtype), (n, 4))
        else:
            name = resolve(op.name)
            if name in regs:
                value = regs[name]
            elif name in program.params:
                entries = program.params[name]
                entry = entries[0]
                value = (np.broadcast_to(np.asarray(entry, dtype=dtype), (n, 4)) if isinstance(entry, tuple)
                         else binding_value(entry))
            elif name in program.bindings:
                value = binding_value(program.bindings[name])
            else:
                m = re.fullmatch(r"(\w+)\[(\d+)\]", name)
                if m and m.group(1) in program.params:
                    entry = program.params[m.group(1)][int(m.group(2))]
                    value = (np.broadcast_to(np.asarray(entry, dtype=dtype), (n, 4)) if isinstance(entry, tuple)
                             else binding_value(entry))
                elif name in program.temps:
                    value = np.zeros((n, 4), dtype=dtype)  # reading an unwritten temporary
                else:
                    value = binding_value(name)
        value = value[:, list(op.swizzle)]
        return -value if op.negate else value

    def texture(unit: int) -> TextureData:
        tex = bindings.get(f"texture[{unit}]")
        if tex is None:
            raise ArbReadError(f"the program samples texture[{unit}], which was not given")
        return tex if isinstance(tex, TextureData) else TextureData(f"texture[{unit}]", np.asarray(tex), False)

    results: dict[str, np.ndarray] = {}
    with np.errstate(all="ignore"):
        for ins in program.instructions:
            s = [read(o) for o in ins.srcs]
            value = _execute(ins, s, texture, n, dtype)
            if ins.saturate:
                value = np.clip(value, 0, 1)
            dst = resolve(ins.dst)
            target = program.bindings.get(dst, dst)
            store = regs if dst in program.temps else results
            key = dst if dst in program.temps else target
            old = store.get(key)
            if old is None:
                old = np.zeros((n, 4), dtype=dtype)
            new = old.copy()
            new[:, list(ins.mask)] = value.astype(dtype)[:, list(ins.mask)]
            store[key] = new
    return results


def _scalar(x: np.ndarray) -> np.ndarray:
    return x[:, :1]


def _execute(ins: Instruction, s: list[np.ndarray], texture, n: int, dtype) -> np.ndarray:
    op = ins.opcode
    rep = lambda x: np.repeat(x, 4, axis=1)  # noqa: E731 - scalar results replicate
    if op == "MOV": return s[0]
    if op == "ABS": return np.abs(s[0])
    if op == "ADD": return s[0] + s[1]
    if op == "SUB": return s[0] - s[1]
    if op == "MUL": return s[0] * s[1]
    if op == "MAD": return s[0] * s[1] + s[2]
    if op == "MIN": return np.minimum(s[0], s[1])
    if op == "MAX": return np.maximum(s[0], s[1])
    if op == "SGE": return (s[0] >= s[1]).astype(dtype)
    if op == "SLT": return (s[0] < s[1]).astype(dtype)
    if op == "CMP": return np.where(s[0] < 0, s[1], s[2])
    if op == "LRP": return s[0] * s[1] + (1 - s[0]) * s[2]
    if op == "FLR": return np.floor(s[0])
    if op == "FRC": return s[0] - np.floor(s[0])
    if op == "DP3": return rep(np.sum(s[0][:, :3] * s[1][:, :3], axis=1, keepdims=True))
    if op == "DP4": return rep(np.sum(s[0] * s[1], axis=1, keepdims=True))
    if op == "DPH": return rep(np.sum(s[0][:, :3] * s[1][:, :3], axis=1, keepdims=True) + s[1][:, 3:4])
    if op == "XPD":
        a, b = s[0], s[1]
        out = np.zeros_like(a)
        out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
        out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
        out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        return out
    if op == "RCP": return rep(1 / _scalar(s[0]))
    if op == "RSQ": return rep(1 / np.sqrt(np.abs(_scalar(s[0]))))
    if op == "EX2": return rep(np.exp2(_scalar(s[0])))
    if op == "LG2": return rep(np.log2(np.abs(_scalar(s[0]))))
    if op == "POW": return rep(np.power(_scalar(s[0]), _scalar(s[1])))
    if op == "SIN": return rep(np.sin(_scalar(s[0])))
    if op == "COS": return rep(np.cos(_scalar(s[0])))
    if op == "SCS":
        out = np.zeros((n, 4), dtype=dtype)
        out[:, 0], out[:, 1] = np.cos(s[0][:, 0]), np.sin(s[0][:, 0])
        return out
    if op in ("TEX", "TXB", "TXP"):
        tex = texture(ins.texture)
        coord = s[0].astype(np.float64)
        u, v = coord[:, 0], coord[:, 1]
        if op == "TXP":
            u, v = u / coord[:, 3], v / coord[:, 3]
        if op == "TXB":
            raise ArbReadError(f"line {ins.line}: TXB needs the level of detail of a 2x2 quad, which "
                               f"the text reader does not model; check TXB programs on the driver")
        rows = tex.bilinear(0, u, v) if len(tex.levels) == 1 else _level0_error(ins)
        return rows.astype(dtype)
    raise ArbReadError(f"line {ins.line}: the reader does not run {op}")


def _level0_error(ins: Instruction):
    raise ArbReadError(f"line {ins.line}: plain TEX of a mipmapped texture depends on the 2x2 quad's level of detail")
