"""Exact planners as learners: value iteration and policy iteration on the world's model.

They read `env.unwrapped.model` (the `P` table in array form), take no environment steps, and
save Q* as a Q-table, so `evaluate.py` and exports treat them like any tabular run.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from agents.args import Args, setting
from agents.base import Budget
from agents.monitor import TrainingMonitor
from agents.tabular.learners import QTableAgent
from envs.planning import policy_iteration, q_from_v, value_iteration
from safeio.errors import InputError
from safeio.validate import Rule


@dataclass(frozen=True)
class PlannerArgs(Args):
    """A planner's one setting."""

    # discount, below 1 so that the iterations converge on any maze
    gamma: float = setting(
        0.99, Rule("number", 0.0, 1.0, low_open=True, high_open=True), "planners need 0 < gamma < 1"
    )


class Planner(QTableAgent):
    args_class = PlannerArgs
    args: PlannerArgs
    takes_steps = False  # train.py refuses a budget or a cadence for it

    def __init__(self, env: gym.Env, hyperparams: Mapping[str, Any], seed: int):
        super().__init__(env, hyperparams, seed)
        self.model = getattr(env.unwrapped, "model", None)
        if self.model is None:
            raise InputError(f"--algo {self.algo}: needs a world with a known model (a maze)")
        self.iterations = 0

    def learn(self, budget: Budget, monitor: TrainingMonitor) -> None:
        self.Q = self.solve()
        monitor.evaluate()

    @abstractmethod
    def solve(self):
        """Q* of the world's model."""

    def stats(self) -> dict[str, float]:
        return {"train/iterations": self.iterations}


class ValueIteration(Planner):
    algo = "vi"

    def solve(self):
        _, q, self.iterations = value_iteration(self.model, self.args.gamma)
        return q


class PolicyIteration(Planner):
    algo = "pi"

    def solve(self):
        v, _, self.iterations = policy_iteration(self.model, self.args.gamma)
        return q_from_v(self.model, v, self.args.gamma)
