"""An epoch's sensor post-processing over a batch of robots, shared by RobotinoBoxEnv and the vector env.

One function turns the physics steps' raw sensor values of ``k`` robots into their 10 Hz samples
(IR table, wheel currents, noise, bumper switch, bounds) as array operations over the batch; the
single env calls it with a batch of one, ``RobotinoBoxVectorEnv`` with its N robots, so both compute
every number the same way (tested bit for bit in ``tests/test_vector.py``).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from robotino_env.robot import GEAR, OBS_HIGH, OBS_LOW
from robotino_env.sensors import ir_voltage, motor_current


def epoch_samples(
    raw: np.ndarray,
    samples: np.ndarray,
    n_substeps: int,
    *,
    current_offset: float,
    current_per_speed: float,
    torque_constant: float,
    bumper_threshold: float,
    noise: np.ndarray | None = None,
    noise_sigma: np.ndarray | None = None,
    ir_noise: float = 0.0,
    no_load_current: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """Fill the 10 Hz samples of ``k`` robots from their physics steps' sensordata, in place.

    :param raw: (k, nstep, 19) sensordata of each physics step (the 16 channels' raw values, then
        the three wheel speeds); overwritten (|torque|, IR volts).
    :param samples: (k, n_samples + 1, 16) samples in observation order. Row 0 receives the last
        row (the "previous sample" of the epoch), rows 1 .. nstep / n_substeps the new samples.
    :param n_substeps: physics steps per 10 Hz sample; each sample is their mean.
    :param noise: (k, n, 15) standard normals (6 for currents and accelerations, 9 for the IR
        channels), or None for no noise.
    :param no_load_current: the drive's no-load current of the mean |wheel speed| (``Drive.no_load_current``),
        for a drive whose current model is more than ``current_offset + current_per_speed |omega|``
        (v2's axle friction); None: that formula.
    :return: the new samples, the view (k, n, 16) into ``samples``.
    """
    k, nstep = raw.shape[0], raw.shape[1]
    n = nstep // n_substeps
    np.abs(raw[..., 1:4], out=raw[..., 1:4])  # |wheel torque|
    raw[..., 7:16] = ir_voltage(raw[..., 7:16])
    samples[:, 0] = samples[:, -1]
    new = samples[:, 1 : n + 1]
    np.mean(raw[..., :16].reshape(k, n, n_substeps, 16), axis=2, out=new)
    if no_load_current is not None:  # v2: a turning motor's axle friction draws current too
        offset = no_load_current(np.abs(raw[..., 16:19]).reshape(k, n, n_substeps, 3).mean(axis=2))
    elif current_per_speed > 0.0:  # no-load current from the mean |wheel speed|
        speed = np.abs(raw[..., 16:19]).reshape(k, n, n_substeps, 3).mean(axis=2)
        offset = current_offset + current_per_speed * speed
    else:
        offset = current_offset
    new[..., 1:4] = motor_current(new[..., 1:4], offset, torque_constant, GEAR)
    if noise is not None:
        new[..., 1:7] += noise[..., :6] * noise_sigma
        new[..., 7:16] *= 1.0 + ir_noise * noise[..., 6:]
    new[..., 0] = new[..., 0] > bumper_threshold
    np.clip(new, OBS_LOW, OBS_HIGH, out=new)
    return new

