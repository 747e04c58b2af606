"""The checked settings of one RobotinoBox: made once, compared by equality.

``BoxConfig.make(**kwargs)`` takes the keyword arguments of ``RobotinoBoxEnv`` that shape the
simulation, checks each one (a wrong type raises ``TypeError``, a value out of its range
``ValueError``, each saying what is allowed) and folds the drive's overrides into one ``Drive``.
Two envs whose configs are equal step alike from the same state, which is what ``set_state``
checks. Rendering settings are not part of it: they do not change a number.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from robotino_env._checks import as_number, check_real
from robotino_env.assets_path import asset_path
from robotino_env.drive import DRIVE_BOUNDS, Drive, get_drive
from robotino_env.robot import G0, ROBOT_RADIUS

__all__ = ["BoxConfig", "MAX_STEPS_PER_EPOCH", "TIMESTEP_MAX", "TIMESTEP_MIN", "WALL_HEIGHT", "WALL_THICKNESS"]

WALL_THICKNESS = 0.05
WALL_HEIGHT = 0.25

#: Largest physics timestep, in s. v0's drive, wall pushes and 2,000 random epochs stay sane up to
#: 12.5 ms and not at 14.3 ms; 10 ms keeps a margin, and v1's utility terms converge only below it
#: (the measurements: assets/robotino/README.md, "How large a timestep").
TIMESTEP_MAX = 0.01
_TIMESTEP_WHY = (
    " (measured: v0's drive, wall pushes and 2,000 random epochs stay sane up to 12.5 ms, not at 14.3 ms;"
    " with 1 / (sample_rate * timestep) a whole number: 0.01, 0.005 (default), 0.0025, 0.002, 0.001, ...)"
)
#: Smallest physics timestep, in s: ten times finer than the 1 ms reference of the convergence checks.
TIMESTEP_MIN = 1e-4
#: Most physics steps in one epoch (epoch_duration / timestep). The default is 100 (0.5 s at 5 ms).
MAX_STEPS_PER_EPOCH = 100_000
#: Sensor values of a physics step: the 16 channels' raw values, then the three wheel speeds.
N_SENSORDATA = 19
#: Bytes a physics step takes in an epoch's buffers: controls (3) and sensordata (19) in float64.
BYTES_PER_STEP = 8 * (3 + N_SENSORDATA)

_DRIVE_OVERRIDES = ("timestep", "current_offset", "torque_constant", "ramp_time", "torque_limit")


@dataclass(frozen=True)
class BoxConfig:
    """Everything that shapes a RobotinoBox's numbers, checked (``BoxConfig.make``).

    ``drive`` holds the timestep, the current model and the servo, with the env's overrides applied.
    ``surface`` and ``start_clearance`` do not take part in equality: the surface is already in the
    drive's constants, and the clearance only shapes a random reset pose, not how a state goes on.
    """

    arena_size: tuple[float, float]
    speed: float
    epoch_duration: float
    sample_rate: float
    drive: Drive
    sensor_noise: bool
    ir_noise: float
    current_noise: float
    accel_noise: float
    bumper_threshold: float
    utility_accel_unit: str
    xml_file: str
    n_samples: int
    n_substeps: int
    start_clearance: float = field(compare=False)
    surface: str | None = field(default=None, compare=False)

    # ------------------------------------------------------------------ derived values
    @property
    def timestep(self) -> float:
        """The physics timestep, in s."""
        return self.drive.timestep

    @property
    def current_offset(self) -> float:
        return self.drive.current_offset

    @property
    def torque_constant(self) -> float:
        return self.drive.torque_constant

    @property
    def frame_skip(self) -> int:
        """Physics steps per epoch."""
        return self.n_samples * self.n_substeps

    @property
    def dt(self) -> float:
        """Seconds of simulated time per epoch."""
        return self.timestep * self.frame_skip

    @property
    def accel_scale(self) -> float:
        """What ``d_accel`` is divided by in the utility: g (``"g"``) or 1 (``"m/s^2"``)."""
        return G0 if self.utility_accel_unit == "g" else 1.0

    @property
    def noise_sigma(self) -> np.ndarray:
        """The noise of the three currents and the three accelerations, in A and m/s^2."""
        return np.array([self.current_noise] * 3 + [self.accel_noise] * 3)

    @property
    def free_half_extent(self) -> tuple[float, float]:
        """How far the robot's centre may be from the box centre in x and y, in m."""
        length, width_y = self.arena_size
        return length / 2 - ROBOT_RADIUS, width_y / 2 - ROBOT_RADIUS

    @property
    def box_limits(self) -> tuple[float, float, float]:
        """The robot's centre stays inside the walls and below their top: |x|, |y|, |z| limits in m."""
        return self.arena_size[0] / 2, self.arena_size[1] / 2, WALL_HEIGHT

    def differences(self, other: "BoxConfig") -> dict[str, tuple[Any, Any]]:
        """The compared fields whose values differ: name -> (this one's, the other's). A differing
        drive is named, and so is each of its own fields that differs (``timestep``, ``ramp_time``, ...)."""
        out = {f.name: (getattr(self, f.name), getattr(other, f.name)) for f in fields(self)
               if f.compare and getattr(self, f.name) != getattr(other, f.name)}  # fmt: skip
        if "drive" in out:
            out.update({f.name: (getattr(self.drive, f.name), getattr(other.drive, f.name)) for f in fields(Drive)
                        if f.name != "name" and getattr(self.drive, f.name) != getattr(other.drive, f.name)})  # fmt: skip
        return out

    # ------------------------------------------------------------------ the checks
    @classmethod
    def make(
        cls,
        arena_size: Sequence[float] = (1.5, 0.9),
        speed: float = 0.15,
        epoch_duration: float = 0.5,
        sample_rate: float = 10.0,
        timestep: float | None = None,
        sensor_noise: bool = True,
        ir_noise: float = 0.10,
        current_noise: float = 0.02,
        accel_noise: float = 0.05,
        current_offset: float | None = None,
        torque_constant: float | None = None,
        bumper_threshold: float = 1.0,
        start_clearance: float = 0.05,
        utility_accel_unit: str = "g",
        xml_file: str | Path | None = None,
        drive: str | Drive = "v4",
        ramp_time: float | None = None,
        torque_limit: float | None = None,
        surface: str | None = None,
    ) -> "BoxConfig":
        """The checked config of these ``RobotinoBoxEnv`` arguments (their meaning: its docstring)."""
        # the overrides are checked under their own names before they reach the Drive
        overrides = {"timestep": timestep, "current_offset": current_offset, "torque_constant": torque_constant,
                     "ramp_time": ramp_time, "torque_limit": torque_limit}  # fmt: skip
        bounds = {**DRIVE_BOUNDS, "timestep": (TIMESTEP_MIN, TIMESTEP_MAX, "s", False, _TIMESTEP_WHY)}
        for name in _DRIVE_OVERRIDES:
            if overrides[name] is not None:
                overrides[name] = check_real(name, overrides[name], *bounds[name])
        the_drive = get_drive(drive, surface).with_overrides(**overrides)
        length, width_y = _check_arena(arena_size)
        speed = check_real("speed", speed, 0.0, math.inf, "m/s", low_open=True)
        epoch_duration = check_real("epoch_duration", epoch_duration, 0.0, math.inf, "s", low_open=True)
        sample_rate = check_real("sample_rate", sample_rate, 0.0, math.inf, "Hz", low_open=True)
        step = check_real("timestep", the_drive.timestep, *bounds["timestep"])  # a custom Drive's own timestep too
        if not isinstance(sensor_noise, (bool, np.bool_)):
            raise TypeError(
                f"sensor_noise must be True or False, got {sensor_noise!r} of type {type(sensor_noise).__name__}"
            )
        ir_noise = check_real("ir_noise", ir_noise, 0.0, 1.0, "(relative sigma of the reading)")
        current_noise = check_real("current_noise", current_noise, 0.0, 2.0, "A")
        accel_noise = check_real("accel_noise", accel_noise, 0.0, 30.0, "m/s^2")
        bumper_threshold = check_real("bumper_threshold", bumper_threshold, 0.0, math.inf, "N")
        start_clearance = check_real("start_clearance", start_clearance, 0.0, math.inf, "m")
        if not isinstance(utility_accel_unit, str):
            raise TypeError(f'utility_accel_unit must be the string "g" or "m/s^2", got {utility_accel_unit!r}')
        if utility_accel_unit not in ("g", "m/s^2"):
            raise ValueError(f'utility_accel_unit must be "g" or "m/s^2", got {utility_accel_unit!r}')
        xml = _check_xml_file(xml_file)
        n_samples, n_substeps = _check_timing(epoch_duration, sample_rate, step)
        if the_drive.dead_time + the_drive.ramp_time > epoch_duration:
            raise ValueError(
                f"ramp_time must be at most epoch_duration ({epoch_duration:g} s) less the drive's dead time "
                f"({the_drive.dead_time:g} s), got {the_drive.ramp_time:g} s: each epoch's ramp starts from the "
                f"set-point the last epoch ramped to, so a longer ramp would jump at every epoch"
            )
        if length / 2 - ROBOT_RADIUS - start_clearance <= 0 or width_y / 2 - ROBOT_RADIUS - start_clearance <= 0:
            raise ValueError(
                f"arena_size {tuple(arena_size)} leaves no room for the robot (diameter "
                f"{2 * ROBOT_RADIUS} m) with start_clearance {start_clearance} m"
            )
        return cls(
            arena_size=(length, width_y), speed=speed, epoch_duration=epoch_duration, sample_rate=sample_rate,
            drive=the_drive, sensor_noise=bool(sensor_noise), ir_noise=ir_noise, current_noise=current_noise,
            accel_noise=accel_noise, bumper_threshold=bumper_threshold, utility_accel_unit=utility_accel_unit,
            xml_file=xml, n_samples=n_samples, n_substeps=n_substeps, start_clearance=start_clearance,
            surface=surface,
        )  # fmt: skip


def _check_arena(arena_size: Sequence[float]) -> tuple[float, float]:
    allowed = "a pair (length_x, width_y) of positive finite numbers in metres"
    if isinstance(arena_size, (str, bytes)) or not hasattr(arena_size, "__iter__"):
        raise TypeError(f"arena_size must be {allowed}, got {arena_size!r}")
    values = tuple(arena_size)
    if len(values) != 2:
        raise ValueError(f"arena_size must be {allowed}, got {arena_size!r} ({len(values)} values)")
    numbers = [as_number(v) for v in values]
    if None in numbers:
        raise TypeError(f"arena_size must be {allowed} (bools are not numbers, nor are strings), got {arena_size!r}")
    length, width_y = numbers
    if not (math.isfinite(length) and math.isfinite(width_y) and length > 0 and width_y > 0):
        raise ValueError(f"arena_size must be {allowed}, got {arena_size!r}")
    return length, width_y


def _check_xml_file(xml_file: Any) -> str:
    """The scene's path: the bundled one for None, else an existing file."""
    if xml_file is None:
        return str(asset_path("robotino", "scene.xml"))
    if not isinstance(xml_file, (str, os.PathLike)):
        raise TypeError(f"xml_file must be None or a path (str or os.PathLike) to an MJCF scene, got {xml_file!r}")
    if not Path(xml_file).is_file():
        raise FileNotFoundError(
            f"xml_file {str(xml_file)!r} is not a file; pass None for the bundled scene or the path of "
            f"an MJCF scene with the same names as assets/robotino/scene.xml"
        )
    return str(xml_file)


def _check_timing(epoch_duration: float, sample_rate: float, timestep: float) -> tuple[int, int]:
    """Samples per epoch and physics steps per sample, each a whole number, within the epoch's bound."""
    n_samples = epoch_duration * sample_rate
    n_sub = 1.0 / (sample_rate * timestep)
    if abs(n_samples - round(n_samples)) > 1e-9 or round(n_samples) < 1:
        raise ValueError(f"epoch_duration * sample_rate must be a whole number of samples, got {n_samples:g}")
    if abs(n_sub - round(n_sub)) > 1e-6 or round(n_sub) < 1:
        raise ValueError(f"1 / (sample_rate * timestep) must be a whole number of physics steps, got {n_sub:g}")
    steps = round(n_samples) * round(n_sub)
    if steps > MAX_STEPS_PER_EPOCH:
        raise ValueError(
            f"epoch_duration / timestep must be at most {MAX_STEPS_PER_EPOCH:,} physics steps an epoch, got "
            f"{steps:,} ({epoch_duration:g} s / {timestep:g} s): the env plans and records each epoch in buffers "
            f"of {BYTES_PER_STEP} bytes a step ({MAX_STEPS_PER_EPOCH * BYTES_PER_STEP / 1e6:.0f} MB at the bound)"
        )
    return int(round(n_samples)), int(round(n_sub))
