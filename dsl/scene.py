"""Scenes: what one use of an effect needs, read from TOML and checked key by key."""
from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field, fields


class SceneError(Exception):
    """A scene file is wrong: the message names the file, the key and what is accepted."""


CHOICES = {
    "space": ("tangent", "world"),
    "light": ("point", "directional"),
    "perturb": ("off", "per_pixel", "per_vertex"),
    "normal_source": ("normal_map", "height_map"),
    # issue 7's variants: the view-light product, where the eye is, where view and light are normalized
    "view_light": ("full", "tangential"),
    "viewer": ("local", "infinite"),
    "normalize": ("per_pixel", "per_vertex"),
    "masking": ("off", "per_vertex", "per_pixel"),
    # issue 13: the vertex stage scales view and light by a power of two, so half-precision varyings hold them
    "range_reduction": ("off", "vertex"),
}
WEIGHTS = ("gloss", "bump", "highpass")


@dataclass(frozen=True)
class Weights:
    gloss: bool = False
    bump: bool = False
    highpass: bool = False


@dataclass(frozen=True)
class Scene:
    name: str = "default"
    space: str = "tangent"
    light: str = "point"
    perturb: str = "per_pixel"
    normal_source: str = "normal_map"
    view_light: str = "full"  # "tangential": dot(v, l) - dot(v, N) * dot(l, N) in place of dot(v, l)
    viewer: str = "local"  # "infinite": eye_pos is the direction to the eye, the same for every vertex
    normalize: str = "per_pixel"  # "per_vertex": view and light normalized in the vertex stage only
    masking: str = "off"  # the diffuse term times a fitted macro masking-shadowing factor of (v, l)
    range_reduction: str = "off"  # "vertex": view and light times a power of two per draw (exact in fp32)
    front_facing_only: bool = False
    guards: bool = True  # false: leave the ops the domain makes dangerous unguarded (passes/guards.py)
    weights: Weights = field(default_factory=Weights)
    constants: tuple[tuple[str, object], ...] = (("threshold_deg", 0.0),)
    source: str = "<built-in default scene>"

    @property
    def constant_map(self) -> dict[str, object]:
        return dict(self.constants)


DEFAULT = Scene()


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


def scene_from_dict(data: dict, path: str = "<scene>") -> Scene:
    known = {"name", "front_facing_only", "guards", "weights", "constants", *CHOICES}
    values: dict[str, object] = {"source": path}
    for key, value in data.items():
        if key not in known:
            raise SceneError(f"{path}: unknown key {key!r}; accepted keys: {', '.join(sorted(known))}")
        if key in CHOICES:
            if value not in CHOICES[key]:
                raise SceneError(f"{path}: {key} = {value!r}; accepted: {', '.join(map(repr, CHOICES[key]))}")
            values[key] = value
        elif key == "name":
            if not isinstance(value, str) or not value.replace("_", "").replace("-", "").isalnum():
                raise SceneError(f"{path}: name = {value!r}: accepted is a string of letters, digits, _ and -")
            values[key] = value
        elif key in ("front_facing_only", "guards"):
            if not isinstance(value, bool):
                raise SceneError(f"{path}: {key} is {_type_name(value)}; accepted: true or false")
            values[key] = value
        elif key == "weights":
            if not isinstance(value, dict):
                raise SceneError(f"{path}: weights must be a table [weights]")
            for wkey, wvalue in value.items():
                if wkey not in WEIGHTS:
                    raise SceneError(f"{path}: unknown key weights.{wkey}; accepted: {', '.join(WEIGHTS)}")
                if not isinstance(wvalue, bool):
                    raise SceneError(f"{path}: weights.{wkey} is {_type_name(wvalue)}; accepted: true or false")
            values[key] = Weights(**value)
        elif key == "constants":
            if not isinstance(value, dict):
                raise SceneError(f"{path}: constants must be a table [constants]")
            values[key] = tuple(sorted((k, _number_or_vector(path, k, v)) for k, v in value.items()))
    if "constants" not in values:
        values["constants"] = ()
    if "name" not in values:
        values["name"] = os.path.splitext(os.path.basename(path))[0]
    scene = Scene(**values)
    _check_combination(scene, path)
    return scene


def _check_combination(scene: Scene, path: str) -> None:
    w = scene.weights
    if scene.perturb == "off" and (w.gloss or w.bump or w.highpass):
        raise SceneError(f"{path}: weights scale the perturbation, which perturb = 'off' removes; "
                         f"set the weights to false or choose perturb = 'per_pixel' or 'per_vertex'")
    if scene.perturb == "off" and scene.view_light != "full":
        raise SceneError(f"{path}: view_light = {scene.view_light!r} changes the perturbation, which "
                         f"perturb = 'off' removes; accepted with perturb = 'off': view_light = 'full'")
    if scene.masking != "off" and scene.space == "world":
        raise SceneError(f"{path}: masking = {scene.masking!r} is written for tangent space; "
                         f"accepted with space = 'world': masking = 'off'")
    if scene.normalize == "per_vertex" and scene.space == "world":
        raise SceneError(f"{path}: normalize = 'per_vertex' is for tangent space, where view and light are "
                         f"varyings of their own; accepted with space = 'world': normalize = 'per_pixel'")
    if scene.normal_source == "height_map" and w.highpass:
        raise SceneError(f"{path}: weights.highpass filters the normal map, which normal_source = 'height_map' "
                         f"does not sample; accepted with height_map: weights.gloss and weights.bump")


def scene_fields() -> list[str]:
    return [f.name for f in fields(Scene)]
