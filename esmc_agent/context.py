"""The sensorimotor context: the last H + 1 movement-observation pairs of the current episode."""

from __future__ import annotations

import math

import numpy as np


class Context:
    """The current context [m(t) o(t), ..., m(t-h) o(t-h)] and the acting state that goes with it.

    An env reset clears it (:meth:`reset`); the memory is never cleared.

    :param n_obs: S, channels per observation.
    :param history: H, the largest history length.
    :param n_moves: size of the movement repertoire (for sequence codes).
    """

    def __init__(self, n_obs: int, history: int, n_moves: int) -> None:
        self.S, self.H, self.base = n_obs, history, n_moves + 1
        self.obs = np.zeros((history + 1) * n_obs, np.float32)
        self.reset()

    def reset(self) -> None:
        """Forget the context, the plan and the records awaiting completion (a new episode)."""
        self.obs[:] = 0.0
        self.moves: list[int] = []  # m(t), m(t-1), ...
        self.codes: list[int] = []  # code of (m(t), ..., m(t-h)) for h = 0 .. L-1
        self.plan: list[int] = []  # movements of the plan still to execute
        self.u = math.nan  # u(t), nan when unknown
        self.pending: int | None = None  # movement chosen by act(), not yet observed
        self.prev: tuple[int, int, list[int]] | None = None  # (m(t), column, codes) of step t's record
        self.prev2: tuple[int, int] | None = None  # (m(t-1), column) of step t-1's record

    @property
    def length(self) -> int:
        """:return: L, the number of movement-observation pairs in the context (0 .. H + 1)."""
        return len(self.moves)

    def push(self, move: int, obs: np.ndarray) -> None:
        """Add m(t + 1) o(t + 1); the oldest pair falls out beyond H + 1.

        :param move: the movement executed. :param obs: the observation it produced, flat float32.
        """
        self.obs[self.S :] = self.obs[: -self.S].copy()
        self.obs[: self.S] = obs
        self.push_move(move)

    def push_move(self, move: int) -> None:
        """The movement part of :meth:`push` (the sequence codes and movements; ``obs`` unchanged).

        :param move: the movement executed.
        """
        self.codes = [move + 1] + [move + 1 + self.base * c for c in self.codes[: self.H]]
        self.moves = [move] + self.moves[: self.H]

    def state(self) -> dict:
        """:return: the context as JSON-able data (obs as a list of floats)."""
        return {"obs": self.obs.tolist(), "moves": self.moves, "codes": self.codes, "plan": self.plan,
                "u": None if math.isnan(self.u) else self.u, "pending": self.pending,
                "prev": self.prev, "prev2": self.prev2}

    def set_state(self, state: dict) -> None:
        """:param state: data saved by :meth:`state`."""
        self.obs[:] = np.array(state["obs"], np.float32)
        self.moves, self.codes, self.plan = list(state["moves"]), list(state["codes"]), list(state["plan"])
        self.u = math.nan if state["u"] is None else float(state["u"])
        self.pending = state["pending"]
        self.prev = None if state["prev"] is None else (state["prev"][0], state["prev"][1], list(state["prev"][2]))
        self.prev2 = None if state["prev2"] is None else tuple(state["prev2"])
