"""`agents.runs.training.run_training`, the one entry point for a training job: the same run in
memory as through `train.py`, hooks that see every evaluation, config.yml as `RunConfig`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents.base import Budget
from agents.cli import train
from agents.runs.run_config import RunConfig, read_config, resolve_config
from agents.runs.training import TrainingHooks, run_training
from safeio.errors import InputError

MAZE = "maze:regular-5x5"


class Recorder(TrainingHooks):
    def __init__(self, stop_after: int | None = None):
        self.started: list = []
        self.evaluations: list[tuple[int, int, float]] = []
        self.stop_after = stop_after

    def on_start(self, learner, config, run_dir, resumed_at) -> None:
        self.started.append((learner.__class__.__name__, config.algo, run_dir, resumed_at))

    def after_eval(self, monitor, metrics) -> None:
        self.evaluations.append((monitor.episodes, monitor.timesteps, metrics["optimality_ratio"]))
        if self.stop_after is not None and len(self.evaluations) == self.stop_after:
            monitor.stop_evaluating()


def test_in_memory_run_is_the_train_py_run_bit_for_bit(tmp_path):
    argv = ["--algo", "q", "--env", MAZE, "--episodes", "30", "--seed", "4", "--eval-every", "40"]
    assert train.main([*argv, "--run-dir", str(tmp_path / "run")]) == 0
    config = train.resolve(train.build_parser().parse_args(argv))
    hooks = Recorder()
    result = run_training(config, hooks=[hooks])
    with np.load(tmp_path / "run" / "qtable.npz") as files:
        assert np.array_equal(files["q"], result.learner.Q)
    written = read_config(tmp_path / "run")
    assert written == config.as_dict()  # config.yml is RunConfig, field for field
    assert RunConfig.from_dict(written) == config
    on_disk = json.loads((tmp_path / "run" / "eval.json").read_text())
    for key, value in result.eval_json().items():
        if key != "wall_seconds":
            assert on_disk[key] == value, key
    # One hook call per evaluation: after the first episode, then at the first episode end at
    # or after each multiple of 40 (an episode: at most 4 x 17 steps), and the final one.
    steps = [t for _, t, _ in hooks.evaluations]
    assert steps == sorted(steps) and steps[-1] == result.timesteps
    # (An episode may span several multiples: the next evaluation is the first episode end
    # at or after the first multiple past the last one, so within one episode of it.)
    for last, t in zip(steps, steps[1:-1], strict=False):
        due = (last // 40 + 1) * 40
        assert due <= t < due + 4 * 17, steps
    assert [start[1:] for start in hooks.started] == [("q", None, None)]
    assert result.episodes == 30 and not result.interrupted


def test_stop_evaluating_leaves_only_the_final_evaluation():
    config = resolve_config("q", MAZE, seed=1, episodes=20, eval_every=1)
    hooks = Recorder(stop_after=3)
    result = run_training(config, hooks=[hooks])
    assert len(hooks.evaluations) == 4  # three, then the final policy's at the end
    assert hooks.evaluations[-1][1] == result.timesteps
    assert hooks.evaluations[-1][2] == result.metrics["optimality_ratio"]


def test_a_run_that_cannot_start_makes_no_run_directory(tmp_path):
    made = []

    def make_dir():
        made.append(1)
        return tmp_path

    for config in (
        resolve_config("q", MAZE).replace(env="maze:no-such-maze"),
        resolve_config("q", MAZE).replace(hyperparams={"alpha": "fast"}),
    ):
        with pytest.raises(InputError):
            run_training(config, make_dir)
    assert made == []


def test_defaults_config_is_the_learner_without_a_preset():
    config = RunConfig.defaults("bqsa", MAZE, seed=2, hp={"alpha": 0.3}, budget=Budget(episodes=5))
    assert config.hyperparams["alpha"] == 0.3 and config.env_kwargs == {}
    result = run_training(config, evaluator=lambda policy: {"optimality_ratio": 0.0})
    assert result.episodes == 5 and result.metrics == {"optimality_ratio": 0.0}
    with pytest.raises(InputError, match="--algo nope"):
        RunConfig.defaults("nope", MAZE)
