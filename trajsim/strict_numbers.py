"""Find the value that is not a number in what a user gave for numbers, and say what it is.

`np.asarray(value, dtype=float)` converts the string "2" to 2.0 and True to 1.0, so a scenario's
`times = ["0", "2"]` or `trajsim.plan(..., times=["0", True])` would plan as if numbers had been
written. docs/scenarios.md's rule is that a number is a TOML integer or float, never a string
or a boolean; every list of numbers a user gives is walked here before numpy converts it.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from trajsim.errors import one_line


def is_number(value: Any) -> bool:
    """A real number: a Python or numpy integer or float, not a boolean (which Python calls an int)."""
    real = isinstance(value, int | float | np.integer | np.floating)
    return real and not isinstance(value, bool | np.bool_)


def first_non_number(value: Any) -> tuple[str, Any] | None:
    """The index (``"[1][0]"``) and the value of the first leaf of nested lists, tuples or arrays
    that is not a number (`is_number`); None when every leaf is one, or `value` is not a sequence
    (a scalar is the caller's shape check, a ragged list numpy's)."""
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "iuf":  # numeric arrays hold numbers only
            return None
        if value.ndim == 0:
            return None if is_number(value.item()) else ("", value.item())
        value = list(value)
    if not isinstance(value, list | tuple):
        return None
    for i, item in enumerate(value):
        if isinstance(item, list | tuple | np.ndarray):
            found = first_non_number(item)
            if found is not None:
                return f"[{i}]{found[0]}", found[1]
        elif not is_number(item):
            return f"[{i}]", item
    return None


def described(value: Any) -> str:
    """What `value` is, in TOML's words (a scenario's and the API's messages alike):
    ``the string "2"``, ``the boolean true``, ``a table {...}``, else its repr."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"the string {one_line(json.dumps(value, ensure_ascii=False))}"
    if isinstance(value, dict):
        return f"a table {one_line(repr(value))}"
    return one_line(repr(value))
