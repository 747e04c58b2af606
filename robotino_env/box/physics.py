"""One robot's physics in its box: the model and data, the epoch's rollout, its checks, state and pose.

``BoxPhysics`` is what RobotinoBoxEnv, the vector env and the REST twin share. It knows nothing of
Gymnasium: the caller passes the random generator that draws the sensor noise.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

from robotino_env.box.config import TIMESTEP_MAX, BoxConfig
from robotino_env.box.model import action_setpoints, build_model
from robotino_env.box.ramp import SetpointRamp
from robotino_env.epoch import epoch_samples

__all__ = ["BoxPhysics", "EpochBuffers", "RobotinoBoxState", "SimulationError", "yaw_of"]

#: What each rollout starts from: the full physics state (the warm start is passed beside it).
STEP_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS
#: What ``get_state`` keeps: FULLPHYSICS plus the warm start, the controls and the applied forces.
COPY_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class SimulationError(RuntimeError):
    """MuJoCo reported a warning, or the state left the physical range, during an epoch.

    The env refuses to return such a state (MuJoCo resets a diverged simulation to the model's origin,
    which would look like a teleported robot); call ``reset()`` before the next ``step``.
    """


@dataclass
class RobotinoBoxState:
    """All that a RobotinoBoxEnv needs to go on bit for bit: what ``get_state`` returns and ``set_state`` takes.

    Plain data (numpy arrays, a config, ints), so it pickles; ``config`` is what the two envs must
    share for the state to mean the same thing (model, drive, timing, sensors).
    """

    #: ``mj_getState`` with ``mjSTATE_INTEGRATION``: time, qpos, qvel, actuator and history state,
    #: controls, applied forces, mocap, equality flags and the constraint solver's warm start, which
    #: ``mjSTATE_FULLPHYSICS`` leaves out and the next step starts from.
    physics: np.ndarray
    #: The last epoch's 10 Hz samples, (n_samples + 1, 16); the last row is the "previous sample"
    #: of the next epoch's current increments and acceleration changes.
    samples: np.ndarray
    #: The wheel set-points the last epoch ramped to (rad/s), where the next ramp starts.
    setpoint: np.ndarray
    #: ``np_random.bit_generator.state`` (the noise and the next random pose) and its seed.
    rng: dict
    rng_seed: int | None
    #: Epochs since reset (for the messages of ``SimulationError``).
    epoch: int
    config: BoxConfig


def yaw_of(qpos: np.ndarray) -> float:
    """The heading in (-pi, pi] of a free joint's quaternion (w, x, y, z) = qpos[3:7]."""
    q = qpos
    return math.atan2(2.0 * (q[3] * q[6] + q[4] * q[5]), 1.0 - 2.0 * (q[5] * q[5] + q[6] * q[6]))


class EpochBuffers:
    """The arrays an epoch works in, for ``n`` robots at once; robot i's are row i of each.

    The vector env allocates one set for all its robots, so that the ramp and the sensors'
    post-processing run as array operations on every row, while each robot's physics fills its own.
    """

    def __init__(self, model: mujoco.MjModel, config: BoxConfig, n: int = 1) -> None:
        fs = config.frame_skip
        self.samples = np.zeros((n, config.n_samples + 1, 16))  #: row 0: the last sample of the previous epoch
        self.setpoint = np.zeros((n, model.nu))  #: the wheel set-points the last epoch ended on
        self.control = np.zeros((n, fs, model.nu))  #: the epoch's open-loop wheel set-points
        self.sensordata = np.zeros((n, fs, model.nsensordata))
        self.state = np.zeros((n, mujoco.mj_stateSize(model, STEP_STATE)))
        self.warmstart = np.zeros((n, model.nv))

    def row(self, i: int) -> dict[str, np.ndarray]:
        """Robot i's views: samples, setpoint, state (no batch axis); control, sensordata, warmstart
        (a batch axis of one, as ``mujoco.rollout`` takes them)."""
        return {"samples": self.samples[i], "setpoint": self.setpoint[i], "state": self.state[i],
                "control": self.control[i : i + 1], "sensordata": self.sensordata[i : i + 1],
                "warmstart": self.warmstart[i : i + 1]}  # fmt: skip


class BoxPhysics:
    """A robot in its box: ``config``, ``model``, ``data`` and the buffers of an epoch.

    :param config: the checked settings (``BoxConfig.make``).
    :param buffers: row ``row`` of an ``EpochBuffers`` to work in (the vector env's); None: its own.
    """

    def __init__(self, config: BoxConfig, buffers: EpochBuffers | None = None, row: int = 0) -> None:
        self.config = config
        self.model = build_model(config)
        self.data = mujoco.MjData(self.model)
        #: the wheel-speed set-points of the four actions, (4, nu), rad/s
        self.action_setpoints = action_setpoints(config.speed)
        self.ramp = SetpointRamp(config.drive, config.timestep, config.frame_skip)
        self.samples: np.ndarray | None = None  # the buffers' views, set by use_buffers
        self.use_buffers(buffers if buffers is not None else EpochBuffers(self.model, config), row)
        #: epochs since reset (for the messages of SimulationError)
        self.epoch = 0
        #: why the last epoch was refused, until ``place``; None while the state is sound
        self.error: str | None = None
        self._recorded: np.ndarray | None = None
        # what every epoch reads of the config, as plain attributes (the step is a hot path)
        drive = config.drive
        self._n_substeps, self._frame_skip, self._noisy = config.n_substeps, config.frame_skip, config.sensor_noise
        self._box_limits = config.box_limits
        self._shortfall = drive.shortens  # the servo falls short (Drive.servo_setpoint: v2 to v4)
        self._sensor_kwargs = {
            "current_offset": config.current_offset, "current_per_speed": drive.current_per_speed,
            "torque_constant": config.torque_constant, "bumper_threshold": config.bumper_threshold,
            "noise_sigma": config.noise_sigma, "ir_noise": config.ir_noise,
            "no_load_current": drive.no_load_current if drive.axle_friction > 0.0 else None,
        }  # fmt: skip
        self._rollout = rollout.Rollout(nthread=0)  # no thread pool: one robot, one core
        self._views: tuple = (None,)

    def use_buffers(self, buffers: EpochBuffers, row: int = 0) -> None:
        """Work in row ``row`` of ``buffers`` from now on; the samples and set-points go with it."""
        views = buffers.row(row)
        if self.samples is not None:  # moving from other buffers: what they hold goes along
            views["samples"][:] = self.samples
            views["setpoint"][:] = self.setpoint
        self.samples = views["samples"]  #: (n_samples + 1, 16); row 0 the previous epoch's last
        self.setpoint = views["setpoint"]  #: the wheel set-points the last epoch ended on
        self.control: np.ndarray = views["control"]  #: (1, frame_skip, nu) the epoch's wheel set-points
        self.sensordata: np.ndarray = views["sensordata"]  #: (1, frame_skip, 19) each physics step's sensors
        self._state, self._warmstart = views["state"], views["warmstart"]

    # ------------------------------------------------------------------ reset and pose
    def place(self, x: float, y: float, yaw: float) -> None:
        """Put the robot at rest at (x, y) with heading ``yaw``, set-points and samples zero."""
        self.error, self.epoch = None, 0
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:3] = (x, y, 0.0)
        self.data.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        mujoco.mj_forward(self.model, self.data)
        self.control[:] = 0.0
        self.setpoint[:] = 0.0
        self.samples[:] = 0.0

    def settle(self, rng: np.random.Generator) -> np.ndarray:
        """Reset's settling sample: 100 ms at rest on the wheels; it becomes the "previous sample" of
        the first epoch. Returns the samples (1, 16)."""
        samples = self.simulate(self._n_substeps, rng)
        self.samples[-1] = samples[-1]
        return samples

    def pose(self) -> dict[str, float]:
        """The robot's x, y (m, box centre at the origin) and yaw (rad, in (-pi, pi])."""
        q = self.data.qpos
        return {"x_position": float(q[0]), "y_position": float(q[1]), "yaw": yaw_of(q)}

    # ------------------------------------------------------------------ an epoch
    def plan_epoch(self, action: int) -> None:
        """The epoch's wheel set-points for ``action``: the ramp from the last set-points to its own."""
        target = self.action_setpoints[action]
        self.ramp.epoch_control(self.setpoint, target, self.control[0])
        self.setpoint[:] = target
        self.epoch += 1

    def run_epoch(self, rng: np.random.Generator) -> np.ndarray:
        """Roll out the planned epoch, check it and return its 10 Hz samples (n_samples, 16)."""
        return self.simulate(self._frame_skip, rng)

    def simulate(self, nstep: int, rng: np.random.Generator) -> np.ndarray:
        """Advance ``nstep`` physics steps with ``control``; fill and return the new 10 Hz samples.

        Rows 1.. of ``samples`` receive them in observation order (bumper force turned into the switch
        state, currents in A, accelerations, IR volts), noise from ``rng`` included; row 0 holds the
        last sample before them. Raises SimulationError for a refused state (``check``).
        """
        if self.error is not None:
            raise SimulationError(f"call reset() first: an earlier step was refused ({self.error})")
        self.roll(nstep)
        self.check(nstep)
        n = nstep // self._n_substeps
        noise = rng.standard_normal((1, n, 15)) if self._noisy else None
        return self.samples_of(self.sensordata[:, :nstep], self.samples[None], noise)[0]

    def roll(self, nstep: int) -> None:
        """``nstep`` physics steps of ``control`` in one ``mujoco.rollout``, sensors into ``sensordata``.

        Leaves ``data`` in the final state, as ``nstep`` ``mj_step`` calls would; checks nothing
        (``check``). MuJoCo releases the GIL meanwhile, so robots may roll on threads of their own.
        """
        mujoco.mj_getState(self.model, self.data, self._state, STEP_STATE)
        self._warmstart[0] = self.data.qacc_warmstart
        self._rollout.rollout(
            [self.model], [self.data], self._state[None], self.control[:, :nstep],
            initial_warmstart=self._warmstart,
            state=None if self._recorded is None else self._recorded[:, :nstep],
            sensordata=self.sensordata[:, :nstep], skip_checks=True, nstep=nstep,
        )  # fmt: skip

    def samples_of(self, raw: np.ndarray, samples: np.ndarray, noise: np.ndarray | None) -> np.ndarray:
        """The sensors' post-processing of ``k`` robots with this config (``robotino_env.epoch``):
        ``raw`` (k, nstep, 19) sensordata, ``samples`` (k, n_samples + 1, 16) filled in place,
        ``noise`` (k, n, 15) or None. Returns the new samples (k, n, 16)."""
        return epoch_samples(raw, samples, self._n_substeps, noise=noise, **self._sensor_kwargs)

    def simulate_sample(self, control: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Advance one 10 Hz sample (``n_substeps`` physics steps) with the given wheel set-points.

        :param control: (n_substeps, 3) wheel set-points in rad/s, one row per physics step, before
            the servo's shortfall (``Drive.servo_setpoint``: axle friction, speed shortfall; applied
            here, as in an epoch).
        :return: the sample (16,) in observation order, and the wheel speeds (rad/s) after each
            physics step, (n_substeps, 3), for odometry.
        """
        n = self._n_substeps
        control = np.asarray(control, dtype=np.float64)
        if control.shape != (n, self.model.nu):
            raise ValueError(f"control must have shape ({n}, {self.model.nu}), got {control.shape}")
        self.control[0, :n] = self.config.drive.servo_setpoint(control) if self._shortfall else control
        sample = self.simulate(n, rng)[0].copy()
        self.samples[-1] = sample
        return sample, self.sensordata[0, :n, 16:19].copy()

    # ------------------------------------------------------------------ refusing diverged states
    def check(self, nstep: int) -> None:
        """Raise SimulationError if MuJoCo warned during the rollout or the state is not physical.

        ``mujoco.rollout`` clears the warning counters when it starts and stops stepping at the
        first warning; MuJoCo has by then reset a diverged state to the model's origin. A state
        can also leave the box without a warning (a huge velocity tunnels through a wall). Once
        refused, every epoch is refused until ``place``.
        """
        if self._views[0] is not self.data:  # views into mjData, made once: reading them is cheap
            d = self.data
            self._views = (d, d.warning.number, d.qpos, d.qvel)
        _, warnings, q, v = self._views
        hx, hy, hz = self._box_limits
        # a NaN fails every comparison; a non-finite qpos needs a non-finite qvel (or a warning)
        if (not np.count_nonzero(warnings) and abs(q[0]) < hx and abs(q[1]) < hy and abs(q[2]) < hz
                and math.isfinite(np.dot(v, v))):  # fmt: skip
            return
        msg, todo = self._refusal(nstep)
        self.error = msg
        raise SimulationError(f"{msg}. What to do: call reset(); {todo}")

    def _refusal(self, nstep: int) -> tuple[str, str]:
        """What went wrong in the last ``nstep`` steps, and what to do about it."""
        q, timestep = self.data.qpos, self.model.opt.timestep
        hx, hy, hz = self.config.box_limits
        t0 = float(self._state[0])
        where = f"epoch {self.epoch} after reset" if self.epoch else "reset's settling sample"
        when = f"{where}, simulated time {t0:.3f}-{t0 + nstep * timestep:.3f} s"
        raised = [i for i, w in enumerate(self.data.warning) if w.number]
        if raised:
            names = ", ".join(
                f"{mujoco.mjtWarning(i).name} ({mujoco.mju_warningText(i, int(self.data.warning[i].lastinfo))})"
                for i in raised
            )
            full = {mujoco.mjtWarning.mjWARN_CONTACTFULL, mujoco.mjtWarning.mjWARN_CNSTRFULL}
            todo = (
                "increase <size memory=...> in the scene" if all(i in full for i in raised) else
                f"use a smaller timestep (this env: {timestep:g} s; allowed up to {TIMESTEP_MAX:g} s) "
                f"and do not set huge or non-finite values in data.qpos / data.qvel"
            )  # fmt: skip
            return f"MuJoCo warned during {when}: {names}. MuJoCo resets such a state to the origin, so it is refused", todo
        todo = (f"use a smaller timestep (this env: {timestep:g} s) and do not set huge or "
                f"non-finite values in data.qpos / data.qvel")  # fmt: skip
        msg = (f"the state after {when} is not physical: position {np.round(q[:3], 4).tolist()} m "
               f"(the robot must stay inside the {2 * hx:g} x {2 * hy:g} m box, |z| < {hz:g} m), "
               f"finite: {bool(np.isfinite(q).all() and np.isfinite(self.data.qvel).all())}")  # fmt: skip
        return msg, todo

    # ------------------------------------------------------------------ state
    def get_state(self, rng: np.random.Generator, rng_seed: int | None) -> RobotinoBoxState:
        """A copy of everything the next epoch depends on, with the noise generator ``rng``."""
        physics = np.empty(mujoco.mj_stateSize(self.model, COPY_STATE))
        mujoco.mj_getState(self.model, self.data, physics, COPY_STATE)
        return RobotinoBoxState(
            physics=physics, samples=self.samples.copy(), setpoint=self.setpoint.copy(),
            rng=copy.deepcopy(rng.bit_generator.state), rng_seed=rng_seed, epoch=self.epoch, config=self.config,
        )  # fmt: skip

    def set_state(self, state: RobotinoBoxState) -> np.random.Generator:
        """Continue from ``state``; returns its noise generator. ValueError naming the settings that differ."""
        if not isinstance(state, RobotinoBoxState):
            raise TypeError(f"set_state takes a RobotinoBoxState from get_state(), got {type(state).__name__}")
        theirs = state.config
        if not isinstance(theirs, BoxConfig):
            raise ValueError(f"the state's config is not a BoxConfig, got {type(theirs).__name__}")
        differ = theirs.differences(self.config)
        if differ:
            detail = "; ".join(f"{k}: {a!r} in the state, {b!r} here" for k, (a, b) in sorted(differ.items()))
            raise ValueError(f"the state belongs to an env with other settings ({detail})")
        if state.physics.shape != (mujoco.mj_stateSize(self.model, COPY_STATE),):
            raise ValueError(f"the state's physics has shape {state.physics.shape}, this model's "
                             f"({mujoco.mj_stateSize(self.model, COPY_STATE)},)")  # fmt: skip
        bit_generator = getattr(np.random, state.rng["bit_generator"])()
        bit_generator.state = copy.deepcopy(state.rng)
        mujoco.mj_setState(self.model, self.data, state.physics, COPY_STATE)
        mujoco.mj_forward(self.model, self.data)  # positions of bodies and sensors, for render and info
        self.samples[:] = state.samples
        self.setpoint[:] = state.setpoint
        self.epoch, self.error = state.epoch, None
        return np.random.Generator(bit_generator)

    # ------------------------------------------------------------------ recording (drive measurements)
    def record_physics_states(self, on: bool = True) -> None:
        """Keep the full physics state of every physics step of each following epoch (or stop)."""
        size = mujoco.mj_stateSize(self.model, STEP_STATE)
        self._recorded = np.zeros((1, self.config.frame_skip, size)) if on else None

    @property
    def recording(self) -> bool:
        return self._recorded is not None

    @property
    def physics_states(self) -> np.ndarray | None:
        """The last epoch's physics states, (frame_skip, state size), while recording; else None."""
        return None if self._recorded is None else self._recorded[0]
