"""ARB instruction selection: a lowered stage becomes a list of instructions over scalars.

Every component of every value is a scalar of its own: an instruction writes a few scalars
(its write mask) and reads operands that are lists of scalars, so swizzles, constructors and
negation cost nothing here; where an operand's scalars end up is the register allocator's
business (backends/arb_alloc.py). Patterns chosen here, each one instruction: a*b+c as MAD (the
product used once), saturate as its producer's _SAT, select(x < 0, a, b) as CMP, mix as LRP,
step as SGE, M*v as one DP4 (DPH for vec4(p, 1), DP3 for vec4(d, 0)) per row of M.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from dsl.ir import Node, Stage, use_counts
from dsl.trace import name_of
from dsl.types import texture_kind

from .arb_flatten import field_offset, registers
from .common import BackendError

# operand shapes: how an instruction's operands line up with what it writes
VECTOR = "vector"  # per written component (ADD, MUL, MAD, ...); scalar operands broadcast
DOT = "dot"  # fixed positions x, y, z(, w) in, one scalar out (DP3, DP4, DPH)
SCALAR = "scalar"  # one component in, one scalar out (RSQ, RCP, POW, ...)
FIXED = "fixed"  # fixed positions in and out: TEX/TXB write channel c into component c, XPD xyz

_VECTOR_OPS = {"add": "ADD", "sub": "SUB", "mul": "MUL", "min": "MIN", "max": "MAX", "abs": "ABS",
               "floor": "FLR", "fract": "FRC"}
_SCALAR_OPS = {"rsqrt": "RSQ", "rcp": "RCP", "exp2": "EX2", "log2": "LG2", "sin": "SIN", "cos": "COS",
               "pow": "POW"}
TEXTURE_OPCODES = ("TEX", "TXB")


class Atom:
    """One scalar that an instruction writes."""

    __slots__ = ("id", "name")
    _next = 0

    def __init__(self, name: str | None):
        Atom._next += 1
        self.id = Atom._next
        self.name = name

    def __repr__(self) -> str:
        return f"a{self.id}"


@dataclass(frozen=True)
class Ref:
    """A scalar an operand reads: a temporary's atom, a component of an input, or a number."""

    kind: str  # "t" atom, "i" input component, "c" constant, "r" relative (ARBvp1.0 A0.x)
    key: Any  # Atom, (input Node, component), float, or (uniform aggregate, address Ref, register, component)
    neg: bool = False

    def negated(self) -> "Ref":
        if self.kind == "c":
            return Ref("c", -self.key)
        return Ref(self.kind, self.key, not self.neg)


@dataclass(eq=False)
class Instr:
    opcode: str
    shape: str
    dests: list  # Atom | None; for FIXED the index is the component
    srcs: list  # list of operands, each a list of Ref | None (None: not read)
    sat: bool = False
    unit: int | None = None  # texture unit of TEX/TXB
    target: str = "2D"  # the texture target of TEX/TXB: 2D, CUBE, 3D, SHADOW2D
    out: tuple[str, tuple[int, ...]] | None = None  # written to a result register: (binding, components)
    name: str | None = None  # the domain name of the value, for the comment

    @property
    def is_texture(self) -> bool:
        return self.opcode in TEXTURE_OPCODES


# ARBfp1.0's texture targets by texture kind (SHADOW2D: OPTION ARB_fragment_program_shadow); a 2D
# array has none (only NV_gpu_program4's ARRAY2D), which arb_lower refuses
ARB_TARGETS = {"2d": "2D", "cube": "CUBE", "3d": "3D", "2d_shadow": "SHADOW2D"}


def _const_ref(v: float) -> Ref:
    return Ref("c", float(v))


class Selector:
    def __init__(self, stage: Stage, texture_units: dict[str, int], output_bindings: dict[str, str]):
        self.stage = stage
        self.uses = use_counts(stage)
        self.units = texture_units
        self.bindings = output_bindings
        self.memo: dict[int, tuple[Ref, ...]] = {}
        self.producers: dict[int, list[Instr]] = {}
        self.instrs: list[Instr] = []
        self.a0: Ref | None = None  # the address ARL last loaded into A0.x
        self.addresses: dict[tuple[int, int], Ref] = {}

    # ---- helpers
    def _emit(self, node: Node, opcode: str, shape: str, srcs, width: int | None = None, **kw) -> tuple[Ref, ...]:
        name = name_of(node)
        width = node.type.size if width is None else width
        dests = [Atom(name) for _ in range(width)]
        srcs = self._addressed([list(s) for s in srcs])
        ins = Instr(opcode, shape, list(dests), srcs, name=name, **kw)
        self.instrs.append(ins)
        self.producers.setdefault(id(node), []).append(ins)
        return tuple(Ref("t", a) for a in dests)

    def _addressed(self, srcs: list[list]) -> list[list]:
        """Load A0.x for an instruction's relative operands (ARBvp1.0 has one address register):
        the scalars of every address but the last are first moved to a temporary."""
        addresses = list(dict.fromkeys(r.key[1] for s in srcs for r in s if r is not None and r.kind == "r"))
        for address in addresses[:-1]:
            mine = list(dict.fromkeys(r for s in srcs for r in s if r is not None and r.kind == "r"
                                      and r.key[1] == address))
            self._load(address)
            atoms = [Atom(None) for _ in mine]
            self.instrs.append(Instr("MOV", VECTOR, atoms, [mine], name="gather"))
            moved = {r: Ref("t", a) for r, a in zip(mine, atoms)}
            srcs = [[moved.get(r, r) if r is not None else None for r in s] for s in srcs]
        if addresses:
            self._load(addresses[-1])
        return srcs

    def _load(self, address: Ref, into: list | None = None) -> None:
        if self.a0 != address:
            (self.instrs if into is None else into).append(Instr("ARL", SCALAR, [], [[address]], out=("A0.x", ())))
            self.a0 = address

    def _chain(self, node: Node) -> tuple[Node, Node, int]:
        """(uniform array, its dynamic index, register offset in the element) of a read such as
        field(index(lights, to_int(i)), position), which arb_flatten leaves for relative addressing."""
        offset = 0
        while node.op in ("field", "index"):
            inner = node.args[0]
            if node.op == "field":
                offset += field_offset(inner.type, node.attr[1])
            elif node.args[1].is_const:
                offset += int(node.args[1].attr[0]) * registers(inner.type.element)
            elif inner.is_input and node.args[1].op == "to_int":
                return inner, node.args[1].args[0], offset
            else:
                break
            node = inner
        raise BackendError(f"{node.loc or '<effect>'}: a dynamic index the arb target cannot address")

    def _address(self, root: Node, index: Node) -> Ref:
        """The scalar ARL loads: the element index times the registers an element takes."""
        stride = registers(root.type.element)
        key = (id(index), stride)
        hit = self.addresses.get(key)
        if hit is None:
            x = self.value(index)[0]
            if stride != 1:
                x = self._emit(index, "MUL", VECTOR, [[x], [_const_ref(stride)]], width=1)[0]
            hit = self.addresses[key] = x
        return hit

    def _relative(self, node: Node) -> list[Ref]:
        """The components of an element read through A0.x: matrices by rows, as locals hold them."""
        root, index, offset = self._chain(node)
        address = self._address(root, index)
        t = node.type
        if t.is_matrix:
            rows = t.shape[0]
            return [Ref("r", (root, address, offset + k % rows, k // rows)) for k in range(t.size)]
        return [Ref("r", (root, address, offset, k)) for k in range(t.size)]

    def _wide(self, refs: tuple[Ref, ...], width: int) -> list[Ref]:
        return list(refs) * width if len(refs) == 1 else list(refs)

    def _single(self, node: Node) -> bool:
        return self.uses.get(id(node), 0) == 1 and id(node) not in self.memo

    def value(self, node: Node) -> tuple[Ref, ...]:
        """The scalars of a node's value, selecting what it needs first. Depth first over
        `operands` with an explicit stack, in the order _value asks for them, so instructions
        come out in the same order as a recursive walk would give them, at any effect size."""
        hit = self.memo.get(id(node))
        if hit is not None:
            return hit
        stack: list[tuple[Node, bool]] = [(node, False)]
        while stack:
            current, ready = stack.pop()
            if id(current) in self.memo:
                continue
            if ready:
                self.memo[id(current)] = self._value(current)
                continue
            stack.append((current, True))
            stack.extend((n, False) for n in reversed(self.operands(current)) if id(n) not in self.memo)
        return self.memo[id(node)]

    def operands(self, node: Node) -> list[Node]:
        """The nodes whose values _value(node) asks for, in the order it asks: a product fused
        into a MAD gives its factors, a select its comparison's operand, a sample its coordinate."""
        op, args = node.op, node.args
        if op in ("input", "const"):
            return []
        if op in ("add", "sub"):
            fused = self._mad_parts(node)
            if fused is not None:
                return list(fused[0].args) + [fused[1]]
        if op == "step":
            return [args[1], args[0]]
        if op == "select":
            cond = args[0]
            return [cond.args[0], args[1], args[2]] if cond.op == "lt" else []
        if op == "matmul":
            return [args[1]] if args[0].op not in ("index", "field") else [args[1], self._chain(args[0])[1]]
        if op in ("index", "field") or op == "to_float" and args[0].op in ("index", "field"):
            return [self._chain(node if op != "to_float" else args[0])[1]]
        if op in ("sample", "sample_bias"):
            return list(args[1:])
        return list(args)

    # ---- selection
    def _value(self, node: Node) -> tuple[Ref, ...]:
        op, args = node.op, node.args
        where = node.loc or "<effect>"
        if op == "input":
            if node.type.is_texture or node.type.is_matrix:
                raise BackendError(f"{where}: {node.attr[1]} is a {node.type.name}, which the arb target reads "
                                   f"only through sampling or M * v")
            return tuple(Ref("i", (node, k)) for k in range(node.type.size))
        if op == "const":
            if node.type.is_bool:
                raise BackendError(f"{where}: a boolean constant outside a select has no arb form")
            return tuple(_const_ref(v) for v in node.attr)
        if op == "to_float" and args[0].op in ("index", "field"):  # an int or bool element: a float local
            return tuple(self._relative(args[0]))
        if op in ("index", "field"):
            if node.type.is_matrix:
                raise BackendError(f"{where}: the arb target reads a matrix from a uniform array only to multiply "
                                   f"a vector by it")
            return tuple(self._relative(node))
        if op == "swizzle":
            x = self.value(args[0])
            return tuple(x[i] for i in node.attr)
        if op == "construct":
            return tuple(r for a in args for r in self.value(a))
        if op == "neg":
            return tuple(r.negated() for r in self.value(args[0]))
        if op == "saturate":
            return self._saturate(node)
        width = node.type.size
        if op in ("add", "sub"):
            fused = self._mad(node)
            if fused is not None:
                return fused
        if op in _VECTOR_OPS:
            srcs = [self._wide(self.value(a), width) for a in args]
            return self._emit(node, _VECTOR_OPS[op], VECTOR, srcs)
        if op == "step":
            edge, x = args
            return self._emit(node, "SGE", VECTOR, [self._wide(self.value(x), width), self._wide(self.value(edge), width)])
        if op == "mix":
            a, b, t = (self._wide(self.value(x), width) for x in args)
            return self._emit(node, "LRP", VECTOR, [t, b, a])
        if op == "select":
            cond, a, b = args
            if not (cond.op == "lt" and cond.args[1].is_splat(0.0)):
                raise BackendError(f"{where}: select must be lowered to select(x < 0, a, b) before the arb writer")
            x = self._wide(self.value(cond.args[0]), width)
            return self._emit(node, "CMP", VECTOR, [x, self._wide(self.value(a), width), self._wide(self.value(b), width)])
        if op in _SCALAR_OPS:
            parts = [self._wide(self.value(a), width) for a in args]
            out = []
            for k in range(width):
                out.extend(self._emit(node, _SCALAR_OPS[op], SCALAR, [[p[k]] for p in parts], width=1))
            return tuple(out)
        if op == "dot":
            return self._dot(node, list(self.value(args[0])), list(self.value(args[1])))
        if op == "matmul":
            return self._matmul(node)
        if op == "cross":
            a, b = (list(self.value(x)) for x in args)
            refs = self._emit(node, "XPD", FIXED, [a, b])
            return refs
        if op in ("sample", "sample_bias"):
            tex, uv = args[0], args[1]
            coords = list(self.value(uv))
            if op == "sample_bias":
                coords = coords + [None, self.value(args[2])[0]]
            refs = self._emit(node, "TEX" if op == "sample" else "TXB", FIXED, [coords], width=4,
                              unit=self.units[tex.attr[1]], target=ARB_TARGETS[texture_kind(tex.type)])
            return refs[:node.type.size]  # a depth comparison's float is the x of (d, d, d, 1)
        raise BackendError(f"{where}: {op} has no arb instruction here (a {node.type.name} value); "
                           f"it must be lowered before the writer")

    def _saturate(self, node: Node) -> tuple[Ref, ...]:
        (x,) = node.args
        # x used once is selected for this saturate alone (value() selects it just before), so
        # its instructions are this saturate's to mark
        fresh = self.uses.get(id(x), 0) == 1
        refs = self.value(x)
        made = self.producers.get(id(x), [])
        if (fresh and self.uses.get(id(x), 0) == 1 and made and not any(i.is_texture for i in made)
                and all(r.kind == "t" and not r.neg for r in refs)):
            for ins in made:
                ins.sat = True
            self.producers[id(node)] = made
            return refs
        out = self._emit(node, "MOV", VECTOR, [list(refs)])
        self.producers[id(node)][-1].sat = True
        return out

    def _mad_parts(self, node: Node) -> tuple[Node, Node, bool, bool] | None:
        """(product, addend, negate the product, negate the addend) when add/sub `node` fuses
        into one MAD: the product is used once and not selected yet."""
        a, b = node.args
        if node.op == "add":
            for p, c in ((a, b), (b, a)):
                if p.op == "mul" and self._single(p):
                    return p, c, False, False
        else:
            if a.op == "mul" and self._single(a):
                return a, b, False, True
            if b.op == "mul" and self._single(b):
                return b, a, True, False
        return None

    def _mad(self, node: Node) -> tuple[Ref, ...] | None:
        parts = self._mad_parts(node)
        if parts is None:
            return None
        product, addend, negate_product, negate_addend = parts
        width = node.type.size
        x, y = (self._wide(self.value(v), width) for v in product.args)
        if negate_product:
            x = [r.negated() for r in x]
        c = self._wide(self.value(addend), width)
        if negate_addend:
            c = [r.negated() for r in c]
        return self._emit(node, "MAD", VECTOR, [x, y, c])

    def _dot(self, node: Node, a: list[Ref], b: list[Ref]) -> tuple[Ref, ...]:
        if len(a) == 4:
            for p, q in ((a, b), (b, a)):
                if p[3] == _const_ref(1.0):
                    return self._emit(node, "DPH", DOT, [p[:3], q], width=1)
                if p[3] == _const_ref(0.0):
                    return self._emit(node, "DP3", DOT, [p[:3], q[:3]], width=1)
            return self._emit(node, "DP4", DOT, [a, b], width=1)
        if len(a) == 3:
            return self._emit(node, "DP3", DOT, [a, b], width=1)
        raise BackendError(f"{node.loc or '<effect>'}: dot of {node.args[0].type.name} must be lowered first")

    def _matmul(self, node: Node) -> tuple[Ref, ...]:
        m, v = node.args
        rows = m.type.shape[0]
        vec = list(self.value(v))
        if m.op == "transpose" and m.args[0].is_input:
            # transpose(M) * v is M's rows weighted by v's components: MUL, then a MAD per row
            base, total = m.args[0], None
            for r in range(rows):
                row = [Ref("i", (base, c * rows + r)) for c in range(rows)]
                srcs = [row, [vec[r]] * rows] + ([list(total)] if total is not None else [])
                total = self._emit(node, "MUL" if total is None else "MAD", VECTOR, srcs)
            return total
        if m.is_input:
            comp = [Ref("i", (m, k)) for k in range(m.type.size)]
        elif m.op in ("index", "field"):
            comp = self._relative(m)
        elif m.is_const:
            comp = [_const_ref(x) for x in m.attr]
        else:
            raise BackendError(f"{node.loc or '<effect>'}: the arb target multiplies by uniform or constant matrices only")
        out = []
        for r in range(rows):
            row = [comp[c * rows + r] for c in range(rows)]
            out.extend(self._dot(node, row, vec))
        return tuple(out)

    # ---- outputs and clean-up
    def finish(self) -> list[Instr]:
        for o in self.stage.outputs:
            if o.role == "discard":  # KIL: the fragment dies where the (flattened) value is negative
                (kill,) = self.value(o.node)
                self.instrs.append(Instr("KIL", SCALAR, [], self._addressed([[kill]]), out=("KIL", ())))
        outputs = [(self.bindings[o.name], list(self.value(o.node))) for o in self.stage.outputs
                   if o.role != "discard"]
        reads: dict[int, int] = {}
        for ins in self.instrs:
            for s in ins.srcs:
                for r in s:
                    if r is not None and r.kind == "t":
                        reads[r.key.id] = reads.get(r.key.id, 0) + 1
        for _b, refs in outputs:
            for r in refs:
                if r.kind == "t":
                    reads[r.key.id] = reads.get(r.key.id, 0) + 1
        owner = {a.id: ins for ins in self.instrs for a in ins.dests if a is not None}
        moves = []
        for binding, refs in outputs:
            placed: set[int] = set()
            by_instr: dict[int, list[int]] = {}
            for c, r in enumerate(refs):
                if r.kind == "t" and not r.neg and reads[r.key.id] == 1:
                    by_instr.setdefault(id(owner[r.key.id]), []).append(c)
            for ins in self.instrs:
                comps = by_instr.get(id(ins))
                if not comps or ins.out is not None:
                    continue
                live = [a for a in ins.dests if a is not None]
                mine = {refs[c].key.id: c for c in comps}
                if any(a.id not in mine for a in live):
                    continue
                if ins.shape == FIXED and any(mine[a.id] != j for j, a in enumerate(ins.dests) if a is not None):
                    continue
                if ins.shape == FIXED:
                    ins.out = (binding, tuple(j for j, a in enumerate(ins.dests) if a is not None))
                else:
                    ins.out = (binding, tuple(mine[a.id] for a in ins.dests))
                    order = sorted(range(len(ins.dests)), key=lambda j: mine[ins.dests[j].id])
                    ins.dests = [ins.dests[j] for j in order]
                    if ins.shape == VECTOR:
                        ins.srcs = [[s[j] for j in order] for s in ins.srcs]
                    ins.out = (binding, tuple(mine[a.id] for a in ins.dests))
                placed.update(mine.values())
            groups: dict[tuple, list[int]] = {}
            for c, r in enumerate(refs):
                if c in placed:
                    continue
                if r.kind == "t":
                    key = ("t", id(owner[r.key.id]), r.neg)
                elif r.kind == "r":
                    key = ("r", r.key[1], r.key[2], r.neg)
                elif r.kind == "i" and r.key[0].attr[0] != "uniform":
                    key = ("i", id(r.key[0]), r.neg)
                else:
                    key = ("p",)
                groups.setdefault(key, []).append(c)
            for key, comps in groups.items():
                if key[0] == "r":
                    self._load(key[1], moves)
                moves.append(Instr("MOV", VECTOR, [None] * len(comps), [[refs[c] for c in comps]],
                                   out=(binding, tuple(comps)), name=None))
        instrs = self.instrs + moves
        return remove_dead(instrs)


def remove_dead(instrs: list[Instr]) -> list[Instr]:
    """Drop scalars nobody reads from write masks, and instructions left writing nothing."""
    while True:
        read = {r.key.id for ins in instrs for s in ins.srcs for r in s if r is not None and r.kind == "t"}
        changed = False
        kept = []
        for ins in instrs:
            if ins.out is None:
                if ins.shape == VECTOR:
                    keep = [j for j, a in enumerate(ins.dests) if a.id in read]
                    if len(keep) != len(ins.dests):
                        ins.dests = [ins.dests[j] for j in keep]
                        ins.srcs = [[s[j] for j in keep] for s in ins.srcs]
                        changed = True
                else:
                    new = [a if a is not None and a.id in read else None for a in ins.dests]
                    if new != ins.dests:
                        ins.dests = new
                        changed = True
                if not any(a is not None for a in ins.dests):
                    changed = True
                    continue
            kept.append(ins)
        instrs = kept
        if not changed:
            return instrs


def schedule(instrs: list[Instr]) -> list[Instr]:
    """Texture fetches that read no temporary go first: one texture indirection, and their
    registers are never ones an ALU instruction wrote in the same phase."""
    first = [i for i in instrs if i.is_texture and not any(r is not None and r.kind == "t" for s in i.srcs for r in s)]
    moved = {id(i) for i in first}
    return first + [i for i in instrs if id(i) not in moved]


def schedule_by_texture_level(instrs: list[Instr]) -> list[Instr]:
    """Order by texture level: every fetch whose coordinate is ready at level k runs together,
    before the ALU work that needs its result, so a program has as few texture indirections as
    its dependences allow. A fetch is one level above what it reads; other instructions are at
    the level of what they read, after that level's fetches; ties keep the selector's order,
    which is already a valid one. It can need more registers (and so gathers) than `schedule`."""
    producer: dict[int, int] = {}
    levels: list[int] = []
    for index, ins in enumerate(instrs):
        reads = [levels[producer[r.key.id]] for src in ins.srcs for r in src
                 if r is not None and r.kind == "t" and r.key.id in producer]
        levels.append(max(reads, default=0) + (1 if ins.is_texture else 0))
        for atom in ins.dests:
            if atom is not None:
                producer[atom.id] = index
    order = sorted(range(len(instrs)), key=lambda i: (levels[i], 0 if instrs[i].is_texture else 1, i))
    return [instrs[i] for i in order]
