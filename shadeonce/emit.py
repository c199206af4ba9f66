"""`shadeonce emit`: write every target's shaders and the reflection file NAME.json."""
from __future__ import annotations


from . import compile as compiler


def add_arguments(parser) -> None:
    compiler.add_effect_arguments(parser)
    compiler.add_target_argument(parser)
    parser.add_argument("--out", metavar="DIR", default=".", help="folder to write into (default: .)")
    parser.add_argument("--no-validate", action="store_true",
                        help="skip each target's validator (glslangValidator, naga, Mesa)")


def run(args) -> int:
    program = compiler.program_for(args)
    targets = compiler.resolve_targets(args.target)
    emitted = compiler.emit_targets(program, targets, validate=not args.no_validate)
    written = compiler.write_files(args.out, compiler.output_files(program, emitted))
    for path in written:
        print(path)
    return 0
