"""RobotinoBoxEnv: the Gymnasium env on top of the box's physics (spaces, reset, step, copies, render)."""

from __future__ import annotations

import copy
import math
import os
import sys
from pathlib import Path
from typing import Any, Sequence

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
from gymnasium.utils import EzPickle

from robotino_env._checks import as_number
from robotino_env.box.config import BoxConfig
from robotino_env.box.physics import BoxPhysics, RobotinoBoxState, SimulationError
from robotino_env.drive import Drive
from robotino_env.robot import ACTION_NAMES, CHANNEL_NAMES, OBS_HIGH, OBS_LOW, ROBOT_RADIUS, epoch_observation
from robotino_env.robot import utility, utility_terms

__all__ = ["RobotinoBoxEnv", "check_display"]

_ACTIONS = "an integer in 0..3 (0 forward, 1 backward, 2 left, 3 right)"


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
    collisions, motor current, current increments and changes of acceleration. No action turns it:
    its heading changes only when it pushes against a wall off its centre line, through MuJoCo's
    contact physics.

    The MJCF model is ``assets/robotino/scene.xml`` (robot in ``robotino.xml``); its README gives the
    sources and every measured figure of the drive. Each omniwheel is a sphere on a ball joint, driven
    by a velocity servo about the hull-fixed axle, so the free rotation about the drive direction
    plays the passive rollers. The drive (``robotino_env.drive``): v4, the default, v3 and v2 are
    identified on a real Robotino's recordings: a dead time before each wheel's velocity servo, the
    floor's rolling resistance and slip, currents set by the floor rather than by the speed
    (``surface=``, brown by default; Version History). v1 has the real drive's shape (set-points
    flattened by a 0.3 s smoothstep, then a proportional velocity servo, kv 0.5 N m s/rad, torque
    limit 0.8 N m, under Euler; a no-load current that grows with the speed), with constants
    **chosen** so that the figures converge in the timestep, not identified; v0 applies set-points
    at once under ``implicitfast`` and overshoots at 5 ms. A wall push stalls
    the robot at a heading set by the static balance of the servo torques against the wall (model
    README, "The wall equilibria").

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

    IR1 points straight ahead, then every 40 degrees counter-clockwise. Motor current:
    ``I = I0 + c |omega| + |tau| / (16 k_t)`` with tau the wheel torque and omega the wheel speed
    (v1: I0 = 0.02 A, c = 0.075 A s/rad; v0: I0 = 0.25 A, c = 0); the speed term is a reading only,
    a no-load current no force in the simulation corresponds to. IR: the API2 voltage table between
    4 and 41 cm, 3.03 V at 3 cm and below, 0.3 V beyond 41 cm. Noise (``sensor_noise=True``) is
    Gaussian per 10 Hz sample.

    ## Rewards
    The paper's utility (Methods A), u in [-3.8, 0]:
    ``u = -bumper - sum_m 0.2 motor_avg - sum_m 0.2 motor_inc - 0.2 max_xyz |d_accel|``;
    ``motor_inc`` is each motor's largest rise between consecutive 10 Hz samples (the first compared
    with the last of the previous epoch), ``d_accel`` each axis's largest change, both clipped to
    [0, 2]. ``info["utility_terms"]`` holds the four weighted terms, which sum to the reward.
    **Deviation, measured**: ``d_accel`` is in g (``utility_accel_unit="g"``), the full scale of a
    +-2 g accelerometer, not in m/s^2: on v0 every reversal saturates the term in m/s^2, and the
    eSMC's late collision rate is 0.136 / 0.146 (seeds 0, 1) against 0.068 / 0.073 in g (the
    protocol and v1's figures: model README, "The utility's acceleration unit").

    ## Starting State
    ``reset(options={"pose": (x, y, yaw)})`` places the robot (m, m, rad; the box centre is the
    origin, x along the long side); without a pose, a uniformly random pose with the bumper at least
    ``start_clearance`` from every wall, drawn from ``self.np_random``. The robot then settles for
    one 100 ms sample at rest, the "previous sample" of the first epoch.

    ## Episode End
    Never terminates; registered with ``max_episode_steps=9600`` (the paper's 80 minutes).

    ## Arguments
    Each is checked when the env is made (``robotino_env.box.BoxConfig.make``): a wrong type raises
    ``TypeError`` (bools and strings are not numbers), a value out of range ``ValueError`` (infinity
    and NaN included), saying what is allowed. A numpy scalar means the number it prints.

    | Argument | Default | Meaning |
    |---|---|---|
    | ``arena_size`` | (1.5, 0.9) | interior length (x) and width (y), m (**choice**: both end walls within IR range across the short side) |
    | ``speed`` | 0.15 | set-point, m/s (AUTHORS: 150 mm/s); at most what the servos' ctrlrange commands, 0.4 m/s |
    | ``epoch_duration``, ``sample_rate`` | 0.5, 10.0 | s per epoch, samples per s; a whole number of samples, at most 100,000 physics steps an epoch |
    | ``drive`` | "v4" | "v4", "v3", "v2", "v1", "v0" or a ``Drive``; ``ramp_time`` (s, with the dead time at most the epoch) and ``torque_limit`` (N m, in (0, 2]) override its values |
    | ``surface`` | None | the floor of ``drive="v4"``, ``"v3"`` or ``"v2"``: "gray", "green", "brown", "table" (None: brown) |
    | ``timestep`` | the drive's (v4: brown 4 ms, table 2.5 ms, gray 1.25 ms, green 1 ms; v3: green 1.25 ms, the rest as v4; v0-v2 5 ms, v2's carpets 1.25 ms) | in [0.1 ms, 10 ms], ``1 / (sample_rate * timestep)`` whole (model README, "The timestep bound") |
    | ``sensor_noise`` | True | Gaussian noise per sample: ``ir_noise`` 0.10 (relative), ``current_noise`` 0.02 A, ``accel_noise`` 0.05 m/s^2 (**choice**) |
    | ``current_offset``, ``torque_constant`` | the drive's | A in [0, 2]; N m/A > 0 |
    | ``bumper_threshold`` | 1.0 | mean contact force over a sample that closes the switch, N (**choice**) |
    | ``utility_accel_unit`` | "g" | "g" or "m/s^2" (see Rewards) |
    | ``start_clearance`` | 0.05 | m from every wall for a random start (**choice**) |
    | ``render_mode``, ``width``, ``height`` | None, 480, 360 | None, "human" or "rgb_array"; pixels up to the scene's 640 x 480 |
    | ``xml_file`` | None | the bundled scene, or the path of one with the same names |

    ``render_mode="human"`` needs a display: without ``DISPLAY`` or ``WAYLAND_DISPLAY`` on Linux the
    constructor raises ``RuntimeError`` (MuJoCo's viewer would end the process), so Gymnasium's
    ``check_env`` with its defaults fails there. In a custom scene where a wheel can leave the floor,
    use 1 ms: an airborne wheel's explicit servo is unstable at 5 ms (model README, "A wheel off the
    floor"). ``reset(options=...)`` takes None or a dict whose only key is ``"pose"``; ``step``
    before the first ``reset`` raises Gymnasium's ``ResetNeeded``, unwrapped too.

    ## State, copies and pickling
    ``get_state()`` returns a ``RobotinoBoxState`` (MuJoCo's ``mjSTATE_INTEGRATION`` state with the
    solver's warm start, the noise generator, the epoch count, the last 10 Hz sample and the ramp's
    set-points); ``set_state`` continues from it bit for bit, here or in an env with an equal
    ``config`` (else ``ValueError`` naming the settings that differ). The time limit's count lives in
    Gymnasium's ``TimeLimit`` wrapper. ``copy.deepcopy`` and ``pickle`` make true copies (a planner
    can copy the env to look ahead); a copy has no renderer until it renders.

    ## Refused states
    If MuJoCo warns during an epoch (``mjWARN_BADQPOS``, ``BADQVEL``, ``BADQACC``, ``CONTACTFULL``,
    ``CNSTRFULL``) or the robot ends non-finite or outside the box, ``step`` (and ``reset``, for its
    settling sample) raises ``SimulationError`` naming the warning, the epoch and the simulated time,
    and what to do; every later ``step`` is refused until ``reset`` (MuJoCo resets a diverged state to
    the origin, which would teleport the robot).

    ## Version History
    - v4 (the default): v3's drive form, refit on the same recordings with a speed shortfall per floor
      (on the table the motors fall further short of their set-points than their current says) and the
      torque limit raised from 1.2 to 1.3 N m (the recorded starts draw more than 1.2 N m gives, and at
      1.2 N m gray's starts lag the recorded ones by 33 ms), each floor fit at its own timestep. Timesteps:
      v3's, green 1 ms (the timestep its constants were fit at). Figures: ``assets/robotino/README.md``,
      "The v4 drive".
    - v3: v2's drive form and its sourced and chosen constants, refit on the same
      recordings with two more constants: each floor's own axle friction, what a turning wheel loses
      on that floor whatever the direction of the body's motion (in its current and its set-point, not
      in the physics), and a speed shortfall shared by every floor (fitted near nothing). A slow motor
      (a fourth of the set speed) then draws and falls short as the recorded ones do; the wheels'
      physical dry friction is smaller (brown 0.039 against 0.163 N m), and the set-point steps after
      a 70 ms dead time. Timesteps: brown 4 ms, the table 2.5 ms (at 5 ms they are 8-9 % off a
      0.25 ms reference), the carpets 1.25 ms. Figures: ``assets/robotino/README.md``, "The v3 drive".
    - v2: the drive identified on a real Robotino's recordings (constants and figures:
      ``assets/robotino/README.md``), one preset per recorded floor, ``surface=`` "gray", "green"
      (carpets), "brown" (the default: the only floor whose free driving lies between the AUTHORS'
      0.33 / 0.67 A current splits) or "table". Against v1: a dead time before a shorter ramp, the
      fitted servo gain, the rotor's inertia, the floor's rolling resistance on the wheels, the
      motor's own friction in the current and the set-point, and the floor's slip (the wheels'
      rolling radius), so that the currents are the floor's, not the speed's; set-points read at each
      physics step's start, a stiffer wheel-floor contact. The carpets run at 1.25 ms (their slip
      converges no coarser), brown and the table at 5 ms.
    - v1: the real Robotino's drive shape: set-point ramp, Euler-integrated servo, speed-dependent
      no-load current; converged in its timestep. ``d_accel`` stays in g.
    - v0: the first release, kept so that its published numbers reproduce.
    - v0 and v1, later, without a change of their numbers: arguments, reset options, steps before reset
      and diverged states are refused; numpy scalars mean what they print; ``get_state`` /
      ``set_state`` / ``deepcopy`` / pickle continue an episode.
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
        drive: str | Drive = "v4",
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
        self.config = BoxConfig.make(
            arena_size=arena_size, speed=speed, epoch_duration=epoch_duration, sample_rate=sample_rate,
            timestep=timestep, sensor_noise=sensor_noise, ir_noise=ir_noise, current_noise=current_noise,
            accel_noise=accel_noise, current_offset=current_offset, torque_constant=torque_constant,
            bumper_threshold=bumper_threshold, start_clearance=start_clearance,
            utility_accel_unit=utility_accel_unit, xml_file=xml_file, drive=drive, ramp_time=ramp_time,
            torque_limit=torque_limit, surface=surface,
        )  # fmt: skip
        self.render_mode = self._check_render(render_mode)
        self.width, self.height = self._check_pixels("width", width), self._check_pixels("height", height)
        #: the robot's physics (model, data, the epoch's rollout and buffers); ``model``/``data`` are its own
        self.physics = BoxPhysics(self.config)
        self._check_render_size()
        self.action_space = spaces.Discrete(4)
        self.observation_space = spaces.Box(OBS_LOW, OBS_HIGH, dtype=np.float32)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.channel_names, self.action_names = CHANNEL_NAMES, ACTION_NAMES
        self._renderer: mujoco.Renderer | None = None
        self._viewer = None
        self._needs_reset = True  # until the first reset: step() raises ResetNeeded

    # ------------------------------------------------------------------ the config's values, by name
    model = property(lambda self: self.physics.model, doc="The compiled ``mujoco.MjModel``.")
    data = property(lambda self: self.physics.data, doc="The ``mujoco.MjData`` the robot lives in.")
    drive = property(lambda self: self.config.drive, doc="The ``Drive``, overrides applied.")
    surface = property(lambda self: self.config.surface)
    arena_size = property(lambda self: self.config.arena_size)
    speed = property(lambda self: self.config.speed)
    sensor_noise = property(lambda self: self.config.sensor_noise)
    ir_noise = property(lambda self: self.config.ir_noise)
    current_noise = property(lambda self: self.config.current_noise)
    accel_noise = property(lambda self: self.config.accel_noise)
    current_offset = property(lambda self: self.config.current_offset)
    torque_constant = property(lambda self: self.config.torque_constant)
    bumper_threshold = property(lambda self: self.config.bumper_threshold)
    start_clearance = property(lambda self: self.config.start_clearance)
    utility_accel_unit = property(lambda self: self.config.utility_accel_unit)
    xml_file = property(lambda self: self.config.xml_file)
    n_samples = property(lambda self: self.config.n_samples, doc="10 Hz samples per epoch.")
    n_substeps = property(lambda self: self.config.n_substeps, doc="Physics steps per 10 Hz sample.")
    frame_skip = property(lambda self: self.config.frame_skip, doc="Physics steps per epoch.")

    @property
    def dt(self) -> float:
        """Seconds of simulated time per env step (one epoch)."""
        return self.config.dt

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        pose = self._check_options(options)
        x, y, yaw = self._random_pose() if pose is None else self._check_pose(pose)
        self._needs_reset = False
        self.physics.place(x, y, yaw)
        samples = self.physics.settle(self.np_random)
        return epoch_observation(samples), self.physics.pose()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = self._check_action(action)
        if self._needs_reset:
            raise ResetNeeded("call reset() before step(): this RobotinoBoxEnv has not been reset yet")
        physics = self.physics
        physics.plan_epoch(a)
        obs = epoch_observation(physics.run_epoch(self.np_random))  # bumper: the last sample
        terms = utility_terms(obs[0], physics.samples[:, 1:4], physics.samples[:, 4:7], self.config.accel_scale)
        info = physics.pose()
        info["utility_terms"] = terms
        if self.render_mode == "human":
            self.render()
        return obs, float(utility(terms)), False, False, info

    # ------------------------------------------------------------------ the REST twin's access
    @property
    def last_sample(self) -> np.ndarray:
        """The latest 10 Hz sample (16 values in observation order, float64, noise included): the last
        of the last epoch, of reset's settling sample or of :meth:`simulate_sample`."""
        return self.physics.samples[-1].copy()

    def simulate_sample(self, control: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance one 10 Hz sample with the given wheel set-points, (n_substeps, 3) rad/s.

        For ``robotino_env.twin``, whose set-points change at any physics step; ``step`` is this
        with the epoch's ramp, five samples at a time. Noise comes from ``self.np_random``.
        Returns the sample (16,) and the wheel speeds after each physics step (n_substeps, 3).
        """
        return self.physics.simulate_sample(control, self.np_random)

    # ------------------------------------------------------------------ recording (benchmarks.drive)
    def record_physics_states(self, on: bool = True) -> None:
        """Keep the full physics state of every physics step of each following epoch (or stop):
        :attr:`physics_states`, one row per step in ``mjSTATE_FULLPHYSICS`` layout. Off by default."""
        self.physics.record_physics_states(on)

    @property
    def physics_states(self) -> np.ndarray | None:
        """The last epoch's physics states, (frame_skip, state size), while recording; else None."""
        return self.physics.physics_states

    # ------------------------------------------------------------------ state, copies, pickling
    def _check_can_continue(self, what: str) -> None:
        if self._needs_reset:
            raise ResetNeeded(f"call reset() before {what}: this RobotinoBoxEnv has not been reset yet")
        if self.physics.error is not None:
            raise SimulationError(f"call reset() before {what}: an earlier step was refused ({self.physics.error})")

    def get_state(self) -> RobotinoBoxState:
        """A copy of everything the next ``step`` depends on, for ``set_state`` (here or in a like env).

        Raises ``ResetNeeded`` before the first reset and ``SimulationError`` after a refused step,
        where there is no state to continue from.
        """
        self._check_can_continue("get_state()")
        return self.physics.get_state(self.np_random, self._np_random_seed)

    def set_state(self, state: RobotinoBoxState) -> None:
        """Continue from ``state`` (from ``get_state`` of this env or of one with an equal ``config``).

        Raises ``TypeError`` for anything else and ``ValueError`` naming the settings that differ.
        """
        self._np_random = self.physics.set_state(state)
        self._np_random_seed = state.rng_seed
        self._needs_reset = False

    def __getstate__(self) -> dict[str, Any]:
        """Pickling keeps the episode: the constructor's arguments and, once reset, ``get_state()``."""
        d = EzPickle.__getstate__(self)
        d["robotino_state"] = None if self._needs_reset or self.physics.error else self.get_state()
        d["robotino_refused"] = self.physics.error
        d["robotino_recording"] = self.physics.recording
        return d

    def __setstate__(self, d: dict[str, Any]) -> None:
        EzPickle.__setstate__(self, d)  # a new env from the constructor's arguments
        if d.get("robotino_state") is not None:
            self.set_state(d["robotino_state"])
        if d.get("robotino_refused"):  # refused stays refused, until reset
            self.physics.error, self._needs_reset = d["robotino_refused"], False
        if d.get("robotino_recording"):
            self.record_physics_states()

    def __deepcopy__(self, memo: dict) -> "RobotinoBoxEnv":
        """A true copy: a new env with the same arguments, continuing from ``get_state()`` bit for bit.
        Renderers and viewers are not copied."""
        clone = type(self).__new__(type(self))
        clone.__setstate__(copy.deepcopy(self.__getstate__(), memo))
        return clone

    # ------------------------------------------------------------------ validation
    def _check_render(self, render_mode: Any) -> str | None:
        modes = self.metadata["render_modes"]
        if render_mode is not None and not isinstance(render_mode, str):
            raise TypeError(f"render_mode must be None or one of {modes}, got {render_mode!r}")
        if render_mode is not None and render_mode not in modes:
            raise ValueError(f"render_mode must be None or one of {modes}, got {render_mode!r}")
        if render_mode == "human":
            check_display()
        return render_mode

    @staticmethod
    def _check_pixels(name: str, value: Any) -> int:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise TypeError(f"{name} must be a whole number of pixels >= 1, got {value!r} of type {type(value).__name__}")
        if value < 1:
            raise ValueError(f"{name} must be a whole number of pixels >= 1, got {value!r}")
        return int(value)

    def _check_render_size(self) -> None:
        """Refuse a render size the scene's offscreen framebuffer lacks."""
        g = self.model.vis.global_
        for name, value, limit in (("width", self.width, g.offwidth), ("height", self.height, g.offheight)):
            if value > limit:
                raise ValueError(
                    f"{name} must be in 1..{limit} pixels (the scene's <visual><global off{name}>), got {value}"
                )

    def _check_action(self, action: Any) -> int:
        raw = action
        if isinstance(action, np.ndarray):
            if action.size != 1:
                raise ValueError(
                    f"action must be a single integer in 0..3 (0 forward, 1 backward, 2 left, 3 right), "
                    f"got an array of shape {action.shape}"
                )
            action = action.reshape(()).item() if np.issubdtype(action.dtype, np.integer) else action.reshape(())
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
            raise TypeError(f"action must be {_ACTIONS}, got {raw!r} of type {type(raw).__name__}")
        if not 0 <= int(action) < 4:
            raise ValueError(f"action must be {_ACTIONS}, got {raw!r}")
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
        hx, hy = self.config.free_half_extent
        if abs(x) > hx or abs(y) > hy:
            length, width_y = self.arena_size
            raise ValueError(
                f'options["pose"] {tuple(pose)} puts the robot (radius {ROBOT_RADIUS} m) outside the box or '
                f"into a wall: the box is {length} x {width_y} m centred at the origin, so |x| <= {hx:.3f} "
                f"and |y| <= {hy:.3f} are allowed"
            )
        return x, y, yaw

    def _random_pose(self) -> tuple[float, float, float]:
        hx, hy = self.config.free_half_extent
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
