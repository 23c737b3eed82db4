"""A NAO-sized robot pumping a hinged swing: pymunk physics in SI units and a Gymnasium env.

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

Every constant below carries its physical origin; none is tuned to a test. ``SWING.md`` beside
this file gives the numbers measured with these defaults and the physics of rotational pumping.

Conventions: y points up, angles are counter-clockwise positive, the pivot is the origin. The
swing angle is the rod's angle from the downward vertical. The robot faces +x, so a positive
angle is in front of it and a positive lean is the robot leaning back.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pymunk
from gymnasium import spaces

from envs.options import check_substeps, check_world_options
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
# Dry friction in the two bearings: torque = mu * r * load, for a 25 mm steel axle turning in
# plain, unlubricated bushings (mu 0.3; dry steel on steel is 0.3-0.6, greased 0.1-0.2),
# carrying the static weight below it (the tension at the bottom of a 30-deg swing is 27 % more).
BEARING_FRICTION = 0.3
BEARING_RADIUS = 0.0125  # m
PIVOT_FRICTION_TORQUE = BEARING_FRICTION * BEARING_RADIUS * (SWING_MASS + ROBOT_MASS) * GRAVITY
HINGE_FRICTION_TORQUE = BEARING_FRICTION * BEARING_RADIUS * (SEAT_MASS + ROBOT_MASS) * GRAVITY
# The damping a ``damping=True`` world gets; ``damping={...}`` overrides some of these keys.
DEFAULT_DAMPING = {
    "pivot_friction": PIVOT_FRICTION_TORQUE,  # N m
    "hinge_friction": HINGE_FRICTION_TORQUE,  # N m
    "rod_drag_width": ROD_DRAG_WIDTH,  # m
    "robot_drag_area": ROBOT_DRAG_AREA,  # m^2
}

# A lab rig on ball bearings (mu 0.002): then air drag alone damps the swing (a 30-deg release
# halves in about 100 s instead of 37 s) and the robot's weak seated pumping can build up.
LOW_FRICTION_DAMPING = {
    "pivot_friction": 0.002 * BEARING_RADIUS * (SWING_MASS + ROBOT_MASS) * GRAVITY,
    "hinge_friction": 0.002 * BEARING_RADIUS * (SEAT_MASS + ROBOT_MASS) * GRAVITY,
}
# ``damping="<name>"`` (e.g. ``--hp env.damping=low`` on the command line).
DAMPING_PRESETS = {"default": {}, "low": LOW_FRICTION_DAMPING}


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
# Reversals of the swing smaller than this are not turning points (see _ExtremeTracker).
TURNING_HYSTERESIS = math.radians(0.1)


def passive(constraint: pymunk.Constraint) -> pymunk.Constraint:
    """Make a joint purely velocity-level: no position error correction.

    Chipmunk corrects joint drift by default (``error_bias``), and for a pendulum's pivot that
    correction removes 6-17 % of the energy per minute. Without it the pivot and the hinge drift
    apart by less than 1e-4 m over an episode.
    """
    constraint.error_bias = 0.0
    return constraint


def servo(
    constraint: pymunk.Constraint, speed: float, time_constant: float = SERVO_TIME_CONSTANT
) -> pymunk.Constraint:
    """Turn a joint that fixes one coordinate into a position servo of top speed ``speed``.

    Moving the joint's target (a GearJoint's ``phase``, a PinJoint's ``distance``, a
    PivotJoint's ``anchor_a``) leaves a position error, which Chipmunk's error correction closes
    at most at ``max_bias``: the actuator runs at its top speed, then settles exponentially with
    ``time_constant``. Torque and force are not limited.
    """
    constraint.error_bias = math.exp(-1.0 / time_constant)
    constraint.max_bias = speed
    return constraint


def _box_moment(mass: float, height: float, width: float) -> float:
    return mass * (height**2 + width**2) / 12.0


def _rotate(point: tuple[float, float], angle: float) -> tuple[float, float]:
    c, s = math.cos(angle), math.sin(angle)
    return (c * point[0] - s * point[1], s * point[0] + c * point[1])


# --- Straight to Chipmunk, for the hot loop ----------------------------------------------------
# A body's record in ``_Chipmunk.read()``'s flat list (pymunk.batch's packing of these fields).
_ANGLE, _X, _Y, _VX, _VY, _W = range(6)
_STRIDE = 6
# Where Chipmunk 7 keeps a body's fields, counted in cpFloats (doubles) from the start of its
# ``struct cpBody`` (chipmunk_structs.h: velocity_func, position_func, m, m_inv, i, i_inv, cog,
# p, v, f, a, w, t, transform, ...). ``_Chipmunk`` checks these against the C getters and
# setters of every body before it uses them.
_CP_MASS, _CP_MOMENT = 2, 4
_CP_X, _CP_Y = 8, 9  # the position: a SwingWorld's bodies have their centre of gravity there
_CP_VX, _CP_VY, _CP_FX, _CP_FY, _CP_ANGLE, _CP_W, _CP_TORQUE = 10, 11, 12, 13, 14, 15, 16
_CP_FIELDS = 17  # the cpFloats a view covers: up to the torque


class _Chipmunk:
    """Chipmunk's C functions for the bodies of one space, called through pymunk's cffi binding.

    pymunk's ``Space.step`` and ``Body`` properties wrap each C call in Python (a lock, add and
    remove queues and post-step callbacks around the step, a fresh ``Vec2d`` for every read),
    and here that costs more than Chipmunk's solver itself. A ``SwingWorld`` has no
    shapes, collision handlers or callbacks, so ``cpSpaceStep`` is all that ``Space.step`` runs:
    the same numbers, bit for bit, only sooner.

    ``read()`` gives every body's state in one C call (pymunk's batch iterator): a flat list of
    ``[angle, x, y, vx, vy, w]`` per body, in the order the bodies were added. Should pymunk's
    internals differ from 7.4's, or with ``direct=False``, the same functions go through the
    public API instead (slower, same numbers). ``direct`` and ``batched`` say which it got.

    ``fields``: per body, a ``memoryview`` of doubles over the start of its C struct (indexed by
    the ``_CP_*`` offsets), or None. Reading ``fields[i][_CP_W]`` and writing
    ``fields[i][_CP_TORQUE]`` is what ``cpBodyGetAngularVelocity`` and ``cpBodySetTorque`` do,
    without a C call each, in a fifth of the time or less. (``cpBodySet*`` also wakes the body,
    which means nothing with sleeping off: a ``SwingWorld`` never turns it on.) The views are
    made only with ``struct_access``, and only if every body's fields read and write as the
    getters and setters say; they live as long as this object, which keeps the bodies alive.
    """

    def __init__(
        self,
        space: pymunk.Space,
        bodies: list[pymunk.Body],
        direct: bool = True,
        struct_access: bool = True,
        compiled: bool = True,
    ):
        self.bodies = bodies
        try:
            if not direct:
                raise AttributeError("direct=False")
            lib = pymunk.cp
            self.space = space._space
            self.handles = [body._body for body in bodies]
            self.step = lib.cpSpaceStep
            self.get_angle = lib.cpBodyGetAngle
            self.get_velocity = lib.cpBodyGetVelocity
            self.get_angular_velocity = lib.cpBodyGetAngularVelocity
            self.set_force = lib.cpBodySetForce
            self.set_torque = lib.cpBodySetTorque
            self.local_to_world = lib.cpBodyLocalToWorld
            self.world_to_local = lib.cpBodyWorldToLocal
            # What GearJoint.phase and PivotJoint.anchor_a's setters call.
            self.set_phase = lib.cpGearJointSetPhase
            self.set_anchor_a = lib.cpPivotJointSetAnchorA
            self.direct = True
        except AttributeError:
            self.direct = False
            self.space = space
            self.handles = list(bodies)
            self.step = pymunk.Space.step
            self.get_angle = lambda body: body.angle
            self.get_velocity = lambda body: body.velocity
            self.get_angular_velocity = lambda body: body.angular_velocity
            self.set_force = lambda body, force: setattr(body, "force", force)
            self.set_torque = lambda body, torque: setattr(body, "torque", torque)
            self.local_to_world = lambda body, point: body.local_to_world(point)
            self.world_to_local = lambda body, point: body.world_to_local(point)
            self.set_phase = lambda joint, phase: setattr(joint, "phase", phase)
            self.set_anchor_a = lambda joint, anchor: setattr(joint, "anchor_a", anchor)
        self.read = self._read_each
        self.batched = False
        try:
            batched = self._batched_reader(space) if self.direct else None
        except (AttributeError, ImportError, KeyError, TypeError):
            batched = None
        # Only if it reads the same numbers as the bodies' own properties, in the same order.
        if batched is not None and batched() == self._read_each():
            self.read = batched
            self.batched = True
        self.fields: list[memoryview] | None = None
        if self.direct and struct_access:
            try:
                self.fields = self._struct_views()
            except (AttributeError, TypeError, ValueError, pymunk.ffi.error):
                self.fields = None
        if self.fields is None:
            self.read_velocities = self._read_velocities
        else:
            fields = self.fields
            self.read_velocities = lambda: [
                x for f in fields for x in (f[_CP_VX], f[_CP_VY], f[_CP_W])
            ]
        # swing_loop's compiled loop writes the structs too: only where their fields were checked.
        self.compiled = compiled and self.fields is not None

    def constraint(self, joint: pymunk.Constraint):
        """The handle that ``set_phase`` and ``set_anchor_a`` take for ``joint``."""
        return joint._constraint if self.direct else joint

    def _read_velocities(self) -> list[float]:
        """``vx, vy, w`` of every body in one flat list (with ``fields``, straight from the
        structs)."""
        state = self.read()
        return [state[i + f] for i in range(0, len(state), _STRIDE) for f in (_VX, _VY, _W)]

    def _struct_views(self) -> list[memoryview] | None:
        """Views of the bodies' C structs, or None unless Chipmunk's fields lie where
        ``_CP_*`` says for every body (checked through the C getters and setters, which leave
        each body as it was)."""
        lib, ffi = pymunk.cp, pymunk.ffi
        if ffi.typeof("cpFloat") is not ffi.typeof("double"):
            return None
        size = ffi.sizeof("double")
        views = []
        for handle in self.handles:
            view = memoryview(ffi.buffer(ffi.cast("double *", handle), _CP_FIELDS * size))
            view = view.cast("d")
            if not self._fields_match(lib, handle, view):
                return None
            views.append(view)
        return views

    @staticmethod
    def _fields_match(lib, handle, view: memoryview) -> bool:
        v, w = lib.cpBodyGetVelocity(handle), lib.cpBodyGetAngularVelocity(handle)
        f, t = lib.cpBodyGetForce(handle), lib.cpBodyGetTorque(handle)
        velocity, force = (v.x, v.y), (f.x, f.y)
        probe = (0.5**0.5, -(3.0**0.5), math.pi, -math.e)  # distinct, none 0 or 1
        try:
            # Read: the setters' values must show up in the view, next to mass, moment, angle.
            lib.cpBodySetVelocity(handle, probe[:2])
            lib.cpBodySetAngularVelocity(handle, probe[2])
            known = (
                lib.cpBodyGetMass(handle),
                lib.cpBodyGetMoment(handle),
                lib.cpBodyGetAngle(handle),
            )
            if (view[_CP_VX], view[_CP_VY], view[_CP_W]) != probe[:3] or (
                view[_CP_MASS],
                view[_CP_MOMENT],
                view[_CP_ANGLE],
            ) != known:
                return False
            # Write (only now that the layout is confirmed): the getters must see it.
            view[_CP_FX], view[_CP_FY], view[_CP_TORQUE] = probe[3], probe[0], probe[1]
            f = lib.cpBodyGetForce(handle)
            return (f.x, f.y, lib.cpBodyGetTorque(handle)) == (probe[3], probe[0], probe[1])
        finally:
            lib.cpBodySetVelocity(handle, velocity)
            lib.cpBodySetAngularVelocity(handle, w)
            lib.cpBodySetForce(handle, force)
            lib.cpBodySetTorque(handle, t)

    def _read_each(self) -> list[float]:
        out: list[float] = []
        for body in self.bodies:
            vx, vy = body.velocity
            x, y = body.position
            out += (body.angle, x, y, vx, vy, body.angular_velocity)
        return out

    def _batched_reader(self, space: pymunk.Space):
        from pymunk import batch

        fields = (
            batch.BodyFields.ANGLE
            | batch.BodyFields.POSITION
            | batch.BodyFields.VELOCITY
            | batch.BodyFields.ANGULAR_VELOCITY
        )
        layout = batch.get_body_layout(fields)
        packing = (
            layout.float_stride,
            layout[batch.BodyFields.ANGLE][0],
            layout[batch.BodyFields.POSITION][0],
            layout[batch.BodyFields.VELOCITY][0],
            layout[batch.BodyFields.ANGULAR_VELOCITY][0],
        )
        if packing != (_STRIDE, _ANGLE, _X, _VX, _W):
            return None
        lib, ffi = pymunk.cp, pymunk.ffi
        n = _STRIDE * len(self.bodies)
        # The iterator also visits the space's static body, after the dynamic ones.
        floats = ffi.gc(lib.pmFloatArrayNew(n + _STRIDE), lib.pmFloatArrayFree)
        ints = ffi.gc(lib.pmIntArrayNew(0), lib.pmIntArrayFree)
        data = ffi.new("pmBatchedData *")
        data.fields = fields.value
        data.floatArray = floats
        data.intArray = ints
        self._batch_buffers = (floats, ints, data)  # kept alive with the reader
        iterator = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
        each, unpack, handle = lib.cpSpaceEachBody, ffi.unpack, space._space

        def read() -> list[float]:
            floats.num = 0
            each(handle, iterator, data)
            return unpack(floats.arr, min(n, floats.num))

        return read


# Mass and moment of inertia about the centre of mass of each body.
BODY_INERTIA = {
    "rod": (ROD_MASS, ROD_MASS * SWING_LENGTH**2 / 12.0),
    "seat": (SEAT_MASS, SEAT_MASS * SEAT_WIDTH**2 / 12.0),
    "torso": (UPPER_BODY_MASS, _box_moment(UPPER_BODY_MASS, TORSO_HEIGHT, TORSO_DEPTH)),
    "thigh": (UPPER_LEG_MASS, _box_moment(UPPER_LEG_MASS, THIGH_LENGTH, THIGH_THICKNESS)),
    "shank": (LOWER_LEG_MASS, _box_moment(LOWER_LEG_MASS, LOWER_LEG_LENGTH, LEG_THICKNESS)),
}
# Where each body's record starts in SwingWorld.read_state()'s list (bodies in this order).
STATE_OFFSETS = {name: _STRIDE * i for i, name in enumerate(BODY_INERTIA)}


def layout(
    lean: float = 0.0, knee: float = 0.0, lift: float = 0.0
) -> dict[str, tuple[tuple[float, float], float]]:
    """Where each body's centre of mass is, and its angle, for a posture, with the rod hanging
    straight down from the pivot at the origin: ``{name: ((x, y), angle)}``.

    Also gives the seat-frame points the joints use: ``"hip"``, ``"knee"`` (the knee's pin on
    the seat) and ``"hinge"``.
    """
    hinge = (0.0, -SWING_LENGTH)
    c, s = math.cos(lean), math.sin(lean)

    def seat_point(p: tuple[float, float]) -> tuple[float, float]:
        # _rotate(p, lean), with its cosine and sine taken once
        x, y = c * p[0] - s * p[1], s * p[0] + c * p[1]
        return (hinge[0] + x, hinge[1] + y)

    # Points in the seat's frame (origin at the hinge), moved up by the lift.
    hip = (HIP_X, HIP_HEIGHT + LIFT_FRACTIONS["torso"] * lift)
    thigh = (HIP_X + THIGH_LENGTH / 2, HIP_HEIGHT + LIFT_FRACTIONS["thigh"] * lift)
    knee_pin = (HIP_X + THIGH_LENGTH, HIP_HEIGHT + LIFT_FRACTIONS["shank"] * lift)
    torso = (hip[0], hip[1] + TORSO_COM_HEIGHT)
    shin = _rotate((0.0, -LOWER_LEG_LENGTH / 2), knee)
    shank = (knee_pin[0] + shin[0], knee_pin[1] + shin[1])
    return {
        "rod": ((0.0, -SWING_LENGTH / 2), 0.0),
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


def resting_energy(lean: float = 0.0, knee: float = 0.0, lift: float = 0.0) -> float:
    """Gravitational energy (J) of the swing hanging at rest in this posture: the centre of mass
    of everything straight below the pivot, at its distance from it."""
    places = layout(lean, knee, lift)
    x = sum(m * places[name][0][0] for name, m in _MASSES)
    y = sum(m * places[name][0][1] for name, m in _MASSES)
    return -GRAVITY * math.hypot(x, y)


def small_oscillation_omega(lean: float = 0.0, knee: float = 0.0, lift: float = 0.0) -> float:
    """Small-oscillation angular frequency (rad/s) of the swing held in a posture: a rigid
    compound pendulum, w = sqrt(m g d / I_pivot)."""
    places = layout(lean, knee, lift)
    moment = 0.0
    for name, (m, i_cm) in BODY_INERTIA.items():
        (x, y), _ = places[name]
        moment += i_cm + m * (x * x + y * y)
    x = sum(m * places[name][0][0] for name, (m, _) in BODY_INERTIA.items())
    y = sum(m * places[name][0][1] for name, (m, _) in BODY_INERTIA.items())
    return math.sqrt(GRAVITY * math.hypot(x, y) / moment)


class SwingWorld:
    """The physics alone: bodies, joints, actuators and damping, without the Gymnasium API.

    ``SwingEnv`` builds one per episode. ``set_targets`` sends the actuators towards a posture;
    ``advance(n)`` runs ``n`` physics steps. Bodies (``bodies[name]``): ``rod`` (pivot to
    hinge), ``seat`` (the plank on the hinge) and the robot's ``torso`` (upper body), ``thigh``
    (upper legs) and ``shank`` (lower legs). Held in a posture, the swing is one rigid compound
    pendulum.

    ``damping``: True for ``DEFAULT_DAMPING``, False for none, or a dict overriding some of its
    keys (bearing friction torques in N m, the rods' total width and the robot's drag area).

    The physics loop calls Chipmunk's C functions directly (``_Chipmunk``), and reads and
    writes the bodies' velocities, forces and torques in their C structs, once it has checked
    where they lie. A world built with ``struct_access = False`` on the class makes a C call for
    each instead; one with ``direct_chipmunk = False`` goes through pymunk's public API. All
    three give the same numbers, bit for bit; the public API at about 40 % of the speed.
    """

    direct_chipmunk = True
    struct_access = True
    compiled_loop = True

    def __init__(
        self,
        angle: float = 0.0,
        damping: bool | str | dict[str, float] = True,
        physics_dt: float = PHYSICS_DT,
    ):
        self.damping = coefficients = damping_coefficients(damping)
        self.dt = physics_dt
        self.steps = 0
        space = pymunk.Space()
        space.gravity = (0.0, -GRAVITY)
        self.space = space

        # Build hanging straight down with every actuator at zero, then turn the whole swing
        # about the pivot to the starting angle (all bodies at rest).
        places = layout()
        self.bodies: dict[str, pymunk.Body] = {}
        for name, (mass, moment) in BODY_INERTIA.items():
            body = pymunk.Body(mass, moment)
            body.position = places[name][0]
            self.bodies[name] = body
        b = self.bodies
        space.add(*b.values())

        def local(name: str, point: tuple[float, float]) -> tuple[float, float]:
            com = places[name][0]
            return (point[0] - com[0], point[1] - com[1])

        hinge, hip, knee = places["hinge"][0], places["hip"][0], places["knee"][0]
        self.pivot = passive(
            pymunk.PivotJoint(space.static_body, b["rod"], (0.0, 0.0), local("rod", (0.0, 0.0)))
        )
        self.hinge = passive(
            pymunk.PivotJoint(b["rod"], b["seat"], local("rod", hinge), local("seat", hinge))
        )
        # The lean: the seat, with the robot on it, turned about the hinge against the rod.
        self.lean_joint = servo(pymunk.GearJoint(b["rod"], b["seat"], 0.0, 1.0), LEAN_SPEED)
        joints: list[pymunk.Constraint] = [self.pivot, self.hinge, self.lean_joint]

        # Each robot segment is held to the seat (a star, not a chain: Chipmunk's iterative
        # solver converges badly through the light thigh between the seat and the heavy torso,
        # and the energy then grows). A pin at the segment's joint with the seat carries the lift
        # and an angle servo the knee; the torso and upper legs keep the seat's orientation.
        self._lift_pins: dict[str, tuple[pymunk.PivotJoint, tuple[float, float], float]] = {}
        angle_servos = {}
        for name, point, turn_speed in (
            ("torso", hip, LEAN_SPEED),
            ("thigh", places["thigh"][0], LEAN_SPEED),
            ("shank", knee, KNEE_SPEED),
        ):
            fraction = LIFT_FRACTIONS[name]
            anchor = local("seat", point)
            pin = servo(
                pymunk.PivotJoint(b["seat"], b[name], anchor, local(name, point)),
                fraction * LIFT_SPEED,
            )
            gear = servo(pymunk.GearJoint(b["seat"], b[name], 0.0, 1.0), turn_speed)
            self._lift_pins[name] = (pin, anchor, fraction)
            angle_servos[name] = gear
            joints += [pin, gear]
        self.knee_joint = angle_servos["shank"]

        # A motor held at zero relative speed whose torque is capped is Coulomb friction: it
        # sticks below the cap and slides against it above.
        for a, c, torque in (
            (space.static_body, b["rod"], coefficients["pivot_friction"]),
            (b["rod"], b["seat"], coefficients["hinge_friction"]),
        ):
            if torque > 0.0:
                friction = passive(pymunk.SimpleMotor(a, c, 0.0))
                friction.max_force = torque
                joints.append(friction)
        space.add(*joints)
        self.joints = joints

        # Quadratic drag on a rod turning about the pivot at w: each length element dr at radius
        # r feels 1/2 rho Cd width (w r)^2, so the torque is -1/2 rho Cd width L^4 / 4 * w|w|.
        self._rod_drag = (
            0.5
            * AIR_DENSITY
            * ROD_DRAG_COEFFICIENT
            * coefficients["rod_drag_width"]
            * SWING_LENGTH**4
            / 4
        )
        # The robot and seat as one bluff body; its force acts at the upper body's centre.
        self._robot_drag = (
            0.5 * AIR_DENSITY * ROBOT_DRAG_COEFFICIENT * coefficients["robot_drag_area"]
        )

        self.targets = {"lean": 0.0, "knee": 0.0, "lift": 0.0}
        if angle:
            for body in b.values():
                body.position = _rotate(tuple(body.position), angle)
                body.angle = angle
        self._body_list = list(b.values())
        # Per body: the factors of its kinetic and potential energy, 1/2 m, 1/2 I and m g, and
        # where its vx, vy, w and y lie in read_state()'s list.
        self._energy_terms = [
            (0.5 * body.mass, 0.5 * body.moment, body.mass * GRAVITY)
            + tuple(_STRIDE * i + field for field in (_VX, _VY, _W, _Y))
            for i, body in enumerate(self._body_list)
        ]
        self._bind_chipmunk()
        torso_pin = self._lift_pins["torso"][0]
        self._hip_on_torso = tuple(torso_pin.anchor_b)
        self._hip_seated_y = self._lift_pins["torso"][1][1]  # the hip on the seat, lift 0
        # Every body's vx, vy, w before the latest step (one flat list), for ``energy``.
        self._previous_velocities: list[float] | None = None
        self._last_w = 0.0
        # Candidate turning points (time, angle): each sign change of the rod's angular velocity.
        self._candidates: list[tuple[float, float]] = []
        self._extremes = _ExtremeTracker()

    def _bind_chipmunk(self) -> None:
        self._chipmunk = cp = _Chipmunk(
            self.space,
            self._body_list,
            direct=self.direct_chipmunk,
            struct_access=self.struct_access,
            compiled=self.compiled_loop,
        )
        handles = dict(zip(self.bodies, cp.handles, strict=True))
        names = list(self.bodies)
        self._rod_index, self._torso_index = names.index("rod"), names.index("torso")
        self._rod, self._seat, self._torso, self._shank = (
            handles[name] for name in ("rod", "seat", "torso", "shank")
        )
        self._loop = None
        swing_loop = _compiled_loop_module() if cp.compiled else None
        if swing_loop is not None:
            self._loop = swing_loop.Loop(
                cp.space,
                self._rod,
                self._torso,
                cp.handles,
                [term[:3] for term in self._energy_terms],
                self.dt,
                self._rod_drag,
                self._robot_drag,
            )
        # The actuators' targets, set through the same path: (setter, joint) pairs.
        self._lean_servo = (cp.set_phase, cp.constraint(self.lean_joint))
        self._knee_servo = (cp.set_phase, cp.constraint(self.knee_joint))
        self._lift_servos = [
            (cp.set_anchor_a, cp.constraint(pin), anchor, fraction)
            for pin, anchor, fraction in self._lift_pins.values()
        ]

    # C pointers do not pickle: a copy (copy.deepcopy, pickle) binds its own space afresh. pymunk
    # copies bodies and joints but not the solver's accumulated joint impulses (its warm start),
    # so a copy made mid-episode continues close to the original, not bit for bit: in one combined
    # episode the observations differed by 0.013 (of the posture's [0, 1]) a step later and by
    # 2e-5 ten seconds later, the amplitude by 1e-4 deg. A fresh reset() is exact.
    _UNPICKLED = (
        "_chipmunk",
        "_loop",
        "_rod",
        "_seat",
        "_torso",
        "_shank",
        "_lean_servo",
        "_knee_servo",
        "_lift_servos",
    )

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in self._UNPICKLED}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind_chipmunk()

    # --- actuators ---------------------------------------------------------------------------
    def set_targets(
        self, lean: float | None = None, knee: float | None = None, lift: float | None = None
    ) -> None:
        """Send the actuators towards a posture: lean and knee angles in rad, lift in m."""
        targets = self.targets
        if lean is not None and lean != targets["lean"]:
            targets["lean"] = lean
            set_phase, joint = self._lean_servo  # lean_joint.phase = lean
            set_phase(joint, lean)
        if knee is not None and knee != targets["knee"]:
            targets["knee"] = knee
            set_phase, joint = self._knee_servo
            set_phase(joint, knee)
        if lift is not None and lift != targets["lift"]:
            targets["lift"] = lift
            for set_anchor, pin, anchor, fraction in self._lift_servos:  # pin.anchor_a = ...
                set_anchor(pin, (anchor[0], anchor[1] + fraction * lift))

    @property
    def lean(self) -> float:
        """Current lean of the robot and seat behind the rod, rad."""
        angle = self._chipmunk.get_angle
        return angle(self._seat) - angle(self._rod)

    @property
    def knee(self) -> float:
        """Current lower-leg angle, rad: 0 hanging down, pi/2 straight out."""
        angle = self._chipmunk.get_angle
        return angle(self._shank) - angle(self._seat)

    @property
    def lift(self) -> float:
        """Current rise of the hip above its seated position, along the seat, m."""
        cp = self._chipmunk
        hip_world = cp.local_to_world(self._torso, self._hip_on_torso)
        return cp.world_to_local(self._seat, hip_world).y - self._hip_seated_y

    def read_state(self) -> list[float]:
        """Every body's state now, in one flat list: ``[angle, x, y, vx, vy, w]`` per body, in
        the order of ``bodies`` (``STATE_OFFSETS[name]`` is where a body's record starts).
        ``energy`` takes it, to save reading the bodies again."""
        return self._chipmunk.read()

    # --- state -------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time since the start, s."""
        return self.steps * self.dt

    @property
    def angle(self) -> float:
        """Swing angle: the rod from the downward vertical, rad, positive in front."""
        return self._chipmunk.get_angle(self._rod)

    @property
    def angular_velocity(self) -> float:
        """Rate of the swing angle, rad/s."""
        return self._chipmunk.get_angular_velocity(self._rod)

    def energy(self, state: list[float] | None = None) -> float:
        """Total mechanical energy, J (kinetic + gravitational, zero at the pivot's height).

        (Computed here: pymunk's ``Body.kinetic_energy`` is m v^2 + I w^2, without the 1/2.)
        Chipmunk moves each body with the velocity it had before a step and then updates the
        velocity (semi-implicit Euler), so a position lies between two velocities. Kinetic energy
        from either one alone swings by +-(w dt / 2) = +-0.6 % of the swing's energy twice a
        period; from their product (as in the leapfrog scheme) it is steady to 0.05 %.

        ``state``: ``read_state()``'s list, if the caller has just read it.
        """
        now = self._chipmunk.read() if state is None else state
        terms = self._energy_terms
        previous = self._previous_velocities
        if previous is None:  # not stepped yet: the velocities now
            previous = [now[i] for _, _, _, vx, vy, w, _ in terms for i in (vx, vy, w)]
        total = 0.0
        for (half_mass, half_moment, weight, vx, vy, w, y), pvx, pvy, pw in zip(
            terms, previous[0::3], previous[1::3], previous[2::3], strict=True
        ):
            v2 = pvx * now[vx] + pvy * now[vy]
            total += half_mass * v2 + half_moment * (pw * now[w]) + weight * now[y]
        return total

    def joint_error(self) -> float:
        """Separation of the pivot's and the hinge's anchors, m: the drift of the two passive
        joints, whose error correction is off."""
        worst = 0.0
        for joint in (self.pivot, self.hinge):
            pa = joint.a.local_to_world(joint.anchor_a)
            pb = joint.b.local_to_world(joint.anchor_b)
            worst = max(worst, (pa - pb).length)
        return worst

    @property
    def extremes(self) -> list[tuple[float, float]]:
        """Turning points so far, (time s, angle rad), alternately maxima and minima."""
        tracker = self._extremes
        for candidate in self._candidates:
            tracker.add(*candidate)
        self._candidates.clear()
        return tracker.confirmed

    def half_swings(self) -> list[tuple[float, float]]:
        """(time s, amplitude rad) of each half swing: half the angle between two consecutive
        turning points, timed at the second. A shift of the swing's centre (the robot's posture
        moves it) does not enter."""
        ex = self.extremes
        return [(t1, abs(a1 - a0) / 2) for (_, a0), (t1, a1) in zip(ex, ex[1:], strict=False)]

    # --- time --------------------------------------------------------------------------------
    def advance(self, steps: int) -> None:
        """Run ``steps`` physics steps of ``dt``, applying air drag before each."""
        end = self.steps + steps
        if steps > 0:
            cp = self._chipmunk
            if self._loop is not None:
                run = self._run_compiled
            else:
                run = self._run_struct if cp.fields is not None else self._run_calls
            run(self.steps + 1, end)
        self.steps = end

    def advance_read(self, steps: int) -> tuple[list[float], float]:
        """``advance(steps)``, then ``(read_state(), energy())`` (which the compiled loop
        leaves ready, saving the reads)."""
        loop = self._loop
        if loop is None or steps <= 0:
            self.advance(steps)
            state = self._chipmunk.read()
            return state, self.energy(state)
        first = self.steps + 1
        self.steps += steps
        self._run_compiled(first, self.steps)
        return loop.state_and_energy()

    def _run_compiled(self, first: int, last: int) -> None:
        """``_run_struct`` compiled (``swing_loop.run_steps``): the same numbers, bit for bit."""
        self._last_w, self._previous_velocities, candidates = self._loop(first, last, self._last_w)
        if candidates:
            self._candidates += candidates

    def _run_struct(self, first: int, last: int) -> None:
        """Physics steps number ``first`` to ``last`` (counted from 1), reading and writing the
        bodies' C structs (``_Chipmunk.fields``), and the velocities before the last step (for
        ``energy``). The same arithmetic in the same order as ``_run_calls``, so the same
        numbers bit for bit."""
        # 200 times a simulated second: everything the loop touches is a local.
        cp = self._chipmunk
        space_step, space, dt = cp.step, cp.space, self.dt
        rod, torso = cp.fields[self._rod_index], cp.fields[self._torso_index]
        angle, w_at, torque, vx_at, vy_at = _CP_ANGLE, _CP_W, _CP_TORQUE, _CP_VX, _CP_VY
        candidates = self._candidates
        read_velocities = cp.read_velocities
        last_w = self._last_w
        if self._rod_drag > 0.0 or self._robot_drag > 0.0:
            minus_rod_drag, minus_robot_drag = -self._rod_drag, -self._robot_drag
            fx_at, fy_at = _CP_FX, _CP_FY
            sqrt = math.sqrt
            for n in range(first, last + 1):
                if n == last:
                    self._previous_velocities = read_velocities()
                # Chipmunk clears forces after each step, so they are set anew every step.
                rod[torque] = minus_rod_drag * last_w * abs(last_w)
                vx = torso[vx_at]
                vy = torso[vy_at]
                k = minus_robot_drag * sqrt(vx * vx + vy * vy)
                torso[fx_at] = k * vx
                torso[fy_at] = k * vy
                space_step(space, dt)
                w = rod[w_at]
                if (w > 0.0) != (last_w > 0.0) and last_w != 0.0:
                    candidates.append((n * dt, rod[angle]))
                last_w = w
        else:
            for n in range(first, last + 1):
                if n == last:
                    self._previous_velocities = read_velocities()
                space_step(space, dt)
                w = rod[w_at]
                if (w > 0.0) != (last_w > 0.0) and last_w != 0.0:
                    candidates.append((n * dt, rod[angle]))
                last_w = w
        self._last_w = last_w

    def _run_calls(self, first: int, last: int) -> None:
        """``_run_struct`` with a Chipmunk call (C or pymunk's public API) for every read and
        write."""
        cp = self._chipmunk
        space_step, space, dt = cp.step, cp.space, self.dt
        get_w, get_velocity = cp.get_angular_velocity, cp.get_velocity
        set_torque, set_force = cp.set_torque, cp.set_force
        rod, torso = self._rod, self._torso
        drag = self._rod_drag > 0.0 or self._robot_drag > 0.0
        minus_rod_drag, minus_robot_drag = -self._rod_drag, -self._robot_drag
        sqrt = math.sqrt
        candidates = self._candidates
        last_w = self._last_w
        for n in range(first, last + 1):
            if n == last:
                self._previous_velocities = cp.read_velocities()
            if drag:
                set_torque(rod, minus_rod_drag * last_w * abs(last_w))
                v = get_velocity(torso)
                vx, vy = v.x, v.y
                k = minus_robot_drag * sqrt(vx * vx + vy * vy)
                set_force(torso, (k * vx, k * vy))
            space_step(space, dt)
            w = get_w(rod)
            if (w > 0.0) != (last_w > 0.0) and last_w != 0.0:
                candidates.append((n * dt, cp.get_angle(rod)))
            last_w = w
        self._last_w = last_w


def _compiled_loop_module():
    """envs/swing_loop.py, imported on first use (importing numba takes a few tenths of a second,
    compiling the loop the first time half a second more), or None where numba will not load:
    then the Python loop runs, with the same numbers."""
    try:
        from envs import swing_loop
    except Exception:  # noqa: BLE001 - a broken numba install must not break the swing
        return None
    return swing_loop


class _ExtremeTracker:
    """Turning points with hysteresis: a maximum counts once the swing has come back from it by
    ``TURNING_HYSTERESIS``, and likewise a minimum, so that the small reversals an actuator's
    start or stop causes near a turning point are not taken for half swings."""

    def __init__(self) -> None:
        self.confirmed: list[tuple[float, float]] = []
        self._best: tuple[float, float] | None = None
        self._looking_for = 0  # +1 a maximum, -1 a minimum, 0 not known yet

    def add(self, t: float, angle: float) -> None:
        best = self._best
        if best is None:
            self._best = (t, angle)
            return
        h = TURNING_HYSTERESIS
        if self._looking_for == 0:
            if abs(angle - best[1]) > h:
                self.confirmed.append(best)
                self._looking_for = 1 if angle > best[1] else -1
                self._best = (t, angle)
            return
        if (angle - best[1]) * self._looking_for > 0:
            self._best = (t, angle)
        elif (best[1] - angle) * self._looking_for > h:
            self.confirmed.append(best)
            self._looking_for = -self._looking_for
            self._best = (t, angle)


MODES = ("rotational", "parametric", "combined")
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
# The study's four states (seed 002, section 2.4.1), in its order, which is also the order in
# which a swing passes through them.
DISCRETE_STATES = (
    "positive angle, positive velocity",
    "positive angle, negative velocity",
    "negative angle, negative velocity",
    "negative angle, positive velocity",
)
# Default starting angles. Standing pumping does not start from rest, and with the default
# bearings' dry friction it needs a swing above about 20 deg to outpump it (SWING.md): a push to
# 30 deg, as one gives a child. Seated pumping is asked to start from rest, as the study did.
DEFAULT_PUSH_DEG = {"rotational": 0.0, "parametric": 30.0, "combined": 30.0}
# The reward's energy (``reward=``): "energy" is the seed's total mechanical energy; "oscillation"
# leaves out the gravitational energy of the posture itself (see SwingEnv's Rewards section).
REWARDS = ("energy", "oscillation")
HOLD_LIMIT_S = 1.0  # s, the longest an action holds with ``hold_until_change``
RANDOM_START_DEG = 20.0  # deg, the widest exploring start (``random_start``)
MAX_ANGULAR_VELOCITY = 20.0  # rad/s, the Box bound (over the top from 90 deg needs ~4 rad/s)


def discrete_state(angle: float, angular_velocity: float) -> int:
    """The study's state: 0 (+angle, +velocity), 1 (+, -), 2 (-, -), 3 (-, +).

    The study does not say where zero belongs; here zero counts as positive for both.
    """
    if angle >= 0.0:
        return 0 if angular_velocity >= 0.0 else 1
    return 2 if angular_velocity < 0.0 else 3


class SwingEnv(gym.Env):
    """
    ## Description

    A NAO-sized robot (5.13 kg) sits on a hinged swing (5.28 kg, a 1.80 m rod from the pivot to a
    hinge at the seat) and pumps it, as in the 2019 Birmingham NAO study (seed 002). Physics by
    pymunk in SI units, at a fixed step of 1/200 s, several steps per decision; dry friction in
    the two bearings and quadratic air drag damp it, as forces. See ``envs/swing.py`` for every
    mass, length, speed and coefficient, and ``envs/SWING.md`` for the measured behaviour.

    Three ways to pump (``mode``):

    * ``rotational`` (seated): holding the rod, the robot leans back (it and the seat turn 33 deg
      about the hinge, at 110 deg/s) and kicks its lower legs out (90 deg at 230 deg/s), or sits
      upright with its legs down;
    * ``parametric`` (standing): the robot stands up, raising its hip 0.10 m (centre of mass
      0.079 m) in 0.52 s, or crouches;
    * ``combined``: both.

    The actuators move at finite speed, so a posture is reached some time after it is asked for.

    ## Action Space

    ``Discrete(2)`` for ``rotational`` (0 seated: upright, legs down; 1 extended: leaning back,
    legs out) and ``parametric`` (0 lowered: crouched; 1 raised: standing); ``Discrete(4)`` for
    ``combined``: ``action = rotational + 2 * parametric`` (0 seated+lowered, 1 extended+lowered,
    2 seated+raised, 3 extended+raised). The action holds until the next decision.

    ## Observation Space

    ``observation="box"``: ``Box(float32)`` of ``[angle, angular_velocity, *posture]``:

    * 0: the swing angle, the rod from the downward vertical, positive in front of the robot,
      rad, in [-pi, pi];
    * 1: its rate, rad/s, in [-20, 20];
    * 2 on: the actuator positions, from 0 (seated, lowered) to 1 (extended, raised): lean and
      knee for ``rotational``, lift for ``parametric``, lean, knee and lift for ``combined``.

    ``observation="discrete"``: the study's four states, ``Discrete(4)``: 0 positive angle and
    positive velocity, 1 positive and negative, 2 negative and negative, 3 negative and positive
    (seed 002, section 2.4.1: "sign of angle x sign of angular velocity"; it does not say
    where zero goes, here zero counts as positive). ``grid=(n_angle, n_velocity)`` gives a finer
    grid instead, ``Discrete(n_angle * n_velocity)``, state ``i_angle * n_velocity +
    i_velocity``, with equal bins over +-``grid_angle_deg`` and +-``grid_angle_deg`` times the
    small-oscillation frequency (values beyond fall in the outer bins).

    ## Rewards

    The change of the total mechanical energy (kinetic + gravitational, of swing and robot) over
    the decision step, in joules (seed 002, section 2.4.1). The return of an episode is thus the
    energy gained over it.

    ``reward="oscillation"`` rewards the change of the oscillation's energy instead: the total
    less the gravitational energy the swing would have hanging at rest in the current posture,
    ``M g d(posture)``. The seed's total counts the robot's own posture: kicking the legs out and
    leaning back raises its centre of mass by 0.27 J (standing up by 4.0 J), about what seated
    pumping puts into a swing in a minute (a 4-degree swing holds 0.33 J). So a learner is paid
    for holding a raised posture and, with discounting, prefers it to pumping: the kick's reward
    comes now, the sit-down's cost later. For a swing held in one posture the oscillation's
    energy is ``M g d (1 - cos(amplitude))``, so its return measures the amplitude gained.

    ## Starting State

    At rest, every actuator seated and lowered, the swing turned by ``initial_push_deg`` plus a
    uniform random ``+-initial_noise_deg`` (from the reset seed). Held still, the swing hangs
    straight, so 0 is rest. ``random_start=True`` (exploring starts, for training) turns it by a
    uniform random angle within ``+-RANDOM_START_DEG`` instead, so a learner meets swings of
    every size from the first episode; the evaluator always starts from the default.

    ## Episode End

    Truncated after ``episode_seconds`` of simulated time. Terminated if the swing passes
    ``max_angle_deg`` (default 90: beyond the horizontal a rope swing goes slack and the lab
    rig's rod would hit its frame, so going over the top ends the episode; ``info["over_the_top"]``
    says so). ``max_angle_deg=None`` lets the swing loop over the top.

    ## Arguments

    ``gymnasium.make("Swing-v0", mode="rotational", observation="box", decision_dt=0.05,
    episode_seconds=60.0, initial_push_deg=None, initial_noise_deg=0.05, damping=True,
    max_angle_deg=90.0, grid=None, grid_angle_deg=30.0, physics_dt=1/200, reward="energy",
    hold_until_change=False, random_start=False, render_mode=None)``

    * ``mode``: ``"rotational"``, ``"parametric"`` or ``"combined"``.
    * ``observation``: ``"box"`` or ``"discrete"``.
    * ``decision_dt``: seconds between decisions, a multiple of ``physics_dt``.
    * ``episode_seconds``: simulated length of an episode.
    * ``initial_push_deg``: starting angle; ``None`` is 0 for ``rotational`` (it should start
      itself) and 30 for ``parametric`` and ``combined`` (standing pumping does not).
    * ``initial_noise_deg``: half-width of the random start offset (a swing is never quite still).
    * ``damping``: ``True`` (bearing friction and air drag as in ``DEFAULT_DAMPING``), ``False``
      (none: energy is conserved), ``"low"`` (``LOW_FRICTION_DAMPING``: a rig on ball
      bearings), or a dict overriding some of ``DEFAULT_DAMPING``'s keys.
    * ``max_angle_deg``: angle that ends the episode, or ``None``.
    * ``grid``, ``grid_angle_deg``: a finer discrete observation (above).
    * ``reward``: ``"energy"`` (the seed's) or ``"oscillation"`` (above).
    * ``hold_until_change``: with a discrete observation, an action holds until the state
      changes (at most ``HOLD_LIMIT_S``), so one step is one visit of a state (an SMDP step)
      and its reward the energy change over it. Per-``decision_dt`` steps let e-greedy
      flip the posture a dozen times within one quarter swing of the study's four states,
      which hides what each state's action does.
    * ``random_start``: exploring starts (above, Starting State).
    * ``render_mode``: ``None`` or ``"rgb_array"`` (a drawing of swing and robot, numpy only).

    ## Info

    ``angle_deg``, ``amplitude_deg`` (the latest half swing: half the angle between the last two
    turning points), ``energy`` (J), ``time`` (s) and ``over_the_top``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        mode: str = "rotational",
        observation: str = "box",
        decision_dt: float = 0.05,
        episode_seconds: float = 60.0,
        initial_push_deg: float | None = None,
        initial_noise_deg: float = 0.05,
        damping: bool | str | dict[str, float] = True,
        max_angle_deg: float | None = 90.0,
        grid: tuple[int, int] | None = None,
        grid_angle_deg: float = 30.0,
        physics_dt: float = PHYSICS_DT,
        reward: str = "energy",
        hold_until_change: bool = False,
        random_start: bool = False,
        render_mode: str | None = None,
    ):
        # Types and ranges of every option first (envs/options.py): InputError, never a
        # TypeError or a silently truncated value from below.
        options = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        check_world_options("Swing-v0", options)
        check_substeps(decision_dt, physics_dt)
        if mode not in MODES:
            raise InputError(f"mode must be one of {MODES}, not {mode!r}")
        if observation not in ("box", "discrete"):
            raise InputError(f"observation must be 'box' or 'discrete', not {observation!r}")
        if hold_until_change and observation != "discrete":
            raise InputError("hold_until_change needs observation='discrete'")
        if reward not in REWARDS:
            raise InputError(f"reward must be one of {', '.join(REWARDS)}, not {reward!r}")
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        substeps = round(decision_dt / physics_dt)
        if substeps < 1 or abs(substeps * physics_dt - decision_dt) > 1e-9 * decision_dt:
            raise InputError(
                f"decision_dt ({decision_dt}) must be a positive multiple of physics_dt "
                f"({physics_dt})"
            )
        if episode_seconds <= 0:
            raise InputError(f"episode_seconds must be positive, not {episode_seconds}")
        if grid is not None and (len(grid) != 2 or min(grid) < 1):
            raise InputError(f"grid must be (n_angle, n_velocity) >= 1, not {grid!r}")
        damping_coefficients(damping)  # checks it now, not at the first reset
        self.mode = mode
        self.reward = reward
        self.hold_until_change = hold_until_change
        self.random_start = bool(random_start)
        # Decisions one held action may last: a quarter swing is 0.62 s; a swing stuck at rest
        # by dry friction never changes state.
        self._max_hold = max(1, round(HOLD_LIMIT_S / decision_dt)) if hold_until_change else 1
        self.observation = observation
        self.decision_dt = decision_dt
        self.physics_dt = physics_dt
        self.substeps = substeps
        self.episode_seconds = episode_seconds
        self.max_steps = max(1, round(episode_seconds / decision_dt))
        self.initial_push_deg = (
            DEFAULT_PUSH_DEG[mode] if initial_push_deg is None else float(initial_push_deg)
        )
        self.initial_noise_deg = initial_noise_deg
        self.damping = damping
        self.max_angle = None if max_angle_deg is None else math.radians(max_angle_deg)
        self.grid = None if grid is None else (int(grid[0]), int(grid[1]))
        self.grid_angle = math.radians(grid_angle_deg)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / decision_dt))}

        self.action_space = spaces.Discrete(4 if mode == "combined" else 2)
        self.action_names = ACTION_NAMES[mode]
        self.posture_names = POSTURE_NAMES[mode]
        if observation == "box":
            n = len(self.posture_names)
            low = np.array([-math.pi, -MAX_ANGULAR_VELOCITY] + [0.0] * n, dtype=np.float32)
            high = np.array([math.pi, MAX_ANGULAR_VELOCITY] + [1.0] * n, dtype=np.float32)
            self.observation_space = spaces.Box(low, high, dtype=np.float32)
        elif self.grid is None:
            self.observation_space = spaces.Discrete(4)
        else:
            self.observation_space = spaces.Discrete(self.grid[0] * self.grid[1])
        self._omega0 = small_oscillation_omega()
        # Per action: the actuator targets (lean, knee, lift).
        self._n_actions = int(self.action_space.n)
        self._action_targets = []
        for action in range(self._n_actions):
            if mode == "rotational":
                extended, raised = action, 0
            elif mode == "parametric":
                extended, raised = 0, action
            else:
                extended, raised = action % 2, action // 2
            self._action_targets.append(
                (LEAN_RANGE * extended, KNEE_RANGE * extended, LIFT_STROKE * raised)
            )
        self._posture_scales = [(name, POSTURE_RANGES[name]) for name in self.posture_names]
        # Where the rod's, seat's and lower legs' angles lie in SwingWorld.read_state().
        self._rod_angle = STATE_OFFSETS["rod"] + _ANGLE
        self._seat_angle = STATE_OFFSETS["seat"] + _ANGLE
        self._shank_angle = STATE_OFFSETS["shank"] + _ANGLE
        self.world: SwingWorld | None = None
        self._steps = 0
        self._energy = 0.0

    # --- state, for tests and controllers -------------------------------------------------------
    @property
    def angle(self) -> float:
        """Swing angle, rad."""
        return self._world.angle

    @property
    def angular_velocity(self) -> float:
        """Swing angular velocity, rad/s."""
        return self._world.angular_velocity

    def energy(self) -> float:
        """Total mechanical energy, J."""
        return self._world.energy()

    def posture(self) -> dict[str, float]:
        """Actuator positions: lean and knee in rad, lift in m."""
        w = self._world
        return {"lean": w.lean, "knee": w.knee, "lift": w.lift}

    def amplitude_deg(self) -> float:
        """The latest half swing's amplitude, deg (0 before two turning points)."""
        ex = self._world.extremes
        return math.degrees(abs(ex[-1][1] - ex[-2][1]) / 2) if len(ex) > 1 else 0.0

    @property
    def _world(self) -> SwingWorld:
        if self.world is None:
            raise RuntimeError("call reset() first")
        return self.world

    # --- Gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if self.random_start:
            start_deg = self.np_random.uniform(-1.0, 1.0) * RANDOM_START_DEG
        else:
            start_deg = (
                self.initial_push_deg + self.np_random.uniform(-1.0, 1.0) * self.initial_noise_deg
            )
        # A fresh space each episode: nothing (solver warm starts included) carries over, so a
        # seed gives the same trajectory bit for bit.
        self.world = SwingWorld(
            angle=math.radians(start_deg),
            damping=self.damping,
            physics_dt=self.physics_dt,
        )
        self._steps = 0
        state = self.world.read_state()
        self._energy = self.world.energy(state)
        self._rewarded = self._rewarded_energy(state)
        self._obs = self._observe(state)
        return self._obs, self._info(False, state)

    def step(self, action):
        world = self._world
        try:
            action = int(action)
        except (TypeError, ValueError):
            raise ValueError(f"invalid action {action!r} for {self.action_space}") from None
        if not 0 <= action < self._n_actions:
            raise ValueError(f"invalid action {action!r} for {self.action_space}")
        world.set_targets(*self._action_targets[action])
        held = 0
        advance_read, substeps, max_angle = world.advance_read, self.substeps, self.max_angle
        while True:
            # One read of every body serves the energy, the observation and the info.
            state, energy = advance_read(substeps)
            self._steps += 1
            held += 1
            over = max_angle is not None and abs(state[self._rod_angle]) > max_angle
            truncated = not over and self._steps >= self.max_steps
            obs = self._observe(state)
            # hold_until_change: the next decision comes when the discrete state changes.
            if over or truncated or held >= self._max_hold or obs != self._obs:
                break
        self._obs = obs
        self._energy = energy
        rewarded = self._rewarded_energy(state)
        reward = rewarded - self._rewarded
        self._rewarded = rewarded
        return obs, reward, over, truncated, self._info(over, state)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return render_rgb(self._world)

    # --- helpers --------------------------------------------------------------------------------
    def _observe(self, state: list[float] | None = None):
        world = self._world
        if state is None:
            state = world.read_state()
        rod = self._rod_angle
        # Keep the angle in [-pi, pi) when the swing may loop over the top.
        angle = (state[rod] + math.pi) % (2 * math.pi) - math.pi
        w = state[rod + _W]
        if self.observation == "discrete":
            if self.grid is None:
                return discrete_state(angle, w)
            n_angle, n_velocity = self.grid
            i = _bin(angle, self.grid_angle, n_angle)
            j = _bin(w, self.grid_angle * self._omega0, n_velocity)
            return i * n_velocity + j
        # Clipped with comparisons: the same floats as min/max, at a third of the cost (this runs
        # once per decision).
        top = MAX_ANGULAR_VELOCITY
        values = [angle, top if w > top else (-top if w < -top else w)]
        seat, shank = self._seat_angle, self._shank_angle
        for name, scale in self._posture_scales:
            if name == "lean":  # as SwingWorld.lean and .knee, from the state just read
                value = (state[seat] - state[rod]) / scale
            elif name == "knee":
                value = (state[shank] - state[seat]) / scale
            else:
                value = world.lift / scale
            values.append(0.0 if value < 0.0 else (1.0 if value > 1.0 else value))
        return np.array(values, dtype=np.float32)

    def _rewarded_energy(self, state: list[float]) -> float:
        """The energy whose change is the reward: the total (seed 002), or the oscillation's,
        the total less what the swing would have hanging at rest in the current posture."""
        if self.reward == "energy":
            return self._energy
        rod, seat, shank = self._rod_angle, self._seat_angle, self._shank_angle
        lean, knee = state[seat] - state[rod], state[shank] - state[seat]
        return self._energy - resting_energy(lean, knee, self._world.lift)

    def _info(self, over: bool, state: list[float]) -> dict[str, Any]:
        world = self._world
        ex = world.extremes  # as amplitude_deg(), inline: this runs once per decision
        return {
            "angle_deg": math.degrees(state[self._rod_angle]),
            "amplitude_deg": math.degrees(abs(ex[-1][1] - ex[-2][1]) / 2) if len(ex) > 1 else 0.0,
            "energy": self._energy,
            "time": world.time,
            "over_the_top": over,
        }


def _bin(value: float, half_range: float, n: int) -> int:
    """Index of ``value`` among ``n`` equal bins over [-half_range, half_range], clipped."""
    i = int((value + half_range) / (2 * half_range) * n)
    return min(max(i, 0), n - 1)


def render_rgb(world: SwingWorld, size: int = 400) -> np.ndarray:
    """A drawing of the swing and robot, ``(size, size, 3)`` uint8, with numpy only."""
    image = np.full((size, size, 3), 255, dtype=np.uint8)
    # The view: 4.4 m wide around the pivot, which sits near the top.
    scale = size / 4.4
    origin = (size / 2, size * 0.12)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)

    def pixel(point) -> tuple[float, float]:
        return origin[0] + point[0] * scale, origin[1] - point[1] * scale

    def segment(a, b, width_m: float, colour: tuple[int, int, int]) -> None:
        (ax, ay), (bx, by) = pixel(a), pixel(b)
        dx, dy = bx - ax, by - ay
        length2 = dx * dx + dy * dy or 1.0
        t = np.clip(((xx - ax) * dx + (yy - ay) * dy) / length2, 0.0, 1.0)
        d2 = (xx - ax - t * dx) ** 2 + (yy - ay - t * dy) ** 2
        image[d2 <= max(1.0, width_m * scale / 2) ** 2] = colour

    def at(name: str, local: tuple[float, float]):
        return tuple(world.bodies[name].local_to_world(local))

    hinge = at("rod", (0.0, -SWING_LENGTH / 2))
    segment((0.0, 0.0), hinge, 0.03, (90, 90, 90))
    plank = (at("seat", (-SEAT_WIDTH / 2, 0.0)), at("seat", (SEAT_WIDTH / 2, 0.0)))
    segment(*plank, 0.04, (150, 100, 50))
    half = TORSO_HEIGHT / 2
    segment(at("torso", (0.0, -half)), at("torso", (0.0, half)), TORSO_DEPTH, (40, 90, 200))
    segment(
        at("thigh", (-THIGH_LENGTH / 2, 0.0)),
        at("thigh", (THIGH_LENGTH / 2, 0.0)),
        THIGH_THICKNESS,
        (40, 160, 90),
    )
    half = LOWER_LEG_LENGTH / 2
    segment(at("shank", (0.0, half)), at("shank", (0.0, -half)), LEG_THICKNESS, (40, 160, 90))
    segment((0.0, 0.0), (0.0, 0.0), 0.06, (0, 0, 0))
    return image
