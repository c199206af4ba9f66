"""Backends: one module per target. Each exposes `BACKEND`, an object with the interface of
`backends.common.Backend`. No backend imports another; what they share is in common.py."""
from __future__ import annotations

import importlib

TARGETS = ("glsl", "hlsl", "wgsl", "arb")


def get_backend(name: str):
    if name not in TARGETS:
        raise KeyError(f"unknown target {name!r}; accepted: {', '.join(TARGETS)}")
    return importlib.import_module(f"backends.{name}").BACKEND
