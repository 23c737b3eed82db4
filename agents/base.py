"""The one protocol every learner follows, so `train.py` and `evaluate.py` treat them alike.

A learner is built from (env, hyperparameters, seed), learns within a `Budget` while reporting
episodes to a `Monitor` (train.py's `TrainingMonitor` evaluates, logs and checkpoints), gives
its greedy `policy()`, and saves itself to / loads itself from a run directory.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Protocol

import gymnasium as gym
import numpy as np

from agents.args import Args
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


class Learner(ABC):
    """Base class of all learners (SB3-style: small overridable hooks, type hints).

    Subclasses set `algo` (the `--algo` name) and `args_class`, the frozen dataclass of their
    settings (`agents.args`), which the learner holds as `self.args`; `default_hyperparams` is
    derived from it.
    """

    algo: ClassVar[str]
    args_class: ClassVar[type[Args]] = Args
    default_hyperparams: ClassVar[dict[str, Any]] = {}  # every setting's default (`args_class`)
    checkpoint_file: ClassVar[str] = ""  # the model file `save` writes in a run directory
    takes_steps: ClassVar[bool] = True  # False: a planner, no episodes, steps or evaluations

    def __init_subclass__(cls, **kwargs: Any):
        super().__init_subclass__(**kwargs)
        cls.default_hyperparams = cls.args_class.defaults()

    def __init__(self, env: gym.Env, hyperparams: Mapping[str, Any], seed: int):
        """`hyperparams`: the settings given (preset + `--hp`, or a run's config.yml); the
        others take their defaults. InputError if one is bad (`check_hyperparams`)."""
        self.env = env
        self.args = self.args_class.from_mapping(hyperparams, self.algo)
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    @classmethod
    def known_hyperparams(cls) -> set[str]:
        """Every key `check_hyperparams` accepts."""
        return cls.args_class.known()

    @classmethod
    def check_hyperparams(cls, hyperparams: dict[str, Any]) -> None:
        """Raise InputError if `hyperparams` would not build this learner's settings, before
        anything is built or written: finite numbers, known keys, each value of its field's
        type and in its range, and the settings' own checks (`agents.args`). What depends on
        the world is checked when the learner is built."""
        cls.args_class.from_mapping(hyperparams, cls.algo)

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

    def keep_signals_held(self, hold: ExitStack) -> None:
        """Hook: `hold` holds Ctrl-C and SIGTERM while a checkpoint is written (the monitor's
        evaluation). A learner whose checkpoint `save` only asked for, to write it later,
        takes the hold over (`hold.pop_all()`) and closes it once that file is on disk.
        The base leaves it to the monitor, which closes it when the checkpoint is written."""
        return None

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

    def stats(self) -> dict[str, float]:
        """Values worth logging at an evaluation (tag -> value); by default none."""
        return {}

    def save_best(self, run_dir: Path) -> None:  # noqa: B027 - a hook, optional to override
        """Write the model as the run's best evaluated one (`best_*` files), atomically. The
        monitor calls it when an evaluation beats every earlier one; by default nothing."""

    def load_best(self, run_dir: Path) -> None:
        """Restore the model written by `save_best` (`evaluate.py --best`)."""
        raise InputError(f"{run_dir}: --algo {self.algo} keeps no best model")
