"""Replay a recording's set-point sequence in the simulation, with the recording's timing.

The env (``RobotinoBoxEnv`` on an 8 m x 8 m free floor, sensor noise off) is built with the drive
under test, reset at the origin facing +x, and then advanced with MuJoCo's ``rollout`` over the
whole recording at once: each wheel's set-point is the recorded motor set speed divided by the gear
(16), applied from the row where it first appears and shaped as the drive shapes a new set-point
(``Drive.setpoint_shape``: dead time, then the ramp from the value reached). Currents follow the
env's model, ``I = I0 + c |omega| + |tau| / (16 k_t)``, averaged like the robot's samples over the
interval that ends at each recorded sample time. Outputs are on the recording's time grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout

from robotino_env import RobotinoBoxEnv
from robotino_env.drive import Drive, get_drive
from robotino_env.robotino_box import GEAR
from robotino_env.sensors import motor_current

FREE_FLOOR = (8.0, 8.0)
_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


@dataclass(frozen=True)
class SimTrace:
    """The simulation on a recording's time grid (units of ``data.Recording``)."""

    t: np.ndarray
    velocity: np.ndarray  # motor velocity, rad/s at the shaft, (n, 3)
    current: np.ndarray  # A, (n, 3)
    pose: np.ndarray  # x m, y m, yaw rad (world frame, start at the origin facing +x), (n, 3)


def shaped_setpoints(times: np.ndarray, setpoint: np.ndarray, drive: Drive, timestep: float,
                     duration: float) -> np.ndarray:
    """The wheel control of every physics step, (n_steps, 3) in rad/s at the wheel.

    :param times: the recording's sample times (s); ``setpoint[k]`` holds from ``times[k]`` on.
    :param setpoint: motor set speeds (rad/s at the shaft), (n, 3).
    """
    n_steps = int(round(duration / timestep))
    step_t = np.arange(n_steps) * timestep
    target = setpoint / GEAR
    control = np.zeros((n_steps, 3))
    value = np.zeros(3)  # the set-point reached when a change arrives
    previous = np.zeros(3)
    changes = [k for k in range(len(times)) if k == 0 or np.any(target[k] != target[k - 1])]
    for j, k in enumerate(changes):
        start = int(np.searchsorted(step_t, times[k] - 1e-12))
        stop = int(np.searchsorted(step_t, times[changes[j + 1]] - 1e-12)) if j + 1 < len(changes) else n_steps
        if start >= stop:
            continue
        w = drive.setpoint_shape(step_t[start:stop] - step_t[start], timestep)[:, None]
        if j > 0:
            value = control[start - 1] if start > 0 else previous
        control[start:stop] = value + w * (target[k] - value)
        previous = control[stop - 1]
    return control


def make_env(drive: "str | Drive", timestep: float | None = None) -> RobotinoBoxEnv:
    return RobotinoBoxEnv(arena_size=FREE_FLOOR, sensor_noise=False, drive=get_drive(drive), timestep=timestep)


def replay(rec, drive: "str | Drive" = "v1", timestep: float | None = None,
           env: RobotinoBoxEnv | None = None) -> SimTrace:
    """Simulate ``rec``'s set-point sequence (a ``data.Recording``) under ``drive``."""
    env = env if env is not None else make_env(drive, timestep)
    drive = env.drive
    model = env.model
    dt = model.opt.timestep
    env.reset(options={"pose": (0.0, 0.0, 0.0)})
    duration = float(rec.t[-1]) + dt
    control = shaped_setpoints(rec.t, rec.setpoint, drive, dt, duration)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    control = np.clip(drive.servo_setpoint(control), lo, hi)  # ctrllimited, as MuJoCo; the spins' 160+ rad/s
    n = len(control)
    state0 = np.zeros(mujoco.mj_stateSize(model, _STATE))
    mujoco.mj_getState(model, env.data, state0, _STATE)
    states = np.zeros((1, n, state0.size))
    sensordata = np.zeros((1, n, model.nsensordata))
    with rollout.Rollout(nthread=0) as r:
        r.rollout([model], [env.data], state0[None], control[None], state=states, sensordata=sensordata,
                  initial_warmstart=env.data.qacc_warmstart[None].copy(), nstep=n)
    torque, speed = np.abs(sensordata[0, :, 1:4]), sensordata[0, :, 16:19]
    offset = drive.no_load_current(speed)
    current = motor_current(torque, offset, drive.torque_constant, GEAR)
    qpos = states[0, :, 1 : 1 + model.nq]
    w, z = qpos[:, 3], qpos[:, 6]
    pose = np.stack([qpos[:, 0], qpos[:, 1], np.unwrap(2 * np.arctan2(z, w))], axis=1)
    # each recorded sample: the mean over the physics steps since the previous sample (step k ends at (k+1) dt)
    ends = (np.arange(n) + 1) * dt
    idx = np.clip(np.searchsorted(ends, rec.t + 1e-12), 1, n)
    starts = np.concatenate([[0], idx[:-1]])
    starts = np.minimum(starts, idx - 1)
    csum = lambda a: np.concatenate([np.zeros((1, a.shape[1])), np.cumsum(a, axis=0)])  # noqa: E731
    mean = lambda a: (csum(a)[idx] - csum(a)[starts]) / (idx - starts)[:, None]  # noqa: E731
    return SimTrace(t=rec.t, velocity=mean(speed) * GEAR, current=mean(current), pose=pose[idx - 1])
