"""The per-step log: fixed columns and the env's numeric info terms, in growing numpy arrays."""

from __future__ import annotations

import numbers

import numpy as np

from ._grow import ensure_capacity
from .acting import BRANCHES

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


class StepLog:
    """One row per learning step, and the observation of the step (``obs``, shape (n, S)). Info values that are numbers become columns named by their key; a dict
    of numbers (e.g. ``info["utility_terms"]``) gives ``"utility_terms.<key>"``; rows without a value hold nan.
    """

    def __init__(self, n_obs: int) -> None:
        self.n = 0
        self._cols = {name: np.zeros(0, dtype) for name, dtype in COLUMNS.items()}
        self._obs = np.zeros((0, n_obs), np.float32)
        self._info: dict[str, np.ndarray] = {}

    def append(self, obs: np.ndarray, info: dict, **row: float) -> None:
        """Add one step.

        :param obs: the observation the step produced (flat).
        :param info: the env's info dict of the step.
        :param row: a value for every fixed column.
        """
        i = self.n
        if i == self._cols["action"].shape[0]:
            self._cols = {name: ensure_capacity(a, i + 1) for name, a in self._cols.items()}
            self._obs = ensure_capacity(self._obs, i + 1, axis=0)
            self._info = {name: ensure_capacity(a, i + 1, fill=np.nan) for name, a in self._info.items()}
        self._obs[i] = obs
        for name, value in row.items():
            self._cols[name][i] = value
        for key, value in info.items():
            if isinstance(value, dict):
                for sub, v in value.items():
                    self._put(f"{key}.{sub}", v, i)
            else:
                self._put(key, value, i)
        self.n = i + 1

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
            col = self._info[name] = np.full(self._cols["action"].shape[0], np.nan)
        col[i] = float(value)  # type: ignore[arg-type]

    def as_arrays(self) -> dict[str, np.ndarray]:
        """:return: a copy of every column, ``obs`` (n, S), and ``branch_name`` (strings from :data:`BRANCHES`)."""
        out = {name: a[: self.n].copy() for name, a in self._cols.items()}
        out["obs"] = self._obs[: self.n].copy()
        out["branch_name"] = np.array(BRANCHES)[out["branch"]]
        out.update({name: a[: self.n].copy() for name, a in self._info.items()})
        return out

    def __len__(self) -> int:
        return self.n

    def state(self) -> tuple[dict[str, np.ndarray], list[str]]:
        """:return: (arrays, info column names) for saving."""
        arrays = {f"log/{name}": a[: self.n] for name, a in self._cols.items()}
        arrays["log_obs"] = self._obs[: self.n]
        arrays.update({f"log_info/{i}": a[: self.n] for i, a in enumerate(self._info.values())})
        return arrays, list(self._info)

    def set_state(self, arrays: dict[str, np.ndarray], info_names: list[str]) -> None:
        """:param arrays: as saved by :meth:`state`. :param info_names: the info columns' names."""
        self._cols = {name: np.array(arrays[f"log/{name}"], dtype) for name, dtype in COLUMNS.items()}
        self._obs = np.array(arrays["log_obs"], np.float32)
        self._info = {name: np.array(arrays[f"log_info/{i}"]) for i, name in enumerate(info_names)}
        self.n = int(self._cols["action"].shape[0])
