"""swingmaze learners. `ALGOS` maps each `--algo` name to its learner class.

The classes are imported on first use, so a CLI that fails on bad input (or runs a tabular
learner) does not pay for importing torch and SB3.

The rooms, by job (each subpackage's docstring lists its modules):
- `agents/tabular/`: Q-table learners, their compiled loop, exploration rules, exact planners;
- `agents/deep/`: the SB3 DQN and PPO adapter, its settings, resume, networks, vec env;
- `agents/evolution/`: evolved MLP policies (`es`);
- `agents/runs/`: what a run is (`config.yml`), presets, training, resume, compare;
- `agents/sweeps/`: hyperparameter sweeps;
- `agents/export/`: a trained policy written for the robot controller;
- `agents/cli/`: the command lines of `train.py`, `evaluate.py` and `sweep.py`.
What every learner shares stays here: `base.py` (the protocol, `Budget`), `args.py` (typed
settings), `monitor.py` (the training monitor), `checkpoint.py`, `schedules.py`, `memory.py`
(caps) and `safe_load.py` (reading model files without unpickling).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

from gymnasium.envs.registration import load_env_creator

from agents.base import Budget, Learner

_ALGO_PATHS = {
    "q": "agents.tabular.learners:QLearning",
    "sarsa": "agents.tabular.learners:SARSA",
    "bqsa": "agents.tabular.learners:BQSA",
    "immune": "agents.tabular.learners:ImmuneQLearning",
    "vi": "agents.tabular.planners:ValueIteration",
    "pi": "agents.tabular.planners:PolicyIteration",
    "dqn": "agents.deep.sb3:DQNLearner",
    "ppo": "agents.deep.sb3:PPOLearner",
    "es": "agents.evolution.es:Evolution",
    "planner": "agents.tabular.maze_planner:MazePlanner",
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
