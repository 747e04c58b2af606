"""Make ``env_trajectories.npz``: what each RobotinoBox version did, epoch by epoch, for a fixed seed.

v0's and v1's were written with the env code of commit 7560662 (the code the published v0 figures
and the v1 runs of ``assets/data`` were made with); v2's, v3's and then v4's were added to the file with the
code that registered them, the arrays already in the file left as they were (a version the file holds
is never written again):

    python tests/data/make_env_trajectories.py tests/data/env_trajectories.npz

For each version: ``gym.make(id)``, reset with seed 3, then 120 epochs of uniformly random actions
(numpy generator seed 11), noise on. Stored per version: the actions, the observations (reset's
first), the rewards, the four utility terms and the pose after each epoch. The test
``tests/test_box_env.py::test_published_trajectories_reproduce`` compares the env with them.
"""

import sys

import gymnasium as gym
import numpy as np

import robotino_env  # noqa: F401  (registers the ids)

EPOCHS, ENV_SEED, ACTION_SEED = 120, 3, 11
TERMS = ("bumper", "motor_avg", "motor_inc", "accel")


def trajectory(env_id: str) -> dict[str, np.ndarray]:
    env = gym.make(env_id)
    obs, _ = env.reset(seed=ENV_SEED)
    actions = np.random.default_rng(ACTION_SEED).integers(4, size=EPOCHS)
    observations, rewards, terms, poses = [obs], [], [], []
    for a in actions:
        obs, r, _, _, info = env.step(int(a))
        observations.append(obs)
        rewards.append(r)
        terms.append([info["utility_terms"][k] for k in TERMS])
        poses.append([info["x_position"], info["y_position"], info["yaw"]])
    env.close()
    return {"actions": actions, "observations": np.array(observations), "rewards": np.array(rewards),
            "utility_terms": np.array(terms), "poses": np.array(poses)}


if __name__ == "__main__":
    from pathlib import Path

    path = Path(sys.argv[1])
    out = dict(np.load(path)) if path.exists() else {}
    for env_id in robotino_env.ENV_IDS:
        if f"{env_id}/actions" in out:
            continue
        print("adding", env_id)
        for key, value in trajectory(env_id).items():
            out[f"{env_id}/{key}"] = value
    np.savez_compressed(sys.argv[1], **out)
    print("wrote", sys.argv[1])
