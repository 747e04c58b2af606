"""RobotinoBox-v1 (and v0): a Festo Robotino in a rectangular box (Maye & Engel's collision-avoidance task)."""

from __future__ import annotations

import copy
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import EzPickle
from mujoco import rollout

from robotino_env._checks import as_number, check_real
from robotino_env.assets_path import asset_path
from robotino_env.drive import DRIVE_BOUNDS, INTEGRATORS, Drive, get_drive, ramp_share
from robotino_env.epoch import epoch_samples
from robotino_env.robot import (  # noqa: F401 (the old names stay importable from here)
    ACTION_DIRECTIONS,
    ACTION_NAMES,
    CHANNEL_NAMES,
    G0,
    GEAR,
    ROBOT_RADIUS,
    WHEEL_ANGLES_DEG,
    WHEEL_DISTANCE,
    WHEEL_RADIUS,
    epoch_observation,
    utility,
    utility_terms,
    wheel_speeds,
)
from robotino_env.robot import OBS_HIGH as _OBS_HIGH
from robotino_env.robot import OBS_LOW as _OBS_LOW
from robotino_env.sensors import ir_voltage, motor_current  # noqa: F401 (importable from here, as before)

WALL_THICKNESS = 0.05
WALL_HEIGHT = 0.25

_STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
_STATE_SPEC_COPY = mujoco.mjtState.mjSTATE_INTEGRATION  # get_state: FULLPHYSICS plus warm start, controls, ...
_N_SENSORDATA = 19  # the 16 channels' raw values, then the three wheel speeds (actuatorvel)


#: Largest physics timestep the env accepts, in s. Measured on RobotinoBox-v0 (MuJoCo 4.0.1,
#: timesteps 0.1 / n, ``python -m benchmarks.drive --timestep-bound``): the drive (10 epochs each way
#: on a free floor: travel within 3 % of 0.75 m, drift under 2 cm, yaw under 1 deg), a wall push
#: (stall, bumper, position) and 2,000 random epochs (no warning, inside the box, upright) hold up
#: to 12.5 ms; at 14.3 ms the drive drifts 2.7 cm and turns 2.5 deg; at 0.1 s the robot sinks into
#: the floor, drives backwards and leaves the box. 10 ms keeps a margin below 12.5 ms. v1, measured
#: the same way, passes every check up to 33 ms (travel within 1 % of 1 ms, no drift or turn, the
#: stall current 1.5 % up) and fails at 0.1 s (refused after 65 random epochs); the bound stays at
#: 10 ms for both: v0 needs it, and v1's utility terms converge only below it (10 ms: motor_inc
#: 5.7 % off 1 ms; model README).
TIMESTEP_MAX = 0.01
_TIMESTEP_WHY = (
    " (measured: v0's drive, wall pushes and 2,000 random epochs stay sane up to 12.5 ms, not at 14.3 ms;"
    " with 1 / (sample_rate * timestep) a whole number: 0.01, 0.005 (default), 0.0025, 0.002, 0.001, ...)"
)


#: Smallest physics timestep the env accepts, in s: 0.1 ms, ten times finer than the 1 ms that the
#: convergence checks of v0 and v1 take as their reference (model README).
TIMESTEP_MIN = 1e-4
#: Most physics steps in one epoch (epoch_duration / timestep). The default is 100 (0.5 s at 5 ms).
MAX_STEPS_PER_EPOCH = 100_000
# bytes a physics step takes in an epoch's buffers: controls (3) and sensordata (19) in float64
_BYTES_PER_STEP = 8 * (3 + _N_SENSORDATA)


class SimulationError(RuntimeError):
    """MuJoCo reported a warning, or the state left the physical range, during an epoch.

    The env refuses to return such a state (MuJoCo resets a diverged simulation to the model's origin,
    which would look like a teleported robot); call ``reset()`` before the next ``step``.
    """


@dataclass
class RobotinoBoxState:
    """All that a RobotinoBoxEnv needs to go on bit for bit: what ``get_state`` returns and ``set_state`` takes.

    Plain data (numpy arrays, a dict, ints), so it pickles; ``config`` is what the two envs must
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
    config: dict


def check_display() -> None:
    """Raise RuntimeError where MuJoCo's viewer cannot open a window.

    The viewer initialises GLFW, which on a machine without a display ends the whole process
    ("could not initialize GLFW", no Python exception); so ``render_mode="human"`` is refused
    before any GLFW call, on Linux and the BSDs when neither ``DISPLAY`` nor ``WAYLAND_DISPLAY``
    is set. macOS and Windows always have one.
    """
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")) and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise RuntimeError(
            'render_mode="human" needs a display, and this machine has none (DISPLAY and WAYLAND_DISPLAY are '
            "not set): MuJoCo's viewer would end the process. Use render_mode=\"rgb_array\" for frames (headless: "
            "set MUJOCO_GL=egl, or MUJOCO_GL=osmesa), or run where a display is (for example under xvfb-run)."
        )


class RobotinoBoxEnv(gym.Env, EzPickle):
    r"""A Festo Robotino with three omniwheels in a rectangular wooden box.

    ## Description
    The simulated counterpart of the experiments of Maye & Engel, "Context-dependent dynamic
    weighting of information from multiple sensory modalities": the robot moves forward, backward,
    left or right for 0.5 s epochs and is rewarded with the paper's utility, which punishes
    collisions, motor current, current increments and changes of acceleration. It has no action
    that turns it: its orientation changes only when it pushes against a wall off its centre line,
    through the contact physics of MuJoCo.

    The MJCF model is ``assets/robotino/scene.xml`` (robot in ``robotino.xml``); its README gives the
    sources and the measured drive figures. Each omniwheel is a sphere on a ball joint, driven by a
    velocity servo about the hull-fixed axle (site transmission), so the free rotation about the
    drive direction plays the passive rollers.

    The drive (``drive="v1"``, the default; ``robotino_env.drive``) has the shape of the real one
    (RobotinoView manual: set-points flattened over time by an acceleration factor, then a velocity
    controller per motor), but not its identified constants: a new set-point reaches each wheel's
    servo along a 0.3 s smoothstep from the last one, the servo is proportional only (kv
    0.5 N m s/rad, torque limit 0.8 N m) under MuJoCo's Euler integrator, and a motor draws a
    no-load current that grows with its speed. The ramp's length and the gain were **chosen** so that
    the figures converge in the timestep (no overshoot, the heading holds on an open floor: 0.5 deg
    over 400 random epochs, every figure within 3 % of 1 ms at the default 5 ms), not identified on a
    robot; the ramp has a fixed length, so a reversal (twice the set-point change of a start)
    accelerates twice as hard as a start. ``drive="v0"`` is the first release's drive (set-points at
    once, ``implicitfast``, constant 0.25 A), which overshoots by 36-50 % at 5 ms.

    Pushing a wall (v1, ``python -m benchmarks.drive --equilibria``, model README): the robot stalls
    and its heading settles where the wheel torques' force and moment balance against the wall's
    normal force and its **static** friction (inside the friction cone, so the angle does not change
    with the wall friction from 0.5 to 1.0). The torques are set by the P servo, tau = kv (set-point
    - wheel speed), clipped at the torque limit, so the angle depends on the speed: a sideways push
    settles at 9.7 deg at 0.10 m/s, 15.7 at 0.12, 18.7 at 0.13, 21.5 at 0.15 (the default; wheel 1 is
    not saturated there: 0.752 of 0.8 N m), 21.0 at 0.20 m/s (all three saturated), and 10.2 deg
    with a 1.2 N m limit. A firmware PID's integral term would saturate every stalled wheel at any
    speed; this model has none. The stalled wheels creep at 0.16-0.37 rad/s (MuJoCo's soft
    contacts). A forward push from 10-30 deg squares up to 0 deg; a 45 deg push into a corner stays
    at 45 deg.

    ## Action Space
    ``Discrete(4)``: a body-velocity set-point of ``speed`` (0.15 m/s) held for the whole epoch.

    | Num | Action   | Direction (robot frame) |
    |-----|----------|-------------------------|
    | 0   | forward  | +x                      |
    | 1   | backward | -x                      |
    | 2   | left     | +y                      |
    | 3   | right    | -y                      |

    ## Observation Space
    ``Box(16,)`` of float32, one value per channel per epoch, from 10 Hz samples inside the epoch
    (each sample the mean over its 100 ms of physics steps). Names in ``channel_names``.

    | Idx  | Name              | Unit   | Range       | Per-epoch value                      | MJCF sensor |
    |------|-------------------|--------|-------------|--------------------------------------|-------------|
    | 0    | bumper            | 0/1    | [0, 1]      | pressed at the last 10 Hz sample     | touch ``bumper`` |
    | 1-3  | M1, M2, M3        | A      | [0, 2]      | mean motor current                   | actuatorfrc ``M{i}_torque`` |
    | 4-6  | accel_x/y/z       | m/s^2  | [-30, 30]   | mean, body frame, gravity in z       | accelerometer ``accel`` |
    | 7-15 | IR1 ... IR9       | V      | [0, 3.5]    | mean Sharp IR voltage                | rangefinder ``IR{i}`` |

    IR1 points straight ahead, then every 40 degrees counter-clockwise (IR3 at 80 deg left, IR7 at
    240 deg, i.e. 120 deg right). Motor current: ``I = I0 + c |omega| + |tau| / (16 k_t)`` with tau
    the wheel torque and omega the wheel speed (v1: I0 = 0.02 A, c = 0.075 A s/rad; v0: I0 = 0.25 A,
    c = 0). The speed term (0.244 of the 0.292 A of a wheel driving freely) is a reading only: a
    no-load-current model that no force in the simulation corresponds to (the joint damping is
    separate), **chosen** so that an idle motor reads next to nothing. IR: the API2 voltage table between 4 and 41 cm, 3.03 V at 3 cm and below (WEBOTS),
    0.3 V beyond 41 cm. Noise (``sensor_noise=True``) is Gaussian per 10 Hz sample.

    ## Rewards
    The paper's utility (Methods A), u in [-3.8, 0]:
    ``u = -bumper - sum_m 0.2 motor_avg - sum_m 0.2 motor_inc - 0.2 max_xyz |d_accel|``;
    ``motor_inc`` is each motor's largest rise between consecutive 10 Hz samples (the first compared
    with the last of the previous epoch), ``d_accel`` each axis's largest change, both clipped to
    [0, 2]. ``info["utility_terms"]`` holds the four weighted terms, which sum to the reward.

    **Deviation, measured**: ``d_accel`` is in g (``utility_accel_unit="g"``), not in m/s^2 as
    ENVIRONMENT.md chose. The paper's range [-2, 2] is the full scale of a +-2 g accelerometer; in
    m/s^2 every reversal (about 3 m/s^2 inside 100 ms at the servos' torque limit) saturates the term,
    a direction change then costs about -0.94 against -1.6 for an epoch on the wall, the best plan's
    execution probability near a wall falls to about 0.4, and the eSMC does not learn to avoid the
    walls. Measured with the correlation controller, seeds 0 and 1, epochs 2,400-3,600 of 3,600:
    collision rate 0.136 / 0.146 in m/s^2 (a uniformly random policy: 0.148) against 0.068 / 0.073
    in g (first 600 epochs: 0.170 / 0.147). ``utility_accel_unit="m/s^2"`` restores the spec's unit.
    These figures are v0's. Under v1's ramp a reversal changes the acceleration by at most about
    1.5 m/s^2 between samples, so m/s^2 no longer saturates the term; measured again on v1 (same
    controller and protocol, seeds 0-2): collision rate in epochs 2,400-3,600 0.021 / 0.036 / 0.090
    (mean 0.049) in g against 0.074 / 0.069 / 0.059 (mean 0.067) in m/s^2 (first 600 epochs:
    0.160 / 0.147 / 0.100 against 0.143 / 0.132 / 0.152). g is lower in 2 of 3 seeds and on the
    mean, not in every seed; v1 keeps g, so that v0 and v1 rewards share their unit.

    ## Starting State
    ``reset(options={"pose": (x, y, yaw)})`` places the robot (m, m, rad; the box centre is the
    origin, x along the long side); without a pose, a uniformly random pose with the bumper at least
    ``start_clearance`` from every wall, drawn from ``self.np_random``.

    ## Episode End
    Never terminates; registered with ``max_episode_steps=9600`` (the paper's 80 minutes).

    ## Arguments
    Every argument is checked when the env is made: a wrong type raises ``TypeError`` (bools are not
    numbers, nor are strings; numbers are not bools), a value out of its range ``ValueError`` (infinity
    and NaN included), each saying what is allowed. Numbers may be Python or numpy scalars; a numpy
    scalar means the number it prints (``np.float32(0.005)`` is the timestep 0.005, not the
    0.004999999888 of its binary value), and the env stores Python floats.

    - ``arena_size=(1.5, 0.9)``: interior length (x) and width (y) in m, positive and finite, with room
      for the robot and ``start_clearance``. **Choice**: the paper gives no size; both end walls must
      be within IR range (0.41 m) across the short side.
    - ``speed=0.15``: set-point in m/s (AUTHORS: 150 mm/s); > 0 and at most what the servos'
      ``ctrlrange`` (+-10 rad/s) can command: 0.4 m/s (sideways, the rear wheel turns fastest).
    - ``epoch_duration=0.5``, ``sample_rate=10.0``: seconds per epoch, samples per second; positive,
      with a whole number of samples per epoch, and at most ``MAX_STEPS_PER_EPOCH`` (100,000) physics
      steps an epoch: the env plans and records an epoch in buffers of 176 bytes a physics step
      (18 MB at the bound; ``record_physics_states`` adds 280 bytes a step).
    - ``surface=None``: the floor of ``drive="v2"`` (the identified drive, not registered as an env
      version: model README), one of "gray", "green" (carpets), "brown", "table"; None: brown
      (``robotino_env.drive.V2_DEFAULT_SURFACE``, the reason there). Each is the wheel friction
      fitted on a real Robotino's recordings on that floor.
    - ``drive="v1"``: the drive preset, "v2", "v1" or "v0", or a ``robotino_env.drive.Drive``;
      ``ramp_time`` (s; with the drive's dead time at most ``epoch_duration``: each epoch's ramp
      starts from the set-point the last one ramped to) and ``torque_limit`` (N m at the wheel, in (0, 2]: above the wheels'
      traction limit of 1.44 N m more torque only spins them) override its values.
    - ``timestep`` (None: the drive's, 5 ms): physics step in s, in (0, 0.01] (``TIMESTEP_MAX``) with
      ``1 / (sample_rate * timestep)`` a whole number. v1's 5 ms is the convergence rule's result:
      the largest whole divisor of a 100 ms sample at which the drive figures, the mean utility and
      each utility term agree with 1 ms within 3 % (10 ms: motor_inc 5.7 % off; model README). v0's
      5 ms was chosen because its wall-push and 10,000-epoch checks matched 2 ms. **Measured
      range** (``python -m benchmarks.drive --timestep-bound``, model README): on v0 the drive
      (travel within 3 % of 0.75 m, drift under 2 cm, yaw under 1 deg), a wall push and 2,000 random
      epochs stay sane up to 12.5 ms; at 14.3 ms the drive drifts 2.7 cm and turns 2.5 deg, at
      33 ms it travels only 0.60-0.66 m and drifts 8 cm, at 0.1 s the robot sinks into the floor and
      drives backwards. v1 passes the same checks up to 33 ms and fails at 0.1 s. 10 ms leaves a
      margin for v0 and keeps v1's utility terms near convergence. The lower bound is 0.1 ms
      (``TIMESTEP_MIN``), ten times finer than the 1 ms reference of the convergence checks.
    - ``sensor_noise=True`` (a bool); ``ir_noise=0.10`` (relative sigma, WEBOTS; in [0, 1]),
      ``current_noise=0.02`` A (in [0, 2]), ``accel_noise=0.05`` m/s^2 (in [0, 30]) (**choice**).
    - ``current_offset`` (None: the drive's; v1 0.02 A, v0 0.25 A; in [0, 2]) and ``torque_constant``
      (None: 0.05 N m/A; > 0) (**choice**: free driving reads about 0.28-0.29 A, a stall about 1.0 A
      (v1) or 1.25 A (v0); the AUTHORS' current levels sit at 0.33 and 0.67 A).
    - ``bumper_threshold=1.0`` N (>= 0): mean contact force over a 100 ms sample that closes the switch
      (**choice**).
    - ``utility_accel_unit="g"``: the unit of ``d_accel`` in the utility, "g" or "m/s^2" (see Rewards).
    - ``start_clearance=0.05`` m (>= 0; **choice**), ``render_mode`` (None, "human", "rgb_array"),
      ``width``, ``height`` (whole pixels, from 1 to the scene's offscreen buffer, 640 x 480),
      ``xml_file`` (None, or the path of an existing scene with the same names).
      ``render_mode="human"`` needs a display: on Linux without ``DISPLAY`` or ``WAYLAND_DISPLAY``
      the constructor raises ``RuntimeError`` (use "rgb_array" with ``MUJOCO_GL=egl`` or
      ``osmesa``), because MuJoCo's viewer would end the process inside GLFW; so Gymnasium's
      ``check_env`` with its defaults fails there with that exception.
      **A custom scene** in which a wheel can leave the floor meets a limit of the explicit servo:
      in the air a wheel's inertia about its axle is 2.9e-4 kg m^2, and dt kv / I is 8.6 at 5 ms
      (3.4 at 2 ms), above Euler's stability bound of 2, so an airborne wheel oscillates between
      the torque limits (measured: +-6.6 rad/s at 5 ms, up to +-5 rad/s at 2 ms, steady at 1 ms,
      set-point 3.25 rad/s). On the floor the robot's mass stabilises it; in the bundled flat box no
      wheel ever lifted (model README).

    ``reset(options=...)`` takes None or a dict whose only key is ``"pose"``, three real numbers
    (x, y, yaw); another key (a typo such as ``"posee"``) or a pose of strings raises ``ValueError``.
    ``step`` before the first ``reset`` raises Gymnasium's ``ResetNeeded``, unwrapped too.

    ## State, copies and pickling
    ``env.unwrapped.get_state()`` returns a ``RobotinoBoxState``: MuJoCo's ``mjSTATE_INTEGRATION``
    state (the full physics state plus the constraint solver's warm start, controls and applied
    forces, which the next step starts from), the noise generator, the epoch count, the last 10 Hz
    sample (the "previous sample" of the next epoch's increments) and the set-points the next ramp
    starts from. ``set_state(state)`` continues from it bit for bit, in this env or another made with
    the same settings (``ValueError`` naming the settings that differ). The 9,600-epoch time limit's
    count is not in it: it lives in Gymnasium's ``TimeLimit`` wrapper. ``copy.deepcopy`` makes a true
    copy (a new env from the same arguments, given ``get_state()``; the wrappers' counters are
    copied with them), so a planner can copy the env to look ahead; ``pickle`` does the same. A
    copy has no renderer or viewer of its own until it renders.

    ## Refused states
    If MuJoCo warns during an epoch (a diverged simulation: ``mjWARN_BADQPOS``, ``BADQVEL``,
    ``BADQACC``; a full contact or constraint buffer: ``CONTACTFULL``, ``CNSTRFULL``), or the robot's
    state ends non-finite or outside the box, ``step`` (and ``reset``, for its settling sample)
    raises ``SimulationError`` (a ``RuntimeError``) naming the warning, the epoch and the simulated
    time, and what to do. MuJoCo resets a diverged state to the origin, so returning it would
    teleport the robot; every later ``step`` is refused until ``reset``. The check costs a few
    microseconds per epoch.

    ## Version History
    - v1: the real Robotino's drive: set-point ramp, Euler-integrated servo, speed-dependent no-load
      current; converged in its timestep. ``d_accel`` stays in g (measured again, see Rewards).
    - v0: first release (``gym.make("RobotinoBox-v0")`` still gives its published numbers). Later,
      without a change of its numbers: arguments, reset options and diverged states are refused
      (``SimulationError``).
    - Both, later, without a change of their numbers (issue 22): numpy scalars mean what they print,
      the timestep has a lower bound and an epoch a size bound, ``ramp_time`` and ``torque_limit``
      upper bounds, poses of strings and steps before reset are refused, "human" rendering without
      a display raises, and ``get_state`` / ``set_state`` / ``deepcopy`` / pickle continue an episode.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 2}

    def __init__(
        self,
        arena_size: Sequence[float] = (1.5, 0.9),
        speed: float = 0.15,
        epoch_duration: float = 0.5,
        sample_rate: float = 10.0,
        timestep: float | None = None,
        sensor_noise: bool = True,
        ir_noise: float = 0.10,
        current_noise: float = 0.02,
        accel_noise: float = 0.05,
        current_offset: float | None = None,
        torque_constant: float | None = None,
        bumper_threshold: float = 1.0,
        start_clearance: float = 0.05,
        utility_accel_unit: str = "g",
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        xml_file: str | Path | None = None,
        drive: str | Drive = "v1",
        ramp_time: float | None = None,
        torque_limit: float | None = None,
        surface: str | None = None,
    ) -> None:
        EzPickle.__init__(
            self, arena_size, speed, epoch_duration, sample_rate, timestep, sensor_noise, ir_noise,
            current_noise, accel_noise, current_offset, torque_constant, bumper_threshold,
            start_clearance, utility_accel_unit, render_mode, width, height, xml_file, drive, ramp_time,
            torque_limit, surface,
        )  # fmt: skip
        # the overrides are checked under their own names before they reach the Drive
        overrides = {"timestep": timestep, "current_offset": current_offset, "torque_constant": torque_constant,
                     "ramp_time": ramp_time, "torque_limit": torque_limit}
        bounds = {**DRIVE_BOUNDS, "timestep": (TIMESTEP_MIN, TIMESTEP_MAX, "s", False, _TIMESTEP_WHY)}
        for name, value in overrides.items():
            if value is not None:
                overrides[name] = check_real(name, value, *bounds[name])
        self.surface = surface
        self.drive = get_drive(drive, surface).with_overrides(**overrides)
        timestep, current_offset, torque_constant = (
            self.drive.timestep, self.drive.current_offset, self.drive.torque_constant
        )
        length, width_y = self._check_arena(arena_size)
        speed = check_real("speed", speed, 0.0, math.inf, "m/s", low_open=True)
        epoch_duration = check_real("epoch_duration", epoch_duration, 0.0, math.inf, "s", low_open=True)
        sample_rate = check_real("sample_rate", sample_rate, 0.0, math.inf, "Hz", low_open=True)
        timestep = check_real("timestep", timestep, *bounds["timestep"])  # a custom Drive's own timestep too
        if not isinstance(sensor_noise, (bool, np.bool_)):
            raise TypeError(
                f"sensor_noise must be True or False, got {sensor_noise!r} of type {type(sensor_noise).__name__}"
            )
        ir_noise = check_real("ir_noise", ir_noise, 0.0, 1.0, "(relative sigma of the reading)")
        current_noise = check_real("current_noise", current_noise, 0.0, 2.0, "A")
        accel_noise = check_real("accel_noise", accel_noise, 0.0, 30.0, "m/s^2")
        bumper_threshold = check_real("bumper_threshold", bumper_threshold, 0.0, math.inf, "N")
        start_clearance = check_real("start_clearance", start_clearance, 0.0, math.inf, "m")
        if not isinstance(utility_accel_unit, str):
            raise TypeError(f'utility_accel_unit must be the string "g" or "m/s^2", got {utility_accel_unit!r}')
        if utility_accel_unit not in ("g", "m/s^2"):
            raise ValueError(f'utility_accel_unit must be "g" or "m/s^2", got {utility_accel_unit!r}')
        if render_mode is not None and not isinstance(render_mode, str):
            raise TypeError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        if render_mode == "human":
            check_display()
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
                raise TypeError(
                    f"{name} must be a whole number of pixels >= 1, got {value!r} of type {type(value).__name__}"
                )
            if value < 1:
                raise ValueError(f"{name} must be a whole number of pixels >= 1, got {value!r}")
        if xml_file is not None:
            if not isinstance(xml_file, (str, os.PathLike)):
                raise TypeError(
                    f"xml_file must be None or a path (str or os.PathLike) to an MJCF scene, got {xml_file!r}"
                )
            if not Path(xml_file).is_file():
                raise FileNotFoundError(
                    f"xml_file {str(xml_file)!r} is not a file; pass None for the bundled scene or the path of "
                    f"an MJCF scene with the same names as assets/robotino/scene.xml"
                )
        n_samples = epoch_duration * sample_rate
        n_sub = 1.0 / (sample_rate * timestep)
        if abs(n_samples - round(n_samples)) > 1e-9 or round(n_samples) < 1:
            raise ValueError(
                f"epoch_duration * sample_rate must be a whole number of samples, got {n_samples:g}"
            )
        if abs(n_sub - round(n_sub)) > 1e-6 or round(n_sub) < 1:
            raise ValueError(
                f"1 / (sample_rate * timestep) must be a whole number of physics steps, got {n_sub:g}"
            )
        steps = round(n_samples) * round(n_sub)
        if steps > MAX_STEPS_PER_EPOCH:
            raise ValueError(
                f"epoch_duration / timestep must be at most {MAX_STEPS_PER_EPOCH:,} physics steps an epoch, got "
                f"{steps:,} ({epoch_duration:g} s / {timestep:g} s): the env plans and records each epoch in buffers "
                f"of {_BYTES_PER_STEP} bytes a step ({MAX_STEPS_PER_EPOCH * _BYTES_PER_STEP / 1e6:.0f} MB at the bound)"
            )
        if self.drive.dead_time + self.drive.ramp_time > epoch_duration:
            raise ValueError(
                f"ramp_time must be at most epoch_duration ({epoch_duration:g} s) less the drive's dead time "
                f"({self.drive.dead_time:g} s), got {self.drive.ramp_time:g} s: each epoch's ramp starts from the "
                f"set-point the last epoch ramped to, so a longer ramp would jump at every epoch"
            )
        if length / 2 - ROBOT_RADIUS - start_clearance <= 0 or width_y / 2 - ROBOT_RADIUS - start_clearance <= 0:
            raise ValueError(
                f"arena_size {tuple(arena_size)} leaves no room for the robot (diameter "
                f"{2 * ROBOT_RADIUS} m) with start_clearance {start_clearance} m"
            )

        self.arena_size = (length, width_y)
        self.speed = speed
        self.sensor_noise = bool(sensor_noise)
        self.ir_noise = ir_noise
        self.current_noise = current_noise
        self.accel_noise = accel_noise
        self.current_offset = current_offset
        self.torque_constant = torque_constant
        self.bumper_threshold = bumper_threshold
        self.start_clearance = start_clearance
        self.utility_accel_unit = utility_accel_unit
        self._accel_unit = G0 if utility_accel_unit == "g" else 1.0
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.n_samples = int(round(n_samples))
        self.n_substeps = int(round(n_sub))  # physics steps per 10 Hz sample
        self.frame_skip = self.n_samples * self.n_substeps  # physics steps per epoch

        self.xml_file = str(xml_file) if xml_file is not None else str(asset_path("robotino", "scene.xml"))
        self.model = self._build_model(self.xml_file, length, width_y)
        self.model.opt.timestep = timestep
        self._apply_drive()
        self.data = mujoco.MjData(self.model)
        self.channel_names = CHANNEL_NAMES
        self.action_names = ACTION_NAMES

        self.action_space = spaces.Discrete(4)
        self.observation_space = spaces.Box(_OBS_LOW, _OBS_HIGH, dtype=np.float32)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}

        # Wheel-speed set-points of the four actions, and the open-loop control of one epoch.
        self._action_ctrl = np.stack([wheel_speeds(self.speed * d) for d in ACTION_DIRECTIONS])
        self._control = np.zeros((1, self.frame_skip, self.model.nu))
        self._state = np.zeros(mujoco.mj_stateSize(self.model, _STATE_SPEC))
        self._sensordata = np.zeros((1, self.frame_skip, self.model.nsensordata))
        self._ramp = self._ramp_profile()
        # (1, frame_skip, state size) to receive every physics step's state (drive measurements,
        # benchmarks/drive.py); None in normal use, where only the sensors are needed
        self._record_state: np.ndarray | None = None
        self._setpoint = np.zeros(self.model.nu)  # the wheel set-points the last epoch ended on
        self._warmstart = np.zeros((1, self.model.nv))
        self._check_sensor_layout()
        self._check_model_limits()
        # 10 Hz samples in observation order; row 0 is the last sample of the previous epoch
        self._samples = np.zeros((self.n_samples + 1, 16))
        self._noise_sigma = np.array([self.current_noise] * 3 + [self.accel_noise] * 3)
        self._rollout = rollout.Rollout(nthread=0)  # no thread pool: one env, one core
        self._renderer: mujoco.Renderer | None = None
        self._viewer = None
        self._epoch = 0  # epochs since reset, for SimulationError
        self._sim_error: str | None = None  # set when a step was refused, until reset
        self._needs_reset = True  # until the first reset: step() raises ResetNeeded
        # the robot's centre must stay inside the walls and below their top
        self._box_limits = (length / 2, width_y / 2, WALL_HEIGHT)
        self._views: tuple = (None,)

    # ------------------------------------------------------------------ set-up helpers
    @staticmethod
    def _check_arena(arena_size: Sequence[float]) -> tuple[float, float]:
        allowed = "a pair (length_x, width_y) of positive finite numbers in metres"
        if isinstance(arena_size, (str, bytes)) or not hasattr(arena_size, "__iter__"):
            raise TypeError(f"arena_size must be {allowed}, got {arena_size!r}")
        values = tuple(arena_size)
        if len(values) != 2:
            raise ValueError(f"arena_size must be {allowed}, got {arena_size!r} ({len(values)} values)")
        numbers = [as_number(v) for v in values]
        if None in numbers:
            raise TypeError(f"arena_size must be {allowed} (bools are not numbers, nor are strings), got {arena_size!r}")
        length, width_y = numbers
        if not (math.isfinite(length) and math.isfinite(width_y) and length > 0 and width_y > 0):
            raise ValueError(f"arena_size must be {allowed}, got {arena_size!r}")
        return length, width_y

    @staticmethod
    def _build_model(xml_file: str, length: float, width_y: float) -> mujoco.MjModel:
        """Compile the scene with the walls moved to the requested interior size."""
        spec = mujoco.MjSpec.from_file(xml_file)
        t, h = WALL_THICKNESS / 2, WALL_HEIGHT / 2
        walls = {
            "wall_px": ([length / 2 + t, 0, h], [t, width_y / 2 + 2 * t, h]),
            "wall_nx": ([-length / 2 - t, 0, h], [t, width_y / 2 + 2 * t, h]),
            "wall_py": ([0, width_y / 2 + t, h], [length / 2 + 2 * t, t, h]),
            "wall_ny": ([0, -width_y / 2 - t, h], [length / 2 + 2 * t, t, h]),
        }
        for name, (pos, size) in walls.items():
            geom = spec.geom(name)
            geom.pos, geom.size = pos, size
        floor = spec.geom("floor")
        floor.size = [length / 2 + 0.5, width_y / 2 + 0.5, 0.05]
        return spec.compile()

    def _check_sensor_layout(self) -> None:
        """The step reads sensordata by position: it must be in observation order."""
        names = ["bumper", "M1_torque", "M2_torque", "M3_torque", "accel"] + [f"IR{i}" for i in range(1, 10)]
        names += ["M1_speed", "M2_speed", "M3_speed"]
        dims = [1, 1, 1, 1, 3] + [1] * 9 + [1] * 3
        adr = 0
        for name, dim in zip(names, dims):
            sensor = self.model.sensor(name)
            if int(sensor.adr[0]) != adr or int(sensor.dim[0]) != dim:
                raise ValueError(
                    f"{self.xml_file}: sensors must be declared in the order {names} "
                    f"(sensor {name!r} found at sensordata[{int(sensor.adr[0])}], expected {adr})"
                )
            adr += dim
        if self.model.nsensordata != _N_SENSORDATA:
            raise ValueError(
                f"{self.xml_file}: expected {_N_SENSORDATA} sensor values (16 channels and 3 wheel speeds), "
                f"the model has {self.model.nsensordata}"
            )

    def _apply_drive(self) -> None:
        """Set the integrator and the servos of ``self.drive``; v0's are the model XML's own."""
        drive, model = self.drive, self.model
        model.opt.integrator = INTEGRATORS[drive.integrator]
        model.actuator_gainprm[:, 0] = drive.servo_gain  # velocity servo: force = kv (ctrl - velocity)
        model.actuator_biasprm[:, 2] = -drive.servo_gain
        model.actuator_forcerange[:] = (-drive.torque_limit, drive.torque_limit)
        if drive.wheel_friction > 0.0:  # the floor's rolling resistance (v2); v0/v1 keep the XML's wheels
            for i in (1, 2, 3):
                adr = int(model.joint(f"wheel{i}").dofadr[0])
                model.dof_frictionloss[adr : adr + 3] = drive.wheel_friction
        if drive.rotor_inertia > 0.0:  # the motor's rotor, reflected through the gear (v2)
            for i in (1, 2, 3):
                adr = int(model.joint(f"wheel{i}").dofadr[0])
                model.dof_armature[adr : adr + 3] = drive.rotor_inertia * GEAR**2
        model.actuator_forcelimited[:] = 1

    def _ramp_profile(self) -> np.ndarray | None:
        """Share of the set-point change applied at each physics step of an epoch (None: at once).

        A smoothstep, s(x) = 3x^2 - 2x^3 with x = min(t / ramp_time, 1), where step k (0-based) runs
        with the value at its end, t = (k + 1) dt; it is part of the epoch's open-loop control
        sequence. Smooth rather than linear because the set-point's acceleration then starts at
        zero, and the current increments and acceleration changes converge in the timestep (the
        model README has the measurement).
        """
        if self.drive.dead_time > 0.0:  # v2: the set-point waits, then ramps (Drive.setpoint_shape)
            elapsed = np.arange(self.frame_skip, dtype=np.float64) * self.model.opt.timestep
            return self.drive.setpoint_shape(elapsed, self.model.opt.timestep)[:, None]
        if self.drive.ramp_time <= 0.0:
            return None
        return ramp_share(self.drive.ramp_time, self.model.opt.timestep, 1, self.frame_skip)[:, None]

    def _check_model_limits(self) -> None:
        """Refuse a speed the servos' ctrlrange would clip, and a render size the framebuffer lacks."""
        m = self.model
        limited = m.actuator_ctrllimited.astype(bool)
        if limited.any():
            need = np.abs(self._action_ctrl[:, limited]).max()
            have = np.abs(m.actuator_ctrlrange[limited]).max(axis=1).min()
            if need > have:
                raise ValueError(
                    f"speed must be at most {self.speed * have / need:.4g} m/s with this model, got {self.speed!r}: "
                    f"its wheel set-points ({need:.4g} rad/s) would exceed the actuators' ctrlrange (+-{have:g})"
                )
        for name, value, limit in (("width", self.width, m.vis.global_.offwidth),
                                   ("height", self.height, m.vis.global_.offheight)):  # fmt: skip
            if value > limit:
                raise ValueError(
                    f"{name} must be in 1..{limit} pixels (the scene's <visual><global off{name}>), got {value}"
                )

    def record_physics_states(self, on: bool = True) -> None:
        """Keep the full physics state of every physics step of each following epoch (or stop).

        For measurements of the drive (``benchmarks.drive``): after each ``step``,
        :attr:`physics_states` holds the epoch's states, one row per physics step, in MuJoCo's
        ``mjSTATE_FULLPHYSICS`` layout (time, qpos, qvel, ...). Off by default: it costs memory traffic.
        """
        size = mujoco.mj_stateSize(self.model, _STATE_SPEC)
        self._record_state = np.zeros((1, self.frame_skip, size)) if on else None

    @property
    def physics_states(self) -> np.ndarray | None:
        """The last epoch's physics states, (frame_skip, state size), while recording; else None."""
        return None if self._record_state is None else self._record_state[0]

    @property
    def dt(self) -> float:
        """Seconds of simulated time per env step (one epoch)."""
        return self.model.opt.timestep * self.frame_skip

    # ------------------------------------------------------------------ state, copies, pickling
    def _config(self) -> dict[str, Any]:
        """The settings a state belongs to: two envs that share them step alike from the same state."""
        return {
            "xml_file": self.xml_file, "arena_size": self.arena_size, "drive": self.drive, "speed": self.speed,
            "timestep": self.model.opt.timestep, "n_samples": self.n_samples, "n_substeps": self.n_substeps,
            "sensor_noise": self.sensor_noise, "ir_noise": self.ir_noise, "current_noise": self.current_noise,
            "accel_noise": self.accel_noise, "current_offset": self.current_offset,
            "torque_constant": self.torque_constant, "bumper_threshold": self.bumper_threshold,
            "utility_accel_unit": self.utility_accel_unit,
            "state_size": mujoco.mj_stateSize(self.model, _STATE_SPEC_COPY),
        }  # fmt: skip

    def _check_can_continue(self, what: str) -> None:
        if self._needs_reset:
            raise ResetNeeded(f"call reset() before {what}: this RobotinoBoxEnv has not been reset yet")
        if self._sim_error is not None:
            raise SimulationError(f"call reset() before {what}: an earlier step was refused ({self._sim_error})")

    def get_state(self) -> RobotinoBoxState:
        """A copy of everything the next ``step`` depends on, for ``set_state`` (here or in a like env).

        The full physics state with the solver's warm start, the noise generator, the epoch count,
        the last 10 Hz sample and the set-points the next ramp starts from: an env given this state
        continues bit for bit (tested on v0 and v1). The 9,600-epoch time limit is not in it: its
        step count lives in Gymnasium's ``TimeLimit`` wrapper (``copy.deepcopy`` of the wrapped env
        copies it). Raises ``ResetNeeded`` before the first reset and ``SimulationError`` after a
        refused step, where there is no state to continue from.
        """
        self._check_can_continue("get_state()")
        physics = np.empty(mujoco.mj_stateSize(self.model, _STATE_SPEC_COPY))
        mujoco.mj_getState(self.model, self.data, physics, _STATE_SPEC_COPY)
        return RobotinoBoxState(
            physics=physics, samples=self._samples.copy(), setpoint=self._setpoint.copy(),
            rng=copy.deepcopy(self.np_random.bit_generator.state), rng_seed=self._np_random_seed,
            epoch=self._epoch, config=self._config(),
        )  # fmt: skip

    def set_state(self, state: RobotinoBoxState) -> None:
        """Continue from ``state`` (from ``get_state`` of this env or of one made with the same settings).

        Raises ``TypeError`` for anything else and ``ValueError`` naming the settings that differ.
        """
        if not isinstance(state, RobotinoBoxState):
            raise TypeError(f"set_state takes a RobotinoBoxState from get_state(), got {type(state).__name__}")
        mine = self._config()
        differ = sorted(k for k in mine.keys() | state.config.keys() if mine.get(k) != state.config.get(k))
        if differ:
            detail = "; ".join(f"{k}: {state.config.get(k)!r} in the state, {mine.get(k)!r} here" for k in differ)
            raise ValueError(f"the state belongs to an env with other settings ({detail})")
        bit_generator = getattr(np.random, state.rng["bit_generator"])()
        bit_generator.state = copy.deepcopy(state.rng)
        self._np_random, self._np_random_seed = np.random.Generator(bit_generator), state.rng_seed
        mujoco.mj_setState(self.model, self.data, state.physics, _STATE_SPEC_COPY)
        mujoco.mj_forward(self.model, self.data)  # positions of bodies and sensors, for render and info
        self._samples[:] = state.samples
        self._setpoint[:] = state.setpoint
        self._epoch, self._sim_error, self._needs_reset = state.epoch, None, False

    def __getstate__(self) -> dict[str, Any]:
        """Pickling keeps the episode: the constructor's arguments and, once reset, ``get_state()``."""
        d = EzPickle.__getstate__(self)
        d["robotino_state"] = None if self._needs_reset or self._sim_error else self.get_state()
        d["robotino_refused"] = self._sim_error
        d["robotino_recording"] = self._record_state is not None
        return d

    def __setstate__(self, d: dict[str, Any]) -> None:
        EzPickle.__setstate__(self, d)  # a new env from the constructor's arguments
        if d.get("robotino_state") is not None:
            self.set_state(d["robotino_state"])
        if d.get("robotino_refused"):  # refused stays refused, until reset
            self._sim_error, self._needs_reset = d["robotino_refused"], False
        if d.get("robotino_recording"):
            self.record_physics_states()

    def __deepcopy__(self, memo: dict) -> "RobotinoBoxEnv":
        """A true copy: a new env with the same arguments, continuing from ``get_state()`` bit for bit
        (a planner may copy the env to look ahead). Renderers and viewers are not copied."""
        clone = type(self).__new__(type(self))
        clone.__setstate__(copy.deepcopy(self.__getstate__(), memo))
        return clone

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        pose = self._check_options(options)
        if pose is None:
            x, y, yaw = self._random_pose()
        else:
            x, y, yaw = self._check_pose(pose)
        self._sim_error, self._epoch, self._needs_reset = None, 0, False
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:3] = (x, y, 0.0)
        self.data.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        mujoco.mj_forward(self.model, self.data)
        # Settle on the wheels for one 100 ms sample at rest; it is the "previous sample" of epoch 1.
        self._control[:] = 0.0
        self._setpoint[:] = 0.0
        self._samples[:] = 0.0
        samples = self._simulate(self.n_substeps)
        self._samples[-1] = samples[-1]  # the "previous sample" of the first epoch
        return self._epoch_observation(samples), self._pose_info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = self._check_action(action)
        if self._needs_reset:
            raise ResetNeeded("call reset() before step(): this RobotinoBoxEnv has not been reset yet")
        self._epoch += 1
        target = self._action_ctrl[a]
        if self._ramp is None:
            self._control[:] = target
        else:  # the set-points move from the last epoch's to the new ones along the ramp (acceleration factor)
            np.multiply(self._ramp, target - self._setpoint, out=self._control[0])
            self._control[0] += self._setpoint
        if self.drive.axle_friction > 0.0:  # v2: the servo falls short by the axle friction over kv
            self._control[0] = self.drive.servo_setpoint(self._control[0])
        self._setpoint[:] = target
        samples = self._simulate(self.frame_skip)
        obs = self._epoch_observation(samples)
        terms = utility_terms(obs[0], self._samples[:, 1:4], self._samples[:, 4:7], self._accel_unit)
        reward = utility(terms)
        info = self._pose_info()
        info["utility_terms"] = terms
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), False, False, info

    # ------------------------------------------------------------------ the REST twin's access
    @property
    def last_sample(self) -> np.ndarray:
        """The latest 10 Hz sample (16 values in observation order, float64, noise included): the last
        of the last epoch, of reset's settling sample or of :meth:`simulate_sample`."""
        return self._samples[-1].copy()

    def simulate_sample(self, control: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance one 10 Hz sample (``n_substeps`` physics steps) with the given wheel set-points.

        For ``robotino_env.twin``, whose set-points change at any physics step: ``step`` is this with
        the epoch's ramp, five samples at a time (``tests/test_twin.py`` checks that both give the same
        numbers). Noise is drawn from ``self.np_random`` as in ``step``.

        :param control: (n_substeps, 3) wheel set-points in rad/s, one row per physics step.
        :return: the sample (16,) in observation order, and the wheel speeds (rad/s) after each
            physics step, (n_substeps, 3), for odometry.
        """
        n = self.n_substeps
        control = np.asarray(control, dtype=np.float64)
        if control.shape != (n, self.model.nu):
            raise ValueError(f"control must have shape ({n}, {self.model.nu}), got {control.shape}")
        if self.drive.axle_friction > 0.0:  # as in step: the servo falls short by the axle friction over kv
            control = self.drive.servo_setpoint(control)
        self._control[0, :n] = control
        sample = self._simulate(n)[0].copy()
        self._samples[-1] = sample
        return sample, self._sensordata[0, :n, 16:19].copy()

    # ------------------------------------------------------------------ physics and sensors
    def _simulate(self, nstep: int) -> np.ndarray:
        """Advance ``nstep`` physics steps with the current control; fill the 10 Hz samples.

        Rows 1.. of ``self._samples`` receive the new samples in observation order (bumper force
        turned into the switch state, currents in A, accelerations, IR volts), noise included;
        row 0 holds the last sample before them. Each sample is the mean over its 100 ms of physics
        steps, the sensordata order of the MJCF being the observation order.
        """
        if self._sim_error is not None:
            raise SimulationError(f"call reset() first: an earlier step was refused ({self._sim_error})")
        mujoco.mj_getState(self.model, self.data, self._state, _STATE_SPEC)
        self._warmstart[0] = self.data.qacc_warmstart
        self._rollout.rollout(
            [self.model],
            [self.data],
            self._state[None],
            self._control[:, :nstep],
            initial_warmstart=self._warmstart,
            state=None if self._record_state is None else self._record_state[:, :nstep],
            sensordata=self._sensordata[:, :nstep],
            skip_checks=True,
            nstep=nstep,
        )  # leaves self.data in the final state, as nstep mj_step calls would
        self._check_physics(nstep)
        n = nstep // self.n_substeps
        noise = self.np_random.standard_normal((1, n, 15)) if self.sensor_noise else None
        return epoch_samples(  # the post-processing the vector env shares (robotino_env.epoch)
            self._sensordata[:, :nstep], self._samples[None], self.n_substeps,
            current_offset=self.current_offset, current_per_speed=self.drive.current_per_speed,
            torque_constant=self.torque_constant, bumper_threshold=self.bumper_threshold,
            noise=noise, noise_sigma=self._noise_sigma, ir_noise=self.ir_noise,
            no_load_current=self.drive.no_load_current if self.drive.axle_friction > 0.0 else None,
        )[0]  # fmt: skip

    def _check_physics(self, nstep: int) -> None:
        """Raise SimulationError if MuJoCo warned during the rollout or the state is not physical.

        ``mujoco.rollout`` clears the warning counters when it starts and stops stepping at the
        first warning; MuJoCo has by then reset a diverged state to the model's origin. A state
        can also leave the box without a warning (a huge velocity tunnels through a wall).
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
        t0 = float(self._state[0])
        where = f"epoch {self._epoch} after reset" if self._epoch else "reset's settling sample"
        when = f"{where}, simulated time {t0:.3f}-{t0 + nstep * self.model.opt.timestep:.3f} s"
        raised = [i for i, w in enumerate(self.data.warning) if w.number]
        if raised:
            names = ", ".join(
                f"{mujoco.mjtWarning(i).name} ({mujoco.mju_warningText(i, int(self.data.warning[i].lastinfo))})"
                for i in raised
            )
            full = {mujoco.mjtWarning.mjWARN_CONTACTFULL, mujoco.mjtWarning.mjWARN_CNSTRFULL}
            todo = (
                "increase <size memory=...> in the scene" if all(i in full for i in raised) else
                f"use a smaller timestep (this env: {self.model.opt.timestep:g} s; allowed up to {TIMESTEP_MAX:g} s) "
                f"and do not set huge or non-finite values in data.qpos / data.qvel"
            )  # fmt: skip
            msg = f"MuJoCo warned during {when}: {names}. MuJoCo resets such a state to the origin, so it is refused"
        else:
            todo = (f"use a smaller timestep (this env: {self.model.opt.timestep:g} s) and do not set huge or "
                    f"non-finite values in data.qpos / data.qvel")  # fmt: skip
            msg = (f"the state after {when} is not physical: position {np.round(q[:3], 4).tolist()} m "
                   f"(the robot must stay inside the {2 * hx:g} x {2 * hy:g} m box, |z| < {hz:g} m), "
                   f"finite: {bool(np.isfinite(q).all() and np.isfinite(self.data.qvel).all())}")  # fmt: skip
        self._sim_error = msg
        raise SimulationError(f"{msg}. What to do: call reset(); {todo}")

    def _epoch_observation(self, samples: np.ndarray) -> np.ndarray:
        return epoch_observation(samples)  # bumper: the last sample, so leaving a wall is not punished

    def _pose_info(self) -> dict[str, Any]:
        q = self.data.qpos
        return {
            "x_position": float(q[0]),
            "y_position": float(q[1]),
            # heading in (-pi, pi] from the quaternion (w, x, y, z) = q[3:7]
            "yaw": math.atan2(2.0 * (q[3] * q[6] + q[4] * q[5]), 1.0 - 2.0 * (q[5] * q[5] + q[6] * q[6])),
        }

    # ------------------------------------------------------------------ validation
    def _check_action(self, action: Any) -> int:
        raw = action
        if isinstance(action, np.ndarray):
            if action.size != 1:
                raise ValueError(
                    f"action must be a single integer in 0..3 (0 forward, 1 backward, 2 left, "
                    f"3 right), got an array of shape {action.shape}"
                )
            action = action.reshape(()).item() if np.issubdtype(action.dtype, np.integer) else action.reshape(())
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
            raise TypeError(
                f"action must be an integer in 0..3 (0 forward, 1 backward, 2 left, 3 right), "
                f"got {raw!r} of type {type(raw).__name__}"
            )
        if not 0 <= int(action) < 4:
            raise ValueError(
                f"action must be an integer in 0..3 (0 forward, 1 backward, 2 left, 3 right), got {raw!r}"
            )
        return int(action)

    def _check_options(self, options: Any) -> Any:
        """The pose of ``reset(options=...)``: None, or a dict whose only key is ``"pose"``."""
        if options is None:
            return None
        if not isinstance(options, dict):
            raise TypeError(f'options must be None or a dict with the key "pose", got {options!r}')
        unknown = sorted(set(options) - {"pose"}, key=str)
        if unknown:
            raise ValueError(f'unknown reset option(s) {unknown}; the allowed key is "pose": (x, y, yaw)')
        return options.get("pose")

    def _free_half_extent(self) -> tuple[float, float]:
        length, width_y = self.arena_size
        return length / 2 - ROBOT_RADIUS, width_y / 2 - ROBOT_RADIUS

    def _check_pose(self, pose: Any) -> tuple[float, float, float]:
        values = None if isinstance(pose, (str, bytes)) or not hasattr(pose, "__iter__") else list(pose)
        numbers = None if values is None or len(values) != 3 else [as_number(v) for v in values]
        if numbers is None or None in numbers:
            raise ValueError(
                f'options["pose"] must be three real numbers (x, y, yaw) in m, m, rad (bools and strings are not), '
                f"got {pose!r}"
            )
        x, y, yaw = numbers
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise ValueError(f'options["pose"] must be finite, got {pose!r}')
        hx, hy = self._free_half_extent()
        if abs(x) > hx or abs(y) > hy:
            length, width_y = self.arena_size
            raise ValueError(
                f'options["pose"] {tuple(pose)} puts the robot (radius {ROBOT_RADIUS} m) outside the box or '
                f"into a wall: the box is {length} x {width_y} m centred at the origin, so |x| <= {hx:.3f} "
                f"and |y| <= {hy:.3f} are allowed"
            )
        return x, y, yaw

    def _random_pose(self) -> tuple[float, float, float]:
        hx, hy = self._free_half_extent()
        c = self.start_clearance
        x, y = self.np_random.uniform((-hx + c, -hy + c), (hx - c, hy - c))
        yaw = self.np_random.uniform(-math.pi, math.pi)
        return float(x), float(y), float(yaw)

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn('render() called without a render_mode; pass render_mode="rgb_array" or "human"')
            return None
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                self._renderer = mujoco.Renderer(self.model, self.height, self.width)
            self._renderer.update_scene(self.data, camera="overview")
            return self._renderer.render().copy()
        if self._viewer is None:
            check_display()
            from mujoco import viewer

            self._viewer = viewer.launch_passive(self.model, self.data)
        self._viewer.sync()
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
