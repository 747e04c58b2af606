"""How a new wheel set-point reaches the servos: the drive's dead time and ramp, one physics step at a time.

RobotinoBox changes its set-points at each epoch's start (``SetpointRamp.epoch_control``); the REST
twin at any physics step (``RampedSetpoints``). Both take the share of the change at each step from
``SetpointRamp.share`` and blend it as ``share * (target - start) + start``, so the same commands
give the same numbers (``tests/test_twin.py`` checks it).
"""

from __future__ import annotations

import numpy as np

from robotino_env.drive import Drive, ramp_share

__all__ = ["RampedSetpoints", "SetpointRamp"]


class SetpointRamp:
    """The set-point shape of a drive at a timestep.

    :param drive: its ``dead_time`` and ``ramp_time`` shape the change (``robotino_env.drive``).
    :param timestep: the physics timestep, in s.
    :param frame_skip: physics steps per epoch (the length of ``profile``).
    """

    def __init__(self, drive: Drive, timestep: float, frame_skip: int) -> None:
        self.drive, self.timestep, self.frame_skip = drive, float(timestep), int(frame_skip)
        #: (frame_skip, 1) share of an epoch's set-point change at each of its physics steps, or None
        #: where the change applies at once (v0).
        self.profile: np.ndarray | None = (
            None if drive.dead_time <= 0.0 and drive.ramp_time <= 0.0 else self.share(1, self.frame_skip)[:, None]
        )

    def share(self, first: int, count: int) -> np.ndarray:
        """Share of a set-point change applied at physics steps ``first`` .. ``first + count - 1``
        after it (step 1 is the first step after the change; each step runs with its end's value)."""
        if self.drive.dead_time > 0.0 or self.drive.setpoint_at != "end":  # v2: the set-point waits, then ramps
            elapsed = np.arange(first - 1, first - 1 + count, dtype=np.float64) * self.timestep
            return self.drive.setpoint_shape(elapsed, self.timestep)
        return ramp_share(self.drive.ramp_time, self.timestep, first, count)

    def finished(self, steps: int) -> bool:
        """Whether a change is complete ``steps`` physics steps after it."""
        ramp, dead = self.drive.ramp_time, self.drive.dead_time
        if self.drive.setpoint_at == "start":  # the last step ran with the value at its start
            return steps >= 1 and (steps - 1) * self.timestep >= dead + ramp
        if dead <= 0.0:
            return ramp <= 0.0 or min(steps * self.timestep / ramp, 1.0) == 1.0
        return steps * self.timestep >= dead + ramp

    def epoch_control(self, start: np.ndarray, target: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Fill ``out`` (..., frame_skip, nu) with an epoch's set-points from ``start`` to ``target``
        (each (..., nu)), then the servo's shortfall (``Drive.servo_setpoint``: v2 to v4)."""
        if self.profile is None:
            out[...] = target[..., None, :]
        else:
            np.multiply(self.profile, (target - start)[..., None, :], out=out)
            out += start[..., None, :]
        if self.drive.shortens:  # v2 to v4: the servo falls short (axle friction over kv, speed shortfall)
            out[...] = self.drive.servo_setpoint(out)
        return out


class RampedSetpoints:
    """Wheel set-points that may change at any physics step (the REST twin's drive).

    A change starts from where the set-points are: from the last target if its ramp is complete,
    else from the last physics step's set-points.
    """

    def __init__(self, ramp: SetpointRamp, nu: int = 3) -> None:
        self.ramp = ramp
        self.target = np.zeros(nu)  #: the set-points commanded (rad/s)
        self.start = np.zeros(nu)  #: where the running change started
        self.current = np.zeros(nu)  #: the set-points of the last physics step
        self.steps_since_change = 1 << 30  # a fresh drive is at rest, its ramp long complete

    def change(self, target: np.ndarray) -> None:
        """Ramp to ``target`` from the next physics step on (a target equal to the current one changes nothing)."""
        if np.array_equal(target, self.target):
            return
        self.start = self.target.copy() if self.ramp.finished(self.steps_since_change) else self.current.copy()
        self.target = np.array(target, dtype=np.float64)
        self.steps_since_change = 0

    def next(self, n: int) -> np.ndarray:
        """The set-points of the next ``n`` physics steps, (n, nu), before the servo's shortfall."""
        share = self.ramp.share(self.steps_since_change + 1, n)
        out = share[:, None] * (self.target - self.start) + self.start
        self.steps_since_change += n
        self.current = out[-1].copy()
        return out
