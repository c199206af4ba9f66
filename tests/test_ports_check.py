"""`shadeonce check --target all` on the five LearnOpenGL ports: issue 11's "done when".

Each port must pass check, vertex and fragment, on every target that can express it: every
driver column runs and agrees with the traced program in fp64, and every text column that has a
reader does too. A target that cannot express a port refuses it in one line (naming the port's
line), and the other targets go on. What a column cannot do on this machine is listed below with
its reason, so the list can only shrink: a column that stops running fails here, and so does one
listed as unavailable that starts to run.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from shadeonce.cli import main

ROOT = Path(__file__).resolve().parent.parent
C_LIKE = ("glsl", "glsl_es", "glsl_vk", "hlsl", "wgsl")

# the targets that refuse a port, and the words their one line must hold
REFUSED = {
    "parallax_occlusion": {"arb": "a while_loop (a data-dependent loop: ARB has no branches) cannot be written"},
    "shadow_mapping": {"arb": "texture_size (ARB has no texture size query"},
}
# (target, column) that cannot run here, with the words of the reason the report gives
UNAVAILABLE: dict = {}  # (target, column) -> words of its reason; every column runs here today


@pytest.fixture(scope="module", params=["pbr", "parallax_occlusion", "shadow_mapping", "skinning", "tonemap"])
def report(request):
    import io
    from contextlib import redirect_stdout

    name = request.param
    out = io.StringIO()
    with redirect_stdout(out):
        status = main(["check", str(ROOT / "examples" / f"{name}.py"), "--target", "all", "--arb-limits", "native",
                       "--samples", "1500", "--json"])
    return name, status, json.loads(out.getvalue())


def test_every_port_passes_check_on_the_targets_that_express_it(report):
    name, status, result = report
    refused = REFUSED.get(name, {})
    expressed = [t for t in (*C_LIKE, "arb") if t not in refused]
    for target in expressed:
        columns = result["targets"][target]
        for column in ("text", "driver", "vertex"):
            got = columns[column]
            why = UNAVAILABLE.get((target, column))
            if why is not None:
                assert why in got.get("unavailable", ""), (target, column, got)
                continue
            assert "unavailable" not in got, (target, column, got)
            assert got["failed_samples"] == 0, (target, column, got)
    assert status == 0, result


def test_a_target_that_cannot_express_a_port_refuses_it_in_one_line(report):
    name, _status, result = report
    for target, words in REFUSED.get(name, {}).items():
        columns = result["targets"][target]
        assert list(columns) == ["text"], columns  # nothing runs that was not written
        line = columns["text"]["unavailable"]
        assert line.startswith("refused: examples/") and f"{name}.py:" in line and words in line, line
        assert "\n" not in line


def test_samples_no_api_defines_are_counted_not_compared(report):
    # the parallax march divides by the tangent-space view's z: the extreme batch puts the viewer in
    # the tangent plane, where the march reads textures at infinity (tests/test_undefined_reads.py);
    # every other port's traced program has a finite value on every sample
    name, _status, result = report
    assert (result["samples_without_value"] > 0) == (name == "parallax_occlusion"), result["samples_without_value"]
