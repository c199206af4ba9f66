"""`shadeonce count`: each target's instruction counts per stage, as a table or as JSON."""
from __future__ import annotations

from . import compile as compiler

BASE_COLUMNS = ("total", "alu", "tex", "temporaries")


def add_arguments(parser) -> None:
    compiler.add_effect_arguments(parser)
    compiler.add_target_argument(parser)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def counts_report(args) -> dict:
    """{"effect", "scene", "targets": {TARGET: {STAGE: {"total", "alu", "tex", "temporaries", ...}}}}"""
    program = compiler.program_for(args)
    targets = compiler.resolve_targets(args.target)
    emitted = compiler.emit_targets(program, targets, validate=False)
    return {"effect": program.name, "scene": program.scene, "targets": compiler.counts_table(emitted)}


def table_text(report: dict) -> str:
    """A fixed-width table: one row per target and stage; extra columns (e.g. SPIR-V) where a target has them."""
    extra: list[str] = []
    for stages in report["targets"].values():
        for row in stages.values():
            extra.extend(k for k in row if k not in BASE_COLUMNS and k not in extra)
    header = ("target", "stage", *BASE_COLUMNS, *extra)
    rows = [header]
    for target, stages in report["targets"].items():
        for stage, row in stages.items():
            rows.append((target, stage, *(_cell(row.get(k)) for k in (*BASE_COLUMNS, *extra))))
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    lines = [f"{report['effect']}, scene {report['scene']}"]
    for r in rows:
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip())
    return "\n".join(lines) + "\n"


def _cell(value) -> str:
    return "-" if value is None else str(value)


def run(args) -> int:
    report = counts_report(args)
    print(compiler.json_text(report) if args.json else table_text(report), end="")
    return 0
