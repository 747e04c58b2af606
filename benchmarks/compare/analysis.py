"""Every number of the comparison's report, from the runs' saved data.

Per group (agent, input, hyperparams) and checkpoint c, from runs whose schedules fit c:

- ``trailing``: the mean of the last ``window`` steps before c, while learning;
- ``auc``: the area under the curve up to c, normalised per step (the mean over steps 1..c);
- ``eval``: the frozen model saved at c, deterministic and stochastic, on held-out seeds.

``source`` says where a checkpoint's numbers come from: ``budget`` (c is the run's budget),
``fitted`` (SB3: a run of its own with budget c; ``updates`` says how often it had trained by c,
which can be none: default PPO's first rollout is 2,048 steps), ``schedule-free`` (the eSMC and random: no
schedule, so step c of the long run is a run of budget c), ``schedule-bound`` (SB3 without fitted
runs: its schedules were set for the long budget; not a fair comparison at c).

Learning speed (``speed``, per horizon h: every checkpoint with more than one full window, and the
budget): ``first_crossing`` (the first trailing window at or below the threshold) and ``sustained``
(the first step after which every later window up to h stays there), from the runs whose schedule
fits h: SB3's fitted runs of budget h, the eSMC's, MFEC's and random's long runs cut at h; at the
long budget SB3's values are ``schedule-bound`` (its exploration schedule was stretched over the long
budget). Every row is measured over the same horizon, since staying below a level for 9,600 steps is
easier than for 50,000. Runs that never get there are censored: the count that did comes first, then
the median that respects them (``stats.censored_median``; beyond the horizon where half did not);
the IQM, which counts them at the horizon, is kept in the summary as a lower bound. ``curves_fitted``:
the curves of the same runs up to each h below the budget. Comparisons: paired differences over seeds
and rliable's probability of improvement of each eSMC variant over every other group. Statistics:
IQM with 95 % stratified-bootstrap intervals (``benchmarks/stats.py``; one task, so the plain
percentile bootstrap over seeds, whose intervals tend to be narrow at 10 seeds).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from benchmarks import stats, sweep
from benchmarks.common import library_versions
from benchmarks.compare.config import (AGENTS, ESMC_METRICS, EVAL_MODES, METRIC_SIGN, METRICS, SB3_ALGOS,
                                       SCHEDULE_FREE, CompareArgs)
from benchmarks.compare.runs import CompareRun, checkpoints

#: the scores compared pairwise and in the profiles: (label, where in a group's per-seed values)
SCORES = {
    "collision_final": ("collision rate, last window", "collision_rate"),
    "collision_auc": ("collision rate, AUC over the budget", "collision_rate"),
    "utility_final": ("utility, last window", "utility"),
    "utility_auc": ("utility, AUC over the budget", "utility"),
    "eval_collision": ("frozen collision rate (deterministic) at the budget", "collision_rate"),
}


def sb3_updates(agent: str, params: dict[str, Any], step: int) -> int | None:
    """How often an SB3 run had trained before env step ``step`` (the model saved there, and the
    behaviour up to it; None: not SB3). PPO trains after each full rollout of n_steps x n_envs steps,
    DQN every ``train_freq`` steps once past ``learning_starts``; a training due at ``step`` itself comes
    after the checkpoint's save (and at the budget learning stops first)."""
    n_envs = int(params.get("n_envs", 1))
    if agent == "ppo":
        return (step - 1) // (int(params.get("n_steps", 2048)) * n_envs)
    if agent == "dqn":
        freq = params.get("train_freq", 4)
        freq = int(freq[0] if isinstance(freq, (list, tuple)) else freq) * n_envs
        starts = int(params.get("learning_starts", 100))
        return sum(1 for k in range(1, (step - 1) // freq + 1) if k * freq > starts)
    return None


SPEED_MEASURES = (("first_crossing", stats.steps_to_threshold), ("sustained", stats.sustained_threshold))


def speed_horizons(args: CompareArgs) -> list[int]:
    """The horizons of the learning-speed measures: every checkpoint with more than one full window
    before it (a checkpoint of one window has a single value to cross with) and the budget."""
    window = min(args.window, args.steps)
    return [c for c in checkpoints(args) if c > window or c == args.steps]


def _speed_source(agent: str, h: int, budget: int, main: dict, by_budget: dict, seeds: list[int]) -> tuple[dict, str]:
    """Whose curves give the learning speed over the first ``h`` steps: the runs of budget ``h`` (their
    own budget, or fitted SB3 runs), the long runs cut at ``h`` (no schedule), or, for SB3 without fitted
    runs of that budget and at the long budget itself, the long runs, whose exploration and learning-rate
    schedules were stretched over the long budget: ``schedule-bound``."""
    if agent in SCHEDULE_FREE:
        return main, "budget" if h == budget else "schedule-free"
    if h < budget and h in by_budget and sorted(by_budget[h]) == seeds:
        return by_budget[h], "fitted"
    return main, "schedule-bound"


def _speed(fn, ends: np.ndarray, rows: np.ndarray, wb: int, threshold: float, horizon: int, reps: int) -> dict[str, Any]:
    """Steps to the threshold within ``horizon`` per seed: how many runs got there (first), and the median
    over runs that respects the ones that did not (censored: beyond the horizon; ``stats.censored_median``),
    with the IQM that counts those at the horizon (a lower bound where any did not)."""
    hits = [fn(ends, row, wb, threshold, horizon) for row in rows]
    steps = np.array([h[0] for h in hits], float)
    reached = np.array([h[1] for h in hits], bool)
    med, lo, hi = stats.censored_median(steps, reached, reps=reps, seed=0)
    return {**_estimate(steps, reps), "reached": int(reached.sum()), "runs": len(hits), "horizon": int(horizon),
            "censored": int((~reached).sum()), "median": _finite(med), "median_low": _finite(lo),
            "median_high": _finite(hi), "per_seed_reached": reached.tolist()}


def _finite(x: float) -> float | None:
    """None for +inf ("beyond the horizon"), so that the summary stays strict JSON."""
    return None if np.isinf(x) else float(x)


def _curves(ends: np.ndarray, curves: dict[str, np.ndarray], wb: int, reps: int) -> dict[str, Any]:
    out: dict[str, Any] = {"step": np.asarray(ends).tolist()}
    for m in METRICS:
        mid, lo, hi = stats.curve_interval(stats.trailing_mean(curves[m], wb), reps=min(reps, 1000))
        out[m] = {"iqm": mid.tolist(), "low": lo.tolist(), "high": hi.tolist()}
    return out


def dqn_target_updates(agent: str, params: dict[str, Any], step: int) -> int | None:
    """How often a DQN run had copied its online network into the target network before env step
    ``step`` (SB3: every ``target_update_interval`` env steps, counted over all envs); None: not DQN. At 0
    the TD targets still come from the network's initial random weights."""
    if agent != "dqn":
        return None
    n_envs = int(params.get("n_envs", 1))
    every = max(int(params.get("target_update_interval", 10_000)) // n_envs, 1) * n_envs
    return (step - 1) // every


def _estimate(values: np.ndarray, reps: int) -> dict[str, Any]:
    mid, lo, hi = stats.interval_estimate(values, reps=reps, seed=0)
    return {"iqm": mid, "low": lo, "high": hi, "per_seed": [float(v) for v in values]}


def group_key(run: CompareRun) -> tuple[str, str, str]:
    return run.agent, run.input, run.hyperparams


def _order(key: tuple[str, str, str]) -> tuple:
    agent, inp, hp = key
    return AGENTS.index(agent), hp != "zoo", inp


def summarise(records: dict[CompareRun, dict[str, Any]], args: CompareArgs) -> dict[str, Any]:
    """:param records: the complete runs' records (with ``"curve"``), by run."""
    budget, bin_size, reps = args.steps, args.bin, args.bootstrap_reps
    window = min(args.window, budget)
    cps = checkpoints(args)
    for value, what in [(window, "the window"), *[(c, "checkpoint") for c in cps]]:
        if value % bin_size:
            raise ValueError(f"{what} {value} is not a multiple of the bin of {bin_size} steps")
    wb = window // bin_size
    groups: dict[tuple, dict[int, dict[int, dict]]] = {}  # key -> steps -> seed -> record
    for run, rec in records.items():
        groups.setdefault(group_key(run), {}).setdefault(run.steps, {})[run.seed] = rec
    out_groups = []
    for key in sorted(groups, key=_order):
        agent, inp, hp = key
        by_budget = groups[key]
        main = by_budget.get(budget, {})
        if not main:
            continue
        seeds = sorted(main)
        g: dict[str, Any] = {"agent": agent, "input": inp, "hyperparams": hp, "seeds": seeds, "checkpoints": {},
                             "n_envs": main[seeds[0]]["n_envs"]}
        main_curves = {m: np.stack([main[s]["curve"][m] for s in seeds]) for m in METRICS}
        for c in cps:
            if c == budget:
                src, recs = "budget", main
            elif agent in SCHEDULE_FREE:
                src, recs = "schedule-free", main
            elif c in by_budget and sorted(by_budget[c]) == seeds:
                src, recs = "fitted", by_budget[c]
            else:
                src, recs = "schedule-bound", main
            nb = c // bin_size
            w = min(wb, nb)
            curves = {m: np.stack([recs[s]["curve"][m][:nb] for s in seeds]) for m in METRICS}
            first = recs[seeds[0]]["config"]
            cp = {"source": src, "updates": sb3_updates(agent, first.get("agent_params", {}), c),
                  "target_updates": dqn_target_updates(agent, first.get("agent_params", {}), c),
                  "trailing": {m: _estimate(curves[m][:, nb - w:nb].mean(axis=1), reps) for m in METRICS},
                  "auc": {m: _estimate(stats.area_under_curve(curves[m], nb), reps) for m in METRICS},
                  "eval": {mode: {m: _estimate(np.array([recs[s]["eval"][str(c)][mode][m] for s in seeds]), reps)
                                  for m in METRICS} for mode in EVAL_MODES}}
            g["checkpoints"][str(c)] = cp
        ends = main[seeds[0]]["curve"]["step"]
        g["speed"], g["curves_fitted"] = {}, {}
        for h in speed_horizons(args):
            recs, src = _speed_source(agent, h, budget, main, by_budget, seeds)
            nb = h // bin_size
            rows = np.stack([recs[s]["curve"]["collision_rate"][:nb] for s in seeds])
            params = recs[seeds[0]]["config"].get("agent_params", {})
            g["speed"][str(h)] = {"source": src, "updates": sb3_updates(agent, params, h),
                                  "target_updates": dqn_target_updates(agent, params, h),
                                  **{kind: _speed(fn, ends[:nb], rows, wb, args.threshold, h, reps)
                                     for kind, fn in SPEED_MEASURES}}
            if h < budget:
                cut = {m: np.stack([recs[s]["curve"][m][:nb] for s in seeds]) for m in METRICS}
                g["curves_fitted"][str(h)] = _curves(ends[:nb], cut, wb, reps)
        g["first_crossing"], g["sustained"] = (g["speed"][str(budget)][k] for k, _ in SPEED_MEASURES)
        g["scores"] = _scores(g, str(budget))
        wall = {k: np.array([main[s]["wall_time_s"][k] for s in seeds]) for k in ("warmup", "learn", "eval", "total")}
        g["wall_time_s"] = {k: float(v.mean()) for k, v in wall.items()}
        g["wall_time_s"]["per_run"] = wall["total"].tolist()
        g["learn_steps_per_s"] = float(np.mean([main[s]["learn_steps_per_s"] for s in seeds]))
        g["curves"] = _curves(ends, main_curves, wb, reps)
        out_groups.append(g)
    if not out_groups:
        raise ValueError(f"no complete runs of budget {budget:,}")
    versions = {json.dumps(r["versions"], sort_keys=True) for r in records.values()}
    codes = {}  # one fingerprint per code version: the same hashes from two checkouts are one version
    for r in records.values():
        shared = {k: v for k, v in r["code"].items() if k in sweep.SHARED_PARTS}
        codes.setdefault(json.dumps(sweep.code_hashes(shared), sort_keys=True), shared)
    return {"env_id": args.env_id, "env_kwargs": json.loads(args.env_kwargs), "budget": budget, "bin": bin_size,
            "window": window, "checkpoints": cps, "threshold": args.threshold, "bootstrap_reps": reps,
            "confidence": 0.95, "eval_episodes": args.eval_episodes, "eval_steps": args.eval_steps,
            "speed_horizons": speed_horizons(args),
            "runs": len(records), "versions": library_versions(),
            "run_versions": [json.loads(v) for v in sorted(versions)], "code": [codes[k] for k in sorted(codes)],
            "code_now": sweep.code_fingerprint(),
            "runs_other_code": sum(not sweep.same_code(r, run=run) for run, r in records.items()),
            "groups": out_groups, "comparisons": compare_groups(out_groups, reps)}


def _scores(g: dict[str, Any], last: str) -> dict[str, dict[int, float]]:
    """Per-seed values of the compared scores (seed -> value)."""
    cp = g["checkpoints"][last]
    pick = {"collision_final": cp["trailing"]["collision_rate"], "collision_auc": cp["auc"]["collision_rate"],
            "utility_final": cp["trailing"]["utility"], "utility_auc": cp["auc"]["utility"],
            "eval_collision": cp["eval"]["deterministic"]["collision_rate"]}
    return {k: dict(zip(g["seeds"], e["per_seed"])) for k, e in pick.items()}


def label(g: dict[str, Any]) -> str:
    if g["agent"] in SB3_ALGOS:
        return f"{g['agent']} {g['input']} {g['hyperparams']}"
    return g["agent"]


def compare_groups(groups: list[dict[str, Any]], reps: int) -> list[dict[str, Any]]:
    """Each eSMC variant against every other group, on each score: the paired difference (eSMC minus
    other, over the seeds both have) and the probability that the eSMC is better (signed per score)."""
    out = []
    for a in (g for g in groups if g["agent"] in ESMC_METRICS):
        for b in groups:
            if b is a:
                continue
            row: dict[str, Any] = {"esmc": label(a), "other": label(b), "scores": {}}
            for key, (_, metric) in SCORES.items():
                xa, xb = a["scores"][key], b["scores"][key]
                common = sorted(set(xa) & set(xb))
                if not common:
                    continue
                x, y = np.array([xa[s] for s in common]), np.array([xb[s] for s in common])
                d = stats.paired_difference(x, y, reps=reps, seed=0)
                sign = METRIC_SIGN[metric]
                p = stats.probability_of_improvement(sign * np.array(list(xa.values())),
                                                     sign * np.array(list(xb.values())), reps=reps, seed=0)
                row["scores"][key] = {"difference": {"mean": d[0], "low": d[1], "high": d[2]},
                                      "pairs": len(common),
                                      "p_improvement": {"p": p[0], "low": p[1], "high": p[2]}}
            out.append(row)
    return out
