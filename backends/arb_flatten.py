"""ARB flattening: the IR's control flow, integers, bools and aggregates as ARB can compute them.

ARB assembly has no branches, no integers and no arrays in temporaries, so before lowering
(backends/arb_lower.py) a stage is rewritten into straight-line float arithmetic:

* a counted loop (`for` with bounds that are constants) is unrolled; a `cond` computes both
  sides and chooses each result with a select (CMP, or SGE/LRP in the vertex program); a `call`
  is inlined; a `while` loop and a `for` with a traced bound are refused in one line naming the
  construct and the effect's line;
* ints and uints are floats: add, sub, mul, comparisons, min/max/abs/sign/clamp and conversions
  are exact while every value stays below 2^24 in magnitude (the float mantissa); to_int is
  FLR(|x|) with x's sign, int div and rem are built from FLR with a correction step, so they are
  exact there too; integer bit operations (and/or/xor/not on ints, shl, shr) are refused;
* bools are comparisons where a select or a discard reads them, and 0/1 floats in between
  (and is a product, or a max, not 1 - x);
* local arrays, structs and tuples are Python tuples of their leaves during the rewrite, so a
  constant index or a field costs nothing; a dynamic index into a local array (or any array in
  the fragment program) is a chain of selects, one per element after the first, which also
  clamps the index as the IR says; in the vertex program a dynamic index straight into a uniform
  array stays an `index` node that the selector writes with ARL and relative addressing;
* a uniform array or struct is laid out in consecutive program.local registers, one per leaf
  vector or scalar and one per matrix row (`registers`); a constant index reads a leaf that is
  an ordinary uniform named by its path ("lights[2].position"), placed in that block;
* the discard output becomes a float that is negative exactly where the fragment is discarded
  (what KIL tests), and colour outputs narrower than vec4 are widened with (0, 0, 1).

A stage with none of these is returned unchanged, so programs without them emit as before.
"""
from __future__ import annotations

import weakref
from dataclasses import replace

from dsl.ir import Node, Program, Stage, const, input_node, regions
from dsl.ops import REGION_OPS
from dsl.types import FLOAT, INT, Type, float_type

from .common import BackendError

# a leaf of a uniform aggregate -> (the aggregate's input node, its first register in the block)
AGGREGATE_LEAVES: "weakref.WeakKeyDictionary[Node, tuple[Node, int]]" = weakref.WeakKeyDictionary()

_COMPARISONS = {"lt": "ge", "ge": "lt", "gt": "le", "le": "gt", "eq": "ne", "ne": "eq"}


def registers(t: Type) -> int:
    """program.local registers a uniform of type t occupies: a row per matrix row, one per vector
    or scalar, the sum over an aggregate's members."""
    if t.is_array:
        return t.length * registers(t.element)
    if t.is_struct or t.is_tuple:
        return sum(registers(f) for _, f in t.fields)
    return t.shape[0] if t.is_matrix else 1


def field_offset(t: Type, position: int) -> int:
    return sum(registers(f) for _, f in t.fields[:position])


def needs_flattening(stage: Stage) -> bool:
    for node in stage.nodes():
        if node.op in REGION_OPS or node.op == "param" or node.type.is_int or node.type.is_aggregate:
            return True
        if node.type.is_bool and node.op not in _COMPARISONS and not node.is_const:
            return True
    return any(o.role == "discard" or (o.role == "color" and o.node.type.size != 4) for o in stage.outputs)


def refuse(node: Node, what: str) -> BackendError:
    return BackendError(f"{node.loc or '<effect>'}: {what} cannot be written for the arb target")


class _Scope:
    """Values bound inside one unrolled iteration, branch-free function body or the stage."""

    __slots__ = ("memo", "keys", "parent")

    def __init__(self, bound: dict, parent: "_Scope | None"):
        self.memo: dict = dict(bound)
        self.keys = frozenset(bound)
        self.parent = parent


def _make(op: str, *args: Node, loc=None, attr=None) -> Node:
    return Node.make(op, args, None, attr, loc)


def _f(value: float, loc=None) -> Node:
    return const(float(value), FLOAT, loc)


class Flattener:
    def __init__(self, stage: Stage):
        self.stage_in = stage
        self.kind = stage.kind
        self.bits: set[Node] = set()  # 0/1 floats that stand for bools (as_bool)
        self.free: dict[Node, frozenset] = {}
        for node in stage.nodes():  # operands and region bodies before users
            if node.op == "param":
                self.free[node] = frozenset((node,))
                continue
            free = frozenset().union(*(self.free[a] for a in node.args)) if node.args else frozenset()
            if node.op in REGION_OPS:
                for r in regions(node):
                    inner = frozenset().union(*(self.free[x] for x in r.results)) if r.results else frozenset()
                    free |= inner - frozenset(r.params)
            self.free[node] = free
        self.root = _Scope({}, None)
        self.inputs: dict[Node, Node] = {}  # declared input -> the input the lowered stage reads

    # ---- walking
    def _owner(self, node: Node, scope: _Scope) -> _Scope:
        free = self.free.get(node, frozenset())
        while scope.parent is not None and not (free & scope.keys):
            scope = scope.parent
        return scope

    def value(self, root: Node, scope: _Scope):
        """The flattened value of `root`: a Node, or a tuple of values for an aggregate."""
        scope = self._owner(root, scope)
        if root in scope.memo:
            return scope.memo[root]
        stack = [(root, False)]
        while stack:
            node, ready = stack.pop()
            if node in scope.memo:
                continue
            if ready:
                scope.memo[node] = self._one(node, scope)
                continue
            stack.append((node, True))
            for a in reversed(node.args):
                owner = self._owner(a, scope)
                if owner is scope:
                    if a not in scope.memo:
                        stack.append((a, False))
                else:
                    self.value(a, owner)
        return scope.memo[root]

    # ---- bools
    def as01(self, b: Node, loc=None) -> Node:
        """A bool (comparison or bool constant) as a float 0/1 of its size."""
        if b.is_const:
            return const(tuple(1.0 if v else 0.0 for v in b.attr), float_type(b.type.size), loc)
        if b.op == "gt" and b.args[1].is_splat(0.0) and b.args[0] in self.bits:
            return b.args[0]
        if b.op in ("ge", "le"):  # a >= b is SGE a, b: one instruction (step(edge, x) is x >= edge)
            x, edge = b.args if b.op == "ge" else b.args[::-1]
            return _make("step", edge, x, loc=loc)
        one, zero = const(1.0, float_type(b.type.size)), const(0.0, float_type(b.type.size))
        return _make("select", b, one, zero, loc=loc)

    def as_bool(self, x: Node, loc=None) -> Node:
        """The bool a 0/1 float stands for, remembered so as01 reads the float back."""
        self.bits.add(x)
        return _make("gt", x, const(0.0, FLOAT), loc=loc)

    # ---- one node
    def _one(self, node: Node, scope: _Scope):
        op, loc = node.op, node.loc
        args = [self.value(a, scope) for a in node.args] if op not in REGION_OPS else None
        if op == "param":
            raise refuse(node, f"parameter {node.attr[2]} outside its region (internal)")
        if op == "input":
            return self._input(node)
        if op == "const":
            if node.type.is_int:
                return const(tuple(float(v) for v in node.attr), float_type(node.type.size), loc)
            return node
        if op in REGION_OPS:
            return self._region(node, scope)
        if op in ("index", "set_index", "field", "get", "make_array", "make_struct"):
            return self._aggregate(node, args)
        if op == "select":
            return self._select(args[0], args[1], args[2], loc)
        t0 = node.args[0].type if node.args else None
        if op in ("and", "or", "xor", "not"):
            if not node.type.is_bool:
                raise refuse(node, f"the integer bit operation {op} (ARB computes integers as floats)")
            return self._logic(op, args, loc)
        if op in ("shl", "shr"):
            raise refuse(node, f"the integer shift {op} (ARB computes integers as floats)")
        if op in ("eq", "ne"):
            if t0.is_bool:
                d = _make("abs", _make("sub", self.as01(args[0], loc), self.as01(args[1], loc), loc=loc), loc=loc)
                return _make("gt" if op == "ne" else "le", d, const(0.0, FLOAT), loc=loc)
            return _make(op, *args, loc=loc)
        if op.startswith("to_"):
            return self._convert(node, args[0])
        if op == "div" and t0.is_int:
            return self._int_divide(args[0], args[1], loc)[0]
        if op == "rem":
            return self._int_divide(args[0], args[1], loc)[1]
        if op in ("swizzle", "construct"):
            if node.type.is_bool:
                return self.as_bool(_make(op, *(self.as01(a, loc) for a in args), loc=loc, attr=node.attr), loc)
            return _make(op, *args, loc=loc, attr=node.attr)
        if op in ("texture_size", "texel_fetch"):  # their int operands would turn float below
            raise refuse(node, f"{op} (ARB has no texture size query and no integer texel fetch)")
        if any(isinstance(a, tuple) for a in args):
            raise refuse(node, f"{op} of an array or struct")
        # every other op is float arithmetic already: arb_lower lowers (or refuses) it
        return Node.make(op, tuple(args), None, node.attr, loc)

    def _input(self, node: Node):
        role, name = node.attr
        t = node.type
        if t.is_aggregate:
            if role != "uniform":
                raise refuse(node, f"the {role} {name} of type {t.name}")
            return self._uniform_leaves(node, name, t, 0)
        if t.is_texture or t.is_float:
            return node
        if role == "varying" and t.is_int:
            raise refuse(node, f"the flat {t.name} varying {name} (ARB interpolates every texcoord)")
        made = input_node(role, name, float_type(t.size), node.loc)
        self.inputs[node] = made
        return self.as_bool(made, node.loc) if t.is_bool else made

    def _uniform_leaves(self, root: Node, path: str, t: Type, offset: int):
        if t.is_array:
            step = registers(t.element)
            return tuple(self._uniform_leaves(root, f"{path}[{k}]", t.element, offset + k * step)
                         for k in range(t.length))
        if t.is_struct:
            return tuple(self._uniform_leaves(root, f"{path}.{f}", ft, offset + field_offset(t, i))
                         for i, (f, ft) in enumerate(t.fields))
        kind = t if t.is_float else (float_type(t.size) if t.is_vector or t.is_scalar else t)
        leaf = input_node("uniform", path, kind, root.loc)
        AGGREGATE_LEAVES[leaf] = (root, offset)
        return self.as_bool(leaf, root.loc) if t.is_bool else leaf

    def _select(self, c: Node, a, b, loc):
        if isinstance(a, tuple):
            return tuple(self._select(c, x, y, loc) for x, y in zip(a, b))
        if c.is_const and len(set(c.attr)) == 1:
            return a if c.attr[0] else b
        if a.type.is_matrix or a.type.is_texture:  # CMP chooses vectors: a matrix would be a select per row
            raise BackendError(f"{loc or '<effect>'}: a {a.type.name} chosen per sample (by a branch or a dynamic "
                               f"index in the {self.kind} program) cannot be written for the arb target")
        if a.type.is_bool:
            return self.as_bool(_make("select", c, self.as01(a, loc), self.as01(b, loc), loc=loc), loc)
        return _make("select", c, a, b, loc=loc)

    def _logic(self, op: str, args, loc) -> Node:
        if op == "not":
            (p,) = args
            if p.op in _COMPARISONS and p.args[0] not in self.bits:
                return _make(_COMPARISONS[p.op], *p.args, loc=loc)
            if p.is_const:
                return const(tuple(not v for v in p.attr), p.type, loc)
            return self.as_bool(_make("sub", const(1.0, float_type(p.type.size)), self.as01(p, loc), loc=loc), loc)
        x, y = (self.as01(a, loc) for a in args)
        if op == "and":
            made = _make("mul", x, y, loc=loc)
        elif op == "or":
            made = _make("max", x, y, loc=loc)
        else:
            made = _make("abs", _make("sub", x, y, loc=loc), loc=loc)
        return self.as_bool(made, loc)

    def _convert(self, node: Node, x: Node) -> Node:
        kind = node.op[3:]
        source = node.args[0].type
        loc = node.loc
        if kind == "bool":
            return x if source.is_bool else _make("ne", x, const(0.0, FLOAT), loc=loc)
        if source.is_bool:
            return self.as01(x, loc)
        if kind == "float" or source.scalar == kind:
            return x
        if source.is_int:  # int <-> uint
            if kind == "int":
                return x  # a uint below 2^31 is the same int
            raise refuse(node, "to_uint of an int (a negative int wraps to a uint no ARB float holds)")
        if kind == "uint":  # toward zero, negatives to 0 as the interpreter does
            return _make("floor", _make("max", x, const(0.0, FLOAT), loc=loc), loc=loc)
        whole = _make("floor", _make("abs", x, loc=loc), loc=loc)
        return _make("select", _make("lt", x, const(0.0, FLOAT), loc=loc), _make("neg", whole, loc=loc), whole,
                     loc=loc)

    def _int_divide(self, a: Node, b: Node, loc) -> tuple[Node, Node]:
        """C's a / b and a % b on integral floats (exact below 2^24): q = FLR(|a| * RCP(|b|)),
        corrected by one either way from the remainder, then given the sign of a * b; x / 0 and
        x % 0 are 0, as the interpreter says."""
        size = max(a.type.size, b.type.size)
        zero = const(0.0, float_type(size))
        one = const(1.0, float_type(size))
        ma, mb = _make("abs", a, loc=loc), _make("abs", b, loc=loc)
        q = _make("floor", _make("mul", ma, _make("rcp", mb, loc=loc), loc=loc), loc=loc)
        r = _make("sub", ma, _make("mul", q, mb, loc=loc), loc=loc)
        q = _make("add", q, _make("select", _make("ge", r, mb, loc=loc), one, zero, loc=loc), loc=loc)
        q = _make("sub", q, _make("select", _make("lt", r, zero, loc=loc), one, zero, loc=loc), loc=loc)
        negative = _make("lt", _make("mul", a, b, loc=loc), zero, loc=loc)
        q = _make("select", negative, _make("neg", q, loc=loc), q, loc=loc)
        by_zero = _make("eq", b, zero, loc=loc)
        rem = _make("sub", a, _make("mul", b, q, loc=loc), loc=loc)
        return _make("select", by_zero, zero, q, loc=loc), _make("select", by_zero, zero, rem, loc=loc)

    # ---- aggregates
    def _aggregate(self, node: Node, args):
        op, loc = node.op, node.loc
        if op in ("make_array", "make_struct"):
            return tuple(args)
        if op == "field":
            return args[0][node.attr[1]]
        if op == "get":
            return args[0][node.attr]
        array, index = args[0], args[1]
        n = len(array)
        if index.is_const:
            k = min(max(int(index.attr[0]), 0), n - 1)
            if op == "index":
                return array[k]
            return tuple(args[2] if j == k else e for j, e in enumerate(array))
        if op == "set_index":
            chosen = []
            for j, e in enumerate(array):
                if j == 0:
                    test = _make("le", index, _f(0.0), loc=loc)
                elif j == n - 1:
                    test = _make("ge", index, _f(n - 1), loc=loc)
                else:
                    test = _make("eq", index, _f(j), loc=loc)
                chosen.append(self._select(test, args[2], e, loc))
            return tuple(chosen)
        source = node.args[0]
        if self.kind == "vertex" and source.is_input and source.attr[0] == "uniform":
            # ARBvp1.0's relative addressing: the selector writes ARL and bones[A0.x + n]
            clamped = _make("min", _make("max", index, _f(0.0), loc=loc), _f(n - 1), loc=loc)
            return self._relative(_make("index", source, _make("to_int", clamped, loc=loc), loc=loc))
        picked = array[0]
        for j in range(1, n):
            picked = self._select(_make("ge", index, _f(j), loc=loc), array[j], picked, loc)
        return picked

    def _relative(self, node: Node):
        """An element read through a dynamic index, as leaves the selector can address."""
        t = node.type
        if t.is_array:
            return tuple(self._relative(_make("index", node, const(k, INT), loc=node.loc)) for k in range(t.length))
        if t.is_struct:
            return tuple(self._relative(_make("field", node, loc=node.loc, attr=(f, i)))
                         for i, (f, _ft) in enumerate(t.fields))
        if t.is_texture:
            raise refuse(node, f"a {t.name} read from a uniform array through a dynamic index")
        if t.is_int or t.is_bool:  # the host sets every local as floats: read as one, a bool as 0/1
            read = _make("to_float", node, loc=node.loc)
            return self.as_bool(read, node.loc) if t.is_bool else read
        return node

    # ---- control flow
    def _region(self, node: Node, scope: _Scope):
        op, loc = node.op, node.loc
        if op == "while":
            raise refuse(node, "a while_loop (a data-dependent loop: ARB has no branches)")
        if op == "call":
            f = node.attr
            actual = [self.value(a, scope) for a in node.args]
            inner = _Scope(dict(zip(f.body.params, actual)), scope)
            return self.value(f.body.results[0], inner)
        if op == "cond":
            pred = self.value(node.args[0], scope)
            then, other = node.attr
            a = tuple(self.value(r, scope) for r in then.results)
            if pred.is_const:
                return a if pred.attr[0] else tuple(self.value(r, scope) for r in other.results)
            b = tuple(self.value(r, scope) for r in other.results)
            return self._select(pred, a, b, loc)
        low, high = (self.value(a, scope) for a in node.args[:2])
        if not (low.is_const and high.is_const):
            raise refuse(node, "a fori_loop with a traced bound (ARB unrolls only loops whose bounds are constants)")
        (body,) = node.attr
        carried = tuple(self.value(a, scope) for a in node.args[2:])
        for i in range(int(low.attr[0]), int(high.attr[0])):
            inner = _Scope(dict(zip(body.params, (_f(i), *carried))), scope)
            carried = tuple(self.value(r, inner) for r in body.results)
        return carried

    # ---- the stage
    def run(self) -> Stage:
        outputs = []
        for out in self.stage_in.outputs:
            value = self.value(out.node, self.root)
            if out.role == "discard":
                kill = self._kill(value, out.node.loc)
                if kill is not None:
                    outputs.append(replace(out, node=kill))
                continue
            if value.type.is_bool:
                raise refuse(out.node, f"a bool {out.role} output")
            if out.role == "color" and value.type.size != 4:
                rest = (0.0, 0.0, 1.0)[value.type.size - 1:]
                value = _make("construct", value, const(rest, float_type(len(rest))), loc=out.node.loc)
            elif out.role == "varying" and out.node.type.is_int:
                raise refuse(out.node, f"the flat {out.node.type.name} varying {out.name} (ARB interpolates every "
                             f"texcoord)")
            outputs.append(replace(out, node=value))
        inputs = []
        for node in self.stage_in.inputs:
            inputs.append(self.inputs.get(node, node))
        return replace(self.stage_in, inputs=tuple(inputs), outputs=tuple(outputs))

    def _kill(self, b: Node, loc) -> Node | None:
        """A float negative exactly where b holds, or None where b never holds."""
        if b.is_const:
            return None if not any(b.attr) else _f(-1.0, loc)
        if b.op == "lt" and b.args[0] not in self.bits:
            return _make("sub", *b.args, loc=loc)
        if b.op == "gt" and b.args[0] not in self.bits:
            return _make("sub", b.args[1], b.args[0], loc=loc)
        return _make("neg", self.as01(b, loc), loc=loc)


def flatten_stage(stage: Stage) -> Stage:
    if not needs_flattening(stage):
        return stage
    return Flattener(stage).run()


def flatten_program(program: Program) -> Program:
    return replace(program, vertex=flatten_stage(program.vertex), fragment=flatten_stage(program.fragment))
