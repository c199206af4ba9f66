"""`shadeonce eval`: run the fragment or vertex stage in the NumPy interpreter on inputs from an npz file.

The npz holds one array per input of the stage after specialization. A struct uniform is given
field by field, as `name.field` keys (nested structs as `name.field.member`); an array of structs
the same way, each `name.field` array holding one row per element; an array of numbers, vectors
or matrices is one array whose first axis is the element. The outputs are written under their
names; a fragment stage that discards writes `discard` too, an (N, 1) bool array.
"""
from __future__ import annotations

import zipfile

import numpy as np

from dsl.host import prepare_inputs, user_inputs
from dsl.interp import DTYPES, InterpError, evaluate

from . import compile as compiler


def add_arguments(parser) -> None:
    compiler.add_effect_arguments(parser)
    parser.add_argument("--stage", choices=("fragment", "vertex"), default="fragment",
                        help="the stage to run (default fragment)")
    parser.add_argument("--inputs", metavar="IN.npz", required=True,
                        help="the stage's inputs after specialization, one array per name, a struct's "
                             "fields as name.field (uniforms the host derives from them are computed, not given)")
    parser.add_argument("--out", metavar="OUT.npz", required=True,
                        help="where to write the outputs, one array per output name")
    parser.add_argument("--precision", choices=tuple(DTYPES), default="fp32", help="arithmetic precision (default fp32)")


def read_npz(path: str) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as data:
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise compiler.UserError(f"{path}: a single .npy array, expected an npz archive of named arrays")
            return {key: data[key] for key in data.files}
    except FileNotFoundError:
        raise compiler.UserError(f"{path}: no such inputs file") from None
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as err:
        raise compiler.UserError(f"{path}: not a readable npz archive: {err}") from None


def _struct_of(t):
    return t if t.is_struct else t.element if t.is_array and t.element.is_struct else None


def nest(given: dict[str, np.ndarray], program, kind: str, path: str = "IN.npz") -> dict[str, object]:
    """The npz's arrays as the interpreter takes the stage's inputs: `name.field` keys of a struct
    (or an array of structs) input gathered into one {field: value} mapping."""
    aggregates = {n.attr[1]: _struct_of(n.type) for n in user_inputs(program, kind) if _struct_of(n.type)}
    out: dict[str, object] = {}
    for key, array in given.items():
        head, _, rest = key.partition(".")
        if not rest or head not in aggregates:
            out[key] = array
            continue
        node, t = out.setdefault(head, {}), aggregates[head]
        parts = rest.split(".")
        for i, part in enumerate(parts):
            if t is None:
                raise compiler.UserError(f"{path}: input {key}: {'.'.join([head, *parts[:i]])} is not a struct")
            fields = dict(t.fields)
            if part not in fields:
                raise compiler.UserError(f"{path}: input {key}: {t.name} has no field {part}; its fields are "
                                         f"{', '.join(fields)}")
            t = _struct_of(fields[part])
            if i < len(parts) - 1:
                node = node.setdefault(part, {})
        node[parts[-1]] = array
    return out


def run(args) -> int:
    program = compiler.program_for(args)
    stage = program.stage(args.stage)
    inputs = read_npz(args.inputs)
    for key, array in inputs.items():
        if array.dtype.kind not in "biuf":
            raise compiler.UserError(f"{args.inputs}: input {key} holds {array.dtype} values; accepted are numbers")
    try:
        # the user gives the specialized stage's own inputs; uniforms the host derives from them
        # (preshaders) are computed here, as an engine would once per draw
        outputs = evaluate(stage, prepare_inputs(program, args.stage, nest(inputs, program, args.stage, args.inputs)),
                           args.precision)
    except InterpError as err:
        raise compiler.UserError(f"{args.inputs}: {err}") from None
    compiler.write_npz(args.out, outputs)
    return 0
