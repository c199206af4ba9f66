"""Rewrite README.md's generated sections from the code, so the README cannot drift from it:
the flagship's DSL (its `note_perturbation` and `fragment` functions, verbatim), the GLSL
fragment shader that `shadeonce emit` writes for the default scene, and the trade-off table from
docs/tradeoff/tradeoff.json (which `shadeonce tradeoff ... --json` writes).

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


def tradeoff_table() -> str:
    """The README's table of variants, with the analytic references below them."""
    import json

    report = json.loads(TRADEOFF.read_text())
    lines = ["| variant | ARB | GLSL | rms_exact | log_err | fitted | albedo_max | excess | GLSL frame | WGSL frame "
             "| ARB frame |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    ratio = lambda v, t: "-" if v["frame_ratio"].get(t) is None else f"{v['frame_ratio'][t]:.2f}"  # noqa: E731
    for v in report["variants"]:
        cells = [v["name"] + (" (gloss 0)" if v["name"] == "weight_gloss" else ""),
                 str(v["counts"]["arb"]["fragment"]["total"]), str(v["counts"]["glsl"]["fragment"]["total"]),
                 _exact(v["name"], v["rms_err_exact"]), f"{v['rms_log_err_truth']:.3f}",
                 f"{v['rms_log_err_truth_fitted']:.3f}", f"{v['albedo_max']:.3f}", f"{v['albedo_excess'] * 100:+.1f}%",
                 ratio(v, "glsl"), ratio(v, "wgsl"), ratio(v, "arb")]
        if v["name"] == BEST:
            cells = [f"**{c}**" if i in (0, 1, 2, 4) else c for i, c in enumerate(cells)]
        lines.append("| " + " | ".join(cells) + " |")
    for r in report.get("references", []):
        lines.append(f"| *{r['name']}* (analytic, no shader) | - | - | - | {r['rms_log_err_truth']:.3f} | "
                     f"{r['rms_log_err_truth_fitted']:.3f} | {r['albedo_max']:.3f} | {r['albedo_excess'] * 100:+.1f}% | - | - | - |")
    return "\n".join(lines)


def rewrite(text: str) -> str:
    for section, body in (("flagship-dsl", flagship_dsl()), ("flagship-glsl", flagship_glsl()),
                          ("tradeoff-table", tradeoff_table())):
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
