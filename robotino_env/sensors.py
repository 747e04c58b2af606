"""Sensor models of the Robotino: Sharp IR curve, motor current, and the paper's utility.

Pure numpy functions, so every formula can be checked by hand in the tests.
"""

from __future__ import annotations

import numpy as np

#: Sharp GP2D120 / GP2Y0A41SK0F voltage table of the Robotino API2 (via FAWKES), as
#: (volts, metres) pairs. Between 4 and 41 cm the reading is interpolated linearly in this table.
IR_TABLE_API2 = np.array(
    [
        (0.30, 0.41),
        (0.39, 0.35),
        (0.41, 0.30),
        (0.50, 0.25),
        (0.75, 0.18),
        (0.80, 0.16),
        (0.95, 0.14),
        (1.05, 0.12),
        (1.30, 0.10),
        (1.40, 0.09),
        (1.55, 0.08),
        (1.80, 0.07),
        (2.35, 0.05),
        (2.55, 0.04),
    ]
)
#: Peak of the fold-back region (WEBOTS SharpGP2Y0A41SK0F.proto: 3.03 V at 3 cm); closer than
#: that Webots' lookup table holds the first value, and so do we.
IR_PEAK = (0.03, 3.03)
#: Reading with nothing in range (beyond 0.41 m, or no hit at all).
IR_NO_HIT_VOLTS = 0.30
IR_MAX_RANGE = 0.41

# Breakpoints in increasing distance for one np.interp call: MuJoCo's -1 (no hit) maps to 0.3 V,
# distances from 0 to 3 cm to the 3.03 V peak, then the API2 table; beyond 0.41 m np.interp holds
# the last value, 0.3 V. Distances between -1 and 0 do not occur.
_IR_D = np.concatenate([[-1.0, -0.5, 0.0, IR_PEAK[0]], IR_TABLE_API2[::-1, 1]])
_IR_V = np.concatenate([[IR_NO_HIT_VOLTS, IR_NO_HIT_VOLTS, IR_PEAK[1], IR_PEAK[1]], IR_TABLE_API2[::-1, 0]])


def ir_voltage(distance: np.ndarray | float) -> np.ndarray:
    """Noise-free IR voltage for a measured distance.

    :param distance: distance from the sensor face in metres; MuJoCo's rangefinder gives -1 for
        no hit, which reads like open space.
    :return: volts, same shape as ``distance``.
    """
    return np.interp(distance, _IR_D, _IR_V)


def motor_current(
    torque: np.ndarray | float, offset: float, torque_constant: float, gear: float = 16.0
) -> np.ndarray:
    """Motor current from the wheel torque: I = I0 + |tau| / (G * k_t), clipped to [0, 2] A.

    :param torque: wheel torque in N m (after the gear).
    :param offset: no-load current I0 in A.
    :param torque_constant: motor torque constant k_t in N m / A.
    :param gear: gear ratio G (16:1 on the Robotino, API2).
    """
    i = offset + np.abs(np.asarray(torque, dtype=np.float64)) / (gear * torque_constant)
    return np.clip(i, 0.0, 2.0)


#: Weights of the paper's utility (Methods A).
UTILITY_WEIGHTS = {"bumper": 1.0, "motor_avg": 0.2, "motor_inc": 0.2, "accel": 0.2}


#: Standard gravity: the utility measures acceleration changes in g (see ``utility_terms``).
G0 = 9.80665


def utility_terms(
    bumper: float, currents: np.ndarray, accels: np.ndarray, accel_unit: float = G0
) -> dict[str, float]:
    """The paper's utility, term by term, each already weighted (so each is <= 0).

    u = -bumper - sum_m 0.2 * motor_avg - sum_m 0.2 * motor_inc - 0.2 * max_xyz |d_accel|

    :param bumper: the epoch's bumper channel (0 or 1).
    :param currents: (1 + n_samples, 3) motor currents in A: row 0 is the last 10 Hz sample of the
        previous epoch, rows 1.. the epoch's samples. motor_avg averages rows 1..; motor_inc is each
        motor's largest rise between consecutive rows; both clipped to [0, 2].
    :param accels: (1 + n_samples, 3) accelerometer samples in m/s^2, rows as for ``currents``;
        d_accel is each axis's largest absolute change between consecutive rows, in units of
        ``accel_unit``, clipped to [0, 2].
    :param accel_unit: the unit of d_accel in m/s^2: g (default) or 1.0 for m/s^2. The paper's range
        [-2, 2] is the full scale of a +-2 g MEMS accelerometer; in m/s^2 every direction change
        saturates the term (see the env docstring for the measurement behind the default).
    :return: dict with keys bumper, motor_avg, motor_inc, accel.
    """
    w = UTILITY_WEIGHTS
    motor_avg = np.minimum(np.maximum(currents[1:].mean(axis=0), 0.0), 2.0)
    steps = currents[1:] - currents[:-1]
    motor_inc = np.minimum(np.maximum(steps.max(axis=0), 0.0), 2.0)
    d_accel = min(float(np.abs(accels[1:] - accels[:-1]).max()) / accel_unit, 2.0)
    return {
        "bumper": -w["bumper"] * float(bumper),
        "motor_avg": -w["motor_avg"] * float(motor_avg.sum()),
        "motor_inc": -w["motor_inc"] * float(motor_inc.sum()),
        "accel": -w["accel"] * d_accel,
    }
