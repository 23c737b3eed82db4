"""The swing world: pymunk bodies and joints, the actuators as servos, damping as forces, the
physics loop and the swing's turning points, without the Gymnasium API (``envs.swing.env``).
"""

from __future__ import annotations

import math
from typing import Any

import pymunk

from envs.swing.chipmunk import _STRIDE, _VX, _VY, _W, _Y, _Chipmunk
from envs.swing.geometry import BODY_INERTIA, NOMINAL, BodyScales, _rotate, body_inertia, layout
from envs.swing.params import (
    AIR_DENSITY,
    GRAVITY,
    KNEE_SPEED,
    LEAN_SPEED,
    LIFT_FRACTIONS,
    LIFT_SPEED,
    PHYSICS_DT,
    ROBOT_DRAG_COEFFICIENT,
    ROD_DRAG_COEFFICIENT,
    SERVO_TIME_CONSTANT,
    SWING_LENGTH,
    TURNING_HYSTERESIS,
    damping_coefficients,
)
from safeio.atomic import signals_held

# Where each body's record starts in SwingWorld.read_state()'s list (bodies in this order).
STATE_OFFSETS = {name: _STRIDE * i for i, name in enumerate(BODY_INERTIA)}


# Chipmunk's default 10 solver iterations hold the model's energy to 0.0005 J in 60 s (damping
# off, the robot still) for every mass scale up to 1.1, but not above: mass x1.2 gains 0.03 J,
# with the rod x1.2 and geometry x0.8 it loses 9 J, and x3 gains hundreds. 20 iterations hold it
# to 0.0005 J from x0.2 to x5 and 0.0014 J at x10 (tests/test_swing_robot.py, envs/ROBOT.md).
# Bodies up to x1.1 (the model, and the nao profile's draws) keep the default, bit for bit.
HEAVY_BODY_ABOVE = 1.1
HEAVY_SOLVER_ITERATIONS = 20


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


class SwingWorld:
    """The physics alone: bodies, joints, actuators and damping, without the Gymnasium API.

    ``SwingEnv`` builds one per episode. ``set_targets`` sends the actuators towards a posture;
    ``advance(n)`` runs ``n`` physics steps. Bodies (``bodies[name]``): ``rod`` (pivot to
    hinge), ``seat`` (the plank on the hinge) and the robot's ``torso`` (upper body), ``thigh``
    (upper legs) and ``shank`` (lower legs). Held in a posture, the swing is one rigid compound
    pendulum.

    ``damping``: True for ``DEFAULT_DAMPING``, False for none, or a dict overriding some of its
    keys (bearing friction torques in N m, the rods' total width and the robot's drag area).
    ``scales`` and ``damping_scale``: a body unlike the model (``geometry.BodyScales``) and
    every damping coefficient times a factor (issue 35's model error, ``envs.swing.robot``);
    the defaults are the model, bit for bit.

    The physics loop runs compiled (``envs.swing.loop``), on the bodies' C structs once their
    fields are checked (``_Chipmunk``). Flags on the class pick the slower paths, which give the
    same numbers bit for bit: ``compiled_loop = False`` the Python loop over Chipmunk's C
    functions, ``struct_access = False`` that loop without the struct views, ``direct_chipmunk =
    False`` that loop on pymunk's public API (the reference).

    A copy (``copy.deepcopy``, pickle) binds its own space afresh; made mid-episode it continues
    close to the original, not bit for bit (pymunk does not copy the solver's warm start;
    ``envs/SWING.md``). A fresh world is exact.
    """

    direct_chipmunk = True
    struct_access = True
    compiled_loop = True

    def __init__(
        self,
        angle: float = 0.0,
        damping: bool | str | dict[str, float] = True,
        physics_dt: float = PHYSICS_DT,
        scales: BodyScales = NOMINAL,
        damping_scale: float = 1.0,
    ):
        coefficients = damping_coefficients(damping)
        if damping_scale != 1.0:
            coefficients = {key: value * damping_scale for key, value in coefficients.items()}
        self.damping = coefficients
        self.scales = scales = BodyScales(*scales)
        self.rod_length = SWING_LENGTH * scales.rod_length
        self.dt = physics_dt
        self.steps = 0
        space = pymunk.Space()
        space.gravity = (0.0, -GRAVITY)
        if scales.mass > HEAVY_BODY_ABOVE:
            space.iterations = HEAVY_SOLVER_ITERATIONS
        self.space = space

        # Build hanging straight down with every actuator at zero, then turn the whole swing
        # about the pivot to the starting angle (all bodies at rest).
        places = layout(scales=scales)
        inertia = BODY_INERTIA if scales == NOMINAL else body_inertia(scales)
        self.bodies: dict[str, pymunk.Body] = {}
        for name, (mass, moment) in inertia.items():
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
            * self.rod_length**4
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
        self._rod, self._seat, self._torso, self._shank = (
            handles[name] for name in ("rod", "seat", "torso", "shank")
        )
        self._loop = None
        compiled = _compiled_loop_module() if cp.compiled else None
        if compiled is not None:
            self._loop = compiled.Loop(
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

    # C pointers do not pickle: a copy binds its own space afresh (see the class docstring).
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

        The kinetic part takes, per body, the product of its velocities before and after the
        latest step, leapfrog style (``envs/SWING.md``, Numerics): steady to 0.05 %, where
        either velocity alone ripples by 0.6 %. ``state``: ``read_state()``'s list, if the
        caller has just read it.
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
            run = self._run_compiled if self._loop is not None else self._run_python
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
        """``_run_python`` compiled (``envs.swing.loop.run_steps``): the same numbers, bit for
        bit."""
        self._last_w, self._previous_velocities, candidates = self._loop(first, last, self._last_w)
        if candidates:
            self._candidates += candidates

    def _run_python(self, first: int, last: int) -> None:
        """Physics steps number ``first`` to ``last`` (counted from 1), and the velocities before
        the last step (for ``energy``): the reference loop, which the compiled one follows
        statement for statement. Every read and write is a ``_Chipmunk`` call (Chipmunk's C
        function, or pymunk's public API with ``direct_chipmunk = False``)."""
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
                # Chipmunk clears forces after each step, so they are set anew every step.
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
    """``envs.swing.loop``, imported on first use (numba takes a few tenths of a second to
    import), or None where numba will not load: then the Python loop runs, with the same
    numbers. Ctrl-C is held while it compiles (``envs/jit.py`` says why)."""
    try:
        with signals_held():
            import envs.swing.loop as loop
    except Exception:  # noqa: BLE001 - a broken numba install must not break the swing
        return None
    return loop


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
