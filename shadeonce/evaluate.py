"""`shadeonce eval`: run the fragment stage in the NumPy interpreter on inputs from an npz file."""
from __future__ import annotations

import zipfile

import numpy as np

from dsl.host import prepare_inputs
from dsl.interp import DTYPES, InterpError, evaluate

from . import compile as compiler


def add_arguments(parser) -> None:
    compiler.add_effect_arguments(parser)
    parser.add_argument("--inputs", metavar="IN.npz", required=True,
                        help="the fragment stage's inputs after specialization, one array per name "
                             "(uniforms the host derives from them are computed, not given)")
    parser.add_argument("--out", metavar="OUT.npz", required=True, help="where to write the outputs (color)")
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


def run(args) -> int:
    program = compiler.program_for(args)
    stage = program.fragment
    inputs = read_npz(args.inputs)
    for key, array in inputs.items():
        if array.dtype.kind not in "biuf":
            raise compiler.UserError(f"{args.inputs}: input {key} holds {array.dtype} values; accepted are numbers")
    try:
        # the user gives the specialized stage's own inputs; uniforms the host derives from them
        # (preshaders) are computed here, as an engine would once per draw
        outputs = evaluate(stage, prepare_inputs(program, "fragment", inputs), args.precision)
    except InterpError as err:
        raise compiler.UserError(f"{args.inputs}: {err}") from None
    compiler.write_npz(args.out, outputs)
    return 0
