"""Memory: the eSMCs of every history length 0..H, bucketed by movement sequence, as growing arrays.

One row per env step t (a *column* here: arrays are channel-major so that one scan touches each row of
numbers contiguously) holds the eSMCs of all history lengths h = 0..H recorded at t. It sits in the
block of its latest movement m(t); the bucket of a movement sequence pi = (m(t), ..., m(t-h)) is the
set of columns of block pi[0] whose level-h sequence code equals code(pi) (``codes[h]``). So a bucket
is a mask, not a Python list, and no record is a Python object.

Each column stores, for its step t:
- ``X``: o(t+1), o(t), o(t-1), ..., o(t-H) (raw observations, float32; zeros before the episode start),
- ``codes[h]``: code of (m(t), ..., m(t-h)) once the record is completed, -1 before (and for h beyond
  the episode start): only completed records are matchable;
- ``u0`` = u(t); ``m1``, ``u1`` = m(t+1), u(t+1) (the completion, one step later, with o(t+1));
- ``m2``, ``u2`` = m(t+2), u(t+2): the completion of the record that follows (-1 until it exists);
  planning reads the second prediction step of a chained context from here.
"""

from __future__ import annotations

import numpy as np

from ._grow import ensure_capacity


def sequence_code(moves: tuple[int, ...] | list[int], n_moves: int) -> int:
    """Code of a movement sequence, most recent first: sum_i (m_i + 1) * (n_moves + 1) ** i.

    Codes of different sequences (of any lengths) differ, and code((m,) + pi) = m + 1 + (n_moves + 1) * code(pi).

    :param moves: movement indices, most recent first.
    :param n_moves: size of the movement repertoire.
    :return: the code (0 for the empty sequence).
    """
    code = 0
    for m in reversed(moves):
        code = int(m) + 1 + (n_moves + 1) * code
    return code


class Block:
    """The eSMCs whose latest movement is one movement, one column per env step, in time order.

    :param n_obs: S, channels per observation.
    :param history: H, the largest history length.
    """

    FIELDS = ("X", "codes", "m1", "u1", "m2", "u2", "u0", "t")

    def __init__(self, n_obs: int, history: int) -> None:
        self.S, self.H = n_obs, history
        self.n = 0
        self.X = np.zeros(((history + 2) * n_obs, 0), np.float32)
        self.codes = np.full((history + 1, 0), -1, np.int64)
        self.m1 = np.full(0, -1, np.int32)
        self.m2 = np.full(0, -1, np.int32)
        self.u1 = np.zeros(0)
        self.u2 = np.zeros(0)
        self.u0 = np.zeros(0)
        self.t = np.zeros(0, np.int64)

    def append(self, context: np.ndarray, u: float, t: int) -> int:
        """Add the (not yet completed) record of step t.

        :param context: o(t), ..., o(t-H), shape ((H + 1) * S,), zeros before the episode start.
        :param u: u(t).
        :param t: global step index.
        :return: the record's column.
        """
        col = self.reserve()
        self.write(col, context, u, t)
        return col

    def write(self, col: int, context: np.ndarray, u: float, t: int) -> None:
        """Write the (not yet completed) record of step t into a reserved column.

        :param col: the column (from :meth:`reserve`). :param context: o(t), ..., o(t-H).
        :param u: u(t). :param t: global step index.
        """
        self.X[: self.S, col] = 0.0
        self.X[self.S :, col] = context
        self.u0[col] = u
        self.t[col] = t

    def reserve(self) -> int:
        """Make room for one more record (growing the arrays by doubling) and count it.

        :return: its column (still to be written).
        """
        col = self.n
        if col == self.X.shape[1]:
            self.X = ensure_capacity(self.X, col + 1)
            self.codes = ensure_capacity(self.codes, col + 1, fill=-1)
            for name in ("m1", "m2"):
                setattr(self, name, ensure_capacity(getattr(self, name), col + 1, fill=-1))
            for name in ("u1", "u2", "u0", "t"):
                setattr(self, name, ensure_capacity(getattr(self, name), col + 1))
        self.n = col + 1
        return col

    def arrays(self) -> tuple:
        """:return: the block as the compiled calls take it
            (:data:`~esmc_agent.compiled.records.BlockArrays`: X, codes, m1, m2, u0, u1, u2, n)."""
        return self.X, self.codes, self.m1, self.m2, self.u0, self.u1, self.u2, self.n

    def context(self, cols: np.ndarray | int) -> np.ndarray:
        """:param cols: columns. :return: their contexts o(t), ..., o(t-H), shape ((H + 1) * S, len(cols))."""
        return self.X[self.S :, cols]

    def state(self) -> dict[str, np.ndarray]:
        """:return: the used part of every field (for saving)."""
        return {name: getattr(self, name)[..., : self.n].copy() for name in self.FIELDS}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """:param state: fields saved by :meth:`state`."""
        for name in self.FIELDS:
            setattr(self, name, np.array(state[name], dtype=getattr(self, name).dtype))
        self.n = int(self.t.shape[0])


class Memory:
    """All stored eSMCs: one :class:`Block` per movement.

    :param n_moves: size of the movement repertoire.
    :param n_obs: S, channels per observation.
    :param history: H, the largest history length.
    """

    def __init__(self, n_moves: int, n_obs: int, history: int) -> None:
        self.n_moves, self.S, self.H = n_moves, n_obs, history
        self.blocks = [Block(n_obs, history) for _ in range(n_moves)]
        #: completed records per history length h (the memory size of the paper)
        self.sizes = np.zeros(history + 1, np.int64)
        #: sum and count of u over all recorded steps (for predict's utility estimate)
        self.u_sum, self.u_count = 0.0, 0

    def add(self, move: int, context: np.ndarray, u: float, t: int) -> int:
        """Record the eSMCs of step t, all history lengths at once (matchable after :meth:`complete`).

        :param move: m(t).
        :param context: o(t), ..., o(t-H) flat, zeros before the episode start.
        :param u: u(t).
        :param t: global step index.
        :return: the column in block ``move``.
        """
        col = self.reserve(move, u)
        self.blocks[move].write(col, context, u, t)
        return col

    def reserve(self, move: int, u: float) -> int:
        """Count step t's records (u(t) in the utility sum) and make room for them in block ``move``; the
        column is then written by :meth:`Block.write` (or the compiled :func:`esmc_agent.compiled.record_step`).

        :param move: m(t). :param u: u(t).
        :return: the column in block ``move``.
        """
        self.u_sum += u
        self.u_count += 1
        return self.blocks[move].reserve()

    def complete(self, move: int, col: int, codes: list[int], obs: np.ndarray, next_move: int, u: float) -> None:
        """Complete the record of step t with m(t+1), o(t+1) and u(t+1).

        :param move: m(t), the record's block.
        :param col: the record's column.
        :param codes: codes of (m(t), ..., m(t-h)) for h = 0 .. L-1 (L = steps of context it has).
        :param obs: o(t+1), flat.
        :param next_move: m(t+1).
        :param u: u(t+1).
        """
        b = self.blocks[move]
        b.X[: self.S, col] = obs
        b.m1[col] = next_move
        b.u1[col] = u
        b.codes[: len(codes), col] = codes
        self.sizes[: len(codes)] += 1

    def complete_second(self, move: int, col: int, next_next_move: int, u: float) -> None:
        """Note m(t+2), u(t+2) in the record of step t (its successor record has been completed).

        :param move: m(t). :param col: the column. :param next_next_move: m(t+2). :param u: u(t+2).
        """
        b = self.blocks[move]
        b.m2[col] = next_next_move
        b.u2[col] = u

    def state(self) -> dict:
        """:return: the memory as plain data (copies): ``sizes``, ``u_sum``, ``u_count`` and one dict of arrays
        per block (:meth:`Block.state`)."""
        return {"sizes": self.sizes.copy(), "u_sum": float(self.u_sum), "u_count": int(self.u_count),
                "blocks": [b.state() for b in self.blocks]}

    def set_state(self, state: dict) -> None:
        """:param state: data saved by :meth:`state` (for this memory's movements, channels and H)."""
        if len(state["blocks"]) != self.n_moves:
            raise ValueError(f"a memory of {len(state['blocks'])} movement blocks for {self.n_moves} movements")
        self.sizes = np.array(state["sizes"], np.int64)
        self.u_sum, self.u_count = float(state["u_sum"]), int(state["u_count"])
        for block, b in zip(self.blocks, state["blocks"]):
            block.set_state(b)

    def all_blocks(self) -> tuple:
        """:return: every block's X, level-0 codes, m1, u1 and used columns, each a tuple by movement
            (:data:`~esmc_agent.compiled.records.AllBlocks`)."""
        blocks = self.blocks
        return (tuple([b.X for b in blocks]), tuple([b.codes[0] for b in blocks]), tuple([b.m1 for b in blocks]),
                tuple([b.u1 for b in blocks]), tuple([b.n for b in blocks]))

    def completions(self, move: int, prev: tuple | None, prev2: tuple | None) -> tuple[tuple, tuple]:
        """The records a step completes, as :func:`esmc_agent.compiled.record_step` takes them.

        :param move: m(t+1), the block of the new record (stands in where there is no record to complete).
        :param prev: (m(t), column, codes) of the previous step's record, or None.
        :param prev2: (m(t-1), column) of the record before it, or None.
        :return: (:data:`~esmc_agent.compiled.records.Completion`,
            :data:`~esmc_agent.compiled.records.SecondCompletion`); column -1 where there is none.
        """
        pb, pcol, pcodes = (self.blocks[prev[0]], prev[1], prev[2]) if prev is not None else (self.blocks[move], -1, [])
        ppb, ppcol = (self.blocks[prev2[0]], prev2[1]) if prev2 is not None else (self.blocks[move], -1)
        return (pb.X, pb.m1, pb.u1, pb.codes, pcol, np.array(pcodes, np.int64), self.sizes), (ppb.m2, ppb.u2, ppcol)

    @property
    def total(self) -> int:
        """:return: completed eSMCs summed over history lengths."""
        return int(self.sizes.sum())
