"""Engine packages (`emit --package three|webgpu`): ES modules that load an effect's emitted shaders
into an engine as they are, with its interface mapped onto the engine's names.

- webgpu.py writes NAME.webgpu.js: the WGSL, its bind-group layout, vertex buffers and uniform
  buffers (members at the reflection's offsets), from the reflection file.
- three.py writes NAME.three.js: a THREE.RawShaderMaterial of the glsl_es shaders, fed from
  three's attributes, matrices and camera.

What both share lives here: the package table, the JS spelling of values (matrices column-major,
as WebGL, WebGPU and three.js hold them), and the uniforms' default values (the example view's).
view.py is the example view (mesh, camera, textures, the interpreter's reference frame) and
browser.py drives headless Chromium for the tests.
"""
from __future__ import annotations

import importlib
import json
from typing import Mapping

import jinja2
import numpy as np

from dsl import Program
from dsl.host import user_inputs

PACKAGES = {"three": "glsl_es", "webgpu": "wgsl"}  # package -> the target whose files it loads
_ENV: jinja2.Environment | None = None


class PackageRefusal(Exception):
    """The package cannot carry this program (one line: what it lacks)."""


def template(name: str) -> jinja2.Template:
    """A skeleton under shadeonce/packages/templates/, with the delimiters of templates/ (none
    clashes with JavaScript's braces)."""
    global _ENV
    if _ENV is None:
        _ENV = jinja2.Environment(
            loader=jinja2.PackageLoader("shadeonce.packages", "templates"), undefined=jinja2.StrictUndefined,
            block_start_string="<%", block_end_string="%>", variable_start_string="<<",
            variable_end_string=">>", comment_start_string="<#", comment_end_string="#>",
            trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)
    return _ENV.get_template(name)


def js(value) -> str:
    """A JSON value as JavaScript source, keys in a stable order, on one line per top-level entry."""
    return json.dumps(value, indent=2, sort_keys=False, ensure_ascii=False)


def js_value(value, type_name: str):
    """A uniform's value as a package takes it: a number, or a flat list; a matrix ([row][column]
    in the DSL) column by column."""
    a = np.asarray(value, dtype=np.float64)
    if type_name in ("mat3", "mat4"):
        a = a.T
    flat = [float(x) for x in a.reshape(-1)]
    return flat[0] if type_name == "float" else flat


def user_uniforms(program: Program) -> list:
    """The user's uniform nodes of both stages (derived ones replaced by what they come from), once each."""
    seen: dict[str, object] = {}
    for kind in ("vertex", "fragment"):
        for node in user_inputs(program, kind):
            if node.attr[0] == "uniform":
                seen.setdefault(node.attr[1], node)
    return list(seen.values())


def defaults(program: Program) -> dict[str, object]:
    """Every user uniform's default (the example view's value), as js_value spells it."""
    from .view import default_value

    return {node.attr[1]: js_value(default_value(node), node.type.name) for node in user_uniforms(program)}


def package_files(package: str, program: Program, emitted: Mapping, name: str) -> dict[str, str]:
    """The files of one package for a built program, by file name; PackageRefusal if it cannot."""
    if package not in PACKAGES:
        raise KeyError(package)
    target = PACKAGES[package]
    if target not in emitted:
        raise PackageRefusal(f"--package {package} loads the {target} target's shaders; add {target} to --target")
    return importlib.import_module(f"shadeonce.packages.{package}").files(program, emitted, name)
