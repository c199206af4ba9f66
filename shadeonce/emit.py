"""`shadeonce emit`: write every target's shaders, the reflection file NAME.json and, for a named scene, the saving report NAME.savings.txt.

Several scenes (`--scene a.toml b.toml ...`, or `--scene` repeated) are built in a process pool of
`--jobs` workers behind a content-hash cache (see shadeonce/variants.py: `--cache DIR`, default
$XDG_CACHE_HOME/shadeonce or ~/.cache/shadeonce; `--no-cache`), with progress on stderr. Every file
of every variant is written in one step after all succeeded; a failing variant is one line that
names its scene, and nothing is written.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from . import compile as compiler
from . import variants


def add_arguments(parser) -> None:
    parser.add_argument("effect", metavar="EFFECT", help="a Python file that defines `effect`")
    parser.add_argument("--scene", metavar="S", nargs="+", action="extend", default=None,
                        help="one or more scene files (TOML), each a variant; default: examples/scenes/default.toml's "
                             "settings, without a saving report")
    compiler.add_target_argument(parser)
    compiler.add_arb_limits_argument(parser)
    from . import packages

    packages.add_package_argument(parser)
    parser.add_argument("--out", metavar="DIR", default=".", help="folder to write into (default: .)")
    parser.add_argument("--no-validate", action="store_true",
                        help="skip each target's validator (glslangValidator, naga, Mesa)")
    parser.add_argument("--jobs", metavar="N", type=_positive, default=None,
                        help=f"worker processes for several scenes (default: the number of CPUs, {os.cpu_count()}; "
                             f"1 builds in this process)")
    parser.add_argument("--cache", metavar="DIR", default=None,
                        help=f"cache folder (default: {variants.default_cache_dir()})")
    parser.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--jobs {text!r}: accepted is a whole number of at least 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"--jobs {value}: accepted is a whole number of at least 1")
    return value


def run(args) -> int:
    targets = compiler.resolve_targets(args.target)
    from . import packages  # only here: the packages' example view needs matplotlib's image code

    wanted_packages = packages.resolve_packages(args.package)
    cache_dir = None if args.no_cache else Path(args.cache) if args.cache else variants.default_cache_dir()
    files = variants.build_variants(args.effect, args.scene or [None], targets, validate=not args.no_validate,
                                    jobs=args.jobs, cache_dir=cache_dir, progress=variants.stderr_progress,
                                    refusable=compiler.refusable_targets(args.target), arb_limits=args.arb_limits)
    files.update(packages.emit_packages(args.effect, args.scene or [None], wanted_packages))
    for path in compiler.write_files(args.out, files):
        print(path)
    for filename, data in files.items():  # --target all: a target that refused, said once per variant
        if filename.endswith(".json") and not filename.endswith(".host.json"):
            for target, reason in json.loads(data).get("refused", {}).items():
                print(f"shadeonce emit: {filename[:-5]}: {target} left out: {reason}", file=sys.stderr)
    return 0
