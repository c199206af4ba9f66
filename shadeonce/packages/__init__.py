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

import numpy as np

from dsl import Program
from dsl.host import user_inputs

PACKAGES = {"three": "glsl_es", "webgpu": "wgsl"}  # package -> the target whose files it loads
_ENV = None  # a jinja2.Environment, made on first use


class PackageRefusal(Exception):
    """The package cannot carry this program (one line: what it lacks)."""


def template(name: str):
    """A skeleton under shadeonce/packages/templates/, with the delimiters of templates/ (none
    clashes with JavaScript's braces)."""
    import jinja2  # here: `emit` without --package never needs it

    global _ENV
    if _ENV is None:
        _ENV = jinja2.Environment(
            loader=jinja2.PackageLoader("shadeonce.packages", "templates"), undefined=jinja2.StrictUndefined,
            block_start_string="<%", block_end_string="%>", variable_start_string="<<",
            variable_end_string=">>", comment_start_string="<#", comment_end_string="#>",
            trim_blocks=True, lstrip_blocks=True, keep_trailing_newline=True, autoescape=False)
    return _ENV.get_template(name)


def js(value) -> str:
    """A JSON value as JavaScript source, nested two spaces per level."""
    return json.dumps(value, indent=2, ensure_ascii=False)


def js_table(table: Mapping[str, object]) -> str:
    """A flat {name: value} object as JavaScript source (and JSON), one entry per line."""
    lines = [f"  {json.dumps(k)}: {json.dumps(v)}" for k, v in table.items()]
    return "{\n" + ",\n".join(lines) + "\n}" if lines else "{}"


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
        raise PackageRefusal(f"the package loads the {target} target's shaders, which were not emitted")
    return importlib.import_module(f"shadeonce.packages.{package}").files(program, emitted, name)


def add_package_argument(parser) -> None:
    parser.add_argument("--package", metavar="P", default=None,
                        help=f"also write engine packages, comma-separated among {','.join(PACKAGES)}: "
                             f"NAME.three.js, NAME.webgpu.js (docs/engines.md)")


def resolve_packages(spec: str | None) -> list[str]:
    from ..compile import UserError

    if spec is None:
        return []
    names = [part.strip() for part in spec.split(",") if part.strip()]
    unknown = [n for n in names if n not in PACKAGES]
    if unknown or not names:
        raise UserError(f"--package {spec}: unknown package {','.join(unknown) or '(none named)'}; "
                        f"accepted: {', '.join(PACKAGES)}")
    return list(dict.fromkeys(names))


def emit_packages(effect_path: str, scene_paths, packages: list[str]) -> dict[str, bytes]:
    """Every package file of every scene, by file name: each program is built and the targets the
    packages load are emitted in this process (the shaders `emit` validated are the same bytes)."""
    from .. import compile as compiler

    files: dict[str, bytes] = {}
    if not packages:
        return files
    effect = compiler.load_effect(effect_path)
    for scene_path in scene_paths:
        program = compiler.build_program(effect, compiler.load_scene_arg(scene_path, effect), effect_path)
        name = compiler.output_name(program)
        emitted = compiler.emit_targets(program, sorted({PACKAGES[p] for p in packages}), validate=False)
        for package in packages:
            try:
                made = package_files(package, program, emitted, name)
            except PackageRefusal as err:
                raise compiler.UserError(f"--package {package}: {scene_path or 'the default scene'}: {err}") from None
            files.update({k: v.encode("utf-8") for k, v in made.items()})
    return files
