"""RobotinoReal-v1: the RobotinoBox task on a real Robotino (or its twin), over the robot's REST API.

``RobotinoRealEnv``'s ``info``, besides ``currents``, ``motor_terms``, ``twin``, ``utility_terms`` and
``epoch_wall_s``: what kept (or failed to keep) the robot moving in each step, None where it
cannot be known (the class docstring's Safety section says how the robot is kept and stopped).

- ``watchdog_stops``: stops of the robot's 200 ms watchdog in the epoch, from a wall-clock twin's
  ``/sim/state``; a robot's REST API does not report them (None), nor is it read from a lockstep
  twin, whose clock stands still between the env's requests (None);
- ``watchdog_gaps``: the client's own count of the same, on a robot too: gaps longer than 200 ms
  between two posts that reached the robot while a non-zero set-point was held (the posts'
  times as the client sees them, not the robot's; None in lockstep);
- ``keepalive_failures``: the keep-alive's posts that failed in the epoch (None in lockstep);
- ``hold_lapses``: the times the keep-alive stopped re-posting a set-point because its hold ran
  out (a blind controller), counted in the epoch that follows them;
- ``ir_beyond_table``: distance readings beyond API2's table in the epoch (None with ``ir_unit="V"``);
- ``twin_error``: the twin's error message where its simulation failed in the step, else None;
- ``halted``: the name of the signal (``"SIGTERM"``, ``"SIGHUP"``) after which the robot is held at
  zero, else None.
"""

from __future__ import annotations

import atexit
import contextlib
import threading
import time
import weakref
from typing import Any

import gymnasium as gym
import numpy as np

from robotino_env import rest, robot
from robotino_env.real_readings import IR_TABLE_MAX_M, SampleReader  # noqa: F401 (IR_TABLE_MAX_M: importable here)
from robotino_env.real_readings import is_number as _is_number
from robotino_env.real_safety import (  # noqa: F401 (the limits are importable here too)
    DEFAULT_HOLD_S, KEEPALIVE_S, MAX_HOLD_S, MIN_HOLD_S, SPEED_LIMIT, STOP_SIGNALS, ZERO, KeepAlive, SignalStop,
    check_settings as _check_settings,
)
from robotino_env.rest import SettingError, SettingsMessage



# The battery voltage. The REST API's page (wiki.openrobotino.org, "Rest api") gives
# /data/powermanagement's ``voltage`` no unit. Its fields (voltage, current, ext_power, num_chargers,
# batteryType, batteryLow, batteryLowShutdownCounter) are those of API2's power readings, whose
# ``voltage()`` is "Battery voltage in V" (API2's ``rec/robotino/api2/PowerManagement.h``; the robot's
# I/O board sends it as a float, ``rec/robotino3/iocom/tag/PowerSourceReadings.h``, both in the public
# API2 sources of github.com/BusHero/robotino_api2), so volts are likely; but the REST server's own
# source is not public, and public clients disagree (one ROS 2 monitor multiplies the value by 350,
# one reads values above 100 as millivolts: MoritzSchallenberg/Akku-Mointoring-System-Robotino,
# ``src/robotino_voltage_state_reader.cpp``). ``benchmarks.real`` shows it as unverified.


class RobotinoConnectionError(SettingsMessage, ConnectionError):
    """The robot (or twin) could not be reached for ``retry_s``. The message says whether a robot was
    ever reached, and so whether a stop could have been sent at all."""


class KeepAliveError(RuntimeError):
    """The keep-alive thread has stopped: nothing re-posts the set-point between two of the env's own
    posts, so the robot's watchdog would stop it in every epoch."""


class TwinError(RuntimeError):
    """The twin's simulation has failed (``/sim/state``'s ``error``): its readings no longer change."""


class RobotinoRealEnv(gym.Env):
    r"""The RobotinoBox task on a Festo Robotino over its REST API (images V4 and later).

    ## Description
    The same actions, channels (in the same order), epoch and utility as ``RobotinoBox-v4`` (and v0-v3), from one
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
    ``RobotinoBox``'s 16 channels, or 13 with ``currents=None``:

    - bumper: ``/data/bumper`` at the epoch's last sample (0/1);
    - M1-M3 (A): ``currents="api2"``: API2's ``Motor_motorCurrent`` through ctypes
      (``robotino_env.api2``); ``currents="sim"``: the twin's ``/sim/currents`` (refused against a
      robot), which are the twin's env's (``RobotinoBox-v4`` by default, ``--env``); ``currents=None``: **no motor channels and no motor terms in the utility**
      (``info["currents"]`` says so): no numbers are invented; ``currents="auto"`` (the default):
      "sim" on a twin (it says ``"twin": true`` in ``/data/controllerinfo``), "api2" on a robot where
      API2's library loads and connects, else a ``SettingError`` naming the choices;
    - accel_x/y/z (m/s^2): analog inputs 0-2 (the paper's add-on accelerometer) through
      ``accel_calibration`` (``rest.AccelCalibration``; its default is a choice, set your sensor's);
    - IR1-IR9 (V): ``/data/distancesensorarray`` read as metres and turned into volts through API2's
      Sharp table (``ir_unit="m"``, the default), or taken as volts (``ir_unit="V"``). The REST API
      documents no unit (see ``robotino_env.rest``). A reading farther than the table's 0.41 m cannot
      be one of its distances, and clamps to 0.30 V: the env warns at the first (a server that sends
      volts needs ``ir_unit="V"``) and counts them in ``info["ir_beyond_table"]``; with ``ir_unit="V"``
      it warns when the bumper is pressed in three epochs whose readings are all at most 0.45 (metres
      read as volts: nothing in range).

    Each sample is clipped to the observation bounds, as in the simulation.

    ## Rewards
    The paper's utility, ``robot.utility_terms`` (``info["utility_terms"]``), without motor terms when
    ``currents=None``.

    ## Starting State
    ``reset`` stops the robot and reads one sample at rest. It cannot place a robot: a ``pose``
    option is refused. Against a twin (``reset_twin=True``) it resets the twin's simulation with
    the seed (``POST /sim/reset``), so that ``RobotinoReal-v1`` and the twin's ``RobotinoBox`` start alike.

    ## Episode End
    Never terminated. Truncated only when the twin's simulation has failed in the step
    (``info["twin_error"]``; the samples after the failure repeat the last one read); the next
    ``step`` raises ``TwinError`` until ``reset``.

    ## Info
    ``currents``, ``motor_terms``, ``twin``, ``utility_terms``, ``epoch_wall_s``, and what kept (or failed
    to keep) the robot moving: the module docstring lists the keys.

    ## Safety
    The robot is sent a zero velocity on ``close()``, on any exception inside ``step`` (and
    ``reset``), on KeyboardInterrupt, on SIGTERM and SIGHUP, and at interpreter exit (``atexit``).

    - The keep-alive re-posts a set-point only for ``hold_s`` after the controller's last sign of
      sight: the start of the epoch, or a sample it has read. Between epochs that bridges the
      controller's work; a controller whose read hangs, or that stops stepping, is blind, and the
      keep-alive sends zero ``hold_s`` after the last sample it read. ``hold_s`` lies in
      [``MIN_HOLD_S``, ``MAX_HOLD_S``] = [0.1, 0.5] s (default 0.3 s): at most one epoch of blind travel.
    - A keep-alive thread that has died, or that has not reached the robot for ``retry_s``, makes
      ``step`` raise (``KeepAliveError``, ``RobotinoConnectionError``).
    - SIGTERM and SIGHUP: created on the main thread, the env installs a handler for each (restored
      by ``close()``; a signal set to be ignored, as SIGHUP under ``nohup``, is left so). The handler
      sends zero on a connection of its own, holds the robot at zero until ``reset`` (a ``step`` in
      progress, and any later one, runs its epoch at zero velocity, ``info["halted"]`` says so),
      then hands the signal on: to the handler that was there before, or, where that was the
      default, to the default action (the process ends, killed by the signal).
    - A lost connection is retried for ``retry_s``, then ``step`` raises ``RobotinoConnectionError``.
    - ``speed`` must be at most ``max_speed`` (<= ``SPEED_LIMIT``, 0.4 m/s), and no command faster
      than ``max_speed`` leaves the env. If the process dies, the robot's own 200 ms watchdog stops it.

    ## Arguments
    - ``host`` (required), ``port=80``; ``time_scale=1.0`` (against a wall-clock twin, its
      ``--time-scale``; refused against a robot); ``currents="auto"`` ("auto", "api2", "sim" or None);
      ``api2_library`` (path of ``librec_robotino_api2_c``; None: the usual names);
      ``speed=0.15`` m/s, ``max_speed=0.3`` m/s; ``ir_unit="m"``; ``accel_calibration`` (None:
      ``rest.DEFAULT_ACCEL_CALIBRATION``); ``utility_accel_unit="g"``; ``reset_twin=True``;
      ``timeout=1.0`` s per request; ``retry_s=3.0``; ``hold_s=0.3``; ``sid="robotino_env"``;
      ``lockstep_reads="advance"`` ("advance" or "data"; a lockstep twin only, see above);
      ``stop_on_signals=True`` (the SIGTERM and SIGHUP handlers, see Safety); ``token`` (a twin bound
      off loopback: the token it printed, sent as ``Authorization: Bearer``; None for a robot).

    A setting that is invalid, or does not fit the robot or twin at hand, raises ``rest.SettingError``
    (a ValueError); its ``render(names)`` names the settings as a caller's command line does.

    Registered as ``RobotinoReal-v1`` with ``nondeterministic=True`` and ``max_episode_steps=9600``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        host: str,
        port: int = 80,
        time_scale: float = 1.0,
        currents: str | None = "auto",
        api2_library: str | None = None,
        speed: float = robot.SPEED,
        max_speed: float = 0.3,
        ir_unit: str = "m",
        accel_calibration: rest.AccelCalibration | None = None,
        utility_accel_unit: str = "g",
        reset_twin: bool = True,
        timeout: float = 1.0,
        retry_s: float = 3.0,
        hold_s: float = DEFAULT_HOLD_S,
        sid: str = "robotino_env",
        lockstep_reads: str = "advance",
        stop_on_signals: bool = True,
        token: str | None = None,
    ) -> None:
        self._closed = True  # until the connection exists: close() and __del__ have nothing to do
        _check_settings(dict(host=host, port=port, currents=currents, speed=speed, max_speed=max_speed,
                             time_scale=time_scale, timeout=timeout, retry_s=retry_s, hold_s=hold_s, ir_unit=ir_unit,
                             lockstep_reads=lockstep_reads, utility_accel_unit=utility_accel_unit))  # fmt: skip
        self.host, self.port, self.time_scale = host, port, float(time_scale)
        self.speed, self.max_speed = float(speed), float(max_speed)
        self.ir_unit, self.reset_twin, self.lockstep_reads = ir_unit, bool(reset_twin), lockstep_reads
        self.calibration = accel_calibration or rest.DEFAULT_ACCEL_CALIBRATION
        self._accel_unit = robot.G0 if utility_accel_unit == "g" else 1.0
        self.timeout, self.retry_s, self.hold_s, self.sid = float(timeout), float(retry_s), float(hold_s), sid
        self._lock = threading.Lock()  # the main thread's connection
        self.token = token  # a twin's off-loopback token (Authorization: Bearer); None for a robot
        self._conn = rest.Connection(host, port, self.timeout, sid, token)
        self._closed = False
        self._reached = False  # whether any request has been answered: a robot or twin is there
        self._keepalive: KeepAlive | None = None
        self._signals: SignalStop | None = None
        self._api2 = None
        self._halted: str | None = None  # the signal after which the robot is held at zero
        self._twin_error: str | None = None
        self._watchdog_stops = 0  # the twin's count at the last read of /sim/state
        try:
            self._connect(currents, api2_library)
        except BaseException:
            self.close()
            raise
        if stop_on_signals:
            self._signals = SignalStop(self)
        atexit.register(_close_at_exit, weakref.ref(self))

    def _connect(self, currents: str | None, api2_library: str | None) -> None:
        host, port = self.host, self.port
        info = self._request("GET", "/data/controllerinfo")
        self.twin = isinstance(info, dict) and info.get("twin") is True
        self.lockstep = self.twin and info.get("clock") == "lockstep"
        if self.time_scale != 1.0 and not self.twin:
            raise SettingError(f"{{time_scale}} {self.time_scale:g} is for a twin; {host}:{port} is a robot: set "
                               f"{{time_scale=1}}")  # fmt: skip
        if self.twin and not self.lockstep and float(info.get("time_scale", 1.0)) != self.time_scale:
            ts = info.get("time_scale")
            raise SettingError(f"the twin at {host}:{port} runs at time scale {ts}: set {{time_scale={ts}}}")
        if currents == "auto":
            currents = "sim" if self.twin else self._auto_api2(api2_library)
        elif currents == "sim" and not self.twin:
            raise SettingError(f'{{currents="sim"}} reads a twin\'s simulated currents; {host}:{port} is a robot: set '
                               f'{{currents}} to "api2" or None')  # fmt: skip
        elif currents == "api2":
            from robotino_env.api2 import Api2Currents

            self._api2 = Api2Currents(host, library=api2_library)
        self.currents = currents
        self._reader = SampleReader(currents, self._api2, self.calibration, self.ir_unit)
        self._read_paths = ("/data/bumper", "/data/distancesensorarray", "/data/analoginputarray") + (
            ("/sim/currents",) if currents == "sim" else ()
        )
        self.channel_names = robot.channel_names(currents is not None)
        self._obs_idx = robot.channel_indices(currents is not None)
        self.action_names = robot.ACTION_NAMES
        self.action_space = robot.action_space()
        self.observation_space = robot.observation_space(currents is not None)
        self.sample_period = 1.0 / robot.SAMPLE_RATE / self.time_scale  # wall seconds per 10 Hz sample
        self._samples = np.zeros((robot.SAMPLES_PER_EPOCH + 1, len(robot.CHANNEL_NAMES)))
        if not self.lockstep:
            self._keepalive = KeepAlive(self)
            self._keepalive.start()

    def _auto_api2(self, api2_library: str | None) -> str:
        """``currents="auto"`` on a robot: "api2" where its library loads and connects, else an error."""
        from robotino_env.api2 import Api2Currents, Api2Error

        try:
            self._api2 = Api2Currents(self.host, library=api2_library)
        except Api2Error as exc:
            raise SettingError(
                f'{{currents="auto"}}: {self.host}:{self.port} is a robot, and API2, which gives its motor currents, '
                f"did not load ({exc.template}). Set {{currents}} to one of: \"api2\" (API2's library, named "
                f"with {{api2_library}}), None (no motor channels, and no motor terms in the utility); "
                f'"sim" is only for a twin'
            ) from exc
        return "api2"

    # ------------------------------------------------------------------ HTTP with a bounded retry
    def _request(self, method: str, path: str, body: Any = None, retry_s: float | None = None,
                 json_answer: bool = True) -> Any:  # fmt: skip
        retry = self.retry_s if retry_s is None else retry_s
        deadline = time.monotonic() + retry
        while True:
            try:
                with self._lock:
                    got = self._conn.request(method, path, body, json_answer)
                self._reached = True
                return got
            except rest.RestError:  # an answer, if a refusal: something is there
                self._reached = True
                raise
            except ConnectionError as exc:
                if time.monotonic() >= deadline:
                    raise self._unreachable(exc, retry) from exc
                time.sleep(min(0.05, max(deadline - time.monotonic(), 0.0)))

    def _unreachable(self, exc: Exception, retry_s: float) -> RobotinoConnectionError:
        where = f"http://{self.host}:{self.port}"
        if not self._reached:
            return RobotinoConnectionError(
                f"could not reach a robot or twin at {where} in {retry_s:g} s ({exc}): nothing was sent to "
                f"it. Is it on, and are {{host}} and {{port}} right?"
            )
        return RobotinoConnectionError(
            f"lost the connection to {where} for {retry_s:g} s ({exc}); the robot's own watchdog stops it "
            f"200 ms after the last command that reached it (a zero velocity is sent as well, if the connection "
            f"comes back within a second)"
        )

    def _velocity(self, action: int) -> list[float]:
        v = self.speed * robot.ACTION_DIRECTIONS[action]
        norm = float(np.hypot(*v))
        if norm > self.max_speed:  # never reached with speed <= max_speed; a second guard
            v = v * (self.max_speed / norm)
        return [float(v[0]), float(v[1]), 0.0]

    def _post(self, velocity: Any) -> None:
        """The set-point through the main connection; zero while the robot is held (a signal)."""
        v = list(ZERO) if self._halted else list(velocity)
        self._request("POST", "/data/omnidrive", v, json_answer=False)
        if self._halted and any(v):  # a signal came while this post was on its way: zero goes last
            v = list(ZERO)
            self._request("POST", "/data/omnidrive", v, json_answer=False)
        if self._keepalive is not None:
            self._keepalive.note_post(v)

    def _stop_robot(self) -> None:
        """Best effort: a zero velocity, with a short retry; never raises. Nothing is sent where no robot
        has ever answered."""
        if self._keepalive is not None:
            self._keepalive.hold(ZERO, 0.0)
        if not self._reached:
            return
        try:
            self._request("POST", "/data/omnidrive", list(ZERO), retry_s=min(self.retry_s, 1.0), json_answer=False)
        except Exception:  # noqa: BLE001 (the robot's watchdog is the last resort)
            pass

    @property
    def closed(self) -> bool:
        """Whether ``close()`` has run (or the env never connected)."""
        return self._closed

    def halt(self, reason: str) -> None:
        """Hold the robot at zero from now until ``reset`` (a termination signal): the keep-alive posts
        zero, and so does this, at once, on a connection of its own (the main thread may be inside a
        request on its own connection, holding its lock). Never raises."""
        self._halted = reason
        if self._keepalive is not None:
            self._keepalive.halt()
        conn = rest.Connection(self.host, self.port, min(self.timeout, 0.5), self.sid, self.token)
        try:
            conn.request("POST", "/data/omnidrive", list(ZERO), json_answer=False)
        except Exception:  # noqa: BLE001 (the keep-alive posts zero within 50 ms; the watchdog stops it in 200)
            pass
        finally:
            conn.close()

    # ------------------------------------------------------------------ sensors
    def _read_sample(self) -> np.ndarray:
        """One sample through the robot's endpoints: a GET each (and the twin's ``/sim/currents``)."""
        return self._sample_from({p: self._request("GET", p) for p in self._read_paths})

    def _sample_from(self, bodies: dict[str, Any]) -> np.ndarray:
        """The sample (16,) from the bodies of ``self._read_paths``, however they came (a GET each, or
        a lockstep twin's ``/sim/advance`` readings): one parser, one set of checks (``SampleReader``)."""
        return self._reader.sample(bodies)

    def _check_keepalive(self) -> None:
        ka = self._keepalive
        if ka is None:
            return
        if not ka.is_alive():
            raise KeepAliveError(
                f"the keep-alive thread has stopped ({ka.died or 'it was stopped'}): nothing re-posts the set-point "
                f"between epochs' starts, so the robot's watchdog would stop it 200 ms into every epoch. The robot "
                f"is sent zero; a new env starts a new keep-alive (python -m benchmarks.real: --resume the run)"
            )
        if ka.failed_since is not None and time.monotonic() - ka.failed_since > self.retry_s:
            raise RobotinoConnectionError(
                f"the keep-alive's posts to http://{self.host}:{self.port} have failed for {self.retry_s:g} s (the "
                f"last: {ka.last_error}); the robot's watchdog stops it 200 ms after the last command that reached it"
            )

    def _twin_failure(self) -> str | None:
        """The twin's error message where its simulation has failed (``/sim/state``), else None."""
        try:
            return self._sim_state(count=False)[1]
        except Exception:  # noqa: BLE001 (no state: not known to have failed)
            return None

    def _run_epoch(self, velocity: list[float]) -> str | None:
        """One epoch's samples into ``self._samples``; the twin's error message where its simulation
        failed in it (the later samples then repeat the last one read), else None."""
        s = self._samples
        s[0] = s[-1]
        i = 0
        try:
            if self.lockstep:
                for i in range(robot.SAMPLES_PER_EPOCH):
                    self._post(velocity)  # the keep-alive, in the twin's own time, through the robot's endpoint
                    s[i + 1] = self._lockstep_sample()
                return None
            ka = self._keepalive
            hold = self.hold_s / self.time_scale
            self._check_keepalive()
            ka.hold(velocity, time.monotonic() + hold)
            self._post(velocity)
            t0 = time.monotonic()
            for i in range(robot.SAMPLES_PER_EPOCH):
                wait = t0 + (i + 1) * self.sample_period - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
                self._check_keepalive()
                s[i + 1] = self._read_sample()
                ka.hold(velocity, time.monotonic() + hold)  # the controller has seen this sample: hold on
            return None
        except rest.RestError:  # refused: a robot's bad answer, or a twin whose simulation has failed
            error = self._twin_failure()
            if error is None:
                raise
            s[i + 1 :] = s[i]
            return error

    def _lockstep_sample(self) -> np.ndarray:
        if self.lockstep_reads == "advance":  # the sample's bodies in /sim/advance's answer
            got = self._request("POST", "/sim/advance", {"samples": 1, "read": list(self._read_paths)})
            readings = got.get("readings") if isinstance(got, dict) else None
            if not isinstance(readings, list) or len(readings) != 1 or not isinstance(readings[0], dict) \
                    or set(readings[0]) != set(self._read_paths):  # fmt: skip
                raise rest.RestError(f"/sim/advance must answer one sample's {self._read_paths}, got {got!r}")
            return self._sample_from(readings[0])
        self._request("POST", "/sim/advance", {"samples": 1})
        return self._read_sample()

    def _twin_state(self) -> tuple[int | None, str | None]:
        """A wall-clock twin's watchdog stops since the last call, and its error (None, None elsewhere)."""
        return (None, None) if self.lockstep else self._sim_state(count=True)

    def _sim_state(self, count: bool) -> tuple[int | None, str | None]:
        """The twin's watchdog stops since the last counted call (``count``) and its error; (None, None) on a robot."""
        if not self.twin:
            return None, None
        state = self._request("GET", "/sim/state")
        if not isinstance(state, dict) or (count and not _is_number(state.get("watchdog_stops"))):
            raise rest.RestError(f"/sim/state must give watchdog_stops, got {state!r}")
        stops = None
        if count:
            total = int(state["watchdog_stops"])
            stops, self._watchdog_stops = total - self._watchdog_stops, total
        error = state.get("error")
        return stops, None if error is None else str(error)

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
        self._halted = None
        if self._keepalive is not None:
            self._keepalive.resume()
        try:
            self._check_keepalive()
            try:
                self._stop_robot_or_raise()
            except rest.RestError:  # a twin whose simulation has failed refuses commands until its reset
                if not (self.twin and self.reset_twin and self._twin_failure() is not None):
                    raise
            if self.twin and self.reset_twin:
                self._request("POST", "/sim/reset", {"seed": None if seed is None else int(seed)})
            elif self.lockstep:
                self._request("POST", "/sim/advance", {"samples": 1})
            else:
                time.sleep(self.sample_period)
            # the twin's state: its watchdog count to start from, and whether its simulation works
            self._twin_error = self._twin_state()[1] if self.twin and not self.lockstep else self._twin_failure()
            if self._twin_error is not None:
                raise TwinError(f"the twin at {self.host}:{self.port} has failed ({self._twin_error}), and reset did "
                                f"not reset it (reset_twin=False): POST /sim/reset to it")  # fmt: skip
            row = self._read_sample()
        except BaseException:
            self._stop_robot()
            raise
        self._samples[-1] = row
        self._epoch_counts()  # the counts start here
        obs = robot.epoch_observation(row[None])[self._obs_idx]
        return obs, self._info()

    def _stop_robot_or_raise(self) -> None:
        if self._keepalive is not None:
            self._keepalive.hold(ZERO, 0.0)
        self._post(ZERO)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._closed:
            raise RuntimeError("the env is closed")
        if self._twin_error is not None:
            raise TwinError(f"the twin's simulation has failed ({self._twin_error}); reset() to go on")
        if isinstance(action, np.ndarray) and action.size == 1:
            action = action.reshape(()).item()
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)) or not 0 <= action < 4:
            raise ValueError(f"action must be an integer in 0..3 (0 forward, 1 backward, 2 left, 3 right), got {action!r}")
        t0 = time.monotonic()
        try:
            error = self._run_epoch(self._velocity(int(action)))
            stops, state_error = self._twin_state() if error is None else (None, error)
            error = error or state_error
            if error is not None:  # the readings stopped changing: stop the robot, end the episode
                self._twin_error = error
                self._stop_robot()
        except BaseException:  # KeyboardInterrupt included: stop the robot, then let it propagate
            self._stop_robot()
            raise
        s = self._samples
        obs_full = robot.epoch_observation(s[1:])
        terms = robot.utility_terms(
            obs_full[0], None if self.currents is None else s[:, 1:4], s[:, 4:7], self._accel_unit
        )
        if self.ir_unit == "V":
            self._reader.check_volts(s[1:])
        info = self._info()
        info["utility_terms"] = terms
        info["epoch_wall_s"] = time.monotonic() - t0
        info["watchdog_stops"] = stops
        info.update(self._epoch_counts())
        info["twin_error"] = error
        return obs_full[self._obs_idx], robot.utility(terms), False, error is not None, info

    def _epoch_counts(self) -> dict[str, int | None]:
        """The keep-alive's and the distance check's counts since the last call."""
        out: dict[str, int | None] = {"watchdog_gaps": None, "keepalive_failures": None, "hold_lapses": None}
        ka = self._keepalive
        if ka is not None:
            out.update(ka.take_counts())
        out["ir_beyond_table"] = self._reader.take_ir_beyond()
        return out

    def _info(self) -> dict[str, Any]:
        return {"currents": self.currents, "motor_terms": self.currents is not None, "twin": self.twin,
                "halted": self._halted}  # fmt: skip

    def battery_voltage(self) -> float | None:
        """``/data/powermanagement``'s ``voltage``, or None if the server gives none. Its unit is not
        settled (likely volts; the sources: this module's note on the battery voltage). The twin
        serves a constant 24.0."""
        p = self._request("GET", "/data/powermanagement")
        v = p.get("voltage") if isinstance(p, dict) else None
        return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None

    def close(self) -> None:
        """Stop the robot (a zero velocity), the keep-alive and the connections; give back the signal
        handlers. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if self._signals is not None:
            self._signals.restore()
        if self._keepalive is not None:
            self._keepalive.stop()
        self._stop_robot()
        self._conn.close()
        if self._api2 is not None:
            self._api2.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()


def _close_at_exit(ref: "weakref.ref[RobotinoRealEnv]") -> None:
    env = ref()
    if env is not None:
        env.close()
