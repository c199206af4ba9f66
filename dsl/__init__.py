"""shadeonce's DSL: write an effect once with traced vector expressions.

    from dsl import *

Types and constructors: vec2, vec3, vec4, mat3, mat4 (and Python's float); builtins as in GLSL
(dot, normalize, saturate, mix, texture, ...); `select` for per-pixel choices.
"""
from .effect import Effect, FragmentStage, VertexStage
from .ir import Node, Program, Stage, program_text, stage_text, validate
from .scene import DEFAULT as DEFAULT_SCENE, Scene, SceneError, Setting, load_scene
from .trace import (DSLError, Value, abs_, clamp, cos, cross, dFdx, dFdy, dot, equal, exp2, floor, fract, length,
                    log2, mat3, mat4, max_, min_, mix, named, normalize, not_equal, pow_, reflect, rsqrt, saturate, select,
                    sign, sin, smoothstep, sqrt, step, texture, texture_bias, texture_grad, texture_lod,
                    vec2, vec3, vec4)

__all__ = [
    "Effect", "VertexStage", "FragmentStage", "Program", "Stage", "Node", "Scene", "SceneError", "Setting", "DSLError",
    "DEFAULT_SCENE", "load_scene", "program_text", "stage_text", "validate", "Value",
    "vec2", "vec3", "vec4", "mat3", "mat4",
    "abs_", "clamp", "cos", "cross", "dFdx", "dFdy", "dot", "equal", "exp2", "floor", "fract", "length", "log2",
    "max_", "min_", "mix", "named", "normalize", "not_equal", "pow_", "reflect", "rsqrt", "saturate", "select", "sign",
    "sin", "smoothstep", "sqrt", "step", "texture", "texture_bias", "texture_grad", "texture_lod",
]
