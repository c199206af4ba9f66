"""`shadeonce count`: each target's instruction counts per stage, next to the uber-shader's, as a table or as JSON.

With --scene (or --uber) the scene's counts stand beside those of the uber-shader (every feature
on, every constant a uniform: the effect's uber scene, Effect.uber_scene; for the flagship the
settings of examples/scenes/everything.toml) and the difference, uber minus scene. The JSON keeps DESIGN.md's
shape under "targets" and adds "uber" ({"scene", "targets"}) and "saved" ({TARGET: {STAGE: ...}})
beside it. A target that refuses the program keeps its row, with its reason ("refused"). A stage
with loops adds, per loop, its IR operations per iteration and its trip count where it is known
("loops", dsl/loops.py), whichever targets can write it.
"""
from __future__ import annotations

from dsl.loops import loop_counts

from . import compile as compiler
from . import savings

# total/alu/tex: the primary count (the SPIR-V's executable ops after spirv-opt -O where it was
# measured; ARB's instructions; else IR operations), named by basis; ir_*: the IR operations
# (docs/counts.md). The SPIR-V columns are the primary ones again and are left out of the table.
BASE_COLUMNS = ("total", "alu", "tex", "temporaries", "basis", "ir_total", "ir_alu", "ir_tex")
HIDDEN_COLUMNS = ("spirv_alu", "spirv_tex")
UBER_COLUMNS = ("total", "alu", "tex")


def add_arguments(parser) -> None:
    compiler.add_effect_arguments(parser)
    compiler.add_target_argument(parser)
    compiler.add_arb_limits_argument(parser)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--uber", action="store_true",
                        help="compare with the uber-shader even without --scene (--scene always does)")


def counts_report(args) -> dict:
    """{"effect", "scene", "targets": {TARGET: {STAGE: {"total", "alu", "tex", "temporaries", ...}}}},
    and with a scene named (or --uber) "uber": {"scene", "targets"} and "saved" beside it."""
    effect = compiler.load_effect(args.effect)
    scene = compiler.load_scene_arg(args.scene, effect)
    program = compiler.build_program(effect, scene, args.effect)
    targets = compiler.resolve_targets(args.target)
    refusable = compiler.refusable_targets(args.target)
    limits = getattr(args, "arb_limits", "spec")
    emitted, refused = compiler.emit_available(program, targets, False, refusable, arb_limits=limits)
    report = {"effect": program.name, "scene": program.scene, "targets": compiler.counts_table(emitted)}
    if refused:
        report["refused"] = refused
    loops = {stage.kind: found for stage in program.stages if (found := loop_counts(stage))}
    if loops:
        report["loops"] = loops
    if args.scene is not None or getattr(args, "uber", False):
        uber = compiler.build_program(effect, effect.uber_scene(), args.effect)
        uber_counts = compiler.counts_table(compiler.emit_available(uber, targets, False, refusable,
                                                                    arb_limits=limits)[0])
        report["uber"] = {"scene": uber.scene, "targets": uber_counts}
        report["saved"] = savings.saved_table(report["targets"], uber_counts)
    return report


def table_text(report: dict) -> str:
    """A fixed-width table: one row per target and stage; extra columns (e.g. SPIR-V) where a target
    has them; then, when compared with the uber-shader, its total/alu/tex and what the scene saves."""
    extra: list[str] = []
    for stages in report["targets"].values():
        for row in stages.values():
            extra.extend(k for k in row if k not in BASE_COLUMNS and k not in HIDDEN_COLUMNS and k not in extra)
    compared = "uber" in report
    uber_header = tuple(f"{kind}_{k}" for kind in ("uber", "saved") for k in UBER_COLUMNS) if compared else ()
    header = ("target", "stage", *BASE_COLUMNS, *extra, *uber_header)
    rows = [header]
    for target, stages in report["targets"].items():
        for stage, row in stages.items():
            cells = [_cell(row.get(k)) for k in (*BASE_COLUMNS, *extra)]
            if compared:
                uber = report["uber"]["targets"].get(target, {}).get(stage, {})
                saved = report["saved"].get(target, {}).get(stage, {})
                cells += [_cell(uber.get(k)) for k in UBER_COLUMNS]
                cells += [_cell(saved.get(k)) for k in UBER_COLUMNS]
            rows.append((target, stage, *cells))
    for target, reason in report.get("refused", {}).items():  # a refused target keeps its row
        rows.append((target, "refused", *[""] * (len(header) - 2)))
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    title = f"{report['effect']}, scene {report['scene']}"
    if compared:
        title += f"; uber-shader: scene {report['uber']['scene']} (every feature on, every constant a uniform)"
    lines = [title]
    for r in rows:
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip())
        if r[1] == "refused":
            lines[-1] = f"{r[0].ljust(widths[0])}  refused: {report['refused'][r[0]]}"
    for stage, found in report.get("loops", {}).items():
        for loop in found:
            per = f"{loop['alu_per_iteration']} alu + {loop['tex_per_iteration']} tex IR ops per iteration"
            if loop["trip_count"] is None:
                trips = f"trip count unknown ({loop['trip']})"
            else:
                trips = f"{loop['trip_count']} iterations ({loop['trip']})"
            lines.append(f"loop: {stage} {loop['loop']} at {loop['line'] or '?'}: {per}, {trips}")
    return "\n".join(lines) + "\n"


def _cell(value) -> str:
    return "-" if value is None else str(value)


def run(args) -> int:
    report = counts_report(args)
    print(compiler.json_text(report) if args.json else table_text(report), end="")
    return 0
