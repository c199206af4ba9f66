"""Backends: one module per target family. Each exposes `BACKEND`, an object with the interface of
`backends.common.Backend`; a module that serves several targets (glsl.py: glsl, glsl_es,
glsl_vk, profiles of one writer) also maps each of them in `BACKENDS`. No backend imports
another; what they share is in common.py.

TARGETS are the targets every report compares; every known target has a driver runner and a text reader;
ENGINE_TARGETS are the dialects engines load (WebGL2 and three.js, Vulkan). `--target all` is
ALL_TARGETS. OPTIONAL_TARGETS are variants written only when named: `glsl_es_highp`, GLSL ES
without mediump values; `glsl_vk_separate`, Vulkan GLSL with a texture2D and a sampler per
texture instead of combined samplers (naga's GLSL front end, as Bevy uses it, reads only that form).
"""
from __future__ import annotations

import importlib

TARGETS = ("glsl", "hlsl", "wgsl", "arb")
ENGINE_TARGETS = ("glsl_es", "glsl_vk")
ALL_TARGETS = TARGETS + ENGINE_TARGETS
OPTIONAL_TARGETS = ("glsl_es_highp", "glsl_vk_separate")
KNOWN_TARGETS = ALL_TARGETS + OPTIONAL_TARGETS
MODULES = {"glsl_es": "glsl", "glsl_es_highp": "glsl", "glsl_vk": "glsl", "glsl_vk_separate": "glsl"}  # target -> its module, where not the target's own name


def module_of(name: str) -> str:
    """The module under backends/ that writes target `name`."""
    return MODULES.get(name, name)


def get_backend(name: str):
    if name not in KNOWN_TARGETS:
        raise KeyError(f"unknown target {name!r}; accepted: {', '.join(KNOWN_TARGETS)}")
    module = importlib.import_module(f"backends.{module_of(name)}")
    return getattr(module, "BACKENDS", {}).get(name, module.BACKEND)
