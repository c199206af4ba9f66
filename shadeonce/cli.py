"""The `shadeonce` command line: a table of subcommands, each a module of this package that
exposes `add_arguments(parser)` and `run(args) -> int`; adding a command is one row in COMMANDS.

A user mistake ends the command with exit status 1 (2 for a malformed command line) and one line
on stderr naming the file, line, key or input at fault; never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

COMMANDS = {  # command name -> module in shadeonce/; its docstring starts with the one-line help
    "emit": "shadeonce.emit",
    "count": "shadeonce.count",
    "eval": "shadeonce.evaluate",
    "stability": "shadeonce.stability",
    "check": "shadeonce.check",
    "tradeoff": "shadeonce.tradeoff",
    "render": "shadeonce.render",
    "bench": "shadeonce.bench",
    "preview": "shadeonce.preview_html",
}

# each command's one-line help, so `shadeonce` and `shadeonce --help` import no command module and
# a command imports only its own (matplotlib, wgpu and the like load only where they are used);
# tests/test_scaling.py checks these against the modules' docstrings. A command missing here is
# imported for its docstring.
SUMMARIES = {
    "emit": "write every target's shaders, the reflection file NAME.json and, for a named scene, the saving "
            "report NAME.savings.txt.",
    "count": "each target's instruction counts per stage, next to the uber-shader's, as a table or as JSON.",
    "eval": "run the fragment or vertex stage in the NumPy interpreter on inputs from an npz file.",
    "stability": "NaN, Inf and rounding error of an effect on the edges of its input domain.",
    "check": "each target's emitted fragment stage, read back and run on a real driver, against the fp64 "
             "interpreter; and its vertex stage (shadeonce/check_vertex.py).",
    "tradeoff": "each variant's error (against the exact result and a ground truth) against its cost.",
    "render": "the note's illustrations: a sand plane under a low sun, toward and away from it.",
    "bench": "per-fragment shading time of an effect on the real drivers, beside its counts.",
    "preview": "an HTML page of the effect on the example mesh, WebGPU and WebGL2 side by side, with the "
               "scene's uniforms as sliders.",
}


class _Parser(argparse.ArgumentParser):
    """argparse prints usage plus the error; the command line promises a single line."""

    def error(self, message):
        from .compile import one_line

        self.exit(2, f"{self.prog}: {one_line(message)} (see {self.prog} --help)\n")


def module_summary(module) -> str:
    """The one-line help a command module's docstring starts with (after "`shadeonce NAME`:")."""
    doc = (module.__doc__ or "").strip().splitlines()
    line = doc[0] if doc else ""
    return line.split(":", 1)[1].strip() if line.startswith("`") and ":" in line else line


def summary(name: str) -> str:
    return SUMMARIES.get(name) or module_summary(importlib.import_module(COMMANDS[name]))


def make_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The command line; only `command`'s module is imported, to add its arguments."""
    parser = _Parser(prog="shadeonce", description="Write a shading effect once; get GLSL, HLSL, WGSL and ARB.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, path in COMMANDS.items():
        line = summary(name)
        parsed = sub.add_parser(name, help=line, description=line)
        if name == command:
            module = importlib.import_module(path)
            module.add_arguments(parsed)
            parsed.set_defaults(run=module.run)
    return parser


# compile.FLAGSHIP, spelled here so that the overview imports nothing heavy
FLAGSHIP = Path(__file__).resolve().parent.parent / "examples" / "view_dependent_bump.py"


def flagship_command() -> str:
    effect = os.path.relpath(FLAGSHIP) if not os.path.relpath(FLAGSHIP).startswith("..") else str(FLAGSHIP)
    return f"shadeonce emit {effect} --target all --out out"


def overview() -> str:
    width = max(len(name) for name in COMMANDS)
    lines = ["shadeonce: write a shading effect once in a Python vector DSL; get GLSL, HLSL, WGSL and ARB",
             "assembly, each with its instruction counts.", "", "commands:"]
    lines += [f"  {name.ljust(width)}  {summary(name)}" for name in COMMANDS]
    lines += ["", "emit the flagship effect (view dependent bump mapping) for every backend:",
              f"  {flagship_command()}", "", "shadeonce COMMAND --help tells more."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if not argv:
        sys.stdout.write(overview())
        return 0
    parser = make_parser(argv[0] if argv[0] in COMMANDS else None)
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # argparse ends --help with 0 and a mistake with 2
        return int(stop.code or 0)
    if args.command is None:
        sys.stdout.write(overview())
        return 0
    from .compile import UserError

    try:
        return int(args.run(args))
    except UserError as err:
        sys.stdout.flush()
        print(f"shadeonce {args.command}: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
