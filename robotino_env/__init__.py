"""RobotinoBox: the Festo Robotino of Maye & Engel in its box, as a Gymnasium env.

Importing the package registers ``RobotinoBox-v0`` to ``RobotinoBox-v4`` (idempotent), so both
``gym.make("RobotinoBox-v4")`` after ``import robotino_env`` and ``gym.make("robotino_env:RobotinoBox-v4")``
work.

- ``RobotinoBox-v4`` (the default): v3's drive refit with each floor's own speed shortfall and a
  torque limit of 1.3 N m, so that gray's starts come within 10 ms of the recorded ones (v3: 33 ms) and
  the table's motors fall as far short of their set-points; one preset per recorded floor
  (``gym.make("RobotinoBox-v4", surface="gray")``; "brown" by default).
- ``RobotinoBox-v3``: v2's identified drive refit with each floor's own loss at a turning wheel, so
  that a slow motor draws and lags as the recorded ones do; one preset per recorded floor. The paper's
  figures ran on it too (``assets/data/paper-v3``); kept so that their numbers reproduce.
- ``RobotinoBox-v2``: the drive identified on a real Robotino's recordings, one preset per recorded
  floor: a dead time, the floor's rolling resistance and slip, currents set by the floor rather than
  the speed. The published comparison, paper figures and weighting study ran on it; kept so that
  their numbers reproduce.
- ``RobotinoBox-v1``: the shape of the real Robotino's drive, set-points ramped over
  0.3 s into each wheel's proportional velocity servo, a speed-dependent no-load current; constants
  chosen so that the figures converge in the timestep, not identified on a robot; its currents are
  2-5x off a real Robotino's and grow with speed, where the robot's are set by the floor. Kept so
  that its published numbers reproduce.
- ``RobotinoBox-v0``: the drive of the first release, kept so that published numbers reproduce.
- ``RobotinoReal-v1``: the same task on a real Robotino over its REST API (``robotino_env.real``), or on
  its twin, ``python -m robotino_env.twin`` (``robotino_env.twin``); the channels, spaces and utility of
  all three come from ``robotino_env.robot``.
"""

from __future__ import annotations

import gymnasium as gym

from robotino_env.drive import DRIVES, Drive
from robotino_env.robotino_box import ACTION_NAMES, CHANNEL_NAMES, RobotinoBoxEnv, RobotinoBoxState, SimulationError

__all__ = ["ACTION_NAMES", "CHANNEL_NAMES", "DRIVES", "Drive", "RobotinoBoxEnv", "RobotinoBoxState", "SimulationError",
           "ENV_ID", "ENV_IDS"]
__version__ = "0.5.0"

#: The env id benchmarks and examples use by default.
ENV_ID = "RobotinoBox-v4"
#: Every registered version, oldest first.
ENV_IDS = ("RobotinoBox-v0", "RobotinoBox-v1", "RobotinoBox-v2", "RobotinoBox-v3", "RobotinoBox-v4")

for _version in ("v0", "v1", "v2", "v3", "v4"):
    if f"RobotinoBox-{_version}" not in gym.registry:
        gym.register(
            id=f"RobotinoBox-{_version}",
            entry_point="robotino_env.robotino_box:RobotinoBoxEnv",
            # gym.make_vec(id, num_envs=N): N robots in one native VectorEnv (robotino_env.vector)
            vector_entry_point="robotino_env.vector:RobotinoBoxVectorEnv",
            max_episode_steps=9600,  # the paper's 80 minutes of 0.5 s epochs
            kwargs={"drive": _version},
        )

# The same task on a real Robotino (or its REST twin, ``python -m robotino_env.twin``): wall-clock
# epochs over HTTP, so not reproducible from a seed.
if "RobotinoReal-v1" not in gym.registry:
    gym.register(
        id="RobotinoReal-v1",
        entry_point="robotino_env.real:RobotinoRealEnv",
        max_episode_steps=9600,
        nondeterministic=True,
    )
