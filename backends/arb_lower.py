"""ARB lowering: IR -> IR rewrite rules that leave only ops ARB assembly has one instruction for.

Two kinds of rules, each a pure function Node -> Node | None for `dsl.passes.rewrite`:

* math rules turn ops ARB lacks into ops it has: normalize into DP3/RSQ/MUL, division into
  RCP/MUL, length and sqrt into RSQ/RCP, clamp into MAX/MIN, smoothstep, reflect, sign, vec2
  dot products, and every select into the one form CMP computes, `select(x < 0, a, b)`; the
  vertex program has no CMP, LRP, SIN or COS, so select and mix become SGE and MAD there;
* cost rules change nothing ARB could spell but make the program shorter or need fewer
  temporaries: a normalize whose few uses are dot products or single components is folded
  into them (`dot(normalize(x), l) = dot(x, l) * rsq(dot(x, x))`: the unit vector never needs a
  register); `a * (1 - x)` becomes `a - a * x` (one MAD); `vec4(a.rgb * X, a.a)` becomes
  `a * vec4(X, 1)`; and a constant appended to an affine expression of uniforms moves into the
  uniforms (`vec4(ambient + light_color * d, 1) = vec4(ambient, 1) + vec4(light_color, 0) * d`),
  whose spare components the host sets, so that the writer can emit one MAD and one MUL; a
  vector assembled from one vector's components plus uniform offsets is that vector plus a
  vector of the offsets (`vec2(uv.x + t.x, uv.y) = uv + vec2(t.x, 0)`), so no gathering MOVs
  come between a texture coordinate and its fetch.

Every rule keeps the value (for finite inputs) and the type; tests interpret the IR before and
after each one on random inputs. Cost rules that depend on how often a value is used read the
use counts of the stage as it was before the pass.
"""
from __future__ import annotations

import weakref
from dataclasses import replace
from typing import Callable

from dsl.ir import Node, Program, Stage, const, use_counts
from dsl.passes.expand import rules as expansion_rules
from dsl.passes.fold import fold_node
from dsl.passes.rewrite import Rewriter
from dsl.passes.simplify import construct_rules, select_rules, swizzle_rules
from dsl.trace import give_name, name_of
from dsl.types import FLOAT

from .arb_flatten import flatten_stage
from .common import BackendError

Rule = Callable[[Node], "Node | None"]


def _make(op: str, *args: Node, attr=None, loc=None) -> Node:
    return Node.make(op, args, None, attr, loc)


def _zero(loc=None) -> Node:
    return const(0.0, FLOAT, loc)


def _f(value: float, loc=None) -> Node:
    return const(value, FLOAT, loc)


def _rsq_len(x: Node, loc) -> Node:
    return _make("rsqrt", _make("dot", x, x, loc=loc), loc=loc)


# ----- math rules: ops ARB lacks --------------------------------------------------------------

def lower_normalize(node: Node) -> Node | None:
    (x,) = node.args
    return _make("mul", x, _rsq_len(x, node.loc), loc=node.loc)


def lower_div(node: Node) -> Node | None:
    a, b = node.args
    if a.is_splat(1.0) and b.type == node.type:  # 1 / b (as a cofactor expansion writes it) is RCP alone
        return _make("rcp", b, loc=node.loc)
    return _make("mul", a, _make("rcp", b, loc=node.loc), loc=node.loc)


def lower_length(node: Node) -> Node | None:
    (x,) = node.args
    # 1 / rsq(d) rather than d * rsq(d): the zero vector gives 0, not 0 * inf
    return _make("rcp", _rsq_len(x, node.loc), loc=node.loc)


def lower_sqrt(node: Node) -> Node | None:
    (x,) = node.args
    return _make("rcp", _make("rsqrt", x, loc=node.loc), loc=node.loc)


def lower_dot2(node: Node) -> Node | None:
    a, b = node.args
    if a.type.size != 2:
        return None
    x = [_make("swizzle", v, attr=(0,)) for v in (a, b)]
    y = [_make("swizzle", v, attr=(1,)) for v in (a, b)]
    return _make("add", _make("mul", x[0], x[1], loc=node.loc), _make("mul", y[0], y[1], loc=node.loc), loc=node.loc)


def lower_clamp(node: Node) -> Node | None:
    x, lo, hi = node.args
    return _make("min", _make("max", x, lo, loc=node.loc), hi, loc=node.loc)


def lower_reflect(node: Node) -> Node | None:
    i, n = node.args
    twice = _make("mul", _make("dot", n, i, loc=node.loc), _f(2.0), loc=node.loc)
    return _make("sub", i, _make("mul", n, twice, loc=node.loc), loc=node.loc)


def lower_smoothstep(node: Node) -> Node | None:
    e0, e1, x = node.args
    t = _make("saturate", _make("mul", _make("sub", x, e0, loc=node.loc),
                                _make("rcp", _make("sub", e1, e0, loc=node.loc), loc=node.loc), loc=node.loc),
              loc=node.loc)
    cubic = _make("sub", _f(3.0), _make("mul", t, _f(2.0), loc=node.loc), loc=node.loc)
    return _make("mul", _make("mul", t, t, loc=node.loc), cubic, loc=node.loc)


def lower_sign(node: Node) -> Node | None:
    (x,) = node.args
    t = node.type
    positive = _make("select", _make("lt", _make("neg", x), _zero()), const(1.0, t), const(0.0, t), loc=node.loc)
    return _make("select", _make("lt", x, _zero()), const(-1.0, t), positive, loc=node.loc)


def canonical_select(node: Node) -> Node | None:
    """Every select becomes select(x < 0, a, b), which is CMP x, a, b."""
    cond, a, b = node.args
    loc = node.loc
    if cond.op == "lt" and cond.args[1].is_splat(0.0):
        return None
    if cond.op not in ("lt", "gt", "le", "ge", "eq", "ne"):
        raise BackendError(f"{node.loc or '<effect>'}: select on a {cond.op} condition: the arb target "
                           f"compares with CMP only, so the condition must be a comparison (<, <=, >, >=, ==, !=)")
    p, q = cond.args
    if cond.op in ("lt", "ge"):
        d = _make("sub", p, q, loc=loc)
    elif cond.op in ("gt", "le"):
        d = _make("sub", q, p, loc=loc)
    else:
        d = _make("neg", _make("abs", _make("sub", p, q, loc=loc), loc=loc), loc=loc)
    if not d.type.is_vector and cond.type.is_vector:
        d = _make("construct", *([d] * cond.type.size))
    negative = _make("lt", d, _zero())
    flipped = cond.op in ("ge", "le", "eq")
    return _make("select", negative, b if flipped else a, a if flipped else b, loc=loc)


def vertex_select(node: Node) -> Node | None:
    """ARBvp1.0 has no CMP: select(x < 0, a, b) = mix(a, b, step(0, x)), step being SGE."""
    cond, a, b = node.args
    if not (cond.op == "lt" and cond.args[1].is_splat(0.0)):
        return None
    return _make("mix", a, b, _make("step", _zero(), cond.args[0], loc=node.loc), loc=node.loc)


def vertex_mix(node: Node) -> Node | None:
    """ARBvp1.0 has no LRP: mix(a, b, t) = a + t * (b - a), a SUB and a MAD."""
    a, b, t = node.args
    return _make("add", _make("mul", t, _make("sub", b, a, loc=node.loc), loc=node.loc), a, loc=node.loc)


def unsupported(target_stage: str, why: str) -> Rule:
    def refuse(node: Node) -> Node | None:
        raise BackendError(f"{node.loc or '<effect>'}: {node.op} has no lowering for the arb target "
                           f"({target_stage}): {why}")
    refuse.__name__ = f"refuse_{target_stage}"
    return refuse


def refuse_derivative(node: Node) -> Node | None:
    raise BackendError(f"{node.loc or '<effect>'}: {node.op} cannot be written for the arb target: ARB "
                       f"fragment programs have no derivative instructions, and a screen-space derivative "
                       f"cannot be rebuilt from extra texture fetches without the texture coordinate's own "
                       f"derivative; compute differences in texture space (e.g. a height map sampled a texel apart)")


def refuse_lod(node: Node) -> Node | None:
    raise BackendError(f"{node.loc or '<effect>'}: sample_lod (texture_lod) cannot be written for the arb target: "
                       f"ARBfp1.0 has TEX, TXB (bias) and TXP but no explicit level of detail")


def refuse_texture_forms(node: Node) -> Node | None:
    """What ARBfp1.0's TEX and TXB cannot take: a texel offset, a 2D array (no ARRAY2D target)."""
    where = node.loc or "<effect>"
    if node.attr is not None:
        raise BackendError(f"{where}: a texel offset cannot be written for the arb target: ARBfp1.0's TEX and TXB "
                           f"take none")
    if node.args[0].type.name == "texture2darray":
        raise BackendError(f"{where}: a 2D array texture cannot be sampled on the arb target: ARBfp1.0 has 1D, 2D, "
                           f"3D, CUBE and RECT targets only")
    return None


def refuse_grad(node: Node) -> Node | None:
    raise BackendError(f"{node.loc or '<effect>'}: sample_grad (texture_grad) cannot be written for the arb target: "
                       f"ARBfp1.0 has no explicit gradients")


# ----- builtins of issue 10 point 5 -----------------------------------------------------------

LOG2_E = 1.4426950408889634
LN_2 = 0.6931471805599453


def lower_exp(node: Node) -> Node | None:
    (x,) = node.args
    return _make("exp2", _make("mul", x, _f(LOG2_E), loc=node.loc), loc=node.loc)


def lower_log(node: Node) -> Node | None:
    (x,) = node.args
    return _make("mul", _make("log2", x, loc=node.loc), _f(LN_2), loc=node.loc)


def lower_tan(node: Node) -> Node | None:
    (x,) = node.args
    return _make("mul", _make("sin", x, loc=node.loc), _make("rcp", _make("cos", x, loc=node.loc), loc=node.loc),
                 loc=node.loc)


def lower_ceil(node: Node) -> Node | None:
    (x,) = node.args
    return _make("neg", _make("floor", _make("neg", x, loc=node.loc), loc=node.loc), loc=node.loc)


def lower_trunc(node: Node) -> Node | None:
    """floor toward zero: CMP of x's sign between -floor(-x) and floor(x)."""
    (x,) = node.args
    return _make("select", _make("lt", x, _zero()), lower_ceil(node), _make("floor", x, loc=node.loc), loc=node.loc)


def lower_round(node: Node) -> Node | None:
    """Halves to even: t = floor(x + 0.5) rounds a half up; where t - x is exactly 0.5 (SGE: it
    is never more) and t is odd (fract(t / 2) is then 0.5), step back by one. x + 0.5 rounds in
    fp32, so an x within an ULP below a half may go up (the C-like targets' round has no such edge)."""
    (x,) = node.args
    t = _make("floor", _make("add", x, _f(0.5), loc=node.loc), loc=node.loc)
    tie = _make("step", _f(0.5), _make("sub", t, x, loc=node.loc), loc=node.loc)
    odd = _make("mul", _make("fract", _make("mul", t, _f(0.5), loc=node.loc), loc=node.loc), _f(2.0), loc=node.loc)
    return _make("sub", t, _make("mul", tie, odd, loc=node.loc), loc=node.loc)


def product_to_vector(node: Node) -> Node | None:
    """(A * B) * v = A * (B * v): ARB multiplies a vector by a uniform matrix only; a matrix
    built from columns times v is the columns weighted by v's components (MUL, MAD); one built
    from rows is a dot product per row, and so is the transpose of one built from columns."""
    m, v = node.args
    if not v.type.is_vector:
        return None
    if m.op == "matmul":
        a, b = m.args
        return _make("matmul", a, _make("matmul", b, v, loc=node.loc), loc=node.loc)
    if m.op == "columns":
        terms = [_make("mul", c, _make("swizzle", v, attr=(j,)), loc=node.loc) for j, c in enumerate(m.args)]
        total = terms[0]
        for t in terms[1:]:
            total = _make("add", total, t, loc=node.loc)
        return total
    if m.op == "rows":
        return _make("construct", *(_make("dot", r, v, loc=node.loc) for r in m.args), loc=node.loc)
    if m.op == "transpose" and m.args[0].op in ("columns", "rows"):  # a TBN matrix's transpose: its rows
        flipped = "rows" if m.args[0].op == "columns" else "columns"
        return product_to_vector(_make("matmul", _make(flipped, *m.args[0].args, loc=m.loc), v, loc=node.loc))
    return None


def refuse_leftover_matrices(stage: Stage) -> None:
    """A matrix op left once the expansions and the rules above have run has no ARB form."""
    for node in stage.nodes():
        if node.op not in ("columns", "rows", "column", "transpose"):
            continue
        if node.op == "transpose" and node.args[0].is_input:
            continue  # transpose(M) * v of a uniform M: the writer reads M by rows (MUL, MAD)
        matrix = node.type if node.type.is_matrix else node.args[0].type
        raise BackendError(f"{node.loc or '<effect>'}: {node.op} of a {matrix.name} cannot be written for "
                           f"the arb target: ARB multiplies vectors by uniform matrices only (M * v, "
                           f"transpose(M) * v); a matrix of uniforms alone becomes a uniform the host computes "
                           f"(scene preshade = true)")


# atan(t) ~ t * P(t * t) on [0, 1]: P of degree 6, fitted by iteratively reweighted least squares
# toward the smallest largest error (benchmarks/arb_atan.py measures it: 2.5e-7 radians, about 4 ULP
# of fp32 at pi / 4); ARB assembly has no inverse trigonometric instruction
ATAN_COEFFICIENTS = (0.9999961141380128, -0.33317376622441913, 0.19807894318608124, -0.13233646087410056,
                     0.07962929033646048, -0.03360914573977346, 0.006813438488919882)
HALF_PI = 1.5707963267948966
PI = 3.141592653589793


def atan_of_unit(t: Node, loc=None) -> Node:
    """atan(t) for t in [0, 1] by the polynomial: t * P(t^2), P by Horner's rule (MADs)."""
    u = _make("mul", t, t, loc=loc)
    p = _f(ATAN_COEFFICIENTS[-1])
    for c in reversed(ATAN_COEFFICIENTS[:-1]):
        p = _make("add", _make("mul", p, u, loc=loc), _f(c), loc=loc)
    return _make("mul", t, p, loc=loc)


def _reflect_angle(cond: Node, around: float, r: Node, loc) -> Node:
    """around - r where cond holds, else r (a CMP)."""
    return _make("select", cond, _make("sub", _f(around), r, loc=loc), r, loc=loc)


def lower_atan(node: Node) -> Node | None:
    """atan(|x|) from the polynomial on min(|x|, 1/|x|) (atan(1/a) = pi/2 - atan(a)), x's sign after."""
    (x,) = node.args
    loc = node.loc
    ax = _make("abs", x, loc=loc)
    r = atan_of_unit(_make("min", ax, _make("rcp", ax, loc=loc), loc=loc), loc)
    r = _reflect_angle(_make("gt", ax, _f(1.0), loc=loc), HALF_PI, r, loc)
    return _make("select", _make("lt", x, _zero(), loc=loc), _make("neg", r, loc=loc), r, loc=loc)


def lower_atan2(node: Node) -> Node | None:
    """The angle of (x, y): the polynomial on min(|x|, |y|) / max(|x|, |y|), then the octant."""
    y, x = node.args
    loc = node.loc
    ax, ay = _make("abs", x, loc=loc), _make("abs", y, loc=loc)
    t = _make("mul", _make("min", ax, ay, loc=loc), _make("rcp", _make("max", ax, ay, loc=loc), loc=loc), loc=loc)
    r = _reflect_angle(_make("gt", ay, ax, loc=loc), HALF_PI, atan_of_unit(t, loc), loc)
    r = _reflect_angle(_make("lt", x, _zero(), loc=loc), PI, r, loc)
    return _make("select", _make("lt", y, _zero(), loc=loc), _make("neg", r, loc=loc), r, loc=loc)


def lower_asin_acos(node: Node) -> Node | None:
    """asin(x) = atan2(x, sqrt(1 - x^2)), acos(x) = atan2(sqrt(1 - x^2), x), as Vulkan's precision
    table defines their error too."""
    (x,) = node.args
    loc = node.loc
    side = _make("sqrt", _make("sub", _f(1.0), _make("mul", x, x, loc=loc), loc=loc), loc=loc)
    return _make("atan2", *((x, side) if node.op == "asin" else (side, x)), loc=loc)


def refuse_front_facing(node: Node) -> Node | None:
    if node.attr == ("builtin", "front_facing"):
        raise BackendError(f"{node.loc or '<effect>'}: f.front_facing cannot be written for the arb target: "
                           f"ARBfp1.0 has no front-facing fragment attribute")
    return None


BUILTIN_MATH = {
    "input": [refuse_front_facing],
    **expansion_rules(["inverse", "determinant", "outer", "mod", "fma", "mat3_of"]),
    "exp": [lower_exp], "log": [lower_log], "tan": [lower_tan], "ceil": [lower_ceil], "trunc": [lower_trunc],
    "round": [lower_round], "asin": [lower_asin_acos], "acos": [lower_asin_acos], "atan": [lower_atan],
    "atan2": [lower_atan2],
}
BUILTIN_MATH["matmul"] = [product_to_vector]
del BUILTIN_MATH["*"]  # the shared rules fold already

_SHARED_MATH = {
    "*": [fold_node],
    "swizzle": [swizzle_rules],
    "construct": [construct_rules],
    "normalize": [lower_normalize],
    "div": [lower_div],
    "length": [lower_length],
    "sqrt": [lower_sqrt],
    "dot": [lower_dot2],
    "clamp": [lower_clamp],
    "reflect": [lower_reflect],
    "smoothstep": [lower_smoothstep],
    "sign": [lower_sign],
    **BUILTIN_MATH,
}

# a condition the lowering itself folds to a constant is a plain choice (simplify.select_rules)
FRAGMENT_MATH = {**_SHARED_MATH, "select": [select_rules, canonical_select],
                 "dfdx": [refuse_derivative], "dfdy": [refuse_derivative], "sample_lod": [refuse_lod],
                 "sample_grad": [refuse_grad], "sample": [refuse_texture_forms], "sample_bias": [refuse_texture_forms],
                 "texture_size": [unsupported("ARBfp1.0", "there is no texture size query")],
                 "texel_fetch": [unsupported("ARBfp1.0", "there is no unfiltered texel fetch")]}

VERTEX_MATH = {**_SHARED_MATH, "select": [select_rules, canonical_select, vertex_select], "mix": [vertex_mix],
               "tan": [unsupported("ARBvp1.0", "vertex programs have no SIN or COS")],
               "sin": [unsupported("ARBvp1.0", "vertex programs have no SIN")],
               "cos": [unsupported("ARBvp1.0", "vertex programs have no COS")],
               "sample": [unsupported("ARBvp1.0", "vertex programs cannot sample textures")],
               "sample_bias": [unsupported("ARBvp1.0", "vertex programs cannot sample textures")],
               "sample_lod": [unsupported("ARBvp1.0", "vertex programs cannot sample textures")],
               "sample_grad": [unsupported("ARBvp1.0", "vertex programs cannot sample textures")]}


# ----- cost rules ------------------------------------------------------------------------------

# both are pure functions of a node, asked by rules at many nodes of one chain: remembered per
# node (weakly, as nodes are interned weakly) and computed with an explicit stack, so a long chain
# costs linear time and no recursion
_UNIFORM_ONLY: "weakref.WeakKeyDictionary[Node, bool]" = weakref.WeakKeyDictionary()
_EXTENDABLE: "weakref.WeakKeyDictionary[Node, dict[float, bool]]" = weakref.WeakKeyDictionary()


def is_uniform_only(node: Node) -> bool:
    """Built from uniforms and constants alone."""
    known = _UNIFORM_ONLY
    stack = [node]
    while stack:
        top = stack[-1]
        if top in known:
            stack.pop()
            continue
        if top.is_const or top.is_input:
            known[top] = top.is_const or top.attr[0] == "uniform"
            stack.pop()
            continue
        missing = [a for a in top.args if a not in known]
        if missing:
            stack.extend(missing)
            continue
        known[top] = all(known[a] for a in top.args)
        stack.pop()
    return known[node]


def _extendable_needs(e: Node, c: float) -> list[tuple[Node, float]]:
    """What _extendable(e, c) is made of."""
    if e.op == "add":
        a, b = e.args
        return [(a, c), (b, 0.0), (a, 0.0), (b, c)] if a.type == e.type and b.type == e.type else []
    if e.op == "mul" and c == 0.0:
        a, s = e.args
        if s.type.is_scalar and a.type == e.type:
            return [(a, 0.0)]
        if a.type.is_scalar and s.type == e.type:
            return [(s, 0.0)]
    return []


def _extendable(e: Node, c: float) -> bool:
    """vec(e, c) can be pushed into e's uniforms: e is affine in uniform vectors."""
    def known(n: Node, k: float) -> bool | None:
        return _EXTENDABLE.get(n, {}).get(k)

    stack = [(e, c)]
    while stack:
        node, k = stack[-1]
        if known(node, k) is not None:
            stack.pop()
            continue
        needs = _extendable_needs(node, k)
        missing = [(n, j) for n, j in needs if known(n, j) is None]
        if missing:
            stack.extend(missing)
            continue
        stack.pop()
        if node.is_input:
            value = node.attr[0] == "uniform" and node.type.is_vector
        elif node.op == "add" and needs:
            ac, b0, a0, bc = (known(n, j) for n, j in needs)
            value = bool(ac and b0 or a0 and bc)
        elif node.op == "mul" and needs:
            value = bool(known(*needs[0]))
        else:
            value = False
        _EXTENDABLE.setdefault(node, {})[k] = value
    return bool(known(e, c))


def _extend_parts(e: Node, c: float) -> list[tuple[Node, float]]:
    """The (operand, constant) pairs _extend(e, c) is built from."""
    if e.is_input:
        return []
    if e.op == "add":
        a, b = e.args
        return [(a, c), (b, 0.0)] if _extendable(a, c) and _extendable(b, 0.0) else [(a, 0.0), (b, c)]
    a, s = e.args
    return [(a, 0.0)] if s.type.is_scalar else [(s, 0.0)]


def _extend(e: Node, c: float) -> Node:
    """vec(e, c) for an _extendable e, pushed into its uniforms; operands first, with a stack."""
    built: dict[tuple[int, float], Node] = {}
    stack = [(e, c)]
    while stack:
        node, k = stack[-1]
        if (id(node), k) in built:
            stack.pop()
            continue
        parts = _extend_parts(node, k)
        missing = [(n, j) for n, j in parts if (id(n), j) not in built]
        if missing:
            stack.extend(missing)
            continue
        stack.pop()
        if node.is_input:
            made = _make("construct", node, _f(k), loc=node.loc)
        elif node.op == "add":
            made = _make("add", *(built[(id(n), j)] for n, j in parts), loc=node.loc)
        else:
            a, s = node.args
            extended = built[(id(parts[0][0]), 0.0)]
            made = _make("mul", extended, s, loc=node.loc) if s.type.is_scalar else \
                _make("mul", a, extended, loc=node.loc)
        built[(id(node), k)] = made
    return built[(id(e), c)]


def extend_into_uniforms(node: Node) -> Node | None:
    """vec4(ambient + light_color * d, 1) -> vec4(ambient, 1) + vec4(light_color, 0) * d."""
    if len(node.args) != 2:
        return None
    e, c = node.args
    if not c.is_const or not c.type.is_scalar or e.is_input or not e.type.is_vector:
        return None
    if not _extendable(e, c.attr[0]):
        return None
    return _extend(e, c.attr[0])


def _offset_of(part: Node, index: int) -> tuple[Node, Node] | None:
    """(x, u) when part is x[index] + u, x[index] - u (u negated) or x[index] (u = 0), with u a
    uniform-only scalar."""
    if part.op == "swizzle" and part.attr == (index,):
        return part.args[0], _zero(part.loc)
    if part.op in ("add", "sub") and part.type.is_scalar:
        a, b = part.args
        for component, u, negate in ((a, b, part.op == "sub"), (b, a, False) if part.op == "add" else (None, None, 0)):
            if component is not None and component.op == "swizzle" and component.attr == (index,) and is_uniform_only(u):
                return component.args[0], (_make("neg", u, loc=part.loc) if negate else u)
    return None


def offset_vector(node: Node) -> Node | None:
    """vec2(uv.x + t.x, uv.y) -> uv + vec2(t.x, 0.0): one vector ADD whose second operand is a
    local the host fills, instead of a scalar ADD and the MOVs that gather the coordinate into one
    register (ARB reads an operand from one register) -- each gather right before a texture fetch
    would cost a texture indirection, as the height map's four offset fetches did."""
    if not all(p.type.is_scalar for p in node.args):
        return None
    pieces = [_offset_of(p, i) for i, p in enumerate(node.args)]
    if any(p is None for p in pieces):
        return None
    base = pieces[0][0]
    if base.type.size != len(pieces) or any(x is not base for x, _ in pieces) or all(u.is_splat(0.0) for _, u in pieces):
        return None
    return _make("add", base, _make("construct", *(u for _, u in pieces), loc=node.loc), loc=node.loc)


def cost_passes() -> list[Callable[[dict[int, int]], dict[str, list[Rule]]]]:
    """The rules whose profit depends on how often a value is used, one pass each: a pass reads
    the use counts of the stage as it was when the pass began (rebuilt nodes have none)."""

    def complement_and_scalars(uses):
        def rule(node: Node) -> Node | None:
            """a * (1 - x) -> a - a * x and a * (x + 1) -> a * x + a: one MAD instead of two instructions."""
            for a, f in (node.args, node.args[::-1]):
                if f.op == "sub" and f.args[0].is_splat(1.0) and uses.get(id(f), 2) == 1 and not a.is_const:
                    return _make("sub", a, _make("mul", a, f.args[1], loc=node.loc), loc=node.loc)
                if f.op == "add" and f.args[1].is_splat(1.0) and uses.get(id(f), 2) == 1 and not a.is_const:
                    return _make("add", _make("mul", a, f.args[0], loc=node.loc), a, loc=node.loc)
            return None
        def scalars_first(node: Node) -> Node | None:
            """(a * v) * t -> v * (a * t) for scalars a, t and a vector v: the intermediate
            product is one component instead of a vector."""
            inner, t = node.args
            if not (inner.op == "mul" and t.type.is_scalar and inner.type.is_vector and uses.get(id(inner), 2) == 1):
                return None
            a, v = inner.args
            if not a.type.is_scalar:
                a, v = v, a
            if not a.type.is_scalar or a.is_const and t.is_const:
                return None
            # t first: operands are computed in order, and the later factor's inputs often die first
            return _make("mul", v, _make("mul", t, a, loc=node.loc), loc=node.loc)

        return {"mul": [rule]}, {"mul": [scalars_first]}

    def widen_product(uses):
        def rule(node: Node) -> Node | None:
            """vec4(a.rgb * X, a.a) -> a * vec4(X, 1): one MUL writes all four components."""
            if node.type.size != 4:
                return None
            base, factors, covered = None, [], []
            for part in node.args:
                if part.op == "swizzle":
                    src, idx, factor = part.args[0], part.attr, _f(1.0)
                elif part.op == "mul" and uses.get(id(part), 2) == 1:
                    for s, x in (part.args, part.args[::-1]):
                        if s.op == "swizzle" and (x.type.is_scalar or x.type.size == len(s.attr)):
                            src, idx, factor = s.args[0], s.attr, x
                            break
                    else:
                        return None
                else:
                    return None
                if base is None:
                    base = src
                if src is not base:
                    return None
                covered.extend(idx)
                if factor.type.is_scalar and len(idx) > 1:
                    factor = _make("construct", *([factor] * len(idx)))
                factors.append(factor)
            if base is None or base.type.size != 4 or tuple(covered) != (0, 1, 2, 3) or all(
                    f.is_splat(1.0) for f in factors):
                return None
            return _make("mul", base, _make("construct", *factors, loc=node.loc), loc=node.loc)
        return {"construct": [rule, extend_into_uniforms, construct_rules], "swizzle": [swizzle_rules]}

    def scale_by_complement(uses):
        return complement_and_scalars(uses)[0]

    def scalars_first(uses):
        return complement_and_scalars(uses)[1]

    def gathered_offsets(uses):
        return {"construct": [offset_vector]}

    return [scale_by_complement, scalars_first, widen_product, gathered_offsets]


def _scaled(node: Node) -> tuple[Node, Node] | None:
    """(x, s) when node is x * s for a vector x and a scalar s (a normalize is x * rsq(x.x))."""
    if node.op == "normalize":
        return node.args[0], _rsq_len(node.args[0], node.loc)
    if node.op == "mul" and node.type.is_vector:
        a, b = node.args
        if b.type.is_scalar and a.type == node.type:
            return a, b
        if a.type.is_scalar and b.type == node.type:
            return b, a
    return None


def unfold_scaled(stage: Stage) -> dict[int, Node]:
    """A vector x * s (a normalize, guarded or not) used at most twice, each time by a dot product
    or for one component, is replaced in its users by dot(x, y) * s or x.k * s: the scaled vector
    never occupies a register, at the price of one MUL per use beyond the first."""
    users: dict[int, list[Node]] = {}
    counts = use_counts(stage)
    for node in stage.nodes():
        for a in node.args:
            users.setdefault(id(a), []).append(node)
    replacements: dict[int, Node] = {}
    for node in stage.nodes():
        split = _scaled(node)
        if split is None or counts.get(id(node), 0) > 2:
            continue
        these = users.get(id(node), [])
        if len(these) != counts.get(id(node), 0):
            continue  # also an output
        if not all(u.op == "dot" and u.args[0] is not u.args[1] or u.op == "swizzle" and len(u.attr) == 1
                   for u in these):
            continue
        if any(id(u) in replacements for u in these):
            continue
        x, r = split
        for u in these:
            if u.op == "dot":
                other = u.args[1] if u.args[0] is node else u.args[0]
                replacements[id(u)] = _make("mul", _make("dot", x, other, loc=u.loc), r, loc=u.loc)
            else:
                replacements[id(u)] = _make("mul", _make("swizzle", x, attr=u.attr, loc=u.loc), r, loc=u.loc)
    return replacements



def _run(stage: Stage, rules) -> Stage:
    return Rewriter(rules).stage(stage)


def replace_nodes(stage: Stage, table: dict[int, Node]) -> Stage:
    """The stage with the nodes keyed (by identity, in the stage as given) in table replaced."""
    if not table:
        return stage
    memo: dict[int, Node] = {}

    def rebuild(node: Node) -> Node:
        hit = memo.get(id(node))
        if hit is None:
            swap = table.get(id(node))
            hit = rebuild(swap) if swap is not None else node.with_args(tuple(rebuild(a) for a in node.args))
            name = name_of(node)
            if name is not None:
                give_name(hit, name)
            memo[id(node)] = hit
        return hit

    for node in stage.nodes():  # bottom-up keeps recursion shallow
        rebuild(node)
    return stage.with_nodes(rebuild(o.node) for o in stage.outputs)


def lower_stage(stage: Stage) -> Stage:
    """The stage as the ARB writer takes it: control flow, integers and aggregates flattened
    (backends/arb_flatten.py), cost rules, then math rules, to a fixed point."""
    stage = flatten_stage(stage)
    stage = replace_nodes(stage, unfold_scaled(stage))
    for make in cost_passes():
        stage = _run(stage, make(use_counts(stage)))
    stage = _run(stage, VERTEX_MATH if stage.kind == "vertex" else FRAGMENT_MATH)
    refuse_leftover_matrices(stage)
    return stage


def lower_program(program: Program) -> Program:
    return replace(program, vertex=lower_stage(program.vertex), fragment=lower_stage(program.fragment))
