"""RobotinoBox-v1's drive against its design targets (no overshoot, the heading holds), and v0's published drive beside it.

Every figure is measured on the env's own rollout (benchmarks.drive records each physics step).
"""

import math

import numpy as np
import pytest

from benchmarks.drive import PUSHES, Recorder, free_env, random_run, settle, switch_peaks
from robotino_env import RobotinoBoxEnv
from robotino_env.drive import DRIVE_V0, DRIVE_V1, Drive, get_drive
from robotino_env.robotino_box import GEAR


@pytest.mark.parametrize("timestep", [None, 0.002, 0.001])  # None: the default, 5 ms
def test_v1_no_direction_switch_overshoots_the_set_point_by_more_than_5_percent(timestep):
    peaks = switch_peaks("v1", timestep)
    assert len(peaks) == 20  # from rest and from each of the 4 actions, to each of the 4
    worst = max(peaks, key=peaks.get)
    assert peaks[worst] <= 1.05, f"{worst}: peak {peaks[worst]:.3f} x the set-point"
    # and it gets there: every switch reaches within 4 % of the set-point (the P servo sits 2 % low)
    assert min(peaks.values()) >= 0.96


def test_v0_keeps_its_published_overshoot():
    """v0 stays as released: at 5 ms a start from rest overshoots by a third (v1's reason to exist)."""
    peaks = switch_peaks("v0")
    assert peaks[("rest", "forward")] > 1.3


def test_v1_heading_holds_and_wheels_stay_down_over_400_random_epochs():
    run = random_run("v1", epochs=400, seed=0)
    assert run.yaw_change_deg < 20.0
    assert run.max_wheel_lift < 0.001  # no wheel's rim ever more than 1 mm above the floor
    v0 = random_run("v0", epochs=400, seed=0)
    assert v0.yaw_change_deg > 100.0  # v0 turns on an open floor (160-220 deg measured)


def test_v1_utility_at_the_default_timestep_is_within_3_percent_of_1_ms():
    coarse, fine = random_run("v1", epochs=200, seed=3), random_run("v1", 0.001, epochs=200, seed=3)
    assert coarse.utility == pytest.approx(fine.utility, rel=0.03)
    for term in ("motor_avg", "motor_inc", "accel"):
        assert coarse.terms[term] == pytest.approx(fine.terms[term], rel=0.03), term


def test_v1_default_timestep_is_the_largest_that_converges():
    """The rule behind 5 ms: at 10 ms, the next whole divisor of a 100 ms sample, a term is off by > 3 %."""
    coarse, fine = random_run("v1", 0.01, epochs=200, seed=3), random_run("v1", 0.001, epochs=200, seed=3)
    worst = max(abs(coarse.terms[t] / fine.terms[t] - 1) for t in ("motor_avg", "motor_inc", "accel"))
    assert worst > 0.03
    assert RobotinoBoxEnv(drive="v1").model.opt.timestep == 0.005


def _forward_obs(drive, pose, epochs):
    env = RobotinoBoxEnv(sensor_noise=False, drive=drive)
    env.reset(seed=0, options={"pose": pose})
    return [env.step(0)[0] for _ in range(epochs)]


def test_v1_idle_motor_draws_next_to_nothing_and_a_stall_draws_much_more():
    free = _forward_obs("v1", (-0.5, 0.0, 0.0), 3)[-1]  # 1.5 s forward, 0.2 m short of the +x wall
    m13 = free[[1, 3]].mean()
    assert 0.2 <= m13 <= 0.5  # the design's range: free driving about 0.2-0.5 A, between the AUTHORS' levels
    assert free[2] < 0.5 * m13  # M2 does not turn when driving forward
    assert free[2] < 0.05
    stall = _forward_obs("v1", (0.45, 0.0, 0.0), 8)[-1]  # pushing the +x wall
    assert stall[0] == 1.0
    assert stall[[1, 3]].mean() > 3 * m13
    assert stall[[1, 3]].mean() > 0.7


def test_v1_current_is_the_speed_dependent_no_load_current_plus_the_torque_current():
    """Each 100 ms sample: I = 0.02 A + 0.075 A s/rad x mean |wheel speed| + mean |torque| / (16 k_t)."""
    env = RobotinoBoxEnv(arena_size=(6.0, 6.0), sensor_noise=False, drive="v1")
    env.reset(seed=0, options={"pose": (0.0, 0.0, 0.0)})
    speeds = {}
    for action in (0, 2, 1):
        env.step(action)
        raw = env.physics.sensordata[0]  # the epoch's physics steps: |torque| (abs taken) in 1-3, speeds in 16-18
        n = env.n_substeps
        torque = raw[-n:, 1:4].mean(axis=0)
        speeds[action] = speed = np.abs(raw[-n:, 16:19]).mean(axis=0)
        expected = 0.02 + 0.075 * speed + torque / (GEAR * 0.05)
        np.testing.assert_allclose(env.physics.samples[-1, 1:4], expected, rtol=1e-9)
    # set-point wheel speeds x 0.04 m / 0.15 m/s: forward (-0.866, 0, 0.866), left (0.5, -1, 0.5)
    np.testing.assert_allclose(speeds[0] * 0.04 / 0.15, [0.866, 0.0, 0.866], atol=0.03)
    np.testing.assert_allclose(speeds[2] * 0.04 / 0.15, [0.5, 1.0, 0.5], atol=0.03)


def test_v1_set_point_ramp_is_a_smoothstep_of_0_3_s_in_the_control_sequence():
    env = RobotinoBoxEnv(arena_size=(6.0, 6.0), sensor_noise=False, drive="v1")
    env.reset(seed=0, options={"pose": (0.0, 0.0, 0.0)})
    env.step(0)
    env.step(1)  # a reversal: each wheel's set-point goes from +w to -w
    ctrl = env.physics.control[0]
    w = env.physics.action_setpoints[0]
    dt = env.model.opt.timestep
    # step k runs with the set-point at t = (k + 1) dt: s(x) = 3x^2 - 2x^3, x = t / 0.3 s
    for k, share in [(0, 3 * (dt / 0.3) ** 2 - 2 * (dt / 0.3) ** 3), (29, 0.5), (59, 1.0), (99, 1.0)]:
        np.testing.assert_allclose(ctrl[k], w + share * (-w - w), atol=1e-12)
    # v0 applies a new set-point at once
    v0 = RobotinoBoxEnv(arena_size=(6.0, 6.0), drive="v0")
    v0.reset(seed=0, options={"pose": (0.0, 0.0, 0.0)})
    v0.step(0)
    v0.step(1)
    np.testing.assert_array_equal(v0.physics.control[0], np.broadcast_to(v0.physics.action_setpoints[1], v0.physics.control[0].shape))


# ---------------------------------------------------------------- the wall equilibria
# Figures of `python -m benchmarks.drive --equilibria` (v1, 30 s of pushing, model README).
def test_v1_sideways_push_settles_at_21_degrees_either_way():
    left, right = settle("lateral"), settle("lateral_right")
    assert left["yaw_deg"] == pytest.approx(21.5, abs=1.5)
    assert right["yaw_deg"] == pytest.approx(-left["yaw_deg"], abs=0.2)  # mirror images
    assert left["drift_last_5s_deg"] < 0.1  # settled


def test_v1_sideways_angle_is_set_by_the_torque_pattern_and_needs_wall_friction():
    # at 0.4 N m all three wheels saturate (0.8 N m: all but wheel 1, at 0.752): nearly the same pattern
    assert settle("lateral", torque_limit=0.4)["yaw_deg"] == pytest.approx(21.0, abs=1.5)
    # at 1.2 N m the outer wheels are far from their limit (0.77 / 0.84 N m): another pattern, another angle
    assert settle("lateral", torque_limit=1.2)["yaw_deg"] == pytest.approx(10.3, abs=1.5)
    # the wall's static friction must carry T = M / R_b, and T / N = tan(theta), about 0.38 at 21 deg:
    # with less friction than that it cannot, and the robot keeps turning
    slippery = settle("lateral", wall_friction=0.25)
    assert abs(slippery["yaw_deg"]) > 30.0 and slippery["drift_last_5s_deg"] > 5.0


@pytest.mark.parametrize("name", ["oblique_30", "oblique_10"])
def test_v1_oblique_forward_push_squares_up_to_the_wall(name):
    r = settle(name)
    assert abs(r["yaw_deg"]) < 1.0  # from 30 or 10 deg to facing the wall squarely


def test_v1_corner_push_at_45_degrees_stays_at_45_degrees():
    r = settle("corner_45")
    assert r["yaw_deg"] == pytest.approx(45.0, abs=0.5)  # both walls push back alike: no net moment


# ---------------------------------------------------------------- the drive presets
def test_drive_presets_and_overrides():
    assert get_drive("v0") is DRIVE_V0 and get_drive("v1") is DRIVE_V1
    assert DRIVE_V0.integrator == "implicitfast" and DRIVE_V0.ramp_time == 0.0
    env = RobotinoBoxEnv(drive="v1", torque_limit=1.2, ramp_time=0.1)
    assert env.drive.torque_limit == 1.2 and env.drive.ramp_time == 0.1 and env.drive.name == "v1, modified"
    np.testing.assert_allclose(env.model.actuator_forcerange, [[-1.2, 1.2]] * 3)
    with pytest.raises(ValueError, match="drive must be one of"):
        RobotinoBoxEnv(drive="v5")
    with pytest.raises(ValueError, match="integrator"):
        Drive("x", "verlet", 0.0, 1.0, 0.8, 0.25, 0.0, 0.05, 0.005)
    with pytest.raises(TypeError, match="servo_gain"):
        Drive("x", "euler", 0.0, True, 0.8, 0.25, 0.0, 0.05, 0.005)
    with pytest.raises(ValueError, match="torque_limit"):
        Drive("x", "euler", 0.0, 1.0, 0.0, 0.25, 0.0, 0.05, 0.005)


def test_every_push_of_the_table_is_in_the_box():
    for name, (pose, action, _) in PUSHES.items():
        RobotinoBoxEnv().reset(seed=0, options={"pose": pose})  # raises if outside
        assert action in range(4)


def test_recorder_reads_the_rollout_state():
    env = free_env()
    rec = Recorder(env)
    env.reset(seed=0, options={"pose": (0.0, 0.0, 0.0)})
    qpos, qvel, info = rec.step(0)
    assert qpos.shape == (env.frame_skip, env.model.nq)
    np.testing.assert_allclose(qpos[-1], env.data.qpos)  # the last recorded step is the env's state
    v = rec.body_velocity(qpos, qvel)
    assert v[-1, 0] == pytest.approx(env.speed, rel=0.05) and abs(v[-1, 1]) < 1e-3
    assert math.isclose(info["x_position"], float(qpos[-1, 0]))


def test_drive_benchmark_quick_writes_its_table(tmp_path):
    from benchmarks import drive

    drive.main(["--quick", "--out", str(tmp_path)])
    text = (tmp_path / "drive.md").read_text()
    rows = [line for line in text.splitlines() if line.startswith("| v1 |")]
    assert len(rows) == 3  # 5 ms and 1 ms, then the currents
    assert "5 ms" in rows[0] and "1 ms" in rows[1] and " A |" in rows[2]


# ---------------------------------------------------------------- why the sideways angle is what it is
def test_balance_angle_hand_worked():
    from benchmarks.drive import balance_angle

    # all three saturated, (+t, -t, +t): F = (0, 2t / r_w), M = R t / r_w, so sin(theta) = R / (2 R_b)
    assert balance_angle([0.8, -0.8, 0.8]) == pytest.approx(math.degrees(math.asin(0.132 / 0.37)), abs=1e-9)
    assert balance_angle([0.4, -0.4, 0.4]) == pytest.approx(balance_angle([0.8, -0.8, 0.8]), abs=1e-9)  # pattern, not size
    # (+t, -t, +t) with wheel 1 at 0.752: F = (0.866 (0.8 - 0.752), 0.5 (0.752 + 0.8) + 0.8) / r_w
    # = (1.039, 38.4) N, M = 0.132 x 0.752 / 0.04 = 2.4816 N m: A cos(theta + phi) = -M / R_b
    fx, fy, m = 0.866025 * 0.048 / 0.04, (0.5 * 1.552 + 0.8) / 0.04, 0.132 * 0.752 / 0.04
    theta = math.acos(-m / (0.185 * math.hypot(fx, fy))) - math.atan2(fy, fx)
    assert balance_angle([0.752, -0.8, 0.8]) == pytest.approx(math.degrees(theta), abs=1e-6)
    assert math.degrees(theta) == pytest.approx(21.40, abs=0.01)


@pytest.mark.parametrize("speed, angle", [(0.10, 9.7), (0.15, 21.5)])
def test_v1_sideways_angle_follows_the_speed_through_the_p_servo_torques(speed, angle):
    """The settled heading is the static balance of the measured wheel torques (model README): it
    moves with the speed because the P servo's torques do, with wheel 1 unsaturated at 0.15 m/s."""
    from benchmarks.drive import settle_forces

    r = settle_forces(speed)
    assert r["yaw_deg"] == pytest.approx(angle, abs=0.3)
    assert r["balance_deg"] == pytest.approx(r["yaw_deg"], abs=0.3)
    assert r["t_over_n"] < 0.5  # inside the friction cone of the 0.5 wall friction: static, not sliding
    assert abs(r["torques"][0]) < 0.8 - 0.03  # wheel 1 is not saturated (0.546 / 0.752 N m)
    assert np.max(np.abs(r["wheel_speeds"])) > 0.1  # the stalled wheels creep


def test_v1_an_airborne_wheel_oscillates_at_5_ms_and_not_at_1_ms():
    """The explicit servo's limit for custom scenes (env docstring): in the air dt kv / I = 8.6 at 5 ms."""
    spread = {}
    for ts in (0.005, 0.001):
        env = RobotinoBoxEnv(sensor_noise=False, timestep=ts, drive="v1")
        env.reset(seed=0, options={"pose": (0.0, 0.0, 0.0)})
        env.model.opt.gravity[:] = 0.0
        env.data.qpos[2], env.data.qvel[:] = 0.2, 0.0  # floating: no wheel touches the floor
        env.step(0)
        env.step(0)
        speeds = env.physics.sensordata[0, env.frame_skip - 40 : env.frame_skip, 16:19]  # wheel speeds, last 40 steps
        spread[ts] = float(np.ptp(speeds[:, 0]))
    assert spread[0.005] > 10.0  # between the torque limits: +-6.6 rad/s around a 3.25 rad/s set-point
    assert spread[0.001] < 0.01  # steady


def test_a_speed_shortfall_alone_reaches_the_servos_of_the_env_and_the_vector_env():
    """A drive with a speed shortfall and no axle friction: driving forward on a free floor, each
    driven wheel turns 0.25 rad/s slower than v1's (the servo's set-point is shortened, v1's load is
    next to nothing), the idle one not at all; the vector env runs the same numbers."""
    from robotino_env.drive import DRIVE_V1
    from robotino_env.vector import RobotinoBoxVectorEnv

    short = DRIVE_V1.with_overrides(speed_shortfall=0.25)
    speeds = {}
    for name, d in (("v1", DRIVE_V1), ("short", short)):
        env = RobotinoBoxEnv(drive=d, sensor_noise=False, arena_size=(8.0, 8.0))
        env.reset(seed=0, options={"pose": (0.0, 0.0, 0.0)})
        for _ in range(4):
            env.step(0)
        speeds[name] = np.abs(env.data.sensordata[16:19].copy())  # the wheel speeds, rad/s at the wheel
    assert speeds["v1"][[0, 2]] == pytest.approx([3.25, 3.25], abs=0.1)
    np.testing.assert_allclose(speeds["v1"][[0, 2]] - speeds["short"][[0, 2]], 0.25, atol=0.01)
    assert speeds["v1"][1] < 0.01 and speeds["short"][1] < 0.01
    vec = RobotinoBoxVectorEnv(2, nthread=1, max_episode_steps=None, drive=short, sensor_noise=False)
    singles = [RobotinoBoxEnv(drive=short, sensor_noise=False) for _ in range(2)]
    obs = vec.reset(seed=[3, 9])[0]
    for i, (e, s) in enumerate(zip(singles, (3, 9))):
        np.testing.assert_array_equal(obs[i], e.reset(seed=s)[0])
    for a in np.random.default_rng(1).choice(4, (12, 2)):
        obs = vec.step(a)[0]
        for i, e in enumerate(singles):
            np.testing.assert_array_equal(obs[i], e.step(int(a[i]))[0])
