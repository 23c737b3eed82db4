"""Schedules of a value over episodes (exploration rate, temperature) or, for PPO's entropy
coefficient, over env steps: constant, linear, exponential. Built from the settings `<name>`,
`<name>_schedule`, `<name>_end`, `<name>_decay` of a learner's `Args` so every learner and
exploration rule reads them the same way.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from safeio.errors import InputError
from safeio.validate import shown

Schedule = Callable[[int], float]  # episode index (0-based; PPO's ent_coef: env steps) -> value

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


class EntropySchedule:
    """A mixin for SB3's PPO: `ent_coef` read from `ent_coef_at` (env steps so far ->
    coefficient) before each update; None (the default) leaves SB3's fixed coefficient. A
    function of the step count only, so a resumed run sets what the uninterrupted one set."""

    ent_coef_at: Schedule | None = None

    def train(self) -> None:
        if self.ent_coef_at is not None:
            self.ent_coef = self.ent_coef_at(self.num_timesteps)
        super().train()  # type: ignore[misc]

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "ent_coef_at"]  # type: ignore[misc]
