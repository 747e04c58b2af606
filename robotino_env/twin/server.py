"""The twin's HTTP server: one thread per connection, bounded, and a token off loopback."""

from __future__ import annotations

import ipaddress
import json
import math
import re
import secrets
import socket
import socketserver
import threading
from typing import Any

from robotino_env.twin import routes
from robotino_env.twin.http import TwinRequestHandler, http_date
from robotino_env.twin.simulation import TwinSimulation

#: Seconds a connection may stay silent between requests before the twin closes it.
IDLE_TIMEOUT_S = 30.0
#: Seconds from a request's first byte to the end of its body (and to write its answer).
REQUEST_TIMEOUT_S = 10.0
#: Open connections served at once; one more is answered 503 and closed.
MAX_CONNECTIONS = 256
#: The listen backlog: connections the kernel holds while the accept loop catches up (socketserver's
#: default of 5 dropped connects under 200 simultaneous clients).
LISTEN_BACKLOG = 1024

_TOKEN_CHARS = re.compile(r"[A-Za-z0-9\-._~+/]+=*")  # RFC 6750's token68: what a Bearer header carries


class TwinServer(socketserver.ThreadingMixIn, socketserver.TCPServer):
    """The HTTP server of one twin; ``serve_in_thread()`` for tests, ``serve_forever()`` for the CLI.

    :param sim: the simulation it serves.
    :param host: the address to listen on. Off loopback (``0.0.0.0``, a LAN address) every request
        must carry ``token``; without one given, a random one is made (``token``,
        ``token_generated``). On loopback no token is needed unless one is given.
    :param token: the Bearer token requests must carry, or None.
    :param idle_timeout: seconds a connection may stay silent between requests.
    :param request_timeout: seconds from a request's first byte to the end of its body.
    :param max_connections: connections served at once (one thread each); more are refused (503).
    """

    daemon_threads = True
    block_on_close = False  # close() cuts the connections itself; no list of finished threads to keep
    allow_reuse_address = True
    request_queue_size = LISTEN_BACKLOG

    def __init__(self, sim: TwinSimulation, host: str = "127.0.0.1", port: int = 8080, verbose: bool = False, *,
                 token: str | None = None, idle_timeout: float = IDLE_TIMEOUT_S,
                 request_timeout: float = REQUEST_TIMEOUT_S, max_connections: int = MAX_CONNECTIONS) -> None:  # fmt: skip
        for name, value in (("idle_timeout", idle_timeout), ("request_timeout", request_timeout)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number of seconds > 0, got {value!r}")
        if isinstance(max_connections, bool) or not isinstance(max_connections, int) or max_connections < 1:
            raise ValueError(f"max_connections must be an integer >= 1, got {max_connections!r}")
        if token is not None and (not isinstance(token, str) or not _TOKEN_CHARS.fullmatch(token)):
            raise ValueError("token must be a non-empty string of letters, digits and -._~+/ (a Bearer token)")
        if ":" in host:
            self.address_family = socket.AF_INET6
        super().__init__((host, port), TwinRequestHandler)
        self.sim, self.verbose = sim, verbose
        self.idle_timeout, self.request_timeout = float(idle_timeout), float(request_timeout)
        self.max_connections = max_connections
        #: Whether the twin listens on a loopback address only (reachable from this computer alone).
        self.loopback = ipaddress.ip_address(self.server_address[0]).is_loopback
        #: Whether ``token`` was made here (off loopback, none given): the CLI prints it.
        self.token_generated = token is None and not self.loopback
        self.token: str | None = secrets.token_urlsafe(24) if self.token_generated else token
        self._serve_thread: threading.Thread | None = None
        self.clients: set[socket.socket] = set()  # open client connections, cut by close()
        self.clients_lock = threading.Lock()

    @property
    def port(self) -> int:
        return int(self.server_address[1])

    def respond(self, method: str, target: str, body: bytes) -> tuple[int, Any]:
        """The answer to one delimited request (the handler's call)."""
        return routes.respond(self.sim, method, target, body)

    def process_request(self, request: Any, client_address: Any) -> None:
        """A thread for the connection, or a 503 when ``max_connections`` are open."""
        with self.clients_lock:
            full = len(self.clients) >= self.max_connections
            if not full:
                self.clients.add(request)
        if not full:
            super().process_request(request, client_address)
            return
        body = json.dumps({"error": f"the twin serves at most {self.max_connections} connections at once"}).encode()
        try:
            request.settimeout(0.5)
            request.sendall(f"HTTP/1.1 503 Service Unavailable\r\nServer: robotino-twin\r\nDate: {http_date()}\r\n"
                            f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\nConnection: close\r\n"
                            f"\r\n".encode("latin-1") + body)  # fmt: skip
        except OSError:
            pass
        self.shutdown_request(request)

    def shutdown_request(self, request: Any) -> None:
        with self.clients_lock:
            self.clients.discard(request)
        super().shutdown_request(request)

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


def start_twin(port: int = 0, clock: str = "lockstep", time_scale: float = 1.0, env_id: str = "RobotinoBox-v4",
               env_kwargs: dict[str, Any] | None = None, seed: int | None = None, **server: Any) -> TwinServer:  # fmt: skip
    """A twin serving on 127.0.0.1 in a background thread (``port`` 0: a free port, see ``.port``).

    :param server: ``TwinServer``'s keyword arguments (``token``, ``idle_timeout``, ...).
    """
    sim = TwinSimulation(env_id, env_kwargs, clock=clock, time_scale=time_scale, seed=seed)
    try:
        return TwinServer(sim, "127.0.0.1", port, **server).serve_in_thread()
    except BaseException:
        sim.stop()
        raise
