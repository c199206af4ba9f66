"""The flagship's IR text, traced and optimized for the default scene, as golden files.

The text form is the contract every backend starts from; a change in tracing or in a pass
shows up here as a readable diff (rerun with --update-golden and review it).
"""
from __future__ import annotations

import dsl
from dsl.ir import program_text
from dsl.pipeline import build



def test_flagship_ir(golden, flagship):
    program = build(flagship, flagship.default_scene, check=True)
    golden("ir/view_dependent_bump.txt", program_text(program))


def test_flagship_traced_ir(golden, flagship):
    program = flagship.trace(flagship.default_scene)
    golden("ir/view_dependent_bump.traced.txt", program_text(program))


def test_flagship_ir_with_locations(golden, flagship):
    # locations belong to the trace (Node.loc in dsl/ir.py): the same text whatever else this
    # process traced before, here after the other tests have traced the flagship and other effects
    text = program_text(build(flagship, flagship.default_scene), with_locations=True)
    assert "# examples/view_dependent_bump.py:" in text
    golden("ir/view_dependent_bump.locations.txt", text)


def test_locations_are_those_of_the_trace_not_of_an_earlier_effect(tmp_path):
    """Two effects make the same expression on different lines: each program names its own line."""
    import runpy

    for name, padding in (("first", 0), ("second", 3)):
        (tmp_path / f"{name}.py").write_text(
            "from dsl import Effect, normalize, vec3, vec4\n" + "\n" * padding +
            "def vertex(v, scene):\n"
            "    v.position(vec4(v.attribute('p', vec3), 1.0))\n"
            "    v.out('d', v.attribute('q', vec3))\n"
            "def fragment(f, scene):\n"
            "    f.out('color', vec4(normalize(f.varying('d', vec3)), 1.0))\n"
            f"effect = Effect({name!r}, vertex, fragment)\n")
    texts, programs = {}, []  # the programs stay alive, so the second trace shares the first's nodes
    for name in ("first", "second"):
        effect = runpy.run_path(str(tmp_path / f"{name}.py"))["effect"]
        programs.append(build(effect, dsl.Scene(name="plain", constants=())))
        texts[name] = program_text(programs[-1], with_locations=True)
    assert programs[0].fragment.outputs[0].node is programs[1].fragment.outputs[0].node
    for name, line in (("first", 6), ("second", 9)):
        fragment = texts[name].split("stage fragment")[1]
        ops = [row for row in fragment.splitlines() if " = " in row and "const" not in row and "out " not in row]
        assert ops and all(row.endswith(f"{name}.py:{line}") for row in ops), texts[name]
