"""The ARB assembly writer: !!ARBvp1.0 for the vertex stage, !!ARBfp1.0 for the fragment stage.

Pipeline per stage: lower the IR (backends/arb_lower.py), select instructions over scalars
(backends/arb_select.py), schedule texture fetches first, allocate registers (arb_alloc.py),
then resolve what the operands read and write the text:

* attributes -> vertex.attrib[i] in declaration order; varyings -> result.texcoord[i] and
  fragment.texcoord[i] in the fragment stage's varying order; clip position -> result.position;
  colour -> result.color; textures -> texture[i] in declaration order;
* uniforms -> program.local[i]: a vector in one local (spare components hold constants the host
  sets, e.g. vec4(ambient, 1.0)), scalars packed into the components of shared locals, a mat4
  or mat3 as one local per ROW so DP4 computes M * v; an operand mixing several uniforms and
  constants gets a local of its own. The reflection lists what every component holds
  ("ambient.x", "-strength", "model[0][3]" = row 0 column 3, "1.0"), and `fill_locals` computes
  the values from the user's uniforms;
* constants -> one PARAM array, duplicates merged, several values per vector.

Limits are checked against the spec minimums, or with `ArbBackend(limits="native")` against
what the running Mesa reports; exceeding one is a BackendError saying which and by how much.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from dsl.trace import names_of_program
from dsl.ir import Program, Stage, format_number

from .arb_alloc import allocate
from .arb_flatten import AGGREGATE_LEAVES, registers
from .arb_lower import lower_program
from .arb_select import SCALAR, VECTOR, Instr, Ref, Selector, schedule, schedule_by_texture_level
from .common import BackendError, Counts, Emitted, StageCode, ValidationError, program_mipmapped, sampler_state

XYZW = "xyzw"

SPEC_LIMITS = {
    "fragment": {"instructions": 72, "alu": 48, "tex": 24, "indirections": 4, "temporaries": 16,
                 "parameters": 24, "attributes": 10},
    "vertex": {"instructions": 128, "temporaries": 12, "parameters": 96, "attributes": 16},
}

# words the ARB assemblers reserve; a user name among them (or shaped like ours) is prefixed
_RESERVED = {"ABS", "ADD", "ARL", "CMP", "COS", "DP3", "DP4", "DPH", "DST", "EX2", "EXP", "FLR", "FRC", "KIL",
             "LG2", "LIT", "LOG", "LRP", "MAD", "MAX", "MIN", "MOV", "MUL", "POW", "RCP", "RSQ", "SCS", "SGE",
             "SIN", "SLT", "SUB", "SWZ", "TEX", "TXB", "TXP", "XPD", "ADDRESS", "ALIAS", "ATTRIB", "END",
             "OPTION", "OUTPUT", "PARAM", "TEMP", "fragment", "program", "result", "state", "vertex",
             "texture", "RECT", "CUBE", "SHADOW1D", "SHADOW2D"}


def arb_name(name: str) -> str:
    """The name a user's identifier gets in ARB text: the same every time, never a reserved word."""
    if name in _RESERVED or name.upper() == name or re.fullmatch(r"R\d+", name):
        return "so_" + name
    return name


# ----- program.local layout ---------------------------------------------------------------------

def _term(ref: Ref, flip: bool = False) -> str:
    if ref.kind == "c":
        return format_number(-ref.key if flip else ref.key)
    node, k = ref.key
    t = node.type
    name = node.attr[1]
    if t.is_matrix:
        rows = t.shape[0]
        text = f"{name}[{k % rows}][{k // rows}]"
    elif t.is_scalar:
        text = name
    else:
        text = f"{name}.{XYZW[k]}"
    return ("-" if ref.neg != flip else "") + text


def _same_source(ref: Ref, first: Ref, where) -> bool:
    """ref can be written in the same ARB operand as first: one register, one sign."""
    if ref.kind != first.kind or ref.neg != first.neg:
        return False
    if ref.kind == "t":
        return where[ref.key.id][0] == where[first.key.id][0]
    if ref.kind == "r":
        return ref.key[:3] == first.key[:3]
    return ref.key[0] is first.key[0]


@dataclass
class Local:
    kind: str  # "vector" (home of one vector uniform), "matrix" (one row), "block" (one register of a uniform
    # array or struct), "pack" (scalars), "derived"
    name: str  # how the text refers to it
    terms: list  # 4 x (str | None)
    owner: str | None = None


class Locals:
    def __init__(self, stage: Stage):
        self.stage = stage
        self.locals: list[Local] = []
        self.homes: dict[str, int] = {}
        # which locals hold a term, and the packs with a free component: each operand asks for
        # the first local that fits, and scanning them all made the writer quadratic in uniforms
        self.holding: dict[str, set[int]] = {}
        self.open_packs: list[int] = []

    def _add(self, local: Local) -> int:
        self.locals.append(local)
        index = len(self.locals) - 1
        for t in local.terms:
            if t is not None:
                self.holding.setdefault(t, set()).add(index)
        if local.kind == "pack" and None in local.terms:
            self.open_packs.append(index)
        return index

    def _fill(self, index: int, term: str) -> None:
        local = self.locals[index]
        local.terms[local.terms.index(None)] = term
        self.holding.setdefault(term, set()).add(index)
        if local.kind == "pack" and None not in local.terms:
            self.open_packs.remove(index)

    def _first_holding(self, wanted: list[str]) -> int | None:
        sets = [self.holding.get(t) for t in wanted]
        if not sets or any(h is None for h in sets):
            return None
        common = set.intersection(*sets)
        return min(common) if common else None

    def block(self, root) -> int:
        """The first of the consecutive locals that hold a uniform array or struct, leaf by leaf
        (arb_flatten.registers): what ARBvp1.0's relative addressing indexes."""
        name = root.attr[1]
        if name in self.homes:
            return self.homes[name]
        first = len(self.locals)
        for j, terms in enumerate(_block_terms(name, root.type)):
            self._add(Local("block", f"{arb_name(name)}[{j}]", terms + [None] * (4 - len(terms)), name))
        self.homes[name] = first
        return first

    def _home(self, node) -> int:
        name = node.attr[1]
        if name in self.homes:
            return self.homes[name]
        if node in AGGREGATE_LEAVES:
            root, offset = AGGREGATE_LEAVES[node]
            self.homes[name] = self.block(root) + offset
            return self.homes[name]
        t = node.type
        first = len(self.locals)
        if t.is_matrix:
            rows = t.shape[0]
            for r in range(rows):
                terms = [f"{name}[{r}][{c}]" for c in range(rows)] + [None] * (4 - rows)
                self._add(Local("matrix", f"{arb_name(name)}[{r}]", terms, name))
        else:
            terms = [f"{name}.{XYZW[k]}" for k in range(t.size)] + [None] * (4 - t.size)
            self._add(Local("vector", arb_name(name), terms, name))
        self.homes[name] = first
        return first

    def resolve(self, refs: list[Ref]) -> tuple[int, list[int], bool]:
        """The local an operand of uniforms and constants reads, its components, and negation."""
        uniform = [r for r in refs if r.kind == "i"]
        flip = bool(uniform) and all(r.neg for r in uniform)
        terms = [_term(r, flip) for r in refs]
        wanted = list(dict.fromkeys(terms))
        i = self._first_holding(wanted)
        if i is not None:
            return i, [self.locals[i].terms.index(t) for t in terms], flip
        owners = {r.key[0].attr[1] for r in uniform}
        nodes = {r.key[0].attr[1]: r.key[0] for r in uniform}
        consts = [t for t, r in zip(terms, refs) if r.kind == "c"]
        if len(owners) == 1 and not any(r.neg != flip for r in uniform):
            node = nodes[next(iter(owners))]
            if node.type.is_vector or node.type.is_matrix or node in AGGREGATE_LEAVES:
                home = self._home(node)
                span = node.type.shape[0] if node.type.is_matrix else 1
                for i in range(home, home + span):
                    local = self.locals[i]
                    missing = [t for t in dict.fromkeys(consts) if t not in local.terms]
                    if all(t in local.terms for t in wanted if t not in consts) and \
                            local.terms.count(None) >= len(missing):
                        for t in missing:
                            self._fill(i, t)
                        return i, [local.terms.index(t) for t in terms], flip
        if all(r.key[0].type.is_scalar and r.key[0] not in AGGREGATE_LEAVES for r in uniform):
            for i in list(self.open_packs):  # in index order: packs are opened in order
                local = self.locals[i]
                missing = [t for t in wanted if t not in local.terms]
                if local.terms.count(None) >= len(missing):
                    for t in missing:
                        self._fill(i, t)
                    return i, [local.terms.index(t) for t in terms], flip
            kind = "pack"
        else:
            kind = "derived"
        if len(wanted) > 4:
            raise BackendError("an operand reads more than four distinct uniform components")
        index = len(self.locals)
        single = owners.pop() if len(owners) == 1 and kind == "pack" and len(wanted) == 1 else None
        name = arb_name(single) if single and single not in self.homes else f"so_local{index}"
        self._add(Local(kind, name, wanted + [None] * (4 - len(wanted))))
        return index, [wanted.index(t) for t in terms], flip


def _block_terms(path: str, t) -> list[list[str]]:
    """What each register of a uniform aggregate's block holds, in the order of arb_flatten."""
    if t.is_array:
        return [terms for k in range(t.length) for terms in _block_terms(f"{path}[{k}]", t.element)]
    if t.is_struct:
        return [terms for f, ft in t.fields for terms in _block_terms(f"{path}.{f}", ft)]
    if t.is_matrix:
        rows = t.shape[0]
        return [[f"{path}[{r}][{c}]" for c in range(rows)] for r in range(rows)]
    if t.is_scalar:
        return [[path]]
    return [[f"{path}.{XYZW[k]}" for k in range(t.size)]]


class ConstantPool:
    """One PARAM array of literal vectors; each value stored once, several values per vector."""

    def __init__(self):
        self.entries: list[list[float]] = []

    def resolve(self, values: list[float]) -> tuple[int, list[int]]:
        keyed = [float(v).hex() for v in values]
        distinct = list(dict.fromkeys(keyed))
        for i, entry in enumerate(self.entries):
            have = [float(v).hex() for v in entry]
            missing = [k for k in distinct if k not in have]
            if len(entry) + len(missing) <= 4:
                entry.extend(float.fromhex(k) for k in missing)
                have = [float(v).hex() for v in entry]
                return i, [have.index(k) for k in keyed]
        self.entries.append([float.fromhex(k) for k in distinct])
        return len(self.entries) - 1, list(range(len(distinct)))[:0] + [distinct.index(k) for k in keyed]


# ----- writing a stage -------------------------------------------------------------------------

def _swizzle(comps: list[int | None]) -> str:
    filled = [c for c in comps]
    last = next((c for c in filled if c is not None), 0)
    for i, c in enumerate(filled):
        if c is None:
            filled[i] = last
        last = filled[i]
    while len(filled) < 4:
        filled.append(filled[-1])
    if filled == [0, 1, 2, 3]:
        return ""
    if len(set(filled)) == 1:
        return "." + XYZW[filled[0]]
    return "." + "".join(XYZW[c] for c in filled)


def _mask(comps) -> str:
    comps = sorted(comps)
    return "" if comps == [0, 1, 2, 3] else "." + "".join(XYZW[c] for c in comps)


class StageWriter:
    def __init__(self, program: Program, stage: Stage, varying_order: list[str],
                 instruction_limit: int | None = None, indirection_limit: int | None = None,
                 limits_name: str = "spec"):
        self.program, self.stage = program, stage
        # selection already gives a lower bound on the instruction count (allocation only adds
        # gathers): past the limit, refuse before allocating registers for a program that cannot run
        self.instruction_limit = instruction_limit
        self.indirection_limit = indirection_limit
        self.limits_name = limits_name
        self.kind = stage.kind
        self.textures = {n.attr[1]: i for i, n in enumerate(stage.inputs_of("texture"))}
        self.texture_types = {n.attr[1]: n.type for n in stage.inputs_of("texture")}
        self.mipmapped = program_mipmapped(program)
        self.varying_order = varying_order
        outputs = {}
        colors = [o.name for o in stage.outputs if o.role == "color"]
        # several render targets: result.color[n] under OPTION ARB_draw_buffers, which Mesa has
        self.draw_buffers = len(colors) > 1
        for o in stage.outputs:
            if o.role == "discard":
                outputs[o.name] = "KIL"
            elif o.role == "color":
                outputs[o.name] = f"result.color[{colors.index(o.name)}]" if self.draw_buffers else "result.color"
            elif o.role == "position":
                outputs[o.name] = "result.position"
            else:
                outputs[o.name] = f"result.texcoord[{varying_order.index(o.name)}]"
        self.output_bindings = outputs
        if self.kind == "vertex":
            self.attribs = {n.attr[1]: f"vertex.attrib[{i}]" for i, n in enumerate(stage.inputs_of("attribute"))}
        else:
            self.attribs = {n.attr[1]: f"fragment.texcoord[{varying_order.index(n.attr[1])}]"
                            for n in stage.inputs_of("varying")}
            for node in stage.inputs_of("builtin"):  # f.frag_coord; ARBfp1.0 has no front-facing input
                if node.attr[1] != "frag_coord":
                    raise BackendError(f"{node.loc or '<no effect line>'}: f.{node.attr[1]} cannot be written for the "
                                       f"arb target: ARBfp1.0 has no front-facing fragment attribute")
                self.attribs[node.attr[1]] = "fragment.position"
        if self.kind == "vertex" and stage.inputs_of("texture"):
            raise BackendError(f"{stage.inputs_of('texture')[0].loc}: the arb target cannot sample textures in "
                               f"the vertex stage (ARBvp1.0 has no texture instructions)")
        self.locals = Locals(stage)
        self.pool = ConstantPool()
        self.used_attribs: set[str] = set()

    def operand(self, refs: list[Ref | None], where) -> str:
        live = [r for r in refs if r is not None]
        if not live:
            raise BackendError("an instruction operand reads nothing")
        first = live[0]
        per_register = first.kind in ("t", "r") or (first.kind == "i" and first.key[0].attr[0] != "uniform")
        if per_register and not all(_same_source(r, first, where) for r in live):
            # the allocator gathers an operand's scalars into one register with one sign; reaching
            # here means it did not, and writing the operand would drop a sign or a register
            raise BackendError(f"internal: an operand reads {len(live)} scalars from more than one "
                               f"register or with mixed signs: {live}")
        if first.kind == "t":
            neg = first.neg
            comps = [where[r.key.id][1] if r is not None else None for r in refs]
            reg = f"R{where[first.key.id][0]}"
        elif first.kind == "r":
            root, _address, offset, _ = first.key
            self.locals.block(root)
            neg = first.neg
            comps = [r.key[3] if r is not None else None for r in refs]
            reg = f"{arb_name(root.attr[1])}[A0.x{f' + {offset}' if offset else ''}]"
        elif first.kind == "i" and first.key[0].attr[0] != "uniform":
            neg = first.neg
            name = first.key[0].attr[1]
            self.used_attribs.add(name)
            reg = arb_name(name)
            comps = [r.key[1] if r is not None else None for r in refs]
        elif all(r.kind == "c" for r in live):
            neg = False
            index, got = self.pool.resolve([r.key for r in live])
            it = iter(got)
            comps = [next(it) if r is not None else None for r in refs]
            reg = f"so_const[{index}]"
        else:
            index, got, neg = self.locals.resolve(live)
            it = iter(got)
            comps = [next(it) if r is not None else None for r in refs]
            reg = ("LOCAL", index)
        text = reg if isinstance(reg, str) else f"\0{reg[1]}\0"
        return ("-" if neg else "") + text + _swizzle(comps)

    def instruction(self, ins: Instr, where) -> str:
        if ins.opcode in ("KIL", "ARL"):  # no destination: KIL tests, ARL loads A0.x
            target = "A0.x, " if ins.opcode == "ARL" else ""
            return f"{ins.opcode} {target}{self.operand(ins.srcs[0], where)};"
        opcode = ins.opcode + ("_SAT" if ins.sat else "")
        if ins.out is not None:
            dest = ins.out[0] + _mask(ins.out[1])
            written = list(ins.out[1])
        else:
            placed = [where[a.id] for a in ins.dests if a is not None]
            dest = f"R{placed[0][0]}" + _mask([c for _r, c in placed])
            written = [c for _r, c in placed]
        operands = []
        for s in ins.srcs:
            if ins.shape == VECTOR:
                by_comp: list[Ref | None] = [None] * 4
                for c, r in zip(written, s):
                    by_comp[c] = r
                operands.append(self.operand(by_comp, where))
            elif ins.shape == SCALAR:
                operands.append(self.operand(s, where))
            else:
                operands.append(self.operand(s, where))
        if ins.is_texture:
            operands.append(f"texture[{ins.unit}]")
            operands.append(ins.target)
        # no domain-name comments: names live beside hash-consed nodes, so an equal node traced by
        # another effect in the same process would lend its name and the text would depend on history
        return f"{opcode} {dest}, {', '.join(operands)};"

    def _allocated(self, order) -> tuple:
        """The selected instructions in `order`, allocated; with their texture indirections."""
        selected = Selector(self.stage, self.textures, self.output_bindings).finish()
        if self.instruction_limit is not None and len(selected) > self.instruction_limit:
            raise too_many(self.kind, f"{self.program.name} ({self.program.scene})", "instructions",
                           len(selected), self.instruction_limit, at_least=True, limits=self.limits_name)
        alloc = allocate(order(selected))
        return alloc, texture_indirections(alloc.instrs, alloc.where)

    def write(self) -> tuple[str, Counts, dict]:
        alloc, indirections = self._allocated(schedule)
        if indirections > 1:
            # fetches whose coordinates are computed: grouping them by texture level may save
            # indirections (a hard limit) at the price of registers; keep whichever is better
            limit = self.indirection_limit if self.indirection_limit is not None else SPEC_LIMITS[self.kind]["indirections"]
            other, fewer = self._allocated(schedule_by_texture_level)
            if (fewer > limit, len(other.instrs), fewer) < (indirections > limit, len(alloc.instrs), indirections):
                alloc, indirections = other, fewer
        instrs = alloc.instrs
        body = [self.instruction(ins, alloc.where) for ins in instrs]
        tex = sum(1 for i in instrs if i.is_texture or i.opcode == "KIL")  # Mesa counts KIL a texture instruction
        alu = len(instrs) - tex
        header = "!!ARBfp1.0" if self.kind == "fragment" else "!!ARBvp1.0"
        lines = [header, f"# {self.program.name}, scene {self.program.scene}: {self.kind} stage, written by shadeonce"]
        if any(i.target == "SHADOW2D" for i in instrs if i.is_texture):  # Mesa has it; not core ARBfp1.0
            lines.append("OPTION ARB_fragment_program_shadow;")
        if self.draw_buffers:
            lines.append("OPTION ARB_draw_buffers;")
        if any(i.opcode == "ARL" for i in instrs):
            lines.append("ADDRESS A0;")
        per_sample = (self.stage.inputs_of("varying") + self.stage.inputs_of("builtin") if self.kind == "fragment"
                      else self.stage.inputs_of("attribute"))
        for node in per_sample:
            name = node.attr[1]
            if name in self.used_attribs:
                lines.append(f"ATTRIB {arb_name(name)} = {self.attribs[name]};")
        local_names = [local.name for local in self.locals.locals]
        matrices = {}
        for i, local in enumerate(self.locals.locals):
            if local.kind in ("matrix", "block"):
                matrices.setdefault(local.owner, []).append(i)
            else:
                shown = " ".join(t or "unused" for t in local.terms)
                lines.append(f"PARAM {local.name} = program.local[{i}];{'':<4}# {shown}")
        for owner, idx in matrices.items():
            what = "registers" if self.locals.locals[idx[0]].kind == "block" else "rows"
            lines.append(f"PARAM {arb_name(owner)}[{len(idx)}] = {{ program.local[{idx[0]}..{idx[-1]}] }};"
                         f"    # {what} of {owner}")
        if self.pool.entries:
            vectors = ", ".join("{" + ", ".join(format_number(v) for v in e + [0.0] * (4 - len(e))) + "}"
                                for e in self.pool.entries)
            lines.append(f"PARAM so_const[{len(self.pool.entries)}] = {{ {vectors} }};")
        if alloc.registers:
            lines.append("TEMP " + ", ".join(f"R{i}" for i in range(alloc.registers)) + ";")
        text_body = [re.sub(r"\0(\d+)\0", lambda m: local_names[int(m.group(1))], line) for line in body]
        lines.extend(text_body)
        lines.append("END")
        extra = {"indirections": indirections, "parameters": len(self.locals.locals) + len(self.pool.entries),
                 "attributes": len(self.used_attribs)}
        counts = Counts(alu, tex, alloc.registers, extra, basis="arb")
        lines.append(f"# {counts.total} instructions, {alloc.registers} R-regs ({alu} ALU, {tex} TEX, "
                     f"{indirections} texture indirection{'s' if indirections != 1 else ''})")
        return "\n".join(lines) + "\n", counts, self.reflection()

    def reflection(self) -> dict:
        inputs = []
        for node in (self.stage.inputs_of("varying") if self.kind == "fragment" else self.stage.inputs_of("attribute")):
            inputs.append({"name": node.attr[1], "arb_name": arb_name(node.attr[1]), "type": node.type.name,
                           "binding": self.attribs[node.attr[1]]})
        # a colour narrower than vec4 is written widened; its reflection says how much the user's is
        sizes = {o.name: o.node.type.size for o in self.program.stage(self.kind).outputs if o.role == "color"}
        uniforms = []
        holders: dict[str, list[tuple[int, int]]] = {}  # uniform name -> (local, component) of its terms
        for i, local in enumerate(self.locals.locals):
            for c, t in enumerate(local.terms):
                m = _LOCAL_TERM.fullmatch(t) if t is not None else None
                if m is not None:
                    holders.setdefault(m.group(2), []).append((i, c))
        for node in self.stage.inputs_of("uniform"):
            name = node.attr[1]
            places = [f"program.local[{i}].{XYZW[c]}" if node.type.is_scalar else f"program.local[{i}]"
                      for i, c in holders.get(name, [])]
            entry = {"name": name, "type": node.type.name, "binding": list(dict.fromkeys(places))}
            if node.type.is_matrix:
                entry["layout"] = "rows: program.local[i + r] holds row r, so DP4 with it computes M * v"
            elif node.type.is_aggregate:
                entry["layout"] = (f"{registers(node.type)} consecutive locals, one per vector or scalar leaf and "
                                   f"one per matrix row, in declaration order; `locals` names what each holds")
            uniforms.append(entry)
        builtins = [{"name": n.attr[1], "arb_name": arb_name(n.attr[1]), "type": n.type.name,
                     "binding": self.attribs[n.attr[1]]} for n in self.stage.inputs_of("builtin")]
        return {
            "inputs": inputs,
            "uniforms": uniforms,
            "locals": {f"program.local[{i}]": [t or "unused" for t in local.terms]
                       for i, local in enumerate(self.locals.locals)},
            "textures": [{"name": n, "binding": f"texture[{i}]",
                          "sampler_state": sampler_state(self.texture_types[n], n in self.mipmapped)}
                         for n, i in self.textures.items()],
            "outputs": [{"name": name, "binding": b, **({"size": sizes[name]} if sizes.get(name, 4) != 4 else {})}
                        for name, b in self.output_bindings.items()],
            **({"builtins": builtins} if builtins else {}),
        }


def texture_indirections(instrs: list[Instr], where) -> int:
    """Texture indirections as Mesa counts them: a fetch starts a new phase when its coordinate is
    a temporary written in the current phase, or it writes a temporary an ALU instruction of the
    current phase used; a program with fetches has at least one phase."""
    if not any(i.is_texture for i in instrs):
        return 0
    phases, written, alu_used = 1, set(), set()

    def regs(ins_refs):
        return {where[r.key.id][0] for r in ins_refs if r is not None and r.kind == "t"}

    for ins in instrs:
        dest = {where[a.id][0] for a in ins.dests if a is not None} if ins.out is None else set()
        if ins.is_texture:
            if regs(ins.srcs[0]) & written or dest & alu_used:
                phases += 1
                written, alu_used = set(), set()
        else:
            for s in ins.srcs:
                alu_used |= regs(s)
            alu_used |= dest
        written |= dest
    return phases


def check_limits(kind: str, counts: Counts, limits: Mapping[str, int], source: str, name: str = "spec") -> None:
    have = {"instructions": counts.total, "alu": counts.alu, "tex": counts.tex,
            "temporaries": counts.temporaries, **{k: counts.extra[k] for k in ("indirections", "parameters",
                                                                                 "attributes")}}
    for key, limit in limits.items():
        if key in have and have[key] > limit:
            raise too_many(kind, source, key, have[key], limit, limits=name)


def too_many(kind: str, source: str, key: str, have: int, limit: int, at_least: bool = False,
             limits: str = "spec") -> BackendError:
    """The one-line refusal of a program past one of its limits (`limits`: "spec", the ARB
    minimums, or "native", what Mesa reports)."""
    spec = "ARB" + ("fp" if kind == "fragment" else "vp") + "1.0"
    by = spec if limits == "spec" else f"Mesa's native {spec} limits"
    hint = "; --arb-limits native holds it to Mesa's limits instead" if limits == "spec" else ""
    return BackendError(f"arb {kind} program of {source}: {'at least ' if at_least else ''}{have} {key} exceed "
                        f"the {limit} allowed by {by} ({have - limit} too many){hint}")


_LOCAL_TERM = re.compile(r"(-?)([A-Za-z_]\w*)((?:\[\d+\]|\.\w+)*)")
_STEP = re.compile(r"\[(\d+)\]|\.(\w+)")


def _walk(value: Any, path: str, term: str, binding: str) -> float:
    """One number of a uniform's value down a term's path: [k] indexes an array (a matrix's
    [row][column] too), .name a struct's field (a mapping by name) or a vector's component."""
    for index, name in _STEP.findall(path):
        if index:  # an array of structs may come as one mapping of per-field sequences
            value = {f: v[int(index)] for f, v in value.items()} if isinstance(value, Mapping) \
                else value[int(index)]
        elif isinstance(value, Mapping):
            value = value[name]
        elif len(name) == 1 and name in XYZW:
            value = np.asarray(value, dtype=np.float64).reshape(-1)[XYZW.index(name)]
        else:
            raise ValueError(f"{binding} holds {term!r}, but the value given has no field {name}")
    value = np.asarray(value, dtype=np.float64)
    if value.size != 1:
        raise ValueError(f"{binding} holds {term!r}, but that is not one number of the value given")
    return float(value.reshape(-1)[0])


def local_values(locals_: Mapping[str, list[str]], uniforms: Mapping[str, Any],
                 unused: float = 0.0) -> dict[str, tuple[float, ...]]:
    """program.local[i] (the reflection's key) -> its 4 values, from the reflection's terms:
    "ambient.x", "-strength", "model[0][3]" (row 0, column 3), "lights[2].position.y" (an array
    element's field), a number such as "1.0", or "unused" (given the value `unused`), and the
    user's uniforms (arrays shaped as `eval` takes them: (), (3,), (4, 4) with [row][column];
    an array of them stacked, a struct as a mapping of its fields). A term it cannot compute is
    a ValueError, a missing uniform a KeyError, each naming the local."""
    values = {}
    for binding, terms in locals_.items():
        out = []
        for term in terms:
            if term == "unused":
                out.append(unused)
                continue
            m = _LOCAL_TERM.fullmatch(term)
            if m is None:
                try:
                    out.append(float(term))
                except ValueError:
                    raise ValueError(f"{binding} holds {term!r}, which is no uniform term or number") from None
                continue
            sign, name, path = m.groups()
            if name not in uniforms:
                raise KeyError(f"{binding} needs uniform {name}, which was not given")
            v = _walk(uniforms[name], path, term, binding)
            out.append(-v if sign else v)
        values[binding] = tuple(out)
    return values


def fill_locals(bindings: Mapping[str, Any], uniforms: Mapping[str, Any]) -> dict[int, tuple[float, ...]]:
    """The program.local values a stage's reflection asks for, by index, as the host sets them
    (unused components 0)."""
    return {int(re.fullmatch(r"program\.local\[(\d+)\]", key).group(1)): value
            for key, value in local_values(bindings["locals"], uniforms).items()}


class ArbBackend:
    """The arb target. limits: "spec" (the ARB minimums every implementation has) or "native"
    (what the running Mesa reports)."""

    name = "arb"

    def __init__(self, limits: str = "spec"):
        if limits not in ("spec", "native"):
            raise ValueError(f"limits={limits!r}: accepted are 'spec' and 'native'")
        self.limits = limits

    def _limits(self, kind: str) -> dict[str, int]:
        if self.limits == "spec":
            return SPEC_LIMITS[kind]
        from . import mesa

        return mesa.native_limits(kind)

    def lower(self, program: Program) -> Program:
        return lower_program(program)

    def emit(self, program: Program) -> Emitted:
        return self._emit(program, limits=True)

    def emit_unlimited(self, program: Program) -> Emitted:
        """emit without checking any limit: for measuring how the writer grows past them."""
        return self._emit(program, limits=False)

    @names_of_program
    def _emit(self, program: Program, limits: bool) -> Emitted:
        lowered = lower_program(program)
        order = [n.attr[1] for n in lowered.fragment.inputs_of("varying")]
        order += [o.name for o in lowered.vertex.outputs if o.role == "varying" and o.name not in order]
        stages, files = {}, {}
        for stage, suffix in ((lowered.vertex, ".vp"), (lowered.fragment, ".fp")):
            limit = self._limits(stage.kind) if limits else None
            writer = StageWriter(program, stage, order, limit.get("instructions") if limit else None,
                                 limit.get("indirections") if limit else None, self.limits)
            text, counts, bindings = writer.write()
            if limit is not None:
                check_limits(stage.kind, counts, limit, f"{program.name} ({program.scene})", self.limits)
            stages[stage.kind] = StageCode(suffix, text, counts, bindings)
            files[suffix] = text
        return Emitted("arb", stages, files)

    def validate(self, emitted: Emitted, basename: str = "shader") -> None:
        """Mesa assembles each program; its instruction count must be ours plus END."""
        from . import mesa

        for kind, code in emitted.stages.items():
            filename = basename + code.suffix
            info = mesa.program_info(code.text, filename)
            if info.counts["instructions"] != code.counts.total + 1:
                raise ValidationError(f"{filename}: Mesa counts {info.counts['instructions']} instructions with END, "
                                      f"we count {code.counts.total} without it")


BACKEND = ArbBackend()
