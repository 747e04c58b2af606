"""v2 (the default floor) at 5 ms against 1 ms, and env speed v2 against v1 side by side.

    python -m benchmarks.identify.v2_checks [EPOCHS]     # writes results/identify/v2_checks.json

Uses benchmarks.drive (switch peaks, random epochs, forward and stall currents) and benchmarks.speed.
The speed rows are only comparable within one run; on a shared machine they are noise.
"""
import json, sys, time
import numpy as np
from benchmarks import drive as bd
from benchmarks.speed import EnvSpeedArgs, env_speed
out = {}
for ts in (0.005, 0.001):
    t0 = time.time()
    peaks = bd.switch_peaks("v2", ts)
    rr = bd.random_run("v2", ts, epochs=int(sys.argv[1]) if len(sys.argv) > 1 else 100, seed=0)
    fc = bd.forward_currents("v2", ts)
    sc = bd.stall_currents("v2", ts)
    out[ts] = {"peak_max": max(peaks.values()), "peak_rest_forward": peaks[("rest", "forward")],
               "peak_reversal": peaks[("forward", "backward")],
               "random_utility": rr.utility, "random_terms": rr.terms, "random_yaw_deg": rr.yaw_change_deg,
               "random_currents": rr.currents.tolist(), "forward_currents": fc.tolist(), "stall_currents": sc.tolist(),
               "seconds": time.time() - t0}
    print(ts, json.dumps(out[ts]), flush=True)
for k in ("random_utility", "peak_max"):
    print(k, "5 ms / 1 ms - 1:", out[0.005][k] / out[0.001][k] - 1)
for t in bd.TERMS:
    print(t, out[0.005]["random_terms"][t] / out[0.001]["random_terms"][t] - 1)
sp = env_speed(EnvSpeedArgs(epochs=400, rounds=3, timesteps=(0.005,), drives=("v2", "v1")))
for r in sp["results"]:
    print(r["env"], "RTF %.0f" % r["real_time_factor"], "ratio to mj_step %.3f" % r["ratio_to_mj_step"], "to rollout %.3f" % r["ratio_to_rollout"])
import os; os.makedirs("results/identify", exist_ok=True)
json.dump({"convergence": {str(k): v for k, v in out.items()}, "speed": sp}, open("results/identify/v2_checks.json", "w"), indent=1)
