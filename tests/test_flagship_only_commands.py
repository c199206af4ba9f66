"""The commands made for the flagship's study (tradeoff and render compare its variants on the
note's beach; the beach preview gives its inputs) refuse any other effect in one line that
says why, and leave no output behind."""
from __future__ import annotations

import pytest

from test_cli import assert_one_line_error, cli
from language_effects import effect_file as _effect_file


@pytest.mark.parametrize("command, extra", [
    ("tradeoff", ["--no-timing"]),
    ("render", ["--out", "{tmp}/grid.png"]),
])
def test_variant_commands_refuse_an_effect_without_the_flagship_s_settings(capsys, tmp_path, command, extra):
    effect = _effect_file(tmp_path, "lights")
    code, _, err = cli(capsys, command, effect, *[e.format(tmp=tmp_path) for e in extra])
    assert_one_line_error(code, err, "lights.py", "the flagship's", "variants_catalog.py", "perturb")
    assert not list(tmp_path.glob("*.png"))


def test_the_beach_preview_names_the_inputs_it_cannot_give(capsys, tmp_path):
    from shadeonce import preview

    effect = _effect_file(tmp_path, "lights")
    assert preview.main(["--effect", str(effect), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "also reads lights" in err and "flagship" in err
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


def test_the_beach_preview_shows_any_output_size():
    import numpy as np

    from shadeonce.preview import rgba

    grey = rgba(np.array([[0.25]]))
    assert grey.tolist() == [[0.25, 0.25, 0.25, 1.0]]
    assert rgba(np.array([[0.1, 0.2]])).tolist() == [[0.1, 0.2, 0.0, 1.0]]
    assert rgba(np.array([[0.1, 0.2, 0.3, 0.5]])).tolist() == [[0.1, 0.2, 0.3, 0.5]]
