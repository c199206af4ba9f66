"""The IR: immutable, hash-consed nodes; stages and programs; a stable text form; validation.

Nodes are interned when built: two requests for the same op on the same operands with the same
attribute return the same object, so common subexpressions are shared as they are traced and
identity comparison is structural comparison. A node remembers where in the effect's source it
was first made (`loc`), which does not take part in its identity.
"""
from __future__ import annotations

import contextlib
import contextvars
import math
import weakref
from dataclasses import dataclass, field, replace
from typing import Any, Iterable

from . import ops as ops_
from .types import Type

_INTERNED: "weakref.WeakValueDictionary[tuple, Node]" = weakref.WeakValueDictionary()
_serial = 0


def _attr_key(op: str, attr: Any) -> Any:
    if op == "const":
        # float.hex keeps 0.0 apart from -0.0 and makes NaN equal to itself; ints and bools stay
        return tuple(x if isinstance(x, int) else float(x).hex() for x in attr)
    return attr


@dataclass(frozen=True)
class Region:
    """A body of structured control flow or of a function: parameter leaves (op "param") and
    the results computed from them. A region may read values made outside it (captures); a
    function's body may read only its parameters, constants, uniforms and textures."""

    params: tuple["Node", ...]
    results: tuple["Node", ...]


@dataclass(frozen=True)
class Function:
    """A user function: emitted once where the target has functions, called from each use."""

    name: str
    body: Region

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.attr[2] for p in self.body.params)


def regions(node: "Node") -> tuple[Region, ...]:
    """The regions a node holds in its attribute (none for an op without control flow)."""
    if node.op in ops_.REGION_OPS:
        return (node.attr.body,) if node.op == "call" else tuple(node.attr)
    return ()


def with_regions(node: "Node", mapped: tuple[Region, ...]) -> "Node":
    """`node` with its regions replaced (in the order `regions` gives them)."""
    if mapped == regions(node):
        return node
    attr = replace(node.attr, body=mapped[0]) if node.op == "call" else tuple(mapped)
    return Node.make(node.op, node.args, None, attr, node.loc)


_param_serial = 0


def param(type: Type, index: int, name: str, loc: str | None = None) -> "Node":
    """A fresh parameter leaf: distinct from every other, whatever its type and name."""
    global _param_serial
    _param_serial += 1
    return Node.make("param", (), type, (_param_serial, index, name), loc)


# Where the effect made each value belongs to one trace, as its names do (dsl.trace.naming): equal
# nodes are shared by every effect traced in the process, so a node's own `first_loc` is only
# where anything first made it. Inside a trace's scope (tracing, passes, emitting, reports on its
# program) `loc` is where that trace made it, or None where it made it with no line; a program
# built by hand, with no trace, has no scope and answers with `first_loc`.
_LOCATIONS: "contextvars.ContextVar[dict | None]" = contextvars.ContextVar("shadeonce_locations", default=None)


# type rules are pure functions of (op, operand types, attribute): remembered, since tracing, every
# pass and validation ask them again for every node they build or check
_INFERRED: dict = {}


def infer(op: str, types: tuple[Type, ...], attr: Any = None) -> Type:
    """dsl.ops.infer, remembered; a type mistake is raised every time it is asked."""
    if op in ops_.REGION_OPS:  # its attribute holds the regions: remembering it would keep them alive
        return ops_.infer(op, types, attr)
    key = (op, types, _attr_key(op, attr))
    try:
        return _INFERRED[key]
    except KeyError:
        result = _INFERRED[key] = ops_.infer(op, types, attr)
        return result
    except TypeError:  # an attribute that cannot be a key
        return ops_.infer(op, types, attr)


class Node:
    """One value of the IR. Build with `Node.make`; never mutate."""

    __slots__ = ("op", "args", "type", "attr", "first_loc", "serial", "__weakref__")

    op: str
    args: tuple["Node", ...]
    type: Type
    attr: Any
    first_loc: str | None
    serial: int

    @property
    def loc(self) -> str | None:
        """file:line of the effect where the current trace made this value (see _LOCATIONS)."""
        scope = _LOCATIONS.get()
        return self.first_loc if scope is None else scope.get(self)

    @staticmethod
    def make(op: str, args: Iterable["Node"] = (), type: Type | None = None, attr: Any = None,
             loc: str | None = None) -> "Node":
        args = tuple(args)
        if type is None:
            type = infer(op, tuple(a.type for a in args), attr)
        key = (op, args, type, _attr_key(op, attr))
        node = _INTERNED.get(key)
        if node is not None:
            if node.first_loc is None and loc is not None:
                object.__setattr__(node, "first_loc", loc)
        else:
            global _serial
            _serial += 1
            node = object.__new__(Node)
            for name, value in (("op", op), ("args", args), ("type", type), ("attr", attr), ("first_loc", loc),
                                ("serial", _serial)):
                object.__setattr__(node, name, value)
            _INTERNED[key] = node
        scope = _LOCATIONS.get()
        if scope is not None and loc is not None:
            scope.setdefault(node, loc)
        return node

    def __setattr__(self, name, value):
        raise AttributeError("IR nodes are immutable")

    def __repr__(self) -> str:
        return f"Node({self.op}, {self.type.name}, attr={self.attr!r}, #{self.serial})"

    # ---- conveniences used by passes
    @property
    def is_const(self) -> bool:
        return self.op == "const"

    @property
    def is_input(self) -> bool:
        return self.op == "input"

    def is_splat(self, value: float) -> bool:
        """A constant whose every component equals `value`."""
        return self.op == "const" and all(x == value for x in self.attr)

    def with_args(self, args: tuple["Node", ...]) -> "Node":
        if args == self.args:
            return self
        return Node.make(self.op, args, None if self.op not in ops_.LEAVES else self.type, self.attr, self.loc)


def const(value, type: Type, loc: str | None = None) -> Node:
    """A constant of `type`: a number is splatted to every component. Int and uint constants
    wrap to 32 bits, as the targets' arithmetic does."""
    if isinstance(value, (int, float, bool)) or hasattr(value, "dtype"):
        value = (value,) * type.size
    if type.is_bool:
        value = tuple(bool(v) for v in value)
    elif type.scalar == "int":
        value = tuple((int(v) + 2 ** 31) % 2 ** 32 - 2 ** 31 for v in value)
    elif type.scalar == "uint":
        value = tuple(int(v) % 2 ** 32 for v in value)
    else:
        value = tuple(float(v) for v in value)
    if len(value) != type.size:
        raise ValueError(f"constant {value} does not fit {type.name}")
    return Node.make("const", (), type, value, loc)


def input_node(role: str, name: str, type: Type, loc: str | None = None) -> Node:
    """A stage input: role is attribute, uniform, varying or texture."""
    return Node.make("input", (), type, (role, name), loc)


# ----- stages and programs -----------------------------------------------------------------

OUTPUT_ROLES = ("position", "varying", "color", "discard")


@dataclass(frozen=True)
class Output:
    name: str
    role: str  # "position" (vertex clip position), "varying" (to the fragment stage), "color", or
    # "discard": a bool, the fragment is discarded where it holds (written once, as "discard")
    node: Node


@dataclass(frozen=True)
class Stage:
    """One shader stage: its declared inputs (in declaration order) and its outputs."""

    kind: str  # "vertex" or "fragment"
    inputs: tuple[Node, ...]
    outputs: tuple[Output, ...]

    def output(self, name: str) -> Output:
        for out in self.outputs:
            if out.name == name:
                return out
        raise KeyError(name)

    def with_nodes(self, nodes: Iterable[Node]) -> "Stage":
        return replace(self, outputs=tuple(replace(o, node=n) for o, n in zip(self.outputs, nodes)))

    def nodes(self) -> list[Node]:
        """Every node reachable from the outputs, operands before users, in a stable order."""
        # a stage is immutable, and passes and writers ask for its order many times
        order = self.__dict__.get("_order")
        if order is None:
            order = tuple(topological([o.node for o in self.outputs]))
            object.__setattr__(self, "_order", order)
        return list(order)

    def used_inputs(self) -> list[Node]:
        reachable = {id(n) for n in self.nodes() if n.is_input}
        return [n for n in self.inputs if id(n) in reachable]

    def inputs_of(self, role: str) -> list[Node]:
        return [n for n in self.inputs if n.attr[0] == role]


@dataclass(frozen=True)
class Program:
    """An effect traced for one scene: a vertex and a fragment stage that agree on varyings."""

    name: str
    scene: str
    vertex: Stage
    fragment: Stage
    notes: tuple[str, ...] = field(default=())  # what specialization removed, for reports
    # uniforms the host computes from the user's uniforms (preshaders): (name, expression) where the
    # expression's inputs are the user's uniforms; the stages read `name` as an ordinary uniform
    derived: tuple[tuple[str, Node], ...] = field(default=())
    # the domain names the trace gave values (dsl.trace.named) and where it made them, shared by
    # the programs passes derive from it; not part of the program's meaning
    names: dict = field(default_factory=dict, compare=False, repr=False)
    locations: dict | None = field(default=None, compare=False, repr=False)
    # the input domains the effect declared, {(role, name): facts} (dsl.domain): what check,
    # stability and the guards may assume of each input; not part of the program's meaning
    domains: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def stages(self) -> tuple[Stage, Stage]:
        return (self.vertex, self.fragment)

    def stage(self, kind: str) -> Stage:
        return self.vertex if kind == "vertex" else self.fragment


def topological(roots: Iterable[Node]) -> list[Node]:
    """Post-order over `roots` (operands left to right): deterministic for a given graph.

    An explicit stack, so any depth: a node is pushed once to open it (its unfinished operands
    go on top, the leftmost uppermost) and once more to finish it; an operand reached again
    before it is finished is finished where the left-to-right walk first completes it."""
    order: list[Node] = []
    done: set[Node] = set()  # nodes hash by identity
    for root in roots:
        if root in done:
            continue
        stack: list[tuple[Node, bool]] = [(root, False)]
        while stack:
            node, opened = stack.pop()
            if node in done:
                continue
            if opened:
                done.add(node)
                order.append(node)
                continue
            stack.append((node, True))
            args = node.args
            if node.op in _REGION_OPS:  # a region's params and results come before the node holding it
                args = tuple(x for r in regions(node) for x in (*r.params, *r.results)) + args
            if args:
                stack.extend((a, False) for a in reversed(args) if a not in done)
    return order


_REGION_OPS = ops_.REGION_OPS


def param_dependence(nodes: list[Node]) -> dict[int, frozenset]:
    """For each node (by id), the region parameters it depends on. A region node depends on what
    its operands and bodies depend on, less its own parameters: what it captures from the
    regions around it."""
    deps: dict[int, frozenset] = {}
    empty = frozenset()
    for node in nodes:
        if node.op == "param":
            deps[id(node)] = frozenset((id(node),))
            continue
        d = empty
        for a in node.args:
            da = deps[id(a)]
            if da:
                d = d | da
        if node.op in _REGION_OPS:
            own = {id(p) for r in regions(node) for p in r.params}
            inner = frozenset(x for r in regions(node) for res in r.results for x in deps[id(res)])
            d = d | (inner - own)
        deps[id(node)] = d
    return deps


def use_counts(stage: Stage) -> dict[int, int]:
    """How many times each node (by id) is an operand or an output: the one basis for naming temporaries."""
    counts = stage.__dict__.get("_use_counts")  # a stage is immutable: counted once
    if counts is None:
        counts = {}
        for node in stage.nodes():
            for a in node.args:
                key = id(a)
                counts[key] = counts.get(key, 0) + 1
        for out in stage.outputs:
            counts[id(out.node)] = counts.get(id(out.node), 0) + 1
        object.__setattr__(stage, "_use_counts", counts)
    return dict(counts)


# ----- text form ----------------------------------------------------------------------------

def format_number(x: float) -> str:
    """The shortest text that reads back as the same double, always with a decimal point."""
    if math.isnan(x) or math.isinf(x):
        return repr(x)
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def _attr_text(node: Node) -> str:
    if node.op == "const":
        if node.type.is_bool:
            return "(" + ", ".join("true" if v else "false" for v in node.attr) + ")"
        if node.type.is_int:
            return "(" + ", ".join(str(v) for v in node.attr) + ")"
        return "(" + ", ".join(format_number(v) for v in node.attr) + ")"
    if node.op == "input":
        return f"{node.attr[0]} {node.attr[1]}"
    if node.op == "swizzle":
        return "." + "".join("xyzw"[i] for i in node.attr)
    if node.op == "param":
        return f"{node.attr[1]} {node.attr[2]}"
    if node.op == "make_struct":
        return node.attr.name
    if node.op == "field":
        return "." + node.attr[0]
    if node.op in _REGION_OPS:
        return ""  # the regions are written after the operands (stage_text)
    if node.attr is not None:
        return repr(node.attr)
    return ""


def type_text(t: Type) -> str:
    """A type's name, and a texture's sampler state where it declares one (so the text, the cache's
    key, changes with it)."""
    if t.sampler is None:
        return t.name
    state = t.sampler
    border = ", ".join(format_number(c) for c in state.border)
    return f"{t.name} {{filter {state.filter or 'default'}, wrap {state.wrap}, border ({border})}}"


def stage_text(stage: Stage, with_locations: bool = False) -> str:
    """The stage as a flat list of equations, one per line: stable, readable, diffable."""
    names: dict[int, str] = {}
    count = 0
    lines = [f"stage {stage.kind}"]
    for node in stage.inputs:
        lines.append(f"  in {node.attr[0]} {node.attr[1]}: {type_text(node.type)}")
    for node in stage.nodes():
        if node.is_input:
            names[id(node)] = node.attr[1]
            continue
        name = f"%{count}"
        count += 1
        names[id(node)] = name
        operands = ", ".join(names[id(a)] for a in node.args)
        attr = _attr_text(node)
        if node.op in _REGION_OPS:
            operands += "".join(_region_text(node, r, names) for r in regions(node))
        rhs = " ".join(p for p in (node.op, attr, operands) if p)
        line = f"  {name}: {node.type.name} = {rhs}"
        if with_locations and node.loc:
            line += f"    # {node.loc}"
        lines.append(line)
    for out in stage.outputs:
        lines.append(f"  out {out.role} {out.name} = {names[id(out.node)]}")
    return "\n".join(lines) + "\n"


def _region_text(node: Node, region: Region, names: dict) -> str:
    params = ", ".join(names[id(p)] for p in region.params)
    results = ", ".join(names[id(r)] for r in region.results)
    head = f" {node.attr.name}" if node.op == "call" else ""
    return f"{head} {{({params}) -> ({results})}}"


@contextlib.contextmanager
def scoped(variable: contextvars.ContextVar, value):
    """`variable` holds `value` for the duration: one trace's side tables (locations, declared domains)."""
    token = variable.set(value)
    try:
        yield
    finally:
        variable.reset(token)


def locations_in(locations: dict | None):
    """Node.loc answers from, and Node.make records into, one trace's `locations`, for the duration."""
    return scoped(_LOCATIONS, locations)


def program_text(program: Program, with_locations: bool = False) -> str:
    with locations_in(program.locations):
        return _program_text(program, with_locations)


def _program_text(program: Program, with_locations: bool) -> str:
    head = f"program {program.name} scene {program.scene}\n"
    derived = "".join(f"derived uniform {name}: {node.type.name} = {expression_text(node)}\n"
                      for name, node in program.derived)
    return head + derived + "".join(stage_text(s, with_locations) for s in program.stages)


def expression_text(node: Node) -> str:
    """A one-line formula for a small expression, e.g. rcp(cos(mul(threshold_deg, 0.0174...)))."""
    text: dict[Node, str] = {}
    for n in topological([node]):  # operands first: no recursion on the expression's depth
        if n.is_input:
            text[n] = n.attr[1]
        elif n.is_const:
            values = _attr_text(n)
            text[n] = values[1:-1] if n.type.size == 1 else f"{n.type.name}{values}"
        elif n.op == "swizzle":
            text[n] = text[n.args[0]] + _attr_text(n)
        else:
            inner = ", ".join(text[a] for a in n.args)
            text[n] = f"{n.type.name}({inner})" if n.op == "construct" else f"{n.op}({inner})"
    return text[node]


# ----- validation ---------------------------------------------------------------------------

class IRError(Exception):
    """The IR broke one of its own invariants: a bug in a pass, never a user mistake."""


def validate_stage(stage: Stage) -> None:
    declared = {id(n) for n in stage.inputs}
    names = [n.attr[1] for n in stage.inputs]
    if len(set(names)) != len(names):
        raise IRError(f"{stage.kind}: an input name is declared twice: {names}")
    out_names = [o.name for o in stage.outputs]
    if len(set(out_names)) != len(out_names):
        raise IRError(f"{stage.kind}: an output name is written twice: {out_names}")
    for node in stage.nodes():
        if node.op not in ops_.OPS:
            raise IRError(f"unknown op {node.op}")
        if node.op == "param":
            continue
        if node.is_input:
            if id(node) not in declared:
                raise IRError(f"{stage.kind}: input {node.attr[1]} is used but not declared")
            if stage.kind == "vertex" and node.attr[0] == "varying":
                raise IRError("the vertex stage cannot read varyings")
            if stage.kind == "fragment" and node.attr[0] == "attribute":
                raise IRError("the fragment stage cannot read vertex attributes")
            continue
        if node.is_const:
            if len(node.attr) != node.type.size:
                raise IRError(f"constant {node.attr} does not fit {node.type.name}")
            continue
        expected = infer(node.op, tuple(a.type for a in node.args), node.attr)
        if expected != node.type:
            raise IRError(f"{node.op} is typed {node.type.name}, its operands give {expected.name}")
        if stage.kind == "vertex" and node.op in ops_.DERIVATIVE_OPS:
            raise IRError("derivatives exist only in the fragment stage")
    for out in stage.outputs:
        if out.role not in OUTPUT_ROLES:
            raise IRError(f"unknown output role {out.role}")


def validate(program: Program) -> None:
    """Check every invariant that backends rely on, for both stages and their interface."""
    validate_stage(program.vertex)
    validate_stage(program.fragment)
    if [o.role for o in program.vertex.outputs].count("position") != 1:
        raise IRError("the vertex stage must write the clip position exactly once")
    written = {o.name: o.node.type for o in program.vertex.outputs if o.role == "varying"}
    for node in program.fragment.inputs_of("varying"):
        name = node.attr[1]
        if name not in written:
            raise IRError(f"the fragment stage reads varying {name}, which the vertex stage does not write")
        if written[name] != node.type:
            raise IRError(f"varying {name} is written as {written[name].name} and read as {node.type.name}")

