"""Sensor models of the Robotino: Sharp IR curve, motor current, and the paper's utility.

Pure numpy functions, so every formula can be checked by hand in the tests.
"""

from __future__ import annotations

import numpy as np

# The utility lives in robotino_env.robot (one definition for the simulated and the real env);
# imported here so that the old names stay importable.
from robotino_env.robot import G0, UTILITY_WEIGHTS, utility_terms  # noqa: F401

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
