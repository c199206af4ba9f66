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

from .compile import FLAGSHIP, UserError, one_line

COMMANDS = {  # command name -> module in shadeonce/; the module's docstring is its one-line help
    "emit": "shadeonce.emit",
    "count": "shadeonce.count",
    "eval": "shadeonce.evaluate",
    "stability": "shadeonce.stability",
    "check": "shadeonce.check",
    "tradeoff": "shadeonce.tradeoff",
    "render": "shadeonce.render",
    "preview": "shadeonce.preview_html",
}


class _Parser(argparse.ArgumentParser):
    """argparse prints usage plus the error; the command line promises a single line."""

    def error(self, message):
        self.exit(2, f"{self.prog}: {one_line(message)} (see {self.prog} --help)\n")


def _summary(module) -> str:
    doc = (module.__doc__ or "").strip().splitlines()
    line = doc[0] if doc else ""
    return line.split(":", 1)[1].strip() if line.startswith("`") and ":" in line else line


def _modules() -> dict:
    return {name: importlib.import_module(path) for name, path in COMMANDS.items()}


def make_parser(modules: dict) -> argparse.ArgumentParser:
    parser = _Parser(prog="shadeonce", description="Write a shading effect once; get GLSL, HLSL, WGSL and ARB.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module in modules.items():
        summary = _summary(module)
        command = sub.add_parser(name, help=summary, description=summary)
        module.add_arguments(command)
        command.set_defaults(run=module.run)
    return parser


def flagship_command() -> str:
    effect = os.path.relpath(FLAGSHIP) if not os.path.relpath(FLAGSHIP).startswith("..") else str(FLAGSHIP)
    return f"shadeonce emit {effect} --target all --out out"


def overview(modules: dict) -> str:
    width = max(len(name) for name in modules)
    lines = ["shadeonce: write a shading effect once in a Python vector DSL; get GLSL, HLSL, WGSL and ARB",
             "assembly, each with its instruction counts.", "", "commands:"]
    lines += [f"  {name.ljust(width)}  {_summary(module)}" for name, module in modules.items()]
    lines += ["", "emit the flagship effect (view dependent bump mapping) for every backend:",
              f"  {flagship_command()}", "", "shadeonce COMMAND --help tells more."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    modules = _modules()
    if not argv:
        sys.stdout.write(overview(modules))
        return 0
    parser = make_parser(modules)
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # argparse ends --help with 0 and a mistake with 2
        return int(stop.code or 0)
    if args.command is None:
        sys.stdout.write(overview(modules))
        return 0
    try:
        return int(args.run(args))
    except UserError as err:
        sys.stdout.flush()
        print(f"shadeonce {args.command}: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
