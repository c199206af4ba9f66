"""Scenes: what one use of an effect needs, read from TOML and checked key by key.

A scene file has the same keys for every effect (name, guards, [constants]) and a [settings]
table with the effect's own keys, which the effect declares (Setting: a default and the values
accepted) and which are checked when the effect is built for the scene:

    name = "beach"
    [settings]
    light = "directional"
    [settings.weights]          # a dotted group: the effect reads scene.weights.gloss
    gloss = true
    [constants]                 # uniforms fixed for this scene, folded away
    threshold_deg = 45.0
    [ranges]                    # inputs' declared ranges, narrowed: what check and stability sample
    strength = [0.0, 2.0]
"""
from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass


class SceneError(Exception):
    """A scene file is wrong: the message names the file, the key and what is accepted."""


GENERIC_KEYS = ("name", "guards", "preshade", "constants", "ranges", "settings")


@dataclass(frozen=True)
class Scene:
    """One use of an effect. The generic keys are the same for every effect; `settings` holds the
    file's [settings] table as (dotted key, value) pairs, checked against the settings the effect
    declares when the effect is built for the scene (Effect.settings_for)."""

    name: str = "default"
    guards: bool = True  # false: leave the ops the domain makes dangerous unguarded (passes/guards.py)
    preshade: bool = True  # false: keep the user's uniforms; no work moves to the host (passes/preshade.py)
    constants: tuple[tuple[str, object], ...] = ()
    settings: tuple[tuple[str, object], ...] = ()
    ranges: tuple[tuple[str, tuple[float, float]], ...] = ()  # inputs' declared ranges, narrowed
    source: str = "<built-in default scene>"

    @property
    def constant_map(self) -> dict[str, object]:
        return dict(self.constants)

    @property
    def setting_map(self) -> dict[str, object]:
        return dict(self.settings)


DEFAULT = Scene()  # the scene of an effect that declares no default scene: it fixes nothing

_UNSET = object()


@dataclass(frozen=True)
class Setting:
    """A setting an effect declares: its default, the values accepted (strings) or else the
    default's type (true/false, a number, an integer), and its value in the uber-shader (every
    feature on; the default unless given)."""

    default: object
    choices: tuple | None = None
    uber: object = _UNSET
    doc: str = ""

    @property
    def uber_value(self):
        return self.default if self.uber is _UNSET else self.uber

    def accepted(self) -> str:
        if self.choices is not None:
            return ", ".join(map(repr, self.choices))
        if isinstance(self.default, bool):
            return "true or false"
        return "an integer" if isinstance(self.default, int) else "a number"

    def accepts(self, value) -> bool:
        if self.choices is not None:
            return value in self.choices and type(value) is type(self.default)
        if isinstance(self.default, bool) or isinstance(value, bool):
            return isinstance(self.default, bool) and isinstance(value, bool)
        if isinstance(self.default, int):
            return isinstance(value, int)
        return isinstance(value, (int, float)) and math.isfinite(value)


def resolve_settings(declared: dict, scene: Scene, effect_name: str) -> dict[str, object]:
    """Every declared setting's value for `scene`, in declaration order: the scene's, else the default."""
    given = scene.setting_map
    for key, value in given.items():
        if key not in declared:
            accepted = ", ".join(declared) if declared else f"none: effect {effect_name} declares no settings"
            raise SceneError(f"{scene.source}: [settings] unknown key {key!r}; accepted keys: {accepted}")
        if not declared[key].accepts(value):
            raise SceneError(f"{scene.source}: [settings] {key} = {value!r}; accepted: {declared[key].accepted()}")
    return {key: given.get(key, setting.default) for key, setting in declared.items()}


class SceneSettings:
    """What an effect's stage functions see as `scene`: its settings as attributes (scene.space;
    a dotted group as scene.weights.gloss), and the scene's generic keys (name, guards, constants)."""

    def __init__(self, scene: Scene, values: dict[str, object], prefix: str = ""):
        self._scene, self._values, self._prefix = scene, values, prefix

    def __getattr__(self, key: str):
        if key.startswith("_"):
            raise AttributeError(key)
        if not self._prefix and key in ("name", "guards", "constants", "constant_map", "source"):
            return getattr(self._scene, key)
        full = self._prefix + key
        if full in self._values:
            return self._values[full]
        if any(k.startswith(full + ".") for k in self._values):
            return SceneSettings(self._scene, self._values, full + ".")
        raise AttributeError(f"scene setting {full!r} is not declared by the effect; "
                             f"declared: {', '.join(self._values) or 'none'}")

def _type_name(value) -> str:
    return {bool: "a boolean", str: "a string", int: "an integer", float: "a number",
            list: "an array", dict: "a table"}.get(type(value), type(value).__name__)


def _number_or_vector(path: str, key: str, value):
    if isinstance(value, bool) or not isinstance(value, (int, float, list)):
        raise SceneError(f"{path}: [constants] {key} = {value!r}: accepted are a number or an array of numbers")
    if isinstance(value, list):
        if not value or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
            raise SceneError(f"{path}: [constants] {key}: an array must hold numbers only")
        return tuple(float(x) for x in value)
    if not math.isfinite(value):
        raise SceneError(f"{path}: [constants] {key} = {value!r}: must be finite")
    return float(value)


def _range(path: str, key: str, value) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2
            and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value) and value[0] <= value[1]):
        raise SceneError(f"{path}: [ranges] {key} = {value!r}: accepted is [low, high], two numbers with low <= high")
    return (float(value[0]), float(value[1]))


def load_scene(path: str) -> Scene:
    """Read a scene file. Top-level keys it omits keep the default scene's values."""
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: not valid TOML: {err}") from None
    return scene_from_dict(data, path)


def _flatten(path: str, table: dict, prefix: str = "") -> list[tuple[str, object]]:
    pairs = []
    for key, value in table.items():
        if isinstance(value, dict):
            pairs += _flatten(path, value, f"{prefix}{key}.")
        elif isinstance(value, list):
            raise SceneError(f"{path}: [settings] {prefix}{key}: accepted are strings, booleans and numbers")
        else:
            pairs.append((prefix + key, value))
    return pairs


def scene_from_dict(data: dict, path: str = "<scene>") -> Scene:
    values: dict[str, object] = {"source": path}
    for key, value in data.items():
        if key not in GENERIC_KEYS:
            raise SceneError(f"{path}: unknown key {key!r}; accepted keys: {', '.join(GENERIC_KEYS)} "
                             f"(an effect's own keys go in the [settings] table)")
        if key == "name":
            if not isinstance(value, str) or not value.replace("_", "").replace("-", "").isalnum():
                raise SceneError(f"{path}: name = {value!r}: accepted is a string of letters, digits, _ and -")
            values[key] = value
        elif key in ("guards", "preshade"):
            if not isinstance(value, bool):
                raise SceneError(f"{path}: {key} is {_type_name(value)}; accepted: true or false")
            values[key] = value
        elif key == "settings":
            if not isinstance(value, dict):
                raise SceneError(f"{path}: settings must be a table [settings]")
            values[key] = tuple(sorted(_flatten(path, value)))
        elif key == "ranges":
            if not isinstance(value, dict):
                raise SceneError(f"{path}: ranges must be a table [ranges]")
            values[key] = tuple(sorted((k, _range(path, k, v)) for k, v in value.items()))
        elif key == "constants":
            if not isinstance(value, dict):
                raise SceneError(f"{path}: constants must be a table [constants]")
            values[key] = tuple(sorted((k, _number_or_vector(path, k, v)) for k, v in value.items()))
    if "name" not in values:
        values["name"] = os.path.splitext(os.path.basename(path))[0]
    return Scene(**values)
