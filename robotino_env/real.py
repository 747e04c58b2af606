"""RobotinoReal-v1: the RobotinoBox task on a real Robotino (or its twin), over the robot's REST API."""

from __future__ import annotations

import atexit
import math
import threading
import time
import weakref
from typing import Any

import gymnasium as gym
import numpy as np

from robotino_env import rest, robot
from robotino_env.sensors import ir_voltage

#: The fastest set-point the env ever sends, m/s: the simulated servos' limit sideways (RobotinoBox).
SPEED_LIMIT = 0.4
_CURRENTS = ("api2", "sim", None)
#: Seconds between the keep-alive's posts of the set-point: a quarter of the robot's 200 ms watchdog,
#: so that one late post on a loaded computer does not stop the robot (the issue asks for <= 100 ms).
KEEPALIVE_S = 0.05


class RobotinoConnectionError(ConnectionError):
    """The robot could not be reached for ``retry_s``; it was told to stop where that was possible."""


class RobotinoRealEnv(gym.Env):
    r"""The RobotinoBox-v1 task on a Festo Robotino over its REST API (images V4 and later).

    ## Description
    The same actions, channels (in the same order), epoch and utility as ``RobotinoBox-v1``, from one
    definition (``robotino_env.robot``), so that an agent made for the simulation runs unchanged.
    An epoch is 0.5 s of wall time (divided by ``time_scale`` against a twin): the movement's
    set-point is posted at its start and re-posted every 50 ms by a keep-alive thread (the robot
    stops 200 ms after the last one); the sensors are read at 10 Hz and reduced as in the
    simulation (``robot.epoch_observation``, ``robot.utility_terms``). Against a twin started with
    ``--clock lockstep`` the env advances the twin's clock itself, one 10 Hz sample at a time, and
    re-posts the set-point (``POST /data/omnidrive``) before each: the run is then reproducible.
    With ``lockstep_reads="advance"`` (the default) each sample's readings come in the answer of
    its ``POST /sim/advance`` (the bodies of the same ``/data/`` routes, made by the twin right after
    the sample, parsed by the same code as a GET's): 2 round trips per sample instead of 5;
    ``lockstep_reads="data"`` reads each through its own ``GET /data/...`` as on the robot. The
    sample of ``reset`` is always read through the ``GET``s.

    ## Observation Space
    ``RobotinoBox-v1``'s 16 channels, or 13 with ``currents=None``:

    - bumper: ``/data/bumper`` at the epoch's last sample (0/1);
    - M1-M3 (A): ``currents="api2"``: API2's ``Motor_motorCurrent`` through ctypes
      (``robotino_env.api2``); ``currents="sim"``: the twin's ``/sim/currents`` (refused against a
      robot); ``currents=None``: **no motor channels and no motor terms in the utility**
      (``info["currents"]`` says so): no numbers are invented;
    - accel_x/y/z (m/s^2): analog inputs 0-2 (the paper's add-on accelerometer) through
      ``accel_calibration`` (``rest.AccelCalibration``; its default is a choice, set your sensor's);
    - IR1-IR9 (V): ``/data/distancesensorarray`` in metres turned into volts through API2's Sharp
      table (``ir_unit="m"``, the default; see ``robotino_env.rest`` for why metres), or taken as
      volts (``ir_unit="V"``).

    Each sample is clipped to the observation bounds, as in the simulation.

    ## Rewards
    The paper's utility, ``robot.utility_terms`` (``info["utility_terms"]``), without motor terms when
    ``currents=None``.

    ## Starting State
    ``reset`` stops the robot and reads one sample at rest. It cannot place a robot: a ``pose``
    option is refused. Against a twin (``reset_twin=True``) it resets the twin's simulation with
    the seed (``POST /sim/reset``), so that ``RobotinoReal-v1`` and ``RobotinoBox-v1`` start alike.

    ## Safety
    The robot is sent a zero velocity on ``close()``, on any exception inside ``step`` (and
    ``reset``), on KeyboardInterrupt and at interpreter exit (``atexit``). The keep-alive holds an
    epoch's set-point for at most ``hold_s`` after its end, then sends zero until the next ``step``.
    A lost connection is retried for ``retry_s``, then ``step`` raises ``RobotinoConnectionError``.
    ``speed`` must be at most ``max_speed`` (<= ``SPEED_LIMIT``, 0.4 m/s), and no command faster
    than ``max_speed`` leaves the env. If the process dies, the robot's own 200 ms watchdog stops it.

    ## Arguments
    - ``host`` (required), ``port=80``; ``time_scale=1.0`` (against a wall-clock twin, its
      ``--time-scale``; refused against a robot); ``currents="api2"`` ("api2", "sim" or None);
      ``api2_library`` (path of ``librec_robotino_api2_c``; None: the usual names);
      ``speed=0.15`` m/s, ``max_speed=0.3`` m/s; ``ir_unit="m"``; ``accel_calibration`` (None:
      ``rest.DEFAULT_ACCEL_CALIBRATION``); ``utility_accel_unit="g"``; ``reset_twin=True``;
      ``timeout=1.0`` s per request; ``retry_s=3.0``; ``hold_s=1.0``; ``sid="robotino_env"``;
      ``lockstep_reads="advance"`` ("advance" or "data"; a lockstep twin only, see above).

    Registered as ``RobotinoReal-v1`` with ``nondeterministic=True`` and ``max_episode_steps=9600``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        host: str,
        port: int = 80,
        time_scale: float = 1.0,
        currents: str | None = "api2",
        api2_library: str | None = None,
        speed: float = robot.SPEED,
        max_speed: float = 0.3,
        ir_unit: str = "m",
        accel_calibration: rest.AccelCalibration | None = None,
        utility_accel_unit: str = "g",
        reset_twin: bool = True,
        timeout: float = 1.0,
        retry_s: float = 3.0,
        hold_s: float = 1.0,
        sid: str = "robotino_env",
        lockstep_reads: str = "advance",
    ) -> None:
        if not isinstance(host, str) or not host:
            raise TypeError(f"host must be the robot's address as a string, got {host!r}")
        if isinstance(port, bool) or not isinstance(port, int) or not 0 < port < 65536:
            raise ValueError(f"port must be an integer in 1..65535, got {port!r}")
        if currents not in _CURRENTS:
            raise ValueError(f'currents must be "api2", "sim" or None, got {currents!r}')
        for name, value, high in (("max_speed", max_speed, SPEED_LIMIT), ("speed", speed, max_speed)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= high:
                raise ValueError(f"{name} must be a number in (0, {high:g}] m/s, got {value!r}")
        for name, value in (("time_scale", time_scale), ("timeout", timeout), ("retry_s", retry_s), ("hold_s", hold_s)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        if ir_unit not in ("m", "V"):
            raise ValueError(f'ir_unit must be "m" or "V", got {ir_unit!r}')
        if lockstep_reads not in ("advance", "data"):
            raise ValueError(f'lockstep_reads must be "advance" or "data", got {lockstep_reads!r}')
        if utility_accel_unit not in ("g", "m/s^2"):
            raise ValueError(f'utility_accel_unit must be "g" or "m/s^2", got {utility_accel_unit!r}')
        self.host, self.port, self.time_scale = host, port, float(time_scale)
        self.currents, self.speed, self.max_speed = currents, float(speed), float(max_speed)
        self.ir_unit, self.reset_twin, self.lockstep_reads = ir_unit, bool(reset_twin), lockstep_reads
        self._read_paths = ("/data/bumper", "/data/distancesensorarray", "/data/analoginputarray") + (
            ("/sim/currents",) if currents == "sim" else ()
        )
        self.calibration = accel_calibration or rest.DEFAULT_ACCEL_CALIBRATION
        self._accel_unit = robot.G0 if utility_accel_unit == "g" else 1.0
        self.timeout, self.retry_s, self.hold_s, self.sid = float(timeout), float(retry_s), float(hold_s), sid
        self._closed = False
        self._lock = threading.Lock()  # the main thread's connection
        self._conn = rest.Connection(host, port, self.timeout, sid)
        self._keepalive: _KeepAlive | None = None
        self._api2 = None

        info = self._request("GET", "/data/controllerinfo")
        self.twin = isinstance(info, dict) and info.get("twin") is True
        self.lockstep = self.twin and info.get("clock") == "lockstep"
        if self.time_scale != 1.0 and not self.twin:
            raise ValueError(f"time_scale {time_scale!r} is for a twin; {host}:{port} is a robot (time_scale must be 1)")
        if self.twin and not self.lockstep and float(info.get("time_scale", 1.0)) != self.time_scale:
            raise ValueError(
                f"the twin at {host}:{port} runs at time scale {info.get('time_scale')}; pass time_scale={info.get('time_scale')}"
            )
        if currents == "sim" and not self.twin:
            raise ValueError(f'currents="sim" reads a twin\'s simulated currents; {host}:{port} is a robot (use "api2" or None)')
        if currents == "api2":
            from robotino_env.api2 import Api2Currents

            self._api2 = Api2Currents(host, library=api2_library)

        self.channel_names = robot.channel_names(currents is not None)
        self._obs_idx = robot.channel_indices(currents is not None)
        self.action_names = robot.ACTION_NAMES
        self.action_space = robot.action_space()
        self.observation_space = robot.observation_space(currents is not None)
        self.sample_period = 1.0 / robot.SAMPLE_RATE / self.time_scale  # wall seconds per 10 Hz sample
        self._samples = np.zeros((robot.SAMPLES_PER_EPOCH + 1, len(robot.CHANNEL_NAMES)))
        if not self.lockstep:
            self._keepalive = _KeepAlive(self)
            self._keepalive.start()
        atexit.register(_close_at_exit, weakref.ref(self))

    # ------------------------------------------------------------------ HTTP with a bounded retry
    def _request(self, method: str, path: str, body: Any = None, retry_s: float | None = None) -> Any:
        deadline = time.monotonic() + (self.retry_s if retry_s is None else retry_s)
        while True:
            try:
                with self._lock:
                    return self._conn.request(method, path, body)
            except ConnectionError as exc:
                if time.monotonic() >= deadline:
                    raise RobotinoConnectionError(
                        f"lost the connection to http://{self.host}:{self.port} for {self.retry_s:g} s ({exc}); "
                        f"the robot was told to stop where that was possible (its watchdog stops it 200 ms after "
                        f"the last command)"
                    ) from exc
                time.sleep(min(0.05, max(deadline - time.monotonic(), 0.0)))

    def _velocity(self, action: int) -> list[float]:
        v = self.speed * robot.ACTION_DIRECTIONS[action]
        norm = float(np.hypot(*v))
        if norm > self.max_speed:  # never reached with speed <= max_speed; a second guard
            v = v * (self.max_speed / norm)
        return [float(v[0]), float(v[1]), 0.0]

    def _post(self, velocity: list[float]) -> None:
        self._request("POST", "/data/omnidrive", velocity)

    def _stop_robot(self) -> None:
        """Best effort: a zero velocity, with a short retry; never raises."""
        if self._keepalive is not None:
            self._keepalive.hold([0.0, 0.0, 0.0], 0.0)
        try:
            self._request("POST", "/data/omnidrive", [0.0, 0.0, 0.0], retry_s=min(self.retry_s, 1.0))
        except Exception:  # noqa: BLE001 (the robot's watchdog is the last resort)
            pass

    # ------------------------------------------------------------------ sensors
    def _read_sample(self) -> np.ndarray:
        """One sample through the robot's endpoints: a GET each (and the twin's ``/sim/currents``)."""
        return self._sample_from({p: self._request("GET", p) for p in self._read_paths})

    def _sample_from(self, bodies: dict[str, Any]) -> np.ndarray:
        """The sample (16,) from the bodies of ``self._read_paths``, however they came (a GET each, or
        a lockstep twin's ``/sim/advance`` readings): one parser, one set of checks."""
        row = np.empty(len(robot.CHANNEL_NAMES))
        bumper = bodies["/data/bumper"]
        dist = bodies["/data/distancesensorarray"]
        analog = bodies["/data/analoginputarray"]
        if not isinstance(bumper, dict) or not isinstance(bumper.get("value"), bool):
            raise rest.RestError(f'/data/bumper must be {{"value": true|false}}, got {bumper!r}')
        if not isinstance(dist, list) or len(dist) != rest.N_DISTANCE_SENSORS:
            raise rest.RestError(f"/data/distancesensorarray must be {rest.N_DISTANCE_SENSORS} numbers, got {dist!r}")
        if not isinstance(analog, list) or len(analog) != rest.N_ANALOG_INPUTS:
            raise rest.RestError(f"/data/analoginputarray must be {rest.N_ANALOG_INPUTS} numbers, got {analog!r}")
        row[0] = 1.0 if bumper["value"] else 0.0
        if self.currents == "sim":
            cur = bodies["/sim/currents"]
            if not isinstance(cur, list) or len(cur) != 3 or not all(_is_number(c) for c in cur):
                raise rest.RestError(f"/sim/currents must be 3 numbers, got {cur!r}")
            row[1:4] = np.asarray(cur, dtype=np.float64)
        elif self.currents == "api2":
            row[1:4] = self._api2.currents()
        else:
            row[1:4] = np.nan
        row[4:7] = self.calibration.to_accel(analog)
        d = np.asarray(dist, dtype=np.float64)
        row[7:16] = ir_voltage(d) if self.ir_unit == "m" else d
        np.clip(row, robot.OBS_LOW, robot.OBS_HIGH, out=row)
        return row

    def _check_keepalive(self) -> None:
        ka = self._keepalive
        if ka is not None and ka.failed_since is not None and time.monotonic() - ka.failed_since > self.retry_s:
            raise RobotinoConnectionError(
                f"the keep-alive could not reach http://{self.host}:{self.port} for {self.retry_s:g} s "
                f"({ka.last_error}); the robot's watchdog has stopped it"
            )

    def _run_epoch(self, velocity: list[float]) -> None:
        s = self._samples
        s[0] = s[-1]
        if self.lockstep:
            for i in range(robot.SAMPLES_PER_EPOCH):
                self._post(velocity)  # the keep-alive, in the twin's own time, through the robot's endpoint
                if self.lockstep_reads == "advance":  # the sample's bodies in /sim/advance's answer
                    got = self._request("POST", "/sim/advance", {"samples": 1, "read": list(self._read_paths)})
                    readings = got.get("readings") if isinstance(got, dict) else None
                    if not isinstance(readings, list) or len(readings) != 1 or not isinstance(readings[0], dict) \
                            or set(readings[0]) != set(self._read_paths):  # fmt: skip
                        raise rest.RestError(f"/sim/advance must answer one sample's {self._read_paths}, got {got!r}")
                    s[i + 1] = self._sample_from(readings[0])
                else:
                    self._request("POST", "/sim/advance", {"samples": 1})
                    s[i + 1] = self._read_sample()
            return
        epoch = robot.SAMPLES_PER_EPOCH * self.sample_period
        self._keepalive.hold(velocity, time.monotonic() + epoch + self.hold_s / self.time_scale)
        self._post(velocity)
        t0 = time.monotonic()
        for i in range(robot.SAMPLES_PER_EPOCH):
            wait = t0 + (i + 1) * self.sample_period - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            self._check_keepalive()
            s[i + 1] = self._read_sample()

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        if self._closed:
            raise RuntimeError("the env is closed")
        if options is not None:
            if not isinstance(options, dict):
                raise TypeError(f"options must be None or a dict, got {options!r}")
            if "pose" in options:
                raise ValueError(
                    "reset() cannot place a real robot: a pose option is refused. Put the robot where you want it "
                    "by hand; a twin takes a pose on POST /sim/reset"
                )
            if options:
                raise ValueError(f"unknown reset option(s) {sorted(options, key=str)}; RobotinoReal takes none")
        try:
            self._stop_robot_or_raise()
            if self.twin and self.reset_twin:
                self._request("POST", "/sim/reset", {"seed": None if seed is None else int(seed)})
            elif self.lockstep:
                self._request("POST", "/sim/advance", {"samples": 1})
            else:
                time.sleep(self.sample_period)
            row = self._read_sample()
        except BaseException:
            self._stop_robot()
            raise
        self._samples[-1] = row
        obs = robot.epoch_observation(row[None])[self._obs_idx]
        return obs, self._info()

    def _stop_robot_or_raise(self) -> None:
        if self._keepalive is not None:
            self._keepalive.hold([0.0, 0.0, 0.0], 0.0)
        self._post([0.0, 0.0, 0.0])

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._closed:
            raise RuntimeError("the env is closed")
        if isinstance(action, np.ndarray) and action.size == 1:
            action = action.reshape(()).item()
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)) or not 0 <= action < 4:
            raise ValueError(f"action must be an integer in 0..3 (0 forward, 1 backward, 2 left, 3 right), got {action!r}")
        t0 = time.monotonic()
        try:
            self._run_epoch(self._velocity(int(action)))
        except BaseException:  # KeyboardInterrupt included: stop the robot, then let it propagate
            self._stop_robot()
            raise
        s = self._samples
        obs_full = robot.epoch_observation(s[1:])
        terms = robot.utility_terms(
            obs_full[0], None if self.currents is None else s[:, 1:4], s[:, 4:7], self._accel_unit
        )
        info = self._info()
        info["utility_terms"] = terms
        info["epoch_wall_s"] = time.monotonic() - t0
        return obs_full[self._obs_idx], robot.utility(terms), False, False, info

    def _info(self) -> dict[str, Any]:
        return {"currents": self.currents, "motor_terms": self.currents is not None, "twin": self.twin}

    def battery_voltage(self) -> float | None:
        """``/data/powermanagement``'s ``voltage`` (V), or None if the server gives none."""
        p = self._request("GET", "/data/powermanagement")
        v = p.get("voltage") if isinstance(p, dict) else None
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None

    def close(self) -> None:
        """Stop the robot (a zero velocity), the keep-alive and the connections. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._keepalive is not None:
            self._keepalive.stop()
        self._stop_robot()
        self._conn.close()
        if self._api2 is not None:
            self._api2.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _close_at_exit(ref: "weakref.ref[RobotinoRealEnv]") -> None:
    env = ref()
    if env is not None:
        env.close()


class _KeepAlive(threading.Thread):
    """Posts the held set-point every ``KEEPALIVE_S`` (scaled), zero once its hold has expired."""

    def __init__(self, env: RobotinoRealEnv) -> None:
        super().__init__(name="robotino-keepalive", daemon=True)
        self._conn = rest.Connection(env.host, env.port, env.timeout, env.sid)
        self._period = KEEPALIVE_S / env.time_scale
        self._cv = threading.Condition()
        self._velocity, self._until = [0.0, 0.0, 0.0], 0.0
        self._stopped = False
        self.failed_since: float | None = None
        self.last_error: str | None = None
        self.posts = 0

    def hold(self, velocity: list[float], until: float) -> None:
        with self._cv:
            self._velocity, self._until = list(velocity), until

    def stop(self) -> None:
        with self._cv:
            self._stopped = True
            self._cv.notify_all()
        self.join(timeout=2.0)
        self._conn.close()

    def run(self) -> None:
        next_t = time.monotonic()
        while True:
            with self._cv:
                if self._stopped:
                    return
                v = self._velocity if time.monotonic() < self._until else [0.0, 0.0, 0.0]
            try:
                self._conn.request("POST", "/data/omnidrive", v)
                self.posts += 1
                self.failed_since = None
            except Exception as exc:  # noqa: BLE001 (reported through failed_since to step)
                self.last_error = repr(exc)
                if self.failed_since is None:
                    self.failed_since = time.monotonic()
            next_t += self._period
            with self._cv:
                delay = next_t - time.monotonic()
                if delay < 0:  # fell behind (a slow request): post again at once, do not burst
                    next_t = time.monotonic()
                    delay = 0.0
                if not self._stopped:
                    self._cv.wait(delay)
