"""The NAO swing (``Swing-v0``, issue 6): a NAO-sized robot pumping a hinged swing, in pymunk.

The package's rooms, each importing only rooms above it:

* ``params``: the physical constants, the modes and the damping presets;
* ``geometry``: where the bodies sit for a posture, and the rigid swing's resting angle, resting
  energy and small-oscillation frequency;
* ``chipmunk``: Chipmunk's C functions and C structs through pymunk's cffi binding;
* ``loop``: the physics loop compiled with numba (``world`` imports it on first use);
* ``world``: ``SwingWorld``, the bodies, joints, actuators and damping, the physics loop in
  Python (the reference the compiled one follows) and the turning points;
* ``render``: ``render_rgb``, the picture of a world;
* ``robot``: the robot model (commands applied late, sensor noise, model error, profiles);
* ``observing``: ``SwingEnv``'s observations (the spaces, what it reads from the state; the
  states and features by the rules of ``swingmaze_controller/swing.py``);
* ``env``: ``SwingEnv``, the Gymnasium env;
* ``control``: the reference controllers and the evaluation of swing policies against them;
* ``animation``: GIFs of episodes (Pillow; import it as ``envs.swing.animation``).

The names below are re-exported, so ``from envs.swing import SwingEnv, SwingWorld, MODES``
works; ``loop`` and ``animation`` are not imported here (numba, Pillow). ``envs/SWING.md`` has
the physics notes and the measurements.
"""

from __future__ import annotations

from envs.kinds import ROBOT_OPTIONS
from envs.swing.control import (
    AMPLITUDE_WINDOW_S,
    PARAMETRIC_LEAD_S,
    REFERENCE_POLICIES,
    ROTATIONAL_LEAD_S,
    START_AMPLITUDE,
    ReferenceController,
    combined_policy,
    delay_aware_policy,
    evaluate_swing_policy,
    judged_kwargs,
    parametric_policy,
    reference_amplitude,
    rollout,
    rotational_policy,
    settled_amplitude_deg,
)
from envs.swing.env import (
    DEFAULT_PUSH_DEG,
    EVAL_SECONDS,
    HOLD_LIMIT_S,
    RANDOM_START_DEG,
    REWARDS,
    SwingEnv,
)
from envs.swing.geometry import (
    BODY_INERTIA,
    equilibrium_angle,
    layout,
    resting_energy,
    small_oscillation_omega,
)
from envs.swing.observing import DISCRETE_STATES, MAX_ANGULAR_VELOCITY
from envs.swing.params import (
    ACTION_NAMES,
    AIR_DENSITY,
    BEARING_FRICTION,
    BEARING_RADIUS,
    DAMPING_PRESETS,
    DEFAULT_DAMPING,
    GRAVITY,
    HINGE_FRICTION_TORQUE,
    HIP_HEIGHT,
    HIP_X,
    KNEE_RANGE,
    KNEE_SPEED,
    LEAN_RANGE,
    LEAN_SPEED,
    LEG_THICKNESS,
    LIFT_FRACTIONS,
    LIFT_SPEED,
    LIFT_STROKE,
    LOW_FRICTION_DAMPING,
    LOWER_LEG_LENGTH,
    LOWER_LEG_MASS,
    MODES,
    PHYSICS_DT,
    PIVOT_FRICTION_TORQUE,
    PLAIN_BUSHING_DAMPING,
    POSTURE_NAMES,
    POSTURE_RANGES,
    ROBOT_DRAG_AREA,
    ROBOT_DRAG_COEFFICIENT,
    ROBOT_MASS,
    ROD_DRAG_COEFFICIENT,
    ROD_DRAG_WIDTH,
    ROD_MASS,
    SEAT_MASS,
    SEAT_WIDTH,
    SERVO_TIME_CONSTANT,
    SWING_LENGTH,
    SWING_MASS,
    THIGH_LENGTH,
    THIGH_THICKNESS,
    TORSO_COM_HEIGHT,
    TORSO_DEPTH,
    TORSO_HEIGHT,
    TURNING_HYSTERESIS,
    UPPER_BODY_MASS,
    UPPER_LEG_MASS,
    damping_coefficients,
)
from envs.swing.render import render_rgb
from envs.swing.robot import (
    NAO_PROFILE,
    ROBOT_PROFILES,
    RobotSettings,
    robot_settings,
)
from envs.swing.world import STATE_OFFSETS, SwingWorld, passive, servo
from swingmaze_controller.swing import discrete_state, phase_harmonics, phase_state

__all__ = [
    # params
    "ACTION_NAMES",
    "AIR_DENSITY",
    "BEARING_FRICTION",
    "BEARING_RADIUS",
    "DAMPING_PRESETS",
    "DEFAULT_DAMPING",
    "GRAVITY",
    "HINGE_FRICTION_TORQUE",
    "HIP_HEIGHT",
    "HIP_X",
    "KNEE_RANGE",
    "KNEE_SPEED",
    "LEAN_RANGE",
    "LEAN_SPEED",
    "LEG_THICKNESS",
    "LIFT_FRACTIONS",
    "LIFT_SPEED",
    "LIFT_STROKE",
    "LOW_FRICTION_DAMPING",
    "PLAIN_BUSHING_DAMPING",
    "LOWER_LEG_LENGTH",
    "LOWER_LEG_MASS",
    "MODES",
    "PHYSICS_DT",
    "PIVOT_FRICTION_TORQUE",
    "POSTURE_NAMES",
    "POSTURE_RANGES",
    "ROBOT_DRAG_AREA",
    "ROBOT_DRAG_COEFFICIENT",
    "ROBOT_MASS",
    "ROD_DRAG_COEFFICIENT",
    "ROD_DRAG_WIDTH",
    "ROD_MASS",
    "SEAT_MASS",
    "SEAT_WIDTH",
    "SERVO_TIME_CONSTANT",
    "SWING_LENGTH",
    "SWING_MASS",
    "THIGH_LENGTH",
    "THIGH_THICKNESS",
    "TORSO_COM_HEIGHT",
    "TORSO_DEPTH",
    "TORSO_HEIGHT",
    "TURNING_HYSTERESIS",
    "UPPER_BODY_MASS",
    "UPPER_LEG_MASS",
    "damping_coefficients",
    # geometry
    "BODY_INERTIA",
    "equilibrium_angle",
    "layout",
    "resting_energy",
    "small_oscillation_omega",
    # world
    "STATE_OFFSETS",
    "SwingWorld",
    "passive",
    "servo",
    # render
    "render_rgb",
    # robot
    "NAO_PROFILE",
    "ROBOT_OPTIONS",
    "ROBOT_PROFILES",
    "RobotSettings",
    "robot_settings",
    # env
    "DEFAULT_PUSH_DEG",
    "DISCRETE_STATES",
    "EVAL_SECONDS",
    "HOLD_LIMIT_S",
    "MAX_ANGULAR_VELOCITY",
    "RANDOM_START_DEG",
    "REWARDS",
    "SwingEnv",
    "discrete_state",
    "phase_harmonics",
    "phase_state",
    # control
    "AMPLITUDE_WINDOW_S",
    "PARAMETRIC_LEAD_S",
    "REFERENCE_POLICIES",
    "ROTATIONAL_LEAD_S",
    "START_AMPLITUDE",
    "ReferenceController",
    "combined_policy",
    "delay_aware_policy",
    "evaluate_swing_policy",
    "judged_kwargs",
    "parametric_policy",
    "reference_amplitude",
    "rollout",
    "rotational_policy",
    "settled_amplitude_deg",
]
