"""Read emitted ARB assembly back: parse it with lark and run it with NumPy, sample by sample.

This runs the text that was written, not the IR it came from, so a wrong swizzle, write mask,
packed component or register reuse shows up as a numeric difference. Instructions follow the
ARB_vertex_program / ARB_fragment_program specs: RSQ and LG2 take the absolute value of their
operand, RCP/RSQ/EX2/LG2/POW/SIN/COS read .x of their operands and replicate, CMP picks by
`src0 < 0`, LRP is `t * a + (1 - t) * b`, and _SAT clamps the result to [0, 1]. Where an
instruction means a DSL op, the op row's NumPy function computes it (the table `ARB_OPS`), so
the reader and the interpreter share their semantics.

What the spec leaves undefined reads as NaN, so that using it shows: a temporary's component
before it is written, a component of fragment.texcoord[i] the vertex stage does not write, a
program.local component the reflection lists as unused, and an output component no instruction
writes. Vertex attributes fill missing components with (0, 0, 0, 1), as GL does.

`evaluate` feeds a program its IR inputs through the ARB backend's reflection (fragment.texcoord[i],
vertex.attrib[i], program.local[i] with packed scalars and host-set constants, texture[i]).
Parsing also counts the program (instructions without END, ALU, texture, temporaries).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from lark import Lark, Token, Tree
from lark.exceptions import LarkError

from dsl.interp import DTYPES, Context, TextureData
from dsl.ops import OPS
from dsl.types import BY_NAME

from .arb import local_values as arb_local_values
from .common import texture_for

_GRAMMARS = Path(__file__).resolve().parent / "grammars"
_SWIZZLE = re.compile(r"^([xyzw]{1,4}|[rgba]{1,4})$")
TEXTURE_OPS = {"TEX", "TXB", "TXP", "KIL"}
# a texture instruction's target -> the kind of texture it samples (GL: a texture of another kind is an error)
TARGET_KINDS = {"2D": "2d", "CUBE": "cube", "3D": "3d", "SHADOW2D": "2d_shadow"}
# ARB instructions that are exactly one DSL op applied per component (vector) or to .x, replicated (scalar)
ARB_OPS = {"ADD": "add", "SUB": "sub", "MUL": "mul", "MIN": "min", "MAX": "max", "ABS": "abs", "FLR": "floor",
           "FRC": "fract", "RCP": "rcp", "EX2": "exp2", "POW": "pow", "SIN": "sin", "COS": "cos", "XPD": "cross"}
SCALAR_OPS = {"RCP", "RSQ", "EX2", "LG2", "POW", "SIN", "COS"}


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
    target: str = "2D"  # TEX/TXB/TXP: 2D, CUBE, 3D or SHADOW2D (ARB_fragment_program_shadow)


@dataclass
class ArbProgram:
    kind: str  # "fragment" or "vertex"
    instructions: list[Instruction]
    temps: list[str]
    aliases: dict[str, str] = field(default_factory=dict)
    bindings: dict[str, str] = field(default_factory=dict)  # ATTRIB / OUTPUT name -> binding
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
    """`R0.xyz` -> ("R0", "xyz"); `program.local[2].x` -> ("program.local[2]", "x");
    `program.local[0..3]` -> ("program.local[0..3]", None)."""
    parts: list[str] = []
    for child in tree.children:
        if isinstance(child, Token) and child.type == "NAME":
            parts.append("." + str(child))
        elif isinstance(child, Tree) and child.data == "index":
            parts.append(f"[{child.children[0]}]")
        elif isinstance(child, Tree) and child.data == "span":
            parts.append(f"[{child.children[0]}..{child.children[1]}]")
        elif isinstance(child, Tree) and child.data == "relative":
            register, component, *offset = (str(c) for c in child.children)
            shift = int(offset[1]) * (-1 if offset[0] == "-" else 1) if offset else 0
            parts.append(f"[{register}.{component}{shift:+d}]")
    text = "".join(parts)[1:]
    head, dot, last = text.rpartition(".")
    if dot and _SWIZZLE.match(last) and not head.endswith("."):
        return head, last
    return text, None


def _entries(ref: str) -> list[str]:
    """A PARAM array entry: one binding, or a span of consecutive ones."""
    m = re.fullmatch(r"(.*)\[(\d+)\.\.(\d+)\]", ref)
    if m is None:
        return [ref]
    return [f"{m.group(1)}[{i}]" for i in range(int(m.group(2)), int(m.group(3)) + 1)]


def _literal(tree: Tree) -> tuple[float, ...]:
    values = []
    for signed in tree.children:
        toks = signed.children
        value = float(toks[-1])
        values.append(-value if len(toks) == 2 else value)
    if len(values) == 1:
        return (values[0],) * 4
    return tuple(values + [0.0, 0.0, 0.0, 1.0][len(values):])


@lru_cache(maxsize=256)
def parse(text: str, filename: str = "<arb>") -> ArbProgram:
    try:
        tree = parser().parse(text)
    except LarkError as err:  # lark's errors carry line and column
        line = getattr(err, "line", "?")
        raise ArbReadError(f"{filename}:{line}: cannot read ARB assembly: {str(err).strip().splitlines()[0]}") from None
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
            declared = [c for c in stmt.children[1:] if isinstance(c, Token) and c.type == "INT"]
            items = []
            for v in (c for c in stmt.children[1:] if isinstance(c, Tree)):
                items.extend([_literal(v)] if v.data == "vector" else _entries(_split_ref(v)[0]))
            if declared and int(declared[0]) != len(items):
                raise ArbReadError(f"{filename}:{stmt.meta.line}: PARAM {name}[{declared[0]}] lists {len(items)} entries")
            program.params[name] = items
        elif kind == "instruction":
            program.instructions.append(_instruction(stmt, filename))
    return program


def _instruction(stmt: Tree, filename: str) -> Instruction:
    opcode_tok = stmt.children[0]
    opcode = str(opcode_tok)
    saturate = opcode.endswith("_SAT")
    base = opcode[:-4] if saturate else opcode
    operands = stmt.children[1:]
    if base == "KIL":
        dst_name, mask = "", None
    else:
        first = operands[0]
        body = [c for c in first.children if isinstance(c, Tree)][0]
        if body.data != "ref" or any(isinstance(c, Token) and c.type == "NEG" for c in first.children):
            raise ArbReadError(f"{filename}:{opcode_tok.line}: {base} writes a register, not a negated or literal "
                               f"operand")
        dst_name, mask = _split_ref(body)
        operands = operands[1:]
    srcs: list[Operand] = []
    target = None
    for child in operands:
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
        if not m or target not in TARGET_KINDS:
            raise ArbReadError(f"{filename}:{opcode_tok.line}: {base} needs texture[i] and a target of "
                               f"{', '.join(TARGET_KINDS)}")
        texture = int(m.group(1))
    mask_idx = tuple("xyzw".index(c) if c in "xyzw" else "rgba".index(c) for c in mask) if mask else (0, 1, 2, 3)
    return Instruction(base, saturate, dst_name, mask_idx, srcs, texture, opcode_tok.line, target or "2D")


# ----- running -----------------------------------------------------------------------------

def mipmapped_units(program: ArbProgram) -> set[int]:
    """Texture units sampled with a bias: they get mip chains, as the interpreter gives them."""
    return {i.texture for i in program.instructions if i.opcode == "TXB"}


def run(program: ArbProgram, bindings: Mapping[str, object], n: int, dtype=np.float32,
        filename: str = "<arb>") -> dict[str, np.ndarray]:
    """Execute on n samples. `bindings` maps binding strings to values: "fragment.texcoord[0]" or
    "vertex.attrib[0]" -> (n, 4), "program.local[3]" / "program.env[0]" -> (4,), "texture[0]" ->
    TextureData (or an (H, W, 4) array). Returns every written result binding -> (n, 4), NaN
    where no instruction wrote."""
    regs: dict[str, np.ndarray] = {}
    address: dict[str, np.ndarray] = {}  # ADDRESS registers (A0.x) -> per-sample integers
    ctx = Context(dtype, n)
    undefined = np.full((n, 4), np.nan, dtype=dtype)

    def where(ins: Instruction) -> str:
        return f"{filename}:{ins.line}"

    def resolve(name: str) -> str:
        while name in program.aliases:
            name = program.aliases[name]
        return name

    def binding_value(binding: str, ins: Instruction) -> np.ndarray:
        if binding not in bindings:
            raise ArbReadError(f"{where(ins)}: the program reads {binding}, which was not given")
        value = np.asarray(bindings[binding], dtype=dtype)
        return np.broadcast_to(value, (n, 4))

    def entry_value(entry, ins) -> np.ndarray:
        if isinstance(entry, tuple):
            return np.broadcast_to(np.asarray(entry, dtype=dtype), (n, 4))
        return binding_value(entry, ins)

    def read(op: Operand, ins: Instruction) -> np.ndarray:
        if op.literal is not None:
            value = np.broadcast_to(np.asarray(op.literal, dtype=dtype), (n, 4))
        else:
            name = resolve(op.name)
            m = re.fullmatch(r"(\w+)\[(\d+)\]", name)
            rel = re.fullmatch(r"(\w+)\[(\w+)\.x([+-]\d+)\]", name)
            if rel and rel.group(1) in program.params:
                value = relative(rel.group(1), rel.group(2), int(rel.group(3)), ins)
            elif name in regs:
                value = regs[name]
            elif name in program.temps:
                value = undefined  # read before any write: undefined by the spec
            elif name in program.params:
                value = entry_value(program.params[name][0], ins)
            elif name in program.bindings:
                value = binding_value(program.bindings[name], ins)
            elif m and m.group(1) in program.params:
                entries = program.params[m.group(1)]
                if int(m.group(2)) >= len(entries):
                    raise ArbReadError(f"{where(ins)}: {name} is past the end of PARAM {m.group(1)}[{len(entries)}]")
                value = entry_value(entries[int(m.group(2))], ins)
            else:
                value = binding_value(name, ins)
        value = value[:, list(op.swizzle)]
        return -value if op.negate else value

    def relative(array: str, register: str, offset: int, ins: Instruction) -> np.ndarray:
        """array[A0.x + offset] per sample; outside the array the spec leaves it undefined: NaN."""
        if register not in address:
            raise ArbReadError(f"{where(ins)}: {array}[{register}.x{offset:+d}] before any ARL loads {register}")
        entries = program.params[array]
        stacked = np.stack([np.broadcast_to(entry_value(e, ins), (n, 4)) for e in entries] + [undefined])
        index = address[register] + offset
        index = np.where((index >= 0) & (index < len(entries)), index, len(entries)).astype(np.int64)
        return stacked[index, np.arange(n)]

    def texture(unit: int, ins: Instruction) -> TextureData:
        tex = bindings.get(f"texture[{unit}]")
        if tex is None:
            raise ArbReadError(f"{where(ins)}: the program samples texture[{unit}], which was not given")
        return tex if isinstance(tex, TextureData) else TextureData(f"texture[{unit}]", np.asarray(tex),
                                                                    unit in mipmapped_units(program))

    results: dict[str, np.ndarray] = {}
    killed = np.zeros(n, dtype=bool)
    with np.errstate(all="ignore"):
        for ins in program.instructions:
            s = [read(o, ins) for o in ins.srcs]
            if ins.opcode == "KIL":  # the sample dies where any component is negative
                killed |= (s[0] < 0).any(axis=1)
                results["KIL"] = killed[:, None].copy()
                continue
            if ins.opcode == "ARL":  # A0.x = floor(src.x), an integer per sample
                address[resolve(ins.dst)] = np.floor(s[0][:, 0].astype(np.float64))
                continue
            value = _execute(ins, s, lambda unit: texture(unit, ins), ctx, dtype, where(ins))
            if ins.saturate:
                value = np.minimum(np.maximum(value, 0), 1)
            dst = resolve(ins.dst)
            if dst in program.temps:
                store, key = regs, dst
            elif dst.startswith("result.") or program.bindings.get(dst, "").startswith("result."):
                store, key = results, program.bindings.get(dst, dst)
            else:
                raise ArbReadError(f"{where(ins)}: {ins.opcode} writes {dst}, which is neither a TEMP nor a result")
            new = store.get(key, undefined).copy()
            new[:, list(ins.mask)] = value.astype(dtype)[:, list(ins.mask)]
            store[key] = new
    return results


def _row(op: str, ctx, *operands: np.ndarray) -> np.ndarray:
    """An elementwise op row on whole (n, 4) operands: one 'component' holding all four."""
    return OPS[op].numpy(ctx, None, *[(x,) for x in operands])[0]


def _columns(x: np.ndarray, k: int) -> tuple:
    return tuple(x[:, i] for i in range(k))


def _replicate(x: np.ndarray) -> np.ndarray:
    return np.repeat(x.reshape(-1, 1), 4, axis=1)


def _execute(ins: Instruction, s: list[np.ndarray], texture, ctx: Context, dtype, where: str) -> np.ndarray:
    op = ins.opcode
    if op == "MOV":
        return s[0]
    if op in SCALAR_OPS:
        x = [v[:, :1] for v in s]
        if op == "RSQ":  # the spec's RSQ and LG2 read |x|
            return _replicate(_row("rsqrt", ctx, np.abs(x[0])))
        if op == "LG2":
            return _replicate(_row("log2", ctx, np.abs(x[0])))
        return _replicate(_row(ARB_OPS[op], ctx, *x))
    if op == "XPD":
        out = np.full_like(s[0], np.nan)
        for i, c in enumerate(OPS["cross"].numpy(ctx, None, _columns(s[0], 3), _columns(s[1], 3))):
            out[:, i] = c
        return out
    if op in ARB_OPS:
        return _row(ARB_OPS[op], ctx, *s)
    if op == "MAD":
        return _row("add", ctx, _row("mul", ctx, s[0], s[1]), s[2])
    if op == "SGE":  # s0 >= s1 is step(s1, s0)
        return _row("step", ctx, s[1], s[0])
    if op == "SLT":
        return _row("lt", ctx, s[0], s[1]).astype(dtype)
    if op == "CMP":
        return _row("select", ctx, s[0] < 0, s[1], s[2])
    if op == "LRP":  # t * a + (1 - t) * b is mix(b, a, t)
        return _row("mix", ctx, s[2], s[1], s[0])
    if op in ("DP3", "DP4"):
        k = 3 if op == "DP3" else 4
        return _replicate(OPS["dot"].numpy(ctx, None, _columns(s[0], k), _columns(s[1], k))[0])
    if op == "DPH":
        return _replicate(OPS["dot"].numpy(ctx, None, _columns(s[0], 3), _columns(s[1], 3))[0] + s[1][:, 3])
    if op == "SCS":
        out = np.full_like(s[0], np.nan)
        out[:, 0], out[:, 1] = _row("cos", ctx, s[0][:, 0]), _row("sin", ctx, s[0][:, 0])
        return out
    if op in ("TEX", "TXB", "TXP"):
        tex = texture(ins.texture)
        if tex.kind != TARGET_KINDS[ins.target]:
            raise ArbReadError(f"{where}: {op} with target {ins.target} samples texture[{ins.texture}], a {tex.kind} "
                               f"texture")
        coord = s[0]
        size = 2 if ins.target == "2D" else 3
        parts = tuple(coord[:, i] / coord[:, 3] if op == "TXP" else coord[:, i] for i in range(size))
        if op == "TXB":
            rgba = OPS["sample_bias"].numpy(ctx, None, tex, parts, (coord[:, 3],))
        else:
            rgba = OPS["sample"].numpy(ctx, None, tex, parts)
        if len(rgba) == 1:  # a depth comparison reads (d, d, d, 1), GL_DEPTH_TEXTURE_MODE's LUMINANCE
            rgba = (rgba[0], rgba[0], rgba[0], np.ones_like(rgba[0]))
        return np.stack(rgba, axis=1).astype(dtype)
    raise ArbReadError(f"{where}: the reader does not run {op}")


# ----- feeding a program its IR inputs through the backend's reflection --------------------------------

def local_values(locals_: Mapping[str, list[str]], inputs: Mapping[str, Any], filename: str) -> dict[str, np.ndarray]:
    """program.local[i] -> (4,), computed from the uniforms by IR name as the ARB reflection says
    (backends/arb.py's local_values), except that "unused" components read as NaN: the spec leaves
    them undefined, and a program that reads one must show it."""
    try:
        values = arb_local_values(locals_, inputs, unused=np.nan)
    except (KeyError, ValueError) as err:
        raise ArbReadError(f"{filename}: {err.args[0]}") from None
    return {binding: np.asarray(v, dtype=np.float64) for binding, v in values.items()}


def evaluate(text: str, reflection: Mapping, inputs: Mapping[str, Any], precision: str = "fp32",
             filename: str = "<arb>", varying_types: Mapping[str, str] | None = None,
             n: int | None = None) -> dict[str, np.ndarray]:
    """Run an emitted ARB stage on its IR inputs (by IR name), bound as the reflection says;
    returns {output name: (N, k)} with k the output's size."""
    if precision not in ("fp32", "fp64"):
        raise ArbReadError(f"precision {precision!r}: the text reader runs fp32 or fp64")
    dtype = DTYPES[precision]
    program = parse(text, filename)
    expected = [e["name"] for group in ("inputs", "uniforms", "textures") for e in reflection.get(group, [])]
    missing = [k for k in expected if k not in inputs]
    if missing:
        raise ArbReadError(f"{filename}: missing inputs {', '.join(missing)}; the stage reads {', '.join(expected)}")
    per_sample = reflection.get("inputs", []) + reflection.get("builtins", [])  # fragment.position: f.frag_coord
    sizes = {np.asarray(inputs[e["name"]]).shape[0] for e in per_sample}
    if len(sizes) > 1:
        raise ArbReadError(f"{filename}: per-sample inputs disagree on the number of samples: {sorted(sizes)}")
    n = (sizes.pop() if sizes else 1) if n is None else n
    bound: dict[str, Any] = {}
    for entry in per_sample:
        size = BY_NAME[entry["type"]].size
        value = np.asarray(inputs[entry["name"]], dtype=np.float64).reshape(n, size)
        # vertex attributes default to (0, 0, 0, 1); interpolants the vertex stage leaves unwritten are undefined
        fill = [0.0, 0.0, 0.0, 1.0] if entry["binding"].startswith("vertex.") else [np.nan] * 4
        padded = np.tile(np.asarray(fill), (n, 1))
        padded[:, :size] = value
        bound[entry["binding"]] = padded
    bound.update(local_values(reflection.get("locals", {}), inputs, filename))
    units = mipmapped_units(program)
    for entry in reflection.get("textures", []):
        unit = int(re.fullmatch(r"texture\[(\d+)\]", entry["binding"]).group(1))
        state = entry.get("sampler_state", {})
        mipmapped = unit in units or bool(state.get("mipmaps")) and state.get("filter") != "default"
        bound[entry["binding"]] = texture_for(entry, inputs[entry["name"]], mipmapped)
    results = run(program, bound, n, dtype, filename)
    outputs = {}
    for entry in reflection.get("outputs", []):
        binding = entry["binding"]
        written = results.get(binding)
        if written is None:
            raise ArbReadError(f"{filename}: no instruction writes {binding} (output {entry['name']})")
        if binding == "KIL":  # the discard output: where the program killed the sample
            outputs[entry["name"]] = written.astype(bool)
            continue
        if "size" in entry:  # a colour narrower than vec4, widened by the writer
            size = entry["size"]
        elif binding.startswith("result.color") or binding == "result.position":
            size = 4
        elif varying_types and entry["name"] in varying_types:
            size = BY_NAME[varying_types[entry["name"]]].size
        else:  # a varying the fragment stage does not read: as many components as were written
            size = int(np.max(np.nonzero(~np.isnan(written).all(axis=0))[0], initial=0)) + 1
        outputs[entry["name"]] = np.ascontiguousarray(written[:, :size])
    return outputs
