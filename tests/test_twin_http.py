"""The twin's HTTP layer under abuse, over loopback only: strict framing, slow and silent clients,
many clients at once, the token. Every bad request gets a 4xx, no bad command is applied
(``/sim/log``), and the twin keeps serving (the fuzzers: ``test_twin_fuzz.py``)."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
import time

import pytest

from robotino_env.twin import TwinServer, TwinSimulation, cli, start_twin
from twin_client import exchange, load, percentile, raw, read_answer


@pytest.fixture
def twin():
    server = start_twin(clock="lockstep", seed=0)
    yield server
    server.close()


def _log(port: int) -> list:
    return raw(port, "GET", "/sim/log")[1]


def _commands(port: int) -> list:
    return [e for e in _log(port) if e["kind"] == "omnidrive"]


# ---------------------------------------------------------------------- strict framing
def test_a_gets_body_is_read_and_refused_never_taken_for_the_next_request(twin):
    """A GET carrying a whole omnidrive request as its body: one answer (400), the command not applied."""
    port = twin.port
    smuggled = b"POST /data/omnidrive HTTP/1.1\r\nContent-Length: 9\r\n\r\n[0.1,0,0]"
    request = b"GET /data/bumper HTTP/1.1\r\nContent-Length: %d\r\n\r\n" % len(smuggled) + smuggled
    got, closed = exchange(port, request + b"GET /data/odometry HTTP/1.1\r\n\r\n", 2)
    assert got[0][0] == 400 and "takes no body" in got[0][2]["error"]
    assert got[1][0] == 200 and len(got[1][2]) == 7 and not closed  # the next answer is the odometry's
    assert _log(port) == []
    got, closed = exchange(port, b"GET /data/bumper HTTP/1.1\r\nContent-Length: 0\r\n\r\n", 1)  # an empty one is none
    assert got[0][0] == 200 and not closed


@pytest.mark.parametrize(
    "headers,status",
    [(b"Content-Length: 0_9\r\n", 400), (b"Content-Length: +9\r\n", 400), (b"Content-Length: 9, 9\r\n", 400),
     (b"Content-Length: 0x9\r\n", 400), (b"Content-Length: 9.0\r\n", 400), (b"Content-Length: \xb9\r\n", 400),
     (b"Content-Length: \r\n", 400), (b"Content-Length: 9\r\nContent-Length: 8\r\n", 400),
     (b"Content-Length : 9\r\n", 400), (b"Content-Length: 9\r\n folded\r\n", 400), (b" Content-Length: 9\r\n", 400),
     (b"Content-Length: 9\rX: y\r\n", 400), (b"Content-Length: 99999999999999999999\r\n", 400),
     (b"Content-Length: 70000\r\n", 413), (b"Transfer-Encoding: chunked\r\nContent-Length: 9\r\n", 400)],
)  # fmt: skip
def test_a_body_is_delimited_by_one_plain_content_length_or_refused(twin, headers, status):
    port = twin.port
    got, closed = exchange(port, b"POST /data/omnidrive HTTP/1.1\r\n" + headers + b"\r\n[0.1,0,0]", 1)
    assert got[0][0] == status and isinstance(got[0][2]["error"], str) and closed, headers
    assert _log(port) == []


def test_the_same_content_length_twice_is_one_length(twin):
    got, closed = exchange(twin.port, b"POST /data/omnidrive HTTP/1.1\r\nContent-Length: 9\r\ncontent-length: 9\r\n\r\n"
                                      b"[0.1,0,0]", 1)  # fmt: skip
    assert got[0][0] == 200 and not closed and len(_log(twin.port)) == 1


@pytest.mark.parametrize(
    "line",
    [b"GET  /data/bumper HTTP/1.1", b"GET /data/bumper  HTTP/1.1", b"GET /data/bumper HTTP/1.1 ", b"G(T /data/bumper HTTP/1.1",
     b"GET /data/bumper HTTP/1", b"GET /data/bumper http/1.1", b"GET\t/data/bumper\tHTTP/1.1", b"\x00 / HTTP/1.1"],
)  # fmt: skip
def test_a_request_line_is_three_parts_with_single_spaces(twin, line):
    got, closed = exchange(twin.port, line + b"\r\n\r\n", 1)
    assert got[0][0] == 400 and closed, line


def test_a_head_is_answered_without_a_body(twin):
    s = socket.create_connection(("127.0.0.1", twin.port), timeout=5)
    try:
        s.sendall(b"HEAD /data/bumper HTTP/1.1\r\n\r\nGET /data/bumper HTTP/1.1\r\n\r\n")
        data = b""
        while data.count(b"\r\n\r\n") < 2 or not data.endswith(b"}"):
            data += s.recv(65536)
    finally:
        s.close()
    head, rest = data.split(b"\r\n\r\n", 1)
    assert head.startswith(b"HTTP/1.1 405") and rest.startswith(b"HTTP/1.1 200")  # no body between the two


# ---------------------------------------------------------------------- slow and silent clients
def _closed_within(s: socket.socket, seconds: float) -> tuple[bool, bytes]:
    """Whether the twin closes ``s`` within ``seconds``, and what it sent first."""
    s.settimeout(seconds)
    data = b""
    try:
        while True:
            chunk = s.recv(65536)
            if not chunk:
                return True, data
            data += chunk
    except TimeoutError:
        return False, data
    except ConnectionResetError:
        return True, data


def test_silent_connections_are_closed_after_the_idle_timeout_and_free_their_threads():
    server = start_twin(clock="lockstep", seed=0, idle_timeout=0.4, request_timeout=0.4)
    try:
        base = threading.active_count()
        socks = [socket.create_connection(("127.0.0.1", server.port), timeout=5) for _ in range(40)]
        busy = socks[0]
        busy.sendall(b"GET /data/bumper HTTP/1.1\r\n\r\n")  # one answered, then idle: closed too
        deadline = time.monotonic() + 5.0
        while threading.active_count() < base + 40 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert threading.active_count() >= base + 40  # a thread each
        t0 = time.monotonic()
        results = [_closed_within(s, 5.0) for s in socks]
        assert all(closed for closed, _ in results) and time.monotonic() - t0 < 3.0
        assert results[0][1].startswith(b"HTTP/1.1 200") and all(data == b"" for _, data in results[1:])
        while threading.active_count() > base and time.monotonic() < deadline + 5.0:
            time.sleep(0.01)
        assert threading.active_count() <= base  # the threads ended with their connections
        assert raw(server.port, "GET", "/data/bumper")[0] == 200
    finally:
        for s in socks:
            s.close()
        server.close()


@pytest.mark.parametrize(
    "start",
    [b"", b"GET /data/bumper HTTP/1.1\r\n", b"POST /data/omnidrive HTTP/1.1\r\nContent-Length: 500\r\n\r\n[0.1"],
)  # fmt: skip
def test_a_trickling_request_gets_408_at_its_deadline(start):
    """A client that sends a byte at a time never finishes its request: 408 at the request's deadline
    (counted from its first byte), not one idle timeout per byte."""
    server = start_twin(clock="lockstep", seed=0, idle_timeout=5.0, request_timeout=0.6)
    s = socket.create_connection(("127.0.0.1", server.port), timeout=5)
    try:
        s.sendall(start or b"G")
        t0 = time.monotonic()
        for b in b"X-Slow: " + b"a" * 100:
            try:
                s.sendall(bytes([b]))
            except OSError:
                break
            time.sleep(0.05)
            if time.monotonic() - t0 > 3.0:
                break
        closed, data = _closed_within(s, 3.0)
        assert closed and data.startswith(b"HTTP/1.1 408") and time.monotonic() - t0 < 3.0, data[:100]
        assert _log(server.port) == []
    finally:
        s.close()
        server.close()


def test_connections_beyond_the_bound_get_503_and_the_bound_frees_up():
    server = start_twin(clock="lockstep", seed=0, max_connections=4, idle_timeout=0.5)
    try:
        held = [socket.create_connection(("127.0.0.1", server.port), timeout=5) for _ in range(4)]
        for s in held:  # each served: the four threads exist
            s.sendall(b"GET /data/bumper HTTP/1.1\r\n\r\n")
            assert read_answer(s, b"")[0][0] == 200
        got, closed = exchange(server.port, b"GET /data/bumper HTTP/1.1\r\n\r\n", 1)
        assert got[0][0] == 503 and "at most 4" in got[0][2]["error"] and closed
        for s in held:
            s.close()
        deadline = time.monotonic() + 5.0
        while len(server.clients) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert raw(server.port, "GET", "/data/bumper")[0] == 200
    finally:
        server.close()


# ---------------------------------------------------------------------- many clients at once
def test_200_clients_times_20_requests_are_all_answered():
    """200 connections opened at once, 20 GETs each: every one answered 200, no connect or request
    timeout (the listen backlog holds the burst; one thread per connection)."""
    server = start_twin(clock="lockstep", seed=0)
    try:
        result = load(server.port, clients=200, requests=20, timeout=10.0)
        lat = result["latencies"]
        print(f"200 x 20: p50 {1e3 * percentile(lat, 0.5):.1f} ms, p99 {1e3 * percentile(lat, 0.99):.1f} ms, "
              f"max {1e3 * lat[-1]:.1f} ms, {result['wall_s']:.2f} s")  # fmt: skip
        assert result["failures"] == [] and len(result["statuses"]) == 4000
        assert set(result["statuses"]) == {200}
        assert raw(server.port, "GET", "/data/bumper")[0] == 200
    finally:
        server.close()


def test_the_listen_backlog_and_the_thread_bound_fit_200_clients(twin):
    assert twin.request_queue_size >= 200 and twin.max_connections >= 200


# ---------------------------------------------------------------------- the token
class _OffLoopback(TwinServer):
    """A server that takes itself for bound to all interfaces while listening on 127.0.0.1 only, so
    that the off-loopback rules are tested without serving the network."""

    def server_bind(self) -> None:
        super().server_bind()
        self.server_address = ("0.0.0.0", self.server_address[1])


def _requests_need(port: int, token: str) -> None:
    for headers in ({}, {"Authorization": "Bearer wrong"}, {"Authorization": token}, {"Authorization": f"Basic {token}"}):
        got, closed = exchange(port, b"POST /data/omnidrive HTTP/1.1\r\nContent-Length: 9\r\n"
                               + b"".join(f"{k}: {v}\r\n".encode() for k, v in headers.items()) + b"\r\n[0.1,0,0]", 1)
        assert got[0][0] == 401 and "token" in got[0][2]["error"] and closed, headers
        assert got[0][1]["www-authenticate"].startswith("Bearer")
    auth = {"Authorization": f"Bearer {token}"}
    assert raw(port, "GET", "/sim/log", headers=auth) == (200, [])  # none of them was applied
    assert raw(port, "POST", "/data/omnidrive", b"[0.1,0,0]", {"Authorization": f"bearer {token}"})[0] == 200
    assert len(raw(port, "GET", "/sim/log", headers=auth)[1]) == 1


def test_loopback_needs_no_token_unless_one_is_given():
    sim = TwinSimulation(clock="lockstep", seed=0)
    with TwinServer(sim, "127.0.0.1", 0).serve_in_thread() as server:
        assert server.loopback and server.token is None and not server.token_generated
        assert raw(server.port, "GET", "/data/bumper")[0] == 200
    with start_twin(seed=0, token="s3cret-Token_1") as server:
        assert server.token == "s3cret-Token_1" and not server.token_generated
        _requests_need(server.port, "s3cret-Token_1")


def test_off_loopback_every_request_needs_the_generated_token():
    sim = TwinSimulation(clock="lockstep", seed=0)
    with _OffLoopback(sim, "127.0.0.1", 0).serve_in_thread() as server:
        assert not server.loopback and server.token_generated and len(server.token) >= 32
        _requests_need(server.port, server.token)
    sim = TwinSimulation(clock="lockstep", seed=0)
    with _OffLoopback(sim, "127.0.0.1", 0, token="given").serve_in_thread() as server:
        assert server.token == "given" and not server.token_generated
        _requests_need(server.port, "given")


@pytest.mark.parametrize("token", ["", "two words", "caf\u00e9", 7])
def test_a_token_is_a_bearer_token(token):
    sim = TwinSimulation(clock="lockstep", seed=0)
    with pytest.raises(ValueError, match="token"):
        TwinServer(sim, "127.0.0.1", 0, token=token)


def test_the_command_line_prints_the_address_first_then_the_token_and_warns_off_loopback(monkeypatch, capsys):
    served = []

    class Quick(_OffLoopback):
        def serve_forever(self, poll_interval: float = 0.5) -> None:
            served.append(self)
            raise KeyboardInterrupt

    monkeypatch.setattr(cli, "TwinServer", Quick)
    cli.main(["--port", "0", "--clock", "lockstep", "--host", "127.0.0.1"])
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert lines[0].startswith("twin of RobotinoBox-v4 on http://127.0.0.1:") and "lockstep clock" in lines[0]
    assert lines[1] == f"token: {served[0].token} (send 'Authorization: Bearer {served[0].token}' with every request)"
    assert err.startswith("warning: the twin listens on 127.0.0.1, off loopback")
    monkeypatch.setattr(cli, "TwinServer", type("QuickLoopback", (TwinServer,), {"serve_forever": Quick.serve_forever}))
    cli.main(["--port", "0", "--clock", "lockstep", "--token", "abc"])
    out, err = capsys.readouterr()
    assert out.splitlines()[1].startswith("token: the one given with --token") and "abc" not in out and err == ""


def test_the_command_line_help_explains_every_option():
    out = subprocess.run([sys.executable, "-m", "robotino_env.twin", "--help"], capture_output=True, text=True,
                         timeout=120)  # fmt: skip
    assert out.returncode == 0 and out.stdout.startswith("usage: python -m robotino_env.twin")
    blocks, current = {}, None  # the options section: each option's lines, up to the next option
    for line in out.stdout.split("\noptions:\n", 1)[1].splitlines():
        if line.startswith("  -"):
            current = line.split()[0].rstrip(",")
            blocks[current] = line.split(None, 1)[1:]
        elif current is not None:
            blocks[current].append(line.strip())
    for option in ("--host", "--port", "--time-scale", "--clock", "--env", "--env-kwargs", "--seed", "--token",
                   "--idle-timeout", "--request-timeout", "--max-connections", "--verbose"):  # fmt: skip
        words = " ".join(blocks[option]).split()
        assert len(words) >= 4, (option, words)  # a metavar and a sentence, not a bare option
