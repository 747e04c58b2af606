"""Fit the drive's free constants to recordings (issue #26), in three stages.

The drive form is ``robotino_env.drive.Drive`` with MuJoCo's ``implicitfast`` integrator, the motor's
torque constant (0.0514 N m/A) and rotor inertia (1.04e-5 kg m^2) fixed at their sourced values
(BrOleg5's ``get_robot_parameters.m`` and identified motor model), the torque limit fixed, and these
free: the servo gain kv, the no-load current I0 and its speed term c (shared by every surface), the
dead time and ramp (shared), and the wheels' dry friction per surface.

1. ``fit_steady``: kv, I0, c and the frictions by least squares on the steady means (t >= 1.5 s) of
   each motor's current (scaled by 0.05 A) and velocity (scaled by 1 rad/s), dead time and ramp
   held. The simulation runs only ``steady_duration`` s (it settles within 0.5 s); the recordings'
   targets are their whole steady windows.
2. ``fit_transient``: dead time and ramp on a grid, by the RMS of the driven motors' velocity over the
   first 0.6 s (the physics runs in 5 ms steps, so these two are not smooth; a grid is honest).
3. ``fit_steady`` again with the chosen dead time and ramp.

``fit_surface`` fits one surface's friction alone with everything else held (the held-out surface).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import least_squares, minimize_scalar

from benchmarks.identify import compare, replay
from benchmarks.identify.data import Recording
from robotino_env.drive import Drive

TORQUE_CONSTANT = 0.0514  # N m/A, Dunkermotoren GR 42x25 (BrOleg5 get_robot_parameters.m)
ROTOR_INERTIA = 1.04e-5  # kg m^2 at the shaft, BrOleg5/Slippage-compensation's identified motor model
TORQUE_LIMIT = 1.2  # N m at the wheel (1.46 A above I0), chosen: above every recorded steady current
CURRENT_SCALE, VELOCITY_SCALE = 0.05, 1.0  # A, rad/s: residual units
TRANSIENT_WINDOW = 0.6  # s: the step responses are read in the first 0.6 s


@dataclass(frozen=True)
class Params:
    """The free constants: shared ones and the wheels' dry friction per surface (N m)."""

    servo_gain: float
    current_offset: float
    current_per_speed: float
    dead_time: float
    ramp_time: float
    friction: dict
    axle_friction: float = 0.0

    def drive(self, surface: str, timestep: float = 0.005) -> Drive:
        return Drive(
            name=f"fit:{surface}", integrator="implicitfast", ramp_time=self.ramp_time,
            servo_gain=self.servo_gain, torque_limit=TORQUE_LIMIT, current_offset=self.current_offset,
            current_per_speed=self.current_per_speed, torque_constant=TORQUE_CONSTANT, timestep=timestep,
            dead_time=self.dead_time, wheel_friction=self.friction[surface], rotor_inertia=ROTOR_INERTIA,
            axle_friction=self.axle_friction,
        )


def _truncate(rec: Recording, duration: float) -> Recording:
    m = rec.t <= duration
    return replace(rec, t=rec.t[m], setpoint=rec.setpoint[m], velocity=rec.velocity[m], current=rec.current[m],
                   pose=rec.pose[m])


def _simulate(params: Params, recs: list[Recording], duration: float) -> list[replay.SimTrace]:
    out = {}
    for surface in sorted({r.surface for r in recs}):
        env = replay.make_env(params.drive(surface))
        for r in recs:
            if r.surface == surface:
                out[r.name] = replay.replay(_truncate(r, duration), env=env)
    return [out[r.name] for r in recs]


def steady_residuals(params: Params, recs: list[Recording], duration: float = 2.5) -> np.ndarray:
    res = []
    for rec, tr in zip(recs, _simulate(params, recs, duration)):
        res.append((compare.steady(tr.t, tr.current) - compare.steady(rec.t, rec.current)) / CURRENT_SCALE)
        res.append((compare.steady(tr.t, tr.velocity) - compare.steady(rec.t, rec.velocity)) / VELOCITY_SCALE)
    return np.concatenate(res)


RESPONSE_SHARES = (0.5, 0.8)  # of the steady velocity: the step response's two times


def response_times(t: np.ndarray, velocity: np.ndarray, setpoint: np.ndarray, steady_velocity: np.ndarray) -> list[float]:
    """Times (s) at which every driven motor first reaches each RESPONSE_SHARES of its steady velocity."""
    on = compare.driven(setpoint[0])
    share = velocity[:, on] / steady_velocity[on]
    out = []
    for q in RESPONSE_SHARES:
        reached = np.all(share >= q, axis=1)
        k = int(np.argmax(reached))
        out.append(float(t[k]) if reached[k] else float("nan"))
    return out


def transient_error(params: Params, recs: list[Recording]) -> float:
    """RMS (s) over RESPONSE_SHARES of the median response time's error (sim minus recorded). The
    recordings' 30 ms rows are jittered in phase, so the median over runs resolves finer than a row."""
    rec_t, sim_t = [], []
    for rec, tr in zip(recs, _simulate(params, recs, TRANSIENT_WINDOW)):
        m = rec.t <= TRANSIENT_WINDOW
        steady = compare.steady(rec.t, rec.velocity)
        rec_t.append(response_times(rec.t[m], rec.velocity[m], rec.setpoint, steady))
        sim_t.append(response_times(tr.t, tr.velocity, rec.setpoint, compare.steady(tr.t, tr.velocity) if tr.t[-1] >= 1.5
                                    else tr.velocity[-3:].mean(axis=0)))
    d = np.nanmedian(np.array(sim_t), axis=0) - np.nanmedian(np.array(rec_t), axis=0)
    return float(np.sqrt(np.mean(d ** 2)))


def fit_steady(start: Params, recs: list[Recording], duration: float = 2.5, max_nfev: int = 30) -> tuple[Params, dict]:
    """Least squares over kv, I0, c and each surface's friction (log-scaled, bounded)."""
    surfaces = sorted({r.surface for r in recs})

    def unpack(x: np.ndarray) -> Params:
        kv, i0, c, axle = np.exp(x[:4])
        return replace(start, servo_gain=kv, current_offset=i0, current_per_speed=c, axle_friction=axle,
                       friction={**start.friction, **{s: float(np.exp(v)) for s, v in zip(surfaces, x[4:])}})

    x0 = np.log([start.servo_gain, start.current_offset, max(start.current_per_speed, 1e-4),
                 max(start.axle_friction, 1e-3)] + [start.friction[s] for s in surfaces])
    lo = np.log([0.05, 1e-3, 1e-5, 1e-4] + [1e-3] * len(surfaces))
    hi = np.log([10.0, 0.5, 0.2, 1.0] + [1.5] * len(surfaces))
    sol = least_squares(lambda x: steady_residuals(unpack(x), recs, duration), np.clip(x0, lo, hi),
                        bounds=(lo, hi), diff_step=1e-3, x_scale=1.0, xtol=1e-4, ftol=1e-5, max_nfev=max_nfev)
    return unpack(sol.x), {"cost": float(sol.cost), "nfev": int(sol.nfev), "rms": float(np.sqrt(np.mean(sol.fun ** 2)))}


def fit_transient(start: Params, recs: list[Recording], dead_times=None, ramp_times=None) -> tuple[Params, dict]:
    """Dead time and ramp on a grid (5 ms steps for the dead time)."""
    dead_times = np.round(np.arange(0.0, 0.121, 0.01), 3) if dead_times is None else dead_times
    ramp_times = (0.0, 0.025, 0.05, 0.1) if ramp_times is None else ramp_times
    scores = {}
    for d in dead_times:
        for r in ramp_times:
            scores[(float(d), float(r))] = transient_error(replace(start, dead_time=float(d), ramp_time=float(r)), recs)
    (d, r), best = min(scores.items(), key=lambda kv: kv[1])
    return replace(start, dead_time=d, ramp_time=r), {"rms": best, "grid": {f"{k[0]:g}/{k[1]:g}": v for k, v in scores.items()}}


def fit_surface(start: Params, surface: str, recs: list[Recording], duration: float = 2.5) -> tuple[Params, dict]:
    """One surface's friction alone (the held-out surface), everything else held."""
    recs = [r for r in recs if r.surface == surface]

    def cost(logf: float) -> float:
        p = replace(start, friction={**start.friction, surface: math.exp(logf)})
        return float(np.sum(steady_residuals(p, recs, duration) ** 2))

    sol = minimize_scalar(cost, bounds=(math.log(1e-3), math.log(1.5)), method="bounded", options={"xatol": 1e-3})
    return replace(start, friction={**start.friction, surface: float(math.exp(sol.x))}), {"cost": float(sol.fun)}


def fit(recs: list[Recording], start: Params, duration: float = 2.5, dead_times=None, ramp_times=None,
        log=print) -> tuple[Params, dict]:
    """The three stages on ``recs`` (their surfaces' frictions are fit; others in ``start`` are kept)."""
    p, s1 = fit_steady(start, recs, duration)
    log(f"stage 1 (steady): {p} {s1}")
    p, s2 = fit_transient(p, recs, dead_times, ramp_times)
    log(f"stage 2 (transient): dead {p.dead_time} s, ramp {p.ramp_time} s, median response-time error {s2['rms']:.4f} s")
    p, s3 = fit_steady(p, recs, duration, max_nfev=10)
    log(f"stage 3 (steady): {p} {s3}")
    return p, {"steady1": s1, "transient": s2, "steady": s3}


#: Where the fit starts (chosen by hand from the recorded steady states: kv from the gray deficit, the
#: frictions from the forward currents, dead time from the 0.12 s to half speed).
START = Params(servo_gain=1.55, current_offset=0.012, current_per_speed=0.001, dead_time=0.05, ramp_time=0.0,
               friction={"gray": 0.4, "green": 0.4, "brown": 0.15, "table": 0.04}, axle_friction=0.1)


def params_to_json(p: Params) -> dict:
    return {"servo_gain": float(p.servo_gain), "current_offset": float(p.current_offset),
            "current_per_speed": float(p.current_per_speed), "dead_time": float(p.dead_time),
            "ramp_time": float(p.ramp_time), "friction": {k: float(v) for k, v in p.friction.items()},
            "axle_friction": float(p.axle_friction),
            "fixed": {"torque_constant": TORQUE_CONSTANT, "rotor_inertia": ROTOR_INERTIA, "torque_limit": TORQUE_LIMIT,
                      "integrator": "implicitfast", "timestep": 0.005}}


def params_from_json(d: dict) -> Params:
    return Params(servo_gain=d["servo_gain"], current_offset=d["current_offset"],
                  current_per_speed=d["current_per_speed"], dead_time=d["dead_time"], ramp_time=d["ramp_time"],
                  friction=dict(d["friction"]), axle_friction=d.get("axle_friction", 0.0))


def main(argv: list[str] | None = None) -> None:
    """python -m benchmarks.identify.fit: the fit on the training split, to results/identify/fit.json."""
    import argparse
    import json
    import time
    from pathlib import Path

    from benchmarks.common import library_versions
    from benchmarks.identify import data

    parser = argparse.ArgumentParser(description="Fit the drive on the training split (benchmarks.identify.data.split_of)")
    parser.add_argument("--out", type=Path, default=Path("results/identify/fit.json"))
    args = parser.parse_args(argv)
    t0 = time.time()
    train = [r for s in data.SURFACES for r in data.load_surface(s) if data.split_of(r) == "train"]
    p, info = fit(train, START)
    # the held-out surface: only its friction, from its training directions and speeds
    own = [r for r in data.load_surface(data.HELDOUT_SURFACE) if data.split_of(r) == "heldout-surface"]
    p, info["heldout_surface"] = fit_surface(p, data.HELDOUT_SURFACE, own)
    print(f"{data.HELDOUT_SURFACE} friction from its own training runs: {p.friction[data.HELDOUT_SURFACE]:.4f} N m")
    out = {"params": params_to_json(p), "info": info, "train_runs": [r.name for r in train],
           "heldout_surface_runs": [r.name for r in own], "seconds": time.time() - t0, "versions": library_versions()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1))
    print(json.dumps(out["params"], indent=1))


if __name__ == "__main__":
    main()
