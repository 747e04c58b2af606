"""Plots of the comparison, sim over recorded (drawn from the replay's rows and traces)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from benchmarks.identify import data  # noqa: E402


def plot_forward(path: Path, drive: str, traces: dict) -> None:
    """Forward at 0.1 m/s on each surface: motor 1's velocity and the driven motors' current."""
    fig, axes = plt.subplots(2, 4, figsize=(14, 6), sharex=True, sharey="row")
    for j, s in enumerate(data.SURFACES):
        rec = data.find(s, 0.1, 0)
        tr = traces.get(rec.name)
        if tr is None:
            continue
        ax = axes[0, j]
        ax.plot(rec.t, -rec.velocity[:, 0], ".", ms=2, color="0.5", label="recorded")
        ax.plot(tr.t, -tr.velocity[:, 0], color="C0", label=drive)
        ax.axhline(-rec.setpoint[0, 0], color="k", lw=0.5, ls="--")
        ax.set_title(f"{s}, forward 0.1 m/s")
        ax = axes[1, j]
        ax.plot(rec.t, rec.current[:, [0, 2]].mean(axis=1), ".", ms=2, color="0.5")
        ax.plot(tr.t, tr.current[:, [0, 2]].mean(axis=1), color="C1")
        ax.set_xlabel("t (s)")
    axes[0, 0].set_ylabel("-M1 velocity (rad/s, motor)")
    axes[1, 0].set_ylabel("M1/M3 current (A)")
    axes[0, 0].legend(loc="lower right")
    fig.suptitle(f"{drive} replayed (lines) over the recordings (dots)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_directions(path: Path, drive: str, rows: list[dict]) -> None:
    """Steady current of each motor against the set direction, 0.1 m/s, per surface."""
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.6), sharey=True)
    for j, s in enumerate(data.SURFACES):
        sel = sorted((r for r in rows if r["surface"] == s and abs(r["speed"] - 0.1) < 1e-6), key=lambda r: r["direction"])
        d = np.array([r["direction"] for r in sel])
        ax = axes[j]
        for m in range(3):
            ax.plot(d, [r["rec_current"][m] for r in sel], "o", ms=3, color=f"C{m}", alpha=0.6)
            ax.plot(d, [r["sim_current"][m] for r in sel], "-", color=f"C{m}", label=f"M{m + 1}")
        ax.set_title(s)
        ax.set_xlabel("direction (deg)")
    axes[0].set_ylabel("steady current (A)")
    axes[0].legend()
    fig.suptitle(f"{drive} (lines) against the recordings (dots), 0.1 m/s")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
