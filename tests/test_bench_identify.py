"""benchmarks.identify: the committed recordings, their replay in the sim, and the fit."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from benchmarks.identify import compare, data, replay
from robotino_env import RobotinoBoxEnv
from robotino_env.drive import DRIVE_V1, Drive
from robotino_env.robotino_box import GEAR, wheel_speeds

ROOT = Path(__file__).resolve().parents[1]


def test_subset_is_complete_and_in_the_sims_convention():
    counts = {s: len(data.load_surface(s)) for s in data.SURFACES}
    assert counts == {"gray": 72, "green": 72, "brown": 24, "table": 24}
    for s in data.SURFACES:
        runs = data.load_surface(s)
        assert sorted({r.direction_deg for r in runs}) == list(range(0, 360, 15))
        for r in runs:
            assert np.all(np.diff(r.t) > 0) and r.t[0] == 0.0
            assert np.all(r.current >= 0)
    # the recording's motor set speeds are the sim's wheel set-points times the 16:1 gear, same signs
    fwd = data.find("gray", 0.1, 0)
    np.testing.assert_allclose(fwd.setpoint[0], GEAR * wheel_speeds((0.1, 0.0)), atol=1e-3)
    side = data.find("table", 0.1, 90)
    np.testing.assert_allclose(side.setpoint[0], GEAR * wheel_speeds((0.0, 0.1)), atol=1e-3)
    # camera pixels to metres: 1.84 mm per pixel; a forward run at 0.1 m/s covers 0.3-1.6 m in its ~18 s
    travel = np.hypot(*(fwd.pose[-1, :2] - fwd.pose[0, :2]))
    assert 0.3 < travel < 1.6


def test_recorded_steady_state_is_the_steady_state_table():
    """The recorded column of the steady-state table (steady = mean over t >= 1.5 s)."""
    cur = {s: compare.steady(r.t, r.current) for s in data.SURFACES for r in [data.find(s, 0.1, 0)]}
    assert cur["table"][[0, 2]] == pytest.approx([0.31, 0.31], abs=0.01)
    assert cur["brown"][[0, 2]] == pytest.approx([0.64, 0.61], abs=0.01)
    assert cur["gray"][[0, 2]] == pytest.approx([1.12, 1.10], abs=0.01)
    assert cur["green"][[0, 2]] == pytest.approx([0.98, 1.01], abs=0.01)
    for s in data.SURFACES:
        assert 0.005 < cur[s][1] < 0.021  # the idle motor
    trk = {s: np.nanmean(compare.tracking(r.t, r.velocity, r.setpoint))
           for s in ("gray", "brown", "table") for r in [data.find(s, 0.1, 0)]}
    assert trk == pytest.approx({"gray": 0.76, "brown": 0.86, "table": 0.91}, abs=0.01)
    side = data.find("gray", 0.1, 90)
    assert compare.steady(side.t, side.current) == pytest.approx([0.57, 1.06, 0.60], abs=0.01)


def test_setpoint_shape_by_hand():
    d = DRIVE_V1.with_overrides(dead_time=0.1)
    # a step runs with the value at its end: t = elapsed + 5 ms - 0.1 s
    w = d.setpoint_shape(np.array([0.0, 0.09, 0.095, 0.145, 0.245, 0.395, 1.0]), 0.005)
    x = np.array([0.0, 0.0, 0.0, 0.05, 0.15, 0.3, 0.3]) / 0.3
    np.testing.assert_allclose(w, 3 * x**2 - 2 * x**3, atol=1e-12)
    assert w[3] == pytest.approx(3 / 36 - 2 / 216)  # x = 1/6 by hand
    step = DRIVE_V1.with_overrides(ramp_time=0.0, dead_time=0.02).setpoint_shape(np.arange(6) * 0.005, 0.005)
    np.testing.assert_array_equal(step, [0, 0, 0, 1, 1, 1])


V2_LIKE = Drive("test", "implicitfast", ramp_time=0.05, servo_gain=1.6, torque_limit=1.2, current_offset=0.01,
                current_per_speed=0.0, torque_constant=0.0514, timestep=0.005, dead_time=0.1, wheel_friction=0.3,
                rotor_inertia=1.04e-5, axle_friction=0.1)


@pytest.mark.parametrize("drive", ["v1", V2_LIKE], ids=["v1", "v2-like"])
def test_replay_is_the_env_for_an_epoch(drive):
    """A constant forward set-point replayed for 0.5 s ends in the state of the env's own epoch."""
    env = replay.make_env(drive)
    t = np.arange(0, 0.5, 0.03)
    sp = np.tile(GEAR * wheel_speeds((env.speed, 0.0)), (len(t), 1))
    rec = data.Recording("synthetic", "none", env.speed, 0, t, sp, np.zeros_like(sp), np.zeros_like(sp),
                         np.zeros((len(t), 3)))
    twin = RobotinoBoxEnv(arena_size=replay.FREE_FLOOR, sensor_noise=False, drive=drive)
    twin.reset(options={"pose": (0.0, 0.0, 0.0)})
    twin.record_physics_states()
    twin.step(0)
    states = twin.physics_states  # after each physics step: time, qpos, ...
    tr = replay.replay(rec, env=env)
    k = int(round(t[-1] / 0.005)) - 1  # the last sample is the state after the step that ends at t[-1]
    np.testing.assert_allclose(tr.pose[-1, :2], states[k, 1:3], rtol=0, atol=1e-12)
    assert states[k, 1] > 0.02  # it moved
    if drive is V2_LIKE:  # the dead time: nothing moves in the first 0.1 s of the epoch, then it does
        x = states[:, 1]
        assert abs(x[18]) < 1e-4 and x[30] > x[18] + 1e-3


def test_v1_column_of_the_steady_state_table():
    """v1 replayed: current proportional to speed (0.20 / 0.38 / 0.56 A forward), 98 % tracking."""
    env = replay.make_env("v1")
    cur = []
    for v in (0.1, 0.2, 0.3):
        rec = data.find("gray", v, 0)
        tr = replay.replay(rec, env=env)
        cur.append(compare.steady(tr.t, tr.current)[[0, 2]].mean())
        assert np.nanmean(compare.tracking(tr.t, tr.velocity, rec.setpoint)) == pytest.approx(0.984, abs=0.003)
    assert cur == pytest.approx([0.201, 0.382, 0.563], abs=0.003)


def test_cli_quick_writes_the_tables(tmp_path):
    from benchmarks.identify.__main__ import main

    main(["--drive", "v1", "--quick", "--no-plots", "--out", str(tmp_path)])
    table = (tmp_path / "table.md").read_text()
    assert "| forward 0.1 m/s, table | 0.31 A | 0.20 A |" in table
    assert "1.06 against 0.57-0.60 A" in table
    errors = (tmp_path / "errors.md").read_text()
    assert "| gray | all | 6 |" in errors and "0 -> 25" in errors


def test_rebuild_selects_rows_and_columns_without_changing_values(tmp_path):
    import gzip
    import importlib.util

    spec = importlib.util.spec_from_file_location("rebuild", data.DATA_DIR / "rebuild.py")
    rebuild = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rebuild)
    head = ("Time;...\nms;...\nt;xsetspeed;ysetspeed;setvel;m1setvel;m2setvel;m3setvel;m1pos;m2pos;m3pos;m1vel;m2vel;m3vel;"
            "m1cur;m2cur;m3cur;xcur;ycur;rotcur;xpos;ypos;ang;dx;dy;dang;\n")
    row = "{t};{x};{y};0;-34.641;0;34.641;1;2;3;-25.4;0;25.4;1.05;0.02;0.97;9;9;9;833.8;952.8;359;0;0;0;\n"
    for s in rebuild.SURFACES:
        folder = tmp_path / rebuild.RUN_DIR.format(surface=s)
        folder.mkdir(parents=True)
        (folder / "exp00.csv").write_text(head + row.format(t=0.0061, x=0.1, y=0) + row.format(t=28.1, x=0.1, y=0))
        (folder / "exp01.csv").write_text(head + row.format(t=0.01, x=0.0996195, y=0.00871557))  # 5 deg: left out
        (folder / "exp03.csv").write_text(head + row.format(t=0.01, x=0.0965926, y=0.0258819))  # 15 deg: kept
    spin = tmp_path / rebuild.SPIN_DIR
    spin.mkdir(parents=True)
    for name in rebuild.SPIN_FILES:
        (spin / f"{name}.csv").write_text("Time;...\nms;...\nt;m1setvel\n0.0003;25;\n4005.85;0;\n")
    out = tmp_path / "out"
    out.mkdir()
    rebuild.rebuild(tmp_path, None, out)
    lines = gzip.open(out / "runs_gray.csv.gz", "rt").read().splitlines()
    assert lines[0] == "exp;" + ";".join(rebuild.KEEP)
    assert [ln.split(";")[0] for ln in lines[1:]] == ["00", "00", "03"]
    assert lines[1] == "00;0.0061;0.1;0;-34.641;0;34.641;1;2;3;-25.4;0;25.4;1.05;0.02;0.97;833.8;952.8;359"
    assert gzip.open(out / f"spin_{rebuild.SPIN_FILES[0]}.csv.gz", "rt").read() == "t;m1setvel\n0.0003;25\n4005.85;0\n"


def test_axle_friction_by_hand():
    d = DRIVE_V1.with_overrides(axle_friction=0.08, servo_gain=1.6, torque_constant=0.05, current_per_speed=0.0)
    # shortfall 0.08 / 1.6 = 0.05 rad/s towards 0, never past it
    np.testing.assert_allclose(d.servo_setpoint(np.array([2.0, -2.0, 0.03, 0.0])), [1.95, -1.95, 0.0, 0.0])
    # 0.08 / (16 * 0.05) = 0.1 A on top of I0 = 0.02 A for a turning motor, tanh(|w| / 0.1)
    np.testing.assert_allclose(d.no_load_current(np.array([0.0, 5.0, -0.1])),
                               [0.02, 0.02 + 0.1 * np.tanh(50.0), 0.02 + 0.1 * np.tanh(1.0)])
    assert DRIVE_V1.servo_setpoint(np.array([0.01])) == 0.01  # v1: untouched


def test_speed_shortfall_by_hand():
    """The shortfall adds to the axle friction's kv share in the set-point and draws no current."""
    d = DRIVE_V1.with_overrides(axle_friction=0.08, servo_gain=1.6, torque_constant=0.05, current_per_speed=0.0,
                                speed_shortfall=0.1)
    # 0.08 / 1.6 + 0.1 = 0.15 rad/s towards 0, never past it
    np.testing.assert_allclose(d.servo_setpoint(np.array([2.0, -2.0, 0.12, 0.0])), [1.85, -1.85, 0.0, 0.0])
    np.testing.assert_allclose(d.no_load_current(np.array([5.0])), [0.02 + 0.1 * np.tanh(50.0)])
    alone = DRIVE_V1.with_overrides(speed_shortfall=0.25)
    assert alone.shortens and not DRIVE_V1.shortens
    np.testing.assert_allclose(alone.servo_setpoint(np.array([1.0, -0.2])), [0.75, 0.0])
    with pytest.raises(ValueError, match="speed_shortfall"):
        DRIVE_V1.with_overrides(speed_shortfall=-0.1)


def test_v2_fields_leave_the_model_alone_at_zero_and_set_it_otherwise():
    v1 = RobotinoBoxEnv(drive="v1")
    env = RobotinoBoxEnv(drive=V2_LIKE)
    for i in (1, 2, 3):
        adr = int(env.model.joint(f"wheel{i}").dofadr[0])
        np.testing.assert_array_equal(env.model.dof_frictionloss[adr : adr + 3], 0.3)
        np.testing.assert_allclose(env.model.dof_armature[adr : adr + 3], 1.04e-5 * 256)
        np.testing.assert_array_equal(v1.model.dof_frictionloss[adr : adr + 3], 0.0)
        np.testing.assert_array_equal(v1.model.dof_armature[adr : adr + 3], 1e-4)  # the XML's


def _synthetic_recordings(true=None):
    """Recordings made by the sim itself: two floors with known constants, the slip included."""
    from dataclasses import replace

    from benchmarks.identify import fit

    if true is None:
        true = fit.Params(servo_gain=1.3, current_offset=0.015, current_per_speed=0.004, dead_time=0.075,
                          ramp_time=0.05, friction={"a": 0.3, "b": 0.1}, axle_friction=0.05,
                          rolling_radius={"a": 0.03, "b": 0.038})
    recs = []
    for s in ("a", "b"):
        env = replay.make_env(true.drive(s))
        for speed, d in ((0.1, 0), (0.1, 90), (0.3, 45)):
            base = data.find("gray", speed, d)  # its set-points and timing
            m = base.t <= 2.0
            r = replace(base, name=f"{s}/{speed}/{d}", surface=s, t=base.t[m], setpoint=base.setpoint[m],
                        velocity=base.velocity[m], current=base.current[m], pose=base.pose[m])
            tr = replay.replay(r, env=env)
            recs.append(replace(r, velocity=tr.velocity, current=tr.current, pose=tr.pose))
    return true, recs


def test_fit_transient_recovers_the_dead_time_and_ramp_on_a_5_ms_grid():
    from dataclasses import replace

    from benchmarks.identify import fit

    assert np.allclose(np.diff(fit.DEAD_TIMES), 0.005) and fit.DEAD_TIMES[0] == 0.0  # as its docstring says
    true, recs = _synthetic_recordings()
    got, info = fit.fit_transient(replace(true, dead_time=0.1, ramp_time=0.0), recs,
                                  dead_times=[0.065, 0.07, 0.075, 0.08, 0.085], ramp_times=[0.0, 0.025, 0.05])
    assert (got.dead_time, got.ramp_time) == (0.075, 0.05) and info["rms"] < 0.002


def test_fit_recovers_known_constants_from_synthetic_recordings():
    """Recordings made by the sim itself (two floors, known constants, the slip included) are fit back
    from a wrong start: kv 0.54x, the axle friction 2x, one floor's friction 0.5x and the other's 2x.
    From that start alone the steady least squares stops in another minimum (kv 1.0, cost 46); of its
    four starts, the two nearer kv reach the planted constants."""
    from dataclasses import replace

    from benchmarks.identify import fit

    true, recs = _synthetic_recordings()
    start = fit.Params(servo_gain=0.7, current_offset=0.05, current_per_speed=0.001, dead_time=0.1,
                       ramp_time=0.0, friction={"a": 0.15, "b": 0.2}, axle_friction=0.1,
                       rolling_radius={"a": 0.036, "b": 0.034})
    got, info = fit.fit(recs, start, duration=2.0, dead_times=[0.07, 0.075, 0.08], ramp_times=[0.0, 0.05],
                        log=lambda s: None, max_nfev=60, starts=4)
    assert (got.dead_time, got.ramp_time) == (0.075, 0.05)
    assert got.servo_gain == pytest.approx(1.3, rel=0.01)
    assert got.current_offset == pytest.approx(0.015, rel=0.02)
    assert got.current_per_speed == pytest.approx(0.004, rel=0.05)
    assert got.friction["a"] == pytest.approx(0.3, rel=0.01) and got.friction["b"] == pytest.approx(0.1, rel=0.01)
    assert got.axle_friction == pytest.approx(0.05, rel=0.02)
    assert got.rolling_radius["a"] == pytest.approx(0.03, rel=0.01)
    assert got.rolling_radius["b"] == pytest.approx(0.038, rel=0.01)
    # one surface alone, the rest held
    alone, _ = fit.fit_surface(replace(true, friction={"a": 0.3, "b": 0.5}, rolling_radius={"a": 0.03, "b": 0.03}),
                               "b", recs, duration=2.0)
    assert alone.friction["b"] == pytest.approx(0.1, rel=0.01) and alone.friction["a"] == 0.3
    assert alone.rolling_radius["b"] == pytest.approx(0.038, rel=0.01) and alone.rolling_radius["a"] == 0.03


#: v3's planted constants: an axle friction per floor and a speed shortfall
V3_TRUE = dict(servo_gain=1.3, current_offset=0.015, current_per_speed=0.004, dead_time=0.075, ramp_time=0.05,
               friction={"a": 0.2, "b": 0.06}, axle_friction={"a": 0.12, "b": 0.05}, speed_shortfall=0.08,
               rolling_radius={"a": 0.03, "b": 0.038})


@pytest.mark.slow
def test_the_v3_form_recovers_known_constants_from_synthetic_recordings():
    """The v3 form (an axle friction per floor, a speed shortfall) from recordings the sim made with
    planted constants, from a wrong start: kv 0.8x, the shortfall 0, each floor's axle friction and
    wheel friction swapped in size. The dead time and ramp are held at the planted ones (the v2 test
    covers the transient grid). The starts at kv 1.05 and 0.74 stop in another minimum (cost 37); those
    at 1.47 and 2.1 reach the planted constants."""
    from dataclasses import replace

    from benchmarks.identify import fit

    true = fit.Params(**V3_TRUE)
    _, recs = _synthetic_recordings(true)
    start = replace(true, servo_gain=1.05, speed_shortfall=0.0, current_offset=0.05, current_per_speed=0.001,
                    friction={"a": 0.12, "b": 0.05}, axle_friction={"a": 0.2, "b": 0.06},
                    rolling_radius={"a": 0.036, "b": 0.034})
    got, info = fit.fit_steady(start, recs, duration=2.0, max_nfev=80, starts=4)
    assert got.form == "v3"
    assert got.servo_gain == pytest.approx(1.3, rel=0.01)
    assert got.speed_shortfall == pytest.approx(0.08, abs=0.004)
    for s in ("a", "b"):
        assert got.axle_friction[s] == pytest.approx(true.axle_friction[s], abs=0.005), s
        assert got.friction[s] == pytest.approx(true.friction[s], rel=0.03), s
        assert got.rolling_radius[s] == pytest.approx(true.rolling_radius[s], rel=0.01), s
    assert got.current_offset == pytest.approx(0.015, abs=0.002)
    assert got.current_per_speed == pytest.approx(0.004, abs=0.001)
    # one surface alone: its friction, radius and axle friction, the rest held
    alone, _ = fit.fit_surface(replace(true, friction={"a": 0.2, "b": 0.2}, axle_friction={"a": 0.12, "b": 0.0},
                                       rolling_radius={"a": 0.03, "b": 0.03}), "b", recs, duration=2.0)
    assert alone.axle_friction == {"a": 0.12, "b": pytest.approx(0.05, abs=0.005)}
    assert alone.friction["b"] == pytest.approx(0.06, rel=0.03) and alone.friction["a"] == 0.2


#: v4's planted constants: v3's with a speed shortfall per floor
V4_TRUE = {**V3_TRUE, "speed_shortfall": {"a": 0.03, "b": 0.12}}


@pytest.mark.slow
def test_the_v4_form_recovers_known_constants_from_synthetic_recordings():
    """The v4 form (an axle friction and a speed shortfall per floor) from recordings the sim made with
    planted constants (the shortfalls 0.03 and 0.12 rad/s), from v3's wrong start with both shortfalls
    at 0 (kv 0.8x, each floor's axle and wheel frictions swapped in size); the fit holds v4's torque
    limit (1.3 N m). As for v3, the starts at kv 1.05 and 0.74 stop in another minimum (cost 33); those
    at 1.47 and 2.1 reach the planted constants."""
    from dataclasses import replace

    from benchmarks.identify import fit

    true = fit.Params(**V4_TRUE)
    assert true.form == "v4" and true.drive("a").torque_limit == 1.3 and true.drive("a").speed_shortfall == 0.03
    _, recs = _synthetic_recordings(true)
    start = replace(true, servo_gain=1.05, speed_shortfall={"a": 0.0, "b": 0.0}, current_offset=0.05,
                    current_per_speed=0.001, friction={"a": 0.12, "b": 0.05}, axle_friction={"a": 0.2, "b": 0.06},
                    rolling_radius={"a": 0.036, "b": 0.034})
    got, info = fit.fit_steady(start, recs, duration=2.0, max_nfev=80, starts=4)
    assert got.form == "v4"
    assert got.servo_gain == pytest.approx(1.3, rel=0.01)
    for s in ("a", "b"):
        assert got.speed_shortfall[s] == pytest.approx(true.speed_shortfall[s], abs=0.004), s
        assert got.axle_friction[s] == pytest.approx(true.axle_friction[s], abs=0.005), s
        assert got.friction[s] == pytest.approx(true.friction[s], rel=0.03), s
        assert got.rolling_radius[s] == pytest.approx(true.rolling_radius[s], rel=0.01), s
    # one surface alone: its friction, radius, axle friction and shortfall, the rest held
    alone, _ = fit.fit_surface(replace(true, friction={"a": 0.2, "b": 0.2}, axle_friction={"a": 0.12, "b": 0.0},
                                       speed_shortfall={"a": 0.03, "b": 0.0}, rolling_radius={"a": 0.03, "b": 0.03}),
                               "b", recs, duration=2.0)
    assert alone.speed_shortfall == {"a": 0.03, "b": pytest.approx(0.12, abs=0.004)}
    assert alone.axle_friction == {"a": 0.12, "b": pytest.approx(0.05, abs=0.005)}
    assert alone.friction["b"] == pytest.approx(0.06, rel=0.03) and alone.friction["a"] == 0.2


def test_the_fit_forms_by_hand():
    from dataclasses import replace

    from benchmarks.identify import fit

    p = fit.Params(servo_gain=1.0, current_offset=0.0, current_per_speed=0.0, dead_time=0.0, ramp_time=0.0,
                   friction={"a": 0.1, "b": 0.2}, axle_friction=0.04)
    assert p.form == "v2" and p.axle("a") == p.axle("zz") == 0.04
    p3 = fit.as_form(p, "v3")
    assert p3.form == "v3" and p3.axle_friction == {"a": 0.04, "b": 0.04} and p3.axle("zz") == 0.0
    back = fit.as_form(fit.Params(**{**V3_TRUE, "axle_friction": {"a": 0.1, "b": 0.3}}), "v2")
    assert back.axle_friction == pytest.approx(0.2) and back.speed_shortfall == 0.0
    assert fit.params_from_json(fit.params_to_json(fit.Params(**V3_TRUE))) == fit.Params(**V3_TRUE)
    d = fit.Params(**V3_TRUE).drive("b")
    assert (d.axle_friction, d.speed_shortfall, d.wheel_friction) == (0.05, 0.08, 0.06)
    # v4: the shortfall per surface (each the shared one); back to v3 its mean, to v2 none
    p4 = fit.as_form(p3, "v4")
    assert p4.form == "v4" and p4.speed_shortfall == {"a": 0.0, "b": 0.0} and p4.shortfall("zz") == 0.0
    from3 = fit.as_form(fit.Params(**V3_TRUE), "v4")
    assert from3.speed_shortfall == {"a": 0.08, "b": 0.08} and from3.axle_friction == {"a": 0.12, "b": 0.05}
    from2 = fit.as_form(replace(p, speed_shortfall=0.03), "v4")
    assert from2.axle_friction == {"a": 0.04, "b": 0.04} and from2.speed_shortfall == {"a": 0.03, "b": 0.03}
    mixed = fit.as_form(replace(p, speed_shortfall={"a": 0.01, "b": 0.02}), "v4")  # the axle friction still shared
    assert mixed.axle_friction == {"a": 0.04, "b": 0.04} and mixed.speed_shortfall == {"a": 0.01, "b": 0.02}
    # the v4 form runs each floor at its v4 preset's timestep and torque limit, the others at theirs
    floors = {"gray": 0.2, "green": 0.2, "brown": 0.05, "table": 0.01}
    v4_floors = fit.as_form(replace(p, friction=floors), "v4")
    assert [v4_floors.timestep(s) for s in floors] == [0.00125, 0.001, 0.004, 0.0025]
    assert [fit.as_form(v4_floors, "v3").timestep(s) for s in floors] == [0.00125, 0.00125, 0.005, 0.005]
    fixed = fit.params_to_json(v4_floors)["fixed"]
    assert fixed["torque_limit"] == 1.3 and fixed["surface_timestep"] == {"gray": 0.00125, "green": 0.001,
                                                                          "brown": 0.004, "table": 0.0025}
    assert fit.params_to_json(fit.as_form(v4_floors, "v3"))["fixed"]["torque_limit"] == 1.2
    v4 = fit.Params(**V4_TRUE)
    assert fit.as_form(v4, "v3").speed_shortfall == pytest.approx(0.075) and fit.as_form(v4, "v3").form == "v3"
    assert fit.as_form(v4, "v2").speed_shortfall == 0.0 and fit.as_form(v4, "v2").axle_friction == pytest.approx(0.085)
    assert fit.params_from_json(fit.params_to_json(v4)) == v4
    d4 = v4.drive("b")
    assert (d4.speed_shortfall, d4.torque_limit, d4.axle_friction) == (0.12, 1.3, 0.05)
    assert v4.drive("a").speed_shortfall == 0.03 and fit.Params(**V3_TRUE).drive("a").torque_limit == 1.2
    with pytest.raises(ValueError, match="form must be one of"):
        fit.as_form(p, "v5")


def test_response_time_is_one_definition():
    """The fit's response times are compare.response_time's, shares of the set-point."""
    from benchmarks.identify import fit

    t = np.arange(0.0, 1.0, 0.01)
    sp = np.tile([10.0, 0.0, -10.0], (len(t), 1))
    v = sp * np.clip((t[:, None] - 0.1) / 0.4, 0.0, 0.8)  # rises to 80 % of the set-point
    assert fit.response_times(t, v, sp) == [compare.response_time(t, v, sp, q) for q in fit.RESPONSE_SHARES]
    assert compare.response_time(t, v, sp, 0.5) == pytest.approx(0.3, abs=0.011)  # of the set-point, not of 80 %


def test_env_current_is_the_replays_for_a_v2_like_drive():
    """The env's epoch currents (10 Hz means) and the replay's agree on a steady forward drive."""
    env = RobotinoBoxEnv(arena_size=replay.FREE_FLOOR, sensor_noise=False, drive=V2_LIKE)
    env.reset(options={"pose": (0.0, 0.0, 0.0)})
    for _ in range(4):
        obs, *_ = env.step(0)
    t = np.arange(0.0, 2.0, 0.02) + 0.02
    sp = np.tile(GEAR * wheel_speeds((env.speed, 0.0)), (len(t), 1))
    rec = data.Recording("synthetic", "none", env.speed, 0, t, sp, sp, sp, np.zeros((len(t), 3)))
    tr = replay.replay(rec, env=replay.make_env(V2_LIKE))
    last = tr.current[t > 1.5].mean(axis=0)
    np.testing.assert_allclose(obs[1:4], last, atol=0.01)
    assert obs[1] > 0.3 and obs[2] < 0.2  # M1 driven (friction, axle), M2 idle


def test_v3_presets_are_the_committed_fit_at_four_digits():
    """Each v3 floor preset holds the constants of assets/data/identify/fit-v3.json (to the 4
    significant digits the preset writes; I0 at its bound, 0), and v2's sourced and chosen ones."""
    from robotino_env.drive import DRIVES_V2, DRIVES_V3, V3_TIMESTEP

    fitted = json.loads((ROOT / "assets" / "data" / "identify" / "fit-v3.json").read_text())["params"]
    four = lambda x: float(f"{x:.4g}")  # noqa: E731
    assert fitted["current_offset"] < 1e-9
    for s, d in DRIVES_V3.items():
        assert d.name == f"v3 ({s})" and d.timestep == V3_TIMESTEP[s]
        assert (d.servo_gain, d.current_per_speed, d.speed_shortfall) == tuple(
            four(fitted[k]) for k in ("servo_gain", "current_per_speed", "speed_shortfall"))
        assert (d.dead_time, d.ramp_time, d.current_offset) == (fitted["dead_time"], fitted["ramp_time"], 0.0)
        assert d.wheel_friction == four(fitted["friction"][s]) and d.axle_friction == four(fitted["axle_friction"][s])
        assert d.rolling_radius == four(fitted["rolling_radius"][s])
        v2 = DRIVES_V2[s]
        for k in ("integrator", "torque_limit", "torque_constant", "rotor_inertia", "setpoint_at", "compiled_inertia",
                  "contact_timeconst", "contact_friction"):
            assert getattr(d, k) == getattr(v2, k), (s, k)
    assert fitted["fixed"]["integrator"] == "euler" and fitted["fixed"]["contact_timeconst"] == 0.01


def test_v3_is_registered_with_its_floors():
    import pickle

    import gymnasium as gym

    from robotino_env.drive import DRIVES_V3, V3_FIT

    env = gym.make("RobotinoBox-v3", surface="table")
    assert env.unwrapped.drive is DRIVES_V3["table"] and env.spec.max_episode_steps == 9600
    assert env.unwrapped.model.opt.timestep == 0.0025
    assert RobotinoBoxEnv(drive="v3").drive is DRIVES_V3["brown"]
    for s in ("gray", "green", "brown", "table"):
        e = RobotinoBoxEnv(drive="v3", surface=s)
        adr = int(e.model.joint("wheel1").dofadr[0])
        assert float(e.model.dof_frictionloss[adr]) == V3_FIT["wheel_friction"][s]
        assert pickle.loads(pickle.dumps(e)).drive == e.drive
    with pytest.raises(ValueError, match="surface must be one of"):
        RobotinoBoxEnv(drive="v3", surface="carpet")


def test_v4_presets_are_the_committed_fit_at_four_digits():
    """Each v4 floor preset holds the constants of assets/data/identify/fit-v4.json (to the 4
    significant digits the preset writes), the fit's torque limit and timesteps, the wheel-floor friction
    of V4_CONTACT_FRICTION, and v3's other sourced and chosen constants."""
    from robotino_env.drive import DRIVES_V3, DRIVES_V4, V4_TIMESTEP, V4_TORQUE_LIMIT

    fitted = json.loads((ROOT / "assets" / "data" / "identify" / "fit-v4.json").read_text())["params"]
    four = lambda x: float(f"{x:.4g}")  # noqa: E731
    assert fitted["fixed"]["torque_limit"] == V4_TORQUE_LIMIT == 1.3
    assert fitted["fixed"]["surface_timestep"] == V4_TIMESTEP
    for s, d in DRIVES_V4.items():
        assert d.name == f"v4 ({s})" and d.timestep == V4_TIMESTEP[s] and d.torque_limit == V4_TORQUE_LIMIT
        assert (d.servo_gain, d.current_per_speed) == (four(fitted["servo_gain"]), four(fitted["current_per_speed"]))
        assert (d.dead_time, d.ramp_time, d.current_offset) == (fitted["dead_time"], fitted["ramp_time"],
                                                                four(fitted["current_offset"]))
        assert d.speed_shortfall == four(fitted["speed_shortfall"][s])
        assert d.wheel_friction == four(fitted["friction"][s]) and d.axle_friction == four(fitted["axle_friction"][s])
        assert d.rolling_radius == four(fitted["rolling_radius"][s])
        assert d.contact_friction == {"gray": 0.0, "green": 0.0, "brown": 1.4, "table": 1.4}[s]
        for k in ("integrator", "torque_constant", "rotor_inertia", "setpoint_at", "compiled_inertia", "contact_timeconst"):
            assert getattr(d, k) == getattr(DRIVES_V3[s], k), (s, k)


def test_v4_is_registered_with_its_floors_and_is_the_default():
    import pickle

    import gymnasium as gym

    from robotino_env.drive import DRIVES_V4, V4_FIT

    env = gym.make("RobotinoBox-v4", surface="green")
    assert env.unwrapped.drive is DRIVES_V4["green"] and env.spec.max_episode_steps == 9600
    assert env.unwrapped.model.opt.timestep == 0.001
    assert RobotinoBoxEnv().drive is DRIVES_V4["brown"] and RobotinoBoxEnv(surface="table").drive is DRIVES_V4["table"]
    for s in ("gray", "green", "brown", "table"):
        e = RobotinoBoxEnv(drive="v4", surface=s)
        adr = int(e.model.joint("wheel1").dofadr[0])
        assert float(e.model.dof_frictionloss[adr]) == V4_FIT["wheel_friction"][s]
        assert float(e.model.actuator_forcerange[0, 1]) == 1.3
        assert pickle.loads(pickle.dumps(e)).drive == e.drive
    with pytest.raises(ValueError, match="surface must be one of"):
        RobotinoBoxEnv(drive="v4", surface="carpet")


def test_v2_surface_argument_and_default():
    import pickle

    from robotino_env.drive import DRIVES_V2, V2_DEFAULT_SURFACE, V2_WHEEL_FRICTION

    assert V2_DEFAULT_SURFACE == "brown"
    env = RobotinoBoxEnv(drive="v2")
    assert env.drive is DRIVES_V2["brown"]  # v2's default floor
    frictions = []
    for s in ("gray", "green", "brown", "table"):
        e = RobotinoBoxEnv(drive="v2", surface=s)
        adr = int(e.model.joint("wheel1").dofadr[0])
        frictions.append(float(e.model.dof_frictionloss[adr]))
        assert pickle.loads(pickle.dumps(e)).drive == e.drive  # EzPickle carries the surface
    assert frictions == [V2_WHEEL_FRICTION[s] for s in ("gray", "green", "brown", "table")]
    assert frictions[0] > frictions[2] > frictions[3] > 0  # carpet > brown > table
    with pytest.raises(ValueError, match="surface= applies to drive='v2', 'v3' or 'v4' only"):
        RobotinoBoxEnv(drive="v1", surface="gray")
    with pytest.raises(ValueError, match="surface must be one of"):
        RobotinoBoxEnv(drive="v2", surface="carpet")


def test_v2_checks_against_the_reference_and_the_committed_figures(tmp_path):
    """v2_checks: each value against the reference's in % (by hand: -0.5 against -0.4 is +25 %); its
    committed 5 ms free-floor figures come again from the same code."""
    from benchmarks.identify import v2_checks
    from robotino_env.drive import DRIVES_V2

    assert v2_checks.REFERENCE == 0.00025
    off = v2_checks.percent_off({"a": -0.5, "b": 1.0}, {"a": -0.4, "b": 1.0})
    assert off == pytest.approx({"a": 25.0, "b": 0.0}) and v2_checks.worst(off) == pytest.approx(25.0)
    out = tmp_path / "v.json"
    got = v2_checks.main(["--surfaces", "table", "--timesteps", "0.005", "--reference", "0.0025", "--seeds", "0",
                          "--epochs", "10", "--box-epochs", "5", "--speed-timesteps", "--out", str(out)])
    assert json.loads(out.read_text()) == json.loads(json.dumps(got)) and "speed" not in got
    row = got["floors"]["table"]["timesteps"]["0.005"]
    assert set(row["percent_off"]["box"]) == {f"{k}/seed0" for k in ("utility", "motor_avg", "motor_inc", "accel")}
    committed = json.loads((ROOT / "assets" / "data" / "identify" / "v2_checks.json").read_text())
    brown = committed["floors"]["brown"]
    assert committed["config"]["reference"] == 0.00025 and committed["config"]["seeds"] == [0, 1, 2]
    ts = str(DRIVES_V2["brown"].timestep)
    again = v2_checks.quantities(DRIVES_V2["brown"], DRIVES_V2["brown"].timestep, [0],
                                 committed["config"]["epochs"], 0)["free"]
    assert again == {k: v for k, v in brown["timesteps"][ts]["values"]["free"].items() if k in again}


@pytest.mark.slow
def test_the_command_reproduces_the_committed_tables_and_the_readme_shows_them(tmp_path):
    """``python -m benchmarks.identify`` on the committed recordings gives the committed tables again
    (v0 to v4, every floor, body speed included), and the model README quotes floors.md."""
    from benchmarks.identify.__main__ import main

    main(["--no-plots", "--out", str(tmp_path)])
    committed = ROOT / "assets" / "data" / "identify"
    for name in ("floors.md", "table.md", "errors.md"):
        assert (tmp_path / name).read_text() == (committed / name).read_text(), name
    readme = (ROOT / "assets" / "robotino" / "README.md").read_text()
    rows = [ln for ln in (committed / "floors.md").read_text().splitlines() if ln.startswith("| ")]
    assert len(rows) == 20 and all(ln in readme for ln in rows)  # four tables: the floors, v4's, v3's and v2's targets


def test_floor_targets_by_hand():
    from benchmarks.identify.__main__ import floor_targets

    v1 = {"current_rms": 0.4, "velocity_rms": 4.0}
    new = {"current_rms": 0.2, "velocity_rms": 2.1, "rec_tracking": 0.80, "sim_tracking": 0.849, "rec_body": 0.5,
           "sim_body": 0.56, "rec_t50": 0.12, "sim_t50": 0.149, "rec_first_current": 1.0, "sim_first_current": 0.76}
    assert floor_targets(new, v1) == {"current": True, "velocity": False, "tracking": True, "body": False,
                                      "t50": True, "first_current": True}


def test_no_load_terms_are_the_linear_least_squares_of_the_current_gap():
    """I0 and c from the gap between recorded and bare simulated steady currents, I0 + c |omega| per
    motor, by hand; a gap that would need a negative I0 gives the bound, 0."""
    from benchmarks.identify import fit

    z = np.zeros(3)
    speed = [np.array([0.0, 2.0, 4.0]), np.array([1.0, 3.0, 5.0])]
    bare = [np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.5, 0.25])]
    rec = [b + 0.02 + 0.005 * s for b, s in zip(bare, speed)]
    parts = [(b, s, z, np.nan, r, z, np.nan, 0.2) for b, s, r in zip(bare, speed, rec)]
    assert fit.no_load_terms(parts) == pytest.approx((0.02, 0.005), abs=1e-12)
    # gap = -0.01 + 0.01 |omega|: I0 held at 0, c the least squares through the origin: sum(s g) / sum(s^2)
    rec = [b - 0.01 + 0.01 * s for b, s in zip(bare, speed)]
    parts = [(b, s, z, np.nan, r, z, np.nan, 0.2) for b, s, r in zip(bare, speed, rec)]
    s = np.concatenate(speed)
    i0, c = fit.no_load_terms(parts)
    assert i0 == pytest.approx(0.0, abs=1e-9) and c == pytest.approx(np.sum(s * (-0.01 + 0.01 * s)) / np.sum(s * s), abs=1e-9)


def test_fit_steady_steps_about_one_percent_in_every_constant(monkeypatch):
    """SciPy steps a variable by diff_step * |x|: fit_steady hands it variables near 1 (each log constant
    at 1, the axle friction at 1 + its value in N m), so a step is about 1 % of kv, a friction or a
    radius and about 0.01 N m of the axle friction; the answer maps back to the constants."""
    from dataclasses import replace
    from types import SimpleNamespace

    from benchmarks.identify import fit

    seen = {}

    def fake_least_squares(fun, y0, bounds, diff_step, **kw):
        seen.update(y0=np.array(y0), lo=bounds[0], diff_step=diff_step)
        return SimpleNamespace(x=np.array(y0), cost=0.0, nfev=1, status=1, fun=np.zeros(1))

    monkeypatch.setattr(fit, "least_squares", fake_least_squares)
    nan = float("nan")
    monkeypatch.setattr(fit, "_steady_parts", lambda p, recs, d: [(np.zeros(3), np.arange(3.0), np.zeros(3), nan,
                                                                   np.full(3, 0.02), np.zeros(3), nan, 0.0)])
    rec = replace(data.find("gray", 0.1, 0), surface="a")
    start = fit.Params(servo_gain=1.3, current_offset=0.0, current_per_speed=0.0, dead_time=0.05, ramp_time=0.025,
                       friction={"a": 0.3}, axle_friction=0.05, rolling_radius={"a": 0.03})
    got, info = fit.fit_steady(start, [rec])
    np.testing.assert_allclose(seen["y0"], [1.0, 1.05, 1.0, 1.0], rtol=1e-12)  # kv, axle, friction a, radius a
    assert seen["diff_step"] == fit.DIFF_STEP == 1e-2
    assert seen["lo"][1] == pytest.approx(1.0)  # the axle friction's bound 0 N m
    assert got.servo_gain == pytest.approx(1.3) and got.axle_friction == pytest.approx(0.05)
    assert got.friction["a"] == pytest.approx(0.3) and got.rolling_radius["a"] == pytest.approx(0.03)
    assert got.current_offset == pytest.approx(0.02)  # the least squares' I0 for a gap of 0.02 A
    with pytest.raises(ValueError, match="starts must be 1 to 4"):
        fit.fit_steady(start, [rec], starts=5)


def _worst_row(floor: str, ts: str, row: dict) -> str:
    """A row of the model README's v3 convergence table, from a v2_checks record's floor and timestep."""
    fo, bo = row["percent_off"]["free"], row["percent_off"]["box"]
    wf, wb = max(fo, key=lambda k: abs(fo[k])), max(bo, key=lambda k: abs(bo[k]))
    ok = lambda v, t: "met" if abs(v) <= t else "**missed**"  # noqa: E731
    return (f"| {floor} | {float(ts) * 1000:g} ms | {fo[wf]:+.2f} % | {wf} | {bo[wb]:+.2f} % | {wb} | "
            f"{ok(fo[wf], 3)} / {ok(bo[wb], 5)} |")


def test_the_model_readmes_v3_figures_are_the_committed_records():
    """The model README's v3 convergence table is v3_checks.json's worst values; the figures quoted in
    "Timesteps" and for the carpets are those of v3_checks_timesteps*.json and v3_checks_carpets_1600.json;
    the speed rows are v3_speed.json's and the soak rows v3_soak.json's."""
    identify = ROOT / "assets" / "data" / "identify"
    readme = " ".join((ROOT / "assets" / "robotino" / "README.md").read_text().split())
    section = readme.split("### The v3 drive", 1)[1].split("### The v4 drive", 1)[0]
    load = lambda name: json.loads((identify / name).read_text())  # noqa: E731
    checks = load("v3_checks.json")
    for floor, f in checks["floors"].items():
        (ts, row), = f["timesteps"].items()
        assert _worst_row(floor, ts, row) in section, floor
    steps = load("v3_checks_timesteps.json")["floors"]
    worst = lambda f, ts: f"{steps[f]['timesteps'][ts]['worst_free']:.2f} %"  # noqa: E731
    assert (f"At 5 ms brown is {worst('brown', '0.005')} and the table {worst('table', '0.005')} off" in section)
    assert (f"At 4 ms brown is {worst('brown', '0.004')} off, the table {worst('table', '0.004')}; at 2.5 ms they "
            f"are {worst('brown', '0.0025')[:-2]} % and {worst('table', '0.0025')}") in section
    carpets = load("v3_checks_timesteps_carpets.json")["floors"]
    assert f"({carpets['gray']['timesteps']['0.001']['percent_off']['free']['motor_inc/seed1']:.2f} %, seed 1;" in section
    assert f"({-carpets['green']['timesteps']['0.001']['percent_off']['free']['stall_current']:.2f} % at 1 ms" in section
    long = load("v3_checks_carpets_1600.json")["floors"]
    for floor in ("gray", "green"):
        off = long[floor]["timesteps"]["0.00125"]["percent_off"]["free"]
        rnd = max((k for k in off if "/seed" in k), key=lambda k: abs(off[k]))
        assert f"{floor} {off[rnd]:+.2f} %" in section, floor
    for r in load("v3_speed.json")["results"]:
        assert (f"| {r['env']} | {r['timestep'] * 1000:g} ms | {r['env_epochs_per_s']:.0f} | "
                f"{r['real_time_factor']:.0f}x |") in section
    for floor, f in load("v3_soak.json")["floors"].items():
        assert f"| {floor} |" in section and f"{f['epochs']:,} of 100,000 | {f['refusals']} | {f['non_finite']} |" in section


def test_the_model_readmes_v4_figures_are_the_committed_records():
    """The model README's v4 section quotes its records: the fit's time, costs and dead time
    (fit-v4.json), the convergence table (v4_checks.json's worst values), the carpets over 400 epochs
    (v4_checks_carpets_400.json), green at finer timesteps (v4_checks_green_fine.json) and over 6,400
    epochs (v4_checks_green_6400.json), the speed rows (v4_speed.json) and the soak rows (v4_soak.json)."""
    identify = ROOT / "assets" / "data" / "identify"
    readme = " ".join((ROOT / "assets" / "robotino" / "README.md").read_text().split())
    section = readme.split("### The v4 drive", 1)[1].split("## The utility's acceleration unit", 1)[0]
    load = lambda name: json.loads((identify / name).read_text())  # noqa: E731
    fitted = load("fit-v4.json")
    assert f"`assets/data/identify/fit-v4.json`, {fitted['seconds']:.0f} s," in section
    assert f"stage 1 stops at a cost of {fitted['info']['steady1']['cost']:,.1f}" in section
    assert f"stage 3 stops at its {fitted['info']['steady']['nfev']} evaluations, cost {fitted['info']['steady']['cost']:,.1f}" in section
    assert f"picks a {fitted['params']['dead_time'] * 1000:.0f} ms dead time and no ramp" in section
    assert fitted["params"]["ramp_time"] == 0.0
    for floor, f in load("v4_checks.json")["floors"].items():
        (ts, row), = f["timesteps"].items()
        assert _worst_row(floor, ts, row) in section, floor
    short = load("v4_checks_carpets_400.json")["floors"]
    worst = lambda f, part: max(f[part].values(), key=abs)  # noqa: E731
    for floor, name in (("gray", "gray"), ("green", "green")):
        (_, row), = short[floor]["timesteps"].items()
        off = row["percent_off"]
        assert f"{name} {worst(off, 'free'):+.2f} % free, {worst(off, 'box'):+.2f} % in the box" in section or \
            f"{name} {worst(off, 'free'):+.2f} % and {worst(off, 'box'):+.2f} %" in section, floor
    seeds = short["gray"]["timesteps"]["0.00125"]["percent_off"]["free"]
    assert " / ".join(f"{seeds[f'motor_inc/seed{s}']:+.2f}" for s in range(3)) + " %" in section
    fine = load("v4_checks_green_fine.json")["floors"]["green"]["timesteps"]
    assert (f"{worst(fine['0.000625']['percent_off'], 'free'):+.2f} % and "
            f"{worst(fine['0.0005']['percent_off'], 'free'):+.2f} %, in `motor_inc`") in section
    long = load("v4_checks_green_6400.json")["floors"]["green"]["timesteps"]["0.001"]["percent_off"]["free"]
    rnd = max((k for k in long if "/seed" in k), key=lambda k: abs(long[k]))
    assert f"green's worst mean is {long[rnd]:+.2f} % ({rnd})" in section
    par = fitted["params"]
    assert f"kv is {par['servo_gain']:.4g} N m s/rad (v3 1.155), I0 {par['current_offset']:.3f} A" in section
    assert (f"The table's shortfall is {par['speed_shortfall']['table']:.3f} rad/s "
            f"({16 * par['speed_shortfall']['table']:.2f} rad/s at the shaft)") in section
    for r in load("v4_speed.json")["results"]:
        assert (f"| {r['env']} | {r['timestep'] * 1000:g} ms | {r['env_epochs_per_s']:.0f} | "
                f"{r['real_time_factor']:.0f}x |") in section
    v4_at_4 = [next(r for r in load(f)["results"] if r["env"] == "RobotinoBox-v4" and r["timestep"] == 0.004)
               for f in ("v4_speed_2.json", "v4_speed_3.json")]
    assert (f"gave v4 at 4 ms {v4_at_4[0]['real_time_factor']:.0f}x and {v4_at_4[1]['real_time_factor']:.0f}x real "
            f"time, but {v4_at_4[0]['ratio_to_mj_step']:.3f} and {v4_at_4[1]['ratio_to_mj_step']:.3f} of bare "
            f"`mj_step` ({v4_at_4[0]['ratio_to_rollout']:.3f} and {v4_at_4[1]['ratio_to_rollout']:.3f} of bare "
            "`rollout`)") in section
    for floor, f in load("v4_soak.json")["floors"].items():
        assert f"| {floor} |" in section and f"{f['epochs']:,} of 100,000 | {f['refusals']} | {f['non_finite']} |" in section


@pytest.mark.slow
def test_v4_choices_reproduces_its_record_and_the_readme_quotes_it(tmp_path):
    """``python -m benchmarks.identify.v4_choices --quick`` gives the committed record's figures for the
    torque limits 1.2 and 1.3 N m again; at 1.2 N m (v3's drive) gray's held-out lag is floors.md's v3
    figure; the model README and the torque limit's comment quote the record."""
    from benchmarks.identify import v4_choices

    got = v4_choices.main(["--quick", "--out", str(tmp_path / "c.json")])
    committed = json.loads((ROOT / "assets" / "data" / "identify" / "v4_choices.json").read_text())
    assert got["recorded_peak_current"] == committed["recorded_peak_current"]
    for limit in ("1.2", "1.3"):
        for k, v in got["torque_limit"][limit].items():
            assert v == pytest.approx(committed["torque_limit"][limit][k], abs=1e-9), (limit, k)
    floors = (ROOT / "assets" / "data" / "identify" / "floors.md").read_text()
    v3_targets = floors.split("v3's targets on the held-out runs", 1)[1].split("v2's targets", 1)[0]
    gray = next(ln for ln in v3_targets.splitlines() if ln.startswith("| gray |"))
    assert f"| {1000 * got['torque_limit']['1.2']['gray_t50_lag_heldout_s']:+.0f} ms (**missed**) |" in gray
    readme = " ".join((ROOT / "assets" / "robotino" / "README.md").read_text().split())
    lags = lambda k: " / ".join(f"{1000 * committed['torque_limit'][t][k]:+.0f}" for t in ("1.2", "1.3", "1.36", "1.44"))  # noqa: E731
    assert f"({lags('gray_t50_lag_train_s')} ms) as on its held-out runs ({lags('gray_t50_lag_heldout_s')} ms)" in readme
    stalls = " / ".join(f"{-committed['torque_limit'][t]['brown_stall_4ms_percent']:.2f}" for t in ("1.2", "1.3", "1.36", "1.44"))
    assert f"Brown's stall at 4 ms is {stalls} % off" in readme
    peak = committed["recorded_peak_current"]["gray"]
    assert f"{peak['least']:.2f}-{peak['largest']:.2f} A on gray (median {peak['median']:.2f}" in readme
