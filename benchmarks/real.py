"""The eSMC on a real Robotino (or its REST twin), in runs that survive a crash or a dropped network.

    python -m benchmarks.real --host 192.168.0.1 --minutes 80 --out runs/robot1
    python -m benchmarks.real --resume runs/robot1
    python -m benchmarks.real --host 127.0.0.1 --port 8080 --currents sim --minutes 20 --out runs/twin
    python -m benchmarks.real --sim --minutes 20 --out runs/box          # RobotinoBox-v1, same files
    python -m benchmarks.real speed                                       # the twin's speed targets
    python -m benchmarks.real summary runs/twin runs/box                  # collision rate per 5 minutes

A run's folder holds ``config.json`` (the arguments, library versions), ``epochs.csv`` (one row
per epoch, appended and flushed as it happens: epoch, wall time, action, reward, utility, branch,
n_similar, the utility terms and the observed channels, the paper runs' per-epoch CSV),
``agent.zip`` and ``checkpoint.json`` (the agent, memory included, every ``--checkpoint-every``
epochs and at the end). ``--resume DIR`` loads the last checkpoint and continues: the rows written
after it (the epochs whose memory was lost in the crash) are moved to
``epochs.after-checkpoint-<N>.csv`` and the run goes on from epoch N, with a fresh ``reset()`` of the
robot (a robot cannot be put back; against a twin with seed ``seed + 1000 * resumes``) and a new
context (the memory, correlations and generators are the checkpoint's). A progress line shows the
minutes, collisions and the battery voltage. No extra dependency: the HTTP client is the standard
library's.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from benchmarks.common import atomic_write, library_versions, write_json

EPOCHS_PER_MIN = 120  # 0.5 s epochs
FIXED = ("epoch", "wall_s", "action", "reward", "utility", "branch", "n_similar", "battery_v")
TERMS = ("bumper", "motor_avg", "motor_inc", "accel")


def make_env(cfg: dict[str, Any]) -> gym.Env:
    import robotino_env  # noqa: F401

    if cfg["sim"]:
        return gym.make("RobotinoBox-v1", max_episode_steps=10**9)
    return gym.make("RobotinoReal-v1", max_episode_steps=10**9, host=cfg["host"], port=cfg["port"],
                    time_scale=cfg["time_scale"], currents=cfg["currents"], api2_library=cfg["api2_library"])  # fmt: skip


def _columns(channels: tuple[str, ...]) -> list[str]:
    return list(FIXED) + [f"utility_terms.{t}" for t in TERMS] + list(channels)


def _row(epoch: int, wall: float, action: int, reward: float, branch: int, n_similar: int, info: dict,
         obs: np.ndarray, battery: float) -> list[str]:
    terms = info.get("utility_terms", {})
    vals = [epoch, f"{wall:.3f}", action, f"{reward:.17g}", f"{reward:.17g}", branch, n_similar,
            "" if math.isnan(battery) else f"{battery:.3f}"]  # fmt: skip
    vals += [f"{terms[t]:.17g}" if t in terms else "" for t in TERMS]
    vals += [f"{float(v):.9g}" for v in obs]
    return [str(v) for v in vals]


def _battery(env: gym.Env) -> float:
    fn = getattr(env.unwrapped, "battery_voltage", None)
    if fn is None:
        return math.nan
    v = fn()
    return math.nan if v is None else float(v)


def run(cfg: dict[str, Any], out: Path, resume: bool = False, stop_after: int | None = None,
        progress_every: int = 120, stream=sys.stdout) -> dict[str, Any]:  # fmt: skip
    """Learn for ``cfg["minutes"]``, writing every epoch's row and a checkpoint every N epochs.

    :param stop_after: stop (as a crash would: no final checkpoint) after this many epochs of this call;
        for tests of ``--resume``.
    """
    from esmc_agent import ESMCAgent

    out.mkdir(parents=True, exist_ok=True)
    csv_path, ckpt_path, agent_path = out / "epochs.csv", out / "checkpoint.json", out / "agent.zip"
    total = int(round(cfg["minutes"] * EPOCHS_PER_MIN))
    env = make_env(cfg)
    try:
        if resume:
            ckpt = json.loads(ckpt_path.read_text())
            start, resumes = int(ckpt["epochs"]), int(ckpt.get("resumes", 0)) + 1
            agent = ESMCAgent.load(str(agent_path), env=env)
            _cut_after(csv_path, start, out / f"epochs.after-checkpoint-{start}.csv")
            seed = None if cfg["seed"] is None else cfg["seed"] + 1000 * resumes
        else:
            if csv_path.exists():
                raise FileExistsError(f"{csv_path} exists: pass --resume {out} to continue that run")
            write_json(out / "config.json", {**cfg, "versions": library_versions()})
            agent = ESMCAgent(env, metric=cfg["metric"], seed=cfg["seed"])
            start, resumes, seed = 0, 0, cfg["seed"]
        channels = tuple(agent.channel_names)
        log = _tap_log(agent)
        new_file = not csv_path.exists()
        obs, _ = env.reset(seed=seed)
        agent.reset_context()
        t0, collisions, battery = time.monotonic(), _collisions(csv_path), _battery(env)
        done_here = 0
        with open(csv_path, "a", newline="") as fh:
            writer = csv.writer(fh)
            if new_file:
                writer.writerow(_columns(channels))
            for epoch in range(start, total):
                action = agent.act(obs)
                obs, reward, terminated, truncated, info = env.step(action)
                agent.observe(obs, reward, terminated, truncated, info)
                branch, n_similar = int(log.last.branch), int(log.last.n_similar)  # the row observe() logged
                if terminated or truncated:
                    obs, _ = env.reset()
                bumper = float(obs[channels.index("bumper")]) if "bumper" in channels else 0.0
                collisions += bumper > 0.5
                if (epoch + 1) % progress_every == 0:
                    battery = _battery(env)
                writer.writerow(_row(epoch, time.monotonic() - t0, int(action), float(reward), branch, n_similar,
                                     info, obs, battery))
                fh.flush()
                done_here += 1
                if (epoch + 1) % cfg["checkpoint_every"] == 0 or epoch + 1 == total:
                    atomic_write(agent_path, lambda p: agent.save(str(p)))
                    write_json(ckpt_path, {"epochs": epoch + 1, "resumes": resumes, "time": time.time()})
                if (epoch + 1) % progress_every == 0 or epoch + 1 == total:
                    rate = done_here / max(time.monotonic() - t0, 1e-9)
                    volts = "n/a" if math.isnan(battery) else f"{battery:.1f} V"
                    print(f"{(epoch + 1) / EPOCHS_PER_MIN:6.1f}/{cfg['minutes']:g} min | epoch {epoch + 1} | "
                          f"collisions {collisions} | battery {volts} | "
                          f"{rate:.1f} epochs/s", file=stream, flush=True)  # fmt: skip
                if stop_after is not None and done_here >= stop_after:
                    return {"stopped": True, "epochs": epoch + 1}
        return {"stopped": False, "epochs": total}
    finally:
        env.close()


def _tap_log(agent: Any) -> Any:
    """Give the agent a log that keeps its last row: the epoch's branch and match count for the CSV.

    Through esmc_agent's public names only (``agent.log``, ``esmc_agent.log.StepLog`` with its
    ``state``/``set_state``/``append`` and ``Row``): the agent logs each step with ``log.append``
    in ``observe``; ``agent.log.as_arrays()`` would copy the whole log every epoch. The log's
    contents, and what ``agent.save`` writes, are unchanged.
    """
    from esmc_agent.log import Row, StepLog

    class LastRowLog(StepLog):
        last: Row | None = None

        def append(self, obs: np.ndarray, info: dict, row: Row) -> None:
            super().append(obs, info, row)
            self.last = row

    log = LastRowLog(len(agent.channel_names))
    log.set_state(agent.log.state())
    agent.log = log
    return log


def _collisions(csv_path: Path) -> int:
    """Epochs that ended on the bumper among the rows already written (0 for a new run)."""
    if not csv_path.exists():
        return 0
    with open(csv_path) as fh:
        rows = list(csv.DictReader(fh))
    return sum(float(r["bumper"]) > 0.5 for r in rows)


def _cut_after(csv_path: Path, epochs: int, apart: Path) -> None:
    """Keep the header and the rows of epochs < ``epochs``; move the later ones to ``apart``."""
    if not csv_path.exists():
        return
    lines = csv_path.read_text().splitlines(keepends=True)
    header, rows = lines[0], lines[1:]
    keep = [r for r in rows if r.strip() and int(r.split(",", 1)[0]) < epochs]
    later = [r for r in rows if r.strip() and int(r.split(",", 1)[0]) >= epochs]
    if later:
        atomic_write(apart, lambda p: p.write_text(header + "".join(later)))
    atomic_write(csv_path, lambda p: p.write_text(header + "".join(keep)))


# ---------------------------------------------------------------------- speed
def _process_cpu_s(pid: int) -> float | None:
    """User + system CPU seconds of a process so far (Linux ``/proc``; None elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def _twin_process(*args: str):
    """``python -m robotino_env.twin`` as its own process (as a robot is its own computer): (proc, port)."""
    import subprocess

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen([sys.executable, "-m", "robotino_env.twin", "--port", "0", *args],
                            stdout=subprocess.PIPE, text=True, env=env)  # fmt: skip
    line = proc.stdout.readline()
    return proc, int(line.split("http://127.0.0.1:")[1].split()[0])


def _lockstep_env(port: int, reads: str):
    import inspect

    from robotino_env.real import RobotinoRealEnv

    kw = {"lockstep_reads": reads} if "lockstep_reads" in inspect.signature(RobotinoRealEnv).parameters else {}
    if reads != "advance" and not kw:
        return None  # code from before lockstep_reads existed: it read through /data/ only
    return RobotinoRealEnv("127.0.0.1", port, currents="sim", **kw)


def _gets_and_epochs(port: int, seconds: float, pid: int | None = None) -> dict[str, Any]:
    """GETs per second on one connection, then lockstep epochs per second (readings in the advance's
    answer, then through /data/), against the twin on ``port``; with ``pid``, that process's CPU."""
    from robotino_env.rest import Connection

    out: dict[str, Any] = {}
    c = Connection("127.0.0.1", port, 5.0, "speed")
    cpu0, n, t0 = None if pid is None else _process_cpu_s(pid), 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        c.request("GET", "/data/distancesensorarray")
        n += 1
    out["twin_get_per_s_one_connection"] = n / (time.perf_counter() - t0)
    if cpu0 is not None:
        out["twin_cpu_s_per_get"] = (_process_cpu_s(pid) - cpu0) / n
        # requests per second of the twin's own CPU: what one core would serve (None: below the clock tick)
        out["twin_get_per_cpu_s"] = 1.0 / out["twin_cpu_s_per_get"] if out["twin_cpu_s_per_get"] > 0 else None
    c.close()
    for reads, key in (("advance", "lockstep_epochs_per_s"), ("data", "lockstep_epochs_per_s_data_reads")):
        env = _lockstep_env(port, reads)
        if env is None:
            continue
        env.reset(seed=0)
        cpu0, n, t0 = None if pid is None else _process_cpu_s(pid), 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            env.step(n % 4)
            n += 1
        out[key] = n / (time.perf_counter() - t0)
        if cpu0 is not None:
            out[key.replace("epochs_per_s", "twin_cpu_s_per_epoch")] = (_process_cpu_s(pid) - cpu0) / n
        env.close()
    return out


def speed(port: int, seconds: float = 5.0, x10_epochs: int = 100, x1_epochs: int = 20) -> dict[str, Any]:
    """The issue's targets, measured against twins started here: lockstep (in this process, and as its
    own process), and the wall clock at time scales 1 and 10 (in this process)."""
    import robotino_env  # noqa: F401
    from robotino_env.real import RobotinoRealEnv
    from robotino_env.twin import start_twin

    res: dict[str, Any] = {"versions": library_versions(), "cpus": os.cpu_count()}
    try:
        res["loadavg"] = os.getloadavg()
    except OSError:
        pass
    srv = start_twin(port=port, clock="lockstep", seed=0)
    try:
        res.update(_gets_and_epochs(srv.port, seconds))  # the twin in this process: one GIL for both
    finally:
        srv.close()
    proc, tport = _twin_process("--clock", "lockstep", "--seed", "0")
    try:
        res["twin_process"] = _gets_and_epochs(tport, seconds, pid=proc.pid)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    for scale, epochs in ((1.0, x1_epochs), (10.0, x10_epochs)):
        srv = start_twin(port=port, clock="wall", time_scale=scale, seed=0)
        try:
            env = RobotinoRealEnv("127.0.0.1", srv.port, currents="sim", time_scale=scale)
            env.reset(seed=0)
            t0, times = time.perf_counter(), []
            for i in range(epochs):
                *_, info = env.step(i % 4)
                times.append(info["epoch_wall_s"])
            wall = time.perf_counter() - t0
            env.close()
            late = np.array(srv.sim.lateness)
            log = [e for e in srv.sim.log if e["kind"] == "omnidrive"]
            gaps = np.diff([e["time"] for e in log])
            res[f"wall_x{scale:g}"] = {
                "epochs": epochs, "wall_s": wall, "epoch_s_median": float(np.median(times)),
                "epoch_s_max": float(np.max(times)), "target_epoch_s": 0.5 / scale,
                "watchdog_stops": srv.sim.watchdog_stops,
                "max_command_gap_sim_s": float(gaps.max()) if len(gaps) else None,
                "sample_lateness_wall_s_p50_p99_max": [float(np.percentile(late, 50)), float(np.percentile(late, 99)),
                                                       float(late.max())] if len(late) else None,
            }  # fmt: skip
        finally:
            srv.close()
    try:
        res["loadavg_after"] = os.getloadavg()
    except OSError:
        pass
    return res


def summary(run_dir: str | Path, window_min: float = 5.0) -> dict[str, Any]:
    """A run's learning curve: collision rate (epochs ending on the bumper) and mean reward per window."""
    with open(Path(run_dir) / "epochs.csv") as fh:
        rows = list(csv.DictReader(fh))
    bumper = np.array([float(r["bumper"]) > 0.5 for r in rows])
    reward = np.array([float(r["reward"]) for r in rows])
    w = int(round(window_min * EPOCHS_PER_MIN))
    n = len(rows) // w
    return {
        "run": str(run_dir), "epochs": len(rows), "window_min": window_min,
        "collision_rate": [float(bumper[i * w:(i + 1) * w].mean()) for i in range(n)],
        "mean_reward": [float(reward[i * w:(i + 1) * w].mean()) for i in range(n)],
    }  # fmt: skip


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["summary"]:
        for d in argv[1:]:
            print(json.dumps(summary(d)))
        return
    if argv[:1] == ["speed"]:
        p = argparse.ArgumentParser(prog="python -m benchmarks.real speed")
        p.add_argument("--port", type=int, default=0)
        p.add_argument("--seconds", type=float, default=5.0)
        p.add_argument("--x10-epochs", type=int, default=100, help="epochs at time scale 10 (the target: 600 in 60 s)")
        p.add_argument("--out", default=None, help="JSON file for the results")
        a = p.parse_args(argv[1:])
        res = speed(a.port, a.seconds, a.x10_epochs)
        print(json.dumps(res, indent=2))
        if a.out:
            write_json(a.out, res)
        return
    p = argparse.ArgumentParser(prog="python -m benchmarks.real", description=__doc__.split("\n\n")[0])
    p.add_argument("--host")
    p.add_argument("--port", type=int, default=80)
    p.add_argument("--time-scale", type=float, default=1.0)
    p.add_argument("--currents", choices=("api2", "sim", "none"), default="api2")
    p.add_argument("--api2-library", default=None)
    p.add_argument("--sim", action="store_true", help="RobotinoBox-v1 instead of a robot (the reference curve)")
    p.add_argument("--minutes", type=float, default=80.0)
    p.add_argument("--metric", default="correlation")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--checkpoint-every", type=int, default=120, help="epochs between checkpoints (120: a minute)")
    p.add_argument("--out")
    p.add_argument("--resume", metavar="DIR")
    a = p.parse_args(argv)
    if a.resume:
        out = Path(a.resume)
        cfg = json.loads((out / "config.json").read_text())
        cfg.pop("versions", None)
        print(run(cfg, out, resume=True))
        return
    if not a.out or not (a.host or a.sim):
        p.error("give --out and --host (or --sim), or --resume DIR")
    cfg = {"host": a.host, "port": a.port, "time_scale": a.time_scale,
           "currents": None if a.currents == "none" else a.currents, "api2_library": a.api2_library,
           "sim": a.sim, "minutes": a.minutes, "metric": a.metric, "seed": a.seed,
           "checkpoint_every": a.checkpoint_every}  # fmt: skip
    print(run(cfg, Path(a.out)))


if __name__ == "__main__":
    main()
