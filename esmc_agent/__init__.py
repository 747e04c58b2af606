"""esmc_agent: the eSMC controller of Maye & Engel, for any Gymnasium env with Discrete actions and Box observations.

Modules, one idea each: :mod:`~esmc_agent.features` (scaling to [0, 1]), :mod:`~esmc_agent.memory`
(the stored eSMCs), :mod:`~esmc_agent.correlations` (sliding sensor-utility correlations),
:mod:`~esmc_agent.matching` (the three metrics, k nearest), :mod:`~esmc_agent.planning` (forward
chaining to T = 2), :mod:`~esmc_agent.acting` (the four branches), :mod:`~esmc_agent.utility` (u(t) from the
env's reward), :mod:`~esmc_agent.agent` (the API; :mod:`~esmc_agent.persistence` writes its state);
for speed, :mod:`~esmc_agent.kernels` (the per-step loops compiled with numba, where it is installed)
and :mod:`~esmc_agent.layout` (each block's records sorted by movement sequence, for those kernels).
"""

from ._version import __version__
from .agent import ESMCAgent, EvalState
from .config import BRANCHES, EXPLORATIONS, METRICS, ESMCConfig
from .utility import UTILITIES

__all__ = ["BRANCHES", "EXPLORATIONS", "METRICS", "UTILITIES", "ESMCAgent", "ESMCConfig", "EvalState", "__version__"]
