"""RobotinoReal-v1 over loopback HTTP: against the lockstep twin, the wall-clock twin and a fake robot."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import gymnasium as gym
import numpy as np
import pytest

import robotino_env  # noqa: F401
from robotino_env import rest, robot
from robotino_env.real import KeepAliveError, RobotinoConnectionError, RobotinoRealEnv, TwinError
from robotino_env.rest import SettingError
from robotino_env.sensors import ir_voltage
from robotino_env.twin import TwinServer, TwinSimulation, start_twin


@pytest.fixture
def lockstep():
    server = start_twin(clock="lockstep", seed=0)
    yield server
    server.close()


def _real(server, **kw) -> RobotinoRealEnv:
    kw.setdefault("currents", "sim")
    return gym.make("RobotinoReal-v1", host="127.0.0.1", port=server.port, **kw).unwrapped


def _transported(sample: np.ndarray) -> np.ndarray:
    """A RobotinoBox sample as it reaches RobotinoReal through the REST API (metres, analog volts)."""
    out = sample.copy()
    cal = rest.DEFAULT_ACCEL_CALIBRATION
    out[4:7] = cal.to_accel(np.array(cal.to_volts(sample[4:7]).tolist()))
    out[7:16] = ir_voltage(np.array(rest.ir_distance(sample[7:16]).tolist()))
    return np.clip(out, robot.OBS_LOW, robot.OBS_HIGH)


@pytest.mark.parametrize("reads", ["advance", "data"])
def test_same_as_robotinobox_through_the_lockstep_twin(lockstep, reads):
    """Same seed and actions: RobotinoReal-v1 (currents="sim") reads what RobotinoBox-v4 (the twin's default) simulates,
    with the readings in /sim/advance's answers (the default) and through a GET /data/... each.

    Stated tolerance. While the action changes every epoch: bumper and M1-M3 bit for bit, accel within
    1e-12 m/s^2 (the analog calibration's round trip), IR equal to RobotinoBox's samples passed
    through API2's table (volts outside 0.30-2.55 V clamp to its ends: the REST API's metres) within
    1e-12 V. After a repeated action the simulations can differ by a few ulps (the twin cannot see
    RobotinoBox's epoch boundaries, where its ramp re-bases): then 1e-9 on the samples. Rewards within
    1e-12; the float32 observations of bumper and currents equal throughout. Round trips per epoch:
    5 x (omnidrive, advance) with the readings in the advance's answer, 5 x 6 through /data/.
    """
    real = _real(lockstep, lockstep_reads=reads)
    calls = []
    request = real._conn.request
    real._conn.request = lambda method, path, *a, **k: calls.append(path) or request(method, path, *a, **k)
    box = gym.make("RobotinoBox-v4").unwrapped
    o_real, info = real.reset(seed=7)
    o_box, _ = box.reset(seed=7)
    assert info["currents"] == "sim" and real.channel_names == robot.CHANNEL_NAMES
    np.testing.assert_array_equal(o_real[:4], o_box[:4])
    actions = [0, 2, 1, 3, 0, 1] + [int(a) for a in np.random.default_rng(3).integers(4, size=34)]
    for e, a in enumerate(actions):
        calls.clear()
        o_real, r_real, term, trunc, info = real.step(a)
        o_box, r_box, *_ = box.step(a)
        assert not term and not trunc
        assert len(calls) == (10 if reads == "advance" else 30) and calls.count("/data/omnidrive") == 5
        tol = 1e-12 if e < 6 else 1e-9
        if e < 6:
            np.testing.assert_array_equal(real._samples[:, :4], box.physics.samples[:, :4])
        np.testing.assert_allclose(real._samples[:, :7], box.physics.samples[:, :7], rtol=0, atol=tol)
        np.testing.assert_allclose(real._samples[:, 7:], [_transported(s)[7:] for s in box.physics.samples], rtol=0, atol=tol)
        np.testing.assert_array_equal(o_real[:4], o_box[:4])
        np.testing.assert_allclose(o_real[4:7], o_box[4:7], rtol=0, atol=1e-5)  # float32 of a 1e-12 difference
        ref = robot.epoch_observation(np.array([_transported(s) for s in box.physics.samples[1:]]))
        np.testing.assert_allclose(o_real[7:], ref[7:], rtol=0, atol=1e-6)
        assert r_real == pytest.approx(r_box, abs=1e-12)
        assert sum(info["utility_terms"].values()) == pytest.approx(r_real, abs=1e-12)
    assert lockstep.sim.watchdog_stops == 0
    real.close()
    assert lockstep.sim.log[-1]["v"] == [0.0, 0.0, 0.0]  # close() stops the robot


def test_env_checkers_pass(lockstep):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = _real(lockstep)
    check_env(env, skip_render_check=True)
    sb3_check_env(env, warn=True)
    env.close()
    spec = gym.spec("RobotinoReal-v1")
    assert spec.nondeterministic is True and spec.max_episode_steps == 9600


def test_no_currents_means_no_motor_channels_and_terms(lockstep):
    env = _real(lockstep, currents=None)
    obs, info = env.reset(seed=1)
    assert obs.shape == (13,) and env.observation_space.shape == (13,)
    assert "M1" not in env.channel_names and info["motor_terms"] is False and info["currents"] is None
    obs, reward, *_, info = env.step(0)
    assert set(info["utility_terms"]) == {"bumper", "accel"}
    assert reward == pytest.approx(sum(info["utility_terms"].values()))
    env.close()


def test_pose_refused_and_actions_checked(lockstep):
    env = _real(lockstep)
    with pytest.raises(ValueError, match="cannot place a real robot"):
        env.reset(options={"pose": (0.0, 0.0, 0.0)})
    env.reset(seed=0)
    for bad in (4, -1, 1.0, True, "0"):
        with pytest.raises(ValueError):
            env.step(bad)
    with pytest.raises(ValueError, match="speed"):
        _real(lockstep, speed=0.35, max_speed=0.3)
    with pytest.raises(ValueError, match="max_speed"):
        _real(lockstep, max_speed=0.5)
    env.close()


class _FakeRobot(BaseHTTPRequestHandler):
    """A robot's REST API with fixed readings, that is not a twin; it records the omnidrive commands
    (``posts``, and ``post_times`` on the monotonic clock) and the GETs (``gets``: time, path).

    Set per test: ``readings`` (path -> body), ``post_answer`` (status, content type, body bytes),
    ``hang`` ({"path": p, "nth": n, "s": seconds}: the n-th GET of p waits that long before its answer).
    """

    protocol_version = "HTTP/1.1"
    posts: list = []
    post_times: list = []
    gets: list = []
    readings: dict = {}
    post_answer: tuple = (200, "application/json", b"{}")
    hang: dict | None = None

    @classmethod
    def clear(cls):
        cls.posts, cls.post_times, cls.gets, cls.hang = [], [], [], None
        cls.post_answer = (200, "application/json", b"{}")
        cls.readings = {
            "/data/controllerinfo": {"firmware": "fake"},
            "/data/bumper": {"value": False},
            "/data/distancesensorarray": [0.41] * 9,
            "/data/analoginputarray": [5.0, 5.0, 5.0 + 0.15 * 9.81, 0, 0, 0, 0, 0],
            "/data/powermanagement": {"voltage": 23.5},
        }

    def setup(self):
        super().setup()
        self.connection.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)

    def log_message(self, *args):
        pass

    def _send(self, status, content_type, body):
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def do_GET(self):  # noqa: N802
        cls, path = type(self), self.path.split("?")[0]
        cls.gets.append((time.monotonic(), path))
        h = cls.hang
        if h is not None and path == h["path"] and sum(p == path for _, p in cls.gets) == h["nth"]:
            time.sleep(h["s"])
        self._send(200, "application/json", json.dumps(cls.readings[path]).encode())

    def do_POST(self):  # noqa: N802
        cls = type(self)
        n = int(self.headers.get("Content-Length", 0))
        cls.posts.append(json.loads(self.rfile.read(n)))
        cls.post_times.append(time.monotonic())
        self._send(*cls.post_answer)


@pytest.fixture
def fake_robot():
    _FakeRobot.clear()
    server = ThreadingHTTPServer(("127.0.0.1", 0), _FakeRobot)
    server.daemon_threads = True
    t = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    t.start()
    yield server
    server.shutdown()
    server.server_close()


def test_against_a_robot_sim_currents_and_time_scale_are_refused(fake_robot):
    port = fake_robot.server_address[1]
    with pytest.raises(ValueError, match="is a robot"):
        RobotinoRealEnv("127.0.0.1", port, currents="sim")
    with pytest.raises(ValueError, match="time_scale"):
        RobotinoRealEnv("127.0.0.1", port, currents=None, time_scale=10.0)
    env = RobotinoRealEnv("127.0.0.1", port, currents=None, hold_s=0.2)
    obs, info = env.reset()
    # 13 channels without currents: bumper, accel_x/y/z, IR1-IR9; 0.41 m reads 0.30 V
    assert info["twin"] is False and obs.tolist() == pytest.approx([0.0, 0, 0, 9.81] + [0.3] * 9, abs=1e-5)
    assert env.battery_voltage() == 23.5
    t0 = time.monotonic()
    env.step(2)
    assert 0.5 <= time.monotonic() - t0 < 1.0  # an epoch is 0.5 s of wall time on a robot (+ load)
    assert [0.0, robot.SPEED, 0.0] in _FakeRobot.posts
    env.close()
    assert _FakeRobot.posts[-1] == [0.0, 0.0, 0.0]


def _twin_process(*args: str):
    """The twin as a separate process (its own interpreter, as a robot is its own computer)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen([sys.executable, "-m", "robotino_env.twin", "--port", "0", *args],
                            stdout=subprocess.PIPE, text=True, env=env)  # fmt: skip
    line = proc.stdout.readline()
    return proc, int(line.split("http://127.0.0.1:")[1].split()[0])


def test_wall_clock_twin_keepalive_holds_the_watchdog_and_epochs_take_0_5_s():
    """8 epochs against the wall-clock twin (a separate process) at time scale 1: no watchdog stop,
    each epoch 0.5 s of wall time, at most 0.15 s more, median under 0.55 s.

    Time scale 1, not 10: on a 2-core machine under load, time scale 10 (a 20 ms watchdog, a post
    every 5 ms) is not reliable. Measured: 16 of 17 runs of 40 epochs against a twin process had 1-9
    watchdog stops at time scale 10 (load 2.6-5.8, nice 0, 10 and 19): the keep-alive and the twin
    each go without CPU for 100 ms and more at a time, which no client can hide. This test at time
    scale 1 passed 3 of 3 times at a load of 5.5-5.9 (nice 19).
    ``python -m benchmarks.real speed`` measures time scale 10 on a quiet machine instead.
    """
    from robotino_env.rest import Connection

    proc, port = _twin_process("--time-scale", "1", "--seed", "0")
    try:
        env = RobotinoRealEnv("127.0.0.1", port, currents="sim")
        with pytest.raises(ValueError, match="time scale"):
            RobotinoRealEnv("127.0.0.1", port, currents="sim", time_scale=10.0)
        env.reset(seed=0)
        times = []
        for a in [0, 2, 1, 3] * 2:
            *_, info = env.step(a)
            times.append(info["epoch_wall_s"])
        c = Connection("127.0.0.1", port, 5.0, "test")
        assert c.request("GET", "/sim/state")["watchdog_stops"] == 0
        assert min(times) >= 0.5 and max(times) < 0.65 and np.median(times) < 0.55, times
        assert env._keepalive.posts >= 8 * 8  # every 50 ms
        env.close()
        assert c.request("GET", "/sim/log")[-1]["v"] == [0.0, 0.0, 0.0]
        c.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def test_exception_and_keyboardinterrupt_in_step_stop_the_robot(lockstep):
    env = _real(lockstep)
    env.reset(seed=0)
    original = env._sample_from
    for exc in (RuntimeError("sensor failure"), KeyboardInterrupt()):
        calls = {"n": 0}

        def failing(bodies, exc=exc):
            calls["n"] += 1
            if calls["n"] == 3:
                raise exc
            return original(bodies)

        env._sample_from = failing
        with pytest.raises(type(exc)):
            env.step(0)
        assert lockstep.sim.log[-1]["v"] == [0.0, 0.0, 0.0]
        assert lockstep.sim.log[-2]["v"] == [robot.SPEED, 0.0, 0.0]
    env.close()


def test_lost_connection_raises_within_the_bound_and_a_return_within_it_goes_on():
    sim = TwinSimulation(clock="lockstep", seed=0)
    server = TwinServer(sim, "127.0.0.1", 0).serve_in_thread()
    port = server.port
    env = RobotinoRealEnv("127.0.0.1", port, currents="sim", retry_s=3.0, timeout=0.5)
    env.reset(seed=0)
    env.step(0)
    # the twin goes away and comes back 0.5 s later on the same port: the step goes on
    server.close()  # also cuts the open connections

    def come_back():
        time.sleep(0.5)
        box[0] = TwinServer(sim, "127.0.0.1", port).serve_in_thread()

    box = [None]
    t = threading.Thread(target=come_back)
    t.start()
    t0 = time.monotonic()
    obs, *_ = env.step(1)
    t.join()
    assert obs.shape == (16,) and time.monotonic() - t0 >= 0.5  # it waited for the twin
    # now it goes away for good: a clear error after about retry_s
    env.retry_s = 0.6
    box[0].close()
    t0 = time.monotonic()
    with pytest.raises(RobotinoConnectionError, match="lost the connection"):
        env.step(2)
    assert time.monotonic() - t0 < 0.6 + 1.0 + 1.5  # retry_s, the stop's own retry (1 s), slack
    env.close()
    sim.stop()


def test_interpreter_exit_sends_zero(lockstep):
    script = textwrap.dedent(f"""
        import gymnasium as gym, robotino_env
        env = gym.make("RobotinoReal-v1", host="127.0.0.1", port={lockstep.port}, currents="sim")
        env.reset(seed=0)
        env.step(0)
        env.unwrapped._run_epoch([0.1, 0.0, 0.0])  # leave a set-point behind, then exit without close()
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    subprocess.run([sys.executable, "-c", script], check=True, timeout=120, env=env)
    assert lockstep.sim.log[-2]["v"] == [0.1, 0.0, 0.0]
    assert lockstep.sim.log[-1]["v"] == [0.0, 0.0, 0.0]


# ---------------------------------------------------------------------- signals
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_in_a_step_sends_zero_holds_it_and_hands_the_signal_on(lockstep, signum):
    """SIGTERM/SIGHUP in the middle of a step: zero goes out at once, the rest of the epoch (and the next
    step) runs at zero, info says so, the handler that was there before is called, ``reset`` lets the
    robot move again, and ``close`` puts the earlier handler back."""
    got = []

    def earlier(sig, frame):
        got.append(sig)

    old = signal.signal(signum, earlier)
    try:
        env = _real(lockstep)
        assert signal.getsignal(signum) is not earlier  # the env's own, in front
        env.reset(seed=0)
        env.step(0)
        original, calls = env._sample_from, {"n": 0}

        def signalled(bodies):
            calls["n"] += 1
            if calls["n"] == 2:
                os.kill(os.getpid(), signum)  # Python runs the handler here, on this (the main) thread
            return original(bodies)

        env._sample_from = signalled
        n_before = len(lockstep.sim.log)
        *_, info = env.step(0)
        assert got == [signum] and info["halted"] == signal.Signals(signum).name
        sent = [e["v"] for e in list(lockstep.sim.log)[n_before:]]
        first_zero = sent.index([0.0, 0.0, 0.0])
        assert any(sent[:first_zero]) and not any(any(v) for v in sent[first_zero:]), sent
        env._sample_from = original
        n_before = len(lockstep.sim.log)
        *_, info = env.step(1)  # still held
        assert info["halted"] and not any(any(e["v"]) for e in list(lockstep.sim.log)[n_before:])
        _, info = env.reset(seed=1)
        assert info["halted"] is None
        env.step(1)
        assert lockstep.sim.log[-1]["v"] == [-robot.SPEED, 0.0, 0.0]  # moving again
        env.close()
        assert signal.getsignal(signum) is earlier
    finally:
        signal.signal(signum, old)


def test_an_ignored_signal_stays_ignored_and_no_handler_off_the_main_thread(lockstep):
    old = signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as under nohup
    try:
        env = _real(lockstep)
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
        env.close()
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGHUP, old)
    box = []
    t = threading.Thread(target=lambda: box.append(_real(lockstep)))
    t.start()
    t.join()
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # Python runs handlers on the main thread only
    box[0].close()


def test_sigterm_with_the_default_action_sends_zero_then_ends_the_process(lockstep):
    """A script that only uses the env: SIGTERM's default was to end the process; it still does (killed
    by the signal), after the zero has gone out."""
    script = textwrap.dedent(f"""
        import sys, gymnasium as gym, robotino_env
        env = gym.make("RobotinoReal-v1", host="127.0.0.1", port={lockstep.port})
        env.reset(seed=0)
        print("stepping", flush=True)
        while True:
            env.step(0)
    """)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, env=env)
    assert proc.stdout.readline() == "stepping\n"
    time.sleep(0.3)
    t_signal = time.time()
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == -signal.SIGTERM
    after = [e for e in lockstep.sim.log if e["kind"] == "omnidrive" and e["wall"] >= t_signal]
    zeros = [e["wall"] - t_signal for e in after if e["v"] == [0.0, 0.0, 0.0]]
    assert zeros and zeros[0] < 0.05, after
    assert lockstep.sim.log[-1]["v"] == [0.0, 0.0, 0.0]


# ---------------------------------------------------------------------- the keep-alive
@pytest.fixture
def wall10():
    server = start_twin(clock="wall", time_scale=10.0, seed=0)
    yield server
    server.close()


@pytest.mark.parametrize("how", ["stopped", "crashed"])
def test_a_dead_keepalive_thread_makes_step_raise(wall10, how):
    env = _real(wall10, time_scale=10.0)
    env.reset(seed=0)
    env.step(0)
    ka = env._keepalive
    if how == "stopped":
        ka.stop()
    else:
        def crash(*a, **k):
            raise SystemExit("planted")  # ends the thread, as any BaseException would

        ka._conn.request = crash
        ka.join(timeout=5)
    assert not ka.is_alive()
    with pytest.raises(KeepAliveError, match="keep-alive thread has stopped" + (".*planted" if how == "crashed" else "")):
        env.step(0)
    assert wall10.sim.log[-1]["v"] == [0.0, 0.0, 0.0]  # and the robot was told to stop
    env.close()


@pytest.mark.parametrize("hold_s", [0, -1, 0.05, 0.6, 1.0, float("nan"), float("inf"), True, "0.3", None])
def test_hold_s_outside_its_bound_is_refused(hold_s):
    with pytest.raises(SettingError, match="hold_s"):
        RobotinoRealEnv("127.0.0.1", 1, hold_s=hold_s)  # refused before any connection is made


def test_a_hanging_read_stops_the_keepalive_within_hold_s(fake_robot):
    """A read that hangs 1 s in the middle of an epoch: the controller is blind; the keep-alive stops
    re-posting the set-point hold_s after the last sample it read (not an epoch plus hold_s later)."""
    port = fake_robot.server_address[1]
    env = RobotinoRealEnv("127.0.0.1", port, currents=None, timeout=3.0, hold_s=0.2)
    env.reset()
    env.step(0)
    n_reads = sum(p == "/data/distancesensorarray" for _, p in _FakeRobot.gets)
    _FakeRobot.hang = {"path": "/data/distancesensorarray", "nth": n_reads + 2, "s": 1.0}
    *_, info = env.step(0)
    t_hang = [t for t, p in _FakeRobot.gets if p == "/data/distancesensorarray"][n_reads + 1]
    moving = [t - t_hang for t, v in zip(_FakeRobot.post_times, _FakeRobot.posts) if any(v) and t > t_hang]
    zero = [t - t_hang for t, v in zip(_FakeRobot.post_times, _FakeRobot.posts) if not any(v) and t > t_hang]
    # the last sample read came just before the hanging one: hold_s (0.2) + one post period (0.05) + slack
    assert zero and zero[0] < 0.2 + 0.05 + 0.1, zero
    assert not [t for t in moving if zero[0] < t < 0.9], moving  # nothing moves it while the read hangs
    assert info["hold_lapses"] >= 1
    env.close()


# ---------------------------------------------------------------------- what kept the robot moving
def test_watchdog_stops_and_keepalive_failures_are_in_info(wall10, monkeypatch):
    """A keep-alive that posts once a second at time scale 10 (a 20 ms watchdog): the twin's watchdog
    stops each epoch, and info counts them (the twin's count, and the client's own gaps); failed
    keep-alive posts are counted too."""
    from robotino_env import real_safety

    monkeypatch.setattr(real_safety, "KEEPALIVE_S", 10.0)  # one post a second of wall time
    env = _real(wall10, time_scale=10.0)
    env.reset(seed=0)
    stops0, got = wall10.sim.watchdog_stops, []
    for a in (0, 1, 2, 3):
        *_, info = env.step(a)
        got.append(info)
    assert all(i["watchdog_stops"] >= 1 for i in got), got
    assert sum(i["watchdog_stops"] for i in got) == wall10.sim.watchdog_stops - stops0
    assert sum(i["watchdog_gaps"] for i in got) >= 1
    monkeypatch.setattr(real_safety, "KEEPALIVE_S", 0.05)
    env.close()
    env = _real(wall10, time_scale=10.0)
    env.reset(seed=0)
    *_, info = env.step(0)
    assert info["keepalive_failures"] == 0 and info["watchdog_stops"] == 0
    original = env._keepalive._conn.request
    fails = {"n": 0}

    def flaky(*a, **k):
        fails["n"] += 1
        if fails["n"] % 2:
            raise ConnectionError("planted")
        return original(*a, **k)

    env._keepalive._conn.request = flaky
    *_, info = env.step(1)
    assert info["keepalive_failures"] >= 1
    env.close()


def test_lockstep_reports_no_watchdog_figures(lockstep):
    env = _real(lockstep)
    env.reset(seed=0)
    *_, info = env.step(0)
    assert info["watchdog_stops"] is None and info["keepalive_failures"] is None and info["hold_lapses"] is None
    assert info["ir_beyond_table"] == 0 and info["twin_error"] is None and info["halted"] is None
    env.close()


@pytest.mark.parametrize("clock", ["lockstep", "wall"])
def test_a_failed_twin_simulation_ends_the_episode_and_is_refused_until_reset(clock):
    server = start_twin(clock=clock, time_scale=10.0 if clock == "wall" else 1.0, seed=0)
    try:
        env = _real(server, time_scale=10.0 if clock == "wall" else 1.0)
        env.reset(seed=0)
        env.step(0)
        server.sim.error = "planted divergence"  # what a SimulationError leaves in the twin
        *_, terminated, truncated, info = env.step(1)
        assert "planted divergence" in info["twin_error"] and truncated and not terminated
        with pytest.raises(TwinError, match="planted divergence"):
            env.step(1)
        env.reset(seed=0)  # POST /sim/reset clears it
        *_, truncated, info = env.step(1)
        assert info["twin_error"] is None and not truncated
        env.close()
    finally:
        server.close()


# ---------------------------------------------------------------------- what a robot answers
@pytest.mark.parametrize("answer", [(200, "text/plain", b"OK"), (204, "text/plain", b""),
                                    (201, "application/json", b'{"ok": 1}'), (200, "text/html", b"<p>done</p>")])
def test_any_2xx_answer_to_a_command_is_accepted(fake_robot, answer):
    _FakeRobot.post_answer = answer
    env = RobotinoRealEnv("127.0.0.1", fake_robot.server_address[1], currents=None)
    env.reset()
    env.step(0)
    env.close()
    assert _FakeRobot.posts[-1] == [0.0, 0.0, 0.0] and [robot.SPEED, 0.0, 0.0] in _FakeRobot.posts


def test_distances_that_are_no_metres_of_the_table_warn(fake_robot):
    """A server that sends volts, read as metres: readings above 0.41 clamp to 0.30 V; the env says so."""
    _FakeRobot.readings["/data/distancesensorarray"] = [2.1, 0.35, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 1.2]  # volts
    env = RobotinoRealEnv("127.0.0.1", fake_robot.server_address[1], currents=None)
    with pytest.warns(RuntimeWarning, match='ir_unit="V"'):
        env.reset()
    *_, info = env.step(0)
    assert info["ir_beyond_table"] == 2 * 5  # two of nine in each of the epoch's five samples
    env.close()


def test_metres_read_as_volts_warn_when_the_bumper_is_pressed(fake_robot):
    _FakeRobot.readings["/data/bumper"] = {"value": True}
    _FakeRobot.readings["/data/distancesensorarray"] = [0.04, 0.1, 0.41, 0.41, 0.41, 0.41, 0.41, 0.41, 0.05]  # m
    env = RobotinoRealEnv("127.0.0.1", fake_robot.server_address[1], currents=None, ir_unit="V")
    env.reset()
    env.step(0)
    env.step(0)
    with pytest.warns(RuntimeWarning, match='ir_unit="m"'):
        *_, info = env.step(0)
    assert info["ir_beyond_table"] is None
    env.close()


def test_an_unreachable_robot_is_not_said_to_have_been_stopped():
    with socket.socket() as s:  # a port with nothing listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(RobotinoConnectionError) as got:
        RobotinoRealEnv("127.0.0.1", port, retry_s=0.2)
    message = str(got.value)
    assert "nothing was sent" in message and "stop" not in message, message
    assert "--host and --port" in got.value.render({"host": "--host", "port": "--port"})


def test_currents_auto_on_a_robot_without_api2_names_the_choices(fake_robot, monkeypatch):
    from robotino_env import api2

    monkeypatch.setattr(api2.ctypes.util, "find_library", lambda name: None)
    monkeypatch.setattr(api2, "LIBRARY_DIRS", ())
    with pytest.raises(SettingError, match='currents="auto".*is a robot') as got:
        RobotinoRealEnv("127.0.0.1", fake_robot.server_address[1])
    message = got.value.render({"currents": "--currents", "api2_library": "--api2-library"})
    assert '--currents to one of: "api2"' in message and "None" in message and "--api2-library" in message


def test_currents_auto_on_a_twin_is_sim(lockstep):
    env = gym.make("RobotinoReal-v1", host="127.0.0.1", port=lockstep.port).unwrapped
    _, info = env.reset(seed=0)
    assert env.currents == "sim" and info["currents"] == "sim" and env.observation_space.shape == (16,)
    env.close()


def test_a_twin_with_a_token_takes_the_env_that_carries_it(monkeypatch):
    """Every connection of the env (its own, the keep-alive's, the signal stop's) sends the token;
    without it the twin answers 401 and the env says so."""
    with start_twin(clock="wall", time_scale=10.0, seed=0, token="s3cret-Token_1") as server:
        with pytest.raises(rest.RestError, match="401"):
            _real(server, time_scale=10.0)
        env = _real(server, time_scale=10.0, token="s3cret-Token_1")
        env.reset(seed=0)
        env.step(0)
        assert env.unwrapped._keepalive.posts > 0 and env.unwrapped._keepalive.failed_since is None
        env.halt("SIGTERM")  # the signal stop's own connection
        log = server.sim.log
        assert log[-1]["v"] == [0.0, 0.0, 0.0]
        env.close()
    with start_twin(clock="lockstep", seed=0, token="s3cret-Token_1") as server:  # benchmarks.real: from the environment
        from benchmarks import real as bench

        monkeypatch.setenv(bench.TOKEN_VARIABLE, "s3cret-Token_1")
        cfg = {"sim": False, "host": "127.0.0.1", "port": server.port, "time_scale": 1.0, "currents": "sim",
               "api2_library": None}
        env = bench.make_env(cfg)
        env.reset(seed=0)
        env.close()


def test_a_halt_that_lands_inside_hold_wins():
    """A signal's halt() runs on the main thread, possibly inside KeepAlive.hold (the lock is an RLock):
    the keep-alive must then post zero, not the velocity hold was about to set."""
    from types import SimpleNamespace

    from robotino_env.real_safety import KeepAlive

    ka = KeepAlive(SimpleNamespace(host="127.0.0.1", port=9, timeout=0.1, sid="t", token=None, time_scale=1.0))

    class Racing:  # a velocity whose reading lets the signal in, as a SIGTERM between two bytecodes would
        def __iter__(self):
            ka.halt()
            return iter((0.15, 0.0, 0.0))

    ka.hold(Racing(), time.monotonic() + 10.0)
    assert ka.next_post() == [0.0, 0.0, 0.0]
    ka.hold([0.15, 0.0, 0.0], time.monotonic() + 10.0)  # held at zero until resume()
    assert ka.next_post() == [0.0, 0.0, 0.0]
    ka.resume()
    ka.hold([0.15, 0.0, 0.0], time.monotonic() + 10.0)
    assert ka.next_post() == [0.15, 0.0, 0.0]
