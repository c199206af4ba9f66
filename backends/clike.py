"""The one writer of the C-like targets (GLSL, HLSL, WGSL): expressions, statements, temporaries, names.

What differs between the three is data in a `Dialect` (type names, constructor and splat
spelling, literals, reserved words, how a texture is sampled (its texture_call), which operators need operands of
one shape); the writer itself is shared. Ops are spelled from their row in dsl.ops.OPS: the
dialect's own key in `spell`, else the row's `infix` operator, else the shared "c" spelling. An op
with none of these is one the dialect lacks, and the writer refuses it with a BackendError that
names the op, the target and the effect's line.

Whether a value gets a named temporary is decided here and only here (`temporaries`): a node
that costs an instruction and whose text would appear more than once, or that the effect gave a
name, gets one; inputs, constants, swizzles and constructors are free and written inline.
"""
from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, field
from typing import Callable, Mapping

import jinja2

from dsl.interp import mipmapped_textures
from dsl.ir import Function, Node, Output, Stage, const, format_number, regions
from dsl.ops import OPS, TEXTURE_OPS
from dsl.passes.rewrite import rewrite_program
from dsl.trace import name_of
from dsl.types import INT, UINT, Type, like, texture_kind

from .common import FLOW_OPS, QUAD_OPS, BackendError, Counts, Schedule, schedule

# written inline, costing nothing: a region's parameter and a member of a region's result are
# the variables a statement of control flow declares; a flow node itself is a statement
FREE_OPS = frozenset({"input", "const", "swizzle", "construct", "param", "get"}) | FLOW_OPS
WRITER_OPS = FLOW_OPS | {"call", "param", "get"}  # written by the writer's own code, never spelled from a row
AGGREGATE_EXPRESSIONS = frozenset({"index", "field", "make_array", "make_struct"})
# always a declared temporary: HLSL builds arrays and structs only in declarations, a set_index is a
# copy and a store, and a named local array reads as the effect's own
DECLARED_OPS = frozenset({"make_array", "make_struct", "set_index"})
MANGLE_PREFIX = "so_"  # the DSL forbids user names with this prefix, so mangled names never collide
PRIMARY = 10  # precedence of names, calls, constructors and parenthesized text
UNARY = 6
MAX_INLINE_DEPTH = 24  # deepest inline nesting of one statement (see temporaries)
MAX_LINE = 120  # the widest emitted line: a longer statement has parts split off into temporaries
SPLIT_ROOM = 32  # what a declaration adds to the text of the part split off: type, name, " = ", ";"
_CALL = re.compile(r"^[A-Za-z_][A-Za-z0-9_<>]*\(.*\)$|^\(.*\)$", re.S)


@dataclass(frozen=True)
class Storage:
    """How a buffer stores a value of some type, where that differs from the value: `slot`, a
    scalar or vec2 in the first components of a 16-byte vector (an array's elements in WGSL);
    bools are stored as u32 where `same` is false; `parts`, the storage of an array's element
    (one) or of a struct's fields (in order)."""

    same: bool = True
    slot: bool = False
    parts: tuple = ()


@dataclass(frozen=True)
class Dialect:
    """Everything the writer needs to know about one C-like target."""

    name: str  # the key of this target in an op row's `spell`
    types: Mapping[str, str]  # DSL type name -> the target's spelling
    reserved: frozenset[str]  # keywords, built-in functions and types: never used as a user's name
    declare: str  # a temporary: "{type} {name} = {value};" or "let {name} = {value};"
    splat: str  # one scalar widened to a vector type: "{type}({0})" or "(({type}){0})"
    construct: str = "{type}({args})"
    vector_compare_key: str | None = None  # the `spell` key for comparisons of vectors (GLSL's lessThan)
    splat_infix: frozenset[str] = frozenset()  # infix operators whose operands must have one shape
    reserved_prefixes: tuple[str, ...] = ()  # e.g. GLSL's gl_
    reserved_infixes: tuple[str, ...] = ()  # e.g. "__", reserved anywhere in a name
    matrix_constructor_by_rows: bool = False  # HLSL fills a matrix constructor row by row
    comment: str = "//"
    flow: "FlowSyntax" = None  # if/for/while and functions; None: C's (GLSL, HLSL)
    array_type: str | None = "{element}[{length}]"  # an array type's spelling; None: arrays are declarators only
    declare_mutable: str | None = None  # a temporary that is assigned to after its declaration (WGSL's var)
    uniform_storage: "Callable[[Type], Storage] | None" = None  # how uniforms are stored, where not as their values
    conditional_widens: bool = True  # ?: takes a vector condition (HLSL); GLSL's takes a scalar only
    # (TextureCall) -> the sampling expression, for every kind, offset and gradient (or a refusal)
    texture_call: Callable | None = None

    def type_name(self, t: Type) -> str:
        if t.is_array:
            if self.array_type is None:
                raise BackendError(f"{self.name} has no spelling of the type {t.name} outside a declaration")
            return self.array_type.format(element=self.type_name(t.element), length=t.length)
        if t.is_struct:
            return self.mangle(t.name)
        return self.types[t.name]

    def declarator(self, t: Type, name: str) -> str:
        """`type name` in a C declaration: an array as `element name[length]`, as C and HLSL need."""
        if t.is_array:
            return f"{self.type_name(t.element)} {name}[{t.length}]"
        return f"{self.type_name(t)} {name}"

    def is_reserved(self, name: str) -> bool:
        return (name in self.reserved or any(name.startswith(p) for p in self.reserved_prefixes)
                or any(p in name for p in self.reserved_infixes))

    def mangle(self, name: str) -> str:
        """A user's name as this target writes it: the same every time, with the reflection's help."""
        return MANGLE_PREFIX + name if self.is_reserved(name) else name


# ----- names ---------------------------------------------------------------------------------

class Names:
    """The identifiers of one file: each is handed out once, so nothing shadows anything else."""

    def __init__(self, dialect: Dialect, taken: set[str] | None = None):
        self.dialect = dialect
        self.taken: set[str] = set(taken or ())

    def claim(self, name: str) -> str:
        self.taken.add(name)
        return name

    def user(self, name: str, role: str) -> str:
        """A user's input or output name: mangled if reserved; if another declaration of the file
        already holds it (a vertex attribute and a varying both called uv), prefixed with its role."""
        final = self.dialect.mangle(name)
        if final in self.taken:
            final = f"{MANGLE_PREFIX}{role}_{name}"
        if final in self.taken:
            return self.fresh(final)
        return self.claim(final)

    def fresh(self, base: str) -> str:
        """`base`, mangled if reserved, with _2, _3 ... appended until it is unused."""
        base = self.dialect.mangle(base)
        name, k = base, 2
        while name in self.taken or self.dialect.is_reserved(name):
            name, k = f"{base}_{k}", k + 1
        return self.claim(name)

    def child(self) -> "Names":
        """A scope inside this one (an entry point's body): sees every name taken so far."""
        return Names(self.dialect, self.taken)


@dataclass
class Declaration:
    """One input, uniform, texture or output of a stage, and where it binds in the target."""

    role: str  # attribute, uniform, varying, texture, position, color
    name: str  # the user's name
    final: str  # the name in the emitted code
    type: str  # the target's spelling of its type
    dsl_type: str
    binding: str  # where it binds, in the target's own words: "location 0", "register(t0)", ...
    details: dict = field(default_factory=dict)  # extra reflection facts (offsets, semantics, units)
    value_type: Type | None = None  # the DSL type, where the declaration needs more than its name (arrays)

    @property
    def declarator(self) -> str:
        """`type name`, or for an array `element name[length]` (HLSL's cbuffers, GLSL's uniforms)."""
        if self.value_type is not None and self.value_type.is_array:  # `type` reads element[length]
            return f"{self.type.split('[', 1)[0]} {self.final}[{self.value_type.length}]"
        return f"{self.type} {self.final}"

    @property
    def flat(self) -> bool:
        """An int or uint varying, which every target passes without interpolation."""
        return self.value_type is not None and self.value_type.is_int

    def reflection(self) -> dict:
        entry = {"name": self.name, "final_name": self.final, "role": self.role, "type": self.dsl_type,
                 "target_type": self.type, "binding": self.binding}
        entry.update(self.details)
        return entry


def struct_types(types) -> list[Type]:
    """The struct types that values of `types` hold, each once, a struct after those it contains."""
    order: list[Type] = []

    def visit(t: Type) -> None:
        if t.is_array:
            visit(t.element)
        elif t.is_struct or t.is_tuple:
            for _, f in t.fields:
                visit(f)
            if t.is_struct and t not in order:
                order.append(t)
    for t in types:
        visit(t)
    return order


def stage_types(stage: Stage) -> list[Type]:
    return [n.type for n in stage.nodes()] + [o.node.type for o in stage.outputs]


def c_struct_declaration(dialect: Dialect, t: Type) -> list[str]:
    """`struct Light { vec3 position; ... };` in GLSL and HLSL, and a blank line."""
    lines = [f"struct {dialect.type_name(t)}", "{"]
    for name, f in t.fields:
        lines.append(f"    {dialect.declarator(f, dialect.mangle(name))};")
    return lines + ["};", ""]


def reflection(inputs: list[Declaration], uniforms: list[Declaration], textures: list[Declaration],
               outputs: list[Declaration], temporaries: list[tuple[str, str]]) -> dict:
    """StageCode.bindings: every declaration under its final name, in declaration order."""
    return {
        "inputs": [d.reflection() for d in inputs],
        "uniforms": [d.reflection() for d in uniforms],
        "textures": [d.reflection() for d in textures],
        "outputs": [d.reflection() for d in outputs],
        "temporaries": [{"final_name": final, "name": name} for final, name in temporaries],
    }


# ----- temporaries: decided in one place --------------------------------------------------------

def temporaries(stage: Stage) -> list[Node]:
    """The nodes that get a named temporary, operands first: a costly node whose text would
    appear more than once, or that the effect named (`named("perturb", ...)`), so the emitted
    code reads in the effect's own words.

    dsl.ir.use_counts counts a node's operand slots and outputs; a free node (a swizzle or a
    constructor) is written inline wherever it is used, so a use through it counts as many times
    as that free node's own text appears.
    """
    return scope_temporaries(stage_schedule(stage))


def scope_temporaries(sched: Schedule) -> list[Node]:
    """`temporaries` of one scope: a stage's entry point or a function's body."""
    order = sched.order
    counts = {id(n): len(sched.uses[n]) for n in order}
    textual = {id(n): counts.get(id(n), 0) for n in order}
    for node in reversed(order):  # users come after their operands
        if node.op in ("swizzle", "construct") and textual[id(node)] > 1:
            for arg in node.args:
                textual[id(arg)] += textual[id(node)] - 1
    chosen = {id(n) for n in order if n.op not in FREE_OPS and (textual[id(n)] > 1 or name_of(n) is not None
                                                                 or n.op in DECLARED_OPS)}
    # a value written inline inside MAX_INLINE_DEPTH others gets a temporary too, so no statement
    # nests deeper than that: the writer's recursion and every statement's length stay bounded
    # whatever the effect's size, and no compiler meets an expression nested thousands deep
    depth: dict[int, int] = {}
    for node in order:
        d = 1 + max((depth[id(a)] for a in node.args if id(a) not in chosen), default=0)
        if d > MAX_INLINE_DEPTH and node.op not in FREE_OPS:
            chosen.add(id(node))
        depth[id(node)] = d
    chosen |= flow_bound_temporaries(sched)
    return [n for n in order if id(n) in chosen]


def temporary_base(node: Node, index: int) -> str:
    """The domain name given in the effect (`perturb`), else the op and a number (`so_normalize_3`)."""
    return name_of(node) or f"{MANGLE_PREFIX}{node.op}_{index}"


# ----- expressions ---------------------------------------------------------------------------

def int_literal(x: int, kind: str) -> str:
    """An int as a decimal literal, a uint with the suffix u; the one int without a positive
    literal, -2**31, is written as the difference that makes it."""
    if kind == "uint":
        return f"{x}u"
    return "(-2147483647 - 1)" if x == -2 ** 31 else str(x)


def kind_keys(dialect: str, node: Node) -> tuple[str, ...]:
    """The `spell` keys of an op for this node, most specific first: "glsl_bool_vector", then
    "glsl_bool". The kind is the operands' (a select's: its values'), so to_float of an int and
    the and of two bools are told apart from their float and int forms."""
    if not node.args:
        return ()
    t = node.args[1].type if node.op == "select" else node.args[0].type
    if not t.is_numeric:
        return ()
    keys = (f"{dialect}_{t.scalar}",)
    return (f"{dialect}_{t.scalar}_vector",) + keys if not t.is_scalar else keys


def float_literal(x: float, where: str) -> str:
    """Always with a decimal point, the shortest text that reads back as the same value."""
    if math.isnan(x) or math.isinf(x):
        raise BackendError(f"{where}: the constant {x} has no literal in C-like shading languages")
    text = format_number(x)
    mantissa, e, exponent = text.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    return mantissa + (e + exponent if e else "")


@dataclass
class TextureCall:
    """One sampling op as a dialect's texture_call sees it: the texture's kind, the stage, the
    texture and sampler expressions, the operands' texts (coordinate, then bias, level or
    gradients), the coordinate's (text, precedence) and `refuse(what)`, the error to raise."""

    node: Node
    kind: str
    stage: str
    tex: str
    sampler: str
    args: list[str]
    coord: tuple[str, int]
    refuse: Callable[[str], Exception]
    # in the entry point's own block, outside every branch, loop and function: WGSL lets only
    # such code take an implicit level of detail (its uniformity analysis)
    uniform_flow: bool = True
    mipmapped: bool = False  # the texture has levels below its base one (dsl.interp.mipmapped_textures)

    @property
    def offset(self) -> tuple[int, ...] | None:
        return self.node.attr

    def offset_args(self, int_vector: str) -> list[str]:
        """The texel offset as one argument in the dialect's int vector ("ivec{n}"), or none."""
        if self.offset is None:
            return []
        return [f"{int_vector.format(n=len(self.offset))}({', '.join(map(str, self.offset))})"]

    def refuse_what_no_target_writes(self, target: str, compare_levels: bool) -> None:
        """A bias in a vertex stage (it has no implicit level of detail), and, where the target
        compares depth at the implicit level or level 0 only, a comparison with another form."""
        op = self.node.op
        if self.kind == "2d_shadow" and op != "sample" and not compare_levels:
            raise self.refuse(f"a depth comparison with a bias, a level or gradients ({target} compares at level 0 "
                              f"or the implicit level only)")
        if op == "sample_bias" and self.stage == "vertex":
            raise self.refuse("texture sampling with a bias (a vertex stage has no implicit level of detail)")

    def coord_part(self, letters: str) -> str:
        """A swizzle of the coordinate (its first two components, its third), parenthesized as needed."""
        text, prec = self.coord
        if prec < PRIMARY or text.startswith("-"):
            text = f"({text})"
        return f"{text}.{letters}"


def array_layer_rounded(call: TextureCall, vec3: str) -> str:
    """The coordinate, with a 2D array's layer rounded in the shader as GL rounds it (floor(z + 0.5)):
    Vulkan and D3D round half to even, and naga's SPIR-V reader truncates, so every target rounds
    the same way only when the shader does it."""
    if call.kind != "2d_array":
        return call.args[0]
    return f"{vec3}({call.coord_part('xy')}, floor({call.coord_part('z')} + 0.5))"


@dataclass
class StageInterface:
    """How the body of one entry point refers to its stage's inputs and where outputs go."""

    inputs: Mapping[str, str]  # input name -> expression (a global, "so_in.uv", "so_vertex_uniforms.model")
    textures: Mapping[str, tuple[str, str]]  # texture name -> (texture expression, sampler expression)
    outputs: Mapping[str, str]  # output name -> the l-value it is stored to


@dataclass
class StageBody:
    """The statements of one entry point's body and what they cost."""

    statements: list[str]
    counts: Counts
    temporaries: list[tuple[str, str]] = field(default_factory=list)  # (name, domain name or "")
    qualified: set[str] = field(default_factory=set)  # temporaries declared with a qualifier (GLSL ES mediump)
    functions: list[str] = field(default_factory=list)  # the user functions it calls that no other stage wrote


class ExpressionWriter:
    """Writes the expressions and statements of one stage in one dialect."""

    def __init__(self, dialect: Dialect, stage: Stage, interface: StageInterface, names: Names, target: str,
                 qualifiers: Mapping[int, str] | None = None):
        self.dialect = dialect
        self.qualifiers = qualifiers or {}  # node id -> a qualifier before its temporary's type
        self.stage = stage
        self.interface = interface
        self.names = names
        self.target = target
        self.bound: dict[int, str] = {}  # node id -> the temporary holding it
        self.shared: dict = {}  # shared by the stages of one file: the functions already written
        self.variables = 0  # variables control flow declared (a branch's results, a loop's carried values)
        self.function_variables: dict = {}  # Function -> its body's temporaries and variables
        self.declaring: set[int] = set()  # aggregates whose declaration is being written (HLSL initializers)

    # ---- the failure every refusal goes through
    def refuse(self, node: Node, what: str) -> BackendError:
        where = node.loc or "<no effect line>"
        return BackendError(f"{where}: {what}: op {node.op!r} has no spelling for target {self.target}"
                            f" ({self.stage.kind} stage)")

    def spelling(self, node: Node) -> tuple[str, str | None]:
        """(template, infix operator or None) for a node's op in this dialect."""
        row = OPS[node.op]
        if node.op in TEXTURE_OPS:
            if self.dialect.texture_call is None:
                raise self.refuse(node, "texture sampling")
            return "", None
        if self.dialect.vector_compare_key and not node.type.is_scalar and self.dialect.vector_compare_key in row.spell:
            return row.spell[self.dialect.vector_compare_key], None
        for key in kind_keys(self.dialect.name, node):
            if key in row.spell:
                return row.spell[key], None
        if self.dialect.name in row.spell:
            return row.spell[self.dialect.name], None
        if row.infix:
            return "{0} " + row.infix + " {1}", row.infix
        if "c" in row.spell:
            return row.spell["c"], None
        raise self.refuse(node, "an op this target lacks")

    def expr(self, node: Node) -> tuple[str, int]:
        """(text, precedence) of a node's value."""
        if id(node) in self.bound:
            return self.bound[id(node)], PRIMARY
        if node.op == "input":
            role, name = node.attr
            if role == "texture":
                raise self.refuse(node, "a texture used as a value")
            stored = self.stored(node)
            if stored is not None:
                return self.load(stored[0], node.type, stored[1]), PRIMARY
            return self.interface.inputs[name], PRIMARY
        if node.op == "const":
            return self.constant(node)
        if node.op == "swizzle":
            return self.swizzle(node)
        if node.op in ("param", "get", "call"):
            return self.flow_value(node)
        if node.op in AGGREGATE_EXPRESSIONS:
            return self.aggregate(node)
        if node.op == "construct":
            parts = [strip_parentheses(self.expr(a)[0]) for a in node.args]
            return self.dialect.construct.format(type=self.dialect.type_name(node.type), args=", ".join(parts)), PRIMARY
        return self.operation(node)

    def constant(self, node: Node) -> tuple[str, int]:
        t = node.type
        where = node.loc or "<constant>"
        if t.is_bool:
            parts = ["true" if v else "false" for v in node.attr]
        elif t.is_int:
            parts = [int_literal(v, t.scalar) for v in node.attr]
        else:
            parts = [float_literal(v, where) for v in node.attr]
        if t.is_scalar:
            return parts[0], UNARY if parts[0].startswith("-") else PRIMARY
        if t.is_matrix and self.dialect.matrix_constructor_by_rows:
            n = t.shape[0]
            parts = [parts[c * n + r] for r in range(n) for c in range(n)]
        return self.dialect.construct.format(type=self.dialect.type_name(t), args=", ".join(parts)), PRIMARY

    def stored(self, node: Node) -> tuple[str, Storage] | None:
        """(text, how the buffer stores it) of a uniform, or of an element or field of one, where
        the dialect stores uniforms otherwise than their values (WGSL: bools as u32, scalars of
        arrays in vec4 slots); None where the value is read as it is."""
        if self.dialect.uniform_storage is None or id(node) in self.bound:
            return None
        if node.op == "input" and node.attr[0] == "uniform":
            return self.interface.inputs[node.attr[1]], self.dialect.uniform_storage(node.type)
        if node.op in ("index", "field"):
            base = self.stored(node.args[0])
            if base is None:
                return None
            text, storage = base
            if node.op == "index":
                return f"{text}[{strip_parentheses(self.expr(node.args[1])[0])}]", storage.parts[0]
            return f"{text}.{self.dialect.mangle(node.attr[0])}", storage.parts[node.attr[1]]
        return None

    def load(self, text: str, t: Type, storage: "Storage") -> str:
        """A stored value as its own type: components out of their slot, bools compared with 0."""
        if storage.same:
            return text
        if t.is_array:
            parts = [self.load(f"{text}[{i}]", t.element, storage.parts[0]) for i in range(t.length)]
            return self.dialect.construct.format(type=self.dialect.type_name(t), args=", ".join(parts))
        if t.is_struct:
            parts = [self.load(f"{text}.{self.dialect.mangle(f)}", ft, storage.parts[i])
                     for i, (f, ft) in enumerate(t.fields)]
            return self.dialect.construct.format(type=self.dialect.type_name(t), args=", ".join(parts))
        if storage.slot:
            text = f"{text}.{'xyzw'[:t.size]}" if t.size > 1 else f"{text}.x"
        if t.is_bool:
            zero = "0u" if t.is_scalar else self.dialect.splat.format("0u", type=self.dialect.type_name(like(UINT, t.size)))
            text = f"({text} != {zero})"
        return text

    def aggregate(self, node: Node) -> tuple[str, int]:
        """An element of an array (its index clamped by `lower`), a field of a struct, or an array
        or struct built from its parts."""
        stored = self.stored(node)
        if stored is not None:
            return self.load(stored[0], node.type, stored[1]), PRIMARY
        template = self.spelling(node)[0]
        if node.op in ("index", "field"):
            text, prec = self.expr(node.args[0])
            if prec < PRIMARY:
                text = f"({text})"
            index = strip_parentheses(self.expr(node.args[1])[0]) if node.op == "index" else None
            field_name = self.dialect.mangle(node.attr[0]) if node.op == "field" else None
            return template.format(text, index, field=field_name), PRIMARY
        parts = ", ".join(strip_parentheses(self.expr(a)[0]) for a in node.args)
        if template.startswith("{{"):  # an initializer list: only where a temporary is declared
            if id(node) not in self.declaring:
                raise self.refuse(node, "an array or struct value outside its declaration")
            return template.format(args=parts), PRIMARY
        return template.format(type=self.dialect.type_name(node.type), args=parts), PRIMARY

    def declaration(self, node: Node, name: str, type_name: str) -> list[str]:
        """The statements that declare a temporary: an array or struct in the dialect's declarator
        form; a set_index as a copy of the array and a store to its element."""
        t = node.type
        if node.op == "set_index":
            array, index, value = node.args
            copy = strip_parentheses(self.expr(array)[0])
            store = self.spelling(node)[0].format(None, *(strip_parentheses(self.expr(a)[0]) for a in (index, value)),
                                                  name=name)
            return [self._declare(t, name, type_name, copy, mutable=True), store]
        self.declaring.add(id(node))
        value = strip_parentheses(self.expr(node)[0])
        return [self._declare(t, name, type_name, value, mutable=t.is_array)]

    def _declare(self, t: Type, name: str, type_name: str, value: str, mutable: bool) -> str:
        if mutable and self.dialect.declare_mutable is not None:
            return self.dialect.declare_mutable.format(type=type_name, name=name, value=value)
        if t.is_aggregate and "{type}" in self.dialect.declare:
            return f"{self.dialect.declarator(t, name)} = {value};"
        return self.dialect.declare.format(type=type_name, name=name, value=value)

    def swizzle(self, node: Node) -> tuple[str, int]:
        (arg,) = node.args
        text, prec = self.expr(arg)
        if arg.type.is_scalar:  # no target swizzles a scalar the same way: widen it instead
            return (text, prec) if len(node.attr) == 1 else (self.splat_text(text, node.type, prec), PRIMARY)
        if prec < PRIMARY or text.startswith("-"):
            text = f"({text})"
        return text + "." + "".join("xyzw"[i] for i in node.attr), PRIMARY

    def splat_text(self, text: str, t: Type, prec: int = PRIMARY) -> str:
        if prec < PRIMARY and "({0})" not in self.dialect.splat:  # a cast binds tighter than any operator
            text = f"({text})"
        return self.dialect.splat.format(text, type=self.dialect.type_name(t))

    def operand(self, node: Node, arg: Node, widen: bool) -> tuple[str, int]:
        text, prec = self.expr(arg)
        if widen and arg.type.is_scalar and not node.type.is_scalar:
            return self.splat_text(text, like(arg.type, node.type.size), prec), PRIMARY
        return text, prec

    def operation(self, node: Node) -> tuple[str, int]:
        template, infix = self.spelling(node)
        row = OPS[node.op]
        if infix is not None:
            widen = infix in self.dialect.splat_infix
            (lt, lp), (rt, rp) = (self.operand(node, a, widen) for a in node.args)
            p = row.precedence
            if lp < p:
                lt = f"({lt})"
            if rp <= p or rt.startswith("-"):  # keep the tree's association; never write "a - -b"
                rt = f"({rt})"
            return template.format(lt, rt), p
        if node.op in TEXTURE_OPS:
            tex, sampler = self.interface.textures[node.args[0].attr[1]]
            rest = [strip_parentheses(self.expr(a)[0]) for a in node.args[1:]]
            call = TextureCall(node, texture_kind(node.args[0].type), self.stage.kind, tex, sampler, rest,
                               self.expr(node.args[1]), lambda what: self.refuse(node, what),
                               self.in_uniform_flow(node), node.args[0].attr[1] in self.mipmapped)
            return self.dialect.texture_call(call), PRIMARY
        if "{args}" in template:  # a constructor-like call (dsl.ops' matrix rows): type and operands
            parts = [strip_parentheses(self.operand(node, a, False)[0]) for a in node.args]
            return template.format(type=self.dialect.type_name(node.type), args=", ".join(parts)), PRIMARY
        if "[{attr}]" in template:  # an index (a matrix column): the operand binds as a postfix
            text, prec = self.expr(node.args[0])
            if prec < PRIMARY or text.startswith("-"):
                text = f"({text})"
            return template.format(text, attr=node.attr), PRIMARY
        if template.startswith(("-", "~", "!")):  # prefix negation, complement and logical not
            text, prec = self.expr(node.args[0])
            if prec < UNARY or text.startswith(("-", "~", "!")):
                text = f"({text})"
            return template.format(text), UNARY
        # a call: operands are separated by commas, so they need no parentheses; scalars among
        # vector operands are widened, since not every target's built-ins broadcast them
        # (but GLSL's ?: keeps its scalar condition: it takes no other)
        keep = "?" in template and not self.dialect.conditional_widens
        operands = [self.operand(node, a, not (i == 0 and keep)) for i, a in enumerate(node.args)]
        if template.startswith("(") and "?" not in template:  # "(1.0 / {0})", "({0} * {1})": operands bind tighter
            args = [text if prec >= PRIMARY else f"({text})" for text, prec in operands]
        elif "?" in template:  # an operand that is itself a conditional keeps its parentheses: ?: nests to the right
            args = [text if "?" in text else strip_parentheses(text) for text, _prec in operands]
        else:
            args = [strip_parentheses(text) for text, _prec in operands]
        called = _CALL.match(template.replace("{type}", "T"))
        return template.format(*args, type=self.dialect.type_name(node.type)), PRIMARY if called else 0

    # ---- statements
    def body(self) -> StageBody:
        """The entry point's statements: temporaries and control flow where the shared scheduler
        puts them, the discard where its condition is known, then the stores to the outputs."""
        sched = stage_schedule(self.stage)
        self.functions_of(sched)
        self.start_scope(sched, len(INDENT))  # the skeleton indents the entry point's body
        discard = next((o.node for o in self.stage.outputs if o.role == "discard"), None)
        if discard is not None:  # each quad op its own statement, so the discard can follow them all
            for n in sched.order:
                if n.op in QUAD_OPS and id(n) not in self.chosen and sched.block_of[n] is sched.top:
                    self.chosen.add(id(n))
                    self.index[id(n)] = len(self.index)
                    self.variables += 1
        statements = self.block(sched, sched.top, 0, discard)
        for out in self.stage.outputs:
            if out.role == "discard":
                continue
            lvalue = self.interface.outputs[out.name]
            statements += self.fit(0, lambda: f"{lvalue} = {strip_parentheses(self.expr(out.node)[0])};", out.node)
        declared = self.variables + sum(self.function_variables[f] for f in sched.functions)
        return StageBody(statements, count_scope(sched, self.stage, declared), self.temps, self.qualified,
                         self.function_lines)

    def in_uniform_flow(self, node: Node) -> bool:
        return not self.in_function and self.sched.block_of.get(node) is self.sched.top

    in_function = False

    @functools.cached_property
    def mipmapped(self) -> set[str]:
        return mipmapped_textures(self.stage)

    def start_scope(self, sched: Schedule, offset: int) -> None:
        self.sched = sched
        chosen = scope_temporaries(sched)
        self.index = {id(n): i for i, n in enumerate(chosen)}
        self.chosen = {id(n) for n in chosen}
        self.temps: list[tuple[str, str]] = []
        self.qualified: set[str] = set()
        self.offset = offset  # columns before a statement at level 0
        self.level = 0  # the block being written, in steps of INDENT

    def declare(self, node: Node, rel: int = 0) -> list[str]:
        """A temporary's declaration (after those of any part split off to keep it short)."""
        name = self.names.fresh(temporary_base(node, self.index[id(node)]))
        type_name = "" if node.type.is_array else self.type_text(node)  # an array is declared by its declarator
        if id(node) in self.qualifiers:
            type_name = f"{self.qualifiers[id(node)]} {type_name}"
            self.qualified.add(name)
        if node.op in DECLARED_OPS:  # an aggregate's declaration (and a set_index's store): never split
            lines = [INDENT * rel + line for line in self.declaration(node, name, type_name)]
        else:
            lines = self.fit(rel, lambda: self.declaration(node, name, type_name)[0], node)
        self.bound[id(node)] = name
        self.temps.append((name, name_of(node) or ""))
        return lines

    def fit(self, rel: int, line, root: Node | None) -> list[str]:
        """`line()` at `rel` steps inside the current block; while it is longer than MAX_LINE,
        the longest costly part written inline in `root` becomes a temporary declared first."""
        early: list[str] = []
        while True:
            text = line()
            if self.offset + len(INDENT) * (self.level + rel) + len(text) <= MAX_LINE or root is None:
                return early + [INDENT * rel + text]
            part = self.longest_part(root)
            if part is None:
                return early + [INDENT * rel + text]
            self.index[id(part)] = len(self.index)
            self.variables += 1
            early += self.declare(part, rel)

    def longest_part(self, root: Node) -> Node | None:
        """Among the costly nodes and constructors written inline in `root`'s text, the longest
        whose own text fits in a declaration (so one split does as much as one line can), else
        the longest."""
        parts = []
        stack, seen = list(root.args), set()
        while stack:
            n = stack.pop()
            if id(n) in self.bound or n in seen:
                continue
            seen.add(n)
            stack.extend(n.args)
            if n.op not in FREE_OPS and n.op not in WRITER_OPS or n.op in ("call", "construct"):
                parts.append((len(self.expr(n)[0]), n.serial, n))
        if not parts:
            return None
        parts.sort(key=lambda p: (-p[0], p[1]))
        room = MAX_LINE - self.offset - len(INDENT) * self.level - SPLIT_ROOM
        fitting = [n for length, _s, n in parts if length <= room]
        costly = [n for n in fitting if n.op != "construct"]  # a constructor only where no op fits
        return (costly or fitting or [parts[0][2]])[0]

    # ---- control flow and functions (the blocks come from backends.common.schedule)
    @property
    def flow(self) -> "FlowSyntax":
        return self.dialect.flow or C_FLOW

    def type_text(self, node: Node, t: Type | None = None) -> str:
        t = node.type if t is None else t
        if t.name not in self.dialect.types and t.name == "int":
            return self.flow.int_type
        try:
            return self.dialect.type_name(t)
        except KeyError:
            raise self.refuse(node, f"a value of type {t.name}") from None

    def block(self, sched: Schedule, block, level: int, discard: Node | None = None) -> list[str]:
        """The statements of one block, indented `level` steps inside the current one."""
        outer = self.level
        self.level = outer + level
        try:
            return [INDENT * level + line for line in self.block_lines(sched, block, discard)]
        finally:
            self.level = outer

    def block_lines(self, sched: Schedule, block, discard: Node | None) -> list[str]:
        lines: list[str] = []
        after, position = -1, {}
        if discard is not None:  # once its condition is known, and after every quad op (see QUAD_OPS)
            position = {id(n): i for i, n in enumerate(sched.order)}
            after = max([position[id(discard)]] + [position[id(n)] for n in sched.order if n.op in QUAD_OPS])
        for node in block.nodes:
            if discard is not None and position[id(node)] > after:
                lines += self.discard_lines(discard)
                discard = None
            if node.op in FLOW_OPS:
                lines += getattr(self, f"write_{node.op}")(sched, node)
            elif id(node) in self.chosen:
                lines += self.declare(node)
        if discard is not None:
            lines += self.discard_lines(discard)
        return lines

    def discard_lines(self, when: Node) -> list[str]:
        if when.op == "const":
            return ["discard;"] if all(when.attr) else []
        return [*self.fit(0, lambda: f"if ({strip_parentheses(self.expr(when)[0])}) {{", when),
                INDENT + "discard;", "}"]

    def members(self, sched: Schedule, node: Node) -> dict[int, Node]:
        """The `get` nodes reading each member of a flow node's result."""
        return {g.attr: g for g in sched.order if g.op == "get" and g.args[0] is node}

    def variable(self, base: str) -> str:
        return self.names.fresh(base)

    def write_cond(self, sched: Schedule, node: Node) -> list[str]:
        then, other = regions(node)
        gets = self.members(sched, node)
        names = []
        lines = []
        for k, r in enumerate(then.results):
            name = self.variable(name_of(gets[k]) if k in gets and name_of(gets[k]) else f"{MANGLE_PREFIX}cond_{k}")
            names.append(name)
            lines.append(self.flow.variable.format(type=self.type_text(r), name=name))
            self.variables += 1
        lines += self.fit(0, lambda: f"if ({strip_parentheses(self.expr(node.args[0])[0])}) {{", node.args[0])
        for k, r in enumerate((then, other)):
            if k:
                lines.append("} else {")
            lines += self.block(sched, sched.region(node, k), 1)
            for n, x in zip(names, r.results):
                lines += self.fit(1, lambda: f"{n} = {strip_parentheses(self.expr(x)[0])};", x)
        lines.append("}")
        for k, g in gets.items():
            self.bound[id(g)] = names[k]
        return lines

    def carried(self, node: Node, params, init) -> tuple[list[str], list[str]]:
        """The loop's variables, named after the body's parameters and set to their first values."""
        names, lines = [], []
        for p, start in zip(params, init):
            name = self.variable(p.attr[2])
            lines += self.fit(0, lambda: self.flow.initialized.format(
                type=self.type_text(p), name=name, value=strip_parentheses(self.expr(start)[0])), start)
            names.append(name)
            self.variables += 1
        return names, lines

    def updates(self, params, results, names) -> list[str]:
        """The stores at the end of an iteration; a next value that reads a variable stored
        before it is computed into a temporary first, so every store reads the old values."""
        return self.inside(lambda: self._updates(params, results, names))

    def _updates(self, params, results, names) -> list[str]:
        changed = [k for k, (p, r) in enumerate(zip(params, results)) if p is not r]
        early: list[str] = []  # everything a store needs, computed before the first store
        stores: list[str] = []
        for j, k in enumerate(changed):
            x = results[k]
            if self.reads(x, {params[i] for i in changed[:j]}):
                temp = self.variable(f"{names[k]}_next")
                self.variables += 1
                early += self.fit(0, lambda: self.dialect.declare.format(
                    type=self.type_text(x), name=temp, value=strip_parentheses(self.expr(x)[0])), x)
                stores.append(f"{names[k]} = {temp};")
            else:
                *parts, store = self.fit(0, lambda: f"{names[k]} = {strip_parentheses(self.expr(x)[0])};", x)
                early += parts
                stores.append(store)
        return [INDENT + line for line in early + stores]

    def inside(self, write):
        """What `write()` returns, written one step inside the current block."""
        self.level += 1
        try:
            return write()
        finally:
            self.level -= 1

    def reads(self, node: Node, targets: set) -> bool:
        """Whether the inline text of `node` names one of the parameters `targets`."""
        stack, seen = [node], set()
        while stack:
            n = stack.pop()
            if n in targets:
                return True
            if id(n) in self.bound or n in seen:
                continue
            seen.add(n)
            stack.extend(n.args)
        return False

    def write_for(self, sched: Schedule, node: Node) -> list[str]:
        (body,) = regions(node)
        low, high, *init = node.args
        index, *params = body.params
        names, lines = self.carried(node, params, init)
        i = self.variable(index.attr[2])
        self.bound[id(index)] = i
        for p, name in zip(params, names):
            self.bound[id(p)] = name
        lines.append(self.flow.for_open.format(i=i, low=self.bound_text(low), high=self.bound_text(high)))
        lines += self.block(sched, sched.region(node, 0), 1)
        lines += self.updates(params, body.results, names)
        lines.append("}")
        for k, g in self.members(sched, node).items():
            self.bound[id(g)] = names[k]
        return lines

    def bound_text(self, node: Node) -> str:
        if node.op == "const":  # an int literal, whatever the constant writer does with ints
            return str(node.attr[0])
        return strip_parentheses(self.expr(node)[0])

    def write_while(self, sched: Schedule, node: Node) -> list[str]:
        test, body = regions(node)
        names, lines = self.carried(node, body.params, node.args)
        for p, q, name in zip(test.params, body.params, names):
            self.bound[id(p)] = self.bound[id(q)] = name
        test_lines = self.block(sched, sched.region(node, 0), 1)
        condition, prec = self.expr(test.results[0])
        simple = f"while ({strip_parentheses(condition)}) {{"
        if test_lines or self.offset + len(INDENT) * self.level + len(simple) > MAX_LINE:
            # the test's own statements run in every iteration, before the exit
            def exit_test():
                text, precedence = self.expr(test.results[0])
                return f"if (!{text}) {{" if precedence >= PRIMARY else f"if (!({text})) {{"
            lines += ["while (true) {", *test_lines, *self.fit(1, exit_test, test.results[0]),
                      INDENT * 2 + "break;", INDENT + "}"]
        else:
            lines.append(simple)
        lines += self.block(sched, sched.region(node, 1), 1)
        lines += self.updates(body.params, body.results, names)
        lines.append("}")
        for k, g in self.members(sched, node).items():
            self.bound[id(g)] = names[k]
        return lines

    def flow_value(self, node: Node) -> tuple[str, int]:
        if node.op == "call":
            args = ", ".join(strip_parentheses(self.expr(a)[0]) for a in node.args)
            return f"{self.function_names[node.attr]}({args})", PRIMARY
        raise self.refuse(node, "a region's value read outside the region that binds it")

    def functions_of(self, sched: Schedule) -> None:
        """Writes each function the scope calls, once (callees first), into function_lines; a
        function the other stage of the same file already wrote the same way is not written again."""
        written = self.shared.setdefault("functions", {})  # Function -> (name, lines)
        self.function_names: dict[Function, str] = {}
        self.function_lines: list[str] = []
        for name, _lines in written.values():
            self.names.claim(name)
        for f in sched.functions:
            if f in written:
                name, lines = written[f]
                self.function_names[f] = name
                if self.function_text(f, name) == lines:
                    continue
            name = self.names.fresh(f.name)
            self.function_names[f] = name
            lines = self.function_text(f, name)
            written.setdefault(f, (name, lines))
            self.function_lines += [*lines, ""]

    def function_text(self, f: Function, name: str) -> list[str]:
        sched = schedule(f.body.results, f.body.params)
        # its parameters and temporaries are its own names: they avoid only the functions and the
        # globals its body reads, which they would otherwise hide
        taken = set(self.function_names.values()) | {name}
        for n in sched.order:
            if n.op == "input":
                spelled = (self.interface.textures[n.attr[1]] if n.attr[0] == "texture"
                           else (self.interface.inputs[n.attr[1]],))
                taken.update(word for text in spelled for word in re.findall(r"[A-Za-z_][A-Za-z0-9_]*", text))
        writer = ExpressionWriter(self.dialect, self.stage, self.interface, Names(self.dialect, taken), self.target)
        writer.shared = self.shared
        writer.function_names = self.function_names
        writer.function_variables = self.function_variables
        writer.in_function = True
        writer.start_scope(sched, 0)
        params = []
        for p in f.body.params:
            pname = writer.names.fresh(p.attr[2])
            writer.bound[id(p)] = pname
            params.append(self.flow.parameter.format(type=writer.type_text(p), name=pname))
        (result,) = f.body.results
        statements = writer.block(sched, sched.top, 1)
        statements += writer.fit(1, lambda: f"return {strip_parentheses(writer.expr(result)[0])};", result)
        self.function_variables[f] = writer.variables + len(writer.temps)
        head = self.flow.function_open.format(result=writer.type_text(result), name=name, params=", ".join(params))
        if self.flow.brace_on_own_line:
            return [head, "{", *statements, "}"]
        return [head + " {", *statements, "}"]


def strip_parentheses(text: str) -> str:
    """A whole statement needs no outer parentheses: `(m * v)` is written `m * v`."""
    if not (text.startswith("(") and text.endswith(")")):
        return text
    depth = 0
    for i, c in enumerate(text):
        depth += (c == "(") - (c == ")")
        if depth == 0 and i < len(text) - 1:
            return text  # the first parenthesis closes early: (a) * (b)
    return text[1:-1]


# ----- control flow: the syntax of each dialect, counts, and what must be named -------------------

INDENT = "    "


@dataclass(frozen=True)
class FlowSyntax:
    """How a dialect writes declarations of variables, counted loops and functions; `if`,
    `while`, `break` and `discard` are spelled alike in GLSL, HLSL and WGSL."""

    int_type: str = "int"
    variable: str = "{type} {name};"  # declared now, stored in each branch
    initialized: str = "{type} {name} = {value};"  # a loop's variable
    for_open: str = "for (int {i} = {low}; {i} < {high}; ++{i}) {{"
    function_open: str = "{result} {name}({params})"
    parameter: str = "{type} {name}"
    brace_on_own_line: bool = True


C_FLOW = FlowSyntax()
WGSL_FLOW = FlowSyntax(int_type="i32", variable="var {name}: {type};", initialized="var {name}: {type} = {value};",
                       for_open="for (var {i}: i32 = {low}; {i} < {high}; {i}++) {{",
                       function_open="fn {name}({params}) -> {result}", parameter="{name}: {type}",
                       brace_on_own_line=False)


def stage_schedule(stage: Stage) -> Schedule:
    """backends.common.schedule of a stage's entry point, computed once per stage."""
    sched = stage.__dict__.get("_schedule")
    if sched is None:
        sched = schedule([o.node for o in stage.outputs])
        object.__setattr__(stage, "_schedule", sched)
    return sched


def flow_bound_temporaries(sched: Schedule) -> set[int]:
    """Costly nodes control flow makes named: one computed in a block and read in another (a loop
    invariant read in the loop must not be written into it), and a counted loop's bound, which
    the loop tests every iteration."""
    named: set[int] = set()
    for node in sched.order:
        if node.op in FREE_OPS:
            continue
        home = sched.block_of[node]
        if any(b is not home for b in sched.uses[node]):
            named.add(id(node))
    for node in sched.order:
        if node.op == "for" and node.args[1].op not in FREE_OPS:
            named.add(id(node.args[1]))
    return named


def count_scope(sched: Schedule, stage: Stage, variables: int = 0) -> Counts:
    """Static counts of an entry point and of each function it calls, each written once: every
    costly node is one op, a branch, a loop or a discard one more (its test and jump), a call one;
    temporaries count every declared value, `variables` those control flow declares (each loop's
    figures per iteration are dsl/loops.py's, which `shadeonce count` prints)."""
    alu = sum(1 for o in stage.outputs if o.role == "discard" and o.node.op != "const")
    tex = 0
    scopes = [sched] + [schedule(f.body.results, f.body.params) for f in sched.functions]
    for scope in scopes:
        a, t = _block_cost(scope, scope.order)
        alu, tex = alu + a + sum(1 for n in scope.order if n.op in FLOW_OPS), tex + t
    return Counts(alu=alu, tex=tex, temporaries=len(scope_temporaries(sched)) + variables)


def _block_cost(sched: Schedule, nodes) -> tuple[int, int]:
    costly = [n for n in nodes if n.op not in FREE_OPS]
    tex = sum(1 for n in costly if n.op in TEXTURE_OPS)
    return len(costly) - tex, tex


def write_body(dialect: Dialect, stage: Stage, interface: StageInterface, names: Names, target: str,
               qualifiers: Mapping[int, str] | None = None, shared: dict | None = None) -> StageBody:
    """One entry point's body; `shared` carries the functions already written between the stages
    of one file (HLSL, WGSL), so a function both call is written once."""
    writer = ExpressionWriter(dialect, stage, interface, names, target, qualifiers)
    if shared is not None:
        writer.shared = shared
    return writer.body()


def outputs_of(stage: Stage, role: str) -> list[Output]:
    return [o for o in stage.outputs if o.role == role]


# ----- skeletons ------------------------------------------------------------------------------

_ENV: jinja2.Environment | None = None


def template(name: str) -> jinja2.Template:
    """A skeleton under templates/: delimiters that no shader brace or operator can be mistaken for."""
    global _ENV
    if _ENV is None:
        _ENV = jinja2.Environment(
            loader=jinja2.PackageLoader("templates", "."),
            undefined=jinja2.StrictUndefined,
            block_start_string="<%", block_end_string="%>",
            variable_start_string="<<", variable_end_string=">>",
            comment_start_string="<#", comment_end_string="#>",
            trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True, autoescape=False,
        )
    return _ENV.get_template(name)


def counts_comment(dialect: Dialect, label: str, counts: Counts) -> str:
    """The closing line of a file, as fxc writes it."""
    return (f"{dialect.comment} {label}: approximately {counts.total} instruction slots used "
            f"({counts.tex} texture, {counts.alu} arithmetic), {counts.temporaries} temporaries")


def header_comment(dialect: Dialect, program_name: str, scene: str, what: str) -> str:
    return f"{dialect.comment} {program_name}, scene {scene}: {what}, written by shadeonce"



# ----- lowering: what the IR means, in forms every C-like target computes alike ---------------------

def _int_operands_rule(dialect: str):
    def rem(node: Node) -> Node | None:
        """C's a % b as a - b * (a / b) on int: GLSL leaves % undefined for negative operands and
        HLSL for operands of mixed sign; division truncates toward zero in every target."""
        if dialect == "wgsl" or node.type.scalar != "int":
            return None
        a, b = node.args
        return Node.make("sub", (a, Node.make("mul", (b, Node.make("div", (a, b))))))
    return rem


def _masked_count(dialect: str):
    def shift(node: Node) -> Node | None:
        """The IR shifts by the count modulo 32; GLSL leaves counts of 32 and more undefined, and
        WGSL takes a u32 count of the value's size: the count is masked, converted and widened."""
        value, count = node.args
        core = count
        while core.op in ("construct", "to_uint") and core is not core.args[0]:  # undo what an earlier pass made
            core = core.args[0]
        if core.op == "and" and core.args[1].op == "const" and all(c == 31 for c in core.args[1].attr):
            masked = core
        elif core.op == "const" and all(0 <= c <= 31 for c in core.attr):
            masked = core
        else:
            masked = Node.make("and", (core, const(31, core.type)))
        if dialect == "wgsl":
            if masked.type.scalar != "uint":
                masked = (const(masked.attr, like(UINT, masked.type.size)) if masked.op == "const"
                          else Node.make("to_uint", (masked,)))
            if masked.type.size != value.type.size:
                masked = Node.make("construct", (masked,) * value.type.size)
        return None if masked is count else node.with_args((value, masked))
    return shift


def _clamped_index(node: Node) -> Node | None:
    """An out-of-range index is clamped to the array in the IR's meaning; every target clamps
    too, unless the index is a constant in range."""
    array, index = node.args[0], node.args[1]
    last = array.type.length - 1
    if index.op == "const":
        fixed = min(max(index.attr[0], 0), last)
        return None if fixed == index.attr[0] else node.with_args((array, const(fixed, index.type), *node.args[2:]))
    if index.op in ("clamp", "min") and index.args[-1].op == "const" and index.args[-1].attr[0] == last:
        return None
    if index.type.scalar == "uint":
        clamped = Node.make("min", (index, const(last, UINT)))
    else:
        clamped = Node.make("clamp", (index, const(0, INT), const(last, INT)))
    return node.with_args((array, clamped, *node.args[2:]))


def _componentwise(node: Node) -> Node | None:
    """GLSL has no and/or of bvec, and ?: takes a scalar condition (mix() of ints and bools needs
    GL_EXT_shader_integer_mix): such an op on vectors is written one component at a time."""
    if node.type.is_scalar:
        return None
    if node.op == "select":
        cond, if_true, if_false = node.args
        if node.type.is_float or cond.type.is_scalar:
            return None
    elif not node.type.is_bool:
        return None
    size = node.type.size

    def part(arg: Node, i: int) -> Node:
        if arg.type.is_scalar:
            return arg
        if arg.op == "construct" and all(a.type.is_scalar for a in arg.args):
            return arg.args[i]
        return Node.make("swizzle", (arg,), None, (i,))

    return Node.make("construct", tuple(Node.make(node.op, tuple(part(a, i) for a in node.args))
                                        for i in range(size)))


def lower(program, dialect: str):
    """The program in the forms `dialect` writes (see the rules above); each rule keeps the
    IR's meaning, so the interpreter's result is the target's."""
    rules = {"rem": [_int_operands_rule(dialect)], "shl": [_masked_count(dialect)], "shr": [_masked_count(dialect)],
             "index": [_clamped_index], "set_index": [_clamped_index]}
    if dialect == "glsl":
        rules.update({"select": [_componentwise], "and": [_componentwise], "or": [_componentwise]})
    return rewrite_program(program, rules)
