"""What a scene saves against the uber-shader: the report `emit --scene` writes as NAME.savings.txt.

The uber-shader is the effect built for its uber scene (Effect.uber_scene): every setting at the
value the effect declares for the uber-shader, every constant a uniform; built from the effect's
declarations, so the comparison does not depend on a file a user may edit, and a user effect's
report lists that effect's own settings. A scene's program is compared with the uber program item by
item: attributes, user uniforms, textures and varyings. Each difference is attributed to the scene
setting that causes it by a small search, not by a table of names: the scene is rebuilt with one
setting (then, failing that, two) put back to the uber value, and the setting whose change brings
the item back is the reason. The instructions saved per target come from the backends' counts.
"""
from __future__ import annotations

import itertools
from collections import Counter
from typing import Callable, Mapping

from dsl import Effect, Program, Scene, SceneError
from dsl.scene import resolve_settings
from dsl.host import user_inputs
from dsl.ir import expression_text
from dsl.pipeline import build

# ops that cost nothing at run time: they name, reshape or reuse values
FREE_OPS = frozenset({"input", "const", "swizzle", "construct"})
COUNT_KEYS = ("total", "alu", "tex", "temporaries")
ROLE_ORDER = {"attribute": 0, "uniform": 1, "texture": 2, "varying": 3}


# ----- scene settings as keys ------------------------------------------------------------------

def settings(effect: Effect, scene: Scene) -> dict[str, object]:
    """Every setting of a scene as `key -> value`: guards, each of the effect's own settings
    (space, weights.gloss, ...; its default where the scene says nothing), and
    `[constants] NAME` for each constant the scene fixes."""
    keys: dict[str, object] = {"guards": scene.guards, "preshade": scene.preshade}
    keys.update(resolve_settings(effect.settings, scene, effect.name))
    keys.update({f"[constants] {name}": value for name, value in scene.constants})
    return keys


def differing_keys(effect: Effect, scene: Scene, uber: Scene) -> list[str]:
    """The settings where the scene differs from the uber scene, in settings() order."""
    mine, theirs = settings(effect, scene), settings(effect, uber)
    keys = [k for k in mine if mine[k] != theirs.get(k)]
    return keys + [k for k in theirs if k not in mine]


def with_uber_values(effect: Effect, scene: Scene, uber: Scene, keys: tuple[str, ...]) -> Scene | None:
    """The scene with `keys` put back to the uber values (a constant the uber lacks is dropped),
    or None when that combination is not a valid scene."""
    mine, theirs = settings(effect, scene), settings(effect, uber)
    for key in keys:
        if key in theirs:
            mine[key] = theirs[key]
        else:
            mine.pop(key, None)
    constants = tuple(sorted((k.split(" ", 1)[1], v) for k, v in mine.items() if k.startswith("[constants] ")))
    own = tuple(sorted((k, v) for k, v in mine.items() if k in effect.settings))
    changed = Scene(name=scene.name, guards=mine["guards"], preshade=mine["preshade"], constants=constants,
                    settings=own, source=scene.source)
    try:
        effect.settings_for(changed)
    except SceneError:
        return None
    return changed


def setting_text(key: str, value: object) -> str:
    """A setting as a scene file spells it: perturb = 'off', weights.gloss = false."""
    if value is None:
        return f"{key} unset"
    if isinstance(value, bool):
        shown = "true" if value else "false"
    elif isinstance(value, str):
        shown = repr(value)
    elif isinstance(value, tuple):
        shown = "[" + ", ".join(repr(float(v)) for v in value) + "]"
    else:
        shown = repr(float(value)) if isinstance(value, (int, float)) else repr(value)
    return f"{key} = {shown}"


# ----- what a program declares -----------------------------------------------------------------

def interface(program: Program) -> set[tuple[str, str, str]]:
    """(stage, role, name) of every attribute, user uniform and texture a stage declares, and
    ("both", "varying", name) of every varying; derived uniforms count as the user uniforms they read."""
    items: set[tuple[str, str, str]] = set()
    for kind in ("vertex", "fragment"):
        for node in user_inputs(program, kind):
            role, name = node.attr
            if role != "varying":
                items.add((kind, role, name))
    for out in program.vertex.outputs:
        if out.role == "varying":
            items.add(("both", "varying", out.name))
    for node in program.fragment.inputs_of("varying"):
        items.add(("both", "varying", node.attr[1]))
    return items


def item_text(item: tuple[str, str, str]) -> str:
    stage, role, name = item
    return f"{role} {name}" if stage == "both" else f"{stage} {role} {name}"


def _item_order(item: tuple[str, str, str]):
    stage, role, name = item
    return (ROLE_ORDER[role], {"vertex": 0, "fragment": 1, "both": 2}[stage], name)


def op_counts(program: Program) -> dict[str, Counter]:
    """Per stage, how many IR operations of each kind cost something at run time."""
    return {stage.kind: Counter(n.op for n in stage.nodes() if n.op not in FREE_OPS) for stage in program.stages}


# ----- the search ------------------------------------------------------------------------------

class _Rebuilds:
    """Programs of the scene with some settings put back to the uber values, built once each."""

    def __init__(self, effect: Effect, scene: Scene, uber: Scene, builder: Callable[[Effect, Scene], Program]):
        self.effect, self.scene, self.uber, self.builder = effect, scene, uber, builder
        self._programs: dict[tuple[str, ...], Program | None] = {}

    def program(self, keys: tuple[str, ...]) -> Program | None:
        if keys not in self._programs:
            changed = with_uber_values(self.effect, self.scene, self.uber, keys)
            self._programs[keys] = None if changed is None else self.builder(self.effect, changed)
        return self._programs[keys]


def attribute(item, present_in_uber: bool, keys: list[str], rebuilds: _Rebuilds) -> list[tuple[str, ...]]:
    """The smallest sets of settings (one, else two) whose uber values make the item's presence
    match the uber-shader's."""
    for size in (1, 2):
        found = []
        for combo in itertools.combinations(keys, size):
            program = rebuilds.program(combo)
            if program is not None and (item in interface(program)) == present_in_uber:
                found.append(combo)
        if found:
            return found
    return []


# ----- the report ------------------------------------------------------------------------------

def _ops_text(counter: Counter) -> str:
    return ", ".join(op if n == 1 else f"{op} x{n}" for op, n in sorted(counter.items()))


def _reason(combos: list[tuple[str, ...]], mine: Mapping[str, object]) -> str:
    if not combos:
        return "no single setting or pair of settings explains it"
    return " or ".join(" and ".join(setting_text(k, mine.get(k)) for k in combo) for combo in combos)


def report_text(effect: Effect, scene: Scene, program: Program, counts: Mapping[str, Mapping[str, Mapping]],
                uber_program: Program, uber_counts: Mapping[str, Mapping[str, Mapping]],
                uber: Scene | None = None, builder: Callable[[Effect, Scene], Program] = build,
                refused: Mapping[str, str] | None = None) -> str:
    """NAME.savings.txt: what the scene leaves out of the uber-shader and why, and what it saves;
    a target that refused the scene (`refused`: {target: its one-line reason}) keeps its row."""
    uber = uber if uber is not None else effect.uber_scene()
    mine, theirs = settings(effect, scene), settings(effect, uber)
    keys = differing_keys(effect, scene, uber)
    rebuilds = _Rebuilds(effect, scene, uber, builder)
    ours, uber_items = interface(program), interface(uber_program)

    lines = [f"{program.name}, scene {scene.name}: what it leaves out of the uber-shader "
             f"(scene {uber.name}: every feature on, every constant a uniform)", ""]
    lines.append("settings that differ from the uber-shader:")
    width = max((len(setting_text(key, mine.get(key))) for key in keys), default=0)
    for key in keys:
        uber_value = setting_text(key, theirs[key]).split(" = ", 1)[1] if key in theirs else "a uniform"
        lines.append(f"  {setting_text(key, mine.get(key)).ljust(width)}  (uber: {uber_value})")
    if not keys:
        lines.append("  none: this is the uber-shader")

    def section(title: str, items, present_in_uber: bool, verb: str) -> None:
        lines.append("")
        lines.append(title)
        if not items:
            lines.append("  nothing")
        for item in sorted(items, key=_item_order):
            combos = attribute(item, present_in_uber, keys, rebuilds)
            how = verb
            if present_in_uber and item[1] == "uniform" and any(
                    combo == (f"[constants] {item[2]}",) for combo in combos):
                how = "folded"
            lines.append(f"  {item_text(item)}: {how}, {_reason(combos, mine)}")

    section("left out (declared by the uber-shader, not by this scene):", uber_items - ours, True, "removed")
    section("added (declared by this scene, not by the uber-shader):", ours - uber_items, False, "added")

    lines.append("")
    lines.append("computed on the host (preshaders), not in the shader:")
    if not program.derived:
        lines.append("  nothing")
    for name, node in program.derived:
        lines.append(f"  {name} = {expression_text(node)}: computed on the host")

    lines.append("")
    lines.append("IR operations each setting removes (-) or adds (+), with only that setting put back:")
    base = op_counts(program)
    if not keys:
        lines.append("  nothing")
    for key in keys:
        other = rebuilds.program((key,))
        if other is None:
            lines.append(f"  {setting_text(key, mine.get(key))}: put back alone, it conflicts with another setting "
                         f"of this scene")
            continue
        theirs_ops = op_counts(other)
        parts = []
        for kind in ("vertex", "fragment"):
            removed = theirs_ops[kind] - base[kind]
            added = base[kind] - theirs_ops[kind]
            if removed or added:
                part = f"{kind}"
                if removed:
                    part += f" -{sum(removed.values())} ({_ops_text(removed)})"
                if added:
                    part += f" +{sum(added.values())} ({_ops_text(added)})"
                parts.append(part)
        lines.append(f"  {setting_text(key, mine.get(key))}: {'; '.join(parts) or 'no change in the IR operations'}")

    lines.append("")
    lines.append("instructions per target and stage (total = alu + tex): scene, uber-shader, saved")
    lines.extend(counts_lines(counts, uber_counts, refused))
    return "\n".join(lines) + "\n"


def saved_table(counts: Mapping[str, Mapping[str, Mapping]], uber_counts: Mapping[str, Mapping[str, Mapping]]) -> dict:
    """{target: {stage: {key: uber - scene}}} for total, alu, tex and temporaries."""
    return {target: {stage: {k: uber_counts[target][stage][k] - row[k] for k in COUNT_KEYS}
                     for stage, row in stages.items()}
            for target, stages in counts.items() if target in uber_counts}


def counts_lines(counts, uber_counts, refused: Mapping[str, str] | None = None) -> list[str]:
    """The table's lines; a target that refused the uber-shader shows "refused" there, one that
    refused the scene a row with its reason."""
    saved = saved_table(counts, uber_counts)
    rows = [("target", "stage", "total", "uber", "saved", "alu", "uber", "saved", "tex", "uber", "saved")]
    for target, stages in counts.items():
        for stage, row in stages.items():
            cells = [target, stage]
            for k in ("total", "alu", "tex"):
                if target in uber_counts:
                    cells += [str(row[k]), str(uber_counts[target][stage][k]), str(saved[target][stage][k])]
                else:  # the target refused the uber-shader
                    cells += [str(row[k]), "refused", "-"]
            rows.append(tuple(cells))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  " + "  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip()
             for r in rows]
    lines += [f"  {target.ljust(widths[0])}  refused: {reason}" for target, reason in (refused or {}).items()]
    return lines

