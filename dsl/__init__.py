"""shadeonce's DSL: write an effect once with traced vector expressions.

    from dsl import *

Types and constructors: vec2-4, ivec2-4, uvec2-4, bvec2-4, int_, uint, mat3, mat4 (and Python's
float, int and bool), array(T, n) and struct(...); builtins as in GLSL (dot, normalize, saturate,
mix, texture, ...); `select` for per-pixel choices; cond, fori_loop and while_loop for control
flow; @function for functions (docs/language.md).
"""
from .effect import Effect, FragmentStage, VertexStage
from .ir import Node, Program, Stage, program_text, stage_text, validate
from .scene import DEFAULT as DEFAULT_SCENE, Scene, SceneError, Setting, load_scene
from .trace import (DSLError, Value, abs_, clamp, cos, cross, dFdx, dFdy, dot, equal, exp2, floor, fract, length,
                    log2, mat3, mat4, max_, min_, mix, named, normalize, not_equal, pow_, reflect, rsqrt, saturate, select,
                    sign, sin, smoothstep, sqrt, step, texture, texture_bias, texture_grad, texture_lod,
                    texture_size, texel_fetch, vec2, vec3, vec4)
from .trace import (acos, asin, atan, atan2, ceil, determinant, exp, fma, inverse, log, mod, outer, round_, tan,
                    transpose, trunc)
from .trace import (all_, and_, any_, array, bvec2, bvec3, bvec4, cond, fori_loop, function, int_, ivec2, ivec3, ivec4, not_,
                    or_, struct, to_bool, to_float, to_int, to_uint, uint, uvec2, uvec3, uvec4, while_loop)

__all__ = [
    "Effect", "VertexStage", "FragmentStage", "Program", "Stage", "Node", "Scene", "SceneError", "Setting", "DSLError",
    "DEFAULT_SCENE", "load_scene", "program_text", "stage_text", "validate", "Value",
    "vec2", "vec3", "vec4", "mat3", "mat4",
    "abs_", "clamp", "cos", "cross", "dFdx", "dFdy", "dot", "equal", "exp2", "floor", "fract", "length", "log2",
    "max_", "min_", "mix", "named", "normalize", "not_equal", "pow_", "reflect", "rsqrt", "saturate", "select", "sign",
    "sin", "smoothstep", "sqrt", "step", "texture", "texture_bias", "texture_grad", "texture_lod", "texture_size",
    "texel_fetch",
    # issue 10 point 5
    "acos", "asin", "atan", "atan2", "ceil", "determinant", "exp", "fma", "inverse", "log", "mod", "outer", "round_",
    "tan", "transpose", "trunc",
    "int_", "uint", "ivec2", "ivec3", "ivec4", "uvec2", "uvec3", "uvec4", "bvec2", "bvec3", "bvec4",
    "to_float", "to_int", "to_uint", "to_bool", "and_", "or_", "not_", "all_", "any_", "array", "struct",
    "cond", "fori_loop", "while_loop", "function",
]
