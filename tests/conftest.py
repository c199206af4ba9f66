"""Shared test set-up: the environment real drivers need, and golden files (`--update-golden`)."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
if not os.environ.get("XDG_RUNTIME_DIR"):
    runtime = Path(tempfile.gettempdir()) / f"shadeonce-xdg-{os.getuid()}"
    runtime.mkdir(mode=0o700, exist_ok=True)
    os.environ["XDG_RUNTIME_DIR"] = str(runtime)

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden"
FLAGSHIP = ROOT / "examples" / "view_dependent_bump.py"


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true", help="rewrite tests/golden/ from the current output")


@pytest.fixture
def golden(request):
    """golden(relative_path, text): compare with tests/golden/<path>, or rewrite it with --update-golden."""
    update = request.config.getoption("--update-golden")

    def check(relative: str, text: str) -> None:
        path = GOLDEN / relative
        if update:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            return
        assert path.exists(), f"no golden file {path}; run pytest --update-golden and review the diff"
        expected = path.read_text()
        assert text == expected, f"{relative} differs from its golden file; if intended, rerun with --update-golden"

    return check


@pytest.fixture(scope="session")
def flagship():
    import runpy

    return runpy.run_path(str(FLAGSHIP))["effect"]


def assert_validator_names_the_broken_line(backend, program, suffix: str) -> None:
    """An undeclared name planted in the emitted fragment shader: the validator's one-line error
    names the file and the line of the plant."""
    from backends.common import ValidationError

    emitted = backend.emit(program, spirv_counts=False)
    lines = emitted.files[suffix].splitlines()
    broken = next(i for i, line in enumerate(lines) if " albedo = " in line)
    lines[broken] = lines[broken].replace("=", "= undeclared_thing +", 1)
    emitted.files[suffix] = "\n".join(lines) + "\n"
    with pytest.raises(ValidationError) as err:
        backend.validate(emitted, "broken")
    assert str(err.value).startswith(f"broken{suffix}:{broken + 1}: glslangValidator:")
