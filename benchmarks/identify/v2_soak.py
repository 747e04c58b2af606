"""Soak RobotinoBox-v2 (or v3, v4): many random epochs on every floor, counting refusals and non-finite values.

    python -m benchmarks.identify.v2_soak                       # 1e5 epochs on each of the 4 floors
    python -m benchmarks.identify.v2_soak --epochs 2000 --surfaces table
    python -m benchmarks.identify.v2_soak --drive v4              # v4's floors, into results/identify/v4_soak.json

Each floor's preset in the default box, sensor noise on, uniformly random actions; an episode is the
registered 9,600 epochs, then a reset to a seeded random pose. A ``SimulationError`` is counted and
followed by a reset; an observation or reward that is not finite is counted too. The JSON written
to ``--out`` after every ``--every`` epochs holds how far each floor got, so a cut-short soak still
says what it covered.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from benchmarks.common import library_versions
from benchmarks.identify.v2_checks import add_floor_arguments, out_path
from robotino_env import RobotinoBoxEnv, SimulationError

EPISODE = 9600


def soak(surface: str, epochs: int, seed: int, report=None, every: int = 5000, drive: str = "v2") -> dict:
    """``epochs`` random epochs on ``surface`` of ``drive``'s presets: counts of refusals and non-finite values."""
    env = RobotinoBoxEnv(drive=drive, surface=surface)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    out = {"surface": surface, "epochs": 0, "refusals": 0, "non_finite": 0, "episodes": 1, "first_problem": None,
           "seconds": 0.0}
    t0, in_episode = time.time(), 0
    for k in range(epochs):
        try:
            obs, reward, *_ = env.step(int(rng.integers(4)))
            if not (np.isfinite(obs).all() and np.isfinite(reward)):
                out["non_finite"] += 1
                out["first_problem"] = out["first_problem"] or f"non-finite at epoch {k}"
        except SimulationError as e:
            out["refusals"] += 1
            out["first_problem"] = out["first_problem"] or f"epoch {k}: {e}"
            in_episode = EPISODE
        in_episode += 1
        out["epochs"] = k + 1
        if in_episode >= EPISODE:
            env.reset(seed=int(rng.integers(2**31)))
            in_episode, out["episodes"] = 0, out["episodes"] + 1
        if report is not None and (k + 1) % every == 0:
            out["seconds"] = time.time() - t0
            report(out)
    out["seconds"] = time.time() - t0
    env.close()
    return out


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(prog="python -m benchmarks.identify.v2_soak", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_floor_arguments(p, "soak")
    p.add_argument("--epochs", type=int, default=100_000, help="random epochs per floor (default 100000)")
    p.add_argument("--seed", type=int, default=0, help="seed of the actions and the resets (default 0)")
    p.add_argument("--every", type=int, default=5000, help="write the progress every this many epochs")
    a = p.parse_args(argv)
    a.out = out_path(a, "soak")
    config = {"surfaces": a.surfaces, "epochs": a.epochs, "seed": a.seed}
    if a.drive != "v2":  # v2's committed record has no drive key
        config["drive"] = a.drive
    result = {"config": config, "floors": {},
              "versions": library_versions()}
    a.out.parent.mkdir(parents=True, exist_ok=True)

    def write(row: dict) -> None:
        result["floors"][row["surface"]] = dict(row)
        result["load_average"] = list(os.getloadavg())
        a.out.write_text(json.dumps(result, indent=1))

    for s in a.surfaces:
        write(soak(s, a.epochs, a.seed, report=write, every=a.every, drive=a.drive))
        print(json.dumps(result["floors"][s]), flush=True)
    return result


if __name__ == "__main__":
    main()
