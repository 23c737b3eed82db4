"""The one protocol every learner follows, so `train.py` and `evaluate.py` treat them alike.

A learner is built from (env, hyperparameters, seed), learns within a `Budget` while reporting
episodes to a `TrainingMonitor` (which evaluates, logs and checkpoints), gives its greedy
`policy()`, and saves itself to / loads itself from a run directory.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium as gym
import numpy as np

from envs.errors import InputError

if TYPE_CHECKING:
    from agents.monitor import TrainingMonitor

Policy = Any  # observation(s) -> action(s); batched: an array in, an array out


@dataclass
class Budget:
    """How long to learn: whichever of `episodes` and `timesteps` is reached first."""

    episodes: int | None = None
    timesteps: int | None = None

    def exhausted(self, episodes: int, timesteps: int) -> bool:
        return (self.episodes is not None and episodes >= self.episodes) or (
            self.timesteps is not None and timesteps >= self.timesteps
        )


def check_finite(hyperparams: dict[str, Any]) -> None:
    """NaN and infinities are no one's hyperparameter: refuse them up front (nested lists and
    mappings included) rather than let them poison a table or a network mid-run."""

    def walk(key: str, value: Any) -> None:
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"--hp {key}={value}: must be a finite number")
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{key}.{k}", v)
        elif isinstance(value, list | tuple):
            for v in value:
                walk(key, v)

    for key, value in hyperparams.items():
        walk(key, value)


class Learner(ABC):
    """Base class of all learners (SB3-style: small overridable hooks, type hints).

    Subclasses set `algo` (the `--algo` name) and `default_hyperparams` (every key they accept;
    `check_hyperparams` rejects any other).
    """

    algo: ClassVar[str]
    default_hyperparams: ClassVar[dict[str, Any]] = {}

    def __init__(self, env: gym.Env, hyperparams: dict[str, Any], seed: int):
        self.env = env
        self.hp = {**self.default_hyperparams, **hyperparams}
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    @classmethod
    def check_hyperparams(cls, hyperparams: dict[str, Any]) -> None:
        check_finite(hyperparams)
        unknown = sorted(set(hyperparams) - set(cls.default_hyperparams))
        if unknown:
            known = ", ".join(sorted(cls.default_hyperparams)) or "none"
            raise InputError(
                f"--hp {unknown[0]}: unknown hyperparameter for --algo {cls.algo} (known: {known})"
            )

    @abstractmethod
    def learn(self, budget: Budget, monitor: TrainingMonitor) -> None:
        """Learn until the budget is spent or the monitor says stop."""

    @abstractmethod
    def policy(self) -> Policy:
        """The greedy (deterministic) policy: observation(s) -> action(s)."""

    @abstractmethod
    def save(self, run_dir: Path) -> None:
        """Write the model into the run directory (atomically)."""

    @abstractmethod
    def load(self, run_dir: Path) -> None:
        """Restore the model written by `save`; raise InputError if it is missing or corrupt."""

    def save_best(self, run_dir: Path) -> None:  # noqa: B027 - a hook, optional to override
        """Write the model as the run's best evaluated one (`best_*` files), atomically. The
        monitor calls it when an evaluation beats every earlier one; by default nothing."""

    def load_best(self, run_dir: Path) -> None:
        """Restore the model written by `save_best` (`evaluate.py --best`)."""
        raise InputError(f"{run_dir}: --algo {self.algo} keeps no best model")
