"""An identified drive's convergence (v2 to v4): each floor's preset at its own timestep against a fine reference, and speed.

    python -m benchmarks.identify.v2_checks                      # 4 floors, seeds 0-2, against 0.25 ms
    python -m benchmarks.identify.v2_checks --drive v4           # v4's presets, into results/identify/v4_checks.json
    python -m benchmarks.identify.v2_checks --surfaces brown --seeds 0 --epochs 50 --box-epochs 0 \\
        --speed-timesteps                                        # one floor, quick, no speed run
    python -m benchmarks.identify.v2_checks --merge a.json b.json --out all.json   # floors run apart

Per floor (``robotino_env.drive.SURFACE_DRIVES[--drive]``, v2's ``DRIVES_V2`` by default), at the preset's timestep (or ``--timesteps``) and at
``--reference`` (0.25 ms: 1 ms is itself not converged for a stiff servo, so it would bias the
comparison), on a free floor (``benchmarks.drive``, sensor noise off): the switch peaks, the
forward and stall currents of the driven motors, and per seed the mean utility and each utility
term over ``--epochs`` uniformly random actions from the origin (400, as ``benchmarks.drive``: a
path's mean current depends on which of the states the wheels' dry friction allows it settles in,
and two timesteps' paths part, so fewer epochs leave the means to chance); in the default box, per seed,
the same means over ``--box-epochs`` random actions from a seeded random pose (wall contacts part
the two paths, so the box needs more epochs and gets 5 % of room instead of 3 %). Each value is
given as its difference to the reference in %; ``worst`` is the largest magnitude per floor, of the
free floor and of the box. Speed (``benchmarks.speed env``) for the drive (its default floor) and v1 at
``--speed-timesteps``, in one run: comparable with each other, their absolute values only on an
idle machine.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from benchmarks import drive as bd
from benchmarks.common import library_versions
from robotino_env import RobotinoBoxEnv
from robotino_env.drive import SURFACE_DRIVES, V2_SURFACES, Drive

REFERENCE = 0.00025  # s
FREE_TOLERANCE, BOX_TOLERANCE = 3.0, 5.0  # % (the targets)


def box_run(drive: Drive, timestep: float, epochs: int, seed: int) -> dict[str, float]:
    """Mean utility and terms over ``epochs`` random actions in the default box from a random pose."""
    env = RobotinoBoxEnv(sensor_noise=False, drive=drive, timestep=timestep)
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).integers(0, 4, epochs)
    out = {"utility": 0.0, **{t: 0.0 for t in bd.TERMS}}
    for a in actions:
        _, reward, _, _, info = env.step(int(a))
        out["utility"] += reward / epochs
        for t in bd.TERMS:
            out[t] += info["utility_terms"][t] / epochs
    env.close()
    return out


def quantities(drive: Drive, timestep: float, seeds: list[int], epochs: int, box_epochs: int) -> dict:
    """Every compared value of one drive at one timestep: {"free": {...}, "box": {...}}."""
    peaks = bd.switch_peaks(drive, timestep)
    free = {"peak_max": max(peaks.values()), "peak_rest_forward": peaks[("rest", "forward")],
            "peak_reversal": peaks[("forward", "backward")],
            "forward_current": float(bd.forward_currents(drive, timestep)[[0, 2]].mean()),
            "stall_current": float(bd.stall_currents(drive, timestep)[[0, 2]].mean())}
    for s in seeds:
        rr = bd.random_run(drive, timestep, epochs=epochs, seed=s)
        free[f"utility/seed{s}"] = rr.utility
        free.update({f"{k}/seed{s}": v for k, v in rr.terms.items()})
    box = {}
    if box_epochs:
        for s in seeds:
            box.update({f"{k}/seed{s}": v for k, v in box_run(drive, timestep, box_epochs, s).items()})
    return {"free": free, "box": box}


def percent_off(values: dict, reference: dict) -> dict:
    """Each value's difference to the reference's, in % of the reference."""
    return {k: 100.0 * (v / reference[k] - 1.0) for k, v in values.items()}


def worst(off: dict) -> float:
    return max((abs(v) for v in off.values()), default=0.0)


def merge(paths: list[Path], out: Path) -> dict:
    """One output of several runs' floors (each run's config kept beside its floors)."""
    parts = [json.loads(p.read_text()) for p in paths]
    result = {**parts[0], "floors": {}, "configs": []}
    for part in parts:
        result["floors"].update(part["floors"])
        result["configs"].append(part["config"])
        if "speed" in part:
            result["speed"] = part["speed"]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))
    return result


def add_floor_arguments(p: argparse.ArgumentParser, record: str) -> None:
    """``--drive`` (whose floor presets), ``--surfaces`` and ``--out``, whose default
    ``results/identify/<drive>_<record>.json`` :func:`out_path` fills in: the options v2_checks and
    v2_soak share."""
    p.add_argument("--drive", default="v2", choices=list(SURFACE_DRIVES),
                   help="whose floor presets: v2 (RobotinoBox-v2, the default), v3 or v4")
    p.add_argument("--surfaces", nargs="+", default=list(V2_SURFACES), choices=list(V2_SURFACES),
                   help="the floors (default: all four)")
    p.add_argument("--out", type=Path, help=f"the JSON file written (default results/identify/<drive>_{record}.json)")


def out_path(args: argparse.Namespace, record: str) -> Path:
    """``--out``, or the default of :func:`add_floor_arguments` for ``--drive``."""
    return args.out or Path(f"results/identify/{args.drive}_{record}.json")


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(prog="python -m benchmarks.identify.v2_checks", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_floor_arguments(p, "checks")
    p.add_argument("--timesteps", type=float, nargs="*", default=None, help="default: each preset's own")
    p.add_argument("--reference", type=float, default=REFERENCE,
                   help=f"the reference's timestep in s (default {REFERENCE:g})")
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="the seeds (default 0 1 2)")
    p.add_argument("--epochs", type=int, default=400, help="random epochs per seed on the free floor")
    p.add_argument("--box-epochs", type=int, default=200, help="random epochs per seed in the box (0: none)")
    p.add_argument("--speed-timesteps", type=float, nargs="*", default=[0.005], help="none: no speed run")
    p.add_argument("--speed-epochs", type=int, default=400, help="speed run: epochs per round (default 400)")
    p.add_argument("--speed-rounds", type=int, default=3,
                   help="speed run: interleaved rounds, medians reported (default 3)")
    p.add_argument("--merge", type=Path, nargs="+", help="join these outputs' floors (and speed) into --out; runs nothing")
    a = p.parse_args(argv)
    a.out = out_path(a, "checks")
    if a.merge:
        return merge(a.merge, a.out)
    if a.epochs < 1 or a.box_epochs < 0 or a.speed_epochs < 1 or a.speed_rounds < 1:
        p.error("give positive --epochs, --speed-epochs, --speed-rounds and a --box-epochs of 0 or more")
    floors = {}
    for surface in a.surfaces:
        drive = SURFACE_DRIVES[a.drive][surface]
        timesteps = a.timesteps or [drive.timestep]
        t0 = time.time()
        ref = quantities(drive, a.reference, a.seeds, a.epochs, a.box_epochs)
        rows = {}
        for ts in timesteps:
            q = quantities(drive, ts, a.seeds, a.epochs, a.box_epochs)
            off = {part: percent_off(q[part], ref[part]) for part in ("free", "box")}
            rows[str(ts)] = {"values": q, "percent_off": off, "worst_free": worst(off["free"]),
                             "worst_box": worst(off["box"])}
            print(f"{surface} {ts * 1000:g} ms against {a.reference * 1000:g} ms: worst free {worst(off['free']):.2f} %, "
                  f"box {worst(off['box']):.2f} %; " + ", ".join(f"{k} {v:+.2f}" for k, v in off["free"].items()), flush=True)
        floors[surface] = {"reference": ref, "timesteps": rows, "seconds": time.time() - t0}
    result = {"config": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(a).items()},
              "tolerance_percent": {"free": FREE_TOLERANCE, "box": BOX_TOLERANCE}, "floors": floors}
    if a.speed_timesteps:
        from benchmarks.speed import EnvSpeedArgs, env_speed

        sp = env_speed(EnvSpeedArgs(epochs=a.speed_epochs, rounds=a.speed_rounds,
                                    timesteps=tuple(a.speed_timesteps), drives=(a.drive, "v1")))
        for r in sp["results"]:
            print(f"{r['env']} {r['timestep'] * 1000:g} ms: {r['env_epochs_per_s']:.0f} epochs/s, "
                  f"{r['real_time_factor']:.0f}x real time, to mj_step {r['ratio_to_mj_step']:.3f}")
        result["speed"] = sp
    result["load_average_after"] = list(os.getloadavg())
    result["versions"] = library_versions()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
