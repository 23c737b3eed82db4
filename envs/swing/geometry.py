"""The swing's posture geometry: where each body sits for a posture of the actuators, and what
follows from it for the swing held rigid in that posture (its resting angle, its resting energy,
its small-oscillation frequency). Pure functions of the constants in ``params``.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

from envs.swing.params import (
    GRAVITY,
    HIP_HEIGHT,
    HIP_X,
    LEG_THICKNESS,
    LIFT_FRACTIONS,
    LOWER_LEG_LENGTH,
    LOWER_LEG_MASS,
    ROD_MASS,
    SEAT_MASS,
    SEAT_WIDTH,
    SWING_LENGTH,
    THIGH_LENGTH,
    THIGH_THICKNESS,
    TORSO_COM_HEIGHT,
    TORSO_DEPTH,
    TORSO_HEIGHT,
    UPPER_BODY_MASS,
    UPPER_LEG_MASS,
)


def _box_moment(mass: float, height: float, width: float) -> float:
    return mass * (height**2 + width**2) / 12.0


def _rotate(point: tuple[float, float], angle: float) -> tuple[float, float]:
    c, s = math.cos(angle), math.sin(angle)
    return (c * point[0] - s * point[1], s * point[0] + c * point[1])


class BodyScales(NamedTuple):
    """A body that differs from the model (issue 35's model error, ``envs.swing.robot``), each
    part times a factor: the robot's masses, with the seat's (a heavier robot on the same 0.5 kg
    seat made Chipmunk's solver pump energy into the seated swing, envs/ROBOT.md; above x1.1 the
    world also gives the solver more iterations, `envs.swing.world.HEAVY_SOLVER_ITERATIONS`);
    the rod's length (pivot to hinge; its mass stays); the seat's and the robot's lengths (seat
    width, hip height and offset, torso, thigh and lower leg). ``NOMINAL`` is the model itself;
    every number then is the unscaled one, bit for bit (x * 1.0 is x)."""

    mass: float = 1.0
    rod_length: float = 1.0
    geometry: float = 1.0


NOMINAL = BodyScales()


def body_inertia(scales: BodyScales = NOMINAL) -> dict[str, tuple[float, float]]:
    """Mass and moment of inertia about the centre of mass of each body, for ``scales``."""
    m, rod, g = scales
    return {
        "rod": (ROD_MASS, ROD_MASS * (SWING_LENGTH * rod) ** 2 / 12.0),
        "seat": (SEAT_MASS * m, SEAT_MASS * m * (SEAT_WIDTH * g) ** 2 / 12.0),
        "torso": (
            UPPER_BODY_MASS * m,
            _box_moment(UPPER_BODY_MASS * m, TORSO_HEIGHT * g, TORSO_DEPTH * g),
        ),
        "thigh": (
            UPPER_LEG_MASS * m,
            _box_moment(UPPER_LEG_MASS * m, THIGH_LENGTH * g, THIGH_THICKNESS * g),
        ),
        "shank": (
            LOWER_LEG_MASS * m,
            _box_moment(LOWER_LEG_MASS * m, LOWER_LEG_LENGTH * g, LEG_THICKNESS * g),
        ),
    }


# Mass and moment of inertia about the centre of mass of each body.
BODY_INERTIA = body_inertia()


def layout(
    lean: float = 0.0, knee: float = 0.0, lift: float = 0.0, scales: BodyScales = NOMINAL
) -> dict[str, tuple[tuple[float, float], float]]:
    """Where each body's centre of mass is, and its angle, for a posture, with the rod hanging
    straight down from the pivot at the origin: ``{name: ((x, y), angle)}``.

    Also gives the seat-frame points the joints use: ``"hip"``, ``"knee"`` (the knee's pin on
    the seat) and ``"hinge"``. ``scales``: a body that differs from the model (`BodyScales`;
    the lift's stroke is the actuator's and stays).
    """
    _, rod_scale, g = scales
    length = SWING_LENGTH * rod_scale
    hip_x, hip_height, thigh_length = HIP_X * g, HIP_HEIGHT * g, THIGH_LENGTH * g
    hinge = (0.0, -length)
    c, s = math.cos(lean), math.sin(lean)

    def seat_point(p: tuple[float, float]) -> tuple[float, float]:
        # _rotate(p, lean), with its cosine and sine taken once
        x, y = c * p[0] - s * p[1], s * p[0] + c * p[1]
        return (hinge[0] + x, hinge[1] + y)

    # Points in the seat's frame (origin at the hinge), moved up by the lift.
    hip = (hip_x, hip_height + LIFT_FRACTIONS["torso"] * lift)
    thigh = (hip_x + thigh_length / 2, hip_height + LIFT_FRACTIONS["thigh"] * lift)
    knee_pin = (hip_x + thigh_length, hip_height + LIFT_FRACTIONS["shank"] * lift)
    torso = (hip[0], hip[1] + TORSO_COM_HEIGHT * g)
    shin = _rotate((0.0, -LOWER_LEG_LENGTH * g / 2), knee)
    shank = (knee_pin[0] + shin[0], knee_pin[1] + shin[1])
    return {
        "rod": ((0.0, -length / 2), 0.0),
        "seat": (hinge, lean),
        "torso": (seat_point(torso), lean),
        "thigh": (seat_point(thigh), lean),
        "shank": (seat_point(shank), lean + knee),
        "hip": (seat_point(hip), lean),
        "knee": (seat_point(knee_pin), lean),
        "hinge": (hinge, lean),
    }


_MASSES = tuple((name, m) for name, (m, _) in BODY_INERTIA.items())
_TOTAL_MASS = sum(m for _, m in _MASSES)


def equilibrium_angle(lean: float = 0.0, knee: float = 0.0, lift: float = 0.0) -> float:
    """Swing angle (rad) at which the swing, held in this posture, hangs at rest: the one that
    puts the centre of mass of everything under the pivot. Leaning back moves the robot's mass
    behind the hinge, so the swing comes to rest slightly in front (positive angle)."""
    places = layout(lean, knee, lift)
    x = y = 0.0
    for name, m in _MASSES:
        (px, py), _ = places[name]
        x += m * px
        y += m * py
    x /= _TOTAL_MASS
    y /= _TOTAL_MASS
    # Turning the swing by a moves the centre of mass to x cos a - y sin a; that is 0 at:
    return math.atan(x / y)


# The resting angle of a posture, cached: the controllers and the phase observation ask for it
# at every decision, mostly in a posture held at an end (a seated robot's lean and knee settle
# exactly; a standing one's lift flexes a little).
resting_angle = functools.lru_cache(maxsize=1024)(equilibrium_angle)


def resting_energy(lean: float = 0.0, knee: float = 0.0, lift: float = 0.0) -> float:
    """Gravitational energy (J) of the swing hanging at rest in this posture: the centre of mass
    of everything straight below the pivot, at its distance from it."""
    places = layout(lean, knee, lift)
    x = sum(m * places[name][0][0] for name, m in _MASSES)
    y = sum(m * places[name][0][1] for name, m in _MASSES)
    return -GRAVITY * math.hypot(x, y)


def small_oscillation_omega(
    lean: float = 0.0, knee: float = 0.0, lift: float = 0.0, scales: BodyScales = NOMINAL
) -> float:
    """Small-oscillation angular frequency (rad/s) of the swing held in a posture: a rigid
    compound pendulum, w = sqrt(m g d / I_pivot); ``scales``: of a body unlike the model."""
    places = layout(lean, knee, lift, scales)
    inertia = BODY_INERTIA if scales == NOMINAL else body_inertia(scales)
    moment = 0.0
    for name, (m, i_cm) in inertia.items():
        (x, y), _ = places[name]
        moment += i_cm + m * (x * x + y * y)
    x = sum(m * places[name][0][0] for name, (m, _) in inertia.items())
    y = sum(m * places[name][0][1] for name, (m, _) in inertia.items())
    return math.sqrt(GRAVITY * math.hypot(x, y) / moment)


# Cached as `resting_angle` is: the pendulum reward asks for it at every decision.
posture_omega = functools.lru_cache(maxsize=1024)(small_oscillation_omega)
