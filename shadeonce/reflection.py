"""The reflection file NAME.json: where everything binds, per target and stage, in one shape for all.

Each backend reflects its declarations in its own words (backends/*.py). This module completes
them so that a host reads every target alike (docs/reflection.md; docs/reflection.schema.json
checks it):

- `uniform_buffers` per stage: name, binding (or register), size in bytes, layout and members;
  every uniform names its `buffer` (null where uniforms are set one by one, as in GLSL's default
  block) and, inside a buffer, its `offset`, `size`, `array_stride` (0: not an array),
  `matrix_stride` (0: not a matrix) and `matrix_order`. ARB's program.local registers are a
  buffer of 16-byte slots whose matrices are stored by rows.
- every texture's `unit` (GL, ARB) or `set` and `binding` (Vulkan, WGSL's group, HLSL's register
  space and number), and its `sampler_state`: its kind and what the interpreter samples with, so
  what an engine must set: the declared filter and wrap (by default bilinear with repeat
  wrapping, and a linear mipmap filter, with mipmaps, for a texture sampled with a bias, an
  explicit level or gradients), the border colour and the depth comparison.
- `host_code`: the files that compute the derived uniforms (shadeonce/hostcode.py).
"""
from __future__ import annotations

from typing import Mapping

from backends.common import STD140, Emitted, sampler_state
from dsl.interp import mipmapped_textures
from dsl.ir import Program, expression_text
from dsl.types import TEXTURE2D

SCHEMA_VERSION = 1


def _index(binding: str) -> int:
    return int(binding.split("[", 1)[1].split("]", 1)[0])


def _arb_buffers(bindings: dict) -> None:
    """program.local[i].c is byte 16 i + 4 c of one buffer of float4 slots."""
    locals_ = bindings.get("locals", {})
    members = []
    for u in bindings["uniforms"]:
        first = u["binding"][0]
        component = "xyzw".index(first.rsplit(".", 1)[1]) if first.count(".") > 1 else 0
        matrix = u["type"] in ("mat3", "mat4")
        u.update({"buffer": "program.local", "offset": 16 * _index(first) + 4 * component,
                  "size": 16 * len(u["binding"]) if matrix else STD140[u["type"]][1], "array_stride": 0,
                  "matrix_stride": 16 if matrix else 0, "matrix_order": "row_major" if matrix else "column_major"})
        members.append(u["name"])
    bindings["uniform_buffers"] = [{"name": "program.local", "size": 16 * len(locals_), "layout": "arb_locals",
                                    "members": members}] if locals_ else []


def _wgsl_buffers(bindings: dict) -> None:
    """A WGSL uniform struct's size is its end rounded up to its largest member alignment."""
    buffers: dict[str, dict] = {}
    for u in bindings["uniforms"]:
        align, size = STD140[u["type"]]
        u.update({"buffer": u["struct"], "size": size, "array_stride": 0,
                  "matrix_stride": 16 if u["type"] in ("mat3", "mat4") else 0, "matrix_order": "column_major"})
        buffer = buffers.setdefault(u["struct"], {"name": u["struct"], "set": u["group"], "binding": u["binding"],
                                                   "size": 0, "layout": "wgsl_uniform", "members": [], "align": 4})
        buffer["members"].append(u["final_name"])
        buffer["align"] = max(buffer["align"], align)
        buffer["size"] = max(buffer["size"], u["offset"] + size)
    for buffer in buffers.values():
        align = buffer.pop("align")
        buffer["size"] = -(-buffer["size"] // align) * align
    bindings["uniform_buffers"] = list(buffers.values())


def complete_bindings(target: str, bindings: dict, mipmapped: set[str], types: Mapping[str, str]) -> dict:
    """A stage's reflection in the common shape (a copy; the backend's own entries are kept);
    `types`: the DSL type of each of the stage's inputs and outputs, by name."""
    b = {k: ([dict(e) for e in v] if isinstance(v, list) else v) for k, v in bindings.items()}
    for entry in b["inputs"] + b["outputs"]:
        entry.setdefault("type", types.get(entry["name"]))
    if target == "arb":
        _arb_buffers(b)
    elif target == "wgsl":
        _wgsl_buffers(b)
    for u in b["uniforms"]:
        u.setdefault("buffer", u.get("block") or u.get("cbuffer"))
        if u["buffer"] is not None:
            u.setdefault("matrix_order", "column_major")
    b.setdefault("uniform_buffers", [])
    for t in b["textures"]:
        if target == "arb":
            t["unit"] = _index(t["binding"])
        elif target == "wgsl":
            t["set"] = t["group"]
        elif target == "hlsl":  # register space 0; glslang (backends/hlsl.py) shifts samplers apart for SPIR-V
            t["space"] = 0
        # the backend's (backends/common.py sampler_state; WGSL's border emulation changes it)
        t.setdefault("sampler_state", sampler_state(TEXTURE2D, t["name"] in mipmapped))
    return b


def reflection(program: Program, emitted: Mapping[str, Emitted], name: str) -> dict:
    """NAME.json: per target its files, and per stage where every input and output binds, and its counts;
    the uniforms the host computes from the user's (preshaders) and their host code, and what
    specialization removed."""
    mipmapped = set().union(*(mipmapped_textures(s) for s in program.stages))
    types = {s.kind: {**{n.attr[1]: n.type.name for n in s.inputs}, **{o.name: o.node.type.name for o in s.outputs}}
             for s in program.stages}
    return {
        "schema_version": SCHEMA_VERSION,
        "effect": program.name,
        "scene": program.scene,
        "notes": list(program.notes),
        "derived_uniforms": {uniform: expression_text(node) for uniform, node in program.derived},
        "host_code": {"python": name + ".host.py", "javascript": name + ".host.js"},
        "targets": {
            target: {
                "files": [name + suffix for suffix in result.files],
                "stages": {stage: {"bindings": complete_bindings(target, code.bindings, mipmapped, types[stage]),
                                   "counts": code.counts.as_dict()}
                           for stage, code in result.stages.items()},
            }
            for target, result in emitted.items()
        },
    }
