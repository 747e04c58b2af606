"""The compiled path (numba): a step's prediction and a step's record, each one call, split by stage.

Modules, one stage each:
- :mod:`~esmc_agent.compiled.records`: the typed records the calls take (tuples of arrays);
- :mod:`~esmc_agent.compiled.windows`: correlation window updates and the distance weights from |r|;
- :mod:`~esmc_agent.compiled.sums`: the weighted distance sums of the scans;
- :mod:`~esmc_agent.compiled.topk`: the k nearest with the tie rule (the most recent first);
- :mod:`~esmc_agent.compiled.scan`: step 1, the k nearest per history length, and the branches;
- :mod:`~esmc_agent.compiled.chain`: step 2, the chained contexts' matches;
- :mod:`~esmc_agent.compiled.predict`: the whole prediction (:func:`predict_step`) and the plan values;
- :mod:`~esmc_agent.compiled.record`: a learning step's writes (:func:`record_step`) and the bounds check.

It computes what :mod:`esmc_agent.reference` computes, bit for bit in every test (they are compared
call by call); step 2 sums the shared part and the one-step part of a chained distance separately,
so float32 rounding could differ from the reference in the last bit, and then this path is
authoritative: the published figures come from it. Scans run over
chunks of columns, row by row, so that the columns of a chunk are independent, vectorised sums, and
over the ranges of a block's sorted copy (:mod:`~esmc_agent.layout`) where the matching columns are
contiguous. ``AVAILABLE`` is False without numba or with ``ESMC_AGENT_NUMBA=0``.
"""

from ._jit import AVAILABLE, CHUNK, CORRELATION, EUCLIDEAN, EXACT, METRIC_CODES, max_threads
from .predict import predict_step, predict_step_parallel
from .record import record_step, within

__all__ = ["AVAILABLE", "CHUNK", "CORRELATION", "EUCLIDEAN", "EXACT", "METRIC_CODES", "max_threads",
           "predict_step", "predict_step_parallel", "record_step", "within"]
