"""The Robotino's drive, one preset per env version.

RobotinoBox-v0 drives each wheel with a velocity servo integrated by MuJoCo's ``implicitfast``
integrator, the new set-point applied at once. RobotinoBox-v1 follows the real drive (RobotinoView
manual, "Motor" and "Omnidrive" function blocks): the set-points are flattened over time (the
firmware's acceleration factor) before they reach each motor's velocity controller, and a motor
draws a no-load current that grows with its speed, so a motor that does not turn draws next to
nothing. RobotinoBox-v2 keeps v1's shape with constants identified on a real Robotino's recordings,
one preset per recorded floor (``DRIVES_V2``): a dead time before the ramp, the floor's rolling
resistance and slip, the rotor's inertia and the motor's own friction. RobotinoBox-v3 (``DRIVES_V3``)
refits v2's form with each floor's own axle friction and a speed shortfall, so that a slow motor draws
and lags as the recorded ones do. RobotinoBox-v4 (``DRIVES_V4``) refits v3's form with a shortfall per
floor and a torque limit of 1.3 N m, so that gray's starts come within 10 ms of the recorded ones and
the table's motors fall as far short as the recorded ones. The numbers and their sources are in
``assets/robotino/README.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import mujoco
import numpy as np

from robotino_env._checks import check_real

INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


#: Where in a physics step a drive reads its set-point (``Drive.setpoint_at``).
SETPOINT_AT = ("end", "start")

#: Wheel speed (rad/s) over which the axle friction's current sets in (tanh), so that a motor held
#: still draws I0 only.
AXLE_SPEED = 0.1

#: Upper bound of the servo's torque limit at the wheel, N m. The wheels' traction limit is
#: mu N r_w = 1.0 x 36 N x 0.04 m = 1.44 N m (model README): above it a stall spins the wheel
#: instead of stalling the motor, so more torque has nothing to act on; 2 N m leaves room for a
#: stickier floor in a custom scene. (At k_t = 0.05 N m/A the current channel reads its 2 A full
#: scale from 1.6 N m on.)
TORQUE_LIMIT_MAX = 2.0

#: Largest rolling radius (m): the wheels' own radius (robotino_env.robot.WHEEL_RADIUS).
ROLLING_RADIUS_MAX = 0.04

#: What each number of a Drive may be: (low, high, unit, low excluded, why).
DRIVE_BOUNDS: dict[str, tuple[float, float, str, bool, str]] = {
    "ramp_time": (0.0, math.inf, "s", False, ""),
    "servo_gain": (0.0, math.inf, "N m s/rad", True, ""),
    "torque_limit": (0.0, TORQUE_LIMIT_MAX, "N m", True,
                     " (above the wheels' traction limit of 1.44 N m a stall spins the wheels: more torque cannot act)"),
    "current_offset": (0.0, 2.0, "A", False, " (the current channel's full scale is 2 A)"),
    "current_per_speed": (0.0, 1.0, "A s/rad", False, " (at 1 A s/rad a wheel at 2 rad/s already reads the 2 A full scale)"),
    "torque_constant": (0.0, math.inf, "N m/A", True, ""),
    "timestep": (0.0, math.inf, "s", True, ""),
    "dead_time": (0.0, math.inf, "s", False, ""),
    "wheel_friction": (0.0, math.inf, "N m", False, ""),
    "rotor_inertia": (0.0, math.inf, "kg m^2", False, ""),
    "axle_friction": (0.0, TORQUE_LIMIT_MAX, "N m", False, ""),
    "speed_shortfall": (0.0, 1.0, "rad/s", False, " (a wheel's set-points run to 2.5 rad/s at 0.1 m/s)"),
    "contact_timeconst": (0.0, 1.0, "s", False, ""),
    "contact_friction": (0.0, 10.0, "", False, ""),
    "rolling_radius": (0.0, ROLLING_RADIUS_MAX, "m", False,
                       " (0: the model XML's wheels; at most their 0.04 m, the floor cannot make a wheel larger)"),
}


@dataclass(frozen=True)
class Drive:
    """One drive model: how set-points become wheel torques, and torques motor currents.

    :param name: the preset's name ("v0", "v1") or "custom".
    :param integrator: MuJoCo integrator, one of ``INTEGRATORS``.
    :param ramp_time: seconds over which a wheel's set-point moves from the previous epoch's value
        to the new one along a smoothstep (0: at once).
    :param servo_gain: velocity-servo gain kv in N m s/rad at the wheel.
    :param torque_limit: the servo's torque limit in N m at the wheel (after the 16:1 gear).
    :param current_offset: the current a motor draws at rest, in A.
    :param current_per_speed: no-load current per rad/s of wheel speed, in A s/rad.
    :param torque_constant: motor torque constant k_t in N m/A (current = torque / (16 k_t)).
    :param timestep: default physics timestep in s for this drive.
    :param dead_time: seconds from a new set-point to the start of its ramp (0: none; v0, v1).
    :param wheel_friction: dry friction of each omniwheel's ball joint in N m (MuJoCo
        ``frictionloss`` on its three dofs): the floor's rolling resistance, felt by the motor about
        the axle and, about the roller direction, as a drag on the body; 0: none (v0, v1).
    :param rotor_inertia: the motor's rotor inertia in kg m^2 at the shaft; > 0 sets each wheel's
        armature to ``rotor_inertia * 16**2`` (reflected through the gear) on its ball joint's three
        dofs; 0 keeps the model XML's armature (v0, v1).
    :param setpoint_at: which instant of a physics step its set-point is read at: ``"end"`` (v0, v1:
        step k runs with the ramp's value at k dt, so against a finer timestep the set-point leads by
        up to one step) or ``"start"`` (step k runs with the value at (k - 1) dt, what a set-point
        held over the step and sampled when it begins gives; its lag, half a step on average, does
        not grow with the timestep's share of the ramp as the lead does).
    :param rolling_radius: the wheels' effective rolling radius on the floor in m (0: the model XML's
        0.04 m): each wheel sphere is made this size, its centre this high, before compiling, while
        the set-points keep the nominal 0.04 m (the firmware's kinematics). The body then moves at
        rolling_radius / 0.04 of the wheels' rim speed at any speed: a slip that is a fixed share of
        the speed, as the recordings show on the carpets, while the wheels keep their grip (no
        sliding contact, so no stiff servo against a sliding wheel).
    :param contact_timeconst: the wheel-floor contact's time constant in s (the first number of the
        wheels' ``solref``, damping ratio 1; 0: the model XML's, MuJoCo's default 0.02 s). A stiffer
        contact ties each wheel to the body's inertia within one physics step, where the servo's
        explicit force would otherwise meet the wheel's own inertia alone; MuJoCo keeps it at least
        two timesteps.
    :param contact_friction: the wheel-floor contact's sliding friction coefficient (0: the model
        XML's 1.0, the larger of the pair's); with the rolling radius r it sets each wheel's traction
        limit, mu N r.
    :param compiled_inertia: set the rotor's armature in the model spec before compiling (True), so
        that every constant MuJoCo derives from the inertia has it, or on the compiled model (False,
        kept for the figures measured that way).
    :param axle_friction: the motor's and gear's own dry friction about the axle in N m at the wheel,
        lumped into the drive rather than the physics: a turning motor draws
        ``axle_friction / (16 k_t)`` more (``no_load_current``) and its servo falls short of the
        set-point by ``axle_friction / servo_gain`` (``servo_setpoint``); 0: none (v0, v1). v3 gives
        each floor its own: there it stands for what a turning wheel loses on that floor, whatever
        the direction of the body's motion.
    :param speed_shortfall: how far, in rad/s at the wheel, each servo stays below its set-point
        without drawing current for it (``servo_setpoint``; 0: none, v0-v2). A straight line of the
        recorded steady deficit (set-point minus motor speed) on the current has an intercept of
        1.6-2.2 rad/s at the shaft on every floor, which this constant would give; the v3 fit, which
        also has each floor's axle friction, puts one shared by every floor at 0.0059 rad/s (0.09 at
        the shaft). The v4 fit gives each floor its own: the table's 0.073 rad/s (1.16 at the shaft),
        where the slow motors fall further short than their current says, the others' 0.0015-0.0028
        (model README, "The v3 drive", "The v4 drive").

    Every number is checked when the Drive is made (``TypeError`` for what is not a real number,
    bools included; ``ValueError`` out of range, infinity included) and stored as a Python float;
    a numpy scalar stands for the number it prints (``np.float32(0.005)`` is 0.005). The env checks
    what depends on it too: the timestep's range, and a ramp no longer than the epoch.
    """

    name: str
    integrator: str
    ramp_time: float
    servo_gain: float
    torque_limit: float
    current_offset: float
    current_per_speed: float
    torque_constant: float
    timestep: float
    dead_time: float = 0.0
    wheel_friction: float = 0.0
    rotor_inertia: float = 0.0
    axle_friction: float = 0.0
    setpoint_at: str = "end"
    rolling_radius: float = 0.0
    compiled_inertia: bool = False
    contact_timeconst: float = 0.0
    contact_friction: float = 0.0
    speed_shortfall: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise TypeError(f"Drive.name must be a string, got {self.name!r}")
        if not isinstance(self.setpoint_at, str) or self.setpoint_at not in SETPOINT_AT:
            raise ValueError(f"Drive.setpoint_at must be one of {list(SETPOINT_AT)}, got {self.setpoint_at!r}")
        if not isinstance(self.integrator, str) or self.integrator not in INTEGRATORS:
            raise ValueError(f"Drive.integrator must be one of {sorted(INTEGRATORS)}, got {self.integrator!r}")
        for name, (low, high, unit, low_open, why) in DRIVE_BOUNDS.items():
            # a numpy scalar means the number it prints (robotino_env._checks.as_number)
            object.__setattr__(self, name, check_real(name, getattr(self, name), low, high, unit, low_open, why, "Drive."))
        if not isinstance(self.compiled_inertia, bool):
            raise TypeError(f"Drive.compiled_inertia must be a bool, got {self.compiled_inertia!r}")

    def setpoint_shape(self, elapsed: np.ndarray, timestep: float) -> np.ndarray:
        """Share of a set-point change applied in the physics steps that start ``elapsed`` s after it.

        A step runs with the value at its end, t = elapsed + timestep (``setpoint_at="end"``), or at
        its start, t = elapsed (``"start"``): ``smoothstep_share`` with this drive's dead time and
        ramp. With no dead time and ``"end"`` this is the env's epoch ramp (``ramp_share``), step k at
        t = k dt.
        """
        lead = timestep if self.setpoint_at == "end" else 0.0
        return smoothstep_share(np.asarray(elapsed, dtype=np.float64) + lead, self.ramp_time, self.dead_time)

    @property
    def shortens(self) -> bool:
        """Whether ``servo_setpoint`` changes a set-point (an axle friction or a speed shortfall)."""
        return self.axle_friction > 0.0 or self.speed_shortfall > 0.0

    def servo_setpoint(self, control: np.ndarray) -> np.ndarray:
        """The wheel set-points the servo reaches without load: each shortened by axle_friction / kv
        plus speed_shortfall towards 0 (never past it)."""
        if not self.shortens:
            return control
        short = self.axle_friction / self.servo_gain + self.speed_shortfall
        return np.sign(control) * np.maximum(np.abs(control) - short, 0.0)

    def no_load_current(self, wheel_speed: np.ndarray) -> np.ndarray:
        """The current without wheel torque, in A: I0 + c |omega| and, for a turning motor, the axle
        friction's share, axle_friction / (16 k_t) * tanh(|omega| / 0.1 rad/s)."""
        speed = np.abs(wheel_speed)
        current = self.current_offset + self.current_per_speed * speed
        if self.axle_friction > 0.0:
            current = current + self.axle_friction / (16.0 * self.torque_constant) * np.tanh(speed / AXLE_SPEED)
        return current

    def with_overrides(self, **overrides: Any) -> "Drive":
        """A copy with the given fields replaced (None values are ignored), named "<name>, modified";
        the preset itself where every value given is the preset's own (``timestep=0.005`` on v1)."""
        changes = {k: v for k, v in overrides.items() if v is not None}
        candidate = replace(self, **changes)  # checked and normalised by __post_init__
        return self if candidate == self else replace(candidate, name=f"{self.name}, modified")


#: RobotinoBox-v0 as published: the model XML's servo and integrator, set-points at once,
#: a constant 0.25 A no-load current.
DRIVE_V0 = Drive(
    name="v0",
    integrator="implicitfast",
    ramp_time=0.0,
    servo_gain=1.0,
    torque_limit=0.8,
    current_offset=0.25,
    current_per_speed=0.0,
    torque_constant=0.05,
    timestep=0.005,
)

#: RobotinoBox-v1: a 0.3 s smoothstep set-point ramp, the servo (kv 0.5) integrated by MuJoCo's
#: Euler integrator, and a speed-dependent no-load current (0.02 A at rest, about 0.28 A for a
#: wheel turning at the 3.25 rad/s of a forward drive). Measured and chosen values:
#: ``assets/robotino/README.md``.
DRIVE_V1 = Drive(
    name="v1",
    integrator="euler",
    ramp_time=0.3,
    servo_gain=0.5,
    torque_limit=0.8,
    current_offset=0.02,
    current_per_speed=0.075,
    torque_constant=0.05,
    timestep=0.005,
)

#: RobotinoBox-v2's floors, from BrOleg5/research-wheel-slippage's recordings (assets/data/wheel-slippage):
#: two carpets ("gray", "green"), a brown covering and a table top.
V2_SURFACES = ("gray", "green", "brown", "table")
#: v2's default floor. The paper does not name its floor. The AUTHORS' controller splits motor current at
#: 0.33 and 0.67 A; of the recorded floors only brown puts a freely driving motor between them (forward
#: 0.61-0.64 A), the table top below the lower split (0.31 A), the carpets above the upper one (0.98-1.12 A),
#: where free driving would read like a push. Brown also runs at the default 5 ms.
V2_DEFAULT_SURFACE = "brown"
#: Each floor's dry wheel friction (N m), fitted (benchmarks.identify.fit; green's from its own runs).
V2_WHEEL_FRICTION = {"gray": 0.3759, "green": 0.3665, "brown": 0.163, "table": 0.08553}
#: Each floor's rolling radius (m), fitted to the camera's body speed: the slip.
V2_ROLLING_RADIUS = {"gray": 0.02983, "green": 0.02079, "brown": 0.03431, "table": 0.03515}
#: Each floor's physics timestep (s). On the carpets the small rolling radius (their slip) leaves
#: each wheel little of the body's inertia (its share goes with the radius squared) against the
#: servo's explicit force (kv dt / I of the wheel alone: 2.4 at 5 ms), and their figures come within
#: about 3 % of 0.25 ms's only at 1.25 ms (5 ms: 6.5 % gray, 11 % green; 2.5 ms: 6.5 / 6.1 %). Brown,
#: the default, converges at 5 ms; the table runs there too (3.3 % off at worst). Figures:
#: assets/robotino/README.md, "The v2 drive" and "Convergence".
V2_TIMESTEP = {"gray": 0.00125, "green": 0.00125, "brown": 0.005, "table": 0.005}
#: The wheel-floor friction per floor. On brown and the table 1.2, so that their traction limit
#: (mu N r = 1.2 x 36 N x 0.034 m = 1.48 N m) stays above the 1.2 N m torque limit and a stall stalls
#: the motors, as v1's limit was chosen (at the XML's 1.0 brown's limit, 1.23 N m, meets the torque
#: limit, and the stall current at 5 ms was 16 % off 0.25 ms); the carpets keep 1.0, where a stall
#: spins the wheels (1.07 / 0.75 N m).
V2_CONTACT_FRICTION = {"gray": 0.0, "green": 0.0, "brown": 1.2, "table": 1.2}
#: The wheel-floor contact's time constant (s) on every floor: MuJoCo's least at 5 ms, so that the
#: contact ties each wheel to the body within a step (Drive.contact_timeconst).
V2_CONTACT_TIMECONST = 0.01

#: RobotinoBox-v2: the drive identified on a real Robotino's recordings (benchmarks.identify.fit). Fitted:
#: servo gain, dead time and ramp, no-load current and its speed term, axle friction (shared), the wheel
#: friction and rolling radius per floor. Sourced: k_t 0.0514 N m/A and rotor inertia 1.04e-5 kg m^2
#: (BrOleg5). Chosen: torque limit 1.2 N m; the wheel-floor contact's time constant; each floor's
#: timestep; MuJoCo's Euler integrator with the set-point read at each step's start (implicitfast solves the contacts with the explicit servo force and applies the
#: servo's implicit damping only afterwards, so its body is pushed by a force the wheel does not have,
#: and its ``actuatorfrc`` is not the torque the step applied; under Euler both are the same). Figures:
#: assets/robotino/README.md.
DRIVES_V2 = {
    surface: Drive(
        name=f"v2 ({surface})",
        integrator="euler",
        ramp_time=0.025,
        servo_gain=1.355,
        torque_limit=1.2,
        current_offset=0.001066,
        current_per_speed=0.02271,
        torque_constant=0.0514,
        timestep=V2_TIMESTEP[surface],
        dead_time=0.06,
        wheel_friction=V2_WHEEL_FRICTION[surface],
        rotor_inertia=1.04e-5,
        axle_friction=0.002629,
        setpoint_at="start",
        rolling_radius=V2_ROLLING_RADIUS[surface],
        compiled_inertia=True,
        contact_timeconst=V2_CONTACT_TIMECONST,
        contact_friction=V2_CONTACT_FRICTION[surface],
    )
    for surface in V2_SURFACES
}
DRIVE_V2 = DRIVES_V2[V2_DEFAULT_SURFACE]

#: RobotinoBox-v3's fitted constants (benchmarks.identify.fit --form v3, assets/data/identify/fit-v3.json):
#: v2's form with each floor's own axle friction (what a turning wheel loses on that floor, whatever the
#: direction of the body's motion, in the current and the set-point) and a speed shortfall shared by every
#: floor (Drive.speed_shortfall).
V3_FIT = {
    "servo_gain": 1.155, "current_offset": 0.0, "current_per_speed": 0.05031, "dead_time": 0.07,
    "ramp_time": 0.0, "speed_shortfall": 0.005861,
    "wheel_friction": {"gray": 0.2895, "green": 0.238, "brown": 0.03929, "table": 0.002574},
    "axle_friction": {"gray": 0.0698, "green": 0.09872, "brown": 0.2271, "table": 0.1454},
    "rolling_radius": {"gray": 0.02987, "green": 0.01875, "brown": 0.03459, "table": 0.03519},
}
#: Each floor's physics timestep on v3 (s). v3's wheels carry less dry friction than v2's (the axle
#: friction, which only reads out and shortens the set-point, took its place), and at 5 ms brown and the
#: table are 8.0 / 9.2 % off 0.25 ms in ``motor_inc``; brown converges at 4 ms, the table at 2.5 ms; the
#: carpets stay at v2's 1.25 ms. Figures: assets/robotino/README.md, "The v3 drive". A set-point
#: steps at the first physics step that starts at or after the 70 ms dead time: at 4 ms (brown) that
#: is 72 ms, on the other floors 70 ms.
V3_TIMESTEP = {"gray": 0.00125, "green": 0.00125, "brown": 0.004, "table": 0.0025}

#: RobotinoBox-v4's physics timestep per floor (s): v3's, but green at 1 ms. At v4's torque limit of
#: 1.3 N m with v3's other constants, green's stall current (its wheels spin: the traction limit is below
#: the torque limit) is 3.4 % off 0.25 ms's at 1.25 ms and 2.1 % at 1 ms; with V4_FIT it is 2.5 % off at
#: both, so green's 1 ms is the timestep its constants were fit at, not a need of the stall. The fit
#: (benchmarks.identify.fit --form v4) runs each floor at these.
V4_TIMESTEP = {"gray": 0.00125, "green": 0.001, "brown": 0.004, "table": 0.0025}

#: RobotinoBox-v3: v2's drive form and sourced and chosen constants, refit with an axle friction per floor
#: and a speed shortfall (V3_FIT), so that a slow motor draws and falls short as the recorded ones do.
def _refit(base: Drive, version: str, fit: dict[str, Any], surface: str, **chosen: Any) -> Drive:
    """``base`` with a fit's constants on ``surface`` (a constant given per floor as a dict takes that
    floor's) and the ``chosen`` ones, named "<version> (<surface>)"."""
    fitted = {k: (v[surface] if isinstance(v, dict) else v) for k, v in fit.items()}
    return replace(base, name=f"{version} ({surface})", **fitted, **chosen)


DRIVES_V3 = {s: _refit(DRIVES_V2[s], "v3", V3_FIT, s, timestep=V3_TIMESTEP[s]) for s in V2_SURFACES}
DRIVE_V3 = DRIVES_V3[V2_DEFAULT_SURFACE]

#: RobotinoBox-v4's fitted constants (benchmarks.identify.fit --form v4, assets/data/identify/fit-v4.json):
#: v3's form with each floor's own speed shortfall (on the table the motors fall further short of their
#: set-points than the current says, on the carpets less), fit at each floor's v4 timestep with the torque
#: limit at V4_TORQUE_LIMIT.
V4_FIT = {
    "servo_gain": 1.047, "current_offset": 0.03134, "current_per_speed": 0.05797, "dead_time": 0.075,
    "ramp_time": 0.0,
    "speed_shortfall": {"gray": 0.001546, "green": 0.00276, "brown": 0.002577, "table": 0.07259},
    "wheel_friction": {"gray": 0.2531, "green": 0.2384, "brown": 0.03801, "table": 0.001576},
    "axle_friction": {"gray": 0.08623, "green": 0.06533, "brown": 0.1933, "table": 0.09742},
    "rolling_radius": {"gray": 0.02885, "green": 0.01877, "brown": 0.03428, "table": 0.03578},
}
#: RobotinoBox-v4's torque limit (N m at the wheel). In the recordings' first 0.5 s a driven motor's
#: largest 30 ms mean current is 1.38-2.90 A on gray (median 1.99), 1.18-2.31 A on green, 0.85-2.05 A on
#: brown and 0.77-1.79 A on the table; v3's 1.2 N m lets the model draw 1.46 A above its no-load current.
#: With v3's other constants (benchmarks.identify.v4_choices, assets/data/identify/v4_choices.json),
#: gray's median lag at half the set-point is +34 / +22 / +22 / +7 ms on its training runs at 1.2 / 1.3 /
#: 1.36 / 1.44 N m, and brown's stall current at 4 ms is 0.75 / 2.6 / 5.3 / 5.1 % off 0.25 ms's (above
#: 1.3 N m brown's traction limit nears the torque limit; at 1.44 the 2 A current channel clips it).
#: 1.3 N m is the largest of these whose stall stays within 3 %.
V4_TORQUE_LIMIT = 1.3

#: RobotinoBox-v4's wheel-floor friction per floor (0: the XML's 1.0). On brown and the table 1.4, so that
#: their traction limit (mu N r = 1.4 x 36 N x 0.034 m = 1.71 N m) stays clear of the 1.3 N m torque limit
#: and a stall stalls the motors, as v2's 1.2 did for its 1.2 N m. With v4's constants at 1.2, brown's stall
#: current at its 4 ms is 4.0 % off 0.25 ms's, at 1.4 0.95 %; the table's at its 2.5 ms is within 0.2 % at
#: either (at 4 ms 3.8 and 1.4 %), so on the table 1.4 is for the traction limit alone. The fit runs every
#: floor at the XML's 1.0, as v2's fit does (benchmarks.identify.v4_choices has the figures).
V4_CONTACT_FRICTION = {"gray": 0.0, "green": 0.0, "brown": 1.4, "table": 1.4}

#: RobotinoBox-v4: v3's drive form and sourced and chosen constants, refit with a speed shortfall per floor
#: (V4_FIT) at a torque limit of 1.3 N m (V4_TORQUE_LIMIT), with V4_CONTACT_FRICTION.
DRIVES_V4 = {s: _refit(DRIVES_V3[s], "v4", V4_FIT, s, torque_limit=V4_TORQUE_LIMIT, timestep=V4_TIMESTEP[s],
                       contact_friction=V4_CONTACT_FRICTION[s]) for s in V2_SURFACES}
DRIVE_V4 = DRIVES_V4[V2_DEFAULT_SURFACE]

DRIVES = {"v0": DRIVE_V0, "v1": DRIVE_V1, "v2": DRIVE_V2, "v3": DRIVE_V3, "v4": DRIVE_V4}
#: The presets with a floor each (``surface=``): the identified drives.
SURFACE_DRIVES = {"v2": DRIVES_V2, "v3": DRIVES_V3, "v4": DRIVES_V4}


def get_drive(drive: "str | Drive", surface: str | None = None) -> Drive:
    """The preset of that name, or the given Drive itself; ``surface`` picks the floor of an identified
    drive (v2, v3, v4 only)."""
    if surface is not None:
        if not isinstance(drive, str) or drive not in SURFACE_DRIVES:
            names = [repr(d) for d in SURFACE_DRIVES]
            raise ValueError(f"surface= applies to drive={', '.join(names[:-1])} or {names[-1]} only, got drive={drive!r}")
        if surface not in SURFACE_DRIVES[drive]:
            raise ValueError(f"surface must be one of {list(V2_SURFACES)}, got {surface!r}")
        return SURFACE_DRIVES[drive][surface]
    if isinstance(drive, Drive):
        return drive
    if isinstance(drive, str) and drive in DRIVES:
        return DRIVES[drive]
    raise ValueError(f"drive must be one of {sorted(DRIVES)} or a robotino_env.drive.Drive, got {drive!r}")


def smoothstep_share(t: np.ndarray, ramp_time: float, dead_time: float = 0.0) -> np.ndarray:
    """Share of a set-point change reached ``t`` s after it: 0 until ``dead_time``, then the
    smoothstep s(x) = 3x^2 - 2x^3 with x = min((t - dead_time) / ramp_time, 1); with ``ramp_time``
    0, a step at ``dead_time``. The one ramp formula of the env, the twin and the identification."""
    t = np.asarray(t, dtype=np.float64) - dead_time
    if ramp_time <= 0.0:
        return (t > -1e-12).astype(np.float64)
    x = np.clip(t / ramp_time, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def ramp_share(ramp_time: float, timestep: float, first: int, count: int) -> np.ndarray:
    """Share of a set-point change applied at physics steps ``first`` .. ``first + count - 1``.

    The steps are counted from the change (step 1 is the first step after it), and step k runs with
    the value at its end, t = k dt (``smoothstep_share``, no dead time). The wheel set-point at step
    k is ``s_k * (target - start) + start``. RobotinoBox changes set-points at each epoch's start
    (``first=1, count=frame_skip``); the REST twin at any physics step (``first`` the steps since
    the last change, plus one). Both call this one function, so that their set-points are the same
    numbers. ``ramp_time`` 0 gives all ones.
    """
    return smoothstep_share(np.arange(first, first + count, dtype=np.float64) * timestep, ramp_time)
