"""swingmaze learners. `ALGOS` maps each `--algo` name to its learner class."""

from agents.base import Budget, Learner
from agents.planners import PolicyIteration, ValueIteration
from agents.tabular import QLearning

ALGOS: dict[str, type[Learner]] = {
    cls.algo: cls for cls in (QLearning, ValueIteration, PolicyIteration)
}

__all__ = ["ALGOS", "Budget", "Learner"]
