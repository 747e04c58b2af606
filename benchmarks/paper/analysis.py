"""From the runs' saved data to the plotted curves and the claims' numbers (no learning here)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats as sps

from benchmarks.paper.config import FIG5_SEQUENCES, FIG7_SEQUENCES, FRONT_IR, REAR_IR, RIGHT_IR

PANELS = ("motor_current", "collision_rate", "turning_rate", "n_similar")
PANEL_LABELS = {"motor_current": "motor current (A, mean of M1-M3)", "collision_rate": "collision rate",
                "turning_rate": "turning rate", "n_similar": "similar eSMCs (sum over h)"}
CONFIDENCE = 0.95


# ------------------------------------------------------------------------------------ per epoch
def behaviour(epochs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The four behaviour quantities per epoch (turning: nan at the run's first epoch, which has no
    previous movement).

    Bumper and currents come from the env's utility terms (the raw measurements, whatever input the
    agent saw): bumper = -u_bumper; motor current = mean of M1-M3 = -u_motor_avg / (0.2 * 3)."""
    a = epochs["action"]
    turning = np.full(len(a), np.nan)
    turning[1:] = (a[1:] != a[:-1]).astype(np.float64)
    return {"motor_current": -epochs["utility_terms.motor_avg"] / (0.2 * 3.0),
            "collision_rate": (-epochs["utility_terms.bumper"] >= 0.5).astype(np.float64),
            "turning_rate": turning, "n_similar": epochs["n_similar"].astype(np.float64)}


def trailing(x: np.ndarray, window: int) -> np.ndarray:
    """Mean over the last ``window`` epochs at every epoch (fewer at the start), nan entries left out."""
    x = np.asarray(x, dtype=np.float64)
    ok = ~np.isnan(x)
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, x, 0.0))])
    n = np.concatenate([[0], np.cumsum(ok)])
    hi = np.arange(1, len(x) + 1)
    lo = np.maximum(0, hi - window)
    cnt = n[hi] - n[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, (c[hi] - c[lo]) / np.maximum(cnt, 1), np.nan)


def segment_mean(x: np.ndarray, lo: int, hi: int) -> float:
    seg = np.asarray(x[lo:hi], dtype=np.float64)
    seg = seg[~np.isnan(seg)]
    return float(seg.mean()) if seg.size else math.nan


# ------------------------------------------------------------------------------------ over seeds
def mean_ci(values: Any) -> dict[str, Any]:
    """Mean over seeds with a 95 % Student-t interval (nan bounds for fewer than 2 seeds)."""
    v = np.asarray(values, dtype=np.float64)
    mean = float(v.mean())
    if v.size < 2:
        lo = hi = math.nan
    else:
        half = float(sps.t.ppf(0.5 + CONFIDENCE / 2, v.size - 1) * v.std(ddof=1) / math.sqrt(v.size))
        lo, hi = mean - half, mean + half
    return {"mean": mean, "low": lo, "high": hi, "n": int(v.size), "per_seed": v.tolist()}


def band(curves: np.ndarray) -> dict[str, list[float]]:
    """Mean over seeds (rows) at every point, with the 95 % t-interval band."""
    x = np.asarray(curves, dtype=np.float64)
    mean = x.mean(axis=0)
    if x.shape[0] < 2:
        return {"mean": mean.tolist(), "low": mean.tolist(), "high": mean.tolist()}
    half = sps.t.ppf(0.5 + CONFIDENCE / 2, x.shape[0] - 1) * x.std(axis=0, ddof=1) / math.sqrt(x.shape[0])
    return {"mean": mean.tolist(), "low": (mean - half).tolist(), "high": (mean + half).tolist()}


def panel_curves(series: list[dict[str, np.ndarray]], window: int, stride: int,
                 offset: int = 0) -> dict[str, Any]:
    """Trailing-window curves of each panel, every ``stride`` epochs from ``offset``, mean and band."""
    n = min(len(s["collision_rate"]) for s in series)
    idx = np.arange(offset + stride - 1, n, stride)
    out: dict[str, Any] = {"epoch_end": (idx + 1 - offset).tolist()}
    for p in PANELS:
        out[p] = band(np.stack([trailing(s[p][:n], window)[idx] for s in series]))
    return out


def window_values(series: list[dict[str, np.ndarray]], lo: int, hi: int) -> dict[str, dict[str, Any]]:
    """Per panel: mean over epochs [lo, hi) per seed, then mean and interval over seeds."""
    return {p: mean_ci([segment_mean(s[p], lo, hi) for s in series]) for p in PANELS}


# ------------------------------------------------------------------------------------ claims
def order_claim(first_last: dict[str, dict[str, Any]], order: tuple[str, ...]) -> dict[str, Any]:
    """Claim (i): in the last window, correlation < Euclidean < exact, for current and collision rate.

    :param first_last: metric -> {"first": window values, "last": window values}.
    """
    out = {}
    for q in ("collision_rate", "motor_current"):
        means = [first_last[m]["last"][q]["mean"] for m in order]
        per_seed = np.array([first_last[m]["last"][q]["per_seed"] for m in order])  # (metrics, seeds)
        holds = np.all(per_seed[:-1] < per_seed[1:], axis=0)
        pairs = {f"{order[i]} < {order[i + 1]}": int(np.sum(per_seed[i] < per_seed[i + 1]))
                 for i in range(len(order) - 1)}
        diffs = {f"{order[i + 1]} - {order[i]}": mean_ci(per_seed[i + 1] - per_seed[i])
                 for i in range(len(order) - 1)}
        out[q] = {"order": " < ".join(order), "holds_for_means": bool(np.all(np.diff(means) > 0)),
                  "seeds_where_order_holds": int(holds.sum()), "seeds": int(per_seed.shape[1]),
                  "pairs_seeds": pairs, "paired_differences": diffs}
    return out


def channel_claim(maps: dict[str, list[np.ndarray]], channels: list[str]) -> dict[str, Any]:
    """Claim (ii): which channels carry the largest |r| (max over tau) for forward x3 and backward x3.

    :param maps: sequence label -> per seed r[tau, channel].
    """
    ix = {c: i for i, c in enumerate(channels)}
    ir = [c for c in channels if c.startswith("IR")]
    out: dict[str, Any] = {}
    for label, rs in maps.items():
        w = np.stack([np.abs(r).max(axis=0) for r in rs])  # (seeds, channels): max over tau of |r|
        mean = w.mean(axis=0)
        top = [channels[i] for i in np.argsort(-mean)[:4]]
        top_ir = [ir[i] for i in np.argsort(-mean[[ix[c] for c in ir]])[:3]]
        front = w[:, [ix[c] for c in FRONT_IR]].mean(axis=1)
        rear = w[:, [ix[c] for c in REAR_IR]].mean(axis=1)
        right = w[:, [ix[c] for c in RIGHT_IR]].mean(axis=1)
        per_seed_top_ir = [ir[int(np.argmax(row[[ix[c] for c in ir]]))] for row in w]
        out[label] = {"top_channels": top, "top_ir": top_ir,
                      "max_abs_r_per_channel": dict(zip(channels, mean.round(4).tolist())),
                      "front_ir": mean_ci(front), "rear_ir": mean_ci(rear), "right_ir": mean_ci(right),
                      "front_minus_rear": mean_ci(front - rear),
                      "seeds_front_gt_rear": int(np.sum(front > rear)), "seeds": len(rs),
                      "per_seed_top_ir": per_seed_top_ir}
    return out


def mean_abs_tau(trace: dict[str, np.ndarray], channel: str, label: str) -> np.ndarray:
    """Mean over tau of |r(channel, tau)| of one recorded forward sequence, per record."""
    key = label.replace(" ", "")
    cols = [v for k, v in trace.items() if k.startswith(f"r_{channel}__{key}__tau")]
    return np.mean(np.abs(np.stack(cols)), axis=0)


def failure_phases(after_steps: int, fail_start: int, fail_end: int, settle: int) -> dict[str, tuple[int, int]]:
    """Epoch ranges of the phases; the ``_settled`` ones leave out ``settle`` epochs after each switch
    (the correlation window of 100 repetitions needs them to turn over)."""
    return {"before": (0, fail_start), "during": (fail_start, fail_end), "after": (fail_end, after_steps),
            "during_settled": (min(fail_start + settle, fail_end), fail_end),
            "after_settled": (min(fail_end + settle, after_steps), after_steps)}


SEQ_LABELS = {"fig5": tuple(FIG5_SEQUENCES), "fig7": tuple(FIG7_SEQUENCES)}
