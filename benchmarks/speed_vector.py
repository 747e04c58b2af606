"""Speed of the native vector env, as ratios measured side by side in one run.

    python -m benchmarks.speed vector [--quick] [--epochs N] [--rounds N] [--robots 1 2 4 8 16] [--out DIR]

- epochs/s (robot-epochs: N per vector step) of ``RobotinoBoxVectorEnv`` with N robots on 1 and 2
  threads, against N single ``RobotinoBoxEnv`` stepped one after the other (the loop of
  ``SyncVectorEnv``, without its wrappers) and against ``SyncVectorEnv`` of ``gym.make`` envs (what
  ``gym.make_vec`` gives with ``vectorization_mode="sync"``); interleaved in rounds, medians reported;
- PPO (the zoo's hyperparameters, 8 envs) learning steps/s on ``SB3VecEnv`` over the vector env with
  2 threads against ``DummyVecEnv`` of single envs (SB3's own vectorisation), torch on one thread, in
  alternating rounds;
- the machine's own ceiling for the 2-thread figure: N single envs stepped in one process against
  the same N split over two processes at once (N/2 each, no Python threads, no shared GIL), both in
  spawned processes started from a barrier; what two cores give this physics here, so the vector env's
  2-thread ratio can be read against it (``ceiling`` in the JSON);

A single env against another version of the code is ``python -m benchmarks.speed ab`` (``benchmarks.speed_ab``).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from benchmarks.common import library_versions


@dataclass
class VectorSpeedArgs:
    epochs: int = 100
    rounds: int = 3
    robots: tuple[int, ...] = (1, 2, 4, 8, 16)
    threads: tuple[int, ...] = (1, 2)
    ppo_steps: int = 2048
    ppo_rounds: int = 2
    seed: int = 0
    ceiling: bool = True


def _ceiling_child(n: int, epochs: int, seed: int, barrier, out) -> None:
    """n single envs stepped in turn for ``epochs`` epochs after a barrier; puts the wall seconds."""
    from robotino_env import RobotinoBoxEnv

    envs = [RobotinoBoxEnv(drive="v1") for _ in range(n)]
    for i, env in enumerate(envs):
        env.reset(seed=seed + i)
    actions = np.random.default_rng(seed).integers(4, size=(epochs + 5, n))
    for a in actions[:5]:  # warm up
        for env, ai in zip(envs, a):
            env.step(int(ai))
    barrier.wait()
    t = time.perf_counter()
    for a in actions[5:]:
        for env, ai in zip(envs, a):
            env.step(int(ai))
    out.put(time.perf_counter() - t)


def ceiling(n: int, epochs: int, rounds: int, seed: int = 0) -> dict:
    """Robot-epochs/s of n single envs in one process, and of the same n split over two processes
    running at once (n // 2 and n - n // 2), alternating in ``rounds``; medians and their ratio."""
    import multiprocessing as mp

    if n < 2:
        raise ValueError(f"the ceiling needs at least 2 robots to split over two processes, got {n}")
    ctx = mp.get_context("spawn")
    walls: dict[str, list[float]] = {"one_process": [], "two_processes": []}
    for _ in range(rounds):
        for name, split in (("one_process", (n,)), ("two_processes", (n // 2, n - n // 2))):
            barrier, out = ctx.Barrier(len(split)), ctx.Queue()
            procs = [ctx.Process(target=_ceiling_child, args=(k, epochs, seed, barrier, out)) for k in split]
            for p in procs:
                p.start()
            times = [out.get() for _ in procs]
            for p in procs:
                p.join()
            walls[name].append(max(times))  # the pair is done when both are
    med = {k: float(np.median(v)) for k, v in walls.items()}
    return {"robots": n, "epochs": epochs, **{f"{k}_epochs_per_s": n * epochs / s for k, s in med.items()},
            "two_over_one": med["one_process"] / med["two_processes"]}  # fmt: skip


def _time(fn, *a, cpu: list | None = None) -> float:
    """Wall seconds of ``fn(*a)``; its process CPU seconds appended to ``cpu`` (all threads together)."""
    c, t = time.process_time(), time.perf_counter()
    fn(*a)
    wall = time.perf_counter() - t
    if cpu is not None:
        cpu.append(time.process_time() - c)
    return wall


def vector_speed(args: VectorSpeedArgs) -> dict:
    import gymnasium as gym
    import torch

    import robotino_env  # noqa: F401
    from robotino_env import RobotinoBoxEnv
    from robotino_env.vector import RobotinoBoxVectorEnv, default_threads

    torch.set_num_threads(1)
    rows = []
    for n in args.robots:
        actions = np.random.default_rng(args.seed).integers(4, size=(args.epochs, n))
        singles = [RobotinoBoxEnv(drive="v1") for _ in range(n)]
        for i, env in enumerate(singles):
            env.reset(seed=args.seed + i)
        sync = gym.vector.SyncVectorEnv([lambda: gym.make("RobotinoBox-v1")] * n)
        sync.reset(seed=args.seed)
        vecs = {t: RobotinoBoxVectorEnv(n, nthread=t, drive="v1") for t in args.threads}  # the singles' drive
        for v in vecs.values():
            v.reset(seed=args.seed)

        def run_singles(acts=actions, envs=singles):
            for a in acts:
                for env, ai in zip(envs, a):
                    env.step(int(ai))

        def run(env, acts=actions):
            for a in acts:
                env.step(a)

        times: dict[str, list[float]] = {"singles": [], "sync": [], **{f"vector_{t}": [] for t in args.threads}}
        cpu: dict[str, list[float]] = {k: [] for k in times}
        run_singles(actions[:5]), run(sync, actions[:5]), [run(v, actions[:5]) for v in vecs.values()]  # warm up
        for _ in range(args.rounds):
            times["singles"].append(_time(run_singles, cpu=cpu["singles"]))
            times["sync"].append(_time(run, sync, cpu=cpu["sync"]))
            for t, v in vecs.items():
                times[f"vector_{t}"].append(_time(run, v, cpu=cpu[f"vector_{t}"]))
        med = {k: float(np.median(v)) for k, v in times.items()}
        row = {"robots": n, **{f"{k}_epochs_per_s": n * args.epochs / s for k, s in med.items()}}
        # robot-epochs per CPU second, all threads summed: the work, less exposed to other processes' load
        row.update({f"{k}_epochs_per_cpu_s": n * args.epochs / float(np.median(v)) for k, v in cpu.items()})
        row["vector_1_cpu_over_singles"] = float(np.median(cpu["singles"]) / np.median(cpu["vector_1"])) if "vector_1" in times else None
        for t in args.threads:
            row[f"vector_{t}_over_singles"] = med["singles"] / med[f"vector_{t}"]
            row[f"vector_{t}_over_sync"] = med["sync"] / med[f"vector_{t}"]
        rows.append(row)
        print("measured", {k: round(v, 2) for k, v in row.items()}, flush=True)  # a long run shows its progress
        for v in (*vecs.values(), sync):
            v.close()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ppo = ppo_speed(args)
    print("measured", ppo, flush=True)
    top = max(args.robots)
    ceil = ceiling(top, args.epochs, args.rounds, args.seed) if args.ceiling and top >= 2 else None
    if ceil is not None:
        print("measured", ceil, flush=True)
    return {"benchmark": "vector_speed", "config": vars(args), "cores_allowed": default_threads(),
            "load_average": list(_loadavg()), "results": rows, "ppo": ppo,
            "ceiling": ceil, "versions": library_versions()}  # fmt: skip


def _loadavg() -> tuple[float, ...]:
    try:
        import os

        return os.getloadavg()
    except OSError:  # pragma: no cover
        return ()


def ppo_speed(args: VectorSpeedArgs) -> dict:
    """PPO-zoo learning steps/s: SB3VecEnv over the vector env (2 threads) against DummyVecEnv, alternating."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    from benchmarks.baselines import load_hyperparams, sb3_kwargs
    from robotino_env.sb3 import SB3VecEnv

    policy, n_envs, kw = sb3_kwargs(load_hyperparams("ppo", "zoo"))

    def bridge():
        return SB3VecEnv(gym.make_vec("RobotinoBox-v1", num_envs=n_envs, nthread=2), first_seeds=list(range(n_envs)))

    def dummy():
        return DummyVecEnv([lambda: gym.make("RobotinoBox-v1") for _ in range(n_envs)])

    times: dict[str, list[float]] = {"bridge_2_threads": [], "dummy": []}
    for r in range(args.ppo_rounds):
        for name, make in (("bridge_2_threads", bridge), ("dummy", dummy)):
            model = PPO(policy, make(), seed=args.seed, device="cpu", verbose=0, **kw)
            model.learn(n_envs * kw["n_steps"])  # warm up: the first rollout and update
            t = time.perf_counter()
            model.learn(args.ppo_steps, reset_num_timesteps=False)
            times[name].append(time.perf_counter() - t)
            model.env.close()
    med = {k: float(np.median(v)) for k, v in times.items()}
    return {"n_envs": n_envs, "steps": args.ppo_steps, **{f"{k}_steps_per_s": args.ppo_steps / s for k, s in med.items()},
            "bridge_over_dummy": med["dummy"] / med["bridge_2_threads"]}  # fmt: skip


def print_vector(result: dict) -> None:
    threads = result["config"]["threads"]
    print(f"RobotinoBox-v1, N robots: robot-epochs/s, medians of {result['config']['rounds']} interleaved rounds "
          f"(load average {', '.join(f'{x:.1f}' for x in result['load_average'])} on {result['cores_allowed']} cores)")
    head = f"{'N':>3} {'singles':>8} {'sync':>8}" + "".join(f" {f'vec {t}T':>8} {f'x{t}T':>6}" for t in threads)
    print(head + "   per CPU s: singles, vec 1T, x")
    for r in result["results"]:
        print(f"{r['robots']:>3} {r['singles_epochs_per_s']:>8.1f} {r['sync_epochs_per_s']:>8.1f}"
              + "".join(f" {r[f'vector_{t}_epochs_per_s']:>8.1f} {r[f'vector_{t}_over_singles']:>6.2f}" for t in threads)
              + (f"   {r['singles_epochs_per_cpu_s']:.1f}, {r['vector_1_epochs_per_cpu_s']:.1f}, "
                 f"x{r['vector_1_cpu_over_singles']:.2f}" if r.get("vector_1_cpu_over_singles") else ""))
    p = result["ppo"]
    print(f"PPO-zoo ({p['n_envs']} envs), learning steps/s: bridge on 2 threads {p['bridge_2_threads_steps_per_s']:.1f}, "
          f"DummyVecEnv {p['dummy_steps_per_s']:.1f}: x{p['bridge_over_dummy']:.2f}")
    c = result.get("ceiling")
    if c:
        print(f"ceiling: {c['robots']} single envs in one process {c['one_process_epochs_per_s']:.1f} robot-epochs/s, "
              f"split over two processes at once {c['two_processes_epochs_per_s']:.1f}: x{c['two_over_one']:.2f} "
              f"(what 2 cores give this physics here; read the 2-thread ratio against it)")
