"""The measurements behind RobotinoBox-v4's chosen constants (``robotino_env.drive``), in one record.

    python -m benchmarks.identify.v4_choices            # into results/identify/v4_choices.json
    python -m benchmarks.identify.v4_choices --quick    # the torque limits 1.2 and 1.3 only, no fine references

- ``recorded_peak_current``: per floor, over its runs, the largest 30 ms mean current of a driven motor
  in the first 0.5 s (A): least, median and largest.
- ``torque_limit``: with v3's other constants, per torque limit, gray's time to half the set-point
  (``compare.response_time``; median sim minus median recorded, s) on its training runs and on its
  held-out runs, and brown's stall current at 4 ms against 0.25 ms (``benchmarks.drive.stall_currents``,
  % off).
- ``contact_friction``: with v4's presets, brown's and the table's stall at their timesteps (and at
  4 ms) against 0.25 ms, per wheel-floor friction.
- ``green_timestep``: green's stall at 1.25 ms and 1 ms against 0.25 ms, with v3's constants at
  v4's torque limit and with v4's preset.
- ``table_shortfall``: the table's training runs' tracking (driven motors' steady speed over their
  set-point, recorded and simulated) with v3's constants and its shortfall, against a shortfall of
  0.05 rad/s on the table alone.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from benchmarks import drive as bd
from benchmarks.common import library_versions
from benchmarks.identify import compare, data
from robotino_env.drive import DRIVES_V3, DRIVES_V4

REFERENCE = 0.00025  # s
TORQUE_LIMITS = (1.2, 1.3, 1.36, 1.44)


def stall_off(drive, timestep: float, reference: float = REFERENCE) -> float:
    """The driven motors' stall current at ``timestep``, % off the reference's."""
    ref = bd.stall_currents(drive, reference)[[0, 2]].mean()
    return float(100.0 * (bd.stall_currents(drive, timestep)[[0, 2]].mean() / ref - 1.0))


def _rows(drive, surface: str, split: str) -> list[dict]:
    """``run_metrics`` of ``surface``'s runs of ``split`` ("train", or "heldout": every held-out split)
    replayed under ``drive`` (``benchmarks.identify``'s replay)."""
    from benchmarks.identify.__main__ import replay_all

    recs = [r for r in data.load_surface(surface) if (data.split_of(r) == "train") == (split == "train")]
    return replay_all(lambda _surface: drive, recs)[0]


def t50_lag(drive, surface: str, split: str) -> float:
    """Median simulated minus median recorded time to half the set-point (s), on ``surface``'s runs of
    ``split``."""
    rows = _rows(drive, surface, split)
    return float(np.nanmedian([r["sim_t50"] for r in rows]) - np.nanmedian([r["rec_t50"] for r in rows]))


def tracking(drive, surface: str) -> dict[str, float]:
    """Mean tracking of the driven motors on ``surface``'s training runs, recorded and simulated."""
    from benchmarks.identify.__main__ import surface_errors

    e = surface_errors(_rows(drive, surface, "train"))
    return {"recorded": e["rec_tracking"], "sim": e["sim_tracking"]}


def peak_currents(surface: str) -> dict[str, float]:
    """Over ``surface``'s runs, the largest recorded current of a driven motor in the first 0.5 s (A)."""
    peaks = [r.current[r.t < compare.FIRST_EPOCH][:, compare.driven(r.setpoint[0])].max()
             for r in data.load_surface(surface)]
    return {"least": float(np.min(peaks)), "median": float(np.median(peaks)), "largest": float(np.max(peaks))}


def choices(quick: bool = False) -> dict:
    limits = TORQUE_LIMITS[:2] if quick else TORQUE_LIMITS
    out: dict = {"recorded_peak_current": {s: peak_currents(s) for s in data.SURFACES},
                 "torque_limit": {}, "contact_friction": {}, "green_timestep": {}, "table_shortfall": {}}
    for limit in limits:
        gray = replace(DRIVES_V3["gray"], torque_limit=limit)
        out["torque_limit"][f"{limit:g}"] = {
            "gray_t50_lag_train_s": t50_lag(gray, "gray", "train"),
            "gray_t50_lag_heldout_s": t50_lag(gray, "gray", "heldout"),
            "brown_stall_4ms_percent": stall_off(replace(DRIVES_V3["brown"], torque_limit=limit), 0.004)}
    if quick:
        return out
    for friction in (1.2, 1.4):
        row = {}
        for s in ("brown", "table"):
            d = replace(DRIVES_V4[s], contact_friction=friction)
            row[f"{s}_stall_{d.timestep * 1000:g}ms_percent"] = stall_off(d, d.timestep)
            if d.timestep != 0.004:
                row[f"{s}_stall_4ms_percent"] = stall_off(d, 0.004)
        out["contact_friction"][f"{friction:g}"] = row
    v3_at_limit = replace(DRIVES_V3["green"], torque_limit=DRIVES_V4["green"].torque_limit)
    for name, d in (("v3_constants_at_v4_torque_limit", v3_at_limit), ("v4", DRIVES_V4["green"])):
        out["green_timestep"][name] = {f"{ts * 1000:g}ms_percent": stall_off(d, ts) for ts in (0.00125, 0.001)}
    for sf in (DRIVES_V3["table"].speed_shortfall, 0.05):
        out["table_shortfall"][f"{sf:g}"] = tracking(replace(DRIVES_V3["table"], speed_shortfall=sf), "table")
    return out


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(prog="python -m benchmarks.identify.v4_choices", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="the torque limits 1.2 and 1.3 only, the rest left out")
    p.add_argument("--out", type=Path, default=Path("results/identify/v4_choices.json"), help="the JSON file written")
    a = p.parse_args(argv)
    t0 = time.time()
    result = {**choices(a.quick), "quick": a.quick, "reference_s": REFERENCE, "seconds": time.time() - t0,
              "versions": library_versions()}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "versions"}, indent=1))
    return result


if __name__ == "__main__":
    main()
