"""The world options (`--hp env.KEY=VALUE`, presets' `env_kwargs`) of each world, with their
types and ranges, checked before a world is built (`envs.make`, and the worlds' constructors
for callers in Python).

A wrong type is an `InputError` naming the option (`--hp env.random_start=abc: must be true
or false`), not a TypeError from deep in a constructor; a bool is not a number, a float not an
int (`max_episode_steps=2.5`), a string not a bool; numbers are finite; `max_episode_steps` 0
is refused rather than read as "the default" (that is null, or leaving it out).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from envs.validate import Rule, check, is_int, is_number, shown
from safeio.errors import InputError, did_you_mean

MAX_EPISODE_STEPS = 2**31 - 1
MAX_GRID_STATES = 1 << 20  # the swing's `grid`: as many states as the largest maze has cells
MAX_SUBSTEPS = 10_000  # physics steps per swing decision (decision_dt / physics_dt)

# The swing's robot-model options, named here so the swing's options are checked without
# importing the swing. envs/swing/robot.py keeps the same tuple (importing this module from
# there would close a circle: this one imports it to check the values); a test checks they agree.
SWING_SCALE_OPTIONS = ("mass_scale", "rod_length_scale", "geometry_scale", "damping_scale")
SWING_ROBOT_OPTIONS = (
    "robot",
    "action_delay_s",
    "delay_jitter_s",
    "delay_jitter",
    "angle_noise_deg",
    "rate_noise_deg_s",
    *SWING_SCALE_OPTIONS,
    "self_start_s",
)
FLAG = Rule("bool")
NUMBER = Rule("number")
STEP_CAP = Rule("int", 1, MAX_EPISODE_STEPS, optional=True)  # null: the world's default

GRID_OPTIONS = {
    "random_start": FLAG,
    "goal_reward": NUMBER,
    "max_episode_steps": STEP_CAP,
    "render_mode": Rule("str", choices=("ansi", "rgb_array"), optional=True),
}
WORLD_OPTIONS: dict[str, dict[str, Rule]] = {
    "Maze-v0": {
        "maze": Rule("str"),
        "step_reward": Rule("number", optional=True),  # null: -0.1 / cells (gym-maze's)
        **GRID_OPTIONS,
    },
    "CompoundMaze-v0": {
        "layout": Rule("str"),
        "wall_following": FLAG,
        **GRID_OPTIONS,
    },
    "Mazes-v0": {
        "mazes": Rule("str"),
        "train_seeds": Rule("any", optional=True),  # N or [lo, hi]: envs/maze_family.py
        "test_seeds": Rule("any", optional=True),
        "placement": Rule("str", choices=("random", "corners")),
        "min_train_size": Rule("int", 2, 255, optional=True),
        "final_min_train_size": Rule("int", 2, 255, optional=True),
        "curriculum_episodes": Rule("int", 0, MAX_EPISODE_STEPS),
        "max_train_size": Rule("int", 2, 255, optional=True),
        "view": Rule("int", 1, 255, optional=True),
        "step_reward": Rule("number", optional=True),
        "goal_reward": NUMBER,
        "max_episode_steps": STEP_CAP,
        "render_mode": Rule("str", choices=("ansi", "rgb_array"), optional=True),
    },
    "Swing-v0": {
        "mode": Rule("str", choices=("rotational", "parametric", "combined")),
        "observation": Rule("str", choices=("box", "discrete", "phase", "harmonics")),
        "phase_bins": Rule("int", 2, 3600),
        "decision_dt": Rule("number", 0.0, 10.0, low_open=True),
        "episode_seconds": Rule("number", 0.0, 86400.0, low_open=True),
        "initial_push_deg": Rule("number", -180.0, 180.0, optional=True),
        "initial_noise_deg": Rule("number", 0.0, 180.0),
        "damping": Rule("any"),  # true, false, a preset's name or a mapping: `check_damping`
        "max_angle_deg": Rule("number", 0.0, 180.0, low_open=True, optional=True),
        "grid": Rule("any"),  # null or [n_angle, n_velocity]: `check_grid`
        "grid_angle_deg": Rule("number", 0.0, 180.0, low_open=True),
        "physics_dt": Rule("number", 0.0, 0.1, low_open=True),
        "reward": Rule("str", choices=("energy", "oscillation", "pendulum")),
        "hold_until_change": FLAG,
        "random_start": FLAG,
        "random_start_deg": Rule("number", 0.0, 180.0),
        "random_start_min_deg": Rule("number", 0.0, 180.0),
        "eval_seconds": Rule("number", 0.0, 86400.0, low_open=True),
        "render_mode": Rule("str", choices=("rgb_array",), optional=True),
        # The robot model: checked by envs/swing/robot.py's robot_settings (ranges, profiles
        # with a "did you mean"), which SwingEnv calls before it builds anything.
        **{name: Rule("any", optional=True) for name in SWING_ROBOT_OPTIONS},
        "in_flight": Rule("str", choices=("none", "predicted", "history")),
    },
}


def check_world_options(env_id: str, options: Mapping[str, Any], prefix: str = "") -> None:
    """Each option of `options` by its rule for the world `env_id` (a registered id); unknown
    options are refused, naming the known ones. `prefix` goes before each option's name in
    messages (`--hp env.` on the command line)."""
    rules = WORLD_OPTIONS.get(env_id)
    if rules is None:
        return
    for key, value in options.items():
        if not isinstance(key, str) or key not in rules:
            raise InputError(
                f"{prefix}{shown(key)}: bad environment option, not one of {env_id}'s"
                f"{did_you_mean(key, rules)} (known: {', '.join(rules)})"
            )
        check(f"{prefix}{key}", value, rules[key])
    if env_id == "Swing-v0":
        if "damping" in options:
            check_damping(options["damping"], prefix)
        if "grid" in options:
            check_grid(options["grid"], prefix)
        robot = {k: options[k] for k in SWING_ROBOT_OPTIONS if k in options}
        if robot:  # imported only then: envs.swing brings pymunk
            from envs.swing.robot import robot_settings

            robot_settings(robot, prefix)


# The swing's damping coefficients and presets (the keys of envs/swing/params.py's
# DEFAULT_DAMPING and DAMPING_PRESETS; a test checks they agree): named here so the swing's
# options are checked without importing the swing.
DAMPING_KEYS = ("pivot_friction", "hinge_friction", "rod_drag_width", "robot_drag_area")
DAMPING_PRESET_NAMES = ("default", "plain", "low")


def check_damping(value: Any, prefix: str = "") -> None:
    """true, false, a preset's name (`DAMPING_PRESET_NAMES`) or a mapping of some of the
    swing's damping coefficients (`DAMPING_KEYS`), each a finite number >= 0."""
    where = f"{prefix}damping"
    if isinstance(value, bool):
        return
    if isinstance(value, str):
        if value not in DAMPING_PRESET_NAMES:
            raise InputError(
                f"{where}={shown(value)}: must be true, false, one of "
                f"{', '.join(DAMPING_PRESET_NAMES)} or a mapping of damping coefficients"
            )
        return
    if not isinstance(value, Mapping):
        raise InputError(
            f"{where}={shown(value)}: must be true, false, a preset's name or a mapping of "
            "damping coefficients"
        )
    for key, coefficient in value.items():
        if key not in DAMPING_KEYS:
            raise InputError(
                f"{where}: unknown coefficient {shown(key)} (known: {', '.join(DAMPING_KEYS)})"
            )
        check(f"{where}.{key}", coefficient, Rule("number", 0.0))


def check_grid(value: Any, prefix: str = "") -> None:
    """null, or [n_angle, n_velocity]: two integers >= 1, at most MAX_GRID_STATES states."""
    if value is None:
        return
    ok = (
        isinstance(value, list | tuple)
        and len(value) == 2
        and all(is_int(n) and n >= 1 for n in value)
        and value[0] * value[1] <= MAX_GRID_STATES
    )
    if not ok:
        raise InputError(
            f"{prefix}grid={shown(value)}: must be [n_angle, n_velocity], two integers >= 1 "
            f"(at most {MAX_GRID_STATES} states in all), or null"
        )


def check_substeps(decision_dt: Any, physics_dt: Any) -> None:
    """At most MAX_SUBSTEPS physics steps per decision (a tiny physics_dt would take hours)."""
    if is_number(decision_dt) and is_number(physics_dt) and physics_dt > 0:
        ratio = decision_dt / physics_dt
        if math.isfinite(ratio) and ratio > MAX_SUBSTEPS:
            raise InputError(
                f"decision_dt ({decision_dt}) / physics_dt ({physics_dt}): at most "
                f"{MAX_SUBSTEPS} physics steps per decision"
            )
