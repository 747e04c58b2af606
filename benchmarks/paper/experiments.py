"""Each figure: the runs it needs, its numbers from their saved data, and its printed summary.

``build_<fig>(args)`` reads only saved run data (so ``--replot`` is the same code path) and returns the
JSON-able dict that ``figures.py`` draws and ``figN.json`` stores.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np

from benchmarks.paper import analysis as A
from benchmarks.paper.config import (FAILING, FIG5_SEQUENCES, FIG7_SEQUENCES, LEVELS, METRICS, STEPS_PER_MIN,
                                     PaperArgs)
from benchmarks.paper.runs import BaseRun, FailureRun, Run, load_data


def _stride(steps: int) -> int:
    return max(1, steps // 960)  # about 1,000 points per curve


def _epochs(minutes: float) -> int:
    return int(round(minutes * STEPS_PER_MIN))


# ------------------------------------------------------------------------------------ which runs
def runs_for(fig: str, args: PaperArgs) -> list[Run]:
    seeds, steps = args.seed_list, args.steps
    if fig == "fig3":
        return [BaseRun("correlation", "raw", seeds[0], steps, args.env_id)]
    if fig == "fig4":
        return [BaseRun(m, args.fig4_input, s, steps, args.env_id) for m in METRICS for s in seeds]
    if fig == "fig5":
        return [BaseRun("correlation", "raw", s, steps, args.env_id) for s in seeds]
    if fig == "fig6":
        return [BaseRun("correlation", f"ir{lv}", s, steps, args.env_id) for lv in LEVELS for s in seeds]
    if fig == "fig7":
        return [FailureRun(s, steps, args.after_steps, args.fail_start_min * 60.0, args.fail_end_min * 60.0,
                           args.record_every, args.env_id) for s in seeds]
    raise ValueError(f"unknown figure {fig!r}")


def _first_last(series: list[dict[str, np.ndarray]], steps: int, window: int) -> dict[str, Any]:
    return {"first": A.window_values(series, 0, window), "last": A.window_values(series, steps - window, steps)}


# ------------------------------------------------------------------------------------ Fig. 3
def build_fig3(args: PaperArgs) -> dict[str, Any]:
    (run,) = runs_for("fig3", args)
    d = load_data(run, args.out)
    e = d["epochs"]
    span = min(_epochs(args.fig3_span_min), run.steps)
    late = max(0, min(_epochs(args.fig3_late_min), run.steps - span))
    windows = {"early": (0, span), "late": (late, late + span)}
    out: dict[str, Any] = {"run": run.name, "seed": run.seed, "arena_size": d["arena_size"], "windows": {}}
    for key, (lo, hi) in windows.items():
        x, y, yaw = e["x_position"][lo:hi], e["y_position"][lo:hi], e["yaw"][lo:hi]
        path = float(np.sum(np.hypot(np.diff(x), np.diff(y))))
        beh = A.behaviour({k: v[lo:hi] for k, v in e.items()})
        out["windows"][key] = {
            "epochs": [lo, hi], "minutes": [lo / STEPS_PER_MIN, hi / STEPS_PER_MIN],
            "x": x.tolist(), "y": y.tolist(), "yaw": yaw.tolist(), "path_m": path,
            "collisions": int(beh["collision_rate"].sum()), "collision_rate": float(beh["collision_rate"].mean()),
            "turning_rate": float(np.nanmean(beh["turning_rate"])) if hi - lo > 1 else float("nan"),
            "yaw_change_deg": float(np.degrees(np.abs(np.angle(np.exp(1j * (yaw[-1] - yaw[0])))))),
        }
    return out


def summary_fig3(d: dict[str, Any]) -> list[str]:
    lines = [f"Fig. 3 (seed {d['seed']}): trajectory windows"]
    for key, w in d["windows"].items():
        lines.append(f"  {key:<5} min {w['minutes'][0]:.1f}-{w['minutes'][1]:.1f}: path {w['path_m']:.2f} m, "
                     f"{w['collisions']} collision epochs ({w['collision_rate']:.3f}), turning rate "
                     f"{w['turning_rate']:.3f}, heading change {w['yaw_change_deg']:.0f} deg")
    return lines


# ------------------------------------------------------------------------------------ Fig. 4
def build_fig4(args: PaperArgs) -> dict[str, Any]:
    steps, window, stride = args.steps, args.window, _stride(args.steps)
    out: dict[str, Any] = {"seeds": args.seed_list, "steps": steps, "window": window, "input": args.fig4_input,
                           "curves": {}, "values": {}}
    for m in METRICS:
        series = [A.behaviour(load_data(BaseRun(m, args.fig4_input, s, steps, args.env_id), args.out)["epochs"])
                  for s in args.seed_list]
        out["curves"][m] = A.panel_curves(series, window, stride)
        out["values"][m] = _first_last(series, steps, window)
    out["claim_i"] = A.order_claim(out["values"], METRICS)
    return out


def _fmt(e: dict[str, Any], f: str = ".3f") -> str:
    lo = "nan" if e["low"] != e["low"] else format(e["low"], f)
    hi = "nan" if e["high"] != e["high"] else format(e["high"], f)
    return f"{e['mean']:{f}} [{lo}, {hi}]"


def summary_fig4(d: dict[str, Any]) -> list[str]:
    w = d["window"] / STEPS_PER_MIN
    lines = [f"Fig. 4 ({d['input']} input): mean [95 % t-interval] over {len(d['seeds'])} seeds; "
             f"first / last {w:g} min"]
    for m, v in d["values"].items():
        lines.append(f"  {m:<12} " + "  ".join(
            f"{p.split('_')[0]} {_fmt(v['first'][p])} -> {_fmt(v['last'][p])}" for p in A.PANELS))
    for q, c in d["claim_i"].items():
        lines.append(f"  claim (i) {q}: {c['order']} for the means: {c['holds_for_means']}; "
                     f"in {c['seeds_where_order_holds']}/{c['seeds']} seeds; pairs {c['pairs_seeds']}")
    return lines


# ------------------------------------------------------------------------------------ Fig. 5
def build_fig5(args: PaperArgs) -> dict[str, Any]:
    recs = [load_data(BaseRun("correlation", "raw", s, args.steps, args.env_id), args.out) for s in args.seed_list]
    channels = recs[0]["channel_names"]
    maps = {label: [np.array(r["final_correlations"][label]) for r in recs] for label in FIG5_SEQUENCES}
    out: dict[str, Any] = {"seeds": args.seed_list, "steps": args.steps, "channels": channels,
                           "sequences": {k: list(v) for k, v in FIG5_SEQUENCES.items()},
                           "mean_r": {k: np.mean(v, axis=0).tolist() for k, v in maps.items()},
                           "per_seed_r": {k: [m.tolist() for m in v] for k, v in maps.items()},
                           "samples": {k: [r["final_samples"][k] for r in recs] for k in FIG5_SEQUENCES}}
    out["claim_ii"] = A.channel_claim(maps, channels)
    return out


def summary_fig5(d: dict[str, Any]) -> list[str]:
    lines = [f"Fig. 5: final r over {len(d['seeds'])} seeds (max over tau of |r|, mean over seeds)"]
    for label, c in d["claim_ii"].items():
        lines.append(f"  {label:<24} top channels {', '.join(c['top_channels'])}; top IR {', '.join(c['top_ir'])}; "
                     f"front IR {_fmt(c['front_ir'])} rear IR {_fmt(c['rear_ir'])} right IR {_fmt(c['right_ir'])}; "
                     f"front > rear in {c['seeds_front_gt_rear']}/{c['seeds']} seeds; per-seed top IR "
                     f"{c['per_seed_top_ir']}")
    return lines


# ------------------------------------------------------------------------------------ Fig. 6
def build_fig6(args: PaperArgs) -> dict[str, Any]:
    steps, window = args.steps, args.window
    out: dict[str, Any] = {"seeds": args.seed_list, "steps": steps, "window": window, "curves": {}, "values": {}}
    for lv in LEVELS:
        series = [A.behaviour(load_data(BaseRun("correlation", f"ir{lv}", s, steps, args.env_id), args.out)["epochs"])
                  for s in args.seed_list]
        out["curves"][str(lv)] = A.panel_curves(series, window, _stride(steps))
        out["values"][str(lv)] = _first_last(series, steps, window)
    claim = {}
    for q in ("collision_rate", "motor_current"):
        a = np.array(out["values"]["10"]["last"][q]["per_seed"])
        b = np.array(out["values"]["3"]["last"][q]["per_seed"])
        claim[q] = {"levels_10": out["values"]["10"]["last"][q], "levels_3": out["values"]["3"]["last"][q],
                    "difference_10_minus_3": A.mean_ci(a - b), "seeds_10_le_3": int(np.sum(a <= b)),
                    "seeds": int(a.size)}
    out["claim_iii"] = claim
    return out


def summary_fig6(d: dict[str, Any]) -> list[str]:
    w = d["window"] / STEPS_PER_MIN
    lines = [f"Fig. 6: correlation controller, IR at 3 vs 10 levels; last {w:g} min, mean [95 % t-interval]"]
    for q, c in d["claim_iii"].items():
        lines.append(f"  {q:<15} 3 levels {_fmt(c['levels_3'])}  10 levels {_fmt(c['levels_10'])}  "
                     f"10 - 3 {_fmt(c['difference_10_minus_3'])}; 10 <= 3 in {c['seeds_10_le_3']}/{c['seeds']} seeds")
    return lines


# ------------------------------------------------------------------------------------ Fig. 7
def build_fig7(args: PaperArgs) -> dict[str, Any]:
    runs = runs_for("fig7", args)
    window, n = args.window, args.after_steps
    fs, fe = _epochs(args.fail_start_min), _epochs(args.fail_end_min)
    phases = A.failure_phases(n, fs, fe, _epochs(args.settle_min))
    out: dict[str, Any] = {"seeds": args.seed_list, "trained_steps": args.steps, "after_steps": n, "window": window,
                           "failure_epochs": [fs, fe], "phases": {k: list(v) for k, v in phases.items()},
                           "r": {}, "r_control_IR2": {}, "starts": []}
    series, traces = [], []
    for run in runs:
        d = load_data(run, args.out)
        base = load_data(run.base, args.out)["epochs"]
        tail = min(window, run.train_steps)  # the trailing window starts on the training's last epochs
        joined = {k: np.concatenate([base[k][len(base[k]) - tail:], d["epochs"][k]]) for k in base}
        beh = A.behaviour(joined)
        beh["turning_rate"][tail] = np.nan  # the failure run's first epoch starts a new episode: no turn
        series.append((beh, tail))
        traces.append(d["trace"])
        out["starts"].append(d["start"])
    rec_epoch = traces[0]["epoch"]
    out["record_epoch"] = rec_epoch.tolist()
    for label in FIG7_SEQUENCES:
        for ch, key in ((FAILING, "r"), ("IR2", "r_control_IR2")):
            out[key][label] = A.band(np.stack([A.mean_abs_tau(t, ch, label) for t in traces]))
    # behaviour over the 50 minutes (the window reaches back into training at the start)
    tail = series[0][1]
    out["curves"] = A.panel_curves([s for s, _ in series], window, _stride(n), offset=tail)
    claim: dict[str, Any] = {"abs_r_IR1": {}, "abs_r_IR2": {}, "behaviour": {}}
    for ch, key in ((FAILING, "abs_r_IR1"), ("IR2", "abs_r_IR2")):
        for label in list(FIG7_SEQUENCES) + ["all forward"]:
            labels = list(FIG7_SEQUENCES) if label == "all forward" else [label]
            per_phase = {}
            for ph, (lo, hi) in phases.items():
                # a record at epoch e was taken after steps 0..e-1: it belongs to [lo, hi) when lo < e <= hi
                sel = (rec_epoch > lo) & (rec_epoch <= hi) if hi > lo else np.zeros_like(rec_epoch, bool)
                vals = [float(np.mean([A.mean_abs_tau(t, ch, lb)[sel].mean() for lb in labels])) if sel.any()
                        else float("nan") for t in traces]
                per_phase[ph] = A.mean_ci(vals)
            claim[key][label] = per_phase
    for p in A.PANELS[:3]:
        claim["behaviour"][p] = {ph: A.mean_ci([A.segment_mean(s[p][tail:], lo, hi) for s, _ in series])
                                 for ph, (lo, hi) in phases.items() if ph in ("before", "during", "after")}
    out["claim_iv"] = claim
    return out


def summary_fig7(d: dict[str, Any]) -> list[str]:
    c = d["claim_iv"]
    lines = [f"Fig. 7: |r(IR1, tau)| (mean over tau) of the forward sequences, and behaviour, per phase; "
             f"mean [95 % t-interval] over {len(d['seeds'])} seeds"]
    for label, ph in c["abs_r_IR1"].items():
        lines.append(f"  |r(IR1)| {label:<12} " + "  ".join(f"{k} {_fmt(v)}" for k, v in ph.items()))
    ph = c["abs_r_IR2"]["all forward"]
    lines.append("  |r(IR2)| (control)   " + "  ".join(f"{k} {_fmt(v)}" for k, v in ph.items()))
    for p, ph in c["behaviour"].items():
        lines.append(f"  {p:<21} " + "  ".join(f"{k} {_fmt(v)}" for k, v in ph.items()))
    return lines


BUILD: dict[str, Callable[[PaperArgs], dict[str, Any]]] = {
    "fig3": build_fig3, "fig4": build_fig4, "fig5": build_fig5, "fig6": build_fig6, "fig7": build_fig7}
SUMMARY: dict[str, Callable[[dict[str, Any]], list[str]]] = {
    "fig3": summary_fig3, "fig4": summary_fig4, "fig5": summary_fig5, "fig6": summary_fig6, "fig7": summary_fig7}


def figure_name(fig: str, args: PaperArgs) -> str:
    """fig4 on another input than the raw one is written beside it, as fig4_<input>."""
    return f"fig4_{args.fig4_input}" if fig == "fig4" and args.fig4_input != "raw" else fig


def figure_path(out: Path, name: str, ext: str) -> Path:
    return Path(out) / f"{name}.{ext}"
