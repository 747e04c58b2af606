"""The per-step log: fixed columns and the env's numeric info terms, in growing numpy arrays."""

from __future__ import annotations

import numbers
from typing import NamedTuple

import numpy as np

from ._grow import ensure_capacity
from .config import BRANCHES

#: fixed columns and their dtypes
COLUMNS: dict[str, type] = {
    "action": np.int64,  # the env action executed at this step
    "reward": np.float64,  # the env reward
    "utility": np.float64,  # u(t) (the reward, or utility_fn(reward, info))
    "branch": np.int8,  # index into BRANCHES
    "n_similar": np.int32,  # similar eSMCs of the context the action was chosen in, summed over h
    "max_distance": np.float64,  # their largest distance (nan without any)
    "value": np.float64,  # value of the best plan (nan without predictions)
    "p_execute": np.float64,  # its execution probability clip(value / T + 1, 0, 1)
    "plan_history": np.int8,  # history length that predicted the executed plan's first movement, -1 if none
    "terminated": np.bool_,
    "truncated": np.bool_,
}




class Row(NamedTuple):
    """One step's values of the fixed columns (:data:`COLUMNS`, in that order)."""

    action: int
    reward: float
    utility: float
    branch: int
    n_similar: int
    max_distance: float
    value: float
    p_execute: float
    plan_history: int
    terminated: bool
    truncated: bool


_FIXED = {name: dtype for name, dtype in COLUMNS.items() if name != "action"}  # the columns kept in float64

#: fixed rows buffered in a list before they are written into the arrays (a tuple per step is cheaper
#: than a row of numpy writes)
FLUSH = 256


class StepLog:
    """One row per learning step, and the observation of the step (``obs``, shape (n, S)). Info values that
    are numbers become columns named by their key; a dict of numbers (e.g. ``info["utility_terms"]``) gives
    ``"utility_terms.<key>"``; rows without a value hold nan.
    """

    def __init__(self, n_obs: int) -> None:
        self.n = 0
        self._action = np.zeros(0, np.int64)  # the env action (any int64, so not in _fixed)
        self._fixed = np.zeros((0, len(COLUMNS) - 1))  # the other fixed columns as float64 (exact there)
        self._pending: list[tuple] = []  # the last rows, not yet in _fixed
        self._obs = np.zeros((0, n_obs), np.float32)
        self._info: dict[str, np.ndarray] = {}
        self._names: dict[tuple, str] = {}  # (key, sub, their types) -> "key.sub"

    def append(self, obs: np.ndarray, info: dict, row: Row) -> None:
        """Add one step: its observation, the env's info dict, and its values of the fixed columns.

        :param obs: the observation the step produced (flat).
        :param info: the env's info dict of the step.
        :param row: the fixed columns' values (:class:`Row`).
        """
        i = self.n
        if i == self._obs.shape[0]:
            self._obs = ensure_capacity(self._obs, i + 1, axis=0)
            self._action = ensure_capacity(self._action, i + 1)
            self._info = {name: ensure_capacity(a, i + 1, fill=np.nan) for name, a in self._info.items()}
        self._obs[i] = obs
        self._action[i] = row[0]
        for key, v in info.items():
            if isinstance(v, dict):
                names = self._names
                for sub, w in v.items():
                    name = names.get((key, sub, type(key), type(sub)))  # 1 and True are equal keys
                    if name is None:
                        name = names[key, sub, type(key), type(sub)] = f"{key}.{sub}"
                    self._put(name, w, i)
            else:
                self._put(key, v, i)
        self.n = i + 1
        pending = self._pending
        pending.append(row[1:])
        if len(pending) == FLUSH:
            self._flush()

    def _flush(self) -> None:
        """Write the buffered rows (the last ``len(_pending)``) into the fixed columns."""
        if self._pending:
            start = self.n - len(self._pending)
            self._fixed = ensure_capacity(self._fixed, self.n, axis=0)
            self._fixed[start : self.n] = self._pending
            self._pending = []

    def _put(self, name: str, value: object, i: int) -> None:
        if type(value) is float:  # the common case, without the abstract-class check
            col = self._info.get(name)
            if col is not None:
                col[i] = value
                return
        if not isinstance(value, (numbers.Number, np.number, np.bool_)):
            return
        col = self._info.get(name)
        if col is None:
            col = self._info[name] = np.full(self._obs.shape[0], np.nan)
        col[i] = float(value)  # type: ignore[arg-type]

    def _columns(self) -> dict[str, np.ndarray]:
        """:return: the fixed columns of rows 0 .. n - 1, each in its dtype (new arrays)."""
        self._flush()
        out = {"action": self._action[: self.n].copy()}
        out.update({name: self._fixed[: self.n, j].astype(dtype) for j, (name, dtype) in enumerate(_FIXED.items())})
        return out

    def as_arrays(self) -> dict[str, np.ndarray]:
        """:return: a copy of every column, ``obs`` (n, S), and ``branch_name`` (strings from :data:`BRANCHES`)."""
        out = self._columns()
        out["obs"] = self._obs[: self.n].copy()
        out["branch_name"] = np.array(BRANCHES)[out["branch"]]
        out.update({name: a[: self.n].copy() for name, a in self._info.items()})
        return out

    def __len__(self) -> int:
        return self.n

    def state(self) -> dict:
        """:return: the log as plain data (copies): ``columns`` (the fixed columns by name), ``obs``, and the
        info columns as ``info_names`` with ``info`` (two lists, so that any key stays as it was)."""
        return {"columns": self._columns(), "obs": self._obs[: self.n].copy(), "info_names": list(self._info),
                "info": [a[: self.n].copy() for a in self._info.values()]}

    def set_state(self, state: dict) -> None:
        """:param state: data saved by :meth:`state`."""
        columns = state["columns"]
        self._action = np.array(columns["action"], np.int64)
        self._fixed = np.stack([np.asarray(columns[name], np.float64) for name in _FIXED], axis=1).reshape(
            self._action.size, len(_FIXED))
        self._pending = []
        self._obs = np.array(state["obs"], np.float32)
        self._info = {name: np.array(a) for name, a in zip(state["info_names"], state["info"])}
        self.n = int(self._action.size)
