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

import math
import re
from dataclasses import dataclass, field
from typing import Callable, Mapping

import jinja2

from dsl.ir import Node, Output, Stage, format_number, use_counts
from dsl.ops import OPS, TEXTURE_OPS
from dsl.trace import name_of
from dsl.types import Type, like, texture_kind

from .common import BackendError, Counts

FREE_OPS = frozenset({"input", "const", "swizzle", "construct"})
MANGLE_PREFIX = "so_"  # the DSL forbids user names with this prefix, so mangled names never collide
PRIMARY = 10  # precedence of names, calls, constructors and parenthesized text
UNARY = 6
MAX_INLINE_DEPTH = 24  # deepest inline nesting of one statement (see temporaries)
_CALL = re.compile(r"^[A-Za-z_][A-Za-z0-9_<>]*\(.*\)$|^\(.*\)$", re.S)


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
    # (TextureCall) -> the sampling expression, for every kind, offset and gradient (or a refusal)
    texture_call: Callable | None = None

    def type_name(self, t: Type) -> str:
        return self.types[t.name]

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

    def reflection(self) -> dict:
        entry = {"name": self.name, "final_name": self.final, "role": self.role, "type": self.dsl_type,
                 "target_type": self.type, "binding": self.binding}
        entry.update(self.details)
        return entry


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
    order = stage.nodes()
    counts = use_counts(stage)
    textual = {id(n): counts.get(id(n), 0) for n in order}
    for node in reversed(order):  # users come after their operands
        if node.op in ("swizzle", "construct") and textual[id(node)] > 1:
            for arg in node.args:
                textual[id(arg)] += textual[id(node)] - 1
    chosen = {id(n) for n in order if n.op not in FREE_OPS and (textual[id(n)] > 1 or name_of(n) is not None)}
    # a value written inline inside MAX_INLINE_DEPTH others gets a temporary too, so no statement
    # nests deeper than that: the writer's recursion and every statement's length stay bounded
    # whatever the effect's size, and no compiler meets an expression nested thousands deep
    depth: dict[int, int] = {}
    for node in order:
        d = 1 + max((depth[id(a)] for a in node.args if id(a) not in chosen), default=0)
        if d > MAX_INLINE_DEPTH and node.op not in FREE_OPS:
            chosen.add(id(node))
        depth[id(node)] = d
    return [n for n in order if id(n) in chosen]


def temporary_base(node: Node, index: int) -> str:
    """The domain name given in the effect (`perturb`), else the op and a number (`so_normalize_3`)."""
    return name_of(node) or f"{MANGLE_PREFIX}{node.op}_{index}"


# ----- expressions ---------------------------------------------------------------------------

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
            return self.interface.inputs[name], PRIMARY
        if node.op == "const":
            return self.constant(node)
        if node.op == "swizzle":
            return self.swizzle(node)
        if node.op == "construct":
            parts = [strip_parentheses(self.expr(a)[0]) for a in node.args]
            return self.dialect.construct.format(type=self.dialect.type_name(node.type), args=", ".join(parts)), PRIMARY
        return self.operation(node)

    def constant(self, node: Node) -> tuple[str, int]:
        t = node.type
        where = node.loc or "<constant>"
        if t.is_bool:
            parts = ["true" if v else "false" for v in node.attr]
        else:
            parts = [float_literal(v, where) for v in node.attr]
        if t.is_scalar:
            return parts[0], UNARY if parts[0].startswith("-") else PRIMARY
        if t.is_matrix and self.dialect.matrix_constructor_by_rows:
            n = t.shape[0]
            parts = [parts[c * n + r] for r in range(n) for c in range(n)]
        return self.dialect.construct.format(type=self.dialect.type_name(t), args=", ".join(parts)), PRIMARY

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
                               self.expr(node.args[1]), lambda what: self.refuse(node, what))
            return self.dialect.texture_call(call), PRIMARY
        if "{args}" in template:  # a constructor-like call (dsl.ops' matrix rows): type and operands
            parts = [strip_parentheses(self.operand(node, a, False)[0]) for a in node.args]
            return template.format(type=self.dialect.type_name(node.type), args=", ".join(parts)), PRIMARY
        if "[{attr}]" in template:  # an index (a matrix column): the operand binds as a postfix
            text, prec = self.expr(node.args[0])
            if prec < PRIMARY or text.startswith("-"):
                text = f"({text})"
            return template.format(text, attr=node.attr), PRIMARY
        if template.startswith("-"):  # prefix negation
            text, prec = self.expr(node.args[0])
            if prec < UNARY or text.startswith("-"):
                text = f"({text})"
            return template.format(text), UNARY
        # a call: operands are separated by commas, so they need no parentheses; scalars among
        # vector operands are widened, since not every target's built-ins broadcast them
        operands = [self.operand(node, a, True) for a in node.args]
        if template.startswith("(") and "?" not in template:  # "(1.0 / {0})", "({0} * {1})": operands bind tighter
            args = [text if prec >= PRIMARY else f"({text})" for text, prec in operands]
        elif "?" in template:  # an operand that is itself a conditional keeps its parentheses: ?: nests to the right
            args = [text if "?" in text else strip_parentheses(text) for text, _prec in operands]
        else:
            args = [strip_parentheses(text) for text, _prec in operands]
        return template.format(*args), PRIMARY if _CALL.match(template) else 0

    # ---- statements
    def body(self) -> StageBody:
        statements: list[str] = []
        temps: list[tuple[str, str]] = []
        qualified: set[str] = set()
        chosen = temporaries(self.stage)
        for index, node in enumerate(chosen):
            value = strip_parentheses(self.expr(node)[0])
            name = self.names.fresh(temporary_base(node, index))
            type_name = self.dialect.type_name(node.type)
            if id(node) in self.qualifiers:
                type_name = f"{self.qualifiers[id(node)]} {type_name}"
                qualified.add(name)
            statements.append(self.dialect.declare.format(type=type_name, name=name, value=value))
            self.bound[id(node)] = name
            temps.append((name, name_of(node) or ""))
        for out in self.stage.outputs:
            value = strip_parentheses(self.expr(out.node)[0])
            statements.append(f"{self.interface.outputs[out.name]} = {value};")
        return StageBody(statements, count_ops(self.stage, len(chosen)), temps, qualified)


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


def count_ops(stage: Stage, temporary_count: int | None = None) -> Counts:
    """ALU and texture ops of the emitted code: each costly node is written exactly once."""
    nodes = [n for n in stage.nodes() if n.op not in FREE_OPS]
    tex = sum(1 for n in nodes if n.op in TEXTURE_OPS)
    if temporary_count is None:
        temporary_count = len(temporaries(stage))
    return Counts(alu=len(nodes) - tex, tex=tex, temporaries=temporary_count)


def write_body(dialect: Dialect, stage: Stage, interface: StageInterface, names: Names, target: str,
               qualifiers: Mapping[int, str] | None = None) -> StageBody:
    return ExpressionWriter(dialect, stage, interface, names, target, qualifiers).body()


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

