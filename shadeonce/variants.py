"""Many variants at once: every scene of one effect built in a process pool, behind a content-hash cache.

One variant is one scene: its shaders for every target, validated unless told otherwise, its
reflection file and, when scenes were named, its saving report (NAME.savings.txt). Variants are
independent, so `emit --scene a.toml b.toml ... --jobs N` builds them in N worker processes
(started with "spawn": a worker never inherits a parent's GPU driver state), or in this process
when N is 1. The files are collected and written in one step after every variant succeeded; they
are the same bytes whatever the order of the scenes or the number of workers.

The cache keeps each variant's files under `<cache>/<key[:2]>/<key>.json`, where `<cache>` is
`--cache DIR`, else `$XDG_CACHE_HOME/shadeonce`, else `~/.cache/shadeonce`. The key is the SHA-256
of what the output is made from, never of the effect file's bytes: the program as traced for the
scene (its IR text with the lines that made each value, and the names the trace gave), the scene's
resolved settings, and, when the saving report is written, the traced programs of the uber scene
and of every scene the report rebuilds (one or two settings put back to the uber values). To
those it adds the path the effect is shown as (emitted notes name it), the target list, the
validate and report flags, and the hash of shadeonce's own source tree (dsl/, backends/,
shadeonce/, templates/), so any change to the code is a new key. Because the key is traced, a
change in a module the effect imports, or in an environment variable it reads, is a new key too.
A result is stored under the hash of the code that built it: the tree as hashed when the building
process imported shadeonce, and only if the tree is still the same when the build ends; so a
process running older code never stores under a newer key, and edits made while building store nothing.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from dsl.ir import Program, program_text

from . import compile as compiler
from . import savings

SOURCE_DIRS = compiler.OWN_PACKAGES
SOURCE_SUFFIXES = (".py", ".lark", ".j2", ".jinja", ".jinja2", ".tmpl", ".txt", ".toml", ".json")
CACHE_FORMAT = 1  # bump when the layout of a cache entry changes


def source_tree_hash(root: Path = compiler.ROOT) -> str:
    """SHA-256 over the relative paths and bytes of shadeonce's own source files."""
    digest = hashlib.sha256()
    for folder in SOURCE_DIRS:
        base = root / folder
        if not base.is_dir():
            continue
        for path in sorted(base.rglob("*")):
            if path.is_file() and path.suffix in SOURCE_SUFFIXES and "__pycache__" not in path.parts:
                digest.update(str(path.relative_to(root)).encode() + b"\0")
                digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


# the code this process runs: hashed when it is imported, before any variant is built
TREE_HASH_AT_IMPORT = source_tree_hash()


def default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "shadeonce"


def shown_path(path: str) -> str:
    """A path as the DSL names it in locations: relative to the working folder unless outside it."""
    shown = os.path.relpath(os.path.abspath(path))
    return os.path.abspath(path) if shown.startswith("..") else shown


def traced_fingerprint(program: Program) -> str:
    """A traced program as text that changes whenever its output could: the IR with each value's
    line, the names the trace gave values (they become the emitted temporaries' names), and the
    input domains it declared (the guards depend on them)."""
    order = {}
    for stage in program.stages:
        for node in stage.nodes():
            order.setdefault(node, f"{stage.kind}:{len(order)}")
    names = sorted(f"{order[node]} {name}" for node, name in program.names.items() if node in order)
    domains = sorted(f"{role} {name} {sorted(facts.items())}" for (role, name), facts in program.domains.items())
    return (program_text(program, with_locations=True) + "names " + ",".join(names) + "\n"
            + "domains " + "; ".join(domains) + "\n")


def _report_scenes(effect, scene):
    """The scenes a saving report rebuilds: its settings put back to the uber values one or two at a time."""
    uber = effect.uber_scene()
    keys = savings.differing_keys(effect, scene, uber)
    for size in (1, 2):
        for combo in itertools.combinations(keys, size):
            changed = savings.with_uber_values(effect, scene, uber, combo)
            if changed is not None:
                yield changed


@dataclass(frozen=True)
class Job:
    """One variant to build: the effect, a scene file (None: the default scene's settings) and how."""

    effect_path: str
    scene_path: str | None
    targets: tuple[str, ...]
    validate: bool
    report: bool  # write NAME.savings.txt
    refusable: tuple[str, ...] = ()  # targets that may refuse the program and be left out (--target all)
    arb_limits: str = "spec"  # --arb-limits: the limits ARB programs are held to

    def trace_digest(self) -> str:
        """SHA-256 of every traced program this variant's files are made from (a user mistake in
        the effect or the scene is a UserError, as it would be when building)."""
        effect = compiler.load_effect(self.effect_path)
        scene = compiler.load_scene_arg(self.scene_path, effect)
        scenes = [scene]
        if self.report:
            scenes += [effect.uber_scene(), *_report_scenes(effect, scene)]
        digest = hashlib.sha256()
        for each in scenes:
            try:
                traced = effect.trace(each)
            except Exception:  # noqa: BLE001 - the build names the mistake; its text is in the key
                traced = None
            if traced is None:
                part = f"scene {each!r} does not trace".encode()
            else:
                part = (repr(each) + "\n" + traced_fingerprint(traced)).encode()
            digest.update(len(part).to_bytes(8, "little") + part)
        return digest.hexdigest()

    def cache_key(self, tree_hash: str, trace_digest: str) -> str:
        digest = hashlib.sha256()
        for part in (str(CACHE_FORMAT).encode(), tree_hash.encode(), shown_path(self.effect_path).encode(),
                     trace_digest.encode(), (shown_path(self.scene_path) if self.scene_path else "").encode(),
                     ",".join(self.targets).encode(), ",".join(self.refusable).encode(),
                     b"validate" if self.validate else b"no-validate", b"report" if self.report else b"no-report",
                     self.arb_limits.encode()):
            digest.update(len(part).to_bytes(8, "little") + part)
        return digest.hexdigest()


@dataclass
class Built:
    """One variant's output files, and the hash of the source tree that built them (None: the tree
    changed while it was built, so no key describes the code that ran)."""

    name: str
    files: dict[str, bytes]
    tree_hash: str | None
    trace_digest: str = ""  # what the building process traced (Job.trace_digest), for its cache key


# ----- building one variant (in a worker or here) ---------------------------------------------

_UBER: dict[tuple, tuple] = {}  # per process: (effect file, its bytes' hash, targets) -> uber program, counts


def _uber(effect, job: Job):
    # keyed by what the uber-shader is traced to, never the file's bytes (see Job.trace_digest)
    key = (os.path.abspath(job.effect_path), traced_fingerprint(effect.trace(effect.uber_scene())), job.targets,
           job.refusable, job.validate, job.arb_limits)
    if key not in _UBER:
        try:
            program = compiler.build_program(effect, effect.uber_scene(), job.effect_path)
        except compiler.UserError as err:
            raise compiler.UserError(f"the uber-shader (every feature on) does not build: {err}") from None
        counts = compiler.counts_table(compiler.emit_available(program, job.targets, False, job.refusable,
                                                               spirv_counts=job.validate,
                                                               arb_limits=job.arb_limits)[0])
        _UBER[key] = (program, counts)
    return _UBER[key]


def build_variant(job: Job) -> Built:
    """Every file `emit` writes for one scene; a user mistake is a UserError."""
    traced = job.trace_digest()  # before building: an edit made meanwhile gives a key nobody asks for
    effect = compiler.load_effect(job.effect_path)
    scene = compiler.load_scene_arg(job.scene_path, effect)
    program = compiler.build_program(effect, scene, job.effect_path)
    emitted, refused = compiler.emit_available(program, job.targets, job.validate, job.refusable,
                                               spirv_counts=job.validate, arb_limits=job.arb_limits)
    files = compiler.output_files(program, emitted, refused, spirv_counts=job.validate)
    name = compiler.output_name(program)
    if job.report:
        uber_program, uber_counts = _uber(effect, job)

        def rebuild(effect_, scene_):
            return compiler.build_program(effect_, scene_, job.effect_path)

        text = savings.report_text(effect, scene, program, compiler.counts_table(emitted), uber_program,
                                   uber_counts, builder=rebuild, refused=refused)
        files[name + ".savings.txt"] = text.encode("utf-8")
    # the code that built this is the code hashed at import only if nothing changed since
    return Built(name, files, TREE_HASH_AT_IMPORT if source_tree_hash() == TREE_HASH_AT_IMPORT else None, traced)


def _build_in_worker(job: Job):
    """A UserError comes back as its message, so the parent can name the scene it belongs to."""
    try:
        return build_variant(job)
    except compiler.UserError as err:
        return str(err)


# ----- the cache --------------------------------------------------------------------------------

class Cache:
    """Variants' files by content-hash key; a missing or unreadable entry is simply a miss."""

    def __init__(self, folder: Path | None):
        self.folder = folder

    def _path(self, key: str) -> Path:
        return self.folder / key[:2] / f"{key}.json"

    def get(self, key: str) -> Built | None:
        if self.folder is None:
            return None
        try:
            entry = json.loads(self._path(key).read_text(encoding="utf-8"))
            if entry.get("format") != CACHE_FORMAT or entry.get("key") != key:
                return None
            return Built(entry["name"], {k: v.encode("utf-8") for k, v in entry["files"].items()}, entry["tree"])
        except (OSError, ValueError, KeyError, AttributeError):
            return None

    def put(self, key: str, built: Built) -> str | None:
        """Store an entry atomically; returns a warning instead of failing the build."""
        if self.folder is None:
            return None
        entry = {"format": CACHE_FORMAT, "key": key, "tree": built.tree_hash, "name": built.name,
                 "files": {k: v.decode("utf-8") for k, v in built.files.items()}}
        path = self._path(key)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with compiler.replacing(path) as staging, open(staging, "w", encoding="utf-8") as fh:
                json.dump(entry, fh, sort_keys=True)
        except OSError as err:
            return f"cache {self.folder}: not stored: {err.strerror or err}"
        return None


# ----- many variants ------------------------------------------------------------------------------

def _label(job: Job, scene_name: str) -> str:
    return scene_name if job.scene_path is None else f"{scene_name} ({job.scene_path})"


def build_variants(effect_path: str, scene_paths: Sequence[str | None], targets: Sequence[str], validate: bool,
                   jobs: int | None = None, cache_dir: Path | None = None, report: bool | None = None,
                   progress: Callable[[str], None] | None = None,
                   refusable: Sequence[str] = (), arb_limits: str = "spec") -> dict[str, bytes]:
    """The files of every variant, by file name, in sorted order; nothing is written here.

    A variant that fails makes this raise one UserError naming its scene (the first failing scene in
    the order given); `progress` receives one line per finished variant when there are several."""
    effect = compiler.load_effect(effect_path)  # a broken effect is one error, not one per scene
    if report is None:
        report = any(path is not None for path in scene_paths)
    unique: list[str | None] = []
    seen: set[str | None] = set()
    for path in scene_paths:  # the same file named twice is one variant
        real = None if path is None else os.path.realpath(path)
        if real not in seen:
            seen.add(real)
            unique.append(path)
    names: dict[str, str] = {}
    for path in unique:
        scene = compiler.load_scene_arg(path, effect)  # a bad scene file is named before anything is built
        if scene.name in names:
            raise compiler.UserError(f"{path}: name = {scene.name!r} is also the name of {names[scene.name]}; "
                                     f"the variants' files would have the same names")
        names[scene.name] = str(path)
    scene_names = list(names)
    all_jobs = [Job(effect_path, path, tuple(targets), validate, report, tuple(refusable), arb_limits)
                for path in unique]
    cache = Cache(cache_dir)
    keys = [job.cache_key(TREE_HASH_AT_IMPORT, job.trace_digest()) for job in all_jobs]
    results: dict[int, Built | str] = {}
    sources: dict[int, str] = {}
    total = len(all_jobs)
    done = 0

    def tell(i: int, how: str) -> None:
        nonlocal done
        done += 1
        if progress is not None and total > 1:
            progress(f"[{done}/{total}] {scene_names[i]} ... {how}")

    pending = []
    for i, key in enumerate(keys):
        hit = cache.get(key)
        if hit is not None:
            results[i], sources[i] = hit, "cached"
            tell(i, "done (cached)")
        else:
            pending.append(i)

    workers = max(1, min(jobs or os.cpu_count() or 1, len(pending)))
    started = time.perf_counter()
    if workers == 1:
        for i in pending:
            results[i] = _build_in_worker(all_jobs[i])
            sources[i] = "built"
            tell(i, "failed" if isinstance(results[i], str) else f"done ({time.perf_counter() - started:.1f} s)")
    elif pending:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
            futures = {pool.submit(_build_in_worker, all_jobs[i]): i for i in pending}
            for future in as_completed(futures):
                i = futures[future]
                results[i] = future.result()  # a bug in a worker keeps its traceback
                sources[i] = "built"
                tell(i, "failed" if isinstance(results[i], str) else f"done ({time.perf_counter() - started:.1f} s)")

    failures = [i for i in range(total) if isinstance(results[i], str)]
    for i in range(total):
        built = results[i]
        if sources[i] == "built" and not isinstance(built, str) and built.tree_hash is not None:
            # keyed by the code that ran: a worker started after an edit stores under the new tree's key
            warning = cache.put(all_jobs[i].cache_key(built.tree_hash, built.trace_digest), built)
            if warning and progress is not None:
                progress(warning)
    if failures:
        i = failures[0]
        message = results[i]
        if total > 1:
            message = f"scene {_label(all_jobs[i], scene_names[i])}: {message}"
        raise compiler.UserError(message)

    files: dict[str, bytes] = {}
    for i in range(total):
        for filename, data in results[i].files.items():
            if filename in files:
                raise compiler.UserError(f"scene {_label(all_jobs[i], scene_names[i])}: writes {filename}, "
                                         f"which another variant writes too")
            files[filename] = data
    return dict(sorted(files.items()))


def stderr_progress(line: str) -> None:
    print(line, file=sys.stderr, flush=True)
