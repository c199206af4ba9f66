"""The five LearnOpenGL ports, measured: lines beside the originals', targets, and counts beside
the same shaders written by hand in GLSL.

Prints docs/ports.md: a summary table, then one table per port with the original's lines (vertex +
fragment shader) beside the port's and the hand-written GLSL's, whether `shadeonce emit --target
all` runs, and for every target what `shadeonce count --json --target T` says (the per-stage
counts, or the target's one-line refusal or failure), ARB also under `--arb-limits native`, GLSL
also with the scene's guards and preshading off, each beside the baseline, and each loop's
per-iteration figures. Every figure but the originals' lines is measured when it runs, through the
command line a user runs.

    .venv/bin/python benchmarks/ports.py > docs/ports.md

The baseline is benchmarks/ports_glsl/<port>.vert and .frag: GLSL 330 written by hand from the
originals' mathematics, as an engine programmer would. It is counted as the GLSL target's primary
count is (the same glslangValidator arguments and the same spirv-opt -O count of executable ops,
backends/common.py), and tests/test_ports_baseline.py runs it on llvmpipe against the port.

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
import re
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from backends import get_backend  # noqa: E402
from backends.common import optimized_spirv_counts  # noqa: E402

PYTHON = sys.executable
HAND = ROOT / "benchmarks" / "ports_glsl"  # the hand-written GLSL 330 baseline, <port>.vert and .frag
HAND_SUFFIXES = {"vertex": ".vert", "fragment": ".frag"}
HAND_LABEL = "hand GLSL 330"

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


# a line of GLSL that holds code once its comments are gone
_GLSL_COMMENT = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)


def glsl_lines(path: Path) -> tuple[int, int]:
    """(all lines, code lines) of a GLSL file: a code line keeps something once comments are
    removed (a comment that spans lines leaves them empty, so they are not code)."""
    source = path.read_text()
    stripped = _GLSL_COMMENT.sub(lambda m: "\n" * m.group(0).count("\n"), source)
    return len(source.splitlines()), sum(1 for line in stripped.splitlines() if line.strip())


def hand_counts(name: str) -> dict[str, dict[str, int]]:
    """{stage: {"total", "alu", "tex"}} of the hand GLSL: compiled as the GLSL target compiles its
    own files for the primary count (GLSLBackend.compile, glslang -G), counted by the same
    optimized_spirv_counts after spirv-opt -O."""
    glsl = get_backend("glsl")
    counts = {}
    for stage, suffix in HAND_SUFFIXES.items():
        spirv = glsl.compile((HAND / f"{name}{suffix}").read_text(), stage, name)
        ops = optimized_spirv_counts(spirv, f"benchmarks/ports_glsl/{name}{suffix}")
        counts[stage] = {"total": ops["spirv_alu"] + ops["spirv_tex"], "alu": ops["spirv_alu"],
                         "tex": ops["spirv_tex"]}
    return counts


def shadeonce(*args: str) -> tuple[int, str, str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([PYTHON, "-m", "shadeonce", *args], cwd=ROOT, env=env, capture_output=True, text=True)
    return done.returncode, done.stdout, done.stderr


def last_line(text: str) -> str:
    lines = [line for line in text.strip().splitlines() if line.strip()]
    return lines[-1].strip() if lines else ""


TARGETS = ("glsl", "hlsl", "wgsl", "glsl_es", "glsl_vk", "arb")
# GLSL counted again for scenes that turn the generic passes off: what is left is the shader as the
# user wrote it, the form a hand-written shader has (label, scene file's text)
BARE_SCENES = (("glsl, guards = false", 'name = "no_guards"\nguards = false\n'),
               ("glsl, guards = false, preshade = false",
                'name = "as_written"\nguards = false\npreshade = false\n'))


def runs(out_dir: Path) -> list[tuple[str, str, tuple[str, ...]]]:
    """(label, target, extra count arguments) of every row; the bare scenes' files are written here."""
    rows = [(t, t, ()) for t in TARGETS] + [("arb, --arb-limits native", "arb", ("--arb-limits", "native"))]
    for k, (label, text) in enumerate(BARE_SCENES):
        scene = out_dir / f"bare_{k}.toml"
        scene.write_text(text)
        rows.append((label, "glsl", ("--scene", str(scene))))
    return rows


def measure(name: str, out_dir: Path) -> dict:
    """emit --target all once (does it run, and which targets does it leave out), then count per
    target, so a target that fails does not hide the others' figures; and the hand GLSL."""
    effect = f"examples/{name}.py"
    code, _, err = shadeonce("emit", effect, "--target", "all", "--out", str(out_dir / name))
    emit = {"ok": code == 0, "error": "" if code == 0 else last_line(err)}
    rows, loops = [], {}
    for label, target, extra in runs(out_dir):
        code, out, err = shadeonce("count", effect, "--target", target, *extra, "--json")
        if code != 0:
            rows.append((label, None, last_line(err)))
            continue
        report = json.loads(out)
        if not extra or extra[0] != "--scene":  # the default scene's loops
            loops = report.get("loops", loops)
        if target in report.get("refused", {}):
            rows.append((label, None, report["refused"][target]))
        else:
            rows.append((label, report["targets"][target], ""))
    return {"emit": emit, "rows": rows, "loops": loops, "hand": hand_counts(name)}


def cell(row: dict | None, key: str) -> str:
    return "-" if not row or row.get(key) is None else str(row[key])


def ratio(ours: dict | None, hand: dict) -> str:
    """ours / hand of the stage totals, two decimals; "-" where either has no figure or both are 0."""
    if not ours or ours.get("total") is None or hand["total"] == 0:
        return "-"
    return f"{ours['total'] / hand['total']:.2f}"


def hand_row(name: str, hand: dict) -> str:
    """The baseline's row of a port's target table."""
    v, f = hand["vertex"], hand["fragment"]
    return (f"| {HAND_LABEL} (`benchmarks/ports_glsl/{name}.vert`, `.frag`) | glslang+spirv-opt | {v['total']} | "
            f"{v['alu']} | {v['tex']} | - | {ratio(v, v)} | {f['total']} | {f['alu']} | {f['tex']} | - | "
            f"{ratio(f, f)} |")


def lines_of(name: str) -> dict[str, tuple[int, int]]:
    """(all lines, code lines) of the original, the port and the hand GLSL (both stages)."""
    vertex, fragment = (glsl_lines(HAND / f"{name}{suffix}") for suffix in HAND_SUFFIXES.values())
    return {"original": ORIGINALS[name][1], "port": port_lines(ROOT / "examples" / f"{name}.py"),
            "hand": (vertex[0] + fragment[0], vertex[1] + fragment[1])}


def summary(measured: dict[str, dict]) -> str:
    """One row per port: GLSL's counts beside the baseline's, and the three line counts."""
    lines = ["| port | glsl vertex / fragment | hand GLSL vertex / fragment | ours / hand vertex, fragment | "
             "glsl as written (guards, preshade off) / hand | code lines original / port / hand GLSL |",
             "| --- | ---: | ---: | ---: | ---: | ---: |"]
    for name, m in measured.items():
        rows = {label: stages for label, stages, _ in m["rows"]}
        ours, bare, hand = rows.get("glsl"), rows.get(BARE_SCENES[-1][0]), m["hand"]
        counted = lines_of(name)

        def pair(stages):
            if not stages:
                return "-"
            return f"{cell(stages.get('vertex'), 'total')} / {cell(stages.get('fragment'), 'total')}"

        def ratios(stages):
            stages = stages or {}
            return (f"{ratio(stages.get('vertex'), hand['vertex'])}, "
                    f"{ratio(stages.get('fragment'), hand['fragment'])}")

        lines.append(f"| {name} | {pair(ours)} | {pair(hand)} | {ratios(ours)} | {ratios(bare)} | "
                     f"{counted['original'][1]} / {counted['port'][1]} / {counted['hand'][1]} |")
    return "\n".join(lines) + "\n"


def table(name: str, measured: dict) -> str:
    source = ORIGINALS[name][0]
    counted = lines_of(name)
    hand = measured["hand"]
    lines = [f"## {name}", "",
             f"Original: LearnOpenGL `{source}`; port: `examples/{name}.py`; hand GLSL: "
             f"`benchmarks/ports_glsl/{name}.vert` and `.frag`.", "",
             "| | all lines | code lines |", "| --- | ---: | ---: |"]
    lines += [f"| {label} | {counted[key][0]} | {counted[key][1]} |"
              for key, label in (("original", "original"), ("port", "port"), ("hand", HAND_LABEL))]
    lines.append("")
    emit = measured["emit"]
    lines += [f"`shadeonce emit --target all`: {'runs' if emit['ok'] else 'fails: ' + emit['error']}", ""]
    lines += ["| target | basis | vertex total | alu | tex | IR ops | / hand | fragment total | alu | tex | IR ops | "
              "/ hand |",
              "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for target, stages, reason in measured["rows"]:
        if stages is None:
            lines.append(f"| {target} | {'refused' if 'cannot' in reason or 'exceed' in reason else 'fails'}: "
                         f"{reason.replace('|', '/')} | | | | | | | | | | |")
            continue
        v, f = stages.get("vertex"), stages.get("fragment")
        basis = (f or v or {}).get("basis", "-")
        lines.append(f"| {target} | {basis} | {cell(v, 'total')} | {cell(v, 'alu')} | {cell(v, 'tex')} | "
                     f"{cell(v, 'ir_total')} | {ratio(v, hand['vertex'])} | {cell(f, 'total')} | {cell(f, 'alu')} | "
                     f"{cell(f, 'tex')} | {cell(f, 'ir_total')} | {ratio(f, hand['fragment'])} |")
    lines.append(hand_row(name, hand))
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
        measured = {name: measure(name, Path(out)) for name in ORIGINALS}
    print("# The five LearnOpenGL ports\n")
    print("Written by `benchmarks/ports.py` (run it to measure again). Each port keeps the original's "
          "interface names and types; tests/test_ports.py compares it with a NumPy formula of the original. "
          "Counts are `shadeonce count --json --target T` for the default scene (DESIGN.md's fields; "
          "docs/counts.md says what each target counts). A target that refuses a construct says so in one "
          "line.\n")
    print(f"The baseline, {HAND_LABEL}, is each shader written by hand from the original's mathematics "
          "(`benchmarks/ports_glsl/`), compiled and counted as the glsl target's primary count is: "
          "glslangValidator -G, then the executable ops after spirv-opt -O. tests/test_ports_baseline.py "
          "runs both its stages on llvmpipe and finds them equal to the port's interpreter to 1e-5 (a vertex "
          "output to 1e-5 of its length), so it is the same shader. `/ hand` is ours over the baseline's "
          "total for the stage, whatever the target's basis. "
          "The default scene guards the operations its declared input domains make unsafe (a normalize "
          "of a vector that may be zero, a division by a value that may be zero) and preshades "
          "(uniform-only work moves to the host); the rows `glsl, guards = false` and `glsl, guards = "
          "false, preshade = false` count the same port with those passes off, the form a hand-written "
          "shader has.\n")
    print(summary(measured))
    print("\n".join(table(name, m) for name, m in measured.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
