"""RobotinoBox-v0: the Festo Robotino of Maye & Engel in its box, as a Gymnasium env.

Importing the package registers ``RobotinoBox-v0`` (idempotent), so both
``gym.make("RobotinoBox-v0")`` after ``import robotino_env`` and
``gym.make("robotino_env:RobotinoBox-v0")`` work.
"""

from __future__ import annotations

import gymnasium as gym

from robotino_env.robotino_box import ACTION_NAMES, CHANNEL_NAMES, RobotinoBoxEnv, SimulationError

__all__ = ["ACTION_NAMES", "CHANNEL_NAMES", "RobotinoBoxEnv", "SimulationError", "ENV_ID"]
__version__ = "0.1.0"

ENV_ID = "RobotinoBox-v0"

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="robotino_env.robotino_box:RobotinoBoxEnv",
        max_episode_steps=9600,  # the paper's 80 minutes of 0.5 s epochs
    )
