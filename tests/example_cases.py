"""The example programs the engine-target tests go over: the flagship with every example scene, and
every other example effect (examples/*.py) with its default settings, since the scenes set the
flagship's own keys."""
from __future__ import annotations

import runpy
from functools import lru_cache
from pathlib import Path

import dsl
from dsl.pipeline import build

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
SCENES = sorted((ROOT / "examples" / "scenes").glob("*.toml"))
CASES = [(FLAGSHIP, scene) for scene in SCENES] + [
    (effect, None) for effect in sorted((ROOT / "examples").glob("*.py")) if effect != FLAGSHIP]
IDS = [f"{effect.stem}.{scene.stem}" if scene else effect.stem for effect, scene in CASES]


@lru_cache(maxsize=None)
def example_program(effect: Path, scene: Path | None):
    program_effect = runpy.run_path(str(effect))["effect"]
    return build(program_effect, dsl.load_scene(str(scene)) if scene else dsl.DEFAULT_SCENE)
