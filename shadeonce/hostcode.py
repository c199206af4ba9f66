"""Host code of derived uniforms: NAME.host.py and NAME.host.js, which compute the preshaders.

A derived uniform (`so_preN`, dsl/passes/preshade.py) is an expression over the user's uniforms
that the host evaluates once per draw. Each expression is written out per component, so the two
files need nothing but scalar arithmetic: Python with NumPy float64 scalars (IEEE results for a
division by zero, as the interpreter gives), JavaScript with its own doubles. Ops are spelled
from SCALAR below (elementwise ops, with a scalar operand broadcast over a vector's components)
or built from components (dot, cross, normalize, length, reflect, matmul, swizzle, construct).
Matrices are read column by column: component c * rows + r is row r of column c, as the
interpreter and WebGL hold them.

The Python file defines `derive(uniforms)`: a mapping of the user's uniforms (numbers, sequences,
[row][column] matrices as the DSL and `shadeonce eval` take them) to {derived name: float or
list; a matrix as [row][column] lists}. The JavaScript file exports the same `derive`; a vector or
matrix may be an array, a nested [row][column] array, or an object with toArray() (three.js's
Vector3, Color, Matrix4, whose arrays are column-major).
"""
from __future__ import annotations

import math

from dsl.ir import Node, Program, topological
from dsl.ops import OPS
from dsl.passes.expand import rules as expansion_rules
from dsl.passes.rewrite import Rewriter

# op -> (Python, JavaScript) over scalar components {0}, {1}, {2}
SCALAR = {
    "add": ("({0} + {1})", "({0} + {1})"),
    "sub": ("({0} - {1})", "({0} - {1})"),
    "mul": ("({0} * {1})", "({0} * {1})"),
    "div": ("({0} / {1})", "({0} / {1})"),
    "neg": ("(-{0})", "(-{0})"),
    "lt": ("({0} < {1})", "({0} < {1})"),
    "le": ("({0} <= {1})", "({0} <= {1})"),
    "gt": ("({0} > {1})", "({0} > {1})"),
    "ge": ("({0} >= {1})", "({0} >= {1})"),
    "eq": ("({0} == {1})", "({0} === {1})"),
    "ne": ("({0} != {1})", "({0} !== {1})"),
    "abs": ("np.abs({0})", "Math.abs({0})"),
    "sign": ("np.sign({0})", "Math.sign({0})"),
    "min": ("np.minimum({0}, {1})", "Math.min({0}, {1})"),
    "max": ("np.maximum({0}, {1})", "Math.max({0}, {1})"),
    "clamp": ("np.minimum(np.maximum({0}, {1}), {2})", "Math.min(Math.max({0}, {1}), {2})"),
    "saturate": ("np.minimum(np.maximum({0}, 0.0), 1.0)", "Math.min(Math.max({0}, 0.0), 1.0)"),
    "mix": ("({0} * (1.0 - {2}) + {1} * {2})", "({0} * (1.0 - {2}) + {1} * {2})"),
    "step": ("(0.0 if {1} < {0} else 1.0)", "({1} < {0} ? 0.0 : 1.0)"),
    "smoothstep": ("so_smoothstep({0}, {1}, {2})", "so_smoothstep({0}, {1}, {2})"),
    "sqrt": ("np.sqrt({0})", "Math.sqrt({0})"),
    "rsqrt": ("(1.0 / np.sqrt({0}))", "(1.0 / Math.sqrt({0}))"),
    "rcp": ("(1.0 / {0})", "(1.0 / {0})"),
    "pow": ("np.power({0}, {1})", "Math.pow({0}, {1})"),
    "exp2": ("np.exp2({0})", "Math.pow(2.0, {0})"),
    "log2": ("np.log2({0})", "Math.log2({0})"),
    "sin": ("np.sin({0})", "Math.sin({0})"),
    "cos": ("np.cos({0})", "Math.cos({0})"),
    "floor": ("np.floor({0})", "Math.floor({0})"),
    "fract": ("({0} - np.floor({0}))", "({0} - Math.floor({0}))"),
    "select": ("({1} if {0} else {2})", "({0} ? {1} : {2})"),
    # issue 10 point 5
    "exp": ("np.exp({0})", "Math.exp({0})"),
    "log": ("np.log({0})", "Math.log({0})"),
    "tan": ("np.tan({0})", "Math.tan({0})"),
    "asin": ("np.arcsin({0})", "Math.asin({0})"),
    "acos": ("np.arccos({0})", "Math.acos({0})"),
    "atan": ("np.arctan({0})", "Math.atan({0})"),
    "atan2": ("np.arctan2({0}, {1})", "Math.atan2({0}, {1})"),
    "mod": ("({0} - {1} * np.floor({0} / {1}))", "({0} - {1} * Math.floor({0} / {1}))"),
    "fma": ("({0} * {1} + {2})", "({0} * {1} + {2})"),
    "trunc": ("np.trunc({0})", "Math.trunc({0})"),
    # halves to even: Math.round takes a half up, so a half goes through the even neighbour
    "round": ("np.rint({0})", "(Math.abs({0} % 1.0) === 0.5 ? 2.0 * Math.round({0} / 2.0) : Math.round({0}))"),
    "ceil": ("np.ceil({0})", "Math.ceil({0})"),
}
# matrix ops that only move components (dsl.ops' rows; inverse and determinant are expanded into
# cofactors first, dsl.passes.expand): component lists from the operands' component lists
SHUFFLES = {
    "transpose": lambda m: list(OPS["transpose"].numpy(None, None, m)),
    "columns": lambda *cols: [x for c in cols for x in c],
    "rows": lambda *rows: list(OPS["rows"].numpy(None, None, *rows)),
    "mat3_of": lambda m: list(OPS["mat3_of"].numpy(None, None, m)),
}
LANGUAGES = ("python", "javascript")


class HostCodeError(Exception):
    """A derived uniform uses an op that host code cannot compute (a texture or derivative): names it."""


def literal(x, language: str) -> str:
    if isinstance(x, bool):
        return ("True" if x else "False") if language == "python" else ("true" if x else "false")
    if math.isnan(x):
        return "np.nan" if language == "python" else "NaN"
    if math.isinf(x):
        sign = "-" if x < 0 else ""
        return f"{sign}np.inf" if language == "python" else f"{sign}Infinity"
    return repr(float(x))


class _Writer:
    """Statements computing each node's components into fresh names, operands first."""

    def __init__(self, language: str):
        self.language = language
        self.lines: list[str] = []
        self.components: dict[int, list[str]] = {}
        self.inputs: dict[str, Node] = {}
        self.bound = 0  # values named so far: each bind gets a fresh number

    def bind(self, node: Node, expressions: list[str]) -> None:
        names = []
        self.bound += 1
        for i, expression in enumerate(expressions):
            name = f"so_v{self.bound}_{i}"
            self.lines.append(f"{name} = {expression}" if self.language == "python" else f"const {name} = {expression};")
            names.append(name)
        self.components[id(node)] = names

    def node(self, node: Node) -> None:
        c = [self.components[id(a)] for a in node.args]
        py = self.language == "python"
        if node.op == "input":
            role, name = node.attr
            if role != "uniform":
                raise HostCodeError(f"{node.loc or name}: a derived uniform reads the {role} {name}")
            self.inputs[name] = node
            size = 1 if node.type.is_scalar else node.type.size if not node.type.is_matrix else node.type.shape[0] ** 2
            if py:
                self.components[id(node)] = [f"so_in[{name!r}][{i}]" for i in range(size)]
            else:
                self.components[id(node)] = [f"so_in.{name}[{i}]" for i in range(size)]
            return
        if node.op == "const":
            self.bind(node, [literal(v, self.language) for v in node.attr])
        elif node.op == "swizzle":
            self.components[id(node)] = [c[0][i] for i in node.attr]
        elif node.op == "construct":
            self.components[id(node)] = [x for part in c for x in part]
        elif node.op == "dot":
            self.bind(node, [" + ".join(f"{a} * {b}" for a, b in zip(*c))])
        elif node.op == "length":
            root = "np.sqrt" if py else "Math.sqrt"
            self.bind(node, [f"{root}({' + '.join(f'{a} * {a}' for a in c[0])})"])
        elif node.op == "normalize":
            root = "np.sqrt" if py else "Math.sqrt"
            self.bind(node, [f"1.0 / {root}({' + '.join(f'{a} * {a}' for a in c[0])})"])
            scale = self.components.pop(id(node))[0]
            self.bind(node, [f"{a} * {scale}" for a in c[0]])
        elif node.op == "cross":
            (a, b) = c
            self.bind(node, [f"{a[1]} * {b[2]} - {a[2]} * {b[1]}", f"{a[2]} * {b[0]} - {a[0]} * {b[2]}",
                             f"{a[0]} * {b[1]} - {a[1]} * {b[0]}"])
        elif node.op == "reflect":
            (i, n) = c
            self.bind(node, [" + ".join(f"{x} * {y}" for x, y in zip(n, i))])
            d = self.components.pop(id(node))[0]
            self.bind(node, [f"{ic} - 2.0 * {d} * {nc}" for ic, nc in zip(i, n)])
        elif node.op == "matmul":
            m, v = c
            rows = {9: 3, 16: 4}[len(m)]
            columns = [v[j * rows:(j + 1) * rows] for j in range(len(v) // rows)]  # one for a vector
            self.bind(node, [" + ".join(f"{m[col * rows + r]} * {x[col]}" for col in range(rows))
                             for x in columns for r in range(rows)])
        elif node.op in SHUFFLES:
            self.components[id(node)] = SHUFFLES[node.op](*c)
        elif node.op == "column":
            rows = node.type.size
            self.components[id(node)] = c[0][node.attr * rows:(node.attr + 1) * rows]
        elif node.op == "outer":
            self.bind(node, [f"{x} * {y}" for y in c[1] for x in c[0]])
        elif node.op in SCALAR:
            template = SCALAR[node.op][0 if py else 1]
            size = max(len(x) for x in c)
            self.bind(node, [template.format(*(x[i] if len(x) > 1 else x[0] for x in c)) for i in range(size)])
        else:
            raise HostCodeError(f"{node.loc or '<derived uniform>'}: op {node.op!r} has no host code")


def _write(program: Program, language: str):
    writer = _Writer(language)
    results = []
    expand = Rewriter(expansion_rules(["inverse", "determinant"]))  # into ops written per component
    for name, expression in program.derived:
        expression = expand(expression)
        for node in topological([expression]):
            if id(node) not in writer.components:
                writer.node(node)
        results.append((name, expression, writer.components[id(expression)]))
    return writer, results


def _listed(parts: list[str], expression: Node) -> str:
    """A vector's components as a list; a matrix's as [row][column] lists, as uniforms are given."""
    if not expression.type.is_matrix:
        return "[" + ", ".join(parts) + "]"
    n = expression.type.shape[0]
    return "[" + ", ".join("[" + ", ".join(parts[c * n + r] for c in range(n)) + "]" for r in range(n)) + "]"


def python_host_code(program: Program, title: str) -> str:
    """NAME.host.py: `derive(uniforms)` and the names it reads and returns."""
    writer, results = _write(program, "python")
    body = [f"        {line}" for line in writer.lines]
    returned = []
    for name, expression, parts in results:
        value = f"float({parts[0]})" if len(parts) == 1 else _listed([f"float({p})" for p in parts], expression)
        returned.append(f"            {name!r}: {value},")
    inputs = sorted(writer.inputs)
    unpack = [f"        so_in[{name!r}] = so_components(uniforms[{name!r}], {writer.inputs[name].type.is_matrix})"
              for name in inputs]
    return "\n".join([
        f'"""{title}: the derived uniforms (preshaders) from the user\'s uniforms, written by shadeonce."""',
        "import numpy as np",
        "",
        f"INPUTS = {tuple(inputs)!r}",
        f"DERIVED = {dict((name, e.type.name) for name, e, _ in results)!r}",
        "",
        "",
        "def so_components(value, is_matrix):",
        '    """float64 components of a uniform; a [row][column] matrix column by column."""',
        "    array = np.asarray(value, dtype=np.float64)",
        "    return list((array.T if is_matrix else array).reshape(-1))",
        "",
        "",
        "def so_smoothstep(e0, e1, x):",
        "    t = np.minimum(np.maximum((x - e0) / (e1 - e0), 0.0), 1.0)",
        "    return t * t * (3.0 - 2.0 * t)",
        "",
        "",
        "def derive(uniforms):",
        '    """{derived uniform: value} from the user\'s uniforms (a mapping by name)."""',
        "    so_in = {}",
        "    with np.errstate(all='ignore'):",
        *unpack,
        *body,
        "        return {",
        *returned,
        "        }",
        "",
    ])


def javascript_host_code(program: Program, title: str) -> str:
    """NAME.host.js: an ES module exporting `derive(uniforms)`, INPUTS and DERIVED."""
    writer, results = _write(program, "javascript")
    inputs = sorted(writer.inputs)
    returned = []
    for name, expression, parts in results:
        value = parts[0] if len(parts) == 1 else _listed(parts, expression)
        returned.append(f"    {name}: {value},")
    unpack = [f"  so_in.{name} = soComponents(uniforms.{name}, {str(writer.inputs[name].type.is_matrix).lower()});"
              for name in inputs]
    derived = ", ".join(f"{name}: {e.type.name!r}" for name, e, _ in results)
    return "\n".join([
        f"// {title}: the derived uniforms (preshaders) from the user's uniforms, written by shadeonce",
        "",
        f"export const INPUTS = [{', '.join(repr(n) for n in inputs)}];",
        f"export const DERIVED = {{{derived}}};",
        "",
        "// a number, an array, a nested [row][column] array, or an object with toArray() (column-major)",
        "function soComponents(value, isMatrix) {",
        "  if (typeof value === 'number') return [value];",
        "  if (value && typeof value.toArray === 'function') return value.toArray();",
        "  if (isMatrix && Array.isArray(value[0])) {",
        "    const out = [];",
        "    for (let c = 0; c < value.length; c++) for (let r = 0; r < value.length; r++) out.push(value[r][c]);",
        "    return out;",
        "  }",
        "  return Array.from(value);",
        "}",
        "",
        "function so_smoothstep(e0, e1, x) {",
        "  const t = Math.min(Math.max((x - e0) / (e1 - e0), 0.0), 1.0);",
        "  return t * t * (3.0 - 2.0 * t);",
        "}",
        "",
        "export function derive(uniforms) {",
        "  const so_in = {};",
        *unpack,
        *[f"  {line}" for line in writer.lines],
        "  return {",
        *returned,
        "  };",
        "}",
        "",
    ])


def host_files(program: Program, name: str) -> dict[str, str]:
    """{suffix: text} of the two host-code files."""
    title = f"{program.name}, scene {program.scene}"
    return {".host.py": python_host_code(program, title), ".host.js": javascript_host_code(program, title)}
