"""The packages' usage snippets in docs/engines.md, as modules a test page can import.

A snippet sits between `<!-- snippet:NAME:begin -->` and `<!-- snippet:NAME:end -->` in one js
code block, written as a user would write it: imports at the top, then top-level code that uses
`canvas`, `mesh`, `images`, `uniforms` and `view` (the camera). `module_text` keeps the imports and
wraps the rest in `export async function run({canvas, mesh, images, uniforms, camera: view, ...})`, so the page runs
exactly the documented code with the test's scene; `effect_module` points the import of the
flagship's package at another effect's.
"""
from __future__ import annotations

import re
from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent.parent / "docs" / "engines.md"
DOCUMENTED = "view_dependent_bump"  # the module the snippets import


def snippet(name: str, docs: Path = DOCS) -> str:
    text = docs.read_text()
    match = re.search(rf"<!-- snippet:{name}:begin -->\s*```js\n(.*?)```\s*<!-- snippet:{name}:end -->", text, re.S)
    if not match:
        raise ValueError(f"{docs}: no js code block between <!-- snippet:{name}:begin --> and its end marker")
    return match.group(1)


def module_text(code: str, output_name: str) -> str:
    """The snippet as an ES module exporting run(scene); its package import renamed to output_name's."""
    imports, body = [], []
    for line in code.splitlines():
        (imports if line.startswith("import ") else body).append(line)
    imports = [line.replace(f"./{DOCUMENTED}.", f"./{output_name}.") for line in imports]
    indented = ["  " + line if line else "" for line in body]
    signature = "export async function run({ canvas, mesh, images, uniforms, camera: view, width, height }) {"
    return "\n".join([*imports, "", signature, *indented, "}", ""])
