"""The PNGs, drawn from the figures' saved numbers (``figN.json``) only."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.common import save_figure
from benchmarks.paper.analysis import PANEL_LABELS, PANELS
from benchmarks.paper.config import STEPS_PER_MIN

#: the paper's colours: correlation black, Euclidean blue, exact green; Fig. 6: 10 levels black, 3 blue
COLORS = {"correlation": "k", "euclidean": "tab:blue", "exact": "tab:green", "10": "k", "3": "tab:blue"}
LABELS = {"correlation": "correlation", "euclidean": "Euclidean", "exact": "exact",
          "10": "IR 10 levels", "3": "IR 3 levels"}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    save_figure(fig, path)
    _plt().close(fig)


def _panels(axes, curves: dict[str, Any], keys: list[str], shade: tuple[float, float] | None = None,
            xlabel: str = "time (simulated min)", window_min: float | None = None) -> None:
    """The four behaviour panels. ``window_min``: shade the first window, where the trailing mean is over
    fewer minutes and its change as the window fills up (the kink at one window) is not learning."""
    for ax, p in zip(axes, PANELS):
        if window_min is not None:
            ax.axvspan(0, window_min, color="0.85", alpha=0.5, lw=0, zorder=0,
                       label="window filling up" if p == PANELS[0] else None)
        for key in keys:
            c = curves[key]
            t = np.array(c["epoch_end"]) / STEPS_PER_MIN
            ax.plot(t, c[p]["mean"], color=COLORS.get(key, None), lw=1.4, label=LABELS.get(key, key))
            top = 1.0 if p in ("collision_rate", "turning_rate") else np.inf  # the band inside the range
            lo, hi = np.clip(c[p]["low"], 0.0, top), np.clip(c[p]["high"], 0.0, top)
            ax.fill_between(t, lo, hi, color=COLORS.get(key, None), alpha=0.18, lw=0)
        if shade is not None:
            ax.axvspan(*shade, color="tab:red", alpha=0.08, lw=0)
        ax.set_ylabel(PANEL_LABELS[p], fontsize=9)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)


def plot_fig3(d: dict[str, Any], path: Path) -> None:
    plt = _plt()
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Rectangle

    L, W = d["arena_size"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    norm = plt.Normalize(-180, 180)
    for ax, (key, w) in zip(axes, d["windows"].items()):
        x, y = np.array(w["x"]), np.array(w["y"])
        yaw = np.degrees(np.angle(np.exp(1j * np.array(w["yaw"]))))  # heading w.r.t. the long (x) axis
        pts = np.stack([x, y], axis=1)
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        lc = LineCollection(segs, cmap="hsv", norm=norm, lw=2)  # cyclic
        lc.set_array(yaw[1:])
        ax.add_collection(lc)
        ax.plot(x[:1], y[:1], "o", color="k", ms=4)
        ax.add_patch(Rectangle((-L / 2, -W / 2), L, W, fill=False, lw=2, color="saddlebrown"))
        r = 0.185
        ax.add_patch(Rectangle((-L / 2 + r, -W / 2 + r), L - 2 * r, W - 2 * r, fill=False, lw=0.8, ls="--",
                               color="0.5"))
        ax.set_xlim(-L / 2 - 0.05, L / 2 + 0.05)
        ax.set_ylim(-W / 2 - 0.05, W / 2 + 0.05)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        m0, m1 = w["minutes"]
        ax.set_title(f"{key}: minutes {m0:.1f}-{m1:.1f} ({w['collisions']} collision epochs)", fontsize=10)
    cb = fig.colorbar(lc, ax=axes, shrink=0.85)
    cb.set_label("orientation w.r.t. the long axis (deg)")
    fig.suptitle(f"Fig. 3: correlation eSMC, seed {d['seed']} (dot: start; dashed: where the centre can go)",
                 fontsize=10)
    _save(fig, path)


def plot_fig4(d: dict[str, Any], path: Path, title: str | None = None) -> None:
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    keys = list(d["curves"])
    w = d["window"] / STEPS_PER_MIN
    _panels(axes.ravel(), d["curves"], keys, window_min=w)
    axes[0, 0].legend(fontsize=9)
    fig.suptitle((title or f"Fig. 4: the three matching metrics; sliding {w:g}-min window, mean over "
                  f"{len(d['seeds'])} seeds, band 95 % t-interval") + f"; shaded: the first {w:g} min, window filling up",
                 fontsize=10)
    _save(fig, path)


def plot_fig6(d: dict[str, Any], path: Path) -> None:
    w = d["window"] / STEPS_PER_MIN
    plot_fig4({**d, "curves": {k: d["curves"][k] for k in ("10", "3")}}, path,
              f"Fig. 6: correlation eSMC, IR quantized to 3 and 10 levels; sliding {w:g}-min window, mean over "
              f"{len(d['seeds'])} seeds, band 95 % t-interval")


def plot_fig5(d: dict[str, Any], path: Path) -> None:
    plt = _plt()
    labels = list(d["mean_r"])
    fig, axes = plt.subplots(1, len(labels), figsize=(4.0 * len(labels), 6), constrained_layout=True)
    ch = d["channels"]
    for ax, label in zip(np.atleast_1d(axes), labels):
        r = np.array(d["mean_r"][label])  # (h + 1, S), tau = 0 first
        h = r.shape[0] - 1
        im = ax.imshow(r[::-1].T, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")  # columns t-h .. t
        per_seed = np.array(d.get("per_seed_r", {}).get(label, []))  # (seeds, h + 1, S)
        if per_seed.ndim == 3 and per_seed.shape[0] > 1:  # a dot where the 95 % t-interval holds 0
            from benchmarks.paper.analysis import band

            b = band(per_seed.reshape(per_seed.shape[0], -1))
            lo, hi = (np.array(b[k]).reshape(per_seed.shape[1:]) for k in ("low", "high"))
            zero = (lo <= 0) & (hi >= 0)
            ys, xs = np.nonzero(zero[::-1].T)  # image rows = channels, columns = t-h .. t
            ax.plot(xs, ys, ".", color="0.35", ms=3)
        ax.set_xticks(range(h + 1), [f"t-{h - i}" if h - i else "t" for i in range(h + 1)])
        ax.set_yticks(range(len(ch)), ch, fontsize=8)
        seq = " -> ".join(reversed(d["sequences"][label]))  # oldest first
        ax.set_title(f"{label}\n({seq})", fontsize=9)
        ax.set_xlabel("tau (the channel at t - tau)")
    cb = fig.colorbar(im, ax=axes, shrink=0.8)
    cb.set_label("r(channel at t - tau, u(t))")
    fig.suptitle(f"Fig. 5: correlations after {d['steps'] / STEPS_PER_MIN:g} min, mean over {len(d['seeds'])} seeds; "
                 "dot: its 95 % t-interval over seeds contains 0", fontsize=10)
    _save(fig, path)


def plot_fig7(d: dict[str, Any], path: Path) -> None:
    plt = _plt()
    fig = plt.figure(figsize=(14, 6.5), constrained_layout=True)
    gs = fig.add_gridspec(2, 3, width_ratios=[1.3, 1, 1])
    ax = fig.add_subplot(gs[:, 0])
    t = np.array(d["record_epoch"]) / STEPS_PER_MIN
    fs, fe = (np.array(d["failure_epochs"]) / STEPS_PER_MIN).tolist()
    for i, (label, b) in enumerate(d["r"].items()):
        ax.plot(t, b["mean"], color=f"C{i}", lw=1.3, label=f"IR1, {label}")
        ax.fill_between(t, np.clip(b["low"], 0, 1), np.clip(b["high"], 0, 1), color=f"C{i}", alpha=0.15, lw=0)
    ctrl = d["r_control_IR2"]["forward x3"]
    ax.plot(t, ctrl["mean"], color="0.5", ls=":", lw=1.2, label="IR2, forward x3 (control)")
    ax.axvspan(fs, fe, color="tab:red", alpha=0.08, lw=0, label="IR1 random")
    ax.set_xlabel("time after training (simulated min)")
    ax.set_ylabel("|r(IR1, tau)|, mean over tau")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    axes = [fig.add_subplot(gs[i, j]) for i in range(2) for j in (1, 2)]
    _panels(axes, {"correlation": d["curves"]}, ["correlation"], shade=(fs, fe),
            xlabel="time after training (simulated min)")
    w = d["window"] / STEPS_PER_MIN
    fig.suptitle(f"Fig. 7: after {d['trained_steps'] / STEPS_PER_MIN:g} min of training, IR1 random from minute "
                 f"{fs:g} to {fe:g}; mean over {len(d['seeds'])} seeds, band 95 % t-interval; behaviour in a "
                 f"sliding {w:g}-min window", fontsize=10)
    _save(fig, path)


PLOT = {"fig3": plot_fig3, "fig4": plot_fig4, "fig5": plot_fig5, "fig6": plot_fig6, "fig7": plot_fig7}
