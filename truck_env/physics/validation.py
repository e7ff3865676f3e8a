"""The one validator of real numbers and its siblings for ints and bools.

Every number of every parameter set, config and option is checked by :func:`_check_range`
(or, for ints and bools, :func:`check_int` / :func:`check_bool`): an error names
``owner.name`` as the caller wrote it, the value and the allowed range.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np


def _label(owner: str, name: str) -> str:
    return f"{owner}.{name}" if owner else name


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    return f"{'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"


def _check_range(owner: str, name: str, value: Any, lo: float, hi: float,
                 lo_open: bool = False, hi_open: bool = False) -> float:
    """The one validator of a real parameter: an int or float (numpy's too), not a bool, a
    string or a complex number, finite and in the range; returns it as a float.

    ``TypeError`` for a value that is not a real number, ``ValueError`` for one outside the
    range; both name ``owner.name`` (or ``name`` for an empty owner), the value and the
    allowed range.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{_label(owner, name)} must be a real number (int or float, not "
                        f"bool or str), got {value!r} of type {type(value).__name__}; allowed "
                        f"range {_interval(lo, hi, lo_open, hi_open)}")
    v = float(value)
    ok = math.isfinite(v)
    if ok:
        ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        raise ValueError(f"{_label(owner, name)} = {value!r} is outside the allowed range "
                         f"{_interval(lo, hi, lo_open, hi_open)}")
    return v


check_real = _check_range
"""Public name of :func:`_check_range` for the other packages (baselines, experiments)."""


def _set_range(obj: Any, name: str, lo: float, hi: float, lo_open: bool = False,
               hi_open: bool = False) -> float:
    """Validate the field ``name`` of a frozen dataclass and store it as a float."""
    v = _check_range(type(obj).__name__, name, getattr(obj, name), lo, hi, lo_open, hi_open)
    object.__setattr__(obj, name, v)
    return v


def check_int(owner: str, name: str, value: Any, lo: int, hi: int) -> int:
    """An int (numpy's too, not a bool) in [lo, hi]; TypeError / ValueError naming it."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise TypeError(f"{_label(owner, name)} must be an int (not bool), got {value!r} of "
                        f"type {type(value).__name__}; allowed range [{lo}, {hi}]")
    if not lo <= int(value) <= hi:
        raise ValueError(f"{_label(owner, name)} = {value!r} is outside the allowed range "
                         f"[{lo}, {hi}]")
    return int(value)


def check_bool(owner: str, name: str, value: Any) -> bool:
    """A bool (numpy's too); anything else, 0 and 1 included, raises TypeError naming it."""
    if not isinstance(value, bool | np.bool_):
        raise TypeError(f"{_label(owner, name)} must be True or False, got {value!r} of type "
                        f"{type(value).__name__}")
    return bool(value)


__all__ = ["_check_range", "_set_range", "check_bool", "check_int", "check_real"]
