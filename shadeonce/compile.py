"""From the command line's paths to emitted files: load an effect and a scene, build the Program,
emit and validate each target, assemble the reflection file, and write the outputs atomically.

Every user mistake becomes a `UserError` whose message is one line naming the file, line, key or
input at fault; anything else that goes wrong is a bug and keeps its traceback.
"""
from __future__ import annotations

import importlib.util
import inspect
import json
import contextlib
import os
import runpy
import sys
import shutil
import tempfile
import traceback
import zipfile
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

import backends
from backends.common import BackendError, Emitted, ToolMissing, ValidationError
from dsl import DEFAULT_SCENE, DSLError, Effect, Program, Scene, SceneError, load_scene
from dsl.pipeline import build

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"
_DSL_DIR = str(ROOT / "dsl") + os.sep


class UserError(Exception):
    """A mistake in what the user gave: the message is one line naming the file, line, key or input."""

    def __init__(self, message: str):
        super().__init__(one_line(message))


def one_line(message: str) -> str:
    """Tools and exceptions may answer in several lines; the command line promises one."""
    return "; ".join(part.strip() for part in str(message).splitlines() if part.strip())


# ----- effects and scenes -----------------------------------------------------------------------

def _where(err: BaseException, effect_path: Path, shown: str) -> str:
    """file:line of the innermost frame in the effect file (or, failing that, outside the DSL)."""
    frames = traceback.extract_tb(err.__traceback__)
    target = str(effect_path.resolve())
    for frame in reversed(frames):
        if os.path.abspath(frame.filename) == target:
            return f"{shown}:{frame.lineno}"
    for frame in reversed(frames):
        if not os.path.abspath(frame.filename).startswith(_DSL_DIR) and "runpy" not in frame.filename \
                and os.path.abspath(frame.filename) != os.path.abspath(__file__):
            return f"{os.path.relpath(frame.filename)}:{frame.lineno}"
    return shown


def _python_error(err: BaseException, effect_path: Path, shown: str) -> UserError:
    if isinstance(err, DSLError):
        return UserError(str(err))
    if isinstance(err, SyntaxError) and err.filename and os.path.abspath(err.filename) == str(effect_path.resolve()):
        return UserError(f"{shown}:{err.lineno}: SyntaxError: {err.msg}")
    return UserError(f"{_where(err, effect_path, shown)}: {type(err).__name__}: {err}")


OWN_PACKAGES = ("dsl", "backends", "shadeonce", "templates")


@contextlib.contextmanager
def _importing_beside(effect_path: Path):
    """While an effect file runs, the modules beside it can be imported; afterwards the ones it
    imported from its folder are forgotten, so the next load in this process reads them anew."""
    folder = str(effect_path.resolve().parent)
    before = set(sys.modules)
    sys.path.insert(0, folder)
    try:
        yield
    finally:
        if folder in sys.path:
            sys.path.remove(folder)
        for name in set(sys.modules) - before:
            origin = getattr(sys.modules[name], "__file__", None) or ""
            ours = name.split(".", 1)[0] in OWN_PACKAGES  # an effect beside the project's own packages
            if not ours and os.path.abspath(origin).startswith(folder + os.sep):
                del sys.modules[name]


def load_effect(path: str) -> Effect:
    """Run an effect file and return the `Effect` it defines as `effect`."""
    effect_path = Path(path)
    if not effect_path.is_file():
        raise UserError(f"{path}: no such effect file" if not effect_path.exists() else f"{path}: not a file")
    try:
        with _importing_beside(effect_path):
            namespace = runpy.run_path(str(effect_path), run_name="__shadeonce_effect__")
    except Exception as err:  # the user's Python: any exception is a mistake in their file
        raise _python_error(err, effect_path, path) from None
    if "effect" not in namespace:
        raise UserError(f"{path}: defines no `effect`; an effect file assigns effect = Effect(name, vertex, fragment)")
    effect = namespace["effect"]
    if not isinstance(effect, Effect):
        raise UserError(f"{path}: `effect` is a {type(effect).__name__}, expected a dsl.Effect")
    return effect


def load_scene_arg(path: str | None, effect: Effect | None = None) -> Scene:
    """The scene a command runs for: the named file, else the effect's default scene (without an
    effect, or for an effect that declares none: a scene that fixes nothing). With the effect, the
    scene's [settings] are checked against the ones it declares."""
    try:
        if path is None:
            scene = effect.default_scene if effect is not None else DEFAULT_SCENE
        else:
            scene = load_scene(path)
        if effect is not None:
            effect.settings_for(scene)
        return scene
    except SceneError as err:
        raise UserError(str(err)) from None


def build_program(effect: Effect, scene: Scene, effect_path: str | None = None) -> Program:
    """Trace, specialize and optimize; an exception raised in the effect's own code (in the file
    `effect_path`) is the user's mistake, any other is a bug."""
    shown = effect_path
    try:
        return build(effect, scene)
    except (DSLError, SceneError) as err:  # SceneError: e.g. [constants] names a uniform the effect lacks
        raise UserError(str(err)) from None
    except Exception as err:
        if shown is None:
            raise
        frames = traceback.extract_tb(err.__traceback__)
        if not any(os.path.abspath(f.filename) == str(Path(shown).resolve()) for f in frames):
            raise  # not raised from the effect's code: a bug in the DSL
        raise _python_error(err, Path(shown), shown) from None


def output_name(program: Program) -> str:
    """NAME of the output files: `<effect>` for the default scene, `<effect>.<scene>` otherwise."""
    return program.name if program.scene == DEFAULT_SCENE.name else f"{program.name}.{program.scene}"


# ----- targets ----------------------------------------------------------------------------------

def available_targets(known: tuple[str, ...] = backends.ALL_TARGETS) -> list[str]:
    """The targets of `known` (those `all` means, by default) whose module exists in this tree, in that order."""
    return [t for t in known if importlib.util.find_spec(f"backends.{backends.module_of(t)}") is not None]


def resolve_targets(spec: str) -> list[str]:
    """--target: `all` or a comma-separated list of target names."""
    present = available_targets(backends.KNOWN_TARGETS)
    names = [part.strip() for part in spec.split(",") if part.strip()]
    if not names:
        raise UserError(f"--target {spec!r}: name one or more of {', '.join(backends.KNOWN_TARGETS)}, or all")
    unknown = [name for name in names if name != "all" and name not in backends.KNOWN_TARGETS]
    if unknown:
        raise UserError(f"--target {','.join(unknown)}: unknown target; accepted: "
                        f"{', '.join(backends.KNOWN_TARGETS)}, all")
    chosen: list[str] = []
    for name in names:
        if name == "all":
            wanted = [t for t in present if t in backends.ALL_TARGETS]
            if not wanted:
                raise UserError("--target all: no backend module exists yet under backends/")
        elif name not in present:
            raise UserError(f"--target {name}: backends/{name}.py does not exist in this build; "
                            f"available: {', '.join(present) or 'none'}")
        else:
            wanted = [name]
        chosen.extend(t for t in wanted if t not in chosen)
    return chosen


def refusable_targets(spec: str) -> tuple[str, ...]:
    """The targets --target asks for only through `all`: one of them that cannot express the
    program is reported and left out, while the other targets go on. A target named on its own
    that refuses is an error."""
    names = {part.strip() for part in spec.split(",")}
    named = names - {"all"}
    return tuple(t for t in available_targets() if t not in named) if "all" in names else ()


SPIRV_LEFT_OUT = ("left out: --no-validate runs no external tool, and the SPIR-V counts need glslangValidator, "
                  "spirv-opt and, for WGSL, GFXReconstruct's capture of naga's SPIR-V; the counts' basis is ir")


ARB_LIMITS = ("spec", "native")


def backend_for(target: str, arb_limits: str = "spec"):
    """The backend of `target`; ARB's holds its programs to `arb_limits`: "spec" (the ARBvp1.0 /
    ARBfp1.0 minimums, the default) or "native" (what the running Mesa reports)."""
    backend = backends.get_backend(target)
    if arb_limits not in ARB_LIMITS:
        raise UserError(f"--arb-limits {arb_limits!r}: accepted are {', '.join(ARB_LIMITS)}")
    if target == "arb" and backend.limits != arb_limits:
        backend = type(backend)(limits=arb_limits)
    return backend


def emit_one(backend, program: Program, spirv_counts: bool = True) -> Emitted:
    """backend.emit(program), without the SPIR-V column when asked and the backend has one."""
    if not spirv_counts and "spirv_counts" in inspect.signature(backend.emit).parameters:
        return backend.emit(program, spirv_counts=False)
    return backend.emit(program)


def emit_available(program: Program, targets: Iterable[str], validate: bool, refusable: Iterable[str] = (),
                   spirv_counts: bool = True, arb_limits: str = "spec") -> tuple[dict[str, Emitted], dict[str, str]]:
    """emit_targets, except that a target of `refusable` that refuses the program (a BackendError:
    something it cannot express) is left out: (emitted, {target: its one-line refusal}).
    arb_limits: see backend_for."""
    refusable = set(refusable)
    emitted: dict[str, Emitted] = {}
    refused: dict[str, str] = {}
    for target in targets:
        backend = backend_for(target, arb_limits)
        try:
            result = emit_one(backend, program, spirv_counts)
            if validate:
                backend.validate(result, output_name(program))
        except ValidationError as err:  # emitted but invalid: a bug, never a refusal
            raise UserError(f"{target}: {err}") from None
        except (BackendError, ToolMissing) as err:
            if target not in refusable or isinstance(err, ToolMissing):
                raise UserError(f"{target}: {err}") from None
            refused[target] = str(err)
            continue
        emitted[target] = result
    return emitted, refused


def emit_targets(program: Program, targets: Iterable[str], validate: bool,
                 spirv_counts: bool = True, arb_limits: str = "spec") -> dict[str, Emitted]:
    """Emit (and unless told otherwise validate) every target; a refusal is one line naming it.
    spirv_counts=False leaves out the SPIR-V column, the one part of emitting that runs tools."""
    return emit_available(program, targets, validate, spirv_counts=spirv_counts, arb_limits=arb_limits)[0]


def counts_table(emitted: Mapping[str, Emitted]) -> dict[str, dict[str, dict]]:
    """{target: {stage: {"total", "alu", "tex", "temporaries", extra...}}}"""
    return {target: {stage: code.counts.as_dict() for stage, code in result.stages.items()}
            for target, result in emitted.items()}


def reflection(program: Program, emitted: Mapping[str, Emitted], refused: Mapping[str, str] | None = None,
               spirv_counts: bool = True) -> dict:
    """NAME.json (shadeonce/reflection.py; docs/reflection.md), with the targets that refused the
    program under --target all, each with its reason, and, without spirv_counts (emit
    --no-validate), why the SPIR-V counts are missing."""
    from .reflection import reflection as complete

    data = complete(program, emitted, output_name(program))
    if not spirv_counts and not set(emitted) <= {"arb"}:
        data["spirv_counts"] = SPIRV_LEFT_OUT
    if refused:
        data["refused"] = dict(refused)
    return data


def json_text(data) -> str:
    return json.dumps(data, indent=2, ensure_ascii=False) + "\n"


def output_files(program: Program, emitted: Mapping[str, Emitted], refused: Mapping[str, str] | None = None,
                 spirv_counts: bool = True) -> dict[str, bytes]:
    """Every file `emit` writes, by file name, as bytes."""
    name = output_name(program)
    files: dict[str, bytes] = {}
    for target, result in emitted.items():
        for suffix, text in result.files.items():
            filename = name + suffix
            if filename in files:
                raise RuntimeError(f"{target} writes {filename}, which another target already wrote")
            files[filename] = text.encode("utf-8")
    files[name + ".json"] = json_text(reflection(program, emitted, refused, spirv_counts)).encode("utf-8")
    from .hostcode import HostCodeError, host_files

    try:
        for suffix, text in host_files(program, name).items():
            files[name + suffix] = text.encode("utf-8")
    except HostCodeError as err:
        raise UserError(f"host code: {err}") from None
    return files


# ----- writing without partial output -----------------------------------------------------------

def write_files(out_dir: str, files: Mapping[str, bytes]) -> list[str]:
    """Write all files into out_dir or none: they are built in a sibling temporary folder first."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out_dir}: exists and is not a folder")
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"--out {out_dir}: cannot create {parent}: {err.strerror}") from None
    staging = Path(tempfile.mkdtemp(prefix=f".{out.resolve().name}.partial-", dir=parent))
    try:
        for filename, data in files.items():
            (staging / filename).write_bytes(data)
        if not out.exists():
            umask = os.umask(0)
            os.umask(umask)
            staging.chmod(0o777 & ~umask)
            os.rename(staging, out)  # one step: the folder appears complete
        else:
            for filename in files:
                os.replace(staging / filename, out / filename)
            staging.rmdir()
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return [str(out / filename) for filename in files]


@contextlib.contextmanager
def replacing(path: Path, suffix: str = ""):
    """A temporary file beside `path` to write; when the block ends well it replaces `path` in one
    step (mode 0644), so a reader never sees half a file; when it fails it is removed."""
    fd, staging = tempfile.mkstemp(prefix=f".{path.name}.partial-", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(staging)
        os.chmod(staging, 0o644)
        os.replace(staging, path)
    except BaseException:
        if os.path.exists(staging):
            os.unlink(staging)
        raise


def write_npz(path: str, arrays: Mapping[str, np.ndarray]) -> None:
    """An npz with fixed member dates, so the same arrays give the same bytes; written via a temp file."""
    target = Path(path)
    folder = target.resolve().parent
    if not folder.is_dir():
        raise UserError(f"--out {path}: no such folder {folder}")
    if target.is_dir():
        raise UserError(f"--out {path}: is a folder; give a file name ending in .npz")
    with replacing(target) as staging, zipfile.ZipFile(staging, "w", zipfile.ZIP_STORED) as archive:
        for key, array in arrays.items():
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            with archive.open(info, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.ascontiguousarray(array), allow_pickle=False)


# ----- what every command shares ------------------------------------------------------------------

def add_effect_arguments(parser) -> None:
    parser.add_argument("effect", metavar="EFFECT", help="a Python file that defines `effect`")
    parser.add_argument("--scene", metavar="S", default=None,
                        help="a scene file (TOML); default: the effect's default scene (one that fixes nothing "
                             "unless the effect declares its own)")


def add_target_argument(parser) -> None:
    parser.add_argument("--target", default="all", metavar="T",
                        help=f"comma-separated targets among {','.join(backends.KNOWN_TARGETS)}, or all (default: "
                             f"all that exist but {','.join(backends.OPTIONAL_TARGETS)})")


def add_arb_limits_argument(parser) -> None:
    parser.add_argument("--arb-limits", choices=ARB_LIMITS, default="spec",
                        help="the limits ARB programs are held to: spec, the ARBvp1.0/ARBfp1.0 minimums every "
                             "implementation has (default), or native, what the running Mesa reports")


def program_for(args) -> Program:
    """The optimized Program of the command's EFFECT for its --scene."""
    effect = load_effect(args.effect)
    scene = load_scene_arg(args.scene, effect)
    return build_program(effect, scene, args.effect)
