"""Search spaces for `sweep.py`: which hyperparameters a sweep varies, over what range.

A space is a YAML mapping from hyperparameter name to one dimension (hyperparams/spaces/<algo>.yml
holds each learner's default space):

    alpha: {type: float, low: 0.05, high: 1.0}
    epsilon: {type: float, low: 0.01, high: 0.5, log: true}
    clone_n: {type: int, low: 1, high: 8}
    explore: {type: categorical, choices: [greedy, egreedy]}

Every name must be one of the learner's settings, and every value a dimension can take must
pass the learner's own check (`Learner.check_hyperparams`): a bad space is an `InputError`
naming the file and the key, before any trial runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from agents import ALGOS
from safeio.errors import InputError
from safeio.reading import read_yaml

SPACES_DIR = Path(__file__).resolve().parents[2] / "hyperparams" / "spaces"
TYPES = ("float", "int", "categorical")
MAX_SPACE_BYTES = 1 << 16


@dataclass(frozen=True)
class Dimension:
    """One hyperparameter's range: [low, high] (on a log scale with `log`) or `choices`."""

    type: str
    low: float | int | None = None
    high: float | int | None = None
    log: bool = False
    choices: tuple = ()

    def corners(self) -> list[Any]:
        """The values at its ends (all choices): what the learner's check is asked about."""
        return list(self.choices) if self.type == "categorical" else [self.low, self.high]

    def as_dict(self) -> dict:
        """The dimension as a space file writes it."""
        if self.type == "categorical":
            return {"type": self.type, "choices": list(self.choices)}
        return {"type": self.type, "low": self.low, "high": self.high, "log": self.log}

    def optuna(self):
        """The Optuna distribution of this dimension."""
        from optuna.distributions import (
            CategoricalDistribution,
            FloatDistribution,
            IntDistribution,
        )

        if self.type == "categorical":
            return CategoricalDistribution(list(self.choices))
        if self.type == "int":
            return IntDistribution(int(self.low), int(self.high), log=self.log)
        return FloatDistribution(float(self.low), float(self.high), log=self.log)


def space_path(algo: str) -> Path:
    return SPACES_DIR / f"{algo}.yml"


def read_space(algo: str, path: Path | None = None) -> dict[str, Dimension]:
    """The search space of `path` (default: `hyperparams/spaces/<algo>.yml`), checked."""
    path = space_path(algo) if path is None else Path(path)
    if not path.is_file():
        if path == space_path(algo):
            raise InputError(f"--algo {algo}: no search space (hyperparams/spaces/{algo}.yml)")
        raise InputError(f"--space {path}: no such file")
    doc = read_yaml(path, MAX_SPACE_BYTES, "not a search space")
    if not isinstance(doc, dict) or not doc:
        raise InputError(f"{path}: expected a mapping of hyperparameter: dimension")
    space = {str(name): parse_dimension(f"{path}: {name}", spec) for name, spec in doc.items()}
    check_space(algo, space, path)
    return space


def parse_dimension(where: str, spec: Any) -> Dimension:
    if not isinstance(spec, dict) or spec.get("type") not in TYPES:
        raise InputError(f"{where}: expected {{type: {'|'.join(TYPES)}, ...}}")
    kind = spec["type"]
    allowed = {"type", "choices"} if kind == "categorical" else {"type", "low", "high", "log"}
    extra = sorted(str(k) for k in set(spec) - allowed)
    if extra:
        raise InputError(f"{where}: unknown field {extra[0]!r} for a {kind} dimension")
    if kind == "categorical":
        choices = spec.get("choices")
        if not isinstance(choices, list) or not choices:
            raise InputError(f"{where}: choices must be a non-empty list")
        return Dimension(kind, choices=tuple(choices))
    low, high, log = spec.get("low"), spec.get("high"), spec.get("log", False)
    number = int if kind == "int" else (int, float)
    for name, value in (("low", low), ("high", high)):
        if isinstance(value, bool) or not isinstance(value, number):
            what = "an integer" if kind == "int" else "a number"
            raise InputError(f"{where}: {name} must be {what}")
    if not low < high:
        raise InputError(f"{where}: low {low} must be below high {high}")
    if not isinstance(log, bool) or (log and low <= 0):
        raise InputError(f"{where}: log must be true or false, and a log range above 0")
    return Dimension(kind, low, high, log)


def check_space(algo: str, space: dict[str, Dimension], path: Path) -> None:
    """Every name a setting of `algo`, every end of every range a value it accepts (the
    learner's own check, which also names its settings when a name is unknown)."""
    for name, dim in space.items():
        for value in dim.corners():
            try:
                ALGOS[algo].check_hyperparams({name: value})
            except InputError as exc:
                raise InputError(f"{path}: {name}: {str(exc).removeprefix('--hp ')}") from None


def sample_defaults(space: dict[str, Dimension]) -> dict[str, Any]:
    """A point of the space (each range's low end, each first choice), for the checks."""
    return {name: dim.corners()[0] for name, dim in space.items()}
