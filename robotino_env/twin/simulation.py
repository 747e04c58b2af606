"""The twin's simulation: RobotinoBox one 10 Hz sample at a time, with its clock, watchdog and odometry.

Nothing here speaks HTTP: ``routes`` turns requests into calls of :class:`TwinSimulation`, and
``server`` serves them.
"""

from __future__ import annotations

import collections
import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

import gymnasium as gym
import numpy as np

import robotino_env  # noqa: F401 (registers the envs)
from robotino_env import RobotinoBoxEnv, SimulationError, rest, robot
from robotino_env.box import RampedSetpoints

#: Entries of ``TwinSimulation.log``: the last omnidrive commands and watchdog stops.
LOG_LEN = 1000
#: The fastest a Robotino's motor turns, in rpm: Fawkes' Robotino driver configures ``rpm-max: 3000``,
#: the limit the robot's own controller (controld3) checks (carologistics/fawkes-robotino,
#: ``cfg/conf.d/robotino.yaml``). The twin's bound where a model sets no ctrlrange on its wheels.
MOTOR_RPM_MAX = 3000.0


class ClockConflict(RuntimeError):
    """A request that the twin's clock does not take (``advance`` on the wall clock)."""


class OutOfReach(ValueError):
    """An omnidrive command beyond what the robot's wheels can do."""


# ---------------------------------------------------------------------- the speed guard
@dataclass(frozen=True)
class SpeedLimits:
    """What the robot's wheels can do: the twin refuses any omnidrive command beyond it.

    A command ``[vx, vy, omega]`` is in reach when each wheel's set-point (API2's inverse kinematics,
    ``robot.wheel_speeds``) is at most ``wheel`` rad/s. The bound is the simulated servos' ctrlrange
    (+-10 rad/s at the wheel in ``assets/robotino/robotino.xml``): MuJoCo would clip a larger
    set-point without a word, so the twin would drive another command than the one it logged. It
    is 160 rad/s (1,528 rpm) at the motor through the 16:1 gear, inside the motor's 3,000 rpm
    (``MOTOR_RPM_MAX``), and makes 0.40 m/s in every direction (0.46 m/s straight ahead, where two
    wheels share the motion) and 3.03 rad/s turning in place. Public Robotino software stays in
    the same range: REC's ROS node clamps commands at 0.5 m/s and 3.0 rad/s (``max_linear_vel``,
    ``max_angular_vel`` in robotino_node's launch file, Expertinos/ros-indigo-robotino), and
    RobotinoReal-v1 never sends more than 0.4 m/s (``real.SPEED_LIMIT``).
    """

    #: The largest wheel set-point, rad/s.
    wheel: float

    @classmethod
    def of_model(cls, model: Any) -> "SpeedLimits":
        """The limits of a RobotinoBox model: its wheels' ctrlrange, else the motor's top speed."""
        limited = np.asarray(model.actuator_ctrllimited, dtype=bool)
        if limited.any():
            ranges = np.abs(np.asarray(model.actuator_ctrlrange)[limited])
            return cls(wheel=float(ranges.min()))
        return cls(wheel=MOTOR_RPM_MAX * 2.0 * math.pi / 60.0 / robot.GEAR)

    @property
    def speed(self) -> float:
        """m/s that every direction reaches (omega 0): the direction along one wheel's rolling
        direction turns that wheel at speed / radius."""
        return self.wheel * robot.WHEEL_RADIUS

    @property
    def omega(self) -> float:
        """rad/s turning in place: every wheel turns at omega * distance / radius."""
        return self.wheel * robot.WHEEL_RADIUS / robot.WHEEL_DISTANCE

    def wheels(self, vx: float, vy: float, omega: float) -> np.ndarray:
        """The command's wheel set-points (rad/s); raises :class:`OutOfReach` beyond the limits."""
        wheels = robot.wheel_speeds(np.array([vx, vy]), omega)
        fastest = float(np.abs(wheels).max())
        if not fastest <= self.wheel * (1.0 + 1e-9):  # the relative slack absorbs the kinematics' rounding
            raise OutOfReach(
                f"omnidrive [{vx:.6g}, {vy:.6g}, {omega:.6g}] is beyond the robot's reach: a wheel would turn at "
                f"{fastest:.6g} rad/s, the limit is {self.wheel:g} rad/s ({self.speed:.3g} m/s in every direction, "
                f"{self.omega:.3g} rad/s turning in place; GET /data/controllerinfo)"
            )
        return wheels

    def as_dict(self) -> dict[str, Any]:
        return {"wheel_rad_s": self.wheel, "speed_m_s": self.speed, "omega_rad_s": self.omega,
                "rule": "every wheel's set-point (API2's inverse kinematics) at most wheel_rad_s"}  # fmt: skip


# ---------------------------------------------------------------------- the simulation
class TwinSimulation:
    """RobotinoBox run one 10 Hz sample at a time, with set-points at any physics step.

    Thread-safe: every method takes ``self.lock``. Once the env refuses a sample (a
    ``SimulationError``), ``error`` holds why, and every reading, command and ``advance`` raises a
    ``SimulationError`` until :meth:`reset`.

    :param env_id: a registered RobotinoBox id.
    :param env_kwargs: its keyword arguments (``epoch_duration`` and ``sample_rate`` stay the robot's).
    :param clock: "wall" (a thread runs the samples as the scaled wall clock passes) or "lockstep"
        (samples run only on :meth:`advance`).
    :param time_scale: simulated seconds per wall second (wall clock only), > 0.
    """

    def __init__(self, env_id: str = "RobotinoBox-v4", env_kwargs: dict[str, Any] | None = None,
                 clock: str = "wall", time_scale: float = 1.0, seed: int | None = None) -> None:  # fmt: skip
        if clock not in ("wall", "lockstep"):
            raise ValueError(f'clock must be "wall" or "lockstep", got {clock!r}')
        if isinstance(time_scale, bool) or not isinstance(time_scale, (int, float)) or not (
            math.isfinite(time_scale) and time_scale > 0
        ):
            raise ValueError(f"time_scale must be a finite number > 0, got {time_scale!r}")
        env = gym.make(env_id, **(env_kwargs or {})).unwrapped
        if not isinstance(env, RobotinoBoxEnv):
            raise ValueError(f"{env_id} is not a RobotinoBox env")
        self.env_id, self.env_kwargs, self.env = env_id, dict(env_kwargs or {}), env
        self.clock, self.time_scale = clock, float(time_scale)
        self.dt = float(env.model.opt.timestep)
        self.nsub = env.n_substeps
        self.limits = SpeedLimits.of_model(env.model)
        self.watchdog_steps = int(round(rest.WATCHDOG_S / self.dt))
        self.lock = threading.RLock()
        self.log: collections.deque = collections.deque(maxlen=LOG_LEN)
        self.watchdog_stops = 0
        self.lateness: collections.deque = collections.deque(maxlen=100_000)  # wall clock: s per sample
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.reset(seed=seed)
        if clock == "wall":
            self._thread = threading.Thread(target=self._run_wall_clock, name="twin-clock", daemon=True)
            self._thread.start()

    # ------------------------------------------------------------------ state
    def reset(self, seed: int | None = None, pose: Any = None) -> None:
        """RobotinoBox's reset (``pose``: its option); clears a refused simulation's ``error``."""
        with self.lock:
            self.env.reset(seed=seed, options=None if pose is None else {"pose": pose})
            self.error: str | None = None
            self.steps = self.nsub  # physics steps since reset: the settling sample has run
            self.sample = self.env.last_sample
            self.ramp = RampedSetpoints(self.env.physics.ramp)  # the env's own ramp, changed at any physics step
            self.last_command = self.steps  # physics step of the last omnidrive command
            self.pending: list[tuple[int, np.ndarray]] = []  # (physics step, wheel targets) not yet run
            self.command = (0.0, 0.0, 0.0)
            self.odometry = np.zeros(6)  # x, y, rot, vx, vy, omega
            self.seq = 0
            self.samples_done = 1
            self._wall0 = time.monotonic() - self.steps * self.dt / self.time_scale

    @property
    def sim_time(self) -> float:
        return self.steps * self.dt

    def raise_if_refused(self) -> None:
        """Raise ``SimulationError`` while the simulation stands refused (until :meth:`reset`)."""
        if self.error is not None:
            raise SimulationError(f"the simulation was refused ({self.error}); POST /sim/reset to start again")

    def _wall_step(self) -> int:
        return int(math.floor((time.monotonic() - self._wall0) * self.time_scale / self.dt))

    def omnidrive(self, vx: float, vy: float, omega: float, sid: str = "") -> None:
        """Take a command now: wheel set-points from the next physics step on.

        Raises :class:`OutOfReach` beyond ``limits`` and ``SimulationError`` while refused; a
        refused command changes nothing.
        """
        with self.lock:
            self.raise_if_refused()
            wheels = self.limits.wheels(vx, vy, omega)
            step = self.steps if self.clock == "lockstep" else max(self.steps, self._wall_step())
            self.pending.append((step, wheels))
            self.command = (vx, vy, omega)
            self.log.append({"kind": "omnidrive", "time": step * self.dt, "wall": time.time(),
                             "v": [vx, vy, omega], "sid": sid})  # fmt: skip

    # ------------------------------------------------------------------ physics
    def _next_setpoints(self) -> np.ndarray:
        """The set-points of the next sample's physics steps, commands and watchdog applied."""
        ctrl = np.empty((self.nsub, 3))
        s0, pos = self.steps, 0
        ramp = self.ramp
        while pos < self.nsub:
            j = s0 + pos
            while self.pending and self.pending[0][0] <= j:
                k, wheels = self.pending.pop(0)
                self.last_command = k
                ramp.change(wheels)
            deadline = self.last_command + self.watchdog_steps
            if j >= deadline and np.any(ramp.target != 0.0):
                ramp.change(np.zeros(3))
                self.watchdog_stops += 1
                self.command = (0.0, 0.0, 0.0)
                self.log.append({"kind": "watchdog", "time": j * self.dt, "wall": time.time(), "v": [0.0, 0.0, 0.0]})
            end = self.nsub
            if self.pending:
                end = min(end, self.pending[0][0] - s0)
            if j < deadline:
                end = min(end, deadline - s0)
            n = max(end - pos, 1)
            ctrl[pos : pos + n] = ramp.next(n)
            pos += n
        return ctrl

    def _run_one_sample(self) -> None:
        """Simulate the next 10 Hz sample; a refusal is kept in ``error`` and raised."""
        self.raise_if_refused()
        ctrl = self._next_setpoints()
        try:
            sample, wheels = self.env.simulate_sample(ctrl)
        except SimulationError as exc:
            self.error = str(exc)
            raise
        self.steps += self.nsub
        self.samples_done += 1
        self.sample = sample
        self._integrate_odometry(wheels)
        self.seq += 1

    def _integrate_odometry(self, wheels: np.ndarray) -> None:
        """The wheels' body velocity after each physics step, integrated in the odometry frame."""
        v = robot.body_velocity(wheels)
        rot = self.odometry[2] + np.cumsum(v[:, 2]) * self.dt
        heading = np.concatenate([[self.odometry[2]], rot[:-1]])
        c, s = np.cos(heading), np.sin(heading)
        self.odometry[0] += float(np.sum(c * v[:, 0] - s * v[:, 1]) * self.dt)
        self.odometry[1] += float(np.sum(s * v[:, 0] + c * v[:, 1]) * self.dt)
        self.odometry[2] = float(math.remainder(rot[-1], 2 * math.pi))
        self.odometry[3:6] = v[-1]

    def advance(self, samples: int, read: Callable[[], Any] | None = None) -> list[Any]:
        """Lockstep clock: simulate the next ``samples`` 10 Hz samples.

        :param read: None, or a function called under the lock after each sample (the readings of
            that sample: ``/sim/advance``'s ``read``); its results are returned, one per sample.
        :raises ClockConflict: on the wall clock.
        """
        with self.lock:
            if self.clock != "lockstep":
                raise ClockConflict("the twin runs on the wall clock; /sim/advance is for --clock lockstep")
            out = []
            for _ in range(samples):
                self._run_one_sample()
                if read is not None:
                    out.append(read())
            return out

    def _run_wall_clock(self) -> None:
        """The wall clock's thread: simulate each sample once its (scaled) 100 ms have passed."""
        period = self.nsub * self.dt / self.time_scale
        while not self._stop.is_set():
            with self.lock:
                due = self._wall_step() // self.nsub * self.nsub
                try:
                    while self.steps + self.nsub <= due and self.error is None:
                        self._run_one_sample()
                        # how long after its 100 ms ended (scaled) this sample was simulated
                        self.lateness.append(time.monotonic() - self._wall0 - self.steps * self.dt / self.time_scale)
                except SimulationError:
                    pass  # kept in self.error: every request is refused until /sim/reset
                except Exception as exc:  # noqa: BLE001 (any failure must stop the clock loudly, not silently)
                    self.error = f"the wall clock's sample failed: {exc!r}"
                wait = (self.steps + self.nsub) * self.dt / self.time_scale + self._wall0 - time.monotonic()
            self._stop.wait(min(max(wait, 0.0), period))

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    # ------------------------------------------------------------------ readings
    def reading(self, key: str) -> Any:
        """What one REST endpoint serves, from the latest sample (read under the lock: consistent).

        Raises ``SimulationError`` while the simulation stands refused: a frozen sample is no reading.
        """
        with self.lock:
            self.raise_if_refused()
            s = self.sample
            if key == "bumper":
                return {"value": bool(s[0] > 0.5)}
            if key == "distancesensorarray":
                return rest.ir_distance(s[7:16]).tolist()
            if key == "analoginputarray":
                return rest.DEFAULT_ACCEL_CALIBRATION.to_volts(s[4:7]).tolist()
            if key == "odometry":
                return self.odometry.tolist() + [self.seq]
            if key == "currents":
                return s[1:4].tolist()
            raise KeyError(key)

    def readings(self) -> dict[str, Any]:
        """Every endpoint's reading at once (one snapshot)."""
        with self.lock:
            return {k: self.reading(k) for k in ("bumper", "distancesensorarray", "analoginputarray", "odometry", "currents")}

    def state(self) -> dict[str, Any]:
        """Simulated time, pose, command, wheel set-points, watchdog stops, clock and ``error``."""
        with self.lock:
            pose = self.env.physics.pose()
            return {
                "time": self.sim_time, "clock": self.clock, "time_scale": self.time_scale,
                "samples": self.samples_done, "pose": pose, "command": list(self.command),
                "wheel_setpoints": self.ramp.current.tolist(), "watchdog_stops": self.watchdog_stops,
                "error": self.error, "env": self.env_id,
            }  # fmt: skip
