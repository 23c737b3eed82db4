"""Schedules of a value over episodes (exploration rate, temperature): constant, linear,
exponential. Built from the settings `<name>`, `<name>_schedule`, `<name>_end`, `<name>_decay`
of a learner's `Args` so every learner and exploration rule reads them the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from safeio.errors import InputError
from safeio.validate import shown

Schedule = Callable[[int], float]  # episode index (0-based) -> value

KINDS = ("constant", "linear", "exponential")


def make_schedule(kind: str, start: float, end: float, decay: float) -> Schedule:
    """`linear`: from start to end over `decay` episodes, then end.
    `exponential`: start * decay**episode, never below end (seed 002 decays e at a constant
    rate per episode this way)."""
    if kind == "constant":
        return lambda episode: start
    if kind == "linear":
        if decay <= 0:
            raise InputError(f"linear schedule needs decay > 0 episodes, got {decay}")
        return lambda episode: end if episode >= decay else start + (end - start) * episode / decay
    if kind == "exponential":
        if not 0.0 < decay <= 1.0:
            raise InputError(f"exponential schedule needs 0 < decay <= 1, got {decay}")
        return lambda episode: max(end, start * decay**episode)
    raise InputError(f"schedule '{kind}': expected one of {', '.join(KINDS)}")


def schedule_from(args: Any, name: str) -> Schedule:
    """The schedule of the settings `<name>`, `<name>_schedule`, `<name>_end`, `<name>_decay`."""
    return make_schedule(
        getattr(args, f"{name}_schedule"),
        getattr(args, name),
        getattr(args, f"{name}_end"),
        getattr(args, f"{name}_decay"),
    )


def checked_decay(args: Any, name: str) -> None:
    """InputError naming `<name>_decay` if it does not suit `<name>_schedule` (an `Args.check`)."""
    try:
        schedule_from(args, name)
    except InputError as exc:
        decay = getattr(args, f"{name}_decay")
        raise InputError(f"--hp {name}_decay={shown(decay)}: {exc}") from None
