"""results.md and the printed table, from the summary."""

from __future__ import annotations

from typing import Any

from benchmarks import sweep
from benchmarks.compare.analysis import SCORES, label

SOURCE_NOTE = {
    "budget": "the runs' own budget",
    "fitted": "SB3 runs of their own with this budget (schedules fit it); n updates = how often they had "
              "trained by then (0: the learner had not started, e.g. default PPO's first rollout is 2,048 steps)",
    "schedule-free": "step c of the long runs, which equals a run of budget c (no schedule)",
    "schedule-bound": "step c of the long runs, whose schedules were set for the full budget: NOT a fair comparison",
}


def cell(e: dict[str, float] | None, fmt: str = ".3f") -> str:
    """IQM [interval]; the value alone for a single seed (its "interval" would be the value)."""
    if e is None:
        return "-"
    if len(e.get("per_seed", ())) == 1:
        return f"{e['iqm']:{fmt}}"
    return f"{e['iqm']:{fmt}} [{e['low']:{fmt}}, {e['high']:{fmt}}]"


def _steps(e: dict[str, Any]) -> str:
    return f"{cell(e, ',.0f')} ({e['reached']}/{e['runs']})"


def results_markdown(s: dict[str, Any]) -> str:
    n_seeds = sorted({len(g["seeds"]) for g in s["groups"]})
    env = s["env_id"] + (f" with {s['env_kwargs']}" if s["env_kwargs"] else "")
    lines = [f"# eSMC vs Stable-Baselines3 on {env}", "",
             f"Budget {s['budget']:,} env steps per run (all parallel envs counted; 1 step = 0.5 s simulated), "
             f"{'/'.join(map(str, n_seeds))} seeds per row, {s['runs']} runs. Values: interquartile mean over "
             f"seeds [95 % stratified-bootstrap percentile interval, {s['bootstrap_reps']:,} resamples].", "",
             f"Per checkpoint c: *window* = mean of the last {s['window']:,} steps before c while learning; *AUC* = "
             "area under the curve up to c, per step (the mean over steps 1..c); *frozen* = the model saved at c, "
             f"evaluated without learning on {s['eval_episodes']} episodes of {s['eval_steps']:,} steps from "
             "seeds no run learned on (det = deterministic, sto = stochastic). *source*: where c's numbers come "
             "from:", ""]
    lines += [f"- `{k}`: {v}" for k, v in SOURCE_NOTE.items() if any(
        g["checkpoints"][str(c)]["source"] == k for g in s["groups"] for c in s["checkpoints"])]
    for c in s["checkpoints"]:
        lines += ["", f"## Checkpoint {c:,} steps ({c / 120:.3g} simulated min)", "",
                  "| agent | input | hyperparams | source | collision, window | collision, AUC | current (A), window "
                  "| utility, window | utility, AUC | frozen det collision | frozen det utility | frozen sto collision "
                  "| frozen sto utility |", "|" + "---|" * 13]
        for g in s["groups"]:
            cp = g["checkpoints"][str(c)]
            t, a, det, sto = cp["trailing"], cp["auc"], cp["eval"]["deterministic"], cp["eval"]["stochastic"]
            src = cp["source"] + ("" if cp.get("updates") is None else
                                  f", {cp['updates']} update{'s' if cp['updates'] != 1 else ''}")
            lines.append("| " + " | ".join([
                g["agent"], g["input"], g["hyperparams"], src, cell(t["collision_rate"]),
                cell(a["collision_rate"]), cell(t["motor_current"]), cell(t["utility"]), cell(a["utility"]),
                cell(det["collision_rate"]), cell(det["utility"]), cell(sto["collision_rate"]),
                cell(sto["utility"])]) + " |")
    lines += ["", f"## Learning speed and cost (runs of {s['budget']:,} steps)", "",
              f"Steps to collision rate <= {s['threshold']:g}, over trailing windows of {s['window']:,} steps (full "
              "windows only; a run that never gets there counts as the budget; in brackets the runs that did): "
              "*first crossing* = the first window at or below it; *sustained* = the first step after which every "
              "later window stays at or below it. Wall time per run: warm-up (imports, the eSMC's compile: apart), "
              "learning (without model saves), frozen evaluation.", "",
              "| agent | input | hyperparams | n_envs | first crossing | sustained | warm-up (s) | learn (s) "
              "| eval (s) | learn steps/s |", "|" + "---|" * 10]
    for g in s["groups"]:
        w = g["wall_time_s"]
        lines.append("| " + " | ".join([
            g["agent"], g["input"], g["hyperparams"], str(g["n_envs"]), _steps(g["first_crossing"]),
            _steps(g["sustained"]), f"{w['warmup']:.1f}", f"{w['learn']:.1f}", f"{w['eval']:.1f}",
            f"{g['learn_steps_per_s']:.0f}"]) + " |")
    lines += ["", "## eSMC against every other row", "",
              "Difference: eSMC minus the other, mean over the seeds both have [95 % bootstrap interval over "
              "the pairs]. P: rliable's probability of improvement, the share of pairs of runs (one each) in "
              "which the eSMC is better (lower collision rate, higher utility) [95 % stratified-bootstrap "
              "interval]; 0.5 = no difference.", ""]
    keys = ["collision_final", "collision_auc", "utility_final", "utility_auc"]
    lines += ["| eSMC | other | " + " | ".join(f"{SCORES[k][0]}: difference; P" for k in keys) + " |",
              "|" + "---|" * (2 + len(keys))]
    for row in s["comparisons"]:
        cells = []
        for k in keys:
            e = row["scores"].get(k)
            if e is None:
                cells.append("-")
                continue
            d, p = e["difference"], e["p_improvement"]
            cells.append(f"{d['mean']:+.3f} [{d['low']:+.3f}, {d['high']:+.3f}]; {p['p']:.2f} [{p['low']:.2f}, "
                         f"{p['high']:.2f}]")
        lines.append(f"| {row['esmc']} | {row['other']} | " + " | ".join(cells) + " |")
    lines += ["", "Inputs: `plain` = the env's 16 channels; `stack` = `ContextStack(history=3)`, the last 4 "
              "observations each with the one-hot of the action that led to it (the eSMC's context). "
              "Hyperparams: `zoo` = the RL Zoo's tuned CartPole-v1 values, `default` = SB3's defaults "
              "(`benchmarks/hyperparams/*.yml`); `paper` = the eSMC's published settings.", "",
              "Figures: `curves.png` (trailing-window means; line = IQM over seeds, band = 95 % interval), "
              "`profile.png` (performance profiles at the budget). Data: `runs/*.csv` (per-seed curves in bins "
              f"of {s['bin']} steps), `runs/*.json`, `runs/*.model*.zip` (the saved models), `summary.json`, "
              "`sweep.json` (the settings `--replot` reuses).", "", "## Versions", ""]
    lines += [f"- {k}: {v}" for k, v in s["versions"].items()]
    hashes = [sweep.code_hashes(c) for c in s["code"]]
    other = s.get("runs_other_code")
    if other is None:  # a summary written before fingerprint version 2
        other = 0 if hashes == [sweep.code_hashes(s["code_now"])] else s["runs"]
    lines += ["", "Made by (SHA-256 of the modules of esmc_agent and robotino_env a simulated run imports, of the "
              "model files, of the result-changing library versions; `code` in runs/*.json): "
              + "; ".join(", ".join(f"{k} {v}" for k, v in h.items()) for h in hashes)
              + ("." if not other else f". {other} of the {s['runs']} runs were made by other code, model files or "
                 "libraries than a run now would use (a run now would rerun them).")]
    if len(s["run_versions"]) > 1 or s["run_versions"][0] != s["versions"]:
        lines += ["", f"Note: the runs were made with {len(s['run_versions'])} set(s) of library versions; see runs/*.json."]
    return "\n".join(lines) + "\n"


def print_table(s: dict[str, Any]) -> None:
    last = str(s["checkpoints"][-1])
    print(f"\n{s['env_id']}: IQM over seeds at the budget {int(last):,} (window = trailing {s['window']:,} steps; "
          "95 % intervals and every checkpoint in results.md)")
    head = (f"{'agent':<22} {'coll win':>8} {'coll AUC':>8} {'util win':>8} {'util AUC':>8} "
            f"{'sustained':>10} {'frozen coll':>11} {'learn s':>8}")
    print(head)
    print("-" * len(head))
    for g in s["groups"]:
        cp = g["checkpoints"][last]
        t, a = cp["trailing"], cp["auc"]
        st = g["sustained"]
        print(f"{label(g):<22} {t['collision_rate']['iqm']:>8.3f} {a['collision_rate']['iqm']:>8.3f} "
              f"{t['utility']['iqm']:>8.3f} {a['utility']['iqm']:>8.3f} "
              f"{st['iqm']:>10,.0f} {cp['eval']['deterministic']['collision_rate']['iqm']:>11.3f} "
              f"{g['wall_time_s']['learn']:>8.1f}")


def short_table(s: dict[str, Any]) -> str:
    """The README's table: per row, at the paper's 80 minutes (9,600 steps, if a checkpoint) and at
    the budget: collision rate (window, AUC), utility (window), the sustained threshold, the frozen
    deterministic collision rate."""
    budget = str(s["budget"])
    mid = "9600" if 9600 in s["checkpoints"] and s["budget"] != 9600 else None
    head = ["agent", "input", "hyperparams"]
    if mid:
        head += ["collision @9,600 (window)", "collision AUC @9,600"]
    head += [f"collision @{s['budget']:,} (window)", f"collision AUC @{s['budget']:,}", f"utility @{s['budget']:,}",
             f"steps to sustained collision <= {s['threshold']:g}", "frozen det collision"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in s["groups"]:
        row = [g["agent"], g["input"], g["hyperparams"]]
        if mid:
            cp = g["checkpoints"][mid]
            row += [cell(cp["trailing"]["collision_rate"]), cell(cp["auc"]["collision_rate"])]
        cp = g["checkpoints"][budget]
        st = g["sustained"]
        sustained = "never" if st["reached"] == 0 else f"{st['iqm']:,.0f} ({st['reached']}/{st['runs']})"
        row += [cell(cp["trailing"]["collision_rate"]), cell(cp["auc"]["collision_rate"]), cell(cp["trailing"]["utility"]),
                sustained, cell(cp["eval"]["deterministic"]["collision_rate"])]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"
