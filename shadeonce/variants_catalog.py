"""The variants of the flagship that issue 7's trade-off report compares: each is a scene (plus the
precision it is evaluated in and whether the guards pass runs), built by dsl.pipeline.build and
emitted by every backend like any other scene.

`strength` stays a uniform in every variant that perturbs (the report sets it to 1, the note's
formula as written); `threshold_deg` is folded: 0 (the note's basic SCALE) except in
threshold_45. The gloss weight is measured with a gloss map of 0 (sand: fully rough), so it
perturbs fully and only costs more.
"""
from __future__ import annotations

from dataclasses import dataclass

from dsl.scene import Scene, scene_from_dict


@dataclass(frozen=True)
class Variant:
    name: str
    scene: Scene
    doc: str
    precision: str = "fp32"  # what the interpreter evaluates it in ("fp16": a half-precision GPU)
    guards: bool = True


def _variant(name: str, doc: str, precision: str = "fp32", guards: bool = True, threshold: float = 0.0,
             **keys) -> Variant:
    data = {"name": name, "settings": dict(keys)}
    if keys.get("perturb") != "off":
        data["constants"] = {"threshold_deg": threshold}
    return Variant(name, scene_from_dict(data, f"<variant {name}>"), doc, precision, guards)


def require_variants(effect, path: str, variants) -> None:
    """A one-line error unless `effect` takes every variant's scene: the variants are the
    flagship's settings and constants, on the note's beach."""
    from dsl.scene import SceneError

    for variant in variants:
        try:
            effect.settings_for(variant.scene)
            uniforms = {n.attr[1] for stage in effect.trace(variant.scene).stages for n in stage.inputs_of("uniform")}
        except SceneError as err:
            raise SceneError(f"{path}: the variants compared here are the flagship's (shadeonce/variants_catalog.py), "
                             f"and effect {effect.name} does not take them: {err}") from None
        missing = [name for name, _ in variant.scene.constants if name not in uniforms]
        if missing:
            raise SceneError(f"{path}: the variants compared here are the flagship's (shadeonce/variants_catalog.py); "
                             f"effect {effect.name} has no uniform {missing[0]}")


REFERENCE = "note_per_pixel"  # evaluated in fp64, the exact result the others are measured against
PLAIN = "plain_normal_map"

VARIANTS: tuple[Variant, ...] = (
    _variant(PLAIN, "plain normal mapping: no perturbation", perturb="off"),
    _variant("note_per_pixel", "the note's formula per pixel, threshold 0 (the seed's SCALE = 1 - |v.N|)"),
    _variant("note_per_vertex", "PERTURB computed per vertex, interpolated in a texture coordinate",
             perturb="per_vertex"),
    _variant("tangential", "dot(v, l) - dot(v, N) dot(l, N) in place of dot(v, l)", view_light="tangential"),
    _variant("tangential_front", "tangential, and the viewer never below the sand (|v.N| = v.N)",
             view_light="tangential", front_facing_only=True),
    _variant("front_facing", "the note per pixel with |v.N| = v.N (the viewer never below the surface)",
             front_facing_only=True),
    _variant("infinite_vectors", "a directional light and an infinite viewer: constant view and light",
             light="directional", viewer="infinite"),
    _variant("normalize_per_vertex", "view and light normalized per vertex only", normalize="per_vertex"),
    _variant("note_fp16", "the note per pixel, evaluated in half precision", precision="fp16"),
    _variant("threshold_45", "no perturbation within 45 degrees of the normal", threshold=45.0),
    _variant("weight_gloss", "perturbation times (1 - gloss), gloss map 0", weights={"gloss": True}),
    _variant("weight_bump", "perturbation times (1 - n.z)", weights={"bump": True}),
    _variant("weight_highpass", "perturbation times |n - n_coarse| (two mip levels down)",
             weights={"highpass": True}),
    _variant("note_unguarded", "the note per pixel without the guards pass", guards=False),
    _variant("masking_per_vertex", "plain normal mapping times a fitted macro masking-shadowing factor, "
             "computed per vertex", perturb="off", masking="per_vertex"),
    _variant("masking_per_pixel", "the same factor computed per pixel", perturb="off", masking="per_pixel"),
)

# The masking factor's uniforms (examples/view_dependent_bump.py, macro_masking), fitted by
# `shadeonce tradeoff EFFECT --fit --roughness 0.5 --seed 1 --patches 4` over four random patches
# (seeds 1 to 4), the bias capped so that the albedo stays within 2%, less those patches' own
# spread, of the truth's: none of them is the report's patch (PATCH_SEED = 7), so the report
# measures them out of sample.
MASKING_DEFAULTS = {"masking_bias": 0.0726, "retroreflection": 0.7327, "light_shadowing": 0.1248}

BY_NAME = {v.name: v for v in VARIANTS}


def variant(name: str) -> Variant:
    if name not in BY_NAME:
        raise KeyError(f"unknown variant {name!r}; accepted: {', '.join(BY_NAME)}")
    return BY_NAME[name]
