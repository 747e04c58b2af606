"""eSMC against Stable-Baselines3 PPO and DQN (and a random policy) on RobotinoBox-v1, while learning.

    python -m benchmarks.compare --quick                  # smoke run, well under a minute
    python -m benchmarks.compare --jobs 2                 # the full comparison (all agents, 5 seeds, 50,000 steps)
    python -m benchmarks.compare --agents esmc ppo --steps 100000 --seeds 10
    python -m benchmarks.compare --replot                 # tables and figures again, from the saved data

``--quick``: 200 steps, 2 seeds, bins of 25 steps, a 100-step window, one 50-step evaluation episode, into
``results/compare-quick`` (options given beside it win). ``--jobs N``: N runs at a time in spawned
processes, one torch thread each (BLAS threads too); timings then share the machine.

Agents: ``esmc`` (correlation metric), ``esmc-euclidean``, ``esmc-exact`` (the paper's defaults), ``ppo``
and ``dqn`` (SB3, hyperparameters in ``benchmarks/hyperparams/*.yml``: ``zoo`` = the RL Zoo's tuned
CartPole values, ``default`` = SB3's defaults, both by default), ``random``. The baselines run on the
plain observation and on ``ContextStack`` (the last 4 observations with the one-hot actions that led
to them: the eSMC's context). Every agent learns online for ``--steps`` env steps, all parallel envs'
steps counted, the same seeds for all: run seed s seeds the agent and resets env 0 (env i of PPO's
parallel envs with s + 1000 i); the evaluation episodes use seeds 1,000,000 + 1000 s + episode.

Measured while learning, at every env step: collision rate (share of steps with the bumper pressed
after the step, obs[0] == 1), motor current (mean of M1-M3, obs[1:4], in A) and utility (the reward),
saved as means per ``--bin`` steps. Reported at the checkpoints 1,200 (10 min), 9,600 (80 min) and
the budget (clipped to it), each as the mean over the trailing window of ``--window`` steps
(1,200 = 10 simulated minutes) before the checkpoint; the steps until that trailing-window collision
rate is first <= ``--threshold`` (full windows only; runs that never get there count as the budget).
Then the frozen policy (SB3 ``predict``, the eSMC's frozen ``predict``) on separate seeds:
``--eval-episodes`` episodes of ``--eval-steps`` steps, deterministic (``--eval-stochastic``: sampled).

Statistics over seeds: interquartile mean with 95 % stratified-bootstrap percentile intervals
(rliable's method, ``benchmarks/stats.py``). Curves: per-seed trailing-window means, IQM and band.

Output in ``--out`` (default ``results/compare``; ``results/compare-quick`` with ``--quick``):
``runs/<env>__<agent>__<input>__<hyperparams>__seed<s>.csv`` (binned curves) and ``.json`` (config,
evaluation, wall time, versions), ``summary.json`` (every number of the report), ``results.md``,
``curves.png``, ``versions.json``. A run whose files are complete with the same config is skipped, so an
interrupted comparison resumes; files are written atomically.
"""

from __future__ import annotations

import argparse
import io
import json
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import stats
from benchmarks.baselines import (RandomAgent, StepMetrics, evaluate, load_hyperparams, make_env, make_sb3,
                                  online_metrics_callback, sb3_kwargs)
from benchmarks.common import library_versions, read_csv, save_figure, write_json, write_text

AGENTS = ("esmc", "esmc-euclidean", "esmc-exact", "ppo", "dqn", "random")
ESMC_METRICS = {"esmc": "correlation", "esmc-euclidean": "euclidean", "esmc-exact": "exact"}
SB3_ALGOS = ("ppo", "dqn")
METRICS = ("collision_rate", "motor_current", "utility")
METRIC_LABELS = {"collision_rate": "collision rate", "motor_current": "motor current (A)", "utility": "utility"}
CSV_COLUMNS = ("step",) + METRICS
EVAL_SEED_OFFSET = 1_000_000


@dataclass
class CompareArgs:
    agents: tuple[str, ...] = AGENTS
    steps: int = 50_000  # env steps per run (all parallel envs counted)
    seeds: int = 5
    first_seed: int = 0
    jobs: int = 1  # runs in parallel processes
    out: Path = Path("results/compare")
    hyperparams: tuple[str, ...] = ("zoo", "default")  # for ppo and dqn
    inputs: tuple[str, ...] = ("plain", "stack")  # for ppo and dqn
    checkpoints: tuple[int, ...] = (1_200, 9_600)  # plus the budget; clipped to it
    window: int = 1_200  # trailing window of the checkpoint values and the threshold, env steps
    bin: int = 100  # env steps per saved curve point
    threshold: float = 0.05  # collision rate to reach
    eval_episodes: int = 2
    eval_steps: int = 1_200
    eval_deterministic: bool = True  # SB3 evaluate_policy's default
    history: int = 3  # ContextStack: H + 1 = 4 frames
    bootstrap_reps: int = 10_000
    env_id: str = "RobotinoBox-v1"  # RobotinoBox-v0: the first release's drive
    quick: bool = False
    replot: bool = False


#: what --quick changes (explicit options still win)
QUICK = {"steps": 200, "seeds": 2, "bin": 25, "window": 100, "eval_episodes": 1, "eval_steps": 50,
         "bootstrap_reps": 2_000, "out": Path("results/compare-quick")}


@dataclass(frozen=True)
class RunSpec:
    """One learning run: everything its result depends on."""

    env_id: str
    agent: str
    input: str
    hyperparams: str  # "zoo"/"default" for SB3, "paper" for the eSMC, "none" for random
    seed: int
    steps: int
    bin: int
    eval_episodes: int
    eval_steps: int
    eval_deterministic: bool
    history: int

    @property
    def name(self) -> str:
        return f"{self.env_id}__{self.agent}__{self.input}__{self.hyperparams}__seed{self.seed}"


def run_specs(args: CompareArgs) -> list[RunSpec]:
    """Every run of the comparison, in report order."""
    specs = []
    for agent in args.agents:
        if agent in SB3_ALGOS:
            combos = [(inp, hp) for hp in args.hyperparams for inp in args.inputs]
        else:
            combos = [("plain", "paper" if agent in ESMC_METRICS else "none")]
        for inp, hp in combos:
            for seed in range(args.first_seed, args.first_seed + args.seeds):
                specs.append(RunSpec(args.env_id, agent, inp, hp, seed, args.steps, args.bin,
                                     args.eval_episodes, args.eval_steps, args.eval_deterministic, args.history))
    return specs


def run_config(spec: RunSpec) -> dict[str, Any]:
    """The run's config as stored in its JSON (a rerun with another config is not skipped)."""
    cfg: dict[str, Any] = asdict(spec)
    if spec.agent in SB3_ALGOS:
        cfg["agent_params"] = load_hyperparams(spec.agent, spec.hyperparams, spec.env_id)
    elif spec.agent in ESMC_METRICS:
        from esmc_agent import ESMCConfig

        cfg["agent_params"] = ESMCConfig(metric=ESMC_METRICS[spec.agent], seed=spec.seed).to_dict()
    return json.loads(json.dumps(cfg))


# ------------------------------------------------------------------------------------- one run
def _limit_threads() -> None:
    """One core per run: torch's intra-op pool to one thread, in every worker and in the inline loop
    (called before an SB3 model is built; the eSMC and random runs never import torch)."""
    import torch

    torch.set_num_threads(1)


def run_one(spec: RunSpec, out: str, jobs: int = 1) -> dict[str, Any]:
    """Learn, measure, evaluate; write ``runs/<name>.csv`` and ``.json``; return the JSON record.

    The wall time starts after the imports (torch's is a one-off cost of the process, not of the run).
    """
    if spec.agent in SB3_ALGOS:
        _limit_threads()
        import stable_baselines3  # noqa: F401
    t0 = time.perf_counter()
    metrics = StepMetrics(spec.steps)
    n_envs = 1
    # --- seeding: the agent with the run seed; env 0 reset with it; evaluation on its own seeds
    if spec.agent in ESMC_METRICS:
        from esmc_agent import ESMCAgent

        agent = ESMCAgent(make_env(spec.env_id, "plain"), metric=ESMC_METRICS[spec.agent], seed=spec.seed)
        agent.learn(spec.steps)  # resets the env with seed=spec.seed first
        metrics = StepMetrics.from_esmc_log(agent.log.as_arrays())
        predict, extra = agent.predict, {"esmc_memory_sizes": agent.memory_sizes().tolist()}
    elif spec.agent == "random":
        agent = RandomAgent(make_env(spec.env_id, "plain"), seed=spec.seed)
        agent.learn(spec.steps, metrics)
        predict, extra = agent.predict, {}
    elif spec.agent in SB3_ALGOS:
        params = load_hyperparams(spec.agent, spec.hyperparams, spec.env_id)
        model, n_envs = make_sb3(spec.agent, params, spec.env_id, spec.input, spec.seed, spec.history)
        if spec.steps % n_envs:
            raise ValueError(f"--steps {spec.steps} is not a multiple of {spec.agent}'s n_envs = {n_envs}")
        model.learn(spec.steps, callback=online_metrics_callback(metrics))
        predict, extra = model.predict, {"sb3_num_timesteps": int(model.num_timesteps)}
    else:
        raise ValueError(f"unknown agent {spec.agent!r}; choose from {', '.join(AGENTS)}")
    if metrics.n != spec.steps:
        raise RuntimeError(f"{spec.name}: recorded {metrics.n} env steps, expected {spec.steps}")
    t_learn = time.perf_counter() - t0

    eval_env = make_env(spec.env_id, spec.input, spec.history, max_episode_steps=spec.eval_steps)
    eval_seeds = [EVAL_SEED_OFFSET + 1000 * spec.seed + e for e in range(spec.eval_episodes)]
    ev = evaluate(predict, eval_env, eval_seeds, deterministic=spec.eval_deterministic)
    ev["seeds"] = eval_seeds
    t_total = time.perf_counter() - t0

    runs = Path(out) / "runs"
    curve = metrics.bins(spec.bin)
    _write_csv(runs / f"{spec.name}.csv", curve)
    record = {
        "complete": True, "name": spec.name, "config": run_config(spec), "n_envs": n_envs,
        "eval": ev, "extra": extra, "jobs": jobs,
        "wall_time_s": {"learn": t_learn, "eval": t_total - t_learn, "total": t_total},
        "learn_steps_per_s": spec.steps / t_learn, "versions": library_versions(),
        "curve_file": f"{spec.name}.csv",
    }
    write_json(runs / f"{spec.name}.json", record)  # last: its presence marks the run complete
    return record


def _write_csv(path: Path, curve: dict[str, np.ndarray]) -> None:
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack([curve[c] for c in CSV_COLUMNS]), delimiter=",",
               header=",".join(CSV_COLUMNS), comments="", fmt=["%d"] + ["%.6g"] * len(METRICS))
    write_text(path, buf.getvalue())


def load_record(path: Path, spec: RunSpec | None = None) -> dict[str, Any] | None:
    """A run's record if its files are complete (and, given ``spec``, made with the same config)."""
    try:
        record = json.loads(path.read_text())
        curve = read_csv(path.with_suffix(".csv"))
    except (OSError, ValueError):
        return None
    if not record.get("complete") or set(curve) != set(CSV_COLUMNS):
        return None
    cfg = record["config"]
    if len(curve["step"]) != cfg["steps"] // cfg["bin"]:
        return None
    if spec is not None and cfg != run_config(spec):
        return None
    record["curve"] = curve
    return record


# ------------------------------------------------------------------------------------ statistics
def checkpoints(args: CompareArgs, budget: int) -> list[int]:
    return sorted({min(int(c), budget) for c in (*args.checkpoints, budget)})


def summarise(records: list[dict[str, Any]], args: CompareArgs) -> dict[str, Any]:
    """Every number of the report, from the runs' saved data (the input of results.md and the figure)."""
    budget, bin_size = records[0]["config"]["steps"], records[0]["config"]["bin"]
    if any(r["config"]["steps"] != budget or r["config"]["bin"] != bin_size for r in records):
        raise ValueError("the runs have different budgets or bins; summarise one comparison at a time")
    window = min(args.window, budget)
    cps = checkpoints(args, budget)
    for value, what in [(window, "--window"), *[(c, "checkpoint") for c in cps]]:
        if value % bin_size:
            raise ValueError(f"{what} {value} is not a multiple of the bin of {bin_size} steps")
    wb = window // bin_size
    order = {a: i for i, a in enumerate(AGENTS)}
    groups: dict[tuple, list] = {}
    for r in sorted(records, key=lambda r: (order[r["config"]["agent"]], r["config"]["hyperparams"] != "zoo",
                                            r["config"]["input"], r["config"]["seed"])):
        c = r["config"]
        groups.setdefault((c["agent"], c["input"], c["hyperparams"]), []).append(r)

    reps = args.bootstrap_reps
    out_groups = []
    for (agent, inp, hp), runs in groups.items():
        curves = {m: np.stack([r["curve"][m] for r in runs]) for m in METRICS}  # (seeds, bins)
        g: dict[str, Any] = {"agent": agent, "input": inp, "hyperparams": hp,
                             "seeds": [r["config"]["seed"] for r in runs], "checkpoints": {}}
        for c in cps:
            w = min(wb, c // bin_size)
            lo_bin, hi_bin = c // bin_size - w, c // bin_size
            g["checkpoints"][str(c)] = {m: _estimate(curves[m][:, lo_bin:hi_bin].mean(axis=1), reps) for m in METRICS}
        hits = [stats.steps_to_threshold(runs[0]["curve"]["step"], row, wb, args.threshold, budget)
                for row in curves["collision_rate"]]
        g["steps_to_threshold"] = {**_estimate(np.array([h[0] for h in hits], float), reps),
                                   "reached": int(sum(h[1] for h in hits)), "runs": len(hits)}
        g["eval"] = {m: _estimate(np.array([r["eval"][m] for r in runs]), reps) for m in METRICS}
        g["eval"]["episodes"], g["eval"]["steps_per_episode"] = runs[0]["eval"]["episodes"], runs[0]["config"]["eval_steps"]
        g["eval"]["deterministic"] = runs[0]["config"]["eval_deterministic"]
        wall = np.array([r["wall_time_s"]["total"] for r in runs])
        g["wall_time_s"] = {"mean": float(wall.mean()), "per_run": wall.tolist(),
                            "learn_steps_per_s": float(np.mean([r["learn_steps_per_s"] for r in runs]))}
        g["n_envs"] = runs[0]["n_envs"]
        g["curves"] = {"step": runs[0]["curve"]["step"].tolist()}
        for m in METRICS:
            mid, lo, hi = stats.curve_interval(stats.trailing_mean(curves[m], wb), reps=min(reps, 1000))
            g["curves"][m] = {"iqm": mid.tolist(), "low": lo.tolist(), "high": hi.tolist()}
        out_groups.append(g)
    versions = {json.dumps(r["versions"], sort_keys=True) for r in records}
    return {"env_id": records[0]["config"]["env_id"], "budget": budget, "bin": bin_size, "window": window,
            "checkpoints": cps, "threshold": args.threshold, "bootstrap_reps": reps, "confidence": 0.95,
            "runs": len(records), "versions": library_versions(),
            "run_versions": [json.loads(v) for v in sorted(versions)], "groups": out_groups}


def _estimate(values: np.ndarray, reps: int) -> dict[str, float]:
    mid, lo, hi = stats.interval_estimate(values, reps=reps, seed=0)
    return {"iqm": mid, "low": lo, "high": hi, "per_seed": [float(v) for v in values]}


# ------------------------------------------------------------------------------------ the report
def _cell(e: dict[str, float], fmt: str = ".3f") -> str:
    return f"{e['iqm']:{fmt}} [{e['low']:{fmt}}, {e['high']:{fmt}}]"


def results_markdown(s: dict[str, Any]) -> str:
    """results.md from the summary."""
    n_seeds = sorted({len(g["seeds"]) for g in s["groups"]})
    lines = [f"# eSMC vs Stable-Baselines3 on {s['env_id']}", "",
             f"Budget {s['budget']:,} env steps per run (all parallel envs counted; 1 step = 0.5 s simulated), "
             f"{'/'.join(map(str, n_seeds))} seeds per row, {s['runs']} runs. "
             f"Values: interquartile mean over seeds [95 % stratified-bootstrap percentile interval, "
             f"{s['bootstrap_reps']:,} resamples].", "",
             f"## While learning (trailing window of {s['window']:,} steps before each checkpoint)", ""]
    head = ["agent", "input", "hyperparams"]
    for c in s["checkpoints"]:
        head += [f"collision @{c:,}", f"current (A) @{c:,}", f"utility @{c:,}"]
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in s["groups"]:
        row = [g["agent"], g["input"], g["hyperparams"]]
        for c in s["checkpoints"]:
            row += [_cell(g["checkpoints"][str(c)][m]) for m in METRICS]
        lines.append("| " + " | ".join(row) + " |")
    ev = s["groups"][0]["eval"]
    lines += ["", f"## Steps to collision rate <= {s['threshold']:g}, frozen evaluation, wall time", "",
              f"Steps: first step whose trailing {s['window']:,}-step collision rate is <= {s['threshold']:g} "
              f"(full windows only; a run that never gets there counts as {s['budget']:,}); reached = runs that did. "
              f"Evaluation: the frozen policy, {'deterministic' if ev['deterministic'] else 'stochastic'}, {ev['episodes']} episode(s) of {ev['steps_per_episode']:,} "
              "steps on seeds no run learned on. Wall time: learning + evaluation, mean per run.", "",
              "| agent | input | hyperparams | n_envs | steps to threshold | reached | eval utility | eval collision "
              "| eval current (A) | wall time / run (s) | learn steps/s |",
              "|" + "---|" * 11]
    for g in s["groups"]:
        st = g["steps_to_threshold"]
        lines.append(" | ".join([
            f"| {g['agent']}", g["input"], g["hyperparams"], str(g["n_envs"]), _cell(st, ",.0f"),
            f"{st['reached']}/{st['runs']}", _cell(g["eval"]["utility"]), _cell(g["eval"]["collision_rate"]),
            _cell(g["eval"]["motor_current"]), f"{g['wall_time_s']['mean']:.1f}",
            f"{g['wall_time_s']['learn_steps_per_s']:.0f} |"]))
    lines += ["", "Inputs: `plain` = the env's 16 channels; `stack` = `ContextStack(history=3)`, the last 4 "
              "observations each with the one-hot of the action that led to it (the eSMC's context). "
              "Hyperparams: `zoo` = the RL Zoo's tuned CartPole-v1 values, `default` = SB3's defaults "
              "(`benchmarks/hyperparams/*.yml`); `paper` = the eSMC's published settings.", "",
              "Figure: `curves.png` (trailing-window means per seed; line = IQM, band = 95 % interval). "
              "Data: `runs/*.csv` (per-seed curves in bins of "
              f"{s['bin']} steps), `runs/*.json`, `summary.json`.", "", "## Versions", ""]
    lines += [f"- {k}: {v}" for k, v in s["versions"].items()]
    if len(s["run_versions"]) > 1 or s["run_versions"][0] != s["versions"]:
        lines += ["", f"Note: the runs were made with {len(s['run_versions'])} set(s) of versions; see runs/*.json."]
    return "\n".join(lines) + "\n"


def print_table(s: dict[str, Any]) -> None:
    last = str(s["checkpoints"][-1])
    print(f"\n{s['env_id']}: IQM over seeds, trailing {s['window']:,} steps before step {int(last):,} "
          f"(full table with 95 % intervals in results.md)")
    head = (f"{'agent':<15} {'input':<6} {'hparams':<8} {'collision':>9} {'current':>8} {'utility':>8} "
            f"{'steps<=' + format(s['threshold'], 'g'):>10} {'eval util':>10} {'eval coll':>10} {'s/run':>7}")
    print(head)
    print("-" * len(head))
    for g in s["groups"]:
        cp, ev = g["checkpoints"][last], g["eval"]
        st = g["steps_to_threshold"]
        print(f"{g['agent']:<15} {g['input']:<6} {g['hyperparams']:<8} {cp['collision_rate']['iqm']:>9.3f} "
              f"{cp['motor_current']['iqm']:>8.3f} {cp['utility']['iqm']:>8.3f} "
              f"{st['iqm']:>10,.0f} {ev['utility']['iqm']:>10.3f} {ev['collision_rate']['iqm']:>10.3f} "
              f"{g['wall_time_s']['mean']:>7.1f}")


COLORS = {"esmc": "C0", "esmc-euclidean": "C1", "esmc-exact": "C2", "ppo": "C3", "dqn": "C4", "random": "0.5"}


def plot(s: dict[str, Any], path: Path) -> None:
    """curves.png: collision rate, motor current and utility against env steps; one column per
    hyperparameter set of the baselines (the eSMC and random in every column); plain solid, stack dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hps = [hp for hp in ("zoo", "default") if any(g["hyperparams"] == hp for g in s["groups"])] or ["-"]
    fig, axes = plt.subplots(len(METRICS), len(hps), figsize=(6.5 * len(hps), 9), sharex=True, squeeze=False)
    for col, hp in enumerate(hps):
        for g in s["groups"]:
            if g["agent"] in SB3_ALGOS and g["hyperparams"] != hp:
                continue
            x = np.array(g["curves"]["step"])
            label = g["agent"] if g["agent"] not in SB3_ALGOS else f"{g['agent']} {g['input']}"
            for row, m in enumerate(METRICS):
                ax, cur = axes[row, col], g["curves"][m]
                ls = "--" if g["input"] == "stack" else "-"
                ax.plot(x, cur["iqm"], ls, color=COLORS[g["agent"]], label=label, lw=1.5)
                ax.fill_between(x, cur["low"], cur["high"], color=COLORS[g["agent"]], alpha=0.15, lw=0)
        for row, m in enumerate(METRICS):
            ax = axes[row, col]
            for c in s["checkpoints"]:
                ax.axvline(c, color="0.8", lw=0.8, ls=":")
            if m == "collision_rate":
                ax.axhline(s["threshold"], color="k", lw=0.8, ls=":")
            ax.set_ylabel(METRIC_LABELS[m])
            ax.grid(alpha=0.3)
        axes[0, col].set_title(f"baselines: {hp} hyperparameters" if hp != "-" else s["env_id"])
        axes[-1, col].set_xlabel("env steps (0.5 s each)")
        axes[0, col].legend(fontsize=8, ncol=2)
    fig.suptitle(f"{s['env_id']}: while learning, trailing {s['window']:,}-step means; IQM over seeds, 95 % band",
                 fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def write_report(records: list[dict[str, Any]], args: CompareArgs) -> dict[str, Any]:
    out = Path(args.out)
    summary = summarise(records, args)
    write_json(out / "summary.json", summary)
    write_json(out / "versions.json", summary["versions"])
    md = write_text(out / "results.md", results_markdown(summary))
    plot(summary, out / "curves.png")
    print_table(summary)
    print(f"\nwrote {md}, {out / 'curves.png'}, {out / 'summary.json'}, {out / 'runs'}/")
    return summary


# ------------------------------------------------------------------------------------------ main
def parse_args(argv: list[str] | None = None) -> CompareArgs:
    p = argparse.ArgumentParser(prog="python -m benchmarks.compare", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    d = CompareArgs()
    p.add_argument("--env", dest="env_id", metavar="ID",
                   help=f"the env (default {d.env_id}; RobotinoBox-v0 = the first release's drive)")
    p.add_argument("--agents", nargs="+", help=f"any of {', '.join(AGENTS)} (default: all)")
    p.add_argument("--steps", type=int, help=f"env steps per run (default {d.steps:,}; quick {QUICK['steps']})")
    p.add_argument("--seeds", type=int, help=f"seeds per agent (default {d.seeds}; quick {QUICK['seeds']})")
    p.add_argument("--first-seed", type=int, help="first seed (default 0)")
    p.add_argument("--jobs", type=int, help="runs in parallel processes (default 1)")
    p.add_argument("--out", type=Path, help=f"output folder (default {d.out}; quick {QUICK['out']})")
    p.add_argument("--hyperparams", nargs="+", choices=["zoo", "default"], help="for ppo/dqn (default: both)")
    p.add_argument("--inputs", nargs="+", choices=["plain", "stack"], help="for ppo/dqn (default: both)")
    p.add_argument("--checkpoints", nargs="+", type=int, help="env steps, besides the budget (default 1200 9600)")
    p.add_argument("--window", type=int, help=f"trailing window in env steps (default {d.window}; quick {QUICK['window']})")
    p.add_argument("--bin", type=int, help=f"env steps per saved curve point (default {d.bin}; quick {QUICK['bin']})")
    p.add_argument("--threshold", type=float, help=f"collision rate for steps-to-threshold (default {d.threshold})")
    p.add_argument("--eval-episodes", type=int, help=f"frozen-policy episodes (default {d.eval_episodes})")
    p.add_argument("--eval-steps", type=int, help=f"steps per evaluation episode (default {d.eval_steps})")
    p.add_argument("--eval-stochastic", dest="eval_deterministic", action="store_const", const=False,
                   help="evaluate with deterministic=False (default: deterministic, as SB3's evaluate_policy)")
    p.add_argument("--bootstrap-reps", type=int, help=f"bootstrap resamples (default {d.bootstrap_reps})")
    p.add_argument("--quick", action="store_true", help="smoke run: tiny budget, 2 seeds, well under a minute")
    p.add_argument("--replot", action="store_true", help="rewrite results.md and curves.png from the saved runs")
    ns = vars(p.parse_args(argv))
    given = {k: v for k, v in ns.items() if v is not None and k not in ("quick", "replot")}
    if ns.get("agents"):
        agents = [a for item in ns["agents"] for a in item.split(",") if a]
        bad = [a for a in agents if a not in AGENTS]
        if bad:
            p.error(f"unknown agent(s) {', '.join(bad)}; choose from {', '.join(AGENTS)}")
        given["agents"] = tuple(dict.fromkeys(agents))
    for key in ("hyperparams", "inputs", "checkpoints"):
        if key in given:
            given[key] = tuple(given[key])
    base = {**(QUICK if ns["quick"] else {}), **given}
    args = replace(d, **base, quick=ns["quick"], replot=ns["replot"])
    for f in ("steps", "seeds", "jobs", "window", "bin", "eval_episodes", "eval_steps", "bootstrap_reps"):
        if getattr(args, f) < 1:
            p.error(f"--{f.replace('_', '-')} must be at least 1")
    if args.steps % args.bin:
        p.error(f"--steps {args.steps} must be a multiple of --bin {args.bin}")
    import gymnasium as gym

    import robotino_env  # noqa: F401  registers RobotinoBox-v0/v1

    if args.env_id not in gym.registry:
        p.error(f"--env {args.env_id!r} is not a registered Gymnasium env (RobotinoBox: {', '.join(robotino_env.ENV_IDS)})")
    if not args.replot:
        for value in (min(args.window, args.steps), *checkpoints(args, args.steps)):
            if value % args.bin:
                p.error(f"the window and the checkpoints (clipped to --steps) must be multiples of --bin {args.bin}, "
                        f"got {value}")
        for agent in set(args.agents) & set(SB3_ALGOS):
            for hp in args.hyperparams:
                n_envs = sb3_kwargs(load_hyperparams(agent, hp, args.env_id))[1]
                if args.steps % n_envs:
                    p.error(f"--steps {args.steps} must be a multiple of {agent}'s n_envs = {n_envs} ({hp} hyperparams)")
    return args


def _collect_for_replot(args: CompareArgs) -> list[dict[str, Any]]:
    """The complete runs in ``--out``: those of budget ``--steps``, else those of the only budget there."""
    runs = Path(args.out) / "runs"
    records = [r for p in sorted(runs.glob("*.json")) if (r := load_record(p)) is not None]
    if not records:
        raise SystemExit(f"no complete runs in {runs}; run the comparison first")
    budgets = sorted({r["config"]["steps"] for r in records})
    if args.steps in budgets:
        return [r for r in records if r["config"]["steps"] == args.steps]
    if len(budgets) > 1:
        raise SystemExit(f"{runs} holds runs of budgets {budgets}; pick one with --steps")
    return records


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = parse_args(argv)
    out = Path(args.out)
    if args.replot:
        return write_report(_collect_for_replot(args), args)

    specs = run_specs(args)
    records: dict[str, dict] = {}
    todo = []
    for spec in specs:
        rec = load_record(out / "runs" / f"{spec.name}.json", spec)
        if rec is None:
            todo.append(spec)
        else:
            records[spec.name] = rec
    print(f"{len(specs)} runs of {args.steps:,} steps: {len(records)} complete (skipped), {len(todo)} to run, "
          f"{args.jobs} job(s); output in {out}")
    failures = []

    def done(spec: RunSpec, rec: dict | None, err: BaseException | None) -> None:
        k = len(records) + len(failures) + 1
        if err is not None:
            failures.append((spec.name, err))
            print(f"[{k}/{len(specs)}] {spec.name}: FAILED: {err!r}")
            return
        rec = load_record(out / "runs" / f"{spec.name}.json", spec)
        records[spec.name] = rec
        print(f"[{k}/{len(specs)}] {spec.name}: {rec['wall_time_s']['total']:.1f} s, "
              f"eval utility {rec['eval']['utility']:.3f}, collision {rec['eval']['collision_rate']:.3f}")

    if args.jobs > 1 and len(todo) > 1:
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ.setdefault(var, "1")  # inherited by the workers: one core each
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=args.jobs, mp_context=ctx) as pool:  # run_one limits torch
            futures = {pool.submit(run_one, spec, str(out), args.jobs): spec for spec in todo}
            for fut in as_completed(futures):
                err = fut.exception()
                done(futures[fut], None if err else fut.result(), err)
    else:
        for spec in todo:
            try:
                done(spec, run_one(spec, str(out), 1), None)
            except Exception as err:  # keep the other runs; the failed one reruns next time
                done(spec, None, err)
    if failures:
        raise SystemExit(f"{len(failures)} run(s) failed: {', '.join(n for n, _ in failures)}; "
                         "the complete ones are saved and are skipped on a rerun")
    return write_report([records[s.name] for s in specs], args)


if __name__ == "__main__":
    main()
