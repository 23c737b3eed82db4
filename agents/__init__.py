"""swingmaze learners. `ALGOS` maps each `--algo` name to its learner class.

The classes are imported on first use, so a CLI that fails on bad input (or runs a tabular
learner) does not pay for importing torch and SB3.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

from gymnasium.envs.registration import load_env_creator

from agents.base import Budget, Learner

_ALGO_PATHS = {
    "q": "agents.tabular:QLearning",
    "sarsa": "agents.tabular:SARSA",
    "bqsa": "agents.tabular:BQSA",
    "immune": "agents.tabular:ImmuneQLearning",
    "vi": "agents.planners:ValueIteration",
    "pi": "agents.planners:PolicyIteration",
    "dqn": "agents.sb3:DQNLearner",
    "ppo": "agents.sb3:PPOLearner",
    "es": "agents.evolution:Evolution",
    "planner": "agents.maze_planner:MazePlanner",
}


class _LazyRegistry(Mapping):
    def __init__(self, paths: dict[str, str]):
        self._paths = paths

    def __getitem__(self, algo: str) -> type[Learner]:
        # Gymnasium's "module:attr" loader serves learners as well as it serves envs.
        return load_env_creator(self._paths[algo])

    def __iter__(self) -> Iterator[str]:
        return iter(self._paths)

    def __len__(self) -> int:
        return len(self._paths)


ALGOS: Mapping[str, type[Learner]] = _LazyRegistry(_ALGO_PATHS)

__all__ = ["ALGOS", "Budget", "Learner"]
