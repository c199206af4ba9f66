"""`shadeonce preview`: an HTML page of the effect on the example mesh, WebGPU and WebGL2 side by side, with the scene's uniforms as sliders.

`shadeonce preview EFFECT [--scene S] --html DIR` writes DIR/index.html, one self-contained file
(open it from disk in a browser with WebGPU; Chromium on Linux needs --enable-unsafe-webgpu):
the plane of shadeonce/packages/view.py, drawn once by the WebGPU package's module (the emitted
WGSL) and once by raw WebGL2 on the emitted glsl_es files. Each uniform the user sets (not the
matrices and eye the camera gives) has one slider per component over its domain's typical range;
moving one redraws both. Beside the page go the package module and the shaders it embeds
(NAME.webgpu.js, NAME.wgsl, NAME.es.vert, NAME.es.frag). With `?report` in its address the page
POSTs both frames to /result, which is how tests/test_packages.py checks it in headless Chromium.
"""
from __future__ import annotations

import json

import numpy as np

from dsl.domain import input_domain

from . import compile as compiler
from .packages import PackageRefusal, package_files, template, user_uniforms
from .packages.browser import WEB
from .packages.three import ENGINE_TYPES
from .packages.view import View, default_value, scene_document

PREVIEW_SIZE = 384
SLIDER_STEPS = 200
MODULES = ("scene.js", "webgl2.js", "readback.js")  # web/drivers/ modules the page inlines


def add_arguments(parser) -> None:
    compiler.add_effect_arguments(parser)
    parser.add_argument("--html", metavar="DIR", required=True, help="folder to write index.html and its files into")
    parser.add_argument("--size", metavar="PIXELS", type=int, default=PREVIEW_SIZE,
                        help=f"each canvas's width and height (default: {PREVIEW_SIZE})")


def sliders(program) -> list[dict]:
    """One slider per component of each user uniform an engine does not supply."""
    out = []
    for node in user_uniforms(program):
        name, t = node.attr[1], node.type
        if name in ENGINE_TYPES or t.is_matrix:
            continue
        domain = input_domain(node)
        low, high = max(domain.typical[0], domain.low), min(domain.typical[1], domain.high)
        value = np.atleast_1d(np.asarray(default_value(node), dtype=np.float64))
        low, high = min(low, float(value.min())), max(high, float(value.max()))
        labels = [name] if t.size == 1 else [f"{name}.{'xyzw'[i]}" for i in range(t.size)]
        for i, label in enumerate(labels):
            out.append({"uniform": name, "component": i if t.size > 1 else None, "label": label,
                        "min": low, "max": high, "step": (high - low) / SLIDER_STEPS, "value": float(value[i])})
    return out


def page_files(program, size: int) -> dict[str, str]:
    """index.html and the files beside it. A target that refuses the effect leaves its half of the
    page to say so in one line; the other half still draws."""
    name = compiler.output_name(program)
    emitted, refusals = {}, {}
    for target in ("wgsl", "glsl_es"):
        try:
            emitted.update(compiler.emit_targets(program, [target], validate=True))
        except compiler.UserError as err:
            refusals[target] = str(err)
    files = {name + suffix: text for result in emitted.values() for suffix, text in result.files.items()}
    webgpu_module, webgpu_refusal = None, refusals.get("wgsl")
    if "wgsl" in emitted:
        try:
            package = package_files("webgpu", program, emitted, name)
            files.update(package)
            webgpu_module = package[name + ".webgpu.js"]
        except PackageRefusal as err:
            webgpu_refusal = f"WebGPU package: {err}"
    es = emitted.get("glsl_es")
    view = View(width=size, height=size)
    modules = {m: (WEB / "drivers" / m).read_text() for m in MODULES}
    files["index.html"] = template("preview.html.j2").render(
        title=f"{program.name}, scene {program.scene}", size=size,
        scene=json.dumps(scene_document(program, view)),
        shaders=json.dumps({kind: code.text for kind, code in es.stages.items()} if es else None),
        bindings=json.dumps({kind: code.bindings for kind, code in es.stages.items()} if es else None),
        sliders=json.dumps(sliders(program)), webgpu=json.dumps(webgpu_module), refusal=json.dumps(webgpu_refusal),
        webgl2_refusal=json.dumps(refusals.get("glsl_es")), modules=json.dumps(modules), notes=list(program.notes))
    return files


def run(args) -> int:
    if args.size < 2 or args.size % 2:
        raise compiler.UserError(f"--size {args.size}: an even number of pixels, at least 2")
    program = compiler.program_for(args)
    files = page_files(program, args.size)
    for path in compiler.write_files(args.html, {k: v.encode("utf-8") for k, v in files.items()}):
        print(path)
    return 0

