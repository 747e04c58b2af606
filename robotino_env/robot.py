"""The Robotino of Maye & Engel's experiment, defined once for the simulated and the real env.

What a RobotinoBox simulation (``robotino_box``), the REST twin (``twin``) and the env on a real
robot (``real``) share: the channels and their order, the observation bounds, the four movements,
the epoch (0.5 s, sampled at 10 Hz), how an epoch's samples become its observation, the paper's
utility, and the wheel geometry for the omnidrive's kinematics. Pure numpy, no MuJoCo.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

#: Channel names of the observation, in order (bumper, M1-M3, accel_x/y/z, IR1-IR9).
CHANNEL_NAMES: tuple[str, ...] = (
    ("bumper", "M1", "M2", "M3", "accel_x", "accel_y", "accel_z")
    + tuple(f"IR{i}" for i in range(1, 10))
)
#: The motor-current channels (observation indices 1-3); an env without currents drops them.
MOTOR_CHANNELS: tuple[str, ...] = ("M1", "M2", "M3")
#: Action names, index = action.
ACTION_NAMES: tuple[str, ...] = ("forward", "backward", "left", "right")
#: Unit body-velocity directions of the four actions in the robot frame (x forward, y left).
ACTION_DIRECTIONS = np.array([(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)])
#: The paper's set-point speed, m/s (AUTHORS: 150 mm/s).
SPEED = 0.15

#: Seconds per epoch, and samples per second inside it (the paper: 0.5 s, 10 Hz).
EPOCH_DURATION = 0.5
SAMPLE_RATE = 10.0
SAMPLES_PER_EPOCH = 5

WHEEL_ANGLES_DEG = (60.0, 180.0, 300.0)  # API2, PLAYER
WHEEL_RADIUS = 0.040  # m, API2
WHEEL_DISTANCE = 0.132  # m from the centre, API2
GEAR = 16.0  # API2
ROBOT_RADIUS = 0.185  # m, bumper ring

#: Observation bounds per channel, in CHANNEL_NAMES order (0/1, A, m/s^2, V).
OBS_LOW = np.array([0.0] + [0.0] * 3 + [-30.0] * 3 + [0.0] * 9, dtype=np.float32)
OBS_HIGH = np.array([1.0] + [2.0] * 3 + [30.0] * 3 + [3.5] * 9, dtype=np.float32)

#: Weights of the paper's utility (Methods A).
UTILITY_WEIGHTS = {"bumper": 1.0, "motor_avg": 0.2, "motor_inc": 0.2, "accel": 0.2}
#: Standard gravity: the utility measures acceleration changes in g (see ``utility_terms``).
G0 = 9.80665


def channel_indices(currents: bool = True) -> np.ndarray:
    """Indices into CHANNEL_NAMES of the channels an env observes (all, or all but M1-M3)."""
    return np.array([i for i, n in enumerate(CHANNEL_NAMES) if currents or n not in MOTOR_CHANNELS])


def channel_names(currents: bool = True) -> tuple[str, ...]:
    """The observed channel names, in order; without currents, M1-M3 are left out."""
    return tuple(CHANNEL_NAMES[i] for i in channel_indices(currents))


def observation_space(currents: bool = True) -> spaces.Box:
    """The Box of the observation: 16 channels, or 13 without M1-M3."""
    idx = channel_indices(currents)
    return spaces.Box(OBS_LOW[idx], OBS_HIGH[idx], dtype=np.float32)


def action_space() -> spaces.Discrete:
    """``Discrete(4)``: forward, backward, left, right."""
    return spaces.Discrete(len(ACTION_NAMES))


def wheel_speeds(velocity_xy: np.ndarray, omega: float = 0.0) -> np.ndarray:
    """Inverse kinematics of the three omniwheels (API2 ``project()``).

    w_i = (d_i . v + R * omega) / r_w with d_i = (-sin a_i, cos a_i).

    :param velocity_xy: body velocity (vx, vy) in m/s, robot frame.
    :param omega: yaw rate in rad/s.
    :return: wheel speeds in rad/s, shape (3,).
    """
    a = np.radians(WHEEL_ANGLES_DEG)
    d = np.stack([-np.sin(a), np.cos(a)], axis=1)
    return (d @ np.asarray(velocity_xy, dtype=np.float64) + WHEEL_DISTANCE * omega) / WHEEL_RADIUS


def body_velocity(wheel: np.ndarray) -> np.ndarray:
    """Forward kinematics: wheel speeds (rad/s, (..., 3)) to (vx, vy, omega) (m/s, m/s, rad/s).

    The exact inverse of :func:`wheel_speeds` (the 3 x 3 matrix is invertible for the 120 deg layout).
    """
    return np.asarray(wheel, dtype=np.float64) @ _FORWARD_T


_A = np.radians(WHEEL_ANGLES_DEG)
# wheel = M @ (vx, vy, omega); the forward kinematics is its inverse (transposed for row vectors)
_FORWARD_T = np.linalg.inv(np.column_stack([-np.sin(_A), np.cos(_A), np.full(3, WHEEL_DISTANCE)]) / WHEEL_RADIUS).T


def epoch_observation(samples: np.ndarray) -> np.ndarray:
    """An epoch's observation from its 10 Hz samples (n, channels), in CHANNEL_NAMES order.

    Each channel's mean over the samples, but the bumper (column 0) is the last sample's, so that
    leaving a wall is not punished; float32. A batch (k, n, channels) gives (k, channels), row by
    row the same numbers (the vector env's robots).
    """
    obs = samples.mean(axis=-2).astype(np.float32)
    obs[..., 0] = samples[..., -1, 0]
    return obs


def utility_terms(
    bumper: float, currents: np.ndarray | None, accels: np.ndarray, accel_unit: float = G0
) -> dict[str, float]:
    """The paper's utility, term by term, each already weighted (so each is <= 0).

    u = -bumper - sum_m 0.2 * motor_avg - sum_m 0.2 * motor_inc - 0.2 * max_xyz |d_accel|

    :param bumper: the epoch's bumper channel (0 or 1).
    :param currents: (1 + n_samples, 3) motor currents in A: row 0 is the last 10 Hz sample of the
        previous epoch, rows 1.. the epoch's samples. motor_avg averages rows 1..; motor_inc is each
        motor's largest rise between consecutive rows; both clipped to [0, 2]. None where no
        currents are measured: the dict then has no motor terms (none are invented).
    :param accels: (1 + n_samples, 3) accelerometer samples in m/s^2, rows as for ``currents``;
        d_accel is each axis's largest absolute change between consecutive rows, in units of
        ``accel_unit``, clipped to [0, 2].
    :param accel_unit: the unit of d_accel in m/s^2: g (default) or 1.0 for m/s^2. The paper's range
        [-2, 2] is the full scale of a +-2 g MEMS accelerometer; in m/s^2 every direction change
        saturates the term (see the RobotinoBox docstring for the measurement behind the default).
    :return: dict with keys bumper, motor_avg, motor_inc, accel (bumper and accel without currents).
    """
    w = UTILITY_WEIGHTS
    d_accel = min(float(np.abs(accels[1:] - accels[:-1]).max()) / accel_unit, 2.0)
    terms = {"bumper": -w["bumper"] * float(bumper)}
    if currents is not None:
        motor_avg = np.minimum(np.maximum(currents[1:].mean(axis=0), 0.0), 2.0)
        steps = currents[1:] - currents[:-1]
        motor_inc = np.minimum(np.maximum(steps.max(axis=0), 0.0), 2.0)
        terms["motor_avg"] = -w["motor_avg"] * float(motor_avg.sum())
        terms["motor_inc"] = -w["motor_inc"] * float(motor_inc.sum())
    terms["accel"] = -w["accel"] * d_accel
    return terms


def utility_terms_batch(
    bumper: np.ndarray, currents: np.ndarray | None, accels: np.ndarray, accel_unit: float = G0
) -> dict[str, np.ndarray]:
    """:func:`utility_terms` of k epochs at once, as float64 arrays (k,): the vector env's robots.

    ``bumper`` (k,), ``currents`` and ``accels`` (k, 1 + n_samples, 3), rows as in
    :func:`utility_terms`. Every array operation is the one :func:`utility_terms` does on a row, so
    each robot's terms equal its single env's bit for bit (``tests/test_vector.py``).
    """
    w = UTILITY_WEIGHTS
    d_accel = np.minimum(np.abs(accels[:, 1:] - accels[:, :-1]).max(axis=(1, 2)) / accel_unit, 2.0)
    terms = {"bumper": -w["bumper"] * np.asarray(bumper, dtype=np.float64)}
    if currents is not None:
        motor_avg = np.minimum(np.maximum(currents[:, 1:].mean(axis=1), 0.0), 2.0)
        steps = currents[:, 1:] - currents[:, :-1]
        motor_inc = np.minimum(np.maximum(steps.max(axis=1), 0.0), 2.0)
        terms["motor_avg"] = -w["motor_avg"] * motor_avg.sum(axis=1)
        terms["motor_inc"] = -w["motor_inc"] * motor_inc.sum(axis=1)
    terms["accel"] = -w["accel"] * d_accel
    return terms


def utility(terms: dict[str, float]) -> float:
    """The reward: the sum of the terms, added in the order bumper, motor_avg, motor_inc, accel."""
    total = terms["bumper"]
    for key in ("motor_avg", "motor_inc"):
        if key in terms:
            total = total + terms[key]
    return float(total + terms["accel"])
