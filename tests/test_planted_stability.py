"""`shadeonce stability` as a CI gate: it exits 1 when a case inside the input domain gives NaN or
Inf, or when a colour error grows past --max-err (fp32) or --max-err-fp16, and names each one."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from shadeonce import cli
from shadeonce.stability import FP16_MAX_ERR, FP32_TARGET, violations

ROOT = Path(__file__).resolve().parent.parent
FLAGSHIP = str(ROOT / "examples" / "view_dependent_bump.py")
UNGUARDED = str(ROOT / "examples" / "scenes" / "unguarded.toml")


def _run(capsys, *args):
    code = cli.main(["stability", FLAGSHIP, "--json", *args])
    captured = capsys.readouterr()
    return code, json.loads(captured.out), [line for line in captured.err.splitlines() if line]


def test_the_flagship_passes_with_the_documented_bounds(capsys):
    code, report, errors = _run(capsys)
    assert (code, errors) == (0, [])
    assert report["verdict"] == {"ok": True, "max_err": {"fp32": FP32_TARGET, "fp16": FP16_MAX_ERR}, "violations": []}


def test_in_domain_nan_fails(capsys):
    """The note's formula unguarded: a zero-length view vector (in the domain) gives NaN."""
    code, report, errors = _run(capsys, "--scene", UNGUARDED)
    assert code == 1 and not report["verdict"]["ok"]
    assert errors and all(line.startswith("stability: view_dependent_bump (unguarded): ") for line in errors)
    assert any("zero" in line and "NaN" in line for line in errors), errors
    assert len(errors) == len(report["verdict"]["violations"])


def test_an_error_past_max_err_fails(capsys):
    code, report, errors = _run(capsys, "--max-err", "1e-9")
    assert code == 1
    assert errors and all("fp32" in line and "> 1e-09" in line for line in errors), errors
    fp16 = violations(report, {"fp32": 1.0, "fp16": 1e-4})
    assert fp16 and all(line.startswith("fp16 ") and "> 0.0001" in line for line in fp16), fp16


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_a_bound_that_is_not_positive_is_refused(capsys, value):
    assert cli.main(["stability", FLAGSHIP, f"--max-err={value}"]) == 1
    err = capsys.readouterr().err.strip()
    assert "--max-err" in err and len(err.splitlines()) == 1


def test_out_of_domain_cases_do_not_count():
    row = {"name": "huge", "precision": "fp32", "nan": 3, "inf": 1, "max_abs_err": 1.0, "conditioned_err": 1.0,
           "in_domain": False, "worst_op": "dot"}
    search = {"precision": "fp32", "nan_or_inf": False, "max_abs_err": 1e-7, "input": {}, "worst_op": "none"}
    limits = {"fp32": 1e-5, "fp16": 0.1}
    assert violations({"cases": [row], "search": [search]}, limits) == []
    inside = dict(row, in_domain=True, nan=0, inf=0, max_abs_err=1.0, conditioned_err=2e-5)
    assert violations({"cases": [inside], "search": [search]}, limits) == \
        ["fp32 case 'huge': colour error 2e-05 > 1e-05 on a well-conditioned sample; dot"]
    # an error only where the colour is ill-conditioned (normalizing rounding noise) does not count
    noisy = dict(inside, conditioned_err=0.0, ill_conditioned=64)
    assert violations({"cases": [noisy], "search": [search]}, limits) == []
