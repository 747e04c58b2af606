"""Speed of the env and the agent, as ratios measured side by side in one run.

    python -m benchmarks.speed env [--quick] [--epochs N] [--rounds N] [--drives v1 v0] [--timesteps S ...] [--out DIR]
    python -m benchmarks.speed agent [--quick] [--threads N [N ...]] [--passes N] [--out DIR]
    python -m benchmarks.speed vector [--quick] [--epochs N] [--rounds N] [--robots N ...] [--out DIR]
    python -m benchmarks.speed ab [--against REV] [--quick] [--rounds N] [--out DIR]
    python -m benchmarks.speed all [--quick]

``env``: epochs per second of RobotinoBox-v1 and -v0, their real-time factor (simulated seconds per wall
second), and the ratio to the bare physics of the same model: the same number of ``mj_step`` calls
(``mj_step(nstep=...)`` per epoch, no sensors read) and the same through ``mujoco.rollout``, in the
same process, interleaved in rounds so that machine noise hits all three alike; medians are reported.
Each version is compared with the bare physics of its own model (v1: the Euler integrator and its servo).

``vector``: the native vector env against N single envs stepped in turn, PPO on the SB3 bridge against
DummyVecEnv (``benchmarks.speed_vector``).

``ab``: this code against another git revision, side by side in one run: env step, vector env at
N = 8, twin lockstep (``benchmarks.speed_ab``).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core, as in the targets; before numpy loads

import argparse
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

from benchmarks.common import library_versions, write_json


@dataclass
class EnvSpeedArgs:
    epochs: int = 2000
    rounds: int = 5
    timesteps: tuple[float, ...] = (0.002, 0.005)
    drives: tuple[str, ...] = ("v1", "v0")
    seed: int = 0


def _time_env(env, actions: np.ndarray) -> float:
    t = time.perf_counter()
    for a in actions:
        env.step(int(a))
    return time.perf_counter() - t


def _time_bare_step(model, data, ctrl: np.ndarray, frame_skip: int) -> float:
    t = time.perf_counter()
    for c in ctrl:
        data.ctrl[:] = c
        mujoco.mj_step(model, data, nstep=frame_skip)
    return time.perf_counter() - t


def _time_bare_rollout(model, data, ctrl: np.ndarray, frame_skip: int) -> float:
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros((1, mujoco.mj_stateSize(model, spec)))
    runner = rollout.Rollout(nthread=0)
    control = np.zeros((1, frame_skip, model.nu))
    t = time.perf_counter()
    for c in ctrl:
        mujoco.mj_getState(model, data, state[0], spec)
        control[:] = c
        runner.rollout([model], [data], state, control, nstep=frame_skip)
    return time.perf_counter() - t


def env_speed(args: EnvSpeedArgs) -> dict:
    from robotino_env import RobotinoBoxEnv

    rows = []
    for drive, timestep in [(d, t) for d in args.drives for t in args.timesteps]:
        env = RobotinoBoxEnv(timestep=timestep, drive=drive)
        env.reset(seed=args.seed)
        actions = np.random.default_rng(args.seed).integers(4, size=args.epochs)
        ctrl = env.physics.action_setpoints[actions]
        bare = mujoco.MjData(env.model)
        mujoco.mj_copyData(bare, env.model, env.data)
        times = {"env": [], "mj_step": [], "rollout": []}
        _time_env(env, actions[:50])  # warm up
        for _ in range(args.rounds):
            times["env"].append(_time_env(env, actions))
            times["mj_step"].append(_time_bare_step(env.model, bare, ctrl, env.frame_skip))
            times["rollout"].append(_time_bare_rollout(env.model, bare, ctrl, env.frame_skip))
        med = {k: float(np.median(v)) for k, v in times.items()}
        eps = args.epochs / med["env"]
        rows.append(
            {
                "env": f"RobotinoBox-{drive}",
                "timestep": timestep,
                "physics_steps_per_epoch": env.frame_skip,
                "env_epochs_per_s": eps,
                "real_time_factor": eps * env.dt,
                "bare_mj_step_epochs_per_s": args.epochs / med["mj_step"],
                "bare_rollout_epochs_per_s": args.epochs / med["rollout"],
                "ratio_to_mj_step": med["mj_step"] / med["env"],
                "ratio_to_rollout": med["rollout"] / med["env"],
                "physics_steps_per_s_in_env": eps * env.frame_skip,
            }
        )
        env.close()
    return {"benchmark": "env_speed", "config": vars(args), "results": rows, "versions": library_versions()}


def _print_env(result: dict) -> None:
    print("RobotinoBox speed (one core, medians of interleaved rounds)")
    print(f"{'env':>15} {'timestep':>9} {'epochs/s':>9} {'RTF':>7} {'bare mj_step':>13} {'bare rollout':>13} {'ratio step':>11} {'ratio rollout':>14}")
    for r in result["results"]:
        print(
            f"{r['env']:>15} {r['timestep']:>9.3f} {r['env_epochs_per_s']:>9.1f} {r['real_time_factor']:>7.1f} "
            f"{r['bare_mj_step_epochs_per_s']:>13.1f} {r['bare_rollout_epochs_per_s']:>13.1f} "
            f"{r['ratio_to_mj_step']:>11.3f} {r['ratio_to_rollout']:>14.3f}"
        )


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["ab"]:  # its own options (benchmarks.speed_ab)
        from benchmarks import speed_ab

        return speed_ab.main(argv[1:], prog="python -m benchmarks.speed ab")
    parser = argparse.ArgumentParser(prog="python -m benchmarks.speed", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("target", choices=["env", "agent", "vector", "ab", "all"],
                        help="what to time (ab: python -m benchmarks.speed ab --help)")
    parser.add_argument("--quick", action="store_true", help="a smoke run (on a 2-core x86_64: env 7 s, vector 15 s, agent 18 s)")
    parser.add_argument("--out", type=Path, default=Path("results/speed"), help="folder for the JSON results")
    parser.add_argument("--threads", type=int, nargs="+", default=[1],
                        help="agent: ESMCAgent.threads to time at every memory size (default: 1)")
    parser.add_argument("--passes", type=int, default=1,
                        help="agent: passes over the same trajectory; each step keeps its fastest (default: 1)")
    d = EnvSpeedArgs()
    parser.add_argument("--epochs", type=int, help=f"env: epochs per round (default {d.epochs}; quick 100)")
    parser.add_argument("--rounds", type=int, help=f"env: interleaved rounds, medians reported (default {d.rounds}; "
                                                   "quick 2)")
    parser.add_argument("--drives", nargs="+", choices=["v4", "v3", "v2", "v1", "v0"], help="env: the versions (default: v1 v0)")
    parser.add_argument("--timesteps", nargs="+", type=float, metavar="S",
                        help=f"env: physics timesteps in s (default: {' '.join(f'{t:g}' for t in d.timesteps)})")
    parser.add_argument("--robots", type=int, nargs="+", help="vector: numbers of robots (default: 1 2 4 8 16)")
    args = parser.parse_args(argv)
    for name in ("epochs", "rounds", "threads", "passes", "robots"):
        value = getattr(args, name)
        if value is not None and min(value if isinstance(value, list) else [value]) < 1:
            parser.error(f"--{name} must be at least 1")
    if args.target in ("env", "all"):
        env_args = EnvSpeedArgs(epochs=100, rounds=2) if args.quick else EnvSpeedArgs()
        given = {k: getattr(args, k) for k in ("epochs", "rounds", "drives", "timesteps") if getattr(args, k) is not None}
        env_args = replace(env_args, **{k: tuple(v) if isinstance(v, list) else v for k, v in given.items()})
        result = env_speed(env_args)
        _print_env(result)
        print("wrote", write_json(args.out / "env.json", result))
    if args.target in ("vector", "all"):
        from benchmarks import speed_vector

        v = speed_vector.VectorSpeedArgs(epochs=10, rounds=1, robots=(1, 8), ppo_steps=256,
                                         ppo_rounds=1) if args.quick else speed_vector.VectorSpeedArgs()
        given = {k: getattr(args, k) for k in ("epochs", "rounds", "robots") if getattr(args, k) is not None}
        v = replace(v, **{k: tuple(x) if isinstance(x, list) else x for k, x in given.items()})
        result = speed_vector.vector_speed(v)
        speed_vector.print_vector(result)
        print("wrote", write_json(args.out / "vector.json", result))
    if args.target in ("agent", "all"):
        from benchmarks import speed_agent

        speed_agent.main((["--quick"] if args.quick else []) + ["--out", str(args.out), "--passes", str(args.passes),
                          "--threads"] + [str(n) for n in args.threads])


if __name__ == "__main__":
    main()
