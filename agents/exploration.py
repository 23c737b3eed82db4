"""Exploration rules: how a tabular learner picks an action from its Q-values.

Each rule is a small class with `select(q_row, rng) -> action` and `end_episode()`; learners
compose with any of them through `--hp explore=<name>`. Ties between equal Q-values break at
random, so an all-zero table explores instead of always taking action 0.
"""

from __future__ import annotations

import numpy as np

from agents.schedules import schedule_from
from envs.errors import InputError

# Hyperparameters of the exploration rules; learners merge them into their defaults.
EXPLORATION_DEFAULTS = {
    "explore": "egreedy",
    "epsilon": 0.1,
    "epsilon_schedule": "constant",
    "epsilon_end": 0.0,
    "epsilon_decay": 1.0,
}


def argmax_random_tie(q_row: np.ndarray, rng: np.random.Generator) -> int:
    best = np.flatnonzero(q_row == q_row.max())
    return int(best[0] if len(best) == 1 else best[rng.integers(len(best))])


class Explorer:
    """Base rule: greedy. Subclasses override `select`; `episode` counts finished episodes."""

    def __init__(self, hp: dict):
        self.hp = hp
        self.episode = 0

    def select(self, q_row: np.ndarray, rng: np.random.Generator) -> int:
        return argmax_random_tie(q_row, rng)

    def end_episode(self) -> None:
        self.episode += 1

    def stats(self) -> dict[str, float]:
        """Values worth logging (e.g. the current epsilon)."""
        return {}


class Greedy(Explorer):
    """Always the best-valued action (seed 000's "basic Q-learning")."""


class EpsilonGreedy(Explorer):
    """With probability epsilon a uniformly random action, else the greedy one."""

    def __init__(self, hp: dict):
        super().__init__(hp)
        self.epsilon = schedule_from(hp, "epsilon")

    def select(self, q_row: np.ndarray, rng: np.random.Generator) -> int:
        if rng.random() < self.epsilon(self.episode):
            return int(rng.integers(len(q_row)))
        return argmax_random_tie(q_row, rng)

    def stats(self) -> dict[str, float]:
        return {"train/epsilon": self.epsilon(self.episode)}


EXPLORERS: dict[str, type[Explorer]] = {"greedy": Greedy, "egreedy": EpsilonGreedy}


def make_explorer(hp: dict) -> Explorer:
    name = hp["explore"]
    if name not in EXPLORERS:
        raise InputError(f"--hp explore={name}: expected one of {', '.join(EXPLORERS)}")
    return EXPLORERS[name](hp)
