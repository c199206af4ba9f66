"""`emit --package three`: NAME.three.js, an ES module that builds a THREE.RawShaderMaterial
(glslVersion THREE.GLSL3) of the glsl_es shaders as emitted, less their `#version` line, which
three writes itself.

The mapping (docs/engines.md has it as a table): three's geometry attributes `position`,
`normal`, `uv` and `tangent` (from `geometry.computeTangents()`) feed the effect's attributes of
those names, aliased on the geometry when the effect calls them otherwise (ATTRIBUTES); in an
`onBeforeRender` hook, the object's and camera's matrices give `model` (object.matrixWorld),
`view_proj` (camera.projectionMatrix * camera.matrixWorldInverse), `normal_matrix` (the
inverse transpose of matrixWorld's 3x3, in world space, not three's view-space normalMatrix) and
`eye_pos` (the camera's world position), and the derived uniforms are computed from the user's
by the generated host code. Every other uniform is declared with its default.
"""
from __future__ import annotations

from typing import Mapping

from dsl import Program

from . import PackageRefusal, defaults, js, js_table, template
from ..engines import MAPPINGS
from ..hostcode import javascript_host_code

# the effect's attribute -> three's geometry attribute (shadeonce/engines.py's three.js rows)
ATTRIBUTES = {m.name: m.engine for m in MAPPINGS["three"] if m.kind == "attribute"}
# the uniforms the template's onBeforeRender fills from the object and camera, with their types;
# light_pos is the application's (three has no one light to take it from)
ENGINE_TYPES = {"model": "mat4", "view_proj": "mat4", "normal_matrix": "mat3", "eye_pos": "vec3"}


# the reflection's sampler state in three's constants (THREE[name]); WebGL2 has no border, so the
# glsl_es reflection never says clamp_to_border (the shader reads a border itself)
THREE_WRAP = {"repeat": "RepeatWrapping", "clamp_to_edge": "ClampToEdgeWrapping",
              "mirror_repeat": "MirroredRepeatWrapping"}


def three_sampler(state: Mapping) -> dict:
    """wrap, magFilter and minFilter for a THREE.Texture, and compareFunction for a depth texture."""
    def named(texel: str) -> str:
        return "NearestFilter" if texel == "nearest" else "LinearFilter"

    minify = named(state["min_filter"])
    if state["mipmap_filter"] != "none":
        minify = f"{state['min_filter'].title()}Mipmap{state['mipmap_filter'].title()}Filter"
    sampler = {"wrap": THREE_WRAP[state["address_u"]], "magFilter": named(state["mag_filter"]), "minFilter": minify}
    if state["compare"] == "less_equal":
        sampler["compareFunction"] = "LessEqualCompare"
    return sampler


def _without_version(text: str) -> str:
    lines = text.splitlines(keepends=True)
    if not lines or not lines[0].startswith("#version 300 es"):
        raise PackageRefusal("the glsl_es shader does not start with #version 300 es")
    return "".join(lines[1:])


def files(program: Program, emitted: Mapping, name: str) -> dict[str, str]:
    es = emitted["glsl_es"]
    vertex, fragment = es.stages["vertex"].bindings, es.stages["fragment"].bindings
    uniforms: dict[str, dict] = {}
    for stage in (vertex, fragment):
        for u in stage["uniforms"]:
            uniforms.setdefault(u["name"], {"name": u["name"], "glsl": u["final_name"], "type": u["type"]})
    for u in uniforms.values():
        if u["name"] in ENGINE_TYPES and ENGINE_TYPES[u["name"]] != u["type"]:
            raise PackageRefusal(f"uniform {u['name']} is a {u['type']}; three supplies it as a "
                                 f"{ENGINE_TYPES[u['name']]}")
    textures = {}
    for stage in (vertex, fragment):
        for t in stage["textures"]:
            textures.setdefault(t["name"], {"name": t["name"], "glsl": t["final_name"],
                                            "sampler": three_sampler(t["sampler_state"])})
    attributes = [{"name": a["name"], "glsl": a["final_name"], "three": ATTRIBUTES.get(a["name"], a["name"])}
                  for a in vertex["inputs"] if a["role"] == "attribute"]
    interface = {"attributes": attributes, "uniforms": list(uniforms.values()), "textures": list(textures.values()),
                 "engine": [n for n in ENGINE_TYPES if n in uniforms]}
    text = template("three.js.j2").render(
        effect=program.name, scene=program.scene, files=f"{name}.es.vert, {name}.es.frag",
        vertex=js(_without_version(es.stages["vertex"].text)),
        fragment=js(_without_version(es.stages["fragment"].text)),
        interface=js(interface), defaults=js_table(defaults(program)),
        derived=javascript_host_code(program, f"{program.name}, scene {program.scene}"))
    return {name + ".three.js": text}
