"""The v2 drive (its default floor) against v1's timestep rule, and env speed v2 against v1 side by side.

    python -m benchmarks.identify.v2_checks                       # 5 ms against 1 ms, speed at 5 ms
    python -m benchmarks.identify.v2_checks --timesteps 0.005 0.0025 0.002 0.00125 0.001 \\
        --speed-timesteps 0.005 0.00125 --out assets/data/identify/v2_timesteps.json

Convergence (benchmarks.drive: switch peaks, random epochs, forward and stall currents) at each of
``--timesteps``; every value is compared with the smallest timestep's (v1's rule: within 3 %).
Speed (benchmarks.speed env) for v2 and v1 at each of ``--speed-timesteps``, in one run: the rows are
comparable with each other, their absolute values only on an idle machine.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from benchmarks import drive as bd
from benchmarks.speed import EnvSpeedArgs, env_speed


def convergence(timestep: float, epochs: int) -> dict:
    t0 = time.time()
    peaks = bd.switch_peaks("v2", timestep)
    rr = bd.random_run("v2", timestep, epochs=epochs, seed=0)
    return {"peak_max": max(peaks.values()), "peak_rest_forward": peaks[("rest", "forward")],
            "peak_reversal": peaks[("forward", "backward")],
            "random_utility": rr.utility, "random_terms": rr.terms, "random_yaw_deg": rr.yaw_change_deg,
            "random_currents": rr.currents.tolist(), "forward_currents": bd.forward_currents("v2", timestep).tolist(),
            "stall_currents": bd.stall_currents("v2", timestep).tolist(), "seconds": time.time() - t0}


def off_reference(out: dict[str, dict]) -> dict[str, dict[str, float]]:
    """Per timestep, each scalar's relative difference to the smallest timestep's, in %."""
    ref = out[min(out, key=float)]

    def scalars(r):
        return {"peak_max": r["peak_max"], "random_utility": r["random_utility"], **r["random_terms"]}

    base = scalars(ref)
    return {ts: {k: 100.0 * (v / base[k] - 1.0) for k, v in scalars(r).items()} for ts, r in out.items()}


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timesteps", type=float, nargs="+", default=[0.005, 0.001])
    p.add_argument("--speed-timesteps", type=float, nargs="*", default=[0.005], help="none: no speed run")
    p.add_argument("--epochs", type=int, default=100, help="random epochs of the convergence run")
    p.add_argument("--speed-epochs", type=int, default=400)
    p.add_argument("--speed-rounds", type=int, default=3)
    p.add_argument("--out", type=Path, default=Path("results/identify/v2_checks.json"))
    a = p.parse_args(argv)
    if len(a.timesteps) < 2 or a.epochs < 1 or a.speed_epochs < 1 or a.speed_rounds < 1:
        p.error("give at least two --timesteps, and positive --epochs, --speed-epochs, --speed-rounds")
    out = {}
    for ts in a.timesteps:
        out[str(ts)] = convergence(ts, a.epochs)
    off = off_reference(out)
    for ts, d in off.items():
        print(f"{float(ts) * 1000:g} ms:", ", ".join(f"{k} {v:+.1f} %" for k, v in d.items()), flush=True)
    result = {"convergence": out, "percent_off_smallest_timestep": off}
    if a.speed_timesteps:
        sp = env_speed(EnvSpeedArgs(epochs=a.speed_epochs, rounds=a.speed_rounds,
                                    timesteps=tuple(a.speed_timesteps), drives=("v2", "v1")))
        for r in sp["results"]:
            print(f"{r['env']} {r['timestep'] * 1000:g} ms: {r['env_epochs_per_s']:.0f} epochs/s, "
                  f"{r['real_time_factor']:.0f}x real time, to mj_step {r['ratio_to_mj_step']:.3f}")
        result["speed"] = sp
        result["load_average_after"] = list(os.getloadavg())
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
