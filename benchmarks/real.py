"""The eSMC on a real Robotino (or its REST twin), in runs that survive a crash, a dropped network or a stop.

    python -m benchmarks.real --host 192.168.0.1 --minutes 80 --out runs/robot1
    python -m benchmarks.real --resume runs/robot1
    python -m benchmarks.real --host 127.0.0.1 --port 8080 --minutes 20 --out runs/twin
    python -m benchmarks.real --sim --minutes 20 --out runs/box          # RobotinoBox-v2, same files
    python -m benchmarks.real speed                                       # the twin's speed targets
    python -m benchmarks.real summary runs/twin runs/box                  # collision rate per 5 minutes

A run's folder holds ``config.json`` (the arguments, library versions), ``epochs.csv`` (one row
per epoch, appended and flushed as it happens, LF line ends: epoch, wall time, action, reward,
utility, branch, n_similar, the battery's reading, what kept the robot moving or failed to (the
env's ``watchdog_stops``, ``watchdog_gaps``, ``keepalive_failures``, ``hold_lapses``,
``ir_beyond_table``, ``halted``, ``twin_error``; empty where not known), the utility terms and the
observed channels), ``agent.zip`` and ``checkpoint.json`` (the agent, memory included, every
``--checkpoint-every`` epochs and at the end). ``--resume DIR`` loads the last checkpoint and
continues: the rows written after it (the epochs whose memory was lost in the crash) are moved to
``epochs.after-checkpoint-<N>.csv`` and the run goes on from epoch N, with a fresh ``reset()`` of
the robot (a robot cannot be put back; against a twin with seed ``seed + 1000 * resumes``) and a
new context (the memory, correlations and generators are the checkpoint's). An epochs.csv from
before a column was added gains it, empty, in its old rows.

SIGTERM or SIGHUP (systemd, docker, SLURM, a closed terminal): the env sends the robot zero at once
and holds it there; the epoch in progress ends (at zero velocity, marked in ``halted``), its row
and a checkpoint are written, and the process ends as the signal's default would (killed by it),
ready for ``--resume``. A second signal is handed on at once. A failed twin simulation ends the run
the same way, with its message in ``twin_error`` and exit status 1.

A progress line shows the minutes, collisions, watchdog stops (a twin's; on a robot the client's
count of gaps over 200 ms between posts, ``watchdog gaps``: its REST API reports none), keep-alive
failures and the battery's reading. No extra dependency: the HTTP client is the standard
library's.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import signal
import sys
import textwrap
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from benchmarks.common import atomic_write, library_versions, write_json

EPOCHS_PER_MIN = 120  # 0.5 s epochs
FIXED = ("epoch", "wall_s", "action", "reward", "utility", "branch", "n_similar", "battery_v")
#: What the env reports about keeping the robot moving (RobotinoReal-v1's info; empty where None).
EVENTS = ("watchdog_stops", "watchdog_gaps", "keepalive_failures", "hold_lapses", "ir_beyond_table", "halted",
          "twin_error")  # fmt: skip
COUNTS = EVENTS[:5]
TERMS = ("bumper", "motor_avg", "motor_inc", "accel")
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))
#: The run's settings, their defaults, and what --resume does with one given again: "replace"
#: (where the robot is, how long to run) or "agree" (what defines the run: it must be the same).
SETTINGS = {
    "host": (None, "replace"), "port": (80, "replace"), "time_scale": (1.0, "replace"),
    "api2_library": (None, "replace"), "minutes": (80.0, "replace"), "checkpoint_every": (120, "replace"),
    "currents": ("auto", "agree"), "ir_unit": ("m", "agree"), "sim": (False, "agree"),
    "sim_env": ("RobotinoBox-v2", "agree"),
    "metric": ("correlation", "agree"), "seed": (0, "agree"),
}  # fmt: skip
#: What ``--sim`` ran in a run folder whose config.json predates ``sim_env``.
SIM_ENV_BEFORE = "RobotinoBox-v1"
#: The env's settings as this command line names them (for its error messages).
OPTION_NAMES = {name: "--" + name.replace("_", "-") for name in SETTINGS}


#: The environment variable that holds a twin's token (a twin bound off loopback prints it at start);
#: read from the environment, never written to config.json or a command line that others can see.
TOKEN_VARIABLE = "ROBOTINO_TWIN_TOKEN"


#: The twin's env in ``speed``: RobotinoBox-v1, the twin's env when the committed speed records
#: (assets/data/real/speed*.json) were made, so that the command times what they time.
SPEED_TWIN_ENV = "RobotinoBox-v1"

def make_env(cfg: dict[str, Any]) -> gym.Env:
    import robotino_env  # noqa: F401

    if cfg["sim"]:
        return gym.make(cfg.get("sim_env", SIM_ENV_BEFORE), max_episode_steps=10**9)
    return gym.make("RobotinoReal-v1", max_episode_steps=10**9, host=cfg["host"], port=cfg["port"],
                    time_scale=cfg["time_scale"], currents=cfg["currents"], api2_library=cfg["api2_library"],
                    ir_unit=cfg.get("ir_unit", "m"), token=os.environ.get(TOKEN_VARIABLE) or None)  # fmt: skip


def _columns(channels: tuple[str, ...]) -> list[str]:
    return list(FIXED) + list(EVENTS) + [f"utility_terms.{t}" for t in TERMS] + list(channels)


@dataclass(frozen=True)
class _Epoch:
    """One epoch's row of epochs.csv: what the loop knows of it."""

    epoch: int
    wall: float
    action: int
    reward: float
    branch: int
    n_similar: int
    info: dict
    obs: np.ndarray
    battery: float


def _cell(v: Any) -> str:
    return "" if v is None else str(v)


def _row(e: _Epoch) -> list[str]:
    terms = e.info.get("utility_terms", {})
    vals = [e.epoch, f"{e.wall:.3f}", e.action, f"{e.reward:.17g}", f"{e.reward:.17g}", e.branch, e.n_similar,
            "" if math.isnan(e.battery) else f"{e.battery:.3f}"]  # fmt: skip
    vals += [_cell(e.info.get(k)) for k in EVENTS]
    vals += [f"{terms[t]:.17g}" if t in terms else "" for t in TERMS]
    vals += [f"{float(v):.9g}" for v in e.obs]
    return [str(v) for v in vals]


def _battery(env: gym.Env) -> float:
    fn = getattr(env.unwrapped, "battery_voltage", None)
    if fn is None:
        return math.nan
    v = fn()
    return math.nan if v is None else float(v)


def _battery_text(volts: float, twin: bool) -> str:
    """The battery's reading as the progress line shows it: a robot's REST unit is not settled
    (``RobotinoRealEnv.battery_voltage``), the twin's is a constant."""
    if math.isnan(volts):
        return "n/a"
    if twin:
        return f"{volts:.1f} V (the twin's constant)"
    return f"{volts:.2f} V? (REST 'voltage', unit unverified)"


@dataclass
class _Totals:
    """The run's counts so far: collisions, and the env's counts (None: never reported)."""

    collisions: int = 0
    counts: dict = field(default_factory=lambda: dict.fromkeys(COUNTS))

    def add(self, bumper: float, values: dict) -> None:
        self.collisions += bumper > 0.5
        for k in COUNTS:
            v = values.get(k)
            if v is not None and v != "":
                self.counts[k] = (self.counts[k] or 0) + int(v)

    def text(self) -> str:
        c, parts = self.counts, [f"collisions {self.collisions}"]
        if c["watchdog_stops"] is not None:
            parts.append(f"watchdog stops {c['watchdog_stops']}")
        elif c["watchdog_gaps"] is not None:
            parts.append(f"watchdog gaps {c['watchdog_gaps']} (client's count; the robot reports none)")
        if c["keepalive_failures"] is not None:
            parts.append(f"keep-alive failures {c['keepalive_failures']}")
        for k, name in (("hold_lapses", "hold lapses"), ("ir_beyond_table", "IR beyond table")):
            if c[k]:
                parts.append(f"{name} {c[k]}")
        return " | ".join(parts)


class _StopSignals:
    """SIGTERM and SIGHUP during a run: noted, so that the loop ends after the epoch in progress (the
    env has held the robot at zero already); a second one is handed on to the handler before at once.
    Installed on the main thread only (where Python runs handlers); an ignored signal stays ignored."""

    def __init__(self) -> None:
        self.received: int | None = None
        self.previous: dict[int, Any] = {}
        self._handler = self._handle
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in STOP_SIGNALS:
            prev = signal.getsignal(sig)
            if prev is signal.SIG_IGN or prev is None:
                continue
            signal.signal(sig, self._handler)
            self.previous[sig] = prev

    def _handle(self, signum: int, frame: Any) -> None:
        if self.received is None:
            self.received = signum
            return
        prev = self.previous.get(signum, signal.SIG_DFL)
        if callable(prev):
            prev(signum, frame)
        elif prev == signal.SIG_DFL:
            _die_by(signum)

    def restore(self) -> None:
        for sig, prev in self.previous.items():
            if signal.getsignal(sig) is self._handler:
                signal.signal(sig, prev)
        self.previous = {}


def _die_by(signum: int) -> None:
    """End the process as the signal's default action does: killed by it (the status a shell, systemd
    or docker expects of a stopped process)."""
    sys.stdout.flush()
    sys.stderr.flush()
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def run(cfg: dict[str, Any], out: Path, resume: bool = False, stop_after: int | None = None,
        progress_every: int = 120, stream=sys.stdout) -> dict[str, Any]:  # fmt: skip
    """Learn for ``cfg["minutes"]``, writing every epoch's row and a checkpoint every N epochs.

    SIGTERM and SIGHUP end the run after the epoch in progress, with its row and a checkpoint; the
    result then names the signal (``main`` ends the process by it). A step in which the twin's
    simulation failed ends the run the same way, with its message (``"twin_error"``).

    :param stop_after: stop (as a crash would: no final checkpoint) after this many epochs of this call;
        for tests of ``--resume``.
    :return: ``{"stopped": bool, "epochs": n}``, with ``"signal"`` or ``"twin_error"`` where one ended it.
    """
    from esmc_agent import ESMCAgent

    out.mkdir(parents=True, exist_ok=True)
    csv_path, ckpt_path, agent_path = out / "epochs.csv", out / "checkpoint.json", out / "agent.zip"
    total = int(round(cfg["minutes"] * EPOCHS_PER_MIN))
    signals = _StopSignals()  # before the env, whose own handlers hand the signal on to it
    env = None
    try:
        env = make_env(cfg)
        twin = bool(getattr(env.unwrapped, "twin", False))
        if resume:
            ckpt = json.loads(ckpt_path.read_text())
            start, resumes = int(ckpt["epochs"]), int(ckpt.get("resumes", 0)) + 1
            agent = ESMCAgent.load(str(agent_path), env=env)
            seed = None if cfg["seed"] is None else cfg["seed"] + 1000 * resumes
        else:
            if csv_path.exists():
                raise FileExistsError(f"{csv_path} exists: pass --resume {out} to continue that run")
            if not cfg["sim"]:
                cfg = {**cfg, "currents": env.unwrapped.currents}  # what "auto" found, for the resumes
            write_json(out / "config.json", {**cfg, "versions": library_versions()})
            agent = ESMCAgent(env, metric=cfg["metric"], seed=cfg["seed"])
            start, resumes, seed = 0, 0, cfg["seed"]
        channels = tuple(agent.channel_names)
        columns = _columns(channels)
        if resume:
            _cut_after(csv_path, start, out / f"epochs.after-checkpoint-{start}.csv", columns)
        log = _tap_log(agent)
        new_file = not csv_path.exists()
        obs, _ = env.reset(seed=seed)
        agent.reset_context()
        t0, totals, battery = time.monotonic(), _totals(csv_path), _battery(env)
        done_here, saved, done = 0, start, start

        def checkpoint() -> None:
            nonlocal saved
            atomic_write(agent_path, lambda p: agent.save(str(p)))
            write_json(ckpt_path, {"epochs": done, "resumes": resumes, "time": time.time()})
            saved = done

        def progress() -> None:
            rate = done_here / max(time.monotonic() - t0, 1e-9)
            print(f"{done / EPOCHS_PER_MIN:6.1f}/{cfg['minutes']:g} min | epoch {done} | {totals.text()} | "
                  f"battery {_battery_text(battery, twin)} | {rate:.1f} epochs/s", file=stream, flush=True)  # fmt: skip

        with open(csv_path, "a", newline="") as fh:
            writer = csv.writer(fh, lineterminator="\n")
            if new_file:
                writer.writerow(columns)
            for epoch in range(start, total):
                if signals.received is not None:
                    break
                action = agent.act(obs)
                obs, reward, terminated, truncated, info = env.step(action)
                agent.observe(obs, reward, terminated, truncated, info)
                branch, n_similar = int(log.last.branch), int(log.last.n_similar)  # the row observe() logged
                failed = info.get("twin_error")
                totals.add(float(obs[channels.index("bumper")]) if "bumper" in channels else 0.0, info)
                if (epoch + 1) % progress_every == 0:
                    battery = _battery(env)
                if signals.received is not None and not info.get("halted"):  # it came after the step's last post:
                    info = {**info, "halted": signal.Signals(signals.received).name}  # this row is the last
                writer.writerow(_row(_Epoch(epoch, time.monotonic() - t0, int(action), float(reward), branch,
                                            n_similar, info, obs, battery)))  # fmt: skip
                fh.flush()
                done_here, done = done_here + 1, epoch + 1
                if (terminated or truncated) and not failed:
                    obs, _ = env.reset()
                if done % cfg["checkpoint_every"] == 0 or done == total or failed:
                    checkpoint()
                if done % progress_every == 0 or done == total:
                    progress()
                if failed:
                    print(f"the twin's simulation failed in epoch {epoch} ({failed}): the row and a checkpoint are "
                          f"written; reset or restart the twin, then --resume {out}", file=stream, flush=True)  # fmt: skip
                    return {"stopped": True, "epochs": done, "twin_error": failed}
                if stop_after is not None and done_here >= stop_after:
                    return {"stopped": True, "epochs": done}
        if signals.received is not None:
            name = signal.Signals(signals.received).name
            if saved != done:
                checkpoint()
            progress()
            print(f"{name}: stopped after epoch {done - 1}, the robot at zero; checkpoint written, continue with "
                  f"--resume {out}", file=stream, flush=True)  # fmt: skip
            return {"stopped": True, "epochs": done, "signal": name}
        return {"stopped": False, "epochs": total}
    finally:
        if env is not None:
            env.close()
        signals.restore()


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


def _totals(csv_path: Path) -> _Totals:
    """The counts of the rows already written (nothing for a new run)."""
    totals = _Totals()
    if csv_path.exists():
        with open(csv_path, newline="") as fh:
            for r in csv.DictReader(fh):
                totals.add(float(r["bumper"]) if r.get("bumper") else 0.0, r)
    return totals


def _cut_after(csv_path: Path, epochs: int, apart: Path, columns: list[str]) -> None:
    """Keep the header and the rows of epochs < ``epochs``; move the later ones (and a row cut short by
    a crash) to ``apart``. Both are written with ``columns`` (an older file's rows get its new columns,
    empty) and LF line ends."""
    if not csv_path.exists():
        return
    with open(csv_path, newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
        old = reader.fieldnames or []
    unknown = [c for c in old if c not in columns]
    if unknown:
        raise ValueError(f"{csv_path} has columns this run does not write: {unknown}")
    kept = [None not in r.values() and None not in r and int(r["epoch"]) < epochs for r in rows]
    keep = [r for r, k in zip(rows, kept) if k]
    later = [r for r, k in zip(rows, kept) if not k]

    def write(rows: list[dict]) -> Any:
        def fill(p: Path) -> None:
            with open(p, "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=columns, restval="", lineterminator="\n")
                w.writeheader()
                w.writerows({k: v for k, v in r.items() if k is not None and v is not None} for r in rows)

        return fill

    if later:
        atomic_write(apart, write(later))
    atomic_write(csv_path, write(keep))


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
    """The twin's speed targets, measured against twins started here: lockstep (in this process, and as
    its own process), and the wall clock at time scales 1 and 10 (in this process)."""
    import robotino_env  # noqa: F401
    from robotino_env.real import RobotinoRealEnv
    from robotino_env.twin import start_twin

    # the twin's env is named, so that the env's default moving on does not change what this times
    res: dict[str, Any] = {"versions": library_versions(), "cpus": os.cpu_count(), "twin_env": SPEED_TWIN_ENV}
    try:
        res["loadavg"] = os.getloadavg()
    except OSError:
        pass
    srv = start_twin(port=port, clock="lockstep", seed=0, env_id=SPEED_TWIN_ENV)
    try:
        res.update(_gets_and_epochs(srv.port, seconds))  # the twin in this process: one GIL for both
    finally:
        srv.close()
    proc, tport = _twin_process("--clock", "lockstep", "--seed", "0", "--env", SPEED_TWIN_ENV)
    try:
        res["twin_process"] = _gets_and_epochs(tport, seconds, pid=proc.pid)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    for scale, epochs in ((1.0, x1_epochs), (10.0, x10_epochs)):
        srv = start_twin(port=port, clock="wall", time_scale=scale, seed=0, env_id=SPEED_TWIN_ENV)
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
    out = {
        "run": str(run_dir), "epochs": len(rows), "window_min": window_min,
        "collision_rate": [float(bumper[i * w:(i + 1) * w].mean()) for i in range(n)],
        "mean_reward": [float(reward[i * w:(i + 1) * w].mean()) for i in range(n)],
    }  # fmt: skip
    config = Path(run_dir) / "config.json"
    if config.exists():  # what the run was: the simulation (which version) or a robot / twin, and its seed
        cfg = json.loads(config.read_text())
        out.update({"seed": cfg.get("seed"), "sim": bool(cfg.get("sim")),
                    "sim_env": cfg.get("sim_env", SIM_ENV_BEFORE) if cfg.get("sim") else None})
    return out


def curves_table(curves: list[dict[str, Any]]) -> str:
    """A Markdown table of ``summary`` lines: one row per run (RobotinoBox's version for ``--sim``,
    else RobotinoReal-v1), its seed, and the collision rate in each window."""
    w = curves[0]["window_min"]
    n = max(len(c["collision_rate"]) for c in curves)
    head = " | ".join(f"{i * w:g}-{(i + 1) * w:g} min" for i in range(n))
    md = [f"| run | seed | {head} |", "|---|---|" + "---|" * n]
    for c in curves:
        name = f"{c['sim_env']} (`--sim`)" if c.get("sim") else "RobotinoReal-v1"
        rates = [f"{r:.3f}" for r in c["collision_rate"]] + ["-"] * (n - len(c["collision_rate"]))
        md.append(f"| {name} | {c.get('seed', '-')} | " + " | ".join(rates) + " |")
    return "\n".join(md) + "\n"


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """The description and epilog as written (their lists), the options wrapped."""


def _wrap(text: str) -> str:
    return textwrap.fill(text, 79)


def _run_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.real", formatter_class=_HelpFormatter,
        description=_wrap("The eSMC learning on a Robotino (RobotinoReal-v1), on its REST twin, or in the "
                          "simulation (RobotinoBox-v2 by default, --sim-env), one row per epoch in DIR/epochs.csv, resumable after a "
                          "crash or a stop."),
        epilog="subcommands (each with its own --help):\n"
               "  speed      the twin's speed targets, measured against twins started here\n"
               "  summary    collision rate and mean reward per 5 minutes of runs' epochs.csv\n\n"
               "examples:\n"
               "  python -m benchmarks.real --host 127.0.0.1 --port 8080 --minutes 20 --out runs/twin\n"
               "  python -m benchmarks.real --host 192.168.0.1 --out runs/robot\n"
               "  python -m benchmarks.real --resume runs/robot\n"
               "  python -m benchmarks.real --sim --minutes 20 --out runs/box\n"
               "  ROBOTINO_TWIN_TOKEN=... python -m benchmarks.real --host 10.0.0.5 --port 8080 --out runs/twin\n"
               "    (a twin bound off loopback: the token it printed, from the environment)\n\n"
               + _wrap("SIGTERM or SIGHUP: the robot is sent zero at once, the epoch in progress ends at zero "
                       "velocity, its row and a checkpoint are written, and the process ends by the signal "
                       "(--resume goes on from there)."),
    )  # fmt: skip
    S = argparse.SUPPRESS  # every default is filled in later, so that --resume can tell what was given
    p.add_argument("--host", default=S, help="the robot's (or twin's) address, e.g. 192.168.0.1 or 127.0.0.1")
    p.add_argument("--port", type=int, default=S, help="its REST API's port (default 80, a robot's)")
    p.add_argument("--time-scale", type=float, default=S,
                   help="a wall-clock twin's --time-scale (default 1; a robot and a lockstep twin take 1)")
    p.add_argument("--currents", choices=("auto", "api2", "sim", "none"), default=S,
                   help="where the motor currents M1-M3 come from: auto (default: sim on a twin, api2 on a robot "
                        "where API2's library loads), api2 (API2's C library), sim (a twin's /sim/currents), none "
                        "(no motor channels, no motor terms in the utility)")  # fmt: skip
    p.add_argument("--api2-library", metavar="PATH", default=S,
                   help="API2's C library (default: librec_robotino_api2_c and the usual folders)")
    p.add_argument("--ir-unit", choices=("m", "V"), default=S,
                   help="the unit the robot's /data/distancesensorarray is in: m (default; as API2 and public "
                        "clients read it) or V; the REST API does not say, check yours (see the README)")  # fmt: skip
    p.add_argument("--sim", action="store_true", default=S,
                   help="the simulation (--sim-env) instead of a robot (the reference curve; no --host)")
    p.add_argument("--sim-env", metavar="ID", default=S, choices=("RobotinoBox-v0", "RobotinoBox-v1", "RobotinoBox-v2", "RobotinoBox-v3", "RobotinoBox-v4"),
                   help="the RobotinoBox version --sim runs (default RobotinoBox-v2; a run folder made before "
                        "this option ran RobotinoBox-v1)")
    p.add_argument("--minutes", type=float, default=S, help="minutes of learning, 120 epochs each (default 80)")
    p.add_argument("--metric", choices=("correlation", "euclidean", "exact"), default=S,
                   help="how the eSMC matches stored episodes (default correlation, the paper's)")
    p.add_argument("--seed", type=int, default=S, help="the agent's seed, and a twin's reset's (default 0)")
    p.add_argument("--checkpoint-every", type=int, default=S, metavar="EPOCHS",
                   help="epochs between checkpoints (default 120: a minute)")
    p.add_argument("--out", metavar="DIR", default=S, help="the new run's folder (it must hold no epochs.csv)")
    p.add_argument("--resume", metavar="DIR", default=S,
                   help="continue the run in DIR from its last checkpoint. Given with it, --host, --port, "
                        "--time-scale, --api2-library, --minutes and --checkpoint-every replace config.json's "
                        "(the twin restarted on another port, a longer run); --currents, --ir-unit, --sim, --sim-env, "
                        "--metric and --seed define the run and must agree with config.json")  # fmt: skip
    return p


def _speed_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.real speed", formatter_class=_HelpFormatter,
        description=_wrap("The twin's speed: GETs per second, lockstep epochs per second (the twin in this "
                          "process and as its own), and the wall clock at time scales 1 and 10 (epoch length, "
                          "watchdog stops, the samples' lateness), against twins started here on 127.0.0.1. "
                          "Prints JSON."),
    )  # fmt: skip
    p.add_argument("--port", type=int, default=0, help="the port of the twins started here (default 0: a free one)")
    p.add_argument("--seconds", type=float, default=5.0,
                   help="seconds of each throughput measurement (default 5)")
    p.add_argument("--x10-epochs", type=int, default=100,
                   help="epochs at time scale 10 (default 100; the target: 600 in 60 s)")
    p.add_argument("--x1-epochs", type=int, default=20, help="epochs at time scale 1 (default 20)")
    p.add_argument("--out", metavar="FILE", default=None, help="also write the results to this JSON file")
    return p


def _summary_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.real summary", formatter_class=_HelpFormatter,
        description=_wrap("A run's learning curve from its epochs.csv: the collision rate (epochs ending on "
                          "the bumper) and the mean reward in each window. One JSON line per run."),
    )  # fmt: skip
    p.add_argument("runs", nargs="+", metavar="DIR", help="run folders (each with an epochs.csv)")
    p.add_argument("--window-min", type=float, default=5.0, help="minutes per window (default 5)")
    return p


PARSERS = {"run": _run_parser, "speed": _speed_parser, "summary": _summary_parser}


def _resumed_config(out: Path, given: dict[str, Any]) -> dict[str, Any]:
    """config.json of the run in ``out``, with the options given again applied: those of where the
    robot is and how long to run replace its values; those that define the run must agree."""
    cfg = json.loads((out / "config.json").read_text())
    cfg.setdefault("sim_env", SIM_ENV_BEFORE)
    versions = cfg.pop("versions", None)
    changed = {}
    for name, value in given.items():
        default, rule = SETTINGS[name]
        old = cfg.get(name, default)
        if name == "currents" and value == "auto":
            continue  # the run's own (found by auto when it began)
        if value == old:
            continue
        if rule == "agree":
            raise _Usage(f"{OPTION_NAMES[name]} {_cli(value)} differs from this run's {_cli(old)} (config.json): a "
                         f"resumed run keeps what defines it; start a new run with --out for another")  # fmt: skip
        changed[name] = value
    if changed:
        cfg.update(changed)
        history = cfg.setdefault("resumed_with", [])
        history.append({"options": {OPTION_NAMES[k]: v for k, v in changed.items()}, "time": time.time()})
        write_json(out / "config.json", {**cfg, "versions": versions})
    return cfg


class _Usage(Exception):
    """A command line that cannot run; the message speaks its options."""


def _cli(value: Any) -> str:
    return "none" if value is None else str(value)


def _run_errors() -> tuple[type[BaseException], ...]:
    """What a run raises for a reason its user can act on (a setting, an unreachable or failed robot,
    a folder in use): reported in one line, without a traceback."""
    from robotino_env.api2 import Api2Error
    from robotino_env.real import KeepAliveError, RobotinoConnectionError, TwinError
    from robotino_env.rest import RestError, SettingError

    return SettingError, RobotinoConnectionError, Api2Error, KeepAliveError, TwinError, RestError, FileExistsError


def main(argv: list[str] | None = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["summary"]:
        a = _summary_parser().parse_args(argv[1:])
        for d in a.runs:
            print(json.dumps(summary(d, a.window_min)))
        return
    if argv[:1] == ["speed"]:
        a = _speed_parser().parse_args(argv[1:])
        res = speed(a.port, a.seconds, a.x10_epochs, a.x1_epochs)
        print(json.dumps(res, indent=2))
        if a.out:
            write_json(a.out, res)
        return
    p = _run_parser()
    given = vars(p.parse_args(argv))
    if "currents" in given:
        given["currents"] = None if given["currents"] == "none" else given["currents"]
    try:
        if "resume" in given:
            out = Path(given.pop("resume"))
            if "out" in given:
                raise _Usage(f"--resume {out} continues the run in {out}; give it without --out")
            if not (out / "checkpoint.json").exists():
                raise _Usage(f"{out} holds no checkpoint.json: nothing to resume (start a run with --out)")
            cfg, resume = _resumed_config(out, given), True
        else:
            if "out" not in given or ("host" not in given and not given.get("sim")):
                raise _Usage("give --out DIR and --host ADDRESS (or --sim), or --resume DIR")
            if given.get("sim") and "host" in given:
                raise _Usage("--sim runs the simulation: give it without --host")
            out = Path(given.pop("out"))
            cfg = {name: given.get(name, default) for name, (default, _) in SETTINGS.items()}
            resume = False
        res = run(cfg, out, resume=resume)
    except _Usage as exc:
        p.error(str(exc))
    except _run_errors() as exc:  # the env's errors, in the command line's words where they name settings
        message = exc.render(OPTION_NAMES) if hasattr(exc, "render") else str(exc)
        p.exit(2 if isinstance(exc, ValueError) else 1, f"{p.prog}: error: {message}\n")
    print(json.dumps(res), flush=True)
    if "signal" in res:
        _die_by(getattr(signal, res["signal"]))
    if "twin_error" in res:
        sys.exit(1)


if __name__ == "__main__":
    main()
