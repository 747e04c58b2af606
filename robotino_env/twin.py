"""A RobotinoBox simulation that speaks the Robotino's REST API: the twin of a real robot.

    python -m robotino_env.twin --port 8080 [--time-scale 1.0] [--clock wall|lockstep]
                                [--env RobotinoBox-v1] [--env-kwargs JSON] [--seed S]

The robot's endpoints (``robotino_env.rest``) live under ``/data/``; the simulation's own
controls under ``/sim/``:

- ``POST /sim/reset`` ``{"seed": int|null, "pose": [x, y, yaw]|null}``: RobotinoBox's reset.
- ``POST /sim/advance`` ``{"samples": n}``: advance n 10 Hz samples (lockstep clock only; 409 else).
  With ``"read": [paths]`` (among ``/data/bumper``, ``/data/distancesensorarray``,
  ``/data/analoginputarray``, ``/data/odometry``, ``/sim/currents``) it also answers
  ``"readings"``: for each sample, ``{path: the body GET path serves}``, made by the same route
  handlers right after that sample (RobotinoReal-v1 reads a lockstep twin so: one round trip
  instead of four per sample).
- ``GET /sim/currents``: the latest sample's motor currents M1-M3 in A (the REST API has none).
- ``GET /sim/state``: simulated time, pose, wheel set-points, watchdog stops, clock.
- ``GET /sim/log``: the last 1,000 omnidrive commands and watchdog stops (simulated and wall time).

**Clock.** ``wall``: a thread advances the simulation one 10 Hz sample at a time as
``--time-scale`` times the wall clock passes; a sample is simulated once its 100 ms have passed,
so readings lag the clock by up to one sample (plus the time to simulate it). ``lockstep``: the
simulation advances only on ``/sim/advance``, so a test is the same on a loaded machine.

**Drive.** An omnidrive command ``[vx, vy, omega]`` becomes wheel set-points (API2's inverse
kinematics, ``robot.wheel_speeds``) at the physics step of its arrival (its simulated time, rounded
up to the 5 ms grid), and reaches the servos along RobotinoBox's ramp (``drive.ramp_share``) from
the set-point the wheels had then. A command equal to the current one only feeds the watchdog.
200 ms of simulated time without a command (``rest.WATCHDOG_S``) set the set-points to zero, as on
the robot. With the commands at the epoch boundaries, this is RobotinoBox's ``step``, number for
number (``tests/test_twin.py``).

**Sensors** (each from the latest 10 Hz sample, means over its 100 ms as in RobotinoBox): bumper;
distances in m through API2's table (``rest.ir_distance``); the accelerometer on analog inputs 0-2
through ``rest.DEFAULT_ACCEL_CALIBRATION``; odometry integrated from the simulated wheel speeds at
every physics step (API2's forward kinematics); power management with a constant 24.0 V
(**choice**: no battery model).

**Server.** The standard library's ``ThreadingHTTPServer`` (HTTP/1.1, keep-alive): one thread per
client, no dependency to install, and enough for one robot's traffic (``benchmarks.real``
measures it); a framework would add a dependency for no feature the twin needs. The request line
and headers are parsed by the twin's handler, not by ``BaseHTTPRequestHandler.parse_request``
(whose ``email.parser`` was half of a request's time), and each answer leaves in one write. A
malformed request (bad JSON, NaN or infinity, wrong length or types) gets a 400 with
``{"error": ...}`` and changes nothing; an unknown path 404, a wrong method 405; a request line or
headers the twin cannot parse a JSON 400 (414, 431, 505) and the connection closed.
"""

from __future__ import annotations

import argparse
import collections
import email.utils
import json
import math
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import urlsplit

import gymnasium as gym
import numpy as np

import robotino_env  # noqa: F401 (registers the envs)
from robotino_env import rest, robot
from robotino_env.drive import ramp_share
from robotino_env.robotino_box import RobotinoBoxEnv, SimulationError

_MAX_BODY = 65536
_LOG_LEN = 1000


class BadRequest(ValueError):
    """A request the twin refuses with 400 (it changes nothing)."""


class TwinSimulation:
    """RobotinoBox advanced one 10 Hz sample at a time, with set-points at any physics step.

    Thread-safe: every method takes ``self.lock``.

    :param env_id: a registered RobotinoBox id.
    :param env_kwargs: its keyword arguments (``epoch_duration`` and ``sample_rate`` stay the robot's).
    :param clock: "wall" or "lockstep".
    :param time_scale: simulated seconds per wall second (wall clock only), > 0.
    """

    def __init__(self, env_id: str = "RobotinoBox-v1", env_kwargs: dict[str, Any] | None = None,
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
        if env.drive.dead_time > 0.0:
            raise ValueError(
                f"the twin does not model a drive's dead time yet ({env.drive.name}: {env.drive.dead_time:g} s, the "
                f"identified v2 drive); serve drive='v1' or 'v0'"
            )
        self.env_id, self.env_kwargs, self.env = env_id, dict(env_kwargs or {}), env
        self.clock, self.time_scale = clock, float(time_scale)
        self.dt = float(env.model.opt.timestep)
        self.nsub = env.n_substeps
        self.ramp_time = env.drive.ramp_time
        self.watchdog_steps = int(round(rest.WATCHDOG_S / self.dt))
        self.lock = threading.RLock()
        self.log: collections.deque = collections.deque(maxlen=_LOG_LEN)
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
        with self.lock:
            self.env.reset(seed=seed, options=None if pose is None else {"pose": pose})
            self.error: str | None = None
            self.steps = self.nsub  # physics steps since reset: the settling sample has run
            self.sample = self.env.last_sample
            self.target = np.zeros(3)  # wheel set-points commanded (rad/s)
            self.start = np.zeros(3)  # where the current ramp started
            self.current = np.zeros(3)  # the set-points of the last physics step
            self.k_since = 1 << 30  # physics steps since the last change (the settle ran at rest)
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

    def _wall_step(self) -> int:
        return int(math.floor((time.monotonic() - self._wall0) * self.time_scale / self.dt))

    def omnidrive(self, vx: float, vy: float, omega: float, sid: str = "") -> None:
        """Take a command now: wheel set-points from the next physics step on."""
        with self.lock:
            step = self.steps if self.clock == "lockstep" else max(self.steps, self._wall_step())
            wheels = robot.wheel_speeds(np.array([vx, vy]), omega)
            self.pending.append((step, wheels))
            self.command = (vx, vy, omega)
            self.log.append({"kind": "omnidrive", "time": step * self.dt, "wall": time.time(),
                             "v": [vx, vy, omega], "sid": sid})  # fmt: skip

    # ------------------------------------------------------------------ physics
    def _change(self, wheels: np.ndarray) -> None:
        if np.array_equal(wheels, self.target):
            return
        done = self.ramp_time <= 0.0 or min(self.k_since * self.dt / self.ramp_time, 1.0) == 1.0
        self.start = self.target.copy() if done else self.current.copy()
        self.target = np.array(wheels, dtype=np.float64)
        self.k_since = 0

    def _control(self) -> np.ndarray:
        """The set-points of the next sample's physics steps, commands and watchdog applied."""
        ctrl = np.empty((self.nsub, 3))
        s0, pos = self.steps, 0
        while pos < self.nsub:
            j = s0 + pos
            while self.pending and self.pending[0][0] <= j:
                k, wheels = self.pending.pop(0)
                self.last_command = k
                self._change(wheels)
            deadline = self.last_command + self.watchdog_steps
            if j >= deadline and np.any(self.target != 0.0):
                self._change(np.zeros(3))
                self.watchdog_stops += 1
                self.command = (0.0, 0.0, 0.0)
                self.log.append({"kind": "watchdog", "time": j * self.dt, "wall": time.time(), "v": [0.0, 0.0, 0.0]})
            end = self.nsub
            if self.pending:
                end = min(end, self.pending[0][0] - s0)
            if j < deadline:
                end = min(end, deadline - s0)
            n = max(end - pos, 1)
            share = ramp_share(self.ramp_time, self.dt, self.k_since + 1, n)
            ctrl[pos : pos + n] = share[:, None] * (self.target - self.start) + self.start
            self.k_since += n
            pos += n
        self.current = ctrl[-1].copy()
        return ctrl

    def _advance_one(self) -> None:
        if self.error is not None:
            raise SimulationError(f"the simulation was refused ({self.error}); POST /sim/reset")
        ctrl = self._control()
        try:
            sample, wheels = self.env.simulate_sample(ctrl)
        except SimulationError as exc:
            self.error = str(exc)
            raise
        self.steps += self.nsub
        self.samples_done += 1
        self.sample = sample
        # odometry: the wheels' body velocity after each physics step, integrated in the odometry frame
        v = robot.body_velocity(wheels)
        rot = self.odometry[2] + np.cumsum(v[:, 2]) * self.dt
        heading = np.concatenate([[self.odometry[2]], rot[:-1]])
        c, s = np.cos(heading), np.sin(heading)
        self.odometry[0] += float(np.sum(c * v[:, 0] - s * v[:, 1]) * self.dt)
        self.odometry[1] += float(np.sum(s * v[:, 0] + c * v[:, 1]) * self.dt)
        self.odometry[2] = float(math.remainder(rot[-1], 2 * math.pi))
        self.odometry[3:6] = v[-1]
        self.seq += 1

    def advance(self, samples: int, read: Any = None) -> list[Any]:
        """Lockstep: advance ``samples`` 10 Hz samples.

        :param read: None, or a function called under the lock after each sample (the readings of
            that sample: ``/sim/advance``'s ``read``); its results are returned, one per sample.
        """
        with self.lock:
            if self.clock != "lockstep":
                raise RuntimeError("the twin runs on the wall clock; /sim/advance is for --clock lockstep")
            out = []
            for _ in range(samples):
                self._advance_one()
                if read is not None:
                    out.append(read())
            return out

    def _run_wall_clock(self) -> None:
        period = self.nsub * self.dt / self.time_scale
        while not self._stop.is_set():
            with self.lock:
                due = self._wall_step() // self.nsub * self.nsub
                try:
                    while self.steps + self.nsub <= due and self.error is None:
                        self._advance_one()
                        # how long after its 100 ms ended (scaled) this sample was simulated
                        self.lateness.append(time.monotonic() - self._wall0 - self.steps * self.dt / self.time_scale)
                except SimulationError:
                    pass  # kept in self.error, reported by every request until /sim/reset
                wait = (self.steps + self.nsub) * self.dt / self.time_scale + self._wall0 - time.monotonic()
            self._stop.wait(min(max(wait, 0.0), period))

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    # ------------------------------------------------------------------ readings
    def reading(self, key: str) -> Any:
        """What one REST endpoint serves, from the latest sample (read under the lock: consistent)."""
        with self.lock:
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
        with self.lock:
            q = self.env.data.qpos
            yaw = math.atan2(2.0 * (q[3] * q[6] + q[4] * q[5]), 1.0 - 2.0 * (q[5] * q[5] + q[6] * q[6]))
            info = {"x_position": float(q[0]), "y_position": float(q[1]), "yaw": yaw}
            return {
                "time": self.sim_time, "clock": self.clock, "time_scale": self.time_scale,
                "samples": self.samples_done, "pose": info, "command": list(self.command),
                "wheel_setpoints": self.current.tolist(), "watchdog_stops": self.watchdog_stops,
                "error": self.error, "env": self.env_id,
            }  # fmt: skip


# ---------------------------------------------------------------------- HTTP
def _finite_number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise BadRequest(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _parse_json(body: bytes) -> Any:
    def refuse(name: str) -> None:
        raise BadRequest(f"{name} is not a number the twin accepts")

    try:
        return json.loads(body.decode("utf-8"), parse_constant=refuse)
    except BadRequest:
        raise
    except (ValueError, UnicodeDecodeError) as exc:
        raise BadRequest(f"the body is not JSON: {exc}") from None


def parse_omnidrive(body: bytes) -> tuple[float, float, float]:
    """``[vx, vy, omega]`` (raw text or JSON; also ``{"vx", "vy", "omega"}``) as three finite floats."""
    data = _parse_json(body)
    if isinstance(data, dict):
        if set(data) != {"vx", "vy", "omega"}:
            raise BadRequest(f'omnidrive takes [vx, vy, omega] or {{"vx", "vy", "omega"}}, got keys {sorted(data)}')
        data = [data["vx"], data["vy"], data["omega"]]
    if not isinstance(data, list) or len(data) != 3:
        raise BadRequest(f"omnidrive takes [vx, vy, omega] (m/s, m/s, rad/s), got {data!r}")
    vx, vy, om = (_finite_number(v, n) for v, n in zip(data, ("vx", "vy", "omega")))
    return vx, vy, om


_REASONS = {200: "OK", 400: "Bad Request", 404: "Not Found", 405: "Method Not Allowed", 409: "Conflict",
            414: "URI Too Long", 431: "Request Header Fields Too Large", 500: "Internal Server Error",
            505: "HTTP Version Not Supported"}  # fmt: skip
_MAX_LINE = 8192  # bytes of a request line or a header line
_MAX_HEADERS = 100


class _Handler(BaseHTTPRequestHandler):
    """HTTP/1.1 with keep-alive, parsed here rather than by ``BaseHTTPRequestHandler.parse_request``.

    The base class parses headers through ``email.parser`` and writes the status line, each header
    and the body separately: about half of a request's time on the twin (profiled). Here the request
    line and the headers are split by hand (names case-insensitive; ``Content-Length``,
    ``Connection``, ``Expect: 100-continue`` are the ones read), and an answer leaves in one write.
    Every error answer is JSON, as the API's; a request whose body cannot be delimited (a bad or
    missing ``Content-Length``, ``Transfer-Encoding``) is answered and its connection closed.
    """

    protocol_version = "HTTP/1.1"
    server: "TwinServer"

    def setup(self) -> None:
        super().setup()
        # no delay for small answers (Nagle's algorithm against the client's delayed ACK costs 40 ms)
        self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.req_headers: dict[str, str] = {}
        with self.server.clients_lock:
            self.server.clients.add(self.connection)

    def finish(self) -> None:
        with self.server.clients_lock:
            self.server.clients.discard(self.connection)
        super().finish()

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 (the base class's name)
        if self.server.verbose:
            super().log_message(format, *args)

    # ------------------------------------------------------------------ the HTTP layer
    def handle_one_request(self) -> None:
        self.close_connection = True
        try:
            line = self.rfile.readline(_MAX_LINE + 1)
        except OSError:
            return
        if not line:
            return
        self.requestline = line.decode("latin-1").rstrip("\r\n")
        self.command, self.request_version = "", "HTTP/1.1"
        if len(line) > _MAX_LINE:
            self._send(414, {"error": f"the request line is longer than {_MAX_LINE} bytes"})
            return
        parts = self.requestline.split()
        if len(parts) != 3 or not parts[2].startswith("HTTP/"):
            self._send(400, {"error": f"bad request line {self.requestline[:200]!r}"})
            return
        method, self.path, version = parts
        self.command = method
        if version not in ("HTTP/1.1", "HTTP/1.0"):
            self._send(505, {"error": f"the twin speaks HTTP/1.1 and 1.0, not {version[:20]!r}"})
            return
        self.request_version = version
        headers: dict[str, str] = {}
        for _ in range(_MAX_HEADERS + 1):
            h = self.rfile.readline(_MAX_LINE + 1)
            if h in (b"\r\n", b"\n", b""):
                break
            name, sep, value = h.decode("latin-1").partition(":")
            if len(h) > _MAX_LINE or not sep or not name.strip():
                self._send(431 if len(h) > _MAX_LINE else 400, {"error": f"bad header line {h[:100]!r}"})
                return
            headers[name.strip().lower()] = value.strip()
        else:
            self._send(431, {"error": f"more than {_MAX_HEADERS} headers"})
            return
        self.req_headers = headers
        conn = headers.get("connection", "").lower()
        self.close_connection = conn == "close" if version == "HTTP/1.1" else conn != "keep-alive"
        if "transfer-encoding" in headers:
            self.close_connection = True
            self._send(400, {"error": "the twin takes bodies with a Content-Length, not a Transfer-Encoding"})
            return
        if headers.get("expect", "").lower() == "100-continue" and version == "HTTP/1.1":
            self.wfile.write(b"HTTP/1.1 100 Continue\r\n\r\n")
        self._dispatch(method)

    def _send(self, status: int, payload: Any) -> None:
        """The answer, status line, headers and JSON body, in one write."""
        body = json.dumps(payload).encode()
        keep = "Connection: close\r\n" if self.close_connection else (
            "Connection: keep-alive\r\n" if self.request_version == "HTTP/1.0" else "")  # fmt: skip
        head = (f"HTTP/1.1 {status} {_REASONS.get(status, '')}\r\nServer: robotino-twin\r\nDate: {_http_date()}\r\n"
                f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n{keep}\r\n")  # fmt: skip
        self.wfile.write(head.encode("latin-1") + body)
        if self.server.verbose:
            self.log_request(status, len(body))

    def _content_length(self) -> int | None:
        length = self.req_headers.get("content-length")
        if length is None:
            return None
        try:
            n = int(length)
        except ValueError:
            n = -1
        if not 0 <= n <= _MAX_BODY:
            self.close_connection = True  # the body cannot be delimited: this connection ends here
            raise BadRequest(f"bad Content-Length {length[:30]!r} (a body has 0..{_MAX_BODY} bytes)")
        return n

    def _body(self) -> bytes:
        n = self._content_length()
        if n is None:
            raise BadRequest("the request has no body (Content-Length missing)")
        return self.rfile.read(n)

    def _dispatch(self, method: str) -> None:
        url = urlsplit(self.path)
        path = url.path.rstrip("/") or "/"
        sid = dict(p.split("=", 1) for p in url.query.split("&") if "=" in p).get("sid", "")
        sim: TwinSimulation = self.server.sim
        routes = _ROUTES.get(path)
        try:
            if routes is None or method not in routes:
                n = self._content_length()  # a body left unread would be taken for the next request
                if n:
                    self.rfile.read(n)
                if routes is None:
                    self._send(404, {"error": f"unknown path {url.path!r}"})
                else:
                    self._send(405, {"error": f"{url.path} takes {sorted(routes)}, not {method}"})
                return
            body = self._body() if method in ("POST", "PUT") else b""
            status, payload = routes[method](sim, body, sid)
        except BadRequest as exc:
            self._send(400, {"error": str(exc)})
            return
        except SimulationError as exc:
            self._send(500, {"error": str(exc)})
            return
        except RuntimeError as exc:
            self._send(409, {"error": str(exc)})
            return
        self._send(status, payload)


_date_cache = [0, ""]


def _http_date() -> str:
    """The Date header's value (RFC 9110's IMF-fixdate), formatted once a second."""
    now = int(time.time())
    if now != _date_cache[0]:
        _date_cache[1] = email.utils.formatdate(now, usegmt=True)
        _date_cache[0] = now
    return _date_cache[1]


def _omnidrive(sim: TwinSimulation, body: bytes, sid: str) -> tuple[int, Any]:
    vx, vy, om = parse_omnidrive(body)
    sim.omnidrive(vx, vy, om, sid)
    return 200, {}


def _reset(sim: TwinSimulation, body: bytes, sid: str) -> tuple[int, Any]:
    data = _parse_json(body) if body.strip() else {}
    if not isinstance(data, dict) or set(data) - {"seed", "pose"}:
        raise BadRequest(f'/sim/reset takes {{"seed": int|null, "pose": [x, y, yaw]|null}}, got {data!r}')
    seed, pose = data.get("seed"), data.get("pose")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise BadRequest(f"seed must be null or an integer >= 0, got {seed!r}")
    if pose is not None:
        if not isinstance(pose, list) or len(pose) != 3:
            raise BadRequest(f"pose must be [x, y, yaw], got {pose!r}")
        pose = tuple(_finite_number(v, "pose") for v in pose)
    try:
        sim.reset(seed=seed, pose=pose)
    except ValueError as exc:  # a pose outside the box
        raise BadRequest(str(exc)) from None
    return 200, sim.state()


def _advance(sim: TwinSimulation, body: bytes, sid: str) -> tuple[int, Any]:
    data = _parse_json(body)
    n = data.get("samples") if isinstance(data, dict) else None
    if not isinstance(data, dict) or not {"samples"} <= set(data) <= {"samples", "read"} or isinstance(n, bool) \
            or not isinstance(n, int) or not 1 <= n <= 36000:  # fmt: skip
        raise BadRequest(f'/sim/advance takes {{"samples": n, "read": [paths]}} with n in 1..36000, got {data!r}')
    paths = data.get("read")
    if "read" not in data:
        sim.advance(n)
        return 200, {"time": sim.sim_time, "samples": sim.samples_done}
    if not isinstance(paths, list) or not paths or len(set(map(repr, paths))) != len(paths) \
            or not all(isinstance(p, str) and p in SAMPLE_READINGS for p in paths):  # fmt: skip
        raise BadRequest(f"/sim/advance's read takes distinct paths among {list(SAMPLE_READINGS)}, got {paths!r}")
    # each reading is what GET on its path serves: the same route, called under the lock after each sample
    handlers = [(p, _ROUTES[p]["GET"]) for p in paths]
    readings = sim.advance(n, read=lambda: {p: h(sim, b"", sid)[1] for p, h in handlers})
    return 200, {"time": sim.sim_time, "samples": sim.samples_done, "readings": readings}


def _reading(key: str):
    return lambda sim, body, sid: (200, sim.reading(key))


def _controllerinfo(sim: TwinSimulation, body: bytes, sid: str) -> tuple[int, Any]:
    return 200, {"twin": True, "clock": sim.clock, "time_scale": sim.time_scale, "env": sim.env_id,
                 "sim_prefix": rest.SIM_PREFIX, "sample_rate": robot.SAMPLE_RATE}  # fmt: skip


def _power(sim: TwinSimulation, body: bytes, sid: str) -> tuple[int, Any]:
    return 200, {"voltage": 24.0, "current": 0.0, "ext_power": False, "num_chargers": 0,
                 "batteryLow": False, "twin": True}  # fmt: skip


_ROUTES: dict[str, dict[str, Any]] = {
    "/data/omnidrive": {"POST": _omnidrive, "PUT": _omnidrive},
    "/data/distancesensorarray": {"GET": _reading("distancesensorarray")},
    "/data/bumper": {"GET": _reading("bumper")},
    "/data/odometry": {"GET": _reading("odometry")},
    "/data/analoginputarray": {"GET": _reading("analoginputarray")},
    "/data/powermanagement": {"GET": _power},
    "/data/controllerinfo": {"GET": _controllerinfo},
    "/sim/reset": {"POST": _reset},
    "/sim/advance": {"POST": _advance},
    "/sim/currents": {"GET": _reading("currents")},
    "/sim/state": {"GET": lambda sim, body, sid: (200, sim.state())},
    "/sim/log": {"GET": lambda sim, body, sid: (200, list(sim.log))},
}


#: The paths whose bodies ``POST /sim/advance`` can answer with, for each sample it simulates.
SAMPLE_READINGS = ("/data/bumper", "/data/distancesensorarray", "/data/analoginputarray", "/data/odometry",
                   "/sim/currents")  # fmt: skip


class TwinServer(ThreadingHTTPServer):
    """The HTTP server of one twin; ``serve_in_thread()`` for tests, ``serve_forever()`` for the CLI."""

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, sim: TwinSimulation, host: str = "127.0.0.1", port: int = 8080, verbose: bool = False):
        super().__init__((host, port), _Handler)
        self.sim, self.verbose = sim, verbose
        self._serve_thread: threading.Thread | None = None
        self.clients: set[socket.socket] = set()  # open client connections, cut by close()
        self.clients_lock = threading.Lock()

    @property
    def port(self) -> int:
        return int(self.server_address[1])

    def serve_in_thread(self) -> "TwinServer":
        self._serve_thread = threading.Thread(target=self.serve_forever, kwargs={"poll_interval": 0.05},
                                              name="twin-http", daemon=True)  # fmt: skip
        self._serve_thread.start()
        return self

    def close(self) -> None:
        """Stop serving, cut every open connection (as a robot switched off would), stop the clock."""
        if self._serve_thread is not None:
            self.shutdown()
            self._serve_thread.join(timeout=5.0)
            self._serve_thread = None
        self.server_close()
        with self.clients_lock:
            for conn in list(self.clients):
                try:
                    conn.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
        self.sim.stop()

    def __enter__(self) -> "TwinServer":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def start_twin(port: int = 0, clock: str = "lockstep", time_scale: float = 1.0, env_id: str = "RobotinoBox-v1",
               env_kwargs: dict[str, Any] | None = None, seed: int | None = None) -> TwinServer:  # fmt: skip
    """A twin serving on 127.0.0.1 in a background thread (``port`` 0: a free port, see ``.port``)."""
    sim = TwinSimulation(env_id, env_kwargs, clock=clock, time_scale=time_scale, seed=seed)
    return TwinServer(sim, "127.0.0.1", port).serve_in_thread()


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(prog="python -m robotino_env.twin", description=__doc__.split("\n\n")[0])
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8080)
    p.add_argument("--time-scale", type=float, default=1.0, help="simulated seconds per wall second")
    p.add_argument("--clock", choices=("wall", "lockstep"), default="wall")
    p.add_argument("--env", default="RobotinoBox-v1")
    p.add_argument("--env-kwargs", default="{}", help="JSON object of the env's keyword arguments")
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--verbose", action="store_true", help="log every request")
    a = p.parse_args(argv)
    kwargs = json.loads(a.env_kwargs)
    if not isinstance(kwargs, dict):
        p.error("--env-kwargs must be a JSON object")
    sim = TwinSimulation(a.env, kwargs, clock=a.clock, time_scale=a.time_scale, seed=a.seed)
    server = TwinServer(sim, a.host, a.port, verbose=a.verbose)
    print(f"twin of {a.env} on http://{a.host}:{server.port} ({a.clock} clock, time scale {a.time_scale:g})",
          flush=True)  # fmt: skip
    try:
        server.serve_forever(poll_interval=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
        sim.stop()


if __name__ == "__main__":
    main()
