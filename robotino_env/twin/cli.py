"""``python -m robotino_env.twin``: a twin serving until interrupted."""

from __future__ import annotations

import argparse
import json
import sys

from robotino_env.twin.server import IDLE_TIMEOUT_S, MAX_CONNECTIONS, REQUEST_TIMEOUT_S, TwinServer
from robotino_env.twin.simulation import TwinSimulation

_DESCRIPTION = """\
A RobotinoBox simulation that speaks the Robotino's REST API (the robot's endpoints under /data/,
the simulation's own under /sim/: reset, advance, currents, state, log). The first line printed
is the address it serves; off loopback, the next line is the token every request must carry."""


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m robotino_env.twin", description=_DESCRIPTION)
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1, this computer only; 0.0.0.0 serves the network "
                        "and then needs a token)")  # fmt: skip
    p.add_argument("--port", type=int, default=8080, help="port to listen on (default 8080; 0: any free port)")
    p.add_argument("--time-scale", type=float, default=1.0,
                   help="simulated seconds per wall second, wall clock only (default 1)")  # fmt: skip
    p.add_argument("--clock", choices=("wall", "lockstep"), default="wall",
                   help="wall: the simulation runs with the scaled wall clock; lockstep: only on POST /sim/advance "
                        "(default wall)")  # fmt: skip
    p.add_argument("--env", default="RobotinoBox-v4", help="the RobotinoBox version to simulate (default RobotinoBox-v4)")
    p.add_argument("--env-kwargs", default="{}", help="JSON object of the env's keyword arguments (default {})")
    p.add_argument("--seed", type=int, default=None, help="seed of the first reset (default: none)")
    p.add_argument("--token", default=None,
                   help="the token every request must carry as 'Authorization: Bearer TOKEN'; off loopback a random "
                        "one is made and printed when none is given")  # fmt: skip
    p.add_argument("--idle-timeout", type=float, default=IDLE_TIMEOUT_S,
                   help=f"seconds a connection may stay silent between requests (default {IDLE_TIMEOUT_S:g})")
    p.add_argument("--request-timeout", type=float, default=REQUEST_TIMEOUT_S,
                   help=f"seconds from a request's first byte to the end of its body (default {REQUEST_TIMEOUT_S:g})")
    p.add_argument("--max-connections", type=int, default=MAX_CONNECTIONS,
                   help=f"connections served at once, one thread each; more get 503 (default {MAX_CONNECTIONS})")
    p.add_argument("--verbose", action="store_true", help="log every request on stderr")
    return p


def main(argv: list[str] | None = None) -> None:
    p = parser()
    a = p.parse_args(argv)
    try:
        kwargs = json.loads(a.env_kwargs)
    except ValueError as exc:
        p.error(f"--env-kwargs is not JSON: {exc}")
    if not isinstance(kwargs, dict):
        p.error("--env-kwargs must be a JSON object")
    try:
        sim = TwinSimulation(a.env, kwargs, clock=a.clock, time_scale=a.time_scale, seed=a.seed)
    except (ValueError, TypeError) as exc:
        p.error(str(exc))
    try:
        server = TwinServer(sim, a.host, a.port, verbose=a.verbose, token=a.token, idle_timeout=a.idle_timeout,
                            request_timeout=a.request_timeout, max_connections=a.max_connections)  # fmt: skip
    except (ValueError, OSError) as exc:
        sim.stop()
        p.error(f"cannot serve on {a.host}:{a.port}: {exc}")
    host = f"[{a.host}]" if ":" in a.host else a.host
    print(f"twin of {a.env} on http://{host}:{server.port} ({a.clock} clock, time scale {a.time_scale:g})", flush=True)
    if server.token_generated:
        print(f"token: {server.token} (send 'Authorization: Bearer {server.token}' with every request)", flush=True)
    elif server.token is not None:
        print("token: the one given with --token (send 'Authorization: Bearer TOKEN' with every request)", flush=True)
    if not server.loopback:
        print(f"warning: the twin listens on {a.host}, off loopback: anyone who reaches it with the token can drive "
              f"it, reset it and read its log, and plain HTTP carries the token unencrypted; serve only a network "
              f"you trust", file=sys.stderr, flush=True)  # fmt: skip
    try:
        server.serve_forever(poll_interval=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
        sim.stop()
