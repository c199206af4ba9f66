"""Frames of the example view in headless Chromium, through each browser path, as arrays.

Paths: `webgpu` and `three` run their package's documented snippet (docs/engines.md) on the
package module `emit --package` writes; `webgl2` compiles the glsl_es files as emitted with raw
WebGL2 calls (web/drivers/frame.js). All cases go to one page load, so Chromium starts once.
"""
from __future__ import annotations

import base64
import json
import shutil
import tempfile
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from . import PACKAGES, package_files
from .browser import WEB, run_page
from .snippets import module_text, snippet
from .view import View, scene_document

PATHS = ("webgpu", "three", "webgl2")
NEEDS = {"webgpu": "wgsl", "three": "glsl_es", "webgl2": "glsl_es"}  # the target each path loads


def case_files(case_id: str, path: str, program, emitted: Mapping, name: str, view: View,
               edit: tuple[str, str] | None = None) -> tuple[dict, dict[str, str]]:
    """One case of frame.js and the files it needs, by file name. `edit` (old, new) replaces text
    once in the package module or the snippet: how a test plants a bug or a user's slip."""
    files = {f"{case_id}.scene.json": json.dumps(scene_document(program, view))}
    spec = {"id": case_id, "path": path, "scene": f"/case/{case_id}.scene.json"}
    if path in PACKAGES:
        files.update(package_files(path, program, emitted, f"{case_id}.{name}"))
        files[f"{case_id}.{path}.snippet.js"] = module_text(snippet(path), f"{case_id}.{name}")
        spec["snippet"] = f"/case/{case_id}.{path}.snippet.js"
        if edit is not None:
            edited = [filename for filename, text in files.items() if edit[0] in text]
            if not edited:
                raise ValueError(f"case {case_id}: no {edit[0]!r} to replace in its package or snippet")
            files[edited[0]] = files[edited[0]].replace(edit[0], edit[1], 1)
    else:
        es = emitted["glsl_es"]
        spec["shaders"] = {kind: code.text for kind, code in es.stages.items()}
        spec["bindings"] = {kind: code.bindings for kind, code in es.stages.items()}
    return spec, files


def render(cases: Iterable[tuple]) -> dict[str, np.ndarray | str]:
    """{case id: (height, width, 4) uint8 frame, row 0 on top, or the page's error text}; a case is
    case_files' arguments."""
    folder = Path(tempfile.mkdtemp(prefix="shadeonce-frames-"))
    try:
        specs = []
        for case in cases:
            spec, files = case_files(*case)
            specs.append(spec)
            for filename, text in files.items():
                (folder / filename).write_text(text)
        (folder / "cases.json").write_text(json.dumps(specs))
        results = run_page("web/drivers/frame.html?cases=/case/cases.json", {"/case/": folder, "/web/": WEB})
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    out: dict[str, np.ndarray | str] = {}
    for result in results:
        if "error" in result:
            out[result["id"]] = result["error"]
        else:
            pixels = np.frombuffer(base64.b64decode(result["rgba"]), dtype=np.uint8)
            out[result["id"]] = pixels.reshape(result["height"], result["width"], 4)
    return out
