"""Derived uniforms (preshaders) in a package: a JS function `derive(values)` that computes them from
the user's uniforms, as the host code does once per draw."""
from __future__ import annotations

from dsl import Program

from . import PackageRefusal


def derived_functions(program: Program) -> str:
    """JS source of `function derive(values)`, returning {derived name: value}."""
    if not program.derived:
        return "export function derive(values) {\n  return {};\n}\n"
    names = ", ".join(name for name, _ in program.derived)
    raise PackageRefusal(f"the scene derives uniforms on the host ({names}); this package has no host code for them")
