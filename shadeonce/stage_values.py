"""A fragment stage's results side by side, and input values of any type, for the reports.

`Layout` puts a stage's colour outputs (any names, float to vec4, several render targets) into
the columns of one (N, K) matrix, so `check` compares every output with one tolerance rule and
reports each by name; a stage's "discard" output (a bool) is kept apart as a mask. The other
helpers make, show and move input values whatever their type: numbers, int/uint/bool vectors,
matrices, arrays (a sequence of elements) and structs (a {field: value} mapping), as
dsl.interp.uniform_value takes them.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from dsl.ir import Stage
from dsl.types import Type


PER_SAMPLE = ("varying", "attribute", "builtin")  # input roles with a value per sample


@dataclass(frozen=True)
class Layout:
    """The colour outputs of a fragment stage as (name, first column, size), in render-target
    order, and whether the stage can discard."""

    outputs: tuple[tuple[str, int, int], ...]
    discard: bool

    @classmethod
    def of(cls, stage: Stage) -> "Layout":
        outputs, start = [], 0
        for out in stage.outputs:
            if out.role == "color":
                size = max(out.node.type.size, 1)
                outputs.append((out.name, start, size))
                start += size
        return cls(tuple(outputs), any(o.role == "discard" for o in stage.outputs))

    @property
    def width(self) -> int:
        return sum(size for _, _, size in self.outputs)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _, _ in self.outputs)

    @property
    def plain(self) -> bool:
        """One output and no discard: reports read as they always did (the flagship's `color`)."""
        return len(self.outputs) == 1 and not self.discard

    def stack(self, values: Mapping[str, object], n: int) -> np.ndarray:
        """(n, width) float64 from {output name: (n, size) array}; an output missing from `values`
        (a harness that reads back fewer render targets) is NaN."""
        out = np.full((n, self.width), np.nan)
        for name, start, size in self.outputs:
            if name in values:
                out[:, start:start + size] = np.asarray(values[name], dtype=np.float64).reshape(n, -1)[:, :size]
        return out

    def missing(self, values: Mapping[str, object]) -> list[str]:
        return [name for name in self.names if name not in values]

    def columns(self, names) -> np.ndarray:
        """A (width,) mask of the columns that belong to the outputs `names`."""
        mask = np.zeros(self.width, dtype=bool)
        for name, start, size in self.outputs:
            if name in names:
                mask[start:start + size] = True
        return mask

    def of_column(self, column: int) -> str:
        for name, start, size in self.outputs:
            if start <= column < start + size:
                return name
        raise IndexError(column)


def discarded(values: Mapping[str, object], n: int) -> np.ndarray:
    """The (n,) discard mask from a stage's outputs (all False where the stage has none)."""
    if "discard" not in values:
        return np.zeros(n, dtype=bool)
    return np.broadcast_to(np.asarray(values["discard"]).reshape(n, -1)[:, 0].astype(bool), (n,)).copy()


def zero_value(t: Type, role: str, n: int):
    """An input of type `t` that holds zeros (False for bools): what a reference is given for an
    input that no longer affects its outputs."""
    if t.is_texture:
        return np.zeros((1, 1, 4))
    if t.is_array:
        return [zero_value(t.element, role, n) for _ in range(t.length)]
    if t.is_struct:
        return {f: zero_value(ft, role, n) for f, ft in t.fields}
    dtype = bool if t.is_bool else np.int64 if t.is_int else np.float64
    return np.zeros((n, t.size) if role in PER_SAMPLE else t.shape, dtype=dtype)


def constant_value(t: Type, value):
    """A scene's [constants] value as the interpreter takes the uniform it fixes."""
    if t.is_numeric:
        dtype = bool if t.is_bool else np.int64 if t.is_int else np.float64
        return np.asarray(value, dtype=dtype).reshape(t.shape)
    return value


def _number(x) -> str:
    if isinstance(x, (bool, np.bool_)):
        return "true" if x else "false"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return f"{float(x):.9g}"


def show_value(value, i: int | None = None, n: int = 0) -> str:
    """One input's value as text: sample i of a per-sample input (i None: a uniform), arrays as
    [a, b], structs as {field=value}, vectors as (x, y)."""
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k}={show_value(v, i, n)}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(show_value(v, i, n) for v in value) + "]"
    arr = np.asarray(value)
    if i is not None:
        arr = arr.reshape(n, -1)[i]
    flat = arr.reshape(-1)
    return _number(flat[0]) if flat.size == 1 else "(" + ", ".join(_number(x) for x in flat) + ")"


def is_float_input(value) -> bool:
    """A float array: what rounding to a lower precision, or moving by a rounding, applies to."""
    return isinstance(value, np.ndarray) and value.dtype.kind == "f" or isinstance(value, float)


def map_floats(value, fn):
    """`value` with fn applied to every float array in it (ints, bools and the structure kept)."""
    if isinstance(value, Mapping):
        return {k: map_floats(v, fn) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [map_floats(v, fn) for v in value]
    arr = np.asarray(value)
    return fn(arr.astype(np.float64)) if arr.dtype.kind == "f" else value


def float_leaves(value) -> list[np.ndarray]:
    """Every float array in `value`, depth first."""
    if isinstance(value, Mapping):
        return [x for v in value.values() for x in float_leaves(v)]
    if isinstance(value, (list, tuple)):
        return [x for v in value for x in float_leaves(v)]
    arr = np.asarray(value)
    return [arr.astype(np.float64)] if arr.dtype.kind == "f" else []
