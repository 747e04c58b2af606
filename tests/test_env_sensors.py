"""Hand-worked numbers for the sensor models and the paper's utility."""

import numpy as np
import pytest

from robotino_env.sensors import motor_current, utility_terms
from robotino_env.robotino_box import wheel_speeds


def test_motor_current_formula():
    # I = I0 + |tau| / (G k_t): 0.25 + 0.4 / (16 * 0.05) = 0.25 + 0.5 = 0.75 A
    assert motor_current(0.4, 0.25, 0.05) == pytest.approx(0.75)
    assert motor_current(-0.4, 0.25, 0.05) == pytest.approx(0.75)
    assert motor_current(5.0, 0.25, 0.05) == 2.0  # clipped to [0, 2] A


def test_utility_hand_worked():
    # previous sample first, then the epoch's 3 samples
    currents = np.array(
        [
            [0.3, 0.3, 0.3],
            [0.5, 0.3, 0.2],  # rises +0.2, 0.0, -0.1
            [0.9, 0.4, 0.2],  # rises +0.4, +0.1, 0.0
            [1.0, 0.4, 0.1],  # rises +0.1, 0.0, -0.1
        ]
    )
    accels = np.array(
        [
            [0.0, 0.0, 9.8],
            [0.5, 0.0, 9.8],  # |change| 0.5, 0, 0
            [0.5, -0.2, 9.9],  # 0, 0.2, 0.1
            [3.5, -0.2, 9.9],  # 3.0 -> clipped to 2
        ]
    )
    t = utility_terms(1.0, currents, accels, accel_unit=1.0)  # d_accel in m/s^2
    # motor_avg: means (0.8, 0.366.., 0.166..) sum 1.3333 -> -0.2 * 1.3333 = -0.26667
    assert t["motor_avg"] == pytest.approx(-0.2 * (0.8 + 1.1 / 3 + 0.5 / 3))
    # motor_inc: largest rises (0.4, 0.1, 0.0) -> -0.2 * 0.5 = -0.1
    assert t["motor_inc"] == pytest.approx(-0.1)
    # accel: max over axes of the largest |change|, clipped at 2 -> -0.2 * 2 = -0.4
    assert t["accel"] == pytest.approx(-0.4)
    assert t["bumper"] == -1.0
    # in g (the default): the largest change 3.0 m/s^2 = 0.30591 g -> -0.2 * 0.30591 = -0.061182
    assert utility_terms(1.0, currents, accels)["accel"] == pytest.approx(-0.2 * 3.0 / 9.80665)
    # 25 m/s^2 = 2.549 g is clipped to 2 in either unit
    jolt = np.array([[0.0, 0.0, 9.8], [25.0, 0.0, 9.8]])
    assert utility_terms(0.0, currents[:2], jolt)["accel"] == pytest.approx(-0.4)
    # a motor whose current only falls adds no increment; resting gives u = -motor_avg only
    rest = utility_terms(0.0, np.full((6, 3), 0.25), np.tile([0.0, 0.0, 9.81], (6, 1)))
    assert rest == pytest.approx({"bumper": 0.0, "motor_avg": -0.15, "motor_inc": 0.0, "accel": 0.0})


def test_wheel_kinematics_api2():
    # forward 0.15 m/s: w = d_i . v / r with d_i = (-sin a, cos a): wheels at 60/300 deg turn
    # -/+ 0.866 * 0.15 / 0.04 = -/+ 3.2476 rad/s, the rear wheel (180 deg) not at all.
    np.testing.assert_allclose(wheel_speeds((0.15, 0.0)), [-3.2476, 0.0, 3.2476], atol=1e-4)
    # left 0.15 m/s: 0.5 * 0.15 / 0.04 = 1.875 for the front wheels, -3.75 for the rear one
    np.testing.assert_allclose(wheel_speeds((0.0, 0.15)), [1.875, -3.75, 1.875], atol=1e-9)
    # pure rotation: R * omega / r = 0.132 * 1 / 0.04 = 3.3 for all three
    np.testing.assert_allclose(wheel_speeds((0.0, 0.0), 1.0), [3.3, 3.3, 3.3])
