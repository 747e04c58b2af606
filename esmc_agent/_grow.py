"""Growing numpy arrays: amortised doubling of a capacity axis, so appends cost O(1) on average."""

from __future__ import annotations

import numpy as np


def ensure_capacity(arr: np.ndarray, needed: int, axis: int = -1, fill: object = 0) -> np.ndarray:
    """Return ``arr``, or a copy at least twice as long along ``axis`` that holds ``needed`` entries.

    :param arr: array with a capacity axis; its contents are kept in front.
    :param needed: number of entries along ``axis`` that must fit.
    :param axis: the capacity axis.
    :param fill: value of the new entries.
    :return: ``arr`` itself when it is large enough, else the larger copy.
    """
    axis = axis % arr.ndim
    cap = arr.shape[axis]
    if needed <= cap:
        return arr
    shape = list(arr.shape)
    shape[axis] = max(needed, 2 * cap, 16)
    out = np.full(shape, fill, dtype=arr.dtype)
    index = [slice(None)] * arr.ndim
    index[axis] = slice(0, cap)
    out[tuple(index)] = arr
    return out
