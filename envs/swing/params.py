"""The swing's physical constants, its modes and its damping presets.

The model follows seed 002 (the 2019 Birmingham NAO swing study) and issue 6:

* a rigid swing of 5.284 kg: a uniform rod 1.80 m from the pivot to a hinge at its end, and a
  seat plank on that hinge;
* a robot sitting on the seat with NAO-like masses (upper body 3.311 kg, upper legs 0.603 kg,
  lower legs 1.214 kg) and NAO H25 link lengths;
* three finite-speed actuators: the *lean* (holding the rod, the robot turns itself and the seat
  about the hinge, 0-33 deg at the hip's 110 deg/s), the *knee* (lower legs from hanging down to
  straight out, 0-90 deg at 230 deg/s) and the *lift* (standing up from a crouch: the hip rises
  0.10 m in the 0.52 s the knees need);
* damping by dry friction in the two bearings and quadratic air drag, both applied as forces.

Every constant below carries its physical origin; none is tuned to a test. ``envs/SWING.md``
gives the numbers measured with these defaults and the physics of rotational pumping.

Conventions: y points up, angles are counter-clockwise positive, the pivot is the origin. The
swing angle is the rod's angle from the downward vertical. The robot faces +x, so a positive
angle is in front of it and a positive lean is the robot leaning back.
"""

from __future__ import annotations

import math

from envs.kinds import KINDS
from safeio.errors import InputError

# --- The swing ---------------------------------------------------------------------------------
GRAVITY = 9.81  # m/s^2
SWING_LENGTH = 1.80  # m, pivot to the hinge at the seat: the study's "1.80 m rod"
SWING_MASS = 5.284  # kg, rods and seat together (the study's swing)
# The study gives no split of the swing's mass: the seat is taken as a 12 mm plywood plank of
# 0.30 m x 0.25 m with its fittings, the rest as a uniform rod.
SEAT_MASS = 0.5  # kg
SEAT_WIDTH = 0.30  # m, front to back
ROD_MASS = SWING_MASS - SEAT_MASS

# --- The robot (NAO H25 geometry, masses from the study) --------------------------------------
UPPER_BODY_MASS = 3.311  # kg: torso, head, arms, pelvis and hip links (NAO's link masses sum so)
UPPER_LEG_MASS = 0.603  # kg
LOWER_LEG_MASS = 1.214  # kg
ROBOT_MASS = UPPER_BODY_MASS + UPPER_LEG_MASS + LOWER_LEG_MASS
HIP_HEIGHT = 0.04  # m, hip pitch axis above the plank when seated (half the thigh's thickness)
TORSO_COM_HEIGHT = 0.14  # m above the hip, from NAO's link masses and centres of mass
TORSO_HEIGHT = 0.33  # m, hip to the top of the head (HipOffsetZ + NeckOffsetZ + head)
TORSO_DEPTH = 0.10  # m, front to back
THIGH_LENGTH = 0.10  # m, NAO ThighLength: hip to knee
THIGH_THICKNESS = 0.06  # m
LOWER_LEG_LENGTH = 0.148  # m, NAO TibiaLength + FootHeight: knee to sole
LEG_THICKNESS = 0.05  # m
# The robot sits so that, upright with its legs down, its centre of mass is right above the
# hinge (its hip 3 cm behind it): the swing then hangs straight at rest.
HIP_X = -(UPPER_LEG_MASS * THIGH_LENGTH / 2 + LOWER_LEG_MASS * THIGH_LENGTH) / ROBOT_MASS

# --- Actuators ---------------------------------------------------------------------------------
# Seated pumping as real swingers do it (Case and Swanson 1990; Wirkus, Rand and Ruina 1998):
# holding the rod, the robot leans back with its hip and arms, turning itself and the seat about
# the hinge against the rod, and kicks its lower legs out. The lean has the hip's range and speed.
LEAN_RANGE = math.radians(33.0)  # rad (issue 6: hip "0-33 deg")
LEAN_SPEED = math.radians(110.0)  # rad/s, NAO hip pitch at full speed
KNEE_RANGE = math.radians(90.0)  # rad, lower legs from hanging down to straight out
KNEE_SPEED = math.radians(230.0)  # rad/s, NAO knee pitch at full speed
# Standing up from a crouch (knees bent 120 deg, thighs and shins 60 deg from vertical) to
# straight legs raises NAO's hip by 2 * 0.10 m * (1 - cos 60 deg) = 0.10 m. Raising moves each
# segment as a standing leg does: the upper body by the full stroke, the upper legs' centre by
# 3/4 of it and the lower legs' by 1/4, so the robot's centre of mass rises by 0.079 m.
LIFT_STROKE = 0.10  # m
LIFT_FRACTIONS = {"torso": 1.0, "thigh": 0.75, "shank": 0.25}
# The knees need 120 deg / (230 deg/s) = 0.52 s for it: the hip rises at 0.10 m / 0.52 s.
LIFT_SPEED = LIFT_STROKE / (math.radians(120.0) / math.radians(230.0))  # m/s
# A servo runs at its top speed and closes the last part of a move exponentially with this time
# constant. Angular servos hold without drift, so their error correction does not drain energy
# the way the passive joints' would; the lift pins' drains < 0.01 % a minute.
SERVO_TIME_CONSTANT = 0.05  # s

# --- Damping -----------------------------------------------------------------------------------
AIR_DENSITY = 1.2  # kg/m^3
# Two round tubes, 25 mm across, as the swing's rods; a cylinder's drag coefficient at their
# Reynolds numbers (about 4e3) is 1.2.
ROD_DRAG_WIDTH = 2 * 0.025  # m
ROD_DRAG_COEFFICIENT = 1.2
# The seated robot (shoulders 0.27 m wide, 0.37 m tall, not a solid block, 0.08 m^2) and the
# seat (0.03 m^2), as one bluff body of drag coefficient 1.0 acting at the robot's upper body.
ROBOT_DRAG_AREA = 0.08 + 0.03  # m^2
ROBOT_DRAG_COEFFICIENT = 1.0
# Dry friction in the two bearings: torque = mu * r * load, for a 25 mm steel axle carrying the
# static weight below it (the tension at the bottom of a 30-deg swing is 27 % more). Seed 002
# does not name its rig's bearings, but it says seated pumping starts the swing by itself (its
# deterministic controller expected 13 deg, its Q-table reached 10 deg on the robot). So the
# default is a lubricated plain bearing, mu 0.03 (an oiled bronze bushing on steel; greased steel
# is 0.1-0.2, dry steel 0.3-0.6): under it the rotational reference controller starts from rest
# and settles at 13.3 deg (benchmarks/results/swing_bearings.md). Dry bushings (mu 0.3, the
# first wave's default, `damping="plain"`) stop seated pumping altogether.
BEARING_FRICTION = 0.03
DRY_BUSHING_FRICTION = 0.3
BALL_BEARING_FRICTION = 0.002
BEARING_RADIUS = 0.0125  # m


def bearing_friction(mu: float) -> dict[str, float]:
    """The two bearings' dry-friction torques (N m) for a friction coefficient ``mu``."""
    return {
        "pivot_friction": mu * BEARING_RADIUS * (SWING_MASS + ROBOT_MASS) * GRAVITY,
        "hinge_friction": mu * BEARING_RADIUS * (SEAT_MASS + ROBOT_MASS) * GRAVITY,
    }


PIVOT_FRICTION_TORQUE = bearing_friction(BEARING_FRICTION)["pivot_friction"]
HINGE_FRICTION_TORQUE = bearing_friction(BEARING_FRICTION)["hinge_friction"]
# The damping a ``damping=True`` world gets; ``damping={...}`` overrides some of these keys.
DEFAULT_DAMPING = {
    "pivot_friction": PIVOT_FRICTION_TORQUE,  # N m
    "hinge_friction": HINGE_FRICTION_TORQUE,  # N m
    "rod_drag_width": ROD_DRAG_WIDTH,  # m
    "robot_drag_area": ROBOT_DRAG_AREA,  # m^2
}
# Dry plain bushings (mu 0.3): a 30-deg release halves in 37 s, and seated pumping, which gains
# about 0.1 deg a half swing, never outpumps the 0.32 deg the friction takes (envs/SWING.md).
PLAIN_BUSHING_DAMPING = bearing_friction(DRY_BUSHING_FRICTION)
# A lab rig on ball bearings (mu 0.002): then air drag alone damps the swing (a 30-deg release
# halves in about 100 s).
LOW_FRICTION_DAMPING = bearing_friction(BALL_BEARING_FRICTION)  # benchmarks/swing_bearings.py
# ``damping="<name>"`` (e.g. ``--hp env.damping=plain`` on the command line).
DAMPING_PRESETS = {"default": {}, "plain": PLAIN_BUSHING_DAMPING, "low": LOW_FRICTION_DAMPING}


def damping_coefficients(damping: bool | str | dict[str, float]) -> dict[str, float]:
    """The damping keys of ``DEFAULT_DAMPING`` for a ``damping`` argument: True (the defaults),
    False (none), a preset's name, or a dict overriding some of the defaults."""
    if isinstance(damping, str):
        if damping not in DAMPING_PRESETS:
            raise InputError(
                f"damping must be one of {', '.join(DAMPING_PRESETS)}, True, False or a dict, "
                f"not {damping!r}"
            )
        damping = DAMPING_PRESETS[damping]
    if isinstance(damping, dict):
        unknown = set(damping) - set(DEFAULT_DAMPING)
        if unknown:
            raise InputError(f"unknown damping keys {sorted(unknown)}")
        return {**DEFAULT_DAMPING, **damping}
    if damping:
        return dict(DEFAULT_DAMPING)
    return {key: 0.0 for key in DEFAULT_DAMPING}


PHYSICS_DT = 1.0 / 200.0  # s
# Reversals of the swing smaller than this are not turning points (see world._ExtremeTracker).
TURNING_HYSTERESIS = math.radians(0.1)


# --- Modes -------------------------------------------------------------------------------------
# How the robot pumps (``SwingEnv``'s ``mode``): seated, standing, or both; the actions' names.
MODES = KINDS["swing"].choices  # ("rotational", "parametric", "combined"): the spec's argument
ACTION_NAMES = {
    "rotational": ("seated", "extended"),
    "parametric": ("lowered", "raised"),
    "combined": ("seated+lowered", "extended+lowered", "seated+raised", "extended+raised"),
}
# The posture entries of a Box observation, per mode: actuator positions scaled to [0, 1].
POSTURE_NAMES = {
    "rotational": ("lean", "knee"),
    "parametric": ("lift",),
    "combined": ("lean", "knee", "lift"),
}
POSTURE_RANGES = {"lean": LEAN_RANGE, "knee": KNEE_RANGE, "lift": LIFT_STROKE}
