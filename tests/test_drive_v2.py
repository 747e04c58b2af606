"""RobotinoBox-v2's drive: the set-point at the step's start, the rolling radius, the compiled armature,
the presets and their registration."""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import robotino_env
from benchmarks import drive as bd
from robotino_env import RobotinoBoxEnv
from robotino_env.box.ramp import RampedSetpoints, SetpointRamp
from robotino_env.drive import DRIVE_V1, DRIVE_V2, DRIVES_V2, V2_DEFAULT_SURFACE, V2_SURFACES, V2_TIMESTEP, Drive


def test_setpoint_at_start_reads_the_ramp_one_step_earlier():
    start = DRIVE_V1.with_overrides(setpoint_at="start")
    t = np.arange(5) * 0.005
    x = np.array([0, 1, 2, 3, 4]) * 0.005 / 0.3
    np.testing.assert_allclose(start.setpoint_shape(t, 0.005), 3 * x**2 - 2 * x**3, atol=1e-15)
    np.testing.assert_allclose(DRIVE_V1.setpoint_shape(t, 0.005), start.setpoint_shape(t + 0.005, 0.005), atol=1e-15)
    ramp = SetpointRamp(start, 0.005, 100)
    assert ramp.profile[0, 0] == 0.0 and ramp.profile[59, 0] < 1.0 == ramp.profile[60, 0]  # step k: (k - 1) dt
    assert SetpointRamp(DRIVE_V1, 0.005, 100).profile[0, 0] > 0.0  # v1: with the end of step 1
    assert not ramp.finished(60) and ramp.finished(61)  # 0.3 s: the 61st step starts at 0.3 s
    with pytest.raises(ValueError, match="setpoint_at"):
        DRIVE_V1.with_overrides(setpoint_at="middle")


def test_the_twins_setpoints_follow_the_same_shape_at_the_start():
    ramp = SetpointRamp(replace(DRIVE_V2, dead_time=0.04, ramp_time=0.05), 0.005, 100)
    sp = RampedSetpoints(ramp)
    sp.change(np.array([1.0, 0.0, -1.0]))
    got = np.concatenate([sp.next(30), sp.next(70)])
    np.testing.assert_allclose(got[:, 0], ramp.share(1, 100), atol=1e-15)
    assert got[8, 0] == 0.0 < got[9, 0]  # the 9th step starts at the 40 ms dead time: still 0


def test_rolling_radius_sets_the_wheels_and_scales_the_body_speed():
    base = replace(DRIVE_V2, rolling_radius=0.0)
    half = replace(DRIVE_V2, rolling_radius=0.02)
    e0, e1 = bd.free_env(base), bd.free_env(half)
    for i in (1, 2, 3):
        assert e1.model.geom(f"wheel{i}").size[0] == 0.02 and e1.model.body(f"wheel{i}").pos[2] == 0.02
        assert e0.model.geom(f"wheel{i}").size[0] == 0.04 and e0.model.body(f"wheel{i}").pos[2] == 0.04
    travel = []
    for env in (e0, e1):
        env.reset(options={"pose": (0.0, 0.0, 0.0)})
        for _ in range(4):
            _, _, _, _, info = env.step(0)
        travel.append(info["x_position"])
    assert travel[1] / travel[0] == pytest.approx(0.5, abs=0.03)
    with pytest.raises(ValueError, match="rolling_radius"):
        replace(DRIVE_V2, rolling_radius=0.05)


def test_compiled_inertia_is_in_every_constant_the_compiler_derives():
    def invweight(drive):
        m = RobotinoBoxEnv(drive=drive).model
        adr = int(m.joint("wheel1").dofadr[0])
        return m.dof_armature[adr], m.dof_invweight0[adr]

    arm_c, w_c = invweight(DRIVE_V2)
    arm_p, w_p = invweight(replace(DRIVE_V2, compiled_inertia=False))
    assert arm_c == arm_p == pytest.approx(1.04e-5 * 256)
    # compiled from a spec that has the armature (the XML's way): the same constants
    spec = mujoco.MjSpec.from_file(robotino_env.box.config.BoxConfig.make(drive=DRIVE_V2).xml_file)
    for i in (1, 2, 3):
        spec.joint(f"wheel{i}").armature = 1.04e-5 * 256
        spec.body(f"wheel{i}").pos = [spec.body(f"wheel{i}").pos[0], spec.body(f"wheel{i}").pos[1], DRIVE_V2.rolling_radius]
        spec.geom(f"wheel{i}").size = [DRIVE_V2.rolling_radius, 0, 0]
    ref = spec.compile()
    assert w_c == pytest.approx(ref.dof_invweight0[ref.joint("wheel1").dofadr[0]], rel=1e-6)
    assert w_p != pytest.approx(w_c, rel=1e-3)  # set after compiling: the compiler's constant misses it


def test_v2_presets():
    assert V2_DEFAULT_SURFACE == "brown" and DRIVE_V2 is DRIVES_V2["brown"] and DRIVE_V2.timestep == 0.005
    for s in V2_SURFACES:
        d = DRIVES_V2[s]
        assert (d.integrator, d.setpoint_at, d.compiled_inertia) == ("euler", "start", True)
        assert d.timestep == V2_TIMESTEP[s] and 0.01 < d.rolling_radius < 0.04
    r = {s: DRIVES_V2[s].rolling_radius for s in V2_SURFACES}
    assert r["green"] < r["gray"] < r["brown"] <= r["table"]  # the carpets slip, brown and the table less


def test_v2_at_its_timestep_keeps_a_finer_timesteps_start_peak():
    """Rest to forward: the body's peak speed at 5 ms within 0.5 % of 0.5 ms's (implicitfast with
    the set-point at the step's end: +3.8 %)."""
    def peak(drive, ts):
        env = bd.free_env(drive, ts)
        rec = bd.Recorder(env)
        env.reset(options={"pose": (0.0, 0.0, 0.0)})
        v = np.concatenate([rec.body_velocity(*rec.step(0)[:2]) for _ in range(2)])
        return v[:, 0].max()

    assert peak(DRIVE_V2, 0.005) == pytest.approx(peak(DRIVE_V2, 0.0005), rel=0.005)


def test_v2_is_registered_with_its_floors():
    assert "RobotinoBox-v2" in robotino_env.ENV_IDS
    env = gym.make("RobotinoBox-v2", surface="gray")
    assert env.spec.max_episode_steps == 9600 and env.unwrapped.drive is DRIVES_V2["gray"]
    assert env.unwrapped.model.opt.timestep == V2_TIMESTEP["gray"]
    assert gym.make("RobotinoBox-v2").unwrapped.drive is DRIVE_V2
    vec = gym.make_vec("RobotinoBox-v2", num_envs=2, surface="table")
    assert type(vec).__name__ == "RobotinoBoxVectorEnv" and vec.envs[1].drive is DRIVES_V2["table"]
    vec.close()


def test_v1_is_untouched_by_the_new_fields():
    assert (DRIVE_V1.setpoint_at, DRIVE_V1.rolling_radius, DRIVE_V1.compiled_inertia) == ("end", 0.0, False)
    assert isinstance(DRIVE_V1, Drive)


def test_contact_timeconst_is_the_wheel_floor_contacts():
    v2, v1 = RobotinoBoxEnv(drive="v2"), RobotinoBoxEnv(drive="v1")
    for i in (1, 2, 3):
        g2, g1 = v2.model.geom(f"wheel{i}"), v1.model.geom(f"wheel{i}")
        np.testing.assert_array_equal(g2.solref, [0.01, 1.0])
        assert g2.priority[0] == 1 and g1.priority[0] == 0
        np.testing.assert_array_equal(g1.solref, [0.02, 1.0])  # MuJoCo's default, the XML's
    v2.reset(seed=0, options={"pose": (0.0, 0.0, 0.0)})
    mujoco.mj_forward(v2.model, v2.data)
    c = v2.data.contact[0]
    np.testing.assert_allclose(c.solref, [0.01, 1.0])  # the contact takes the wheel's, not the floor's mix
