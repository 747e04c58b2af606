"""A block's records sorted by next movement and movement sequence: every bucket is a few ranges of columns.

In a :class:`~esmc_agent.memory.Block` the columns are in time order, so the bucket of a sequence
(m(t), ..., m(t-h)) is scattered over the block and a scan reads (nearly) every cache line of every
row it needs. :class:`SortedBlock` is the planner's copy of a block's *final* records (completed,
and with m(t+2) where it will ever have one) with the columns ordered by (codes[0], ..., codes[H]):
the bucket of each sequence at each history length is then one range, found by binary search, and a
scan reads each row only over its bucket's range (about 2.5 times less memory traffic for H = 3 and
four movements). Each column keeps its block column (``orig``), which is its time order for ties.

The copy is rebuilt when the records added since (the *tail*, scanned in the block itself) exceed
``max(MIN_TAIL, covered // TAIL_FRACTION)``; below ``MIN_TAIL`` records there is no copy at all. The
memory stays the only state: the copy is derived from it (not saved) and rebuilt if the block was
replaced. It costs a second copy of the block's observations.
"""

from __future__ import annotations

import numpy as np

from .memory import Block

#: tail length below which the block is scanned as it is
MIN_TAIL = 256
#: the copy is rebuilt once the tail exceeds 1 / TAIL_FRACTION of the covered records
TAIL_FRACTION = 16


class SortedBlock:
    """The sorted copy of one block's final records (empty until the block has ``MIN_TAIL`` of them).

    :param n_obs: S, channels per observation. :param history: H, the largest history length.
    """

    def __init__(self, n_obs: int, history: int) -> None:
        self.S, self.H = n_obs, history
        self._clear()

    def _clear(self) -> None:
        S, history = self.S, self.H
        self.X = np.zeros(((history + 2) * S, 0), np.float32)  # o(t+1), o(t), ..., o(t-H), as the block
        self.codes = np.zeros((history + 1, 0), np.int64)
        self.orig = np.zeros(0, np.int64)  # the block column of each column
        self.m1 = np.zeros(0, np.int32)
        self.m2 = np.zeros(0, np.int32)
        self._last_t = -1  # t of the last covered block column (to notice a replaced block)

    def arrays(self) -> tuple:
        """:return: the copy as the compiled calls take it
            (:data:`~esmc_agent.compiled.records.SortedCopy`: X, codes, orig, m1, m2)."""
        return self.X, self.codes, self.orig, self.m1, self.m2

    @property
    def covered(self) -> int:
        """:return: the block columns 0 .. covered - 1 held here (the tail is the rest)."""
        return int(self.orig.size)

    def stale(self, block: Block) -> bool:
        """:param block: the block. :return: whether :meth:`refresh` would change the copy now (rebuild
            it, or start over for a replaced block)."""
        n = self.covered
        return self._replaced(block) or block.n - n > max(MIN_TAIL, n // TAIL_FRACTION)

    def _replaced(self, block: Block) -> bool:
        """:return: whether the copy holds records the block no longer has (it was loaded or filled anew)."""
        n = self.covered
        return bool(n) and (block.n < n or int(block.t[n - 1]) != self._last_t)

    def refresh(self, block: Block, t_final: int) -> None:
        """Rebuild the copy if the tail has grown too long (or the block is not the one copied).

        :param block: the block. :param t_final: the last step whose records are final (m(t+2) known
            or never to come): two steps before the latest recorded step.
        """
        if not self.stale(block):
            return
        if self._replaced(block):  # start over
            self._clear()
            if block.n <= MIN_TAIL:
                return
        final = int(np.searchsorted(block.t[: block.n], t_final, side="right"))
        # by m(t+1), then codes[0], codes[1], ...; stable, so time order within equal keys
        order = np.lexsort(tuple(block.codes[::-1, :final]) + (block.m1[:final],))
        self.X = np.ascontiguousarray(block.X[:, order])
        self.codes = np.ascontiguousarray(block.codes[:, order])
        self.orig = order.astype(np.int64)
        self.m1 = block.m1[order]
        self.m2 = block.m2[order]
        self._last_t = int(block.t[final - 1]) if final else -1
