"""Argument checks shared by the env and its drive presets: one rule for what a number is."""

from __future__ import annotations

import math
from numbers import Real
from typing import Any

import numpy as np


def as_number(value: Any) -> float | None:
    """The real number ``value`` means, or None if it is not one (bools and strings are not).

    A numpy scalar means the number it prints: ``np.float32(0.005)`` is 0.005, not the
    0.004999999888 that ``float()`` makes of its binary value, so that a timestep, a set-point or
    a constant given in float32 selects the same simulation as the Python float would. A float64
    or an integer prints exactly, so it is its own value.
    """
    if isinstance(value, (bool, np.bool_, str, bytes)) or not isinstance(value, Real):
        return None
    if isinstance(value, np.floating) and value.dtype.itemsize < 8:
        return float(str(value))  # shortest repr that round-trips in its own precision
    return float(value)


def check_real(
    name: str, value: Any, low: float, high: float, unit: str, low_open: bool = False, why: str = "",
    owner: str = "",
) -> float:
    """``value`` as a float if it is a real number in its range; else TypeError / ValueError saying what is allowed.

    :param low_open: the range excludes ``low``.
    :param why: appended to a ValueError (where the bound comes from).
    :param owner: prefix of the name in messages, such as ``"Drive."``.
    """
    allowed = f"in {'(' if low_open else '['}{low:g}, {high:g}] {unit}" if math.isfinite(high) else (
        f"finite and {'> ' if low_open else '>= '}{low:g} {unit}"
    )
    v = as_number(value)
    if v is None:
        raise TypeError(
            f"{owner}{name} must be a real number {allowed}, got {value!r} of type {type(value).__name__}"
        )
    if not (math.isfinite(v) and (v > low if low_open else v >= low) and v <= high):
        raise ValueError(f"{owner}{name} must be {allowed}, got {value!r}{why}")
    return v
