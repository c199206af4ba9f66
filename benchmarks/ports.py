"""The five LearnOpenGL ports, measured: lines beside the originals', targets, and counts.

Prints docs/ports.md: one table per port with the original's lines (vertex + fragment shader)
beside the port's, whether `shadeonce emit --target all` runs, and for every target what
`shadeonce count --json --target T` says (the per-stage counts, or the target's one-line
refusal or failure), ARB also under `--arb-limits native`, and each loop's per-iteration
figures. Every figure but the originals' lines is measured when it runs, through the command
line a user runs.

    .venv/bin/python benchmarks/ports.py > docs/ports.md

Lines are counted two ways: all lines, and code lines (neither blank, nor only a comment; for the
port, neither a docstring). The originals' figures were measured on the files of the public
repository JoeyDeVries/LearnOpenGL at the paths below (they are not copied into this project).
"""
from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PYTHON = sys.executable

# port -> (original files, (all lines, code lines) of its vertex + fragment shaders)
ORIGINALS = {
    "pbr": ("src/6.pbr/1.1.lighting/1.1.pbr.vs + .fs", (21 + 121, 17 + 76)),
    "parallax_occlusion": ("src/5.advanced_lighting/5.3.parallax_occlusion_mapping/5.3.parallax_mapping.vs + .fs",
                           (38 + 89, 31 + 57)),
    "shadow_mapping": ("src/5.advanced_lighting/3.1.3.shadow_mapping/3.1.3.shadow_mapping.vs + .fs",
                       (27 + 76, 23 + 55)),
    "skinning": ("src/8.guest/2020/skeletal_animation/anim_model.vs (the vertex stage; the port adds a lit "
                 "fragment stage)", (41, 35)),
    "tonemap": ("src/5.advanced_lighting/6.hdr/6.hdr.fs (the fragment stage; the port adds a full-screen vertex "
                "stage and the ACES fit)", (29, 22)),
}


def port_lines(path: Path) -> tuple[int, int]:
    """(all lines, code lines): code lines hold a token that is neither a comment nor a docstring."""
    source = path.read_text()
    code: set[int] = set()
    previous = tokenize.NEWLINE
    for token in tokenize.generate_tokens(io.StringIO(source).readline):
        kind = token.type
        if kind in (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
                    tokenize.ENDMARKER):
            previous = kind if kind in (tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT) else previous
            continue
        docstring = kind == tokenize.STRING and previous in (tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT)
        if not docstring:
            code.update(range(token.start[0], token.end[0] + 1))
        previous = kind
    return len(source.splitlines()), len(code)


def shadeonce(*args: str) -> tuple[int, str, str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([PYTHON, "-m", "shadeonce", *args], cwd=ROOT, env=env, capture_output=True, text=True)
    return done.returncode, done.stdout, done.stderr


def last_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1].strip() if lines else ""


TARGETS = ("glsl", "hlsl", "wgsl", "glsl_es", "glsl_vk", "arb")


def measure(name: str, out_dir: Path) -> dict:
    """emit --target all once (does it run, and which targets does it leave out), then count per
    target, so a target that fails does not hide the others' figures."""
    effect = f"examples/{name}.py"
    code, _, err = shadeonce("emit", effect, "--target", "all", "--out", str(out_dir / name))
    emit = {"ok": code == 0, "error": "" if code == 0 else last_line(err)}
    rows, loops = [], {}
    for target, extra in [(t, ()) for t in TARGETS] + [("arb", ("--arb-limits", "native"))]:
        label = target + (", --arb-limits native" if extra else "")
        code, out, err = shadeonce("count", effect, "--target", target, *extra, "--json")
        if code != 0:
            rows.append((label, None, last_line(err)))
            continue
        report = json.loads(out)
        loops = report.get("loops", loops)
        if target in report.get("refused", {}):
            rows.append((label, None, report["refused"][target]))
        else:
            rows.append((label, report["targets"][target], ""))
    return {"emit": emit, "rows": rows, "loops": loops}


def cell(row: dict | None, key: str) -> str:
    return "-" if not row or row.get(key) is None else str(row[key])


def table(name: str, measured: dict) -> str:
    source, (orig_all, orig_code) = ORIGINALS[name]
    port_all, port_code = port_lines(ROOT / "examples" / f"{name}.py")
    lines = [f"## {name}", "",
             f"Original: LearnOpenGL `{source}`; port: `examples/{name}.py`.", "",
             "| | all lines | code lines |", "| --- | ---: | ---: |",
             f"| original | {orig_all} | {orig_code} |", f"| port | {port_all} | {port_code} |", ""]
    emit = measured["emit"]
    lines += [f"`shadeonce emit --target all`: {'runs' if emit['ok'] else 'fails: ' + emit['error']}", ""]
    lines += ["| target | basis | vertex total | alu | tex | IR ops | fragment total | alu | tex | IR ops |",
              "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for target, stages, reason in measured["rows"]:
        if stages is None:
            lines.append(f"| {target} | {'refused' if 'cannot' in reason or 'exceed' in reason else 'fails'}: "
                         f"{reason.replace('|', '/')} | | | | | | | | |")
            continue
        v, f = stages.get("vertex"), stages.get("fragment")
        basis = (f or v or {}).get("basis", "-")
        lines.append(f"| {target} | {basis} | {cell(v, 'total')} | {cell(v, 'alu')} | {cell(v, 'tex')} | "
                     f"{cell(v, 'ir_total')} | {cell(f, 'total')} | {cell(f, 'alu')} | {cell(f, 'tex')} | "
                     f"{cell(f, 'ir_total')} |")
    loops = [(stage, row) for stage, rows in measured["loops"].items() for row in rows]
    if loops:
        lines += ["", "| loop | stage | line | IR alu per iteration | IR tex per iteration | trip count |",
                  "| --- | --- | --- | ---: | ---: | --- |"]
        for stage, row in loops:
            trip = row["trip"] if row.get("trip_count") is None else f"{row['trip_count']} ({row['trip']})"
            lines.append(f"| {row['loop']} | {stage} | {row['line']} | {row['alu_per_iteration']} | "
                         f"{row['tex_per_iteration']} | {trip} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    import tempfile

    with tempfile.TemporaryDirectory() as out:
        sections = [table(name, measure(name, Path(out))) for name in ORIGINALS]
    print("# The five LearnOpenGL ports\n")
    print("Written by `benchmarks/ports.py` (run it to measure again). Each port keeps the original's "
          "interface names and types; tests/test_ports.py compares it with a NumPy formula of the original. "
          "Counts are `shadeonce count --json --target T` for the default scene (DESIGN.md's fields; "
          "docs/counts.md says what each target counts). A target that refuses a construct says so in one "
          "line.\n")
    print("\n".join(sections))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
