"""The REST twin (robotino_env.twin), over loopback HTTP only: request shapes, drive, watchdog, bad requests."""

from __future__ import annotations

import json
import math
import threading
import time

import gymnasium as gym
import numpy as np
import pytest

from robotino_env import rest, robot
from robotino_env.sensors import ir_voltage
from robotino_env.twin import TwinSimulation, start_twin
from twin_client import exchange as _exchange
from twin_client import raw as _raw


@pytest.fixture
def twin():
    server = start_twin(clock="lockstep", seed=0)
    yield server
    server.close()


@pytest.mark.parametrize("drive", ["v1", "v2", "v3", "v4", "v1+shortfall"])
def test_lockstep_samples_are_robotinobox_steps(drive):
    """Commands at epoch boundaries, re-sent every sample: the twin's samples are RobotinoBox's.

    Bit for bit while the action changes; RobotinoBox re-bases its ramp at every epoch start, which
    the twin cannot see, so a repeated action's set-points can differ by 1 ulp (2e-16 rad/s). Measured:
    the float32 observations stayed equal over 400 epochs (seeds 11, 12); rewards within 1e-15. The
    identified drive (v2) waits a dead time before its ramp: the twin shares the env's ramp, dead time
    included.
    """
    if drive == "v1+shortfall":  # a speed shortfall alone (no axle friction) still shortens the servos' set-points
        from robotino_env.drive import DRIVE_V1

        drive = DRIVE_V1.with_overrides(speed_shortfall=0.25)
    sim = TwinSimulation("RobotinoBox-v1", env_kwargs={"drive": drive}, clock="lockstep", seed=11)
    box = gym.make("RobotinoBox-v1", drive=drive).unwrapped
    box.reset(seed=11)
    assert np.array_equal(sim.sample, box.last_sample)
    prev = sim.sample.copy()
    rng = np.random.default_rng(2)
    actions = [int(a) for a in rng.integers(4, size=40)]
    actions[:6] = [0, 1, 2, 3, 1, 0]  # changes only: bit for bit
    for e, a in enumerate(actions):
        v = robot.SPEED * robot.ACTION_DIRECTIONS[a]
        rows = []
        for _ in range(robot.SAMPLES_PER_EPOCH):
            sim.omnidrive(float(v[0]), float(v[1]), 0.0)
            sim.advance(1)
            rows.append(sim.sample.copy())
        rows = np.array(rows)
        obs, reward, *_ = box.step(a)
        both = np.vstack([prev, rows])
        terms = robot.utility_terms(rows[-1, 0], both[:, 1:4], both[:, 4:7])
        if e < 6:
            assert np.array_equal(rows, box.physics.samples[1:]) and robot.utility(terms) == reward, e
        np.testing.assert_allclose(robot.epoch_observation(rows), obs, rtol=0, atol=1e-6)
        assert robot.utility(terms) == pytest.approx(reward, abs=1e-12)
        prev = rows[-1]
    assert sim.watchdog_stops == 0
    sim.stop()


def test_request_shapes_raw_text_json_put_and_sid(twin):
    port = twin.port
    assert _raw(port, "POST", "/data/omnidrive?sid=test", b"[0.1,0,0]") == (200, {})  # raw text, no type
    assert _raw(port, "PUT", "/data/omnidrive?sid=test", b"[0.1, 0, 0]", {"Content-Type": "application/json"})[0] == 200
    assert _raw(port, "POST", "/data/omnidrive", b'{"vx": 0.1, "vy": 0.0, "omega": 0}')[0] == 200
    log = _raw(port, "GET", "/sim/log")[1]
    assert [e["sid"] for e in log] == ["test", "test", ""] and log[-1]["v"] == [0.1, 0.0, 0.0]
    _raw(port, "POST", "/sim/advance", b'{"samples": 3}')
    status, dist = _raw(port, "GET", "/data/distancesensorarray?sid=test")
    assert status == 200 and len(dist) == 9 and all(0.04 <= d <= 0.41 for d in dist)
    status, bumper = _raw(port, "GET", "/data/bumper")
    assert status == 200 and set(bumper) == {"value"} and isinstance(bumper["value"], bool)
    odo = _raw(port, "GET", "/data/odometry")[1]
    assert len(odo) == 7 and odo[6] == 3 and odo[0] > 0.0  # [x, y, rot, vx, vy, omega, seq]
    analog = _raw(port, "GET", "/data/analoginputarray")[1]
    assert len(analog) == 8 and analog[3:] == [0.0] * 5
    # the accelerometer's z axis reads gravity through the calibration: 5 V + 0.15 V per m/s^2
    assert rest.DEFAULT_ACCEL_CALIBRATION.to_accel(analog)[2] == pytest.approx(9.81, abs=1.0)
    info = _raw(port, "GET", "/data/controllerinfo")[1]
    assert info["twin"] is True and info["clock"] == "lockstep"
    assert _raw(port, "GET", "/data/powermanagement")[1]["voltage"] == 24.0
    assert len(_raw(port, "GET", "/sim/currents")[1]) == 3


@pytest.mark.parametrize(
    "body",
    [b"[0.1,0]", b"[0.1,0,0,0]", b"[NaN,0,0]", b"[Infinity,0,0]", b"[1e999,0,0]", b'["0.1",0,0]', b"[true,0,0]",
     b"[0.1,0,", b"", b"{}", b'{"vx": 1, "vy": 0}', b"\xff\xfe", b"null"],
)  # fmt: skip
def test_bad_omnidrive_is_400_and_changes_nothing(twin, body):
    port = twin.port
    before = _raw(port, "GET", "/sim/state")[1], _raw(port, "GET", "/sim/log")[1]
    status, payload = _raw(port, "POST", "/data/omnidrive", body)
    assert status == 400 and isinstance(payload["error"], str)
    assert (_raw(port, "GET", "/sim/state")[1], _raw(port, "GET", "/sim/log")[1]) == before


def test_unknown_paths_methods_and_sim_controls(twin):
    port = twin.port
    assert _raw(port, "GET", "/data/nothing")[0] == 404
    assert _raw(port, "GET", "/omnidrive")[0] == 404
    assert _raw(port, "GET", "/data/omnidrive")[0] == 405
    assert _raw(port, "POST", "/data/bumper", b"[]")[0] == 405
    for body in (b'{"samples": 0}', b'{"samples": 1.5}', b'{"samples": true}', b"[1]", b'{"samples": 1, "x": 2}'):
        assert _raw(port, "POST", "/sim/advance", body)[0] == 400, body
    for body in (b'{"seed": -1}', b'{"seed": "a"}', b'{"pose": [0, 0]}', b'{"pose": [9, 0, 0]}', b'{"posee": 1}'):
        assert _raw(port, "POST", "/sim/reset", body)[0] == 400, body
    state = _raw(port, "POST", "/sim/reset", b'{"seed": 3, "pose": [0.1, -0.1, 0.5]}')[1]
    assert state["pose"]["x_position"] == pytest.approx(0.1, abs=2e-3) and state["pose"]["yaw"] == pytest.approx(0.5, abs=1e-2)


def test_wall_clock_twin_refuses_advance_and_follows_the_scaled_clock():
    server = start_twin(clock="wall", time_scale=10.0, seed=0)
    try:
        assert _raw(server.port, "POST", "/sim/advance", b'{"samples": 1}')[0] == 409
        t0, s0 = time.monotonic(), _raw(server.port, "GET", "/sim/state")[1]["time"]
        time.sleep(0.6)
        t1, s1 = time.monotonic(), _raw(server.port, "GET", "/sim/state")[1]["time"]
        # simulated time advances 10x the wall clock, a sample (0.1 s simulated) behind at most, plus load
        assert (s1 - s0) == pytest.approx(10.0 * (t1 - t0), abs=0.35)
    finally:
        server.close()


def test_watchdog_stops_the_wheels_200_ms_after_the_last_command(twin):
    port = twin.port
    _raw(port, "POST", "/data/omnidrive", b"[0.15,0,0]")
    t_cmd = _raw(port, "GET", "/sim/state")[1]["time"]
    _raw(port, "POST", "/sim/advance", b'{"samples": 1}')
    moving = _raw(port, "GET", "/sim/state")[1]
    assert moving["watchdog_stops"] == 0 and np.abs(moving["wheel_setpoints"]).max() > 0.5  # 100 ms into the ramp: 0.26 of 3.25 rad/s
    _raw(port, "POST", "/sim/advance", b'{"samples": 6}')
    state, log = _raw(port, "GET", "/sim/state")[1], _raw(port, "GET", "/sim/log")[1]
    assert state["watchdog_stops"] == 1 and state["wheel_setpoints"] == [0.0, 0.0, 0.0]
    assert log[-1]["kind"] == "watchdog" and log[-1]["time"] == pytest.approx(t_cmd + rest.WATCHDOG_S, abs=1e-9)
    odo1 = _raw(port, "GET", "/data/odometry")[1]
    _raw(port, "POST", "/sim/advance", b'{"samples": 5}')
    odo2 = _raw(port, "GET", "/data/odometry")[1]
    assert abs(odo2[0] - odo1[0]) < 1e-3  # standing


def test_odometry_follows_the_simulated_motion():
    """2 s forward: the odometry's travel matches the body's travel in the simulation within 5 mm."""
    sim = TwinSimulation("RobotinoBox-v1", clock="lockstep", seed=0)
    sim.reset(pose=(-0.3, 0.0, 0.0))
    x0 = float(sim.env.data.qpos[0])
    for _ in range(20):
        sim.omnidrive(0.15, 0.0, 0.0)
        sim.advance(1)
    travel = float(sim.env.data.qpos[0]) - x0
    # 2 s at 0.15 m/s less half the 0.3 s ramp: about 0.28 m
    assert travel == pytest.approx(0.15 * (2.0 - 0.15), abs=0.02)
    assert sim.odometry[0] == pytest.approx(travel, abs=0.005) and abs(sim.odometry[1]) < 0.005
    sim.stop()


def test_concurrent_clients(twin):
    port, errors, n_threads, n_each = twin.port, [], 8, 25

    def client(k: int) -> None:
        c = rest.Connection("127.0.0.1", port, 5.0, f"client{k}")
        try:
            for i in range(n_each):
                c.request("POST", "/data/omnidrive", [0.0, 0.05 * (k % 2), 0.0])
                assert len(c.request("GET", "/data/distancesensorarray")) == 9
                if k == 0:
                    c.request("POST", "/sim/advance", {"samples": 1})
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)
        finally:
            c.close()

    threads = [threading.Thread(target=client, args=(k,)) for k in range(n_threads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not errors
    log = _raw(port, "GET", "/sim/log")[1]
    assert len([e for e in log if e["kind"] == "omnidrive"]) == n_threads * n_each
    assert {e["sid"] for e in log} == {f"client{k}" for k in range(n_threads)}


def test_ir_distance_round_trip():
    """Volts inside API2's table survive the metres of the REST API; its ends clamp."""
    v = np.linspace(0.3, 2.55, 200)
    np.testing.assert_allclose(ir_voltage(rest.ir_distance(v)), v, atol=1e-12)
    assert rest.ir_distance(0.2) == 0.41 and rest.ir_distance(3.0) == 0.04
    # by hand, between the table's points (1.30 V, 0.10 m) and (0.30, 0.41) / (0.39, 0.35)
    assert rest.ir_distance(1.30) == pytest.approx(0.10) and rest.ir_distance(0.345) == pytest.approx(0.38)


def test_accel_calibration_by_hand():
    cal = rest.AccelCalibration(inputs=(2, 0, 5), zero_v=(2.5, 5.0, 1.0), volts_per_ms2=(0.1, -0.2, 0.05))
    volts = cal.to_volts(np.array([1.0, 2.0, 10.0]))
    assert volts.tolist() == pytest.approx([4.6, 0, 2.6, 0, 0, 1.5, 0, 0])
    np.testing.assert_allclose(cal.to_accel(volts), [1.0, 2.0, 10.0], atol=1e-12)
    with pytest.raises(ValueError):
        rest.AccelCalibration(inputs=(0, 0, 1))
    assert not math.isnan(rest.DEFAULT_ACCEL_CALIBRATION.to_volts(np.zeros(3))[0])


def test_advance_answers_each_samples_readings_as_the_get_routes_serve_them(twin):
    """``/sim/advance`` with ``read``: per sample, the bodies GET would serve right after it; a bad
    ``read`` is a 400 that advances nothing."""
    port = twin.port
    paths = ["/data/bumper", "/data/distancesensorarray", "/data/analoginputarray", "/data/odometry", "/sim/currents"]
    for bad in ([], ["/data/bumper", "/data/bumper"], ["/data/omnidrive"], ["/data/powermanagement"], "/data/bumper",
                [1], [["/data/bumper"]], None):  # fmt: skip
        status, payload = _raw(port, "POST", "/sim/advance", json.dumps({"samples": 1, "read": bad}).encode())
        assert status == 400 and "error" in payload, bad
    assert _raw(port, "GET", "/sim/state")[1]["samples"] == 1  # nothing advanced
    _raw(port, "POST", "/data/omnidrive", b"[0.15,0,0]")
    status, got = _raw(port, "POST", "/sim/advance", json.dumps({"samples": 3, "read": paths}).encode())
    assert status == 200 and got["samples"] == 4 and len(got["readings"]) == 3
    assert [r["/data/odometry"][6] for r in got["readings"]] == [1, 2, 3]  # one reading per sample, in order
    assert got["readings"][0] != got["readings"][2]
    assert got["readings"][-1] == {p: _raw(port, "GET", p)[1] for p in paths}  # the same bodies, to the bit
    status, got = _raw(port, "POST", "/sim/advance", b'{"samples": 1, "read": ["/sim/currents"]}')
    assert status == 200 and list(got["readings"][0]) == ["/sim/currents"]
    assert _raw(port, "POST", "/sim/advance", b'{"samples": 1}')[1] == {"time": pytest.approx(0.6), "samples": 6}


def test_http_layer_keep_alive_bodies_and_malformed_requests(twin):
    """The twin's own request parsing: keep-alive and pipelining, unread bodies drained, HTTP/1.0,
    case-insensitive headers, Expect: 100-continue, and JSON errors for what it cannot parse."""
    port = twin.port
    # pipelined on one connection: a 404 and a 405 with bodies (drained), a lowercase header, then a GET
    got, closed = _exchange(port, b"POST /data/nothing HTTP/1.1\r\nContent-Length: 5\r\n\r\n[1,2]"
                                  b"POST /data/bumper HTTP/1.1\r\nContent-Length: 2\r\n\r\n[]"
                                  b"POST /data/omnidrive?sid=raw HTTP/1.1\r\ncontent-length: 9\r\n\r\n[0.1,0,0]"
                                  b"GET /data/bumper HTTP/1.1\r\nHost: x\r\n\r\n", 4)  # fmt: skip
    assert [g[0] for g in got] == [404, 405, 200, 200] and not closed
    assert "error" in got[0][2] and "error" in got[1][2] and got[3][2] == {"value": False}
    assert got[3][1]["content-type"] == "application/json" and "date" in got[3][1]
    assert _raw(port, "GET", "/sim/log")[1][-1]["sid"] == "raw"
    # HTTP/1.0 closes unless asked to keep alive; Connection: close closes
    assert _exchange(port, b"GET /data/bumper HTTP/1.0\r\n\r\n", 1)[1] is True
    got, closed = _exchange(port, b"GET /data/bumper HTTP/1.0\r\nConnection: keep-alive\r\n\r\n", 1)
    assert got[0][1]["connection"] == "keep-alive" and not closed
    assert _exchange(port, b"GET /data/bumper HTTP/1.1\r\nConnection: close\r\n\r\n", 1)[1] is True
    # Expect: 100-continue (curl sends it for larger bodies)
    got, _ = _exchange(port, b"POST /sim/advance HTTP/1.1\r\nExpect: 100-continue\r\nContent-Length: 14\r\n\r\n"
                             b'{"samples": 1}', 2)  # fmt: skip
    assert [g[0] for g in got] == [100, 200] and got[1][2]["samples"] == 2
    log = _raw(port, "GET", "/sim/log")[1]
    # what cannot be parsed: a JSON 400 (or 414, 431, 505), the connection closed, nothing changed
    for data, status in [
        (b"nonsense\r\n\r\n", 400),
        (b"GET /data/bumper HTTP/2.0\r\n\r\n", 505),
        (b"GET /data/bumper\r\n\r\n", 400),
        (b"GET /" + b"a" * 9000 + b" HTTP/1.1\r\n\r\n", 414),
        (b"GET /data/bumper HTTP/1.1\r\nX: " + b"a" * 9000 + b"\r\n\r\n", 431),
        (b"GET /data/bumper HTTP/1.1\r\nno colon\r\n\r\n", 400),
        (b"POST /data/omnidrive HTTP/1.1\r\nContent-Length: abc\r\n\r\n[0.2,0,0]", 400),
        (b"POST /data/omnidrive HTTP/1.1\r\nContent-Length: -3\r\n\r\n[0.2,0,0]", 400),
        (b"POST /data/omnidrive HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n9\r\n[0.2,0,0]\r\n0\r\n\r\n", 400),
    ]:  # fmt: skip
        got, closed = _exchange(port, data, 1)
        assert got[0][0] == status and isinstance(got[0][2]["error"], str) and closed, data[:40]
    assert _raw(port, "GET", "/sim/log")[1] == log
    # a body without Content-Length: 400, and the connection goes on
    got, closed = _exchange(port, b"POST /data/omnidrive HTTP/1.1\r\n\r\nGET /data/bumper HTTP/1.1\r\n\r\n", 2)
    assert [g[0] for g in got] == [400, 200] and not closed


# ---------------------------------------------------------------------- a refused simulation fails loudly
#: Every path that serves the simulated robot: each answers 503 while the simulation stands refused.
_SERVING = [("GET", p) for p in ("/data/bumper", "/data/distancesensorarray", "/data/analoginputarray",
                                 "/data/odometry", "/data/powermanagement", "/sim/currents")]


def _diverge(sim: TwinSimulation) -> None:
    """A velocity that carries the robot out of its box within the next sample: the env refuses it."""
    with sim.lock:
        sim.env.data.qvel[0] = 1e4


def _assert_refused(port: int) -> None:
    for method, path in _SERVING:
        status, payload = _raw(port, method, path)
        assert status == 503 and "POST /sim/reset" in payload["error"], (path, status, payload)
    status, info = _raw(port, "GET", "/data/controllerinfo")  # the server itself still answers, and says why
    assert status == 200 and info["twin"] is True and info["error"] and info["error"] == _raw(port, "GET", "/sim/state")[1]["error"], info
    log = _raw(port, "GET", "/sim/log")[1]
    status, payload = _raw(port, "POST", "/data/omnidrive", b"[0.1,0,0]")
    assert status == 503 and "error" in payload
    assert _raw(port, "GET", "/sim/log")[1] == log  # the command was not taken
    state = _raw(port, "GET", "/sim/state")[1]
    assert state["error"] is not None  # /sim/state still answers, and says why


def test_wall_clock_twin_answers_503_while_the_simulation_is_refused(quiet):
    """The wall clock's thread keeps a SimulationError; until /sim/reset no /data/ request gets the
    frozen sample as a reading."""
    server = start_twin(clock="wall", time_scale=10.0, seed=0)
    try:
        port = server.port
        assert _raw(port, "GET", "/data/bumper")[0] == 200
        _diverge(server.sim)
        deadline = time.monotonic() + 10.0
        while _raw(port, "GET", "/sim/state")[1]["error"] is None:
            assert time.monotonic() < deadline, "the twin never refused the diverged state"
            time.sleep(0.02)
        _assert_refused(port)
        time.sleep(0.3)  # 3 s simulated: still refused, nothing simulated
        _assert_refused(port)
        assert _raw(port, "POST", "/sim/reset", b'{"seed": 1}')[1]["error"] is None
        assert _raw(port, "GET", "/data/bumper")[0] == 200 and _raw(port, "POST", "/data/omnidrive", b"[0.1,0,0]")[0] == 200
        t0 = _raw(port, "GET", "/sim/state")[1]["time"]
        time.sleep(0.3)
        assert _raw(port, "GET", "/sim/state")[1]["time"] > t0  # the clock runs again
    finally:
        server.close()


def test_lockstep_twin_answers_503_from_the_refused_sample_on(twin, quiet):
    port = twin.port
    _diverge(twin.sim)
    status, payload = _raw(port, "POST", "/sim/advance", b'{"samples": 1}')
    assert status == 503 and "error" in payload
    assert _raw(port, "POST", "/sim/advance", b'{"samples": 1, "read": ["/data/bumper"]}')[0] == 503
    _assert_refused(port)
    assert _raw(port, "POST", "/sim/reset", b"{}")[0] == 200
    status, got = _raw(port, "POST", "/sim/advance", b'{"samples": 1, "read": ["/data/bumper"]}')
    assert status == 200 and got["readings"] == [{"/data/bumper": {"value": False}}]


def test_a_client_connects_to_a_refused_twin_and_its_reset_resets_it(twin, quiet):
    """RobotinoRealEnv reads /data/controllerinfo first: a refused twin still answers it, so the env
    can be made and its reset() resets the twin's simulation."""
    from robotino_env.real import RobotinoRealEnv

    _diverge(twin.sim)
    assert _raw(twin.port, "POST", "/sim/advance", b'{"samples": 1}')[0] == 503
    env = RobotinoRealEnv("127.0.0.1", twin.port, currents="sim")
    try:
        obs, info = env.reset(seed=3)
        assert twin.sim.error is None and np.all(np.isfinite(obs))
        env.step(0)
    finally:
        env.close()


def test_a_failing_wall_clock_is_an_error_too():
    """Any exception in the clock's thread, not only a SimulationError, stops the readings loudly."""
    server = start_twin(clock="wall", time_scale=10.0, seed=0)
    try:

        def broken(control):
            raise ValueError("a planted failure")

        with server.sim.lock:
            server.sim.env.simulate_sample = broken
        deadline = time.monotonic() + 10.0
        while _raw(server.port, "GET", "/sim/state")[1]["error"] is None:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        status, payload = _raw(server.port, "GET", "/data/bumper")
        assert status == 503 and "a planted failure" in payload["error"]
    finally:
        server.close()


# ---------------------------------------------------------------------- bodies that crashed a handler
_DEEP = b"[" * 30000 + b"]" * 30000


@pytest.mark.parametrize(
    "path,body",
    [("/data/omnidrive", b"[" + b"1" + b"0" * 400 + b",0,0]"),  # 10**400: beyond a float
     ("/data/omnidrive", b'{"vx": -1' + b"0" * 400 + b', "vy": 0, "omega": 0}'),
     ("/data/omnidrive", b"[0,0," + b"9" * 5000 + b"]"),  # beyond Python's int digits
     ("/data/omnidrive", _DEEP), ("/sim/reset", _DEEP), ("/sim/advance", _DEEP),
     ("/data/omnidrive", b"[" * 900 + b"]" * 900),  # as deep as the parser goes: a list, refused by shape
     ("/sim/reset", b'{"pose": [1' + b"0" * 400 + b", 0, 0]}"),
     ("/sim/reset", b'{"seed": 1' + b"0" * 400 + b"}"),
     ("/sim/advance", b'{"samples": 1' + b"0" * 400 + b"}")],
)  # fmt: skip
def test_bodies_that_crashed_a_handler_get_a_json_400_and_the_connection_goes_on(twin, capfd, path, body):
    port = twin.port
    before = _raw(port, "GET", "/sim/state")[1], _raw(port, "GET", "/sim/log")[1]
    request = f"POST {path} HTTP/1.1\r\nContent-Length: {len(body)}\r\n\r\n".encode() + body
    got, closed = _exchange(port, request + b"GET /data/bumper HTTP/1.1\r\n\r\n", 2)
    assert got[0][0] == 400 and isinstance(got[0][2]["error"], str) and len(got[0][2]["error"]) < 1000
    assert got[1][0] == 200 and not closed  # the same connection serves the next request
    assert (_raw(port, "GET", "/sim/state")[1], _raw(port, "GET", "/sim/log")[1]) == before
    assert "Traceback" not in capfd.readouterr().err


def test_a_handlers_exception_is_a_json_500_and_the_twin_keeps_serving(twin, capfd):
    def broken():
        raise KeyError("a planted bug")

    twin.sim.state = broken  # /sim/state's handler now raises
    got, closed = _exchange(twin.port, b"GET /sim/state HTTP/1.1\r\n\r\n", 1)
    assert got[0][0] == 500 and "KeyError" in got[0][2]["error"] and closed
    assert "a planted bug" in capfd.readouterr().err  # the operator sees the traceback
    assert _raw(twin.port, "GET", "/data/bumper") == (200, {"value": False})
    assert _raw(twin.port, "POST", "/data/omnidrive", b"[0.1,0,0]")[0] == 200


# ---------------------------------------------------------------------- the speed guard
@pytest.mark.parametrize(
    "command",
    [[1e6, 0, 0], [1e300, 0, 0], [0, -1e300, 0], [0, 0, 1e9], [0.47, 0, 0], [0, 0.41, 0], [0, 0, 3.1],
     [0.3, 0.3, 0], [0.2, 0, 2.0], [-1.0, 0, 0]],
)  # fmt: skip
def test_commands_beyond_the_robots_reach_are_400_and_never_applied(twin, command):
    port = twin.port
    before = _raw(port, "GET", "/sim/state")[1], _raw(port, "GET", "/sim/log")[1]
    status, payload = _raw(port, "POST", "/data/omnidrive", json.dumps(command).encode())
    assert status == 400 and "beyond the robot's reach" in payload["error"], (command, status, payload)
    _raw(port, "POST", "/sim/advance", b'{"samples": 2}')
    state = _raw(port, "GET", "/sim/state")[1]
    assert _raw(port, "GET", "/sim/log")[1] == before[1] and state["wheel_setpoints"] == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="beyond the robot's reach"):  # the Python API refuses it too
        twin.sim.omnidrive(*command)


def test_every_command_within_the_limits_is_taken_and_controllerinfo_says_them(twin):
    """0.4 m/s in every direction (the client's own cap) and 3.03 rad/s in place are in reach; the
    limits are the servos' 10 rad/s at the wheel, through API2's kinematics."""
    port = twin.port
    info = _raw(port, "GET", "/data/controllerinfo")[1]
    assert info["twin"] is True and info["clock"] == "lockstep"  # what clients read to know a twin
    limits = info["limits"]
    assert limits["wheel_rad_s"] == 10.0
    assert limits["speed_m_s"] == pytest.approx(robot.WHEEL_RADIUS * 10.0) == pytest.approx(0.4)
    assert limits["omega_rad_s"] == pytest.approx(10.0 * robot.WHEEL_RADIUS / robot.WHEEL_DISTANCE)
    for angle in np.linspace(-math.pi, math.pi, 73):
        v = limits["speed_m_s"] * np.array([math.cos(angle), math.sin(angle)])
        assert _raw(port, "POST", "/data/omnidrive", json.dumps([v[0], v[1], 0.0]).encode())[0] == 200, angle
    for omega in (limits["omega_rad_s"], -limits["omega_rad_s"]):
        assert _raw(port, "POST", "/data/omnidrive", json.dumps([0.0, 0.0, omega]).encode())[0] == 200
    assert len(_raw(port, "GET", "/sim/log")[1]) == 73 + 2
    _raw(port, "POST", "/sim/advance", b'{"samples": 3}')
    assert max(abs(w) for w in _raw(port, "GET", "/sim/state")[1]["wheel_setpoints"]) <= 10.0 + 1e-9
