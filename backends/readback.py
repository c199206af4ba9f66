"""Read any target's emitted code back and run it: the entry point of the text readers.

`evaluate_stage_text` runs one emitted stage (GLSL and its ES and Vulkan profiles, HLSL, WGSL through backends/readback_clike.py,
ARB through backends/readback_arb.py) on the stage's IR inputs, which are what
dsl.interp.evaluate takes (after dsl.host.prepare_inputs); the emitted reflection says where
each input binds, so the text is fed as a host would feed it. `text_counts` counts the parsed
text, a second source for each backend's own Counts.
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from . import readback_arb, readback_clike
from .common import Emitted

# GLSL's engine profiles are dialects of the GLSL reader (readback_clike.DIALECTS)
CLIKE = ("glsl", "hlsl", "wgsl", "glsl_es", "glsl_es_highp", "glsl_vk", "glsl_vk_separate")


def _stage(emitted: Emitted, stage_kind: str):
    if stage_kind not in emitted.stages:
        raise KeyError(f"{emitted.target} emitted no {stage_kind} stage; it has {', '.join(emitted.stages)}")
    return emitted.stages[stage_kind]


def _filename(emitted: Emitted, stage_kind: str) -> str:
    return f"shader{_stage(emitted, stage_kind).suffix}"


def evaluate_stage_text(target: str, emitted: Emitted, stage_kind: str, inputs: Mapping[str, Any],
                        precision: str = "fp32", n: int | None = None) -> dict[str, np.ndarray]:
    """{output name: (N, k) array} computed by running the emitted text of one stage; N is the
    per-sample inputs' count, or `n` for a stage that reads uniforms only (as dsl.interp.evaluate)."""
    code = _stage(emitted, stage_kind)
    filename = _filename(emitted, stage_kind)
    if target in CLIKE:
        return readback_clike.evaluate(target, code.text, code.bindings, stage_kind, inputs, precision, filename, n)
    if target == "arb":
        varying_types = {e["name"]: e["type"] for e in emitted.stages["fragment"].bindings.get("inputs", [])} \
            if "fragment" in emitted.stages else {}
        return readback_arb.evaluate(code.text, code.bindings, inputs, precision, filename, varying_types, n)
    raise KeyError(f"unknown target {target!r}; accepted: {', '.join(CLIKE)}, arb")


def text_counts(target: str, emitted: Emitted, stage_kind: str) -> dict[str, int]:
    """{"total", "alu", "tex", "temporaries"} of one stage, counted on the parse of its text."""
    code = _stage(emitted, stage_kind)
    filename = _filename(emitted, stage_kind)
    if target in CLIKE:
        return readback_clike.counts(target, code.text, code.bindings, filename)
    if target == "arb":
        return readback_arb.parse(code.text, filename).counts
    raise KeyError(f"unknown target {target!r}; accepted: {', '.join(CLIKE)}, arb")
