"""Rewrite README.md's generated sections from the code, so the README cannot drift from it:
the flagship's DSL (its `note_perturbation` and `fragment` functions, verbatim), the GLSL
fragment shader that `shadeonce emit` writes for the default scene, the tone map port's DSL
("Porting a shader": its `aces` and `fragment` functions, verbatim), and the trade-off table and
its timing table from docs/tradeoff/tradeoff.json (which `shadeonce tradeoff ... --json` writes).

    .venv/bin/python scripts/update_readme.py           # rewrite README.md
    .venv/bin/python scripts/update_readme.py --check   # exit 1 if README.md is out of date
"""
from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
SHOWN_FUNCTIONS = ("note_perturbation", "fragment")
GLSL_MISSING = ("*Placeholder: the GLSL backend (`backends/glsl.py`) is not in this build yet; once it is, "
                "`.venv/bin/python scripts/update_readme.py` writes its fragment shader here.*")


def flagship_dsl() -> str:
    source = FLAGSHIP.read_text()
    lines = source.splitlines()
    tree = ast.parse(source)
    blocks = {node.name: "\n".join(lines[node.lineno - 1:node.end_lineno])
              for node in tree.body if isinstance(node, ast.FunctionDef)}
    missing = [name for name in SHOWN_FUNCTIONS if name not in blocks]
    if missing:
        raise SystemExit(f"{FLAGSHIP}: no top-level function {', '.join(missing)} to show in the README")
    return "```python\n" + "\n\n\n".join(blocks[name] for name in SHOWN_FUNCTIONS) + "\n```"


PORT = ROOT / "examples" / "tonemap.py"
PORT_FUNCTIONS = ("aces", "fragment")


def port_dsl() -> str:
    """The tone map port's ACES fit and fragment stage, verbatim ("Porting a shader")."""
    source = PORT.read_text()
    lines = source.splitlines()
    blocks = {node.name: "\n".join(lines[node.lineno - 1:node.end_lineno])
              for node in ast.parse(source).body if isinstance(node, ast.FunctionDef)}
    missing = [name for name in PORT_FUNCTIONS if name not in blocks]
    if missing:
        raise SystemExit(f"{PORT}: no top-level function {', '.join(missing)} to show in the README")
    return "```python\n" + "\n\n\n".join(blocks[name] for name in PORT_FUNCTIONS) + "\n```"


def flagship_glsl() -> str:
    sys.path.insert(0, str(ROOT))
    from shadeonce import compile as compiler

    if "glsl" not in compiler.available_targets():
        return GLSL_MISSING
    flagship = compiler.load_effect(str(FLAGSHIP))
    program = compiler.build_program(flagship, compiler.load_scene_arg(None, flagship))
    fragment = compiler.emit_targets(program, ["glsl"], validate=False)["glsl"].files[".frag"]
    return "```glsl\n" + fragment.rstrip("\n") + "\n```"


TRADEOFF = ROOT / "docs" / "tradeoff" / "tradeoff.json"
BEST = "masking_per_vertex"


def _exact(name: str, value: float) -> str:
    if name == "note_fp16" and value >= 0.5:
        return f"{value:.1f} (overflow)"
    return "0" if value == 0 else (f"{value:.2g}" if value < 0.01 else f"{value:.3f}")


TIMED = ("glsl", "hlsl", "wgsl", "arb")


def _time(v: dict, target: str) -> str:
    t = (v.get("time") or {}).get(target)
    if not t or t.get("ratio_to_reference") is None:
        return "-"
    return f"{t['ratio_to_reference']:.2f} ±{t['ratio_spread'] * 50:.1f}%"


def _spirv(counts: dict) -> str:
    return f"{counts['spirv_alu']}/{counts['spirv_tex']}" if "spirv_alu" in counts else "-"


def tradeoff_table() -> str:
    """The README's table of variants, with the analytic references below them."""
    import json

    report = json.loads(TRADEOFF.read_text())
    lines = ["| variant | ARB | GLSL | SPIR-V alu/tex | rms_exact | log_err | fitted | albedo_max | excess | GLSL time "
             "| HLSL time | WGSL time | ARB time |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for v in report["variants"]:
        cells = [v["name"] + (" (gloss 0)" if v["name"] == "weight_gloss" else ""),
                 str(v["counts"]["arb"]["fragment"]["total"]), str(v["counts"]["glsl"]["fragment"]["total"]),
                 _spirv(v["counts"]["glsl"]["fragment"]), _exact(v["name"], v["rms_err_exact"]),
                 f"{v['rms_log_err_truth']:.3f}", f"{v['rms_log_err_truth_fitted']:.3f}", f"{v['albedo_max']:.3f}",
                 f"{v['albedo_excess'] * 100:+.1f}%", *(_time(v, t) for t in TIMED)]
        if v["name"] == BEST:
            cells = [f"**{c}**" if i in (0, 1, 2, 5) else c for i, c in enumerate(cells)]
        lines.append("| " + " | ".join(cells) + " |")
    for r in report.get("references", []):
        lines.append(f"| *{r['name']}* (analytic, no shader) | - | - | - | - | {r['rms_log_err_truth']:.3f} | "
                     f"{r['rms_log_err_truth_fitted']:.3f} | {r['albedo_max']:.3f} | {r['albedo_excess'] * 100:+.1f}% "
                     f"| - | - | - | - |")
    return "\n".join(lines)


def tradeoff_timing() -> str:
    """How the times were measured, per target the driver, timer and baseline, and Pearson's r of
    each fragment count against the measured ns/fragment."""
    import json

    report = json.loads(TRADEOFF.read_text())
    timing = report.get("timing")
    if not timing:
        return "*The shading times were not measured (`--no-timing`).*"
    s = timing["settings"]
    kinds = ["total", "alu", "tex", "arb", "spirv_alu", "spirv_tex"]
    lines = [f"Measured on a {s['width']}x{s['height']} target ({s['fragments']} fragments per draw) with "
             f"LP_NUM_THREADS={s['LP_NUM_THREADS']}: per variant and target the median of {s['repeats']} repeats, "
             f"each the least of {s['queries_per_repeat']} queries of K draws lasting at least {s['min_query_ms']:g} ms, "
             f"less a constant-colour baseline measured in the same repeats; the ratio to {timing['reference']} is "
             f"taken per repeat, and ± is half its spread (max - min) / median.", "",
             f"| target | driver | timer | baseline ns/fragment | {timing['reference']} ns/fragment | "
             + " | ".join(f"r({k})" for k in kinds) + " | best | r(alu + k tex) | k |",
             "| --- | --- | --- | ---: | ---: | " + " | ".join("---:" for _ in kinds) + " | --- | ---: | ---: |"]
    reference = next((v for v in report["variants"] if v["name"] == timing["reference"]), {})
    for target, t in timing["targets"].items():
        if "error" in t:
            lines.append(f"| {target} | not timed: {t['error']} |" + " |" * (len(kinds) + 6))
            continue
        c = t["correlation"]
        r = [("-" if c["r"].get(k) is None else f"{c['r'][k]:+.2f}") for k in kinds]
        timer = t["timer"].split(" (")[0]
        fit = c.get("alu_tex_fit") or {}
        plain = ((reference.get("time") or {}).get(target) or {}).get("ns_per_fragment")
        plain = "-" if plain is None else f"{plain:.2f}"
        lines.append(f"| {target} | {t['driver']} | {timer} | {t['baseline_ns_per_fragment']:.2f} | {plain} | " + " | ".join(r)
                     + f" | {c['best']}{' (weak)' if c['weak'] else ''} | {fit.get('r', '-')} | {fit.get('tex_in_alu', '-')} |")
    lines += ["", "Ranked by measured time, fastest first; variants in one bracket cannot be told apart (their "
              "ranges over the repeats overlap that of the bracket's fastest), so they are not ranked among themselves:", ""]
    for target, t in timing["targets"].items():
        if "ranking" in t:
            groups = " < ".join(g[0] if len(g) == 1 else "[" + " ≈ ".join(g) + "]" for g in t["ranking"])
            lines.append(f"* {target.upper()}: {groups}")
    return "\n".join(lines)


def rewrite(text: str) -> str:
    for section, body in (("flagship-dsl", flagship_dsl()), ("flagship-glsl", flagship_glsl()),
                          ("port-dsl", port_dsl()),
                          ("tradeoff-table", tradeoff_table()), ("tradeoff-timing", tradeoff_timing())):
        pattern = re.compile(rf"(<!-- {section}:begin[^>]*-->\n)(.*?)(<!-- {section}:end -->)", re.S)
        if not pattern.search(text):
            raise SystemExit(f"{README}: no <!-- {section}:begin --> ... <!-- {section}:end --> markers")
        text = pattern.sub(lambda m: m.group(1) + body + "\n" + m.group(3), text)
    return text


def main(argv: list[str]) -> int:
    current = README.read_text()
    wanted = rewrite(current)
    if "--check" in argv:
        if wanted != current:
            print(f"{README}: generated sections are out of date; run .venv/bin/python scripts/update_readme.py",
                  file=sys.stderr)
            return 1
        return 0
    if wanted != current:
        README.write_text(wanted)
        print(f"rewrote {README}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
