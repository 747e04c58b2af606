"""Features: each observation channel scaled to [0, 1], from the Box bounds or from running min/max.

The memory keeps the raw observations (as float32) and the scale enters the distances as a weight per
channel, ``inv_range = 1 / (high - low)``. For a fixed range this is the same as storing scaled
features; for a running range it stays right when the range widens (the stored features do not go
stale). Pearson correlations do not change under this scaling, so they are computed on raw values.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from . import compiled

#: A bound at or beyond this magnitude counts as unbounded (some envs write float32's max for "no bound").
UNBOUNDED = 1e30


class FeatureScaler:
    """Checks observations and scales their channels to [0, 1].

    Channels whose Box bounds are both finite are scaled by those bounds (fixed). Channels with an
    infinite bound (or one of magnitude >= 1e30) are scaled by the running min/max of the observations
    passed to :meth:`update` (the agent's learning steps; frozen in ``predict``).

    :param space: the env's observation space; any shape, flattened in C order.
    :param names: one name per channel, for error messages.
    """

    def __init__(self, space: spaces.Box, names: tuple[str, ...]) -> None:
        self.shape = tuple(space.shape)
        self.size = int(np.prod(self.shape, dtype=np.int64))
        self.names = names
        low = np.asarray(space.low, dtype=np.float64).reshape(-1)
        high = np.asarray(space.high, dtype=np.float64).reshape(-1)
        self.bounded = np.isfinite(low) & np.isfinite(high) & (np.abs(low) < UNBOUNDED) & (np.abs(high) < UNBOUNDED)
        self._all_bounded = bool(self.bounded.all())
        self.low = np.where(self.bounded, low, np.inf)  # running min for unbounded channels
        self.high = np.where(self.bounded, high, -np.inf)  # running max
        self._space_low, self._space_high = low, high
        big = np.finfo(np.float64).max  # for unbounded channels: catches only +-inf (and nan, always)
        self._check_low = np.where(self.bounded, low, -big)
        self._check_high = np.where(self.bounded, high, big)
        self._refresh()

    @property
    def scaling(self) -> str:
        """:return: ``"bounds"``, ``"running"`` or ``"mixed"``: how the channels are scaled."""
        if self.bounded.all():
            return "bounds"
        return "running" if not self.bounded.any() else "mixed"

    def check(self, obs: object) -> np.ndarray:
        """Validate one observation.

        :param obs: array-like of the observation space's shape (or its flat size).
        :return: the observation as a flat float64 array.
        :raises ValueError: on a wrong shape, NaN or infinity, or a value outside a finite bound.
        """
        x = np.asarray(obs, dtype=np.float64)
        if x.shape != self.shape and x.shape != (self.size,):
            raise ValueError(
                f"observation has shape {x.shape}, expected {self.shape} (the env's observation_space.shape)"
            )
        x = x.reshape(-1)
        if compiled.within(x, self._check_low, self._check_high) if compiled.AVAILABLE else \
                ((x >= self._check_low) & (x <= self._check_high)).all():
            return x
        bad = ~np.isfinite(x)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"observation channel {i} ({self.names[i]!r}) is {float(x[i])}; observations must be finite")
        out = self.bounded & ((x < self._space_low) | (x > self._space_high))
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise ValueError(
                f"observation channel {i} ({self.names[i]!r}) = {float(x[i])!r} is outside the observation space "
                f"[{float(self._space_low[i])!r}, {float(self._space_high[i])!r}]"
            )
        return x

    def update(self, x: np.ndarray) -> None:
        """Widen the running range of the unbounded channels to include ``x`` (a checked observation).

        :param x: flat observation from :meth:`check`.
        """
        if self._all_bounded:
            return
        ub = ~self.bounded
        lo, hi = self.low[ub], self.high[ub]
        xu = x[ub]
        if (xu < lo).any() or (xu > hi).any():
            self.low[ub] = np.minimum(lo, xu)
            self.high[ub] = np.maximum(hi, xu)
            self._refresh()

    def transform(self, x: np.ndarray) -> np.ndarray:
        """Scale a flat observation to features (in [0, 1] inside the known range).

        :param x: flat observation.
        :return: ``(x - low) * inv_range``; 0 for channels without a range yet.
        """
        low = np.where(np.isfinite(self.low), self.low, 0.0)
        return (np.asarray(x, dtype=np.float64) - low) * self.inv_range

    def _refresh(self) -> None:
        rng = self.high - self.low
        ok = np.isfinite(rng) & (rng > 0)
        self.inv_range = np.where(ok, 1.0 / np.where(ok, rng, 1.0), 0.0)

    def state(self) -> dict[str, np.ndarray]:
        """:return: the running range as arrays (for saving)."""
        return {"low": self.low.copy(), "high": self.high.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore the running range saved by :meth:`state`.

        :param state: dict with ``low`` and ``high``.
        """
        self.low = np.array(state["low"], dtype=np.float64)
        self.high = np.array(state["high"], dtype=np.float64)
        self._refresh()
