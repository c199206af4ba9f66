"""Mutation testing: plant one-line bugs, one at a time, and count how many the tests catch.

Each entry of CATALOGUE is a realistic one-line bug in one layer (dsl, backends, the readers'
grammars, shadeonce): a file, the exact text it replaces (found exactly once, or first after a
unique anchor line), the replacement, and the test selection that should catch it. The working
tree is never touched: the tracked and untracked-but-not-ignored files (git ls-files) are
copied to a temporary directory, the mutation is applied there, and the selection runs there
with this worktree's .venv python and PYTHONPATH pointing at the copy (a probe checks that
the copy's modules are the ones imported, not the editable install's).

Outcomes: killed (the selection failed), survived (it passed), timeout (counted as killed: a
hang is a caught bug), and two errors that are not kills: the site was not found (the catalogue
is stale) and the unmutated selection failed (a baseline that cannot pass proves nothing).
A surviving mutation the catalogue expects to survive carries, in `note`, why it is
equivalent or what test would catch it.

    .venv/bin/python benchmarks/mutants.py            # every mutation, 2 jobs, table and score
    .venv/bin/python benchmarks/mutants.py --list     # the catalogue
    .venv/bin/python benchmarks/mutants.py --only NAME[,NAME...] --jobs 1

Exit status 0 when the score reaches TARGET and no entry is in error, else 1.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PYTHON = ROOT / ".venv" / "bin" / "python"
TARGET = 0.90
TIMEOUT = 600  # seconds for one mutant's selection; a hang counts as killed
PACKAGES = ("dsl", "backends", "shadeonce", "templates")


class SiteError(Exception):
    """A mutation's site is missing or ambiguous in the current tree: the catalogue is stale."""


@dataclass(frozen=True)
class Mutation:
    name: str
    path: str  # relative to the repository root
    original: str  # exact text within one line
    replacement: str
    tests: tuple[str, ...]  # pytest selection: node ids or files
    after: str | None = None  # a unique line fragment; the site is the first `original` after it
    keyword: str | None = None  # pytest -k expression narrowing `tests`
    survives: str = ""  # for an expected survivor: why it is equivalent, or what would catch it

    def locate(self, text: str) -> int:
        """The offset of the site in `text`, or SiteError saying why it is not exactly one place."""
        if "\n" in self.original or "\n" in self.replacement:
            raise SiteError(f"{self.name}: a mutation is one line; its text holds a newline")
        start = 0
        if self.after is not None:
            count = text.count(self.after)
            if count != 1:
                raise SiteError(f"{self.name}: anchor {self.after!r} occurs {count} times in {self.path}")
            start = text.index(self.after)
            at = text.find(self.original, start)
            if at < 0:
                raise SiteError(f"{self.name}: {self.original!r} does not occur after {self.after!r} in {self.path}")
            return at
        count = text.count(self.original)
        if count != 1:
            raise SiteError(f"{self.name}: {self.original!r} occurs {count} times in {self.path}")
        return text.index(self.original)

    def apply(self, text: str) -> str:
        at = self.locate(text)
        return text[:at] + self.replacement + text[at + len(self.original):]


T_READBACK = "tests/test_readback.py"
T_CONSTANTS = "tests/test_planted_constants.py"
T_REWRITE = "tests/test_planted_rewrite.py"
T_CHECK = "tests/test_planted_check.py"
T_SCENES = "tests/test_scenes.py"
T_INTERP = "tests/test_interp.py"
T_OPS = "tests/test_planted_ops.py"
T_STAB_EXIT = "tests/test_planted_stability.py"
T_FUZZ = "tests/test_fuzz.py"
T_STABILITY = "tests/test_stability.py"

CATALOGUE: tuple[Mutation, ...] = (
    # ----- the nine kinds of survivor issue 13 names ---------------------------------------------
    Mutation("hlsl_constant_matrix_transposed", "backends/clike.py",
             "parts = [parts[c * n + r] for r in range(n) for c in range(n)]",
             "parts = [parts[r * n + c] for r in range(n) for c in range(n)]",
             (T_CONSTANTS,)),
    Mutation("dot_axis_loses_its_sign", "dsl/passes/simplify.py",
             "return part if c.attr[k] == 1 else",
             "return part if abs(c.attr[k]) == 1 else",
             (T_REWRITE,)),
    Mutation("abs_dropped_for_a_product", "dsl/passes/simplify.py",
             "if value_range(x)[0] >= 0:",
             "if value_range(x)[0] >= 0 or x.op == \"mul\":",
             (T_REWRITE,)),
    Mutation("fetch_skips_the_fp16_cast", "dsl/interp.py",
             "return tuple(None if c is None else c.astype(self.dtype, copy=False) for c in rgba)",
             "return tuple(rgba)",
             (T_INTERP,), keyword="fp16"),
    Mutation("division_guard_misses_zero", "dsl/passes/guards.py",
             "if lo < SAFE and hi > -SAFE and not self.nonzero(args[-1]):",
             "if lo < 0 and hi > 0 and not self.nonzero(args[-1]):",
             (T_STABILITY,)),
    Mutation("guard_floor_at_half_min_in_fp32", "dsl/passes/guards.py",
             "FLOOR = float(np.finfo(np.float32).tiny)",
             "FLOOR = 2.0 ** -14",
             ("tests/test_guards.py",)),
    Mutation("fp16_keeps_the_fp32_floor", "dsl/interp.py",
             "if abs(value) == _FLT_MIN and dtype == np.float16:",
             "if False:",
             (T_STAB_EXIT,)),
    Mutation("two_sided_guard_picks_the_wrong_side", "dsl/passes/guards.py",
             'negative = _make("lt", d, _eps(loc, 0.0), loc=loc)',
             'negative = _make("gt", d, _eps(loc, 0.0), loc=loc)',
             ("tests/test_guards.py", T_STABILITY)),
    Mutation("settings_accepted_then_ignored", "dsl/scene.py",
             "return {key: given.get(key, setting.default) for key, setting in declared.items()}",
             "return {key: setting.default for key, setting in declared.items()}",
             (T_SCENES,), keyword="key"),
    Mutation("tolerance_1000_times_looser", "shadeonce/check.py",
             "K = 8.0",
             "K = 8000.0",
             (T_CHECK,)),
    Mutation("fuzzer_compares_text_with_itself", "shadeonce/fuzzing.py",
             "same = np.array_equal(got[name], want32[name], equal_nan=True)",
             "same = np.array_equal(got[name], got[name], equal_nan=True)",
             (T_FUZZ,), keyword="planted"),
    Mutation("minus_binds_looser_than_plus", "backends/grammars/common.lark",
             '      | "-" unary -> neg',
             '      | "-" additive -> neg',
             (T_READBACK,), keyword="group"),
    # ----- dsl: types, the op table, the IR, the interpreter ---------------------------------------
    Mutation("like_forgets_bool", "dsl/types.py",
             "return _BY_KIND_SIZE[(t.scalar, size)]",
             "return _BY_KIND_SIZE[(\"float\", size)]",
             (T_OPS,), keyword="select"),
    Mutation("cross_first_component_negated", "dsl/ops.py",
             "return (a[1] * b[2] - a[2] * b[1],",
             "return (a[2] * b[1] - a[1] * b[2],",
             (T_OPS,), keyword="cross"),
    Mutation("step_zero_at_its_edge", "dsl/ops.py",
             "return np.where(x < edge, 0, 1)",
             "return np.where(x <= edge, 0, 1)",
             (T_OPS,), keyword="step"),
    Mutation("mix_ends_swapped", "dsl/ops.py",
             "return a * (1 - t) + b * t",
             "return a * t + b * (1 - t)",
             (T_OPS,), keyword="mix"),
    Mutation("smoothstep_quadratic", "dsl/ops.py",
             "return t * t * (3 - 2 * t)",
             "return t * (3 - 2 * t)",
             (T_OPS,), keyword="smoothstep"),
    Mutation("add_binds_like_mul", "dsl/ops.py",
             'infix="+", precedence=4,',
             'infix="+", precedence=5,',
             (T_READBACK,), keyword="group"),
    Mutation("zero_signs_hash_alike", "dsl/ir.py",
             "return tuple(x if isinstance(x, int) else float(x).hex() for x in attr)",
             "return tuple(x if isinstance(x, int) else float(x) for x in attr)",
             ("tests/test_dsl.py",)),
    Mutation("uniform_matrix_read_by_rows", "dsl/interp.py",
             "flat = arr.astype(np.float64).T.reshape(-1)",
             "flat = arr.astype(np.float64).reshape(-1)",
             (T_OPS,), keyword="matmul"),
    Mutation("dfdx_sign_turned", "dsl/interp.py",
             "np.subtract(q[:, 1], q[:, 0], out=d[:, 0])",
             "np.subtract(q[:, 0], q[:, 1], out=d[:, 0])",
             (T_INTERP,), keyword="derivatives"),
    Mutation("texel_centre_off_by_a_quarter", "dsl/interp.py",
             "x -= 0.5",
             "x -= 0.25",
             (T_INTERP,), keyword="texel or bilinear"),
    # ----- dsl: passes and scenes ------------------------------------------------------------------
    Mutation("fold_keeps_infinities", "dsl/passes/fold.py",
             "if not all(np.isfinite(v) for v in values):",
             "if False:",
             ("tests/test_passes.py",), keyword="folding"),
    Mutation("neg_of_sub_not_turned", "dsl/passes/simplify.py",
             'return _make("sub", x.args[1], x.args[0], loc=node.loc)',
             'return _make("sub", x.args[0], x.args[1], loc=node.loc)',
             (T_REWRITE,)),
    Mutation("division_by_constant_multiplies", "dsl/passes/simplify.py",
             "const(tuple(1.0 / v for v in b.attr), b.type, b.loc)",
             "const(tuple(1.0 * v for v in b.attr), b.type, b.loc)",
             (T_REWRITE,)),
    Mutation("max_zero_saturates_unbounded", "dsl/passes/simplify.py",
             "if _is(b, 0) and ahi <= 1:",
             "if _is(b, 0):",
             (T_REWRITE,)),
    Mutation("sine_range_non_negative", "dsl/passes/ranges.py",
             "return (-1.0, 1.0)",
             "return (0.0, 1.0)",
             (T_REWRITE,), after='if op in ("normalize", "sin", "cos"):'),
    Mutation("dce_drops_read_varyings", "dsl/passes/dce.py",
             'if out.role == "varying" and out.name not in read:',
             'if out.role == "varying" and out.name in read:',
             ("tests/test_passes.py",), keyword="dce"),
    Mutation("preshade_reciprocal_of_numerator", "dsl/passes/preshade.py",
             'rcp = Node.make("rcp", (node.args[1],), None, None, node.loc)',
             'rcp = Node.make("rcp", (node.args[0],), None, None, node.loc)',
             (T_SCENES,), keyword="specialized"),
    Mutation("masking_in_world_space_accepted", "examples/view_dependent_bump.py",
             'if scene.masking != "off" and scene.space == "world":',
             "if False:",
             (T_SCENES,), keyword="refused"),
    Mutation("infinite_constant_accepted", "dsl/scene.py",
             "if not math.isfinite(value):",
             "if False:",
             (T_SCENES,), keyword="errors_name"),
    # ----- backends: the C-like writer and dialects, ARB, the readers --------------------------------
    Mutation("right_operand_loses_parentheses", "backends/clike.py",
             'if rp <= p or rt.startswith("-"):',
             'if rp < p or rt.startswith("-"):',
             (T_READBACK,), keyword="groupings"),
    Mutation("literal_without_decimal_point", "backends/clike.py",
             'mantissa += ".0"',
             'mantissa += ""',
             ("tests/test_backend_glsl.py",), keyword="literals"),
    Mutation("glsl_lod_written_as_bias", "backends/glsl.py",
             '"sample_lod": "textureLod",',
             '"sample_lod": "texture",',
             (T_OPS,), keyword="sample_lod", after='name = {"sample": "texture", "sample_bias": "texture",'),
    Mutation("hlsl_packoffset_component", "backends/hlsl.py",
             "f\"c{register}.{'xyzw'[component // 4]}\"",
             "f\"c{register}.{'xyzw'[component // 8]}\"",
             # std140 puts the flagship's every uniform at .x; the fuzzer's s and k share c0
             ("tests/test_drivers.py", "tests/test_fuzz.py"), keyword="hlsl or agree"),
    Mutation("wgsl_vec3_aligned_to_8", "backends/wgsl.py",
             '"vec3": (16, 12)',
             '"vec3": (8, 12)',
             ("tests/test_drivers.py",), keyword="driver_agrees and wgsl"),
    Mutation("arb_matrix_rows_transposed", "backends/arb_select.py",
             "row = [comp[c * rows + r] for c in range(rows)]",
             "row = [comp[r * rows + c] for c in range(rows)]",
             (T_CONSTANTS,), keyword="arb"),
    Mutation("arb_select_ge_as_le", "backends/arb_lower.py",
             'if cond.op in ("lt", "ge"):',
             'if cond.op in ("lt", "le"):',
             ("tests/test_backend_arb.py",), keyword="lowering"),
    Mutation("arb_reader_sub_adds", "backends/readback_arb.py",
             '"SUB": "sub"',
             '"SUB": "add"',
             (T_READBACK,), keyword="arb"),
    Mutation("hlsl_reader_matrices_by_columns", "backends/readback_clike.py",
             "matrix_constructor_by_rows=True, implicit_truncation=True, cast_widens=True,",
             "matrix_constructor_by_rows=False, implicit_truncation=True, cast_widens=True,",
             (T_CONSTANTS,), keyword="read_back"),
    # ----- shadeonce: check, stability, fuzzing, compile ------------------------------------------------
    Mutation("check_needs_every_component_wrong", "shadeonce/check.py",
             "bad = np.nonzero((ratio > 1.0).any(axis=1))[0]",
             "bad = np.nonzero((ratio > 1.0).all(axis=1))[0]",
             (T_CHECK,)),
    Mutation("check_reference_is_the_optimized_program", "shadeonce/check.py",
             "return np.where(valued[:, None], traced, ours), traced32, valued, finite_required",
             "return ours, ours32, valued, finite_required",
             ("tests/test_check.py",)),
    Mutation("check_ignores_nan", "shadeonce/check.py",
             "np.where(np.isnan(got) & np.isnan(ref), 0.0, np.inf)",
             "np.where(np.isnan(got) & np.isnan(ref), 0.0, 0.0)",
             (T_CHECK,)),
    Mutation("stability_always_exits_0", "shadeonce/stability.py",
             "return 1 if failed else 0",
             "return 0",
             (T_STAB_EXIT,)),
    Mutation("stability_counts_no_nan", "shadeonce/stability.py",
             "nan += int(np.isnan(lo).sum())",
             "nan += 0",
             (T_STAB_EXIT,)),
    Mutation("fuzzer_arb_compares_with_itself", "shadeonce/fuzzing.py",
             "close = np.abs(g - w) <= ARB_RTOL * (1.0 + np.abs(w))",
             "close = np.abs(g - g) <= ARB_RTOL * (1.0 + np.abs(w))",
             (T_FUZZ,), keyword="planted"),
    Mutation("fuzzer_arb_tolerance_25_times_looser", "shadeonce/fuzzing.py",
             "ARB_RTOL = 2e-3",
             "ARB_RTOL = 5e-2",
             (T_FUZZ,), keyword="planted"),
    Mutation("default_scene_files_named_with_scene", "shadeonce/compile.py",
             "return program.name if program.scene == DEFAULT_SCENE.name else",
             "return program.name if program.scene != DEFAULT_SCENE.name else",
             ("tests/test_cli.py",), keyword="emit"),
    # ----- expected survivors: kept so the score counts them, each with its reason ------------------
    Mutation("downsample_divides_by_two", "dsl/interp.py",
             "level = 0.5 * (level[0::2] + level[1::2])",
             "level = (level[0::2] + level[1::2]) / 2",
             (T_INTERP,), keyword="lod or mip",
             survives="equivalent: multiplying by 0.5 and dividing by 2 are the same exact scaling, bit for bit"),
)


# ----- running ----------------------------------------------------------------------------------

def tree_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                         check=True, capture_output=True).stdout.decode()
    return sorted(p for p in out.split("\0") if p and (ROOT / p).is_file())


def copy_tree(files: list[str], into: Path) -> None:
    for rel in files:
        target = into / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, target)
    (into / f"{PLUGIN}.py").write_text(PLUGIN_TEXT)


def environment(copy: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(copy)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["PYOPENGL_PLATFORM"] = "osmesa"
    runtime = Path(tempfile.gettempdir()) / f"shadeonce-xdg-{os.getuid()}"
    runtime.mkdir(mode=0o700, exist_ok=True)
    env.setdefault("XDG_RUNTIME_DIR", str(runtime))
    return env


def check_imports(copy: Path) -> None:
    """The copy's packages, not the editable install's, must be what the tests import."""
    probe = "import importlib, sys\nfor p in sys.argv[1:]:\n    print(importlib.import_module(p).__file__)\n"
    out = subprocess.run([str(PYTHON), "-c", probe, *PACKAGES], cwd=copy, env=environment(copy), check=True,
                         capture_output=True, text=True).stdout.split()
    wrong = [f for f in out if not Path(f).resolve().is_relative_to(copy.resolve())]
    if wrong or len(out) != len(PACKAGES):
        raise SystemExit(f"mutants: the copy in {copy} imports {wrong or out}, not its own packages")


# loaded into each copy's pytest: a killed mutant needs one failing example, not hypothesis's
# shrinking of it to the smallest one (minutes on a property test)
PLUGIN = "shadeonce_mutants_plugin"
PLUGIN_TEXT = """from hypothesis import Phase, settings
settings.register_profile("mutants", phases=[Phase.explicit, Phase.reuse, Phase.generate])
settings.load_profile("mutants")
"""


def pytest_command(selection: tuple[str, ...], keyword: str | None) -> list[str]:
    command = [str(PYTHON), "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-p", PLUGIN, "--no-header",
               *selection]
    return command + (["-k", keyword] if keyword else [])


@dataclass
class Outcome:
    mutation: Mutation
    status: str  # killed, survived, timeout, error
    seconds: float = 0.0
    detail: str = ""

    @property
    def killed(self) -> bool:
        return self.status in ("killed", "timeout")


def run_selection(copy: Path, selection: tuple[str, ...], keyword: str | None) -> tuple[int | None, str, float]:
    start = time.perf_counter()
    try:
        done = subprocess.run(pytest_command(selection, keyword), cwd=copy, env=environment(copy),
                              capture_output=True, text=True, timeout=TIMEOUT, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return None, "timeout", time.perf_counter() - start
    tail = [line for line in done.stdout.strip().splitlines() if line.strip()][-1:] or [done.stderr.strip()[-200:]]
    return done.returncode, tail[0], time.perf_counter() - start


def run_mutant(mutation: Mutation, files: list[str]) -> Outcome:
    with tempfile.TemporaryDirectory(prefix="shadeonce-mutant-") as tmp:
        copy = Path(tmp)
        copy_tree(files, copy)
        path = copy / mutation.path
        try:
            path.write_text(mutation.apply(path.read_text()))
        except SiteError as err:
            return Outcome(mutation, "error", 0.0, f"site not found: {err}")
        check_imports(copy)
        code, tail, seconds = run_selection(copy, mutation.tests, mutation.keyword)
    if code is None:
        return Outcome(mutation, "timeout", seconds, tail)
    if code == 0:
        return Outcome(mutation, "survived", seconds, tail)
    if code in (4, 5):  # usage error or nothing collected: the selection is stale, not a kill
        return Outcome(mutation, "error", seconds, f"pytest exit {code}: {tail}")
    return Outcome(mutation, "killed", seconds, tail)


def baseline(mutations: list[Mutation], files: list[str]) -> list[str]:
    """Each distinct selection run once on the unmutated copy; the ones that fail."""
    failing = []
    with tempfile.TemporaryDirectory(prefix="shadeonce-mutant-base-") as tmp:
        copy = Path(tmp)
        copy_tree(files, copy)
        check_imports(copy)
        selections = sorted({(m.tests, m.keyword) for m in mutations}, key=str)
        with ThreadPoolExecutor(max_workers=JOBS) as pool:
            results = list(pool.map(lambda s: (s, run_selection(copy, *s)), selections))
    for (tests, keyword), (code, tail, _seconds) in results:
        if code != 0:
            failing.append(f"{' '.join(tests)}{f' -k {keyword!r}' if keyword else ''}: {tail}")
    return failing


JOBS = 2


def table(outcomes: list[Outcome]) -> str:
    rows = [("mutation", "file", "result", "seconds", "expected")]
    for o in outcomes:
        expected = "survives" if o.mutation.survives else "killed"
        rows.append((o.mutation.name, o.mutation.path, o.status, f"{o.seconds:.0f}", expected))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    global JOBS
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--list", action="store_true", help="print the catalogue and exit")
    parser.add_argument("--only", action="append", default=[], metavar="NAME",
                        help="run only these mutations (repeat or separate by commas)")
    parser.add_argument("--jobs", type=int, default=2, metavar="N", help="mutants run at once (default 2)")
    parser.add_argument("--no-baseline", action="store_true", help="skip running the unmutated selections first")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: at least 1")
    JOBS = args.jobs
    chosen = list(CATALOGUE)
    if args.only:
        wanted = [n for item in args.only for n in item.split(",") if n]
        unknown = [n for n in wanted if n not in {m.name for m in CATALOGUE}]
        if unknown:
            parser.error(f"--only: unknown mutation {', '.join(unknown)}; --list shows the catalogue")
        chosen = [m for m in CATALOGUE if m.name in wanted]
    if args.list:
        for m in chosen:
            selection = " ".join(m.tests) + (f" -k {m.keyword!r}" if m.keyword else "")
            print(f"{m.name}\n    {m.path}: {m.original!r} -> {m.replacement!r}\n    tests: {selection}")
            if m.survives:
                print(f"    expected to survive: {m.survives}")
        return 0
    if not PYTHON.exists():
        print(f"mutants: {PYTHON} is missing; run `bash scripts/test.sh -x -q tests/test_cli.py` once", file=sys.stderr)
        return 1
    files = tree_files()
    start = time.perf_counter()
    if not args.no_baseline:
        failing = baseline(chosen, files)
        if failing:
            print("mutants: these selections fail on the unmutated tree, so they can kill nothing:", file=sys.stderr)
            for line in failing:
                print(f"  {line}", file=sys.stderr)
            return 1
    def run_and_say(mutation: Mutation) -> Outcome:
        outcome = run_mutant(mutation, files)
        print(f"  {outcome.mutation.name}: {outcome.status} ({outcome.seconds:.0f} s)", file=sys.stderr, flush=True)
        return outcome

    with ThreadPoolExecutor(max_workers=JOBS) as pool:
        outcomes = list(pool.map(run_and_say, chosen))
    print(table(outcomes))
    errors = [o for o in outcomes if o.status == "error"]
    scored = [o for o in outcomes if o.status != "error"]
    killed = sum(o.killed for o in scored)
    for o in outcomes:
        if o.status == "survived":
            print(f"\nsurvived: {o.mutation.name}: {o.mutation.survives or 'NOT EXPECTED: a test is missing'}")
        elif o.status == "error":
            print(f"\nerror: {o.mutation.name}: {o.detail}")
    score = killed / len(scored) if scored else 0.0
    print(f"\nscore: {killed} of {len(scored)} mutants killed = {100 * score:.1f}% (target {100 * TARGET:.0f}%); "
          f"{len(errors)} in error; {time.perf_counter() - start:.0f} s with {JOBS} jobs")
    return 0 if score >= TARGET and not errors else 1


if __name__ == "__main__":
    sys.exit(main())
