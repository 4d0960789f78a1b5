"""Typed access to TOML tables: every error is a `ScenarioError` naming the file and dotted field."""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from trajsim.errors import ScenarioError, one_line
from trajsim.strict_numbers import described, first_non_number

T = TypeVar("T")


def refuse_huge_integers(path: Path, value: Any, field: str = "") -> None:
    """Refuse a TOML integer no float can hold (`1` and 400 zeros), wherever it is in the document.

    TOML integers are unbounded and every number trajsim uses becomes a float somewhere (a
    planner's option in its factory, a plant value in numpy), where such an integer raised
    OverflowError: refused once here, naming the field, the whole document is safe. Arrays of
    tables are named by index (`planners[0].duration`), arrays of numbers by their key.
    """
    if isinstance(value, Mapping):
        for key, item in value.items():
            refuse_huge_integers(path, item, f"{field}.{key}" if field else str(key))
    elif isinstance(value, list):
        tables = any(isinstance(item, Mapping) for item in value)
        for i, item in enumerate(value):
            refuse_huge_integers(path, item, f"{field}[{i}]" if tables else field)
    elif isinstance(value, int) and not isinstance(value, bool) and abs(value) > _FLOAT_MAX:
        why = f"is an integer too large for a float ({len(str(abs(value)))} digits)"
        raise ScenarioError(str(path), one_line(field) or None, why)


_FLOAT_MAX = int(sys.float_info.max)


class TableReader:
    """Typed access to one TOML table, raising `ScenarioError` with the dotted field name."""

    def __init__(self, path: Path, table: Mapping[str, Any], prefix: str) -> None:
        self.path, self.table, self.prefix = path, table, prefix

    def err(self, key: str | None, message: str) -> ScenarioError:
        name = f"{self.prefix}.{key}" if self.prefix and key else (key or self.prefix or None)
        return ScenarioError(str(self.path), one_line(name) if name else None, message)

    def only(self, allowed: tuple[str, ...] | Mapping[str, Any]) -> None:
        for key in self.table:
            if key not in allowed:
                raise self.err(key, f"unknown key; known: {', '.join(allowed)}")

    def has(self, key: str) -> bool:
        return key in self.table

    def str(self, key: str, default: str | None = None, choices: tuple[str, ...] = ()) -> str:
        if key not in self.table:
            if default is None:
                raise self.err(key, "is required")
            return default
        value = self.table[key]
        if not isinstance(value, str):
            raise self.err(key, f"must be a string, got {value!r}")
        if choices and value not in choices:
            raise self.err(key, f"must be one of {', '.join(choices)}, got {value!r}")
        return value

    def label(self, key: str, default: str) -> str:
        """A name shown in tables, recordings and messages: a string on one line without control
        characters (a newline splits a table row; an escape code repaints the user's terminal)."""
        value = self.str(key, default)
        bad = next((c for c in value if not c.isprintable()), None)
        if bad is not None:
            raise self.err(key, f"must be printable text on one line, got {bad!r} in {one_line(repr(value))}")
        return value

    def number(
        self, key: str, default: float | None = None, *, positive: bool = False, nonnegative: bool = False
    ) -> float:
        if key not in self.table:
            if default is None:
                raise self.err(key, "is required")
            return default
        value = self.table[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.err(key, f"must be a number, got {value!r}")
        try:
            value = float(value)
        except OverflowError:  # TOML integers are unbounded; floats are not
            raise self.err(key, "is too large for a float") from None
        if not math.isfinite(value):
            raise self.err(key, f"must be finite, got {value}")
        if positive and value <= 0:
            raise self.err(key, f"must be positive, got {value}")
        if nonnegative and value < 0:
            raise self.err(key, f"must not be negative, got {value}")
        return value

    def boolean(self, key: str, default: bool) -> bool:
        value = self.table.get(key, default)
        if not isinstance(value, bool):
            raise self.err(key, f"must be true or false, got {value!r}")
        return value

    def table_of(self, key: str) -> TableReader:
        value = self.table.get(key, {})
        if not isinstance(value, Mapping):
            raise self.err(key, f"must be a table, got {value!r}")
        return TableReader(self.path, value, f"{self.prefix}.{key}" if self.prefix else key)

    def array(self, key: str, ndim: int, *, required: bool = False) -> np.ndarray | None:
        if key not in self.table:
            if required:
                raise self.err(key, "is required")
            return None
        return as_array(self.table[key], ndim, lambda m, at="": self.err(key + at, m))

    def scalar_or_list(self, key: str, default: float, *, nonnegative: bool = True):
        if key not in self.table:
            return default
        value = self.table[key]
        if isinstance(value, list):
            arr = as_array(value, 1, lambda m, at="": self.err(key + at, m))
            if nonnegative and np.any(arr < 0):
                raise self.err(key, f"must not be negative, got {arr.tolist()}")
            return tuple(float(v) for v in arr)
        return self.number(key, nonnegative=nonnegative)


def _ragged_row(value: Any, ndim: int) -> str:
    """For a list of lists whose rows differ in length: which row first, against the first row's length."""
    if ndim != 2 or not isinstance(value, list) or not value:
        return ""
    if not all(isinstance(row, list) for row in value):
        return ""
    n = len(value[0])
    for i, row in enumerate(value):
        if len(row) != n:
            return f": row {i} has {len(row)} numbers, row 0 has {n}"
    return ""


def as_array(value: Any, ndim: int, err: Callable[..., ScenarioError]) -> np.ndarray:
    """A finite float array of `ndim` dimensions from TOML lists, else `err(message)`, or
    `err(message, at)` naming the element (`at` = "[1]") that is not a number: a string or a
    boolean, which numpy would convert (docs/scenarios.md: a number is never either)."""
    found = first_non_number(value)
    if found is not None:
        raise err(f"must be a number, got {described(found[1])}", found[0])
    try:
        arr = np.asarray(value, dtype=float)
    except OverflowError:  # an integer beyond float range (TOML integers are unbounded)
        raise err("has a number too large for a float") from None
    except (TypeError, ValueError):
        kind = "a list" if ndim == 1 else "a list of equal-length lists"
        raise err(f"must be {kind} of numbers{_ragged_row(value, ndim)}") from None
    if isinstance(value, bool) or arr.ndim != ndim:
        shape = "a list of numbers" if ndim == 1 else "a list of equal-length lists of numbers"
        raise err(f"must be {shape}{_ragged_row(value, ndim)}")
    if not np.all(np.isfinite(arr)):
        raise err("must be finite (no nan or inf)")
    return arr


_NAMED = re.compile(r"`(?P<field>[A-Za-z_][\w\[\]]*)` (?P<rest>.+)", re.DOTALL)


def built(r: TableReader, cls: Callable[..., T], **values: Any) -> T:
    """`cls(**values)`, a value object that checks itself, its `ValueError` turned into the one
    line naming the file and the field: a message "`name` says why" names `<table>.name`.

    So a check lives in the value object (`ControllerConfig`, ...) only, not again here.
    """
    try:
        return cls(**values)
    except ValueError as exc:
        text = str(exc)
        named = _NAMED.fullmatch(text)
        if named is None:
            raise r.err(None, text) from None
        raise r.err(named["field"], named["rest"]) from None
