"""Tabular learners: a Q-table, one episode loop, and each algorithm's update rule.

`QTableAgent` holds the table (greedy policy, save/load); `TabularLearner` adds the episode loop
shared by every temporal-difference learner. An algorithm only writes `step_update` (and, if it
needs one, `end_episode`): its update rule on one screen, CleanRL style.
"""

from __future__ import annotations

from abc import abstractmethod
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.base import Budget, Learner
from agents.exploration import EXPLORATION_DEFAULTS, make_explorer
from agents.monitor import TrainingMonitor
from agents.qtable import load_qtable, new_qtable, save_qtable
from envs.errors import InputError


class QTableAgent(Learner):
    """A learner whose model is a Q-table over a finite world; its policy is argmax Q."""

    def __init__(self, env: gym.Env, hyperparams: dict[str, Any], seed: int):
        super().__init__(env, hyperparams, seed)
        if not isinstance(env.observation_space, gym.spaces.Discrete) or not isinstance(
            env.action_space, gym.spaces.Discrete
        ):
            raise InputError(
                f"--algo {self.algo}: needs a world with discrete states and actions, "
                f"got {env.observation_space} / {env.action_space}"
            )
        self.n_states = int(env.observation_space.n)
        self.n_actions = int(env.action_space.n)
        self.Q = new_qtable(self.n_states, self.n_actions, self.hp.get("q_init", 0.0))

    def policy(self):
        q = self.Q
        return lambda obs: q[np.asarray(obs, dtype=np.int64)].argmax(axis=-1)

    def save(self, run_dir: Path) -> None:
        save_qtable(run_dir, self.Q)

    def load(self, run_dir: Path) -> None:
        self.Q = load_qtable(run_dir, (self.n_states, self.n_actions))["q"]


class TabularLearner(QTableAgent):
    """Episode loop for TD learners. Subclasses implement `step_update`."""

    default_hyperparams = {
        "alpha": 0.5,
        "gamma": 0.99,
        "q_init": 0.0,
        **EXPLORATION_DEFAULTS,
    }

    def __init__(self, env: gym.Env, hyperparams: dict[str, Any], seed: int):
        super().__init__(env, hyperparams, seed)
        self.alpha = float(self.hp["alpha"])
        self.gamma = float(self.hp["gamma"])
        if not 0.0 < self.alpha <= 1.0:
            raise InputError(f"--hp alpha={self.alpha}: must be in (0, 1]")
        if not 0.0 <= self.gamma <= 1.0:
            raise InputError(f"--hp gamma={self.gamma}: must be in [0, 1]")
        self.explorer = make_explorer(self.hp)

    def act(self, s: int) -> int:
        """The behaviour policy: the exploration rule applied to Q(s, .)."""
        return self.explorer.select(self.Q[s], self.rng)

    @abstractmethod
    def step_update(self, s: int, a: int, r: float, s_next: int, terminated: bool) -> int:
        """Learn from one transition and return the next action to take in `s_next`."""

    def end_episode(self) -> None:
        """Hook after each episode (backward passes, schedule updates)."""
        self.explorer.end_episode()

    def learn(self, budget: Budget, monitor: TrainingMonitor) -> None:
        first = True
        while not budget.exhausted(monitor.episodes, monitor.timesteps):
            s, _ = self.env.reset(seed=self.seed if first else None)
            first = False
            a = self.act(s)
            ep_return, length, done = 0.0, 0, False
            while not done:
                s_next, r, terminated, truncated, _ = self.env.step(a)
                a = self.step_update(s, a, float(r), s_next, terminated)
                s = s_next
                ep_return += float(r)
                length += 1
                done = terminated or truncated
            self.end_episode()
            if not monitor.on_episode(ep_return, length):
                break

    def stats(self) -> dict[str, float]:
        return self.explorer.stats()


class QLearning(TabularLearner):
    """Watkins' Q-learning (seed 001):
    Q(s, a) <- Q(s, a) + alpha [r + gamma max_a' Q(s', a') - Q(s, a)], off-policy."""

    algo = "q"

    def step_update(self, s: int, a: int, r: float, s_next: int, terminated: bool) -> int:
        target = r if terminated else r + self.gamma * self.Q[s_next].max()
        self.Q[s, a] += self.alpha * (target - self.Q[s, a])
        return self.act(s_next)
