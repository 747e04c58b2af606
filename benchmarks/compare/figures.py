"""The comparison's figures: learning curves (curves.png) and performance profiles (profile.png)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import stats
from benchmarks.common import save_figure
from benchmarks.compare.analysis import label
from benchmarks.compare.config import METRIC_LABELS, METRICS, SB3_ALGOS

COLORS = {"esmc": "C0", "esmc-euclidean": "C1", "esmc-exact": "C2", "mfec": "C5", "ppo": "C3", "dqn": "C4",
          "random": "0.5"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def mark_window_fill(ax, window: float, label: bool = False) -> None:
    """Shade the steps before the first full trailing window: there the mean is over fewer steps, and its
    change as the window fills up (the kink at one window's length) is not learning."""
    ax.axvspan(0, window, color="0.85", alpha=0.5, lw=0, zorder=0, label="window filling up" if label else None)


def plot_curves(s: dict[str, Any], path: Path, horizon: int | None = None) -> None:
    """curves.png: collision rate, motor current and utility against env steps; one column per
    hyperparameter set of the baselines (the eSMC, MFEC and random in every column); plain solid, stack
    dashed. With ``horizon`` (curves_fitted.png): the first ``horizon`` steps, SB3 from its runs of that
    budget (schedules fitted to it), the others cut from their long runs."""
    plt = _plt()
    hps = [hp for hp in ("zoo", "default") if any(g["hyperparams"] == hp for g in s["groups"])] or ["-"]
    fig, axes = plt.subplots(len(METRICS), len(hps), figsize=(6.5 * len(hps), 9), sharex=True, squeeze=False)
    for col, hp in enumerate(hps):
        for g in s["groups"]:
            if g["agent"] in SB3_ALGOS and g["hyperparams"] != hp:
                continue
            curves = g["curves"] if horizon is None else g.get("curves_fitted", {}).get(str(horizon))
            if curves is None:
                continue
            x = np.array(curves["step"])
            name = g["agent"] if g["agent"] not in SB3_ALGOS else f"{g['agent']} {g['input']}"
            for row, m in enumerate(METRICS):
                ax, cur = axes[row, col], curves[m]
                ls = "--" if g["input"] == "stack" else "-"
                ax.plot(x, cur["iqm"], ls, color=COLORS[g["agent"]], label=name, lw=1.5)
                ax.fill_between(x, cur["low"], cur["high"], color=COLORS[g["agent"]], alpha=0.15, lw=0)
        for row, m in enumerate(METRICS):
            ax = axes[row, col]
            mark_window_fill(ax, s["window"], label=row == 0)
            for c in s["checkpoints"]:
                if horizon is None or c <= horizon:
                    ax.axvline(c, color="0.8", lw=0.8, ls=":")
            if m == "collision_rate":
                ax.axhline(s["threshold"], color="k", lw=0.8, ls=":")
            ax.set_ylabel(METRIC_LABELS[m])
            ax.grid(alpha=0.3)
        axes[0, col].set_title(f"baselines: {hp} hyperparameters" if hp != "-" else s["env_id"])
        axes[-1, col].set_xlabel("env steps (0.5 s each)")
        axes[0, col].legend(fontsize=8, ncol=2)
    what = (f"\nthe first {horizon:,} steps: SB3 from its runs of budget {horizon:,} (schedules fitted), the others "
            "cut from their long runs" if horizon is not None else "")
    fig.suptitle(f"{s['env_id']}: while learning, trailing {s['window']:,}-step means, IQM over seeds, 95 % band; "
                 f"shaded: the first window filling up{what}", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def plot_profiles(s: dict[str, Any], path: Path) -> None:
    """profile.png: rliable's performance profiles at the budget: the share of runs with a collision rate
    (last window, and AUC) below tau, and with a utility (last window) above tau; band = 95 % bootstrap."""
    plt = _plt()
    panels = [("collision_final", "collision rate, last window", -1), ("collision_auc", "collision rate, AUC", -1),
              ("utility_final", "utility, last window", +1)]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.4))
    for ax, (key, title, sign) in zip(axes, panels):
        allv = np.array([v for g in s["groups"] for v in g["scores"][key].values()])
        taus = np.linspace(allv.min(), allv.max(), 101)
        for g in s["groups"]:
            v = np.array(list(g["scores"][key].values()))
            # lower-is-better scores: the share of runs with -v > -tau, i.e. below tau
            share, lo, hi = stats.performance_profile(sign * v, sign * taus, reps=1000)
            ls = "--" if g["input"] == "stack" else ("-" if g["hyperparams"] in ("zoo", "paper", "none") else ":")
            ax.plot(taus, share, ls, color=COLORS[g["agent"]], label=label(g), lw=1.4)
            ax.fill_between(taus, lo, hi, color=COLORS[g["agent"]], alpha=0.1, lw=0)
        ax.set_xlabel(f"tau ({title})")
        ax.set_ylabel("share of runs " + ("below" if sign < 0 else "above") + " tau")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle(f"{s['env_id']}: performance profiles at {s['budget']:,} steps (runs of every seed; 95 % band)",
                 fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
