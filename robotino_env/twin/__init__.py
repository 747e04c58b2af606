"""A RobotinoBox simulation that speaks the Robotino's REST API: the twin of a real robot.

    python -m robotino_env.twin --port 8080 [--time-scale 1.0] [--clock wall|lockstep]
                                [--env RobotinoBox-v4] [--env-kwargs JSON] [--seed S]
                                [--host 127.0.0.1] [--token TOKEN]

The robot's endpoints (``robotino_env.rest``) live under ``/data/``; the simulation's own
controls under ``/sim/``:

- ``POST /sim/reset`` ``{"seed": int|null, "pose": [x, y, yaw]|null}``: RobotinoBox's reset.
- ``POST /sim/advance`` ``{"samples": n}``: simulate the next n 10 Hz samples (lockstep clock only;
  409 else). With ``"read": [paths]`` (among ``/data/bumper``, ``/data/distancesensorarray``,
  ``/data/analoginputarray``, ``/data/odometry``, ``/sim/currents``) it also answers
  ``"readings"``: for each sample, ``{path: the body GET path serves}``, made by the same route
  handlers right after that sample (RobotinoReal-v1 reads a lockstep twin so: one round trip
  instead of four per sample).
- ``GET /sim/currents``: the latest sample's motor currents M1-M3 in A (the REST API has none).
- ``GET /sim/state``: simulated time, pose, wheel set-points, watchdog stops, clock, ``error``.
- ``GET /sim/log``: the last 1,000 omnidrive commands and watchdog stops (simulated and wall time).

``GET /data/controllerinfo`` names the server a twin (``"twin": true``, its clock and time scale)
and gives the speed guard's ``limits``.

**Clock.** ``wall``: a thread simulates one 10 Hz sample at a time as ``--time-scale`` times the
wall clock passes; a sample is simulated once its 100 ms have passed, so readings lag the clock by
up to one sample (plus the time to simulate it). ``lockstep``: samples run only on
``/sim/advance``, so a test is the same on a loaded machine.

**Drive.** An omnidrive command ``[vx, vy, omega]`` becomes wheel set-points (API2's inverse
kinematics, ``robot.wheel_speeds``) at the physics step of its arrival (its simulated time, rounded
up to the env's physics-step grid: 4 ms on RobotinoBox-v4's default floor, 5 ms on v2's), and reaches the servos along RobotinoBox's ramp (``drive.ramp_share``) from
the set-point the wheels had then. A command equal to the current one only feeds the watchdog.
200 ms of simulated time without a command (``rest.WATCHDOG_S``) set the set-points to zero, as on
the robot. With the commands at the epoch boundaries, this is RobotinoBox's ``step``, number for
number (``tests/test_twin.py``). A command beyond the robot's reach (a wheel faster than the
servos' 10 rad/s: 0.40 m/s in every direction, 3.03 rad/s in place; ``SpeedLimits``) is refused
with a 400 and never applied.

**Sensors** (each from the latest 10 Hz sample, means over its 100 ms as in RobotinoBox): bumper;
distances in m through API2's table (``rest.ir_distance``); the accelerometer on analog inputs 0-2
through ``rest.DEFAULT_ACCEL_CALIBRATION``; odometry integrated from the simulated wheel speeds at
every physics step (API2's forward kinematics); power management with a constant 24.0 V
(**choice**: no battery model).

**Failures are loud.** Once RobotinoBox refuses a sample (a ``SimulationError``: a diverged or
escaped state), every ``/data/`` request, ``/sim/currents`` and ``/sim/advance`` answer 503 with
``{"error": ...}`` until ``POST /sim/reset``; ``/sim/state`` shows the error. A frozen sample is
never served as a reading.

**Server.** One thread per connection (``socketserver``), at most ``--max-connections`` at once,
a listen backlog of 1,024, an idle timeout between requests and a deadline for each request; no
dependency to install, and enough for one robot's traffic (``benchmarks.real`` measures it). The
request line and headers are parsed by the twin itself, strictly (``robotino_env.twin.http``), and
each answer leaves in one write. A malformed request gets a 4xx with ``{"error": ...}`` and changes
nothing; a handler's failure a JSON 500, and the twin keeps serving. Off loopback, every request
must carry a token (``--token``, or one made and printed at start) as ``Authorization: Bearer``.

The parts: ``simulation`` (clock, watchdog, odometry, speed guard), ``http`` (the request parser),
``routes`` (the paths and their checks), ``server`` (``TwinServer``, ``start_twin``), ``cli``.
"""

from __future__ import annotations

from robotino_env.twin.cli import main
from robotino_env.twin.routes import SAMPLE_READINGS, BadRequest, parse_omnidrive
from robotino_env.twin.server import TwinServer, start_twin
from robotino_env.twin.simulation import SpeedLimits, TwinSimulation

__all__ = ["SAMPLE_READINGS", "BadRequest", "SpeedLimits", "TwinServer", "TwinSimulation", "main", "parse_omnidrive",
           "start_twin"]
