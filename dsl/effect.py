"""Effects: a vertex and a fragment function, traced for a scene into a Program.

    def vertex(v, scene):            # v: VertexStage
        pos = v.attribute("position", vec3)
        v.position(v.uniform("view_proj", mat4) * vec4(pos, 1.0))
        v.out("uv", v.attribute("uv", vec2))

    def fragment(f, scene):          # f: FragmentStage
        f.out("color", texture(f.texture("albedo_map"), f.varying("uv", vec2)))

    effect = Effect("example", vertex, fragment)

Python `if` on the scene's settings chooses what is traced; per-pixel choices use select().
"""
from __future__ import annotations

import keyword
import re
from typing import Any, Callable

from . import ir
from .domain import DomainError, declare, declared_facts, declared_in, input_domain, narrowed
from .scene import DEFAULT, Scene, SceneError, SceneSettings, Setting, resolve_settings, scene_from_dict
from .trace import DSLError, Texture, Value, apply, as_type, fail, functions_of_trace, in_region, lift, naming, \
    user_location
from .types import BOOL, TEXTURE_TYPES, VEC4, Type, sampler_state, texture_type

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
RESERVED_PREFIX = "so_"  # backends mangle with this prefix; user names may not start with it


def _domain(kind, range, typical) -> dict:
    return {k: v for k, v in (("kind", kind), ("range", range), ("typical", typical)) if v is not None}


class _StageBuilder:
    kind = ""

    def __init__(self):
        self._inputs: dict[str, ir.Node] = {}
        self._outputs: list[ir.Output] = []

    def _declare(self, role: str, name: str, type: Type, domain: dict | None = None) -> ir.Node:
        if domain:
            try:
                declare(role, name, declared_facts(type, **domain))
            except DomainError as err:
                raise fail(f"{role} {name}: {err}") from None
        if not isinstance(name, str) or not _NAME.match(name) or keyword.iskeyword(name) \
                or name.startswith(RESERVED_PREFIX):
            raise fail(f"{name!r} is not an accepted input name: letters, digits and _, starting with a "
                       f"letter, not a Python keyword, not starting with {RESERVED_PREFIX!r}")
        old = self._inputs.get(name)
        if old is not None:
            if old.attr[0] != role or old.type != type:
                raise fail(f"{name} is declared as {old.attr[0]} {old.type.name} and again as {role} {type.name}")
            return old
        node = ir.input_node(role, name, type, user_location())
        self._inputs[name] = node
        return node

    def uniform(self, name: str, type: Any, kind: str | None = None, range: tuple | None = None,
                typical: tuple | None = None) -> Value:
        """A uniform; kind, range and typical declare its domain (dsl.domain)."""
        t = as_type(type)
        return Value(self._declare("uniform", name, t, _domain(kind, range, typical)))

    def texture(self, name: str, kind: str = "2d", filter: str | None = None, wrap: str = "repeat",
                border=(0.0, 0.0, 0.0, 0.0)) -> Texture:
        """A texture of `kind` (2d, cube, 3d, 2d_array, 2d_shadow) with its sampler state: filter
        (None: bilinear, with mipmaps only where sampled with a bias, level or gradients; or one of
        dsl.types.FILTERS), wrap (repeat, clamp, mirror, border) and the border colour."""
        if kind not in TEXTURE_TYPES:
            raise fail(f"texture {name}: kind {kind!r}: accepted are {', '.join(TEXTURE_TYPES)}")
        try:
            state = sampler_state(filter, wrap, border)
        except ValueError as err:
            raise fail(f"texture {name}: {err}") from None
        return Texture(self._declare("texture", name, texture_type(kind, state)))

    def _write(self, name: str, role: str, value: Any) -> None:
        if any(o.name == name for o in self._outputs):
            raise fail(f"{self.kind} output {name} is written twice")
        if not isinstance(name, str) or not _NAME.match(name) or name.startswith(RESERVED_PREFIX):
            raise fail(f"{name!r} is not an accepted output name")
        node = lift(value).node
        self._outputs.append(ir.Output(name, role, node))

    def stage(self) -> ir.Stage:
        return ir.Stage(self.kind, tuple(self._inputs.values()), tuple(self._outputs))


class VertexStage(_StageBuilder):
    """What a vertex function may read (attributes, uniforms, textures) and write."""

    kind = "vertex"

    def attribute(self, name: str, type: Any, kind: str | None = None, range: tuple | None = None,
                  typical: tuple | None = None) -> Value:
        """A vertex attribute; kind, range and typical declare its domain (dsl.domain)."""
        t = as_type(type)
        if not t.is_numeric or t.is_bool or t.is_matrix:
            raise fail(f"attribute {name}: accepted types are float, int and uint scalars and vectors, got {t.name}")
        return Value(self._declare("attribute", name, t, _domain(kind, range, typical)))

    def position(self, value: Any) -> None:
        """The clip-space position (vec4)."""
        v = lift(value)
        if v.type.name != "vec4":
            raise fail(f"the clip position must be a vec4, got {v.type.name}")
        self._write("position", "position", v)

    def out(self, name: str, value: Any) -> None:
        """Write a varying for the fragment stage."""
        v = lift(value)
        if not v.type.is_numeric or v.type.is_bool or v.type.is_matrix:
            raise fail(f"varying {name}: accepted types are float, int and uint scalars and vectors (ints are "
                       f"not interpolated: flat), got {v.type.name}")
        self._write(name, "varying", v)


class FragmentStage(_StageBuilder):
    """What a fragment function may read (varyings, uniforms, textures) and write."""

    kind = "fragment"

    def varying(self, name: str, type: Any, kind: str | None = None, range: tuple | None = None,
                typical: tuple | None = None) -> Value:
        """A varying written by the vertex stage; kind, range and typical declare its domain."""
        return Value(self._declare("varying", name, as_type(type), _domain(kind, range, typical)))

    @property
    def frag_coord(self) -> Value:
        """The fragment's window position, vec4: x and y at the pixel's centre (0.5, 1.5, ...)
        with the origin where the target's API puts it (lower left in OpenGL, upper left in
        Direct3D, Vulkan and WebGPU), z its depth in [0, 1], w 1 / the clip position's w."""
        return Value(self._declare("builtin", "frag_coord", VEC4))

    @property
    def front_facing(self) -> Value:
        """bool: the fragment belongs to a front-facing primitive (points and lines always are)."""
        return Value(self._declare("builtin", "front_facing", BOOL))

    def out(self, name: str, value: Any) -> None:
        """Write a fragment output: float, vec2, vec3 or vec4. Several outputs are render targets
        0, 1, ... in the order they are written."""
        v = lift(value)
        if not v.type.is_float or v.type.is_matrix:
            raise fail(f"fragment output {name} must be a float, vec2, vec3 or vec4, got {v.type.name}")
        self._write(name, "color", v)

    def discard(self, when: Any = True) -> None:
        """Discard the fragment where the bool `when` holds (always, without one). Called
        several times, the fragment is discarded where any holds. Call it outside cond and loop
        bodies: compute the condition there and return it."""
        if in_region():
            raise fail("discard inside a cond, loop or function body: return the condition and call "
                       "f.discard(condition) outside it")
        w = lift(when)
        if w.type != lift(True).type:
            raise fail(f"f.discard(when): when is a bool, got {w.type.name}")
        for i, out in enumerate(self._outputs):
            if out.role == "discard":
                self._outputs[i] = ir.Output("discard", "discard", apply("or", Value(out.node), w).node)
                return
        self._outputs.append(ir.Output("discard", "discard", w.node))


class Effect:
    """An effect written once: `vertex(v, scene)` and `fragment(f, scene)` trace its two stages.

    settings: the effect's own scene keys, {key: Setting} (a dotted key such as "weights.gloss"
    is read as scene.weights.gloss); check(scene) returns a message for an impossible combination
    of them, or None. default_scene: the scene, in a scene file's form ({"constants": {...},
    "settings": {...}}), used when a command names none; without it, a scene that fixes nothing.
    """

    def __init__(self, name: str, vertex: Callable, fragment: Callable, doc: str = "",
                 settings: dict | None = None, check: Callable | None = None, default_scene: dict | None = None):
        if not _NAME.match(name):
            raise DSLError(f"effect name {name!r}: letters, digits and _, starting with a letter")
        self.name = name
        self.vertex = vertex
        self.fragment = fragment
        self.doc = doc
        self.settings = dict(settings or {})
        for key, setting in self.settings.items():
            if not isinstance(setting, Setting) or not setting.accepts(setting.default) \
                    or not setting.accepts(setting.uber_value):
                raise DSLError(f"effect {name}: setting {key}: declare it as Setting(default, choices), "
                               f"with the default and the uber value among the values accepted")
        self.check = check
        data = {"name": DEFAULT.name, **(default_scene or {})}
        try:
            self.default_scene = scene_from_dict(data, f"<effect {name}: its default scene>")
        except SceneError as err:
            raise DSLError(str(err)) from None

    def __repr__(self) -> str:
        return f"Effect({self.name})"

    def settings_for(self, scene: Scene) -> SceneSettings:
        """The effect's settings for `scene`, checked: an unknown key, a value not accepted or an
        impossible combination is a SceneError naming the scene's file."""
        view = SceneSettings(scene, resolve_settings(self.settings, scene, self.name))
        message = self.check(view) if self.check is not None else None
        if message:
            raise SceneError(f"{scene.source}: {message}")
        return view

    def uber_scene(self) -> Scene:
        """Every feature on, every constant a uniform: the uber-shader that reports compare with."""
        values = tuple((key, s.uber_value) for key, s in self.settings.items() if s.uber_value != s.default)
        return Scene(name="everything", constants=(), settings=values,
                     source=f"<effect {self.name}: the uber scene, every feature on, every constant a uniform>")

    def trace(self, scene: Scene = DEFAULT) -> ir.Program:
        """Run both stage functions for `scene` and check that their interface agrees."""
        settings = self.settings_for(scene)
        vb, fb = VertexStage(), FragmentStage()
        names: dict = {}
        locations: dict = {}
        domains: dict = {}
        with naming(names, locations, domains), functions_of_trace():
            self.vertex(vb, settings)
            self.fragment(fb, settings)
            vertex, fragment = vb.stage(), fb.stage()
            self._check_interface(vertex, fragment)
        self._narrow(scene, domains, vertex, fragment)
        program = ir.Program(self.name, scene.name, vertex, fragment, names=names, locations=locations,
                             domains=domains)
        ir.validate(program)
        return program

    @staticmethod
    def _narrow(scene: Scene, domains: dict, vertex: ir.Stage, fragment: ir.Stage) -> None:
        """The scene's [ranges]: each names an input of either stage and narrows its declared range."""
        inputs = {n.attr[1]: n for stage in (vertex, fragment) for n in stage.inputs if n.attr[0] != "texture"}
        for name, (low, high) in scene.ranges:
            node = inputs.get(name)
            if node is None:
                raise SceneError(f"{scene.source}: [ranges] {name}: the effect has no input {name}; its inputs: "
                                 f"{', '.join(sorted(inputs)) or 'none'}")
            with declared_in(domains):  # the facts declared so far, with the role's defaults
                base = input_domain(node)
            facts = {k: getattr(base, k) for k in ("low", "high", "typical", "unit", "invertible", "affine",
                                                   "interpolated_vector", "handedness", "kind", "note")}
            try:
                domains[tuple(node.attr)] = narrowed(facts, node.type, low, high)
            except DomainError as err:
                raise SceneError(f"{scene.source}: [ranges] {name}: {err}") from None

    def _check_interface(self, vertex: ir.Stage, fragment: ir.Stage) -> None:
        if not any(o.role == "position" for o in vertex.outputs):
            raise DSLError(f"effect {self.name}: the vertex stage never calls v.position(...)")
        if not fragment.outputs:
            raise DSLError(f"effect {self.name}: the fragment stage writes no output; call f.out('color', ...)")
        written = {o.name: o for o in vertex.outputs if o.role == "varying"}
        for node in fragment.inputs_of("varying"):
            name = node.attr[1]
            out = written.get(name)
            if out is None:
                raise DSLError(f"{node.loc}: the fragment stage reads varying {name}, which the vertex stage "
                               f"does not write; written: {', '.join(written) or 'none'}")
            if out.node.type != node.type:
                raise DSLError(f"{node.loc}: varying {name} is read as {node.type.name} but written as "
                               f"{out.node.type.name} at {out.node.loc}")
