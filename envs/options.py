"""The world options (`--hp env.KEY=VALUE`, presets' `env_kwargs`) of each world, checked by
the types and ranges its record in envs/kinds.py declares, before a world is built
(`envs.make`, and the worlds' constructors for callers in Python).

A wrong type is an `InputError` naming the option (`--hp env.random_start=abc: must be true
or false`), not a TypeError from deep in a constructor; a bool is not a number, a float not an
int (`max_episode_steps=2.5`), a string not a bool; numbers are finite; `max_episode_steps` 0
is refused rather than read as "the default" (that is null, or leaving it out).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Mapping
from typing import Any

from envs.kinds import KIND_OF_ID, ROBOT_OPTIONS, WORLD_OPTIONS
from safeio.errors import InputError, did_you_mean
from safeio.validate import Rule, check, is_int, is_number, shown

MAX_GRID_STATES = 1 << 20  # the swing's `grid`: as many states as the largest maze has cells
MAX_SUBSTEPS = 10_000  # physics steps per swing decision (decision_dt / physics_dt)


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
    extra = KIND_OF_ID[env_id].options_check_entry_point
    if extra:  # the kind's own checks, named by its record (envs/kinds.py)
        module, _, name = extra.partition(":")
        getattr(importlib.import_module(module), name)(options, prefix)


def check_swing_options(options: Mapping[str, Any], prefix: str = "") -> None:
    """The swing's checks beyond its options' rules: damping, grid and the robot model."""
    if "damping" in options:
        check_damping(options["damping"], prefix)
    if "grid" in options:
        check_grid(options["grid"], prefix)
    robot = {k: options[k] for k in ROBOT_OPTIONS if k in options}
    if robot:  # imported only then: envs.swing brings pymunk
        from envs.swing.robot import robot_settings

        robot_settings(robot, prefix)


# The swing's damping coefficients and presets: a twin of the keys of envs/swing/params.py's
# DEFAULT_DAMPING and DAMPING_PRESETS, which are the reference (each value with its source);
# named here so the swing's options are checked without importing the swing (pymunk), and
# tests/test_structure.py checks they agree.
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
