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
    """Learning speed: how many runs got there first, then the median that respects the censored ones
    [its bootstrap interval]; "> h" where it lies beyond the horizon h."""
    def v(x):
        return f"> {e['horizon']:,}" if x is None else f"{x:,.0f}"

    head = f"{e['reached']}/{e['runs']}"
    if e["reached"] == 0:
        return f"{head}, never"
    if e["runs"] == 1:
        return f"{head}, {v(e['median'])}"
    return f"{head}, median {v(e['median'])} [{v(e['median_low'])}, {v(e['median_high'])}]"


def _source(entry: dict[str, Any]) -> str:
    src = entry["source"]
    if entry.get("updates") is not None:
        src += f", {entry['updates']:,} update{'s' if entry['updates'] != 1 else ''}"
    if entry.get("target_updates") is not None:
        src += f", {entry['target_updates']:,} target update{'s' if entry['target_updates'] != 1 else ''}"
    return src


def results_markdown(s: dict[str, Any]) -> str:
    n_seeds = sorted({len(g["seeds"]) for g in s["groups"]})
    env = s["env_id"] + (f" with {s['env_kwargs']}" if s["env_kwargs"] else "")
    lines = [f"# eSMC vs Stable-Baselines3 on {env}", "",
             f"Budget {s['budget']:,} env steps per run (all parallel envs counted; 1 step = 0.5 s simulated), "
             f"{'/'.join(map(str, n_seeds))} seeds per row, {s['runs']} runs. Values: interquartile mean over "
             f"seeds [95 % stratified-bootstrap percentile interval, {s['bootstrap_reps']:,} resamples; with one "
             "task (one env) that is the plain percentile bootstrap over seeds, whose intervals tend to be "
             "narrow at 10 seeds].", "",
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
            src = _source(cp)
            lines.append("| " + " | ".join([
                g["agent"], g["input"], g["hyperparams"], src, cell(t["collision_rate"]),
                cell(a["collision_rate"]), cell(t["motor_current"]), cell(t["utility"]), cell(a["utility"]),
                cell(det["collision_rate"]), cell(det["utility"]), cell(sto["collision_rate"]),
                cell(sto["utility"])]) + " |")
    horizons = s.get("speed_horizons", [s["budget"]])
    lines += ["", "## Learning speed", "",
              f"Steps until the trailing {s['window']:,}-step collision rate is at or below {s['threshold']:g}, within "
              "the first h steps (full windows only): *first crossing* = the first window at or below it; "
              "*sustained* = the first step after which every later window up to h stays at or below it. Each "
              "cell: the runs that got there within h, then the median over all runs [95 % bootstrap "
              "interval], which counts the others as beyond h (censored; \"> h\" where half did not). Every "
              "row over the same horizon, from runs whose schedule fits it (*source*): SB3's `fitted` runs of "
              "budget h; the eSMC's, MFEC's and random's long runs cut at h (`schedule-free`). At the long "
              "budget, SB3's values are `schedule-bound`: its exploration schedule was stretched over that "
              "budget (DQN's epsilon decays over 10 % or 16 % of it). DQN with `target_update_interval` above h "
              "(SB3's default 10,000) never updates its target network within h (0 target updates): its TD "
              "targets come from the initial random network.", ""]
    for h in horizons:
        lines += [f"### Within {h:,} steps ({h / 120:.3g} simulated min)", "",
                  "| agent | input | hyperparams | source | first crossing | sustained |", "|" + "---|" * 6]
        for g in s["groups"]:
            sp = g.get("speed", {}).get(str(h))
            if sp is None:
                continue
            lines.append("| " + " | ".join([g["agent"], g["input"], g["hyperparams"], _source(sp),
                                            _steps(sp["first_crossing"]), _steps(sp["sustained"])]) + " |")
        lines.append("")
    lines += [f"## Cost (runs of {s['budget']:,} steps)", "",
              "Wall time per run: warm-up (imports, the eSMC's compile: apart), learning (without model saves), "
              "frozen evaluation.", "",
              "| agent | input | hyperparams | n_envs | warm-up (s) | learn (s) | eval (s) | learn steps/s |",
              "|" + "---|" * 8]
    for g in s["groups"]:
        w = g["wall_time_s"]
        lines.append("| " + " | ".join([
            g["agent"], g["input"], g["hyperparams"], str(g["n_envs"]), f"{w['warmup']:.1f}", f"{w['learn']:.1f}",
            f"{w['eval']:.1f}", f"{g['learn_steps_per_s']:.0f}"]) + " |")
    lines += ["", "## eSMC against every other row", "",
              "Difference: eSMC minus the other, mean over the seeds both have [95 % bootstrap interval over "
              "the pairs]. P: rliable's (unpaired) probability of improvement, the share of all pairs of runs "
              "(one of each row, any seeds) in which the eSMC is better (lower collision rate, higher utility) "
              "[95 % bootstrap interval; with one task the \"stratified\" bootstrap is the plain percentile "
              "bootstrap over the seeds, which tends to give narrow intervals at 10 seeds]; 0.5 = no difference.", ""]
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
              "(`benchmarks/hyperparams/*.yml`); `paper` = each method's published settings (the eSMC: Maye & "
              "Engel; MFEC: Blundell et al. 2016, with our windowed write-back, `benchmarks/mfec.py`).", "",
              "Figures: `curves.png` (trailing-window means; line = IQM over seeds, band = 95 % interval), "
              "`profile.png` (performance profiles at the budget). Data: `runs/*.csv` (per-seed curves in bins "
              f"of {s['bin']} steps), `runs/*.json`, `runs/*.model*.zip` (the saved models), `summary.json`, "
              "`sweep.json` (the settings `--replot` reuses).", "", "## Versions", ""]
    lines += [f"- {k}: {v}" for k, v in s["versions"].items()]
    hashes = [sweep.code_hashes(c) for c in s["code"]]
    other = s.get("runs_other_code")
    if other is None:  # a summary written before fingerprint version 2
        other = 0 if hashes == [sweep.code_hashes(s["code_now"])] else s["runs"]
    lines += ["", "Made by (SHA-256 of the modules of esmc_agent and robotino_env a simulated run imports and of "
              "the model files; the result-changing library versions are in `code` in runs/*.json): "
              + "; ".join(", ".join(f"{k} {v}" for k, v in h.items()) for h in hashes)
              + ("." if not other else f". {other} of the {s['runs']} runs were made by other code, model files or "
                 "libraries than a run now would use (a run now would rerun them).")]
    if len(s["run_versions"]) > 1 or s["run_versions"][0] != s["versions"]:
        lines += ["", f"Note: the runs were made with {len(s['run_versions'])} set(s) of library versions; see runs/*.json."]
    return "\n".join(lines) + "\n"


def _speed_at(s: dict[str, Any]) -> str:
    """The learning-speed horizon the short tables show: the longest one below the budget, else the budget."""
    below = [h for h in s.get("speed_horizons", []) if h < s["budget"]]
    return str(below[-1] if below else s["budget"])


def _median(e: dict[str, Any]) -> str:
    if e["reached"] == 0:
        return "never"
    return f"> {e['horizon']:,}" if e["median"] is None else f"{e['median']:,.0f}"


def print_table(s: dict[str, Any]) -> None:
    last = str(s["checkpoints"][-1])
    h = _speed_at(s)
    print(f"\n{s['env_id']}: IQM over seeds at the budget {int(last):,} (window = trailing {s['window']:,} steps; "
          f"sustained: runs that got there within {int(h):,} steps, and their censored median; 95 % intervals and "
          "every checkpoint in results.md)")
    head = (f"{'agent':<22} {'coll win':>8} {'coll AUC':>8} {'util win':>8} {'util AUC':>8} "
            f"{'sustained':>16} {'frozen coll':>11} {'learn s':>8}")
    print(head)
    print("-" * len(head))
    for g in s["groups"]:
        cp = g["checkpoints"][last]
        t, a = cp["trailing"], cp["auc"]
        st = g["speed"][h]["sustained"] if "speed" in g else g["sustained"]
        sus = f"{st['reached']}/{st['runs']} {_median(st)}" if "median" in st else f"{st['iqm']:,.0f}"
        print(f"{label(g):<22} {t['collision_rate']['iqm']:>8.3f} {a['collision_rate']['iqm']:>8.3f} "
              f"{t['utility']['iqm']:>8.3f} {a['utility']['iqm']:>8.3f} "
              f"{sus:>16} {cp['eval']['deterministic']['collision_rate']['iqm']:>11.3f} "
              f"{g['wall_time_s']['learn']:>8.1f}")


def short_table(s: dict[str, Any]) -> str:
    """The README's table: per row, at the paper's 80 minutes (9,600 steps, if a checkpoint) and at the
    budget: collision rate (window, AUC), utility (window); the learning speed within the longest
    horizon below the budget (from runs whose schedule fits it; its source), and within the budget
    (SB3's marked schedule-bound); the frozen deterministic collision rate."""
    budget = str(s["budget"])
    mid = "9600" if 9600 in s["checkpoints"] and s["budget"] != 9600 else None
    h = _speed_at(s)
    head = ["agent", "input", "hyperparams"]
    if mid:
        head += ["collision @9,600 (window)", "collision AUC @9,600"]
    head += [f"collision @{s['budget']:,} (window)", f"collision AUC @{s['budget']:,}", f"utility @{s['budget']:,}"]
    if h != budget:
        head += [f"first collision <= {s['threshold']:g} within {int(h):,}",
                 f"sustained <= {s['threshold']:g} within {int(h):,}", "source"]
    head += [f"sustained within {s['budget']:,}", "frozen det collision"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in s["groups"]:
        row = [g["agent"], g["input"], g["hyperparams"]]
        if mid:
            cp = g["checkpoints"][mid]
            row += [cell(cp["trailing"]["collision_rate"]), cell(cp["auc"]["collision_rate"])]
        cp = g["checkpoints"][budget]
        row += [cell(cp["trailing"]["collision_rate"]), cell(cp["auc"]["collision_rate"]), cell(cp["trailing"]["utility"])]
        if h != budget:
            sp = g["speed"][h]
            row += [_steps(sp["first_crossing"]), _steps(sp["sustained"]), _source(sp)]
        sb = g["speed"][budget]
        row += [f"{sb['sustained']['reached']}/{sb['sustained']['runs']}, {_median(sb['sustained'])}"
                + (" (schedule-bound)" if sb["source"] == "schedule-bound" else ""),
                cell(cp["eval"]["deterministic"]["collision_rate"])]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"
