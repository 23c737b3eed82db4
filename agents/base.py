"""The one protocol every learner follows, so `train.py` and `evaluate.py` treat them alike.

A learner is built from (env, hyperparameters, seed), learns within a `Budget` while reporting
episodes to a `Monitor` (train.py's `TrainingMonitor` evaluates, logs and checkpoints), gives
its greedy `policy()`, and saves itself to / loads itself from a run directory.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol

import gymnasium as gym
import numpy as np

from envs.validate import check_against_defaults
from safeio.errors import InputError

Policy = Any  # observation(s) -> action(s); batched: an array in, an array out


class Monitor(Protocol):
    """What a learner reports to while it learns (`agents.monitor.TrainingMonitor` is the one
    train.py uses): finished episodes, the step count, and when to stop."""

    budget: Budget
    episodes: int
    timesteps: int
    stop: bool
    # True: between evaluations a learner may report many episodes in one go (the compiled
    # loop calls `record_episode` for each, then `at_step` once), as `on_episode` would.
    batches_episodes: bool

    def on_episode(self, episode_return: float, length: int) -> bool:
        """An episode ended after `length` steps; False: stop training."""
        ...

    def record_episode(self, episode_return: float, length: int) -> None:
        """Count an episode without moving the step counter (SB3's callback, `es`)."""
        ...

    def at_step(self, timesteps: int) -> bool:
        """`timesteps` steps taken in all; evaluates when due. False: stop training."""
        ...

    def evaluate(self) -> dict:
        """Score, log and checkpoint the learner now."""
        ...

    def steps_to_next_eval(self) -> int:
        """Steps until the next evaluation is due (0: now)."""
        ...

    def log(self, values: dict[str, float], step: int) -> None:
        """Log `values` at `step` between evaluations."""
        ...


@dataclass
class Budget:
    """How long to learn: whichever of `episodes` and `timesteps` is reached first."""

    episodes: int | None = None
    timesteps: int | None = None
    KEYS: ClassVar[tuple[str, ...]] = ("episodes", "timesteps")

    def exhausted(self, episodes: int, timesteps: int) -> bool:
        return (self.episodes is not None and episodes >= self.episodes) or (
            self.timesteps is not None and timesteps >= self.timesteps
        )


MAX_NESTING = 32  # levels of lists and mappings in one hyperparameter's value


def check_finite(hyperparams: dict[str, Any]) -> None:
    """NaN and infinities are no one's hyperparameter: refuse them up front (nested lists and
    mappings included) rather than let them poison a table or a network mid-run."""

    def walk(key: str, value: Any, depth: int) -> None:
        if depth > MAX_NESTING:  # also a YAML anchor that contains itself (`&a [*a]`)
            raise InputError(f"--hp {key}: nested more than {MAX_NESTING} levels deep")
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"--hp {key}={value}: must be a finite number")
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{key}.{k}", v, depth + 1)
        elif isinstance(value, list | tuple):
            for v in value:
                walk(key, v, depth + 1)

    for key, value in hyperparams.items():
        walk(key, value, 0)


def check_types(hyperparams: dict[str, Any], defaults: dict[str, Any]) -> None:
    """Each hyperparameter of its declared default's type (`Learner.check_hyperparams`)."""
    check_against_defaults("--hp ", hyperparams, defaults)


class Learner(ABC):
    """Base class of all learners (SB3-style: small overridable hooks, type hints).

    Subclasses set `algo` (the `--algo` name) and `default_hyperparams` (every key they accept;
    `check_hyperparams` rejects any other).
    """

    algo: ClassVar[str]
    default_hyperparams: ClassVar[dict[str, Any]] = {}
    checkpoint_file: ClassVar[str] = ""  # the model file `save` writes in a run directory

    def __init__(self, env: gym.Env, hyperparams: dict[str, Any], seed: int):
        self.env = env
        self.hp = {**self.default_hyperparams, **hyperparams}
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    @classmethod
    def known_hyperparams(cls) -> set[str]:
        """Every key `check_hyperparams` accepts (by default those of `default_hyperparams`)."""
        return set(cls.default_hyperparams)

    @classmethod
    def check_hyperparams(cls, hyperparams: dict[str, Any]) -> None:
        """The one check every learner's hyperparameters pass, before anything is built or
        written: finite numbers, known keys, and each value of its declared default's type
        (`envs.validate.rule_of_default`: a float default takes an int or a float, never a
        bool or a string; an int default only an int, so 2.5 is not truncated to 2; a bool
        default only true or false; a str default a string; a None, list or mapping default is
        the learner's to check). Learners add their ranges on top (an override calls this)."""
        check_finite(hyperparams)
        unknown = sorted(set(hyperparams) - cls.known_hyperparams())
        if unknown:
            known = ", ".join(sorted(cls.known_hyperparams())) or "none"
            raise InputError(
                f"--hp {unknown[0]}: unknown hyperparameter for --algo {cls.algo} (known: {known})"
            )
        check_types(hyperparams, cls.default_hyperparams)

    @abstractmethod
    def learn(self, budget: Budget, monitor: Monitor) -> None:
        """Learn until the budget is spent or the monitor says stop."""

    @abstractmethod
    def policy(self) -> Policy:
        """The greedy (deterministic) policy: observation(s) -> action(s)."""

    @abstractmethod
    def save(self, run_dir: Path, monitor_state: dict | None = None) -> None:
        """Write the model into the run directory (atomically). A checkpoint passes the
        monitor's state: the file then also holds `checkpoint_state(monitor_state)`, so one
        rename writes the model and what `resume` needs."""

    @abstractmethod
    def load(self, run_dir: Path) -> None:
        """Restore the model written by `save`; raise InputError if it is missing or corrupt."""

    # -- resuming (train.py --resume) -------------------------------------------------------
    def checkpoint_state(self, monitor_state: dict) -> dict:
        """The JSON document a checkpoint holds beside the model (agents/checkpoint.py)."""
        return {"monitor": monitor_state, "learner": self.training_state()}

    def training_state(self) -> dict:
        """The learner's state beyond its model that a resumed run needs (JSON values: its
        generators, schedules and counters). The base keeps the learner's generator."""
        from agents.checkpoint import generator_state

        return {"rng": generator_state(self.rng)}

    def restore_training_state(self, state: dict, where: Path | str) -> None:
        """Put back what `training_state` saved (`where` names the file for errors)."""
        from agents.checkpoint import restore_generator

        restore_generator(self.rng, state.get("rng"), where)

    def resume(self, run_dir: Path) -> dict:
        """Load the last checkpoint of `run_dir` with its training state, and return its
        document (`checkpoint_state`) for the monitor; InputError if it has none."""
        raise InputError(f"{run_dir}: --algo {self.algo} runs cannot be resumed")

    def save_best(self, run_dir: Path) -> None:  # noqa: B027 - a hook, optional to override
        """Write the model as the run's best evaluated one (`best_*` files), atomically. The
        monitor calls it when an evaluation beats every earlier one; by default nothing."""

    def load_best(self, run_dir: Path) -> None:
        """Restore the model written by `save_best` (`evaluate.py --best`)."""
        raise InputError(f"{run_dir}: --algo {self.algo} keeps no best model")
