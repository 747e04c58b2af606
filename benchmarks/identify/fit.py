"""Fit the drive's free constants to recordings, in three stages.

The drive form is ``robotino_env.drive.Drive`` as v2 runs it (MuJoCo's Euler integrator, the
set-point read at each physics step's start, the rotor's armature compiled in, the wheel-floor
contact's time constant ``CONTACT_TIMECONST``, each floor at its preset's timestep,
``SURFACE_TIMESTEP``; the wheel-floor friction the XML's 1.0 on every floor, where brown's and the
table's presets have 1.2: over every third run of those floors that moves a steady current mean by
at most 0.025 A and a first epoch's mean by 0.014 A), the motor's torque constant (0.0514 N m/A) and rotor
inertia (1.04e-5 kg m^2) fixed at their sourced values (BrOleg5's ``get_robot_parameters.m`` and
identified motor model), the torque limit fixed, and these free: the servo gain kv, the no-load
current I0 and its speed term c and the axle friction (shared by every surface), the dead time and
ramp (shared), and per surface the wheels' dry friction and their rolling radius (the slip). The v3
form (``--form v3``, RobotinoBox-v3) gives each surface its own axle friction and adds a speed
shortfall shared by every surface (``Drive.speed_shortfall``). The v4 form (``--form v4``,
RobotinoBox-v4) gives each surface its own shortfall too, runs each floor at its v4 preset's timestep
(``V4_TIMESTEP``) and holds the torque limit at 1.3 N m (``TORQUE_LIMITS``).

1. ``fit_steady``: kv, the axle friction, the frictions and the rolling radii by least squares on the
   steady means (t >= 1.5 s) of each motor's current (scaled by 0.05 A) and velocity (scaled by
   1 rad/s) and of the body speed over the set speed (the camera's; scaled by 0.02), dead time and
   ramp held; I0 and c, which only read out, by linear least squares inside every evaluation
   (``no_load_terms``), and from several starts of kv (the least cost kept). The simulation runs
   only ``duration`` s (it settles within 0.5 s); the recordings' targets are their whole steady
   windows.
2. ``fit_transient``: dead time and ramp on a grid (dead time in 5 ms steps, the physics step, so
   finer steps could not be told apart; ramps 0, 25, 50, 100 ms), by the RMS over
   ``RESPONSE_SHARES`` of the median error of the time to that share of the set-point
   (``compare.response_time``, the one definition of the response time); of the grid points within
   ``TRANSIENT_TIE`` of the best, the longest ramp.
3. ``fit_steady`` again with the chosen dead time and ramp.

``fit_surface`` fits one surface's friction alone with everything else held (the held-out surface).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares, lsq_linear

from benchmarks.identify import compare, replay
from benchmarks.identify.data import Recording
from robotino_env.drive import V4_TIMESTEP, V4_TORQUE_LIMIT, Drive

TORQUE_CONSTANT = 0.0514  # N m/A, Dunkermotoren GR 42x25 (BrOleg5 get_robot_parameters.m)
ROTOR_INERTIA = 1.04e-5  # kg m^2 at the shaft, BrOleg5/Slippage-compensation's identified motor model
TORQUE_LIMIT = 1.2  # N m at the wheel (1.46 A above I0), chosen: above every recorded steady current
#: The torque limit each form holds (N m at the wheel); v4's is robotino_env.drive.V4_TORQUE_LIMIT, which
#: says why.
TORQUE_LIMITS = {"v2": TORQUE_LIMIT, "v3": TORQUE_LIMIT, "v4": V4_TORQUE_LIMIT}
CURRENT_SCALE, VELOCITY_SCALE = 0.05, 1.0  # A, rad/s: residual units
TRANSIENT_WINDOW = 0.6  # s: the step responses are read in the first 0.6 s
BODY_SCALE = 0.02  # residual unit of the body speed over the set speed
#: Step of the finite-difference Jacobian. SciPy steps each variable by ``diff_step * |x|``, so
#: fit_steady solves for variables that sit near 1 (:func:`_near_one`): about 1 % of kv, of a friction
#: and of a radius (the step in their log), and about 0.01 N m of the axle friction, whatever their
#: values. At 1e-3 the residuals are not smooth: the wheels' dry friction lets a replay settle in one of
#: several states, and on gray the Jacobian's columns changed 2x between neighbouring points.
DIFF_STEP = 1e-2
AXLE_MAX = 0.3  # N m at the wheel: the v2 form's axle friction's upper bound (a quarter of the torque limit)
AXLE_MAX_V3 = 0.5  # N m: the v3 form's, per floor, where it takes over from the wheel friction
#: fit_steady's xtol per form. The v3 form's 11 variables on residuals that are not smooth below the
#: Jacobian's step: at 1e-5 the trust region shrank until all four starts stopped on the synthetic
#: recordings of tests/test_bench_identify.py (costs 2.4-140, planted 0); at 1e-8 two of them reach the
#: planted constants. The v4 form keeps 1e-8, at which two of its four starts reach its planted
#: constants too. v2's fits were made at 1e-5.
XTOL = {"v2": 1e-5, "v3": 1e-8, "v4": 1e-8}
SHORTFALL_MAX = 0.5  # rad/s at the wheel: the speed shortfall's upper bound (a fifth of 0.1 m/s's set-point)
#: I0 (A) and c (A s/rad at the wheel) bounds of the linear least squares (no_load_terms)
NO_LOAD_LO, NO_LOAD_HI = (0.0, 0.0), (0.5, 0.2)
#: kv's other starts of fit_steady(starts=...): scaled by these (so at most 1 + 3 starts)
KV_START_SCALES = (0.7, 1.4, 2.0)
MAX_STARTS = 1 + len(KV_START_SCALES)
INTEGRATOR, SETPOINT_AT = "euler", "start"  # v2's (robotino_env.drive.DRIVES_V2)
CONTACT_TIMECONST = 0.01  # s, the wheel-floor contact's (Drive.contact_timeconst)
#: Each floor's physics timestep (s), as its v2 preset runs it; a floor not named runs at 5 ms. The v2
#: and v3 forms are fit at these; the v4 form at its presets' own (robotino_env.drive.V4_TIMESTEP).
SURFACE_TIMESTEP = {"gray": 0.00125, "green": 0.00125}
#: Dead times of the transient grid: 0 to 120 ms in 5 ms steps.
DEAD_TIMES = tuple(round(0.005 * k, 3) for k in range(25))
RAMP_TIMES = (0.0, 0.025, 0.05, 0.1)
#: Transient errors (s) within this of the grid's best are ties: the recordings' 30 ms rows, jittered
#: in phase, resolve the median response time to about a millisecond.
TRANSIENT_TIE = 0.001


#: The drive forms the fit knows: "v2" (one axle friction shared by every floor, no speed shortfall),
#: "v3" (each floor's own axle friction, and a speed shortfall shared by every floor) and "v4" (each
#: floor's own axle friction and speed shortfall).
FORMS = ("v2", "v3", "v4")


@dataclass(frozen=True)
class Params:
    """The free constants: shared ones and the wheels' dry friction per surface (N m).

    ``axle_friction`` is one number for every surface (the v2 form) or a dict per surface (v3, v4);
    ``speed_shortfall`` (rad/s at the wheel, ``Drive.speed_shortfall``) is 0 in the v2 form, one number
    in v3 and a dict per surface in v4."""

    servo_gain: float
    current_offset: float
    current_per_speed: float
    dead_time: float
    ramp_time: float
    friction: dict
    axle_friction: "float | dict" = 0.0
    rolling_radius: dict = field(default_factory=dict)  # m per surface; absent: the wheels' 0.04 m
    speed_shortfall: "float | dict" = 0.0

    @property
    def form(self) -> str:
        """ "v4" where the shortfall is per surface, "v3" where only the axle friction is, else "v2"."""
        if isinstance(self.speed_shortfall, dict):
            return "v4"
        return "v3" if isinstance(self.axle_friction, dict) else "v2"

    def shortfall(self, surface: str) -> float:
        """The speed shortfall on ``surface`` (rad/s at the wheel): its own in the v4 form (0 if it has
        none), else the shared one."""
        return _on(self.speed_shortfall, surface)

    def axle(self, surface: str) -> float:
        """The axle friction on ``surface`` (N m): its own in the v3 and v4 forms (0 if it has none), else the
        shared one."""
        return _on(self.axle_friction, surface)

    def timestep(self, surface: str) -> float:
        """The physics timestep ``surface`` is fit at (s): the v4 presets' in the v4 form, else ``SURFACE_TIMESTEP``'s."""
        if self.form == "v4":
            return V4_TIMESTEP.get(surface, 0.005)
        return SURFACE_TIMESTEP.get(surface, 0.005)

    def drive(self, surface: str, timestep: float | None = None) -> Drive:
        return Drive(
            name=f"fit:{surface}", integrator=INTEGRATOR, ramp_time=self.ramp_time,
            servo_gain=self.servo_gain, torque_limit=TORQUE_LIMITS[self.form], current_offset=self.current_offset,
            current_per_speed=self.current_per_speed, torque_constant=TORQUE_CONSTANT,
            timestep=self.timestep(surface) if timestep is None else timestep,
            dead_time=self.dead_time, wheel_friction=self.friction[surface], rotor_inertia=ROTOR_INERTIA,
            axle_friction=self.axle(surface), setpoint_at=SETPOINT_AT,
            rolling_radius=self.rolling_radius.get(surface, 0.0), compiled_inertia=True,
            contact_timeconst=CONTACT_TIMECONST, speed_shortfall=self.shortfall(surface),
        )


def _on(value: "float | dict", surface: str) -> float:
    """A constant shared by every surface (a number) or given per surface (a dict; 0 where absent), on ``surface``."""
    return float(value.get(surface, 0.0)) if isinstance(value, dict) else float(value)


def as_form(p: Params, form: str) -> Params:
    """``p`` in the given form. A constant that becomes per surface gives every surface of
    ``p.friction`` the shared value (v2 -> v3: the axle friction, keeping the shortfall; -> v4: the
    axle friction and the shortfall); one that becomes shared takes the mean over the surfaces (v4 ->
    v3: the shortfall; -> v2: the axle friction, and the shortfall is dropped)."""
    if form not in FORMS:
        raise ValueError(f"form must be one of {list(FORMS)}, got {form!r}")
    if form == p.form and (form != "v4" or isinstance(p.axle_friction, dict)):
        return p
    mean = lambda d: float(np.mean(list(d.values()))) if d else 0.0  # noqa: E731
    axle = p.axle_friction if isinstance(p.axle_friction, dict) else {s: float(p.axle_friction) for s in p.friction}
    shortfall = mean(p.speed_shortfall) if isinstance(p.speed_shortfall, dict) else float(p.speed_shortfall)
    if form == "v4":
        per = p.speed_shortfall if isinstance(p.speed_shortfall, dict) else {s: shortfall for s in p.friction}
        return replace(p, axle_friction=axle, speed_shortfall=per)
    if form == "v3":
        return replace(p, axle_friction=axle, speed_shortfall=shortfall)
    return replace(p, axle_friction=mean(axle), speed_shortfall=0.0)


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


def _steady_parts(params: Params, recs: list[Recording], duration: float) -> list[tuple]:
    """Per run, the steady means the residuals compare: the simulated current without the no-load terms
    I0 and c |omega| (which only read out, they do not move the robot), the simulated mean |wheel
    speed| (rad/s), the velocity (rad/s at the shaft) and body speed, and the recording's."""
    bare = replace(params, current_offset=0.0, current_per_speed=0.0)
    out = []
    for rec, tr in zip(recs, _simulate(bare, recs, duration)):
        body = compare.body_speed(rec.t, rec.pose) if rec.speed > 0 else float("nan")
        out.append((compare.steady(tr.t, tr.current), compare.steady(tr.t, np.abs(tr.velocity)) / replay.GEAR,
                    compare.steady(tr.t, tr.velocity), compare.body_speed(tr.t, tr.pose) if math.isfinite(body) else body,
                    compare.steady(rec.t, rec.current), compare.steady(rec.t, rec.velocity), body, rec.speed))
    return out


def no_load_terms(parts: list[tuple]) -> tuple[float, float]:
    """I0 and c by bounded linear least squares: the recorded steady current minus the simulated one
    without them is I0 + c |omega| per motor and run, so they need no simulation of their own."""
    speed = np.concatenate([p[1] for p in parts])
    gap = np.concatenate([p[4] - p[0] for p in parts])
    sol = lsq_linear(np.stack([np.ones_like(speed), speed], axis=1), gap, bounds=(NO_LOAD_LO, NO_LOAD_HI))
    return float(sol.x[0]), float(sol.x[1])


def _residuals(parts: list[tuple], i0: float, c: float) -> np.ndarray:
    res = []
    for bare, speed, vel, body, rec_cur, rec_vel, rec_body, set_speed in parts:
        res.append((bare + i0 + c * speed - rec_cur) / CURRENT_SCALE)
        res.append((vel - rec_vel) / VELOCITY_SCALE)
        if math.isfinite(rec_body) and set_speed > 0:
            res.append(np.array([(body - rec_body) / set_speed / BODY_SCALE]))
    return np.concatenate(res)


def steady_residuals(params: Params, recs: list[Recording], duration: float = 2.5) -> np.ndarray:
    """Sim minus recorded steady means: each motor's current (in CURRENT_SCALE) and velocity (in
    VELOCITY_SCALE), and the body speed over the set speed (in BODY_SCALE) where there is a camera."""
    return _residuals(_steady_parts(params, recs, duration), params.current_offset, params.current_per_speed)


RESPONSE_SHARES = (0.25, 0.5)  # of the set-point: the step response's two times (compare.response_time)


def response_times(t: np.ndarray, velocity: np.ndarray, setpoint: np.ndarray) -> list[float]:
    """Times (s) at which every driven motor first reaches each RESPONSE_SHARES of its set-point."""
    return [compare.response_time(t, velocity, setpoint, q) for q in RESPONSE_SHARES]


def transient_error(params: Params, recs: list[Recording]) -> float:
    """RMS (s) over RESPONSE_SHARES of the median response time's error (sim minus recorded). The
    recordings' 30 ms rows are jittered in phase, so the median over runs resolves finer than a row."""
    rec_t, sim_t = [], []
    for rec, tr in zip(recs, _simulate(params, recs, TRANSIENT_WINDOW)):
        m = rec.t <= TRANSIENT_WINDOW
        rec_t.append(response_times(rec.t[m], rec.velocity[m], rec.setpoint))
        sim_t.append(response_times(tr.t, tr.velocity, rec.setpoint))
    d = np.nanmedian(np.array(sim_t), axis=0) - np.nanmedian(np.array(rec_t), axis=0)
    return float(np.sqrt(np.mean(d ** 2)))


def fit_steady(start: Params, recs: list[Recording], duration: float = 2.5, max_nfev: int = 30,
               starts: int = 1) -> tuple[Params, dict]:
    """Least squares over kv, the axle friction, each surface's friction and, where the recordings
    have a camera, its rolling radius; in the v3 form (``start.form``) also the speed shortfall, and
    an axle friction per surface; in the v4 form a shortfall per surface too. I0 and c at every evaluation by linear least squares
    (``no_load_terms``). kv, the frictions and the radii are log-scaled; the axle frictions and the
    shortfall are not, since their best value may be 0. ``starts`` > 1 also starts from kv scaled by
    each of ``KV_START_SCALES`` and keeps the least cost: the steady residuals have more than one minimum."""
    if not 1 <= starts <= MAX_STARTS:
        raise ValueError(f"starts must be 1 to {MAX_STARTS} (kv as given, then scaled by {KV_START_SCALES}), got {starts}")
    surfaces = sorted({r.surface for r in recs})
    slipping = sorted({r.surface for r in recs if np.isfinite(r.pose).all() and r.speed > 0})
    form = start.form
    # the linear variables after kv: v2 the axle friction; v3 the shortfall and an axle friction per
    # surface; v4 a shortfall per surface, then an axle friction per surface
    n_short = {"v2": 0, "v3": 1, "v4": len(surfaces)}[form]
    n_lin = n_short + (len(surfaces) if form != "v2" else 1)
    n = 1 + n_lin + len(surfaces)
    memo: dict[bytes, tuple] = {}

    def unpack(x: np.ndarray) -> Params:
        if form == "v2":
            lin = {"axle_friction": float(x[1])}
        else:
            axle = {**start.axle_friction, **{s: float(v) for s, v in zip(surfaces, x[1 + n_short : 1 + n_lin])}}
            short = (float(x[1]) if form == "v3" else
                     {**start.speed_shortfall, **{s: float(v) for s, v in zip(surfaces, x[1 : 1 + n_short])}})
            lin = {"speed_shortfall": short, "axle_friction": axle}
        return replace(start, servo_gain=float(np.exp(x[0])), **lin,
                       friction={**start.friction, **{s: float(np.exp(v)) for s, v in zip(surfaces, x[1 + n_lin : n])}},
                       rolling_radius={**start.rolling_radius, **{s: float(np.exp(v)) for s, v in zip(slipping, x[n:])}})

    def parts(x: np.ndarray) -> list[tuple]:
        key = x.tobytes()
        if key not in memo:
            memo[key] = _steady_parts(unpack(x), recs, duration)
        return memo[key]

    def fun(x: np.ndarray) -> np.ndarray:
        p = parts(x)
        return _residuals(p, *no_load_terms(p))

    if form == "v2":
        lin0, lin_hi = [start.axle_friction], [AXLE_MAX]
    else:
        short0 = [start.speed_shortfall] if form == "v3" else [start.shortfall(s) for s in surfaces]
        lin0 = short0 + [start.axle(s) for s in surfaces]
        lin_hi = [SHORTFALL_MAX] * n_short + [AXLE_MAX_V3] * len(surfaces)
    lin_lo = [0.0] * n_lin
    x0 = np.array([math.log(start.servo_gain)] + lin0 + [math.log(start.friction[s]) for s in surfaces]
                  + [math.log(start.rolling_radius.get(s, 0.039)) for s in slipping])
    lo = np.array([math.log(0.05)] + lin_lo + [math.log(1e-3)] * len(surfaces) + [math.log(0.01)] * len(slipping))
    hi = np.array([math.log(10.0)] + lin_hi + [math.log(1.5)] * len(surfaces) + [math.log(0.04)] * len(slipping))
    ref = _near_one(x0, n_lin)
    best, tried = None, []
    for scale in (1.0,) + KV_START_SCALES[: starts - 1]:
        x_start = np.clip(x0 + np.eye(len(x0))[0] * math.log(scale), lo, hi)
        sol = least_squares(lambda y: fun(y + ref), x_start - ref, bounds=(lo - ref, hi - ref), diff_step=DIFF_STEP,
                            x_scale=1.0, xtol=XTOL[start.form], ftol=1e-6, max_nfev=max_nfev)
        tried.append({"kv_start": float(np.exp(x_start[0])), "cost": float(sol.cost), "nfev": int(sol.nfev),
                      "status": int(sol.status)})
        if best is None or sol.cost < best.cost:
            best = sol
    x_best = best.x + ref
    i0, c = no_load_terms(parts(x_best))
    p = replace(unpack(x_best), current_offset=i0, current_per_speed=c)
    return p, {"cost": float(best.cost), "nfev": int(best.nfev), "status": int(best.status),
               "rms": float(np.sqrt(np.mean(best.fun ** 2))), "starts": tried}


def _near_one(x0: np.ndarray, n_lin: int = 1) -> np.ndarray:
    """The shift that puts fit_steady's variables near 1: ``y = x - shift``. A log constant starts at 1
    (shift: its start's log minus 1), so SciPy's step ``diff_step * |y|`` is about ``diff_step`` in the
    log; a linear one (indices 1 to ``n_lin``: the axle frictions and the speed shortfall) is 1 + its
    value, a step of about ``diff_step`` N m or rad/s."""
    shift = x0 - 1.0
    shift[1 : 1 + n_lin] = -1.0
    return shift


def fit_transient(start: Params, recs: list[Recording], dead_times=None, ramp_times=None) -> tuple[Params, dict]:
    """Dead time and ramp on a grid (``DEAD_TIMES``: 5 ms steps; ``RAMP_TIMES``)."""
    dead_times = DEAD_TIMES if dead_times is None else dead_times
    ramp_times = RAMP_TIMES if ramp_times is None else ramp_times
    scores = {}
    for d in dead_times:
        for r in ramp_times:
            scores[(float(d), float(r))] = transient_error(replace(start, dead_time=float(d), ramp_time=float(r)), recs)
    best = min(scores.values())
    # within TRANSIENT_TIE of the best the recordings cannot tell them apart: the longest ramp, which
    # keeps the servos furthest from their torque limit at a set-point change
    (d, r), err = max(((k, v) for k, v in scores.items() if v <= best + TRANSIENT_TIE), key=lambda kv: (kv[0][1], -kv[1]))
    return replace(start, dead_time=d, ramp_time=r), {"rms": err, "best_rms": best,
                                                       "grid": {f"{k[0]:g}/{k[1]:g}": v for k, v in scores.items()}}


def fit_surface(start: Params, surface: str, recs: list[Recording], duration: float = 2.5,
                max_nfev: int = 20) -> tuple[Params, dict]:
    """One surface's friction and rolling radius alone (the held-out surface), in the v3 form its axle
    friction, and in the v4 form its axle friction and speed shortfall, everything else held."""
    recs = [r for r in recs if r.surface == surface]
    v3, v4 = start.form in ("v3", "v4"), start.form == "v4"

    def unpack(x: np.ndarray) -> Params:
        p = replace(start, friction={**start.friction, surface: float(np.exp(x[0]))},
                    rolling_radius={**start.rolling_radius, surface: float(np.exp(x[1]))})
        if v3:
            p = replace(p, axle_friction={**start.axle_friction, surface: float(x[2]) - 1.0})
        if v4:
            p = replace(p, speed_shortfall={**start.speed_shortfall, surface: float(x[3]) - 1.0})
        return p

    x0 = np.log([start.friction.get(surface, 0.2), start.rolling_radius.get(surface, 0.039)])
    lo, hi = np.log([1e-3, 0.01]), np.log([1.5, 0.04])
    if v3:  # 1 + the axle friction, so that SciPy's relative step is about DIFF_STEP N m (_near_one)
        x0, lo, hi = np.append(x0, 1.0 + start.axle(surface)), np.append(lo, 1.0), np.append(hi, 1.0 + AXLE_MAX_V3)
    if v4:  # the same for the shortfall, in rad/s
        x0, lo, hi = np.append(x0, 1.0 + start.shortfall(surface)), np.append(lo, 1.0), np.append(hi, 1.0 + SHORTFALL_MAX)
    sol = least_squares(lambda x: steady_residuals(unpack(x), recs, duration), np.clip(x0, lo, hi), bounds=(lo, hi),
                        diff_step=DIFF_STEP, xtol=1e-4, ftol=1e-5, max_nfev=max_nfev)
    return unpack(sol.x), {"cost": float(sol.cost), "nfev": int(sol.nfev)}


def fit(recs: list[Recording], start: Params, duration: float = 2.5, dead_times=None, ramp_times=None,
        log=print, max_nfev: int = 30, starts: int = 1) -> tuple[Params, dict]:
    """The three stages on ``recs`` (their surfaces' frictions are fit; others in ``start`` are kept);
    ``max_nfev`` bounds each least squares' evaluations (stage 3's: a third of it), ``starts`` is
    stage 1's number of starts (``fit_steady``)."""
    p, s1 = fit_steady(start, recs, duration, max_nfev=max_nfev, starts=starts)
    log(f"stage 1 (steady): {p} {s1}")
    p, s2 = fit_transient(p, recs, dead_times, ramp_times)
    log(f"stage 2 (transient): dead {p.dead_time} s, ramp {p.ramp_time} s, median response-time error {s2['rms']:.4f} s")
    p, s3 = fit_steady(p, recs, duration, max_nfev=max(1, max_nfev // 3))
    log(f"stage 3 (steady): {p} {s3}")
    return p, {"steady1": s1, "transient": s2, "steady": s3}


#: Where the fit starts: near the recorded steady states (kv from the gray deficit, the frictions from
#: the forward currents, the radii from the camera's body speed over the motors').
START = Params(servo_gain=1.46, current_offset=0.0013, current_per_speed=7e-4, dead_time=0.045, ramp_time=0.05,
               friction={"gray": 0.38, "green": 0.37, "brown": 0.155, "table": 0.077}, axle_friction=0.045,
               rolling_radius={"gray": 0.0306, "green": 0.021, "brown": 0.0349, "table": 0.0356})
#: The v3 form's start: v2's preset with the speed shortfall at 1.6 rad/s at the shaft (the recorded
#: deficit's intercept, 1.6-2.2 rad/s: assets/robotino/README.md) and the wheel friction split between the
#: wheel and the axle (what a replay of the held-out runs put near the recorded tracking and response).
START_V3 = Params(servo_gain=1.355, current_offset=0.001, current_per_speed=0.02, dead_time=0.06, ramp_time=0.025,
                  friction={"gray": 0.25, "green": 0.25, "brown": 0.1, "table": 0.03},
                  axle_friction={"gray": 0.15, "green": 0.15, "brown": 0.2, "table": 0.1}, speed_shortfall=0.1,
                  rolling_radius={"gray": 0.0298, "green": 0.0208, "brown": 0.0343, "table": 0.0352})


def params_to_json(p: Params) -> dict:
    return {"servo_gain": float(p.servo_gain), "current_offset": float(p.current_offset),
            "current_per_speed": float(p.current_per_speed), "dead_time": float(p.dead_time),
            "ramp_time": float(p.ramp_time), "friction": {k: float(v) for k, v in p.friction.items()},
            "axle_friction": ({k: float(v) for k, v in p.axle_friction.items()} if isinstance(p.axle_friction, dict)
                              else float(p.axle_friction)),
            "speed_shortfall": ({k: float(v) for k, v in p.speed_shortfall.items()} if isinstance(p.speed_shortfall, dict)
                                else float(p.speed_shortfall)),
            "rolling_radius": {k: float(v) for k, v in p.rolling_radius.items()},
            "fixed": {"torque_constant": TORQUE_CONSTANT, "rotor_inertia": ROTOR_INERTIA,
                      "torque_limit": TORQUE_LIMITS[p.form], "integrator": INTEGRATOR, "setpoint_at": SETPOINT_AT,
                      "timestep": 0.005, "contact_timeconst": CONTACT_TIMECONST,
                      "surface_timestep": ({s: p.timestep(s) for s in p.friction} if p.form == "v4"
                                           else dict(SURFACE_TIMESTEP))}}


def params_from_json(d: dict) -> Params:
    return Params(servo_gain=d["servo_gain"], current_offset=d["current_offset"],
                  current_per_speed=d["current_per_speed"], dead_time=d["dead_time"], ramp_time=d["ramp_time"],
                  friction=dict(d["friction"]), axle_friction=_axle_from_json(d.get("axle_friction", 0.0)),
                  rolling_radius=dict(d.get("rolling_radius", {})),
                  speed_shortfall=_axle_from_json(d.get("speed_shortfall", 0.0)))


def _axle_from_json(value):
    """A constant shared (a number) or per surface (a dict), as floats."""
    return {k: float(v) for k, v in value.items()} if isinstance(value, dict) else float(value)


def main(argv: list[str] | None = None) -> None:
    """python -m benchmarks.identify.fit: the fit on the training split, to results/identify/fit.json."""
    import argparse
    import json
    import time
    from pathlib import Path

    from benchmarks.common import library_versions
    from benchmarks.identify import data

    parser = argparse.ArgumentParser(prog="python -m benchmarks.identify.fit",
                                     description="Fit the drive on the training split (benchmarks.identify.data.split_of)")
    parser.add_argument("--out", type=Path, default=Path("results/identify/fit.json"),
                        help="where the fitted constants go, as JSON (default results/identify/fit.json)")
    parser.add_argument("--max-nfev", type=int, default=30, help="stage 1's evaluations at most (stage 3: a third)")
    parser.add_argument("--starts", type=int, default=4, help="stage 1's starts (fit_steady: kv scaled by KV_START_SCALES)")
    parser.add_argument("--cost-of", type=Path, nargs="+", default=[], metavar="FIT_JSON",
                        help="also record the steady cost of these fits' constants on the same training runs")
    parser.add_argument("--start", type=Path, help="start from this fit.json's constants (default: START, or START_V3)")
    parser.add_argument("--form", choices=FORMS,
                        help="the drive form: v2 (one axle friction, no speed shortfall), v3 (an axle friction per "
                             "floor and a shared speed shortfall) or v4 (an axle friction and a speed shortfall per "
                             "floor, the torque limit 1.3 N m); default: --start's form, else v2")
    args = parser.parse_args(argv)
    if args.start is None:
        start = START_V3 if args.form in ("v3", "v4") else START
    else:
        start = params_from_json(json.loads(args.start.read_text())["params"])
    start = as_form(start, args.form or start.form)
    t0 = time.time()
    train = [r for s in data.SURFACES for r in data.load_surface(s) if data.split_of(r) == "train"]
    if not 1 <= args.starts <= MAX_STARTS:
        parser.error(f"--starts must be 1 to {MAX_STARTS}")
    p, info = fit(train, start, max_nfev=args.max_nfev, starts=args.starts)
    costs_of = {}
    for other in args.cost_of:  # the same residuals, I0 and c by their least squares, each fit in its own form (its
        # torque limit and timesteps): comparable with info's costs where the forms share those (v2, v3)
        parts = _steady_parts(params_from_json(json.loads(other.read_text())["params"]), train, 2.5)
        costs_of[str(other)] = float(0.5 * np.sum(_residuals(parts, *no_load_terms(parts)) ** 2))
    # the held-out surface: only its friction, from its training directions and speeds
    own = [r for r in data.load_surface(data.HELDOUT_SURFACE) if data.split_of(r) == "heldout-surface"]
    p, info["heldout_surface"] = fit_surface(p, data.HELDOUT_SURFACE, own)
    print(f"{data.HELDOUT_SURFACE} friction from its own training runs: {p.friction[data.HELDOUT_SURFACE]:.4f} N m")
    out = {"params": params_to_json(p), "form": p.form, "info": info, "max_nfev": args.max_nfev, "starts": args.starts, "costs_of": costs_of, "start": params_to_json(start), "train_runs": [r.name for r in train],
           "heldout_surface_runs": [r.name for r in own], "seconds": time.time() - t0, "versions": library_versions()}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1))
    print(json.dumps(out["params"], indent=1))


if __name__ == "__main__":
    main()
