"""Random well-typed DSL programs for differential fuzzing, as a hypothesis strategy.

A recipe is a list of steps of plain integers (so hypothesis can shrink it); `recipe_effect` turns
it into an Effect whose fragment stage traces values from varyings, uniforms, constants and a
texture through every op of dsl.ops.OPS (values are reused, so programs are DAGs, not trees).
`random_inputs` gives in-domain inputs for it. The passes' property tests (tests/test_passes.py)
and the differential fuzzer (tests/test_fuzz.py, benchmarks/fuzz.py) both draw from it.
"""
from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from . import trace
from .effect import Effect, FragmentStage
from .trace import (array, cond, fori_loop, function, to_float, to_int, while_loop)
from .trace import (abs_, clamp, cos, cross, dFdx, dFdy, dot, exp2, floor, fract, length, log2, max_, min_, mix,
                    normalize, pow_, reflect, rsqrt, saturate, select, sign, sin, smoothstep, sqrt, step, texture,
                    texture_bias, texture_grad, texture_lod, vec2, vec3, vec4, mat3, mat4)

CTOR = {1: lambda *p: p[0], 2: vec2, 3: vec3, 4: vec4}
CONSTANTS = [0.0, 1.0, -1.0, 2.0, 0.5, 0.25, 3.0, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0),
             (0.0, 0.0, 0.0, 1.0), (0.0, 2.0, 0.0), (1.0, 1.0, 1.0, 1.0), (0.5, 0.0)]
UNARY = {"abs": abs_, "sign": sign, "sqrt": sqrt, "rsqrt": rsqrt, "exp2": exp2, "log2": log2, "sin": sin,
         "cos": cos, "floor": floor, "fract": fract, "saturate": saturate, "neg": lambda x: -x,
         "rcp": lambda x: trace.apply("rcp", x)}
BINARY = {"add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
          "div": lambda a, b: a / b, "min": min_, "max": max_, "pow": pow_, "step": step}
TERNARY = {"clamp": clamp, "mix": mix, "smoothstep": smoothstep}
COMPARE = {"lt": lambda a, b: a < b, "le": lambda a, b: a <= b, "gt": lambda a, b: a > b,
           "ge": lambda a, b: a >= b, "eq": trace.equal, "ne": trace.not_equal}
# issue 10 point 5, as kinds of their own so that the recipes kept as regressions keep their meaning;
# operands are kept in each function's domain (asin of a sine), so values stay finite
BUILTIN = {"exp": lambda a, b: trace.exp(saturate(a) * 4.0 - 2.0), "log": lambda a, b: trace.log(abs_(a) + 0.5),
           "tan": lambda a, b: trace.tan(sin(a)), "asin": lambda a, b: trace.asin(sin(a)),
           "acos": lambda a, b: trace.acos(cos(a)), "atan": lambda a, b: trace.atan(a),
           "atan2": lambda a, b: trace.atan2(a, b), "mod": lambda a, b: trace.mod(a, abs_(b) + 0.5),
           "fma": lambda a, b: trace.fma(a, b, a), "trunc": lambda a, b: trace.trunc(a),
           "round": lambda a, b: trace.round_(a), "ceil": lambda a, b: trace.ceil(a)}
MATRIX = ("matrix_product", "transpose", "inverse", "determinant", "outer", "columns", "column", "mat3_of")
KINDS = (["unary"] * 3 + ["binary"] * 4 + ["ternary", "compare", "select", "dot", "cross", "normalize", "length",
         "reflect", "swizzle", "swizzle", "construct", "construct", "matmul", "texture", "derivative", "const",
         "builtin", "matrix", "texture_grad"])
# ops the recipes reach (besides input and const); tests check this covers the table
REACHED = (set(UNARY) | set(BINARY) | set(TERNARY) | set(COMPARE) |
           {"select", "dot", "cross", "normalize", "length", "reflect", "swizzle", "construct", "matmul",
            "sample", "sample_lod", "sample_bias", "sample_grad", "dfdx", "dfdy"} | set(BUILTIN)
           | set(MATRIX) - {"matrix_product"} | {"rows"})

# steps of the grown language (dsl/trace.py: control flow, ints, local arrays, functions), drawn
# when a Builder is made with language=True; each makes a float value of the kind the others use
LANGUAGE_KINDS = ["branch", "branch", "loop", "traced_loop", "march", "integer", "integer", "local_array",
                  "call", "bool_logic"]
REACHED_BY_LANGUAGE = {"cond", "for", "while", "call", "param", "get", "index", "set_index", "make_array",
                       "to_float", "to_int", "rem", "and", "or", "xor", "not", "shl", "shr"}
INT_BINARY = {"add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
              "div": lambda a, b: a / (b | 1), "rem": lambda a, b: a % (b | 1), "and": lambda a, b: a & b,
              "or": lambda a, b: a | b, "xor": lambda a, b: a ^ b, "shl": lambda a, b: a << (b & 7),
              "shr": lambda a, b: a >> (b & 7)}


@function
def fuzz_blend(x, y):
    """A user function the recipes call, traced once per argument types."""
    return x * 0.5 + y * y


Step = st.tuples(st.sampled_from(KINDS), st.integers(0, 2 ** 16), st.integers(0, 2 ** 16),
                 st.integers(0, 2 ** 16), st.integers(0, 2 ** 16))
recipes = st.lists(Step, min_size=3, max_size=30)
LanguageStep = st.tuples(st.sampled_from(KINDS + LANGUAGE_KINDS * 2), st.integers(0, 2 ** 16),
                         st.integers(0, 2 ** 16), st.integers(0, 2 ** 16), st.integers(0, 2 ** 16))
language_recipes = st.lists(LanguageStep, min_size=3, max_size=30)


def random_recipe(rng: np.random.Generator, low: int, high: int, language: bool = False) -> list[tuple]:
    """A recipe of low to high - 1 steps drawn from `rng`, for fixed sweeps outside hypothesis;
    with `language`, steps of control flow, ints, local arrays and functions too."""
    kinds = KINDS + LANGUAGE_KINDS * 2 if language else KINDS
    return [(kinds[rng.integers(len(kinds))], *map(int, rng.integers(0, 2 ** 16, 4)))
            for _ in range(rng.integers(low, high))]


class Builder:
    """Turns a recipe into well-typed traced values."""

    def __init__(self, f: FragmentStage, derivatives: bool = True, levels: bool = True, bool_selects: bool = False):
        self.f = f
        self.values = [f.varying("a1", float), f.varying("a2", vec2), f.varying("a3", vec3),
                       f.varying("a4", vec4), f.uniform("s", float), f.uniform("k", float),
                       f.uniform("u3", vec3)]
        self.bools = []
        self.m3 = f.uniform("m3", mat3)
        self.m4 = f.uniform("m4", mat4)
        self.tex = f.texture("tex")
        self.derivatives = derivatives
        self.levels = levels
        self.bool_selects = bool_selects

    def of_size(self, size: int, pick: int):
        candidates = [v for v in self.values if v.type.size == size]
        return candidates[pick % len(candidates)]

    def any(self, pick: int):
        return self.values[pick % len(self.values)]

    def partner(self, a, pick: int):
        """An operand that broadcasts with a: the same size, or (every third pick) a float."""
        return self.of_size(1 if pick % 3 == 0 else a.type.size, pick // 3)

    def small_int(self, x, pick: int):
        """An int from a float value, bounded so that no target meets an undefined conversion."""
        if not x.type.is_scalar:
            x = getattr(x, "xyzw"[pick % x.type.size])
        return to_int(clamp(x * 3.0, -1000.0, 1000.0))

    def language_step(self, kind: str, a, p1: int, p2: int, p3: int):
        """One step of the grown language: a float value of a's type (or a float)."""
        size = a.type.size
        if kind == "branch":
            other = self.of_size(size, p2)
            pred = self.small_int(a, p1) > self.small_int(other, p3) if p3 % 2 else \
                self.of_size(1, p1) > self.of_size(1, p2)
            forms = [lambda: list(UNARY.values())[p1 % len(UNARY)](a), lambda: a * other + 1.0, lambda: other]
            return cond(pred, forms[p2 % 3], forms[(p2 + 1 + p3 % 2) % 3])
        if kind in ("loop", "traced_loop"):
            bound = 1 + p1 % 4 if kind == "loop" else to_int(clamp(self.of_size(1, p2) + 2.0, 0.0, 4.0))
            other = self.partner(a, p3)
            return fori_loop(0, bound, lambda i, acc: acc * 0.5 + other * to_float(i), a)
        if kind == "march":
            limit = min_(abs_(self.of_size(1, p1)), 4.0)
            step = 0.25 + abs_(self.of_size(1, p2)) * 0.125
            other = self.partner(a, p3)
            t, acc = while_loop(lambda t, acc: t < limit, lambda t, acc: (t + step, acc + other * 0.5), (0.0, a))
            return acc + t
        if kind == "integer":
            i, j = self.small_int(a, p1), self.small_int(self.any(p2), p3)
            value = list(INT_BINARY.values())[p1 % len(INT_BINARY)](i, j)
            if p3 % 4 == 0:
                value = ~value
            return to_float(value)
        if kind == "local_array":
            b, c = self.of_size(size, p2), self.of_size(size, p3)
            values = array(a.type, 3)(a, b, c)
            if p1 % 2:
                values = values.set(self.small_int(c, p1) % 3, b)
            return values[self.small_int(b, p2)]
        if kind == "call":
            return fuzz_blend(a, self.partner(a, p2))
        # bool_logic: & | ~ of comparisons choosing between two values
        other = self.partner(a, p2)
        x, y = self.of_size(1, p1), self.of_size(1, p3)
        pred = [lambda: (x < y) & (y > 0.0), lambda: (x < y) | (x > 1.0), lambda: ~(x < y)][p1 % 3]()
        return select(pred, a, other if other.type.size == size else self.of_size(size, p3))

    def step(self, kind: str, p0: int, p1: int, p2: int, p3: int) -> None:
        a = self.any(p0)
        if kind in LANGUAGE_KINDS:
            self.values.append(self.language_step(kind, a, p1, p2, p3))
            return
        size = a.type.size
        vectors = [v for v in self.values if v.type.size > 1]
        if kind == "unary":
            value = list(UNARY.values())[p1 % len(UNARY)](a)
        elif kind == "binary":
            b = self.partner(a, p2)
            first, second = (a, b) if p3 % 2 else (b, a)
            value = list(BINARY.values())[p1 % len(BINARY)](first, second)
        elif kind == "ternary":
            value = list(TERNARY.values())[p1 % len(TERNARY)](self.partner(a, p3), self.partner(a, p2), a)
        elif kind == "compare":
            self.bools.append(list(COMPARE.values())[p1 % len(COMPARE)](a, self.partner(a, p2)))
            return
        elif kind == "select" and self.bool_selects and p3 % 3 == 0 and len(self.bools) >= 2:
            # a select of bools (GLSL's mix() cannot take them), kept as a condition for later selects
            first = self.bools[p1 % len(self.bools)]
            second = next((b for b in self.bools[p2 % len(self.bools):] + self.bools if b.type == first.type))
            conds = [c for c in self.bools if c.type.size in (1, first.type.size)]
            self.bools.append(select(conds[p3 % len(conds)], first, second))
            return
        elif kind == "select":
            conds = [c for c in self.bools if c.type.size in (1, size)]
            cond = conds[p1 % len(conds)] if conds else a > self.partner(a, p1)
            value = select(cond, a, self.partner(a, p2) if cond.type.size == size else self.of_size(size, p2))
        elif kind in ("dot", "reflect", "normalize", "length"):
            v = vectors[p0 % len(vectors)]
            w = self.of_size(v.type.size, p1)
            value = {"dot": lambda: dot(v, w), "reflect": lambda: reflect(v, normalize(w)),
                     "normalize": lambda: normalize(v), "length": lambda: length(v)}[kind]()
        elif kind == "cross":
            value = cross(self.of_size(3, p0), self.of_size(3, p1))
        elif kind == "swizzle":
            v = vectors[p0 % len(vectors)]
            count = p1 % 4 + 1
            letters = ("xyzw", "rgba")[p3 % 2]
            name = "".join(letters[(p2 >> (2 * i)) % v.type.size] for i in range(count))
            value = getattr(v, name)
        elif kind == "construct":
            target = p1 % 3 + 2
            parts, left, pick = [], target, p2
            while left:
                width = min(left, pick % 3 + 1)
                parts.append(self.of_size(width, pick // 3))
                left -= width
                pick = pick // 7 + p3
            value = CTOR[target](*parts)
        elif kind == "matmul":
            value = self.m3 * self.of_size(3, p1) if p0 % 2 else self.m4 * self.of_size(4, p1)
        elif kind == "texture":
            uv = self.of_size(2, p1)
            level = self.of_size(1, p2)
            forms = (texture(self.tex, uv), texture_lod(self.tex, uv, level), texture_bias(self.tex, uv, level))
            value = forms[p3 % 3] if self.levels else forms[0]
            if p0 % 2:
                value = value.xyz
        elif kind == "texture_grad":  # a kind of its own, so kept regressions of "texture" keep their meaning
            uv = self.of_size(2, p1)
            value = texture_grad(self.tex, uv, self.of_size(2, p2), self.of_size(2, p3)) if self.levels \
                else texture(self.tex, uv)
        elif kind == "derivative" and self.derivatives:
            value = (dFdx, dFdy)[p1 % 2](a)
        elif kind == "builtin":
            value = list(BUILTIN.values())[p1 % len(BUILTIN)](a, self.partner(a, p2))
        elif kind == "matrix":
            value = self.matrix(MATRIX[p1 % len(MATRIX)], p0, p2, p3)
        else:
            c = CONSTANTS[p1 % len(CONSTANTS)]
            value = CTOR[len(c)](*c) if isinstance(c, tuple) else trace.lift(c)
        self.values.append(value)


    def matrix(self, form: str, p0: int, p2: int, p3: int):
        """A vector through one of the matrix builtins: uniform matrices, matrices built from the
        program's vectors (kept near the identity where one is inverted, so it stays invertible)."""
        n = 3 if p0 % 2 else 4
        m, ctor = (self.m3, mat3) if n == 3 else (self.m4, mat4)
        v = self.of_size(n, p2)
        units = [[1.0 if i == j else 0.0 for i in range(n)] for j in range(n)]
        built = ctor(*(self.of_size(n, p2 + j) * 0.25 + CTOR[n](*units[j]) for j in range(n)))
        if form == "matrix_product":
            return (m * built) * v
        if form == "transpose":
            return trace.transpose(m if p3 % 2 else built) * v
        if form == "inverse":
            return trace.inverse(built) * v
        if form == "determinant":
            return trace.determinant(built if p3 % 2 else m) * v
        if form == "outer":
            return trace.outer(v, self.of_size(n, p3)) * v
        if form == "columns":
            return built * v
        if form == "column":
            return (m if p3 % 2 else built)[p3 % n]
        if p3 % 3 == 0:  # a matrix from its rows, as the expansions write inverses
            return trace.apply("rows", *(built[j] for j in range(n))) * v
        return mat3(self.m4) * self.of_size(3, p2)


def as_vec4(v):
    return {1: lambda: vec4(v), 2: lambda: vec4(v, v.yx), 3: lambda: vec4(v, 1.0), 4: lambda: v}[v.type.size]()


def recipe_effect(recipe, derivatives: bool = True, levels: bool = True, extra: bool = True,
                  name: str = "random", bool_selects: bool = False) -> Effect:
    """The recipe's program: its last value (and with `extra`, one more) as colours.
    derivatives/levels/extra=False leaves out what the ARB target cannot express (dFdx, dFdy,
    explicit texture levels, a second colour output); bool_selects turns one select step in three
    into a select of bools, which later selects take as their condition."""

    def vertex(v, scene):
        v.position(vec4(v.attribute("position", vec3), 1.0))
        for varying, value_type in (("a1", float), ("a2", vec2), ("a3", vec3), ("a4", vec4)):
            v.out(varying, v.attribute("attr_" + varying, value_type))

    def fragment(f, scene):
        b = Builder(f, derivatives, levels, bool_selects)
        for recipe_step in recipe:
            b.step(*recipe_step)
        f.out("color", as_vec4(b.values[-1]))
        if extra:
            f.out("extra", as_vec4(b.any(recipe[0][4])))

    return Effect(name, vertex, fragment)


def random_inputs(seed: int, n: int = 64) -> dict:
    """Inputs for every user input of a recipe's fragment stage (n a multiple of 4: 2x2 quads)."""
    rng = np.random.default_rng(seed)
    return {
        "a1": rng.uniform(-2, 2, n), "a2": rng.uniform(-2, 2, (n, 2)), "a3": rng.uniform(-2, 2, (n, 3)),
        "a4": rng.uniform(-2, 2, (n, 4)), "s": np.float64(rng.uniform(-2, 2)), "k": np.float64(rng.uniform(-2, 2)),
        "u3": rng.uniform(-2, 2, 3), "m3": rng.uniform(-1, 1, (3, 3)), "m4": rng.uniform(-1, 1, (4, 4)),
        "tex": rng.uniform(0, 1, (4, 4, 4)),
    }
