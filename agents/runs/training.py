"""One training job as a library call: `run_training(config, run_dir) -> RunResult`.

`train.py` is argument parsing around it; benchmarks and sweeps call it directly:

    config = resolve_config("q", "maze:random-10x10", seed=3, hp={"alpha": 0.5})
    result = run_training(config, Path("checkpoints/mine"))  # or run_dir=None: nothing written
    result.metrics["optimality_ratio"], result.learner.Q

A run directory holds `config.yml` (`RunConfig.as_dict()`), the learner's checkpoint (written at
every evaluation), its best model, `progress.csv`, TensorBoard events and `eval.json`
(`RunResult.eval_json()`). Without a run directory the same run happens in memory: the same
evaluations, stops and best-model bookkeeping, no files. `TrainingHooks` are the callbacks a
caller overrides to watch a run (SB3 style): when it starts, after each evaluation.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import envs
from agents import ALGOS
from agents.base import Learner
from agents.monitor import TrainingMonitor
from agents.runs.resume import resumed_logger
from agents.runs.run_config import CONFIG_FILE, EVAL_FILE, RunConfig, read_config
from envs.evaluation import world_evaluator
from safeio.atomic import write_json, write_yaml
from safeio.errors import InputError

Evaluator = Callable[[Any], dict]


def build_learner(algo: str, hyperparams: dict, seed: int, env) -> Learner:
    """`algo`'s learner on `env`; a hyperparameter of the wrong type is an InputError."""
    try:
        return ALGOS[algo](env, hyperparams, seed)
    except InputError:
        raise
    except (TypeError, ValueError) as exc:
        raise InputError(f"--algo {algo}: bad hyperparameter value ({exc})") from None


class TrainingHooks:
    """Callbacks of one run; override what you need (the defaults do nothing)."""

    def on_start(
        self, learner: Learner, config: RunConfig, run_dir: Path | None, resumed_at: int | None
    ) -> None:
        """Everything is checked and built; `learner` starts learning now. `resumed_at`: the
        step of the checkpoint a resumed run continues from (0: it made none), None: a new run."""

    def after_eval(self, monitor: TrainingMonitor, metrics: dict) -> None:
        """An evaluation (the final one included) scored the policy: `metrics`, at
        `monitor.timesteps` steps and `monitor.episodes` episodes."""


@dataclass
class RunResult:
    """How a run ended. `metrics` is the final policy's evaluation (after Ctrl-C: the last
    checkpoint's, which the learner is then loaded back to); None when the run was stopped
    before its first checkpoint (a new run's directory is then removed)."""

    config: RunConfig
    run_dir: Path | None
    learner: Learner
    metrics: dict | None
    timesteps: int
    episodes: int
    wall_seconds: float  # learning, evaluations and checkpoints (not the start-up)
    interrupted: bool
    best: dict | None  # the best evaluation (`evaluate.py RUN --best` scores its model)

    def eval_json(self) -> dict:
        """The `eval.json` document."""
        return {
            **(self.metrics or {}),
            "timesteps": self.timesteps,
            "episodes": self.episodes,
            "wall_seconds": round(self.wall_seconds, 3),
            "interrupted": self.interrupted,
            "best": self.best,
        }


def load_run(run_dir: Path, best: bool = False):
    """(config, evaluation env, learner) of a run, the model loaded from its files (the best
    evaluated model's with `best`). config.yml is read (and checked) by `read_config`."""
    config = read_config(run_dir)
    hyperparams, env_kwargs = config.get("hyperparams") or {}, config.get("env_kwargs") or {}
    env = envs.make_for_evaluation(config["env"], **env_kwargs)
    learner = build_learner(config["algo"], hyperparams, config["seed"], env)
    if best:
        learner.load_best(Path(run_dir))
    else:
        learner.load(Path(run_dir))
    return config, env, learner


def run_training(
    config: RunConfig,
    run_dir: Path | Callable[[], Path] | None = None,
    *,
    resume: bool = False,
    hooks: Sequence[TrainingHooks] = (),
    evaluator: Evaluator | None = None,
    progress: bool = False,
) -> RunResult:
    """Train `config`'s learner on its world within its budget, evaluating every `eval_every`
    steps with the world's evaluator (or `evaluator`). A new run writes into `run_dir` (an
    empty directory, or a function that makes one: it is called once the world and the learner
    are built, so a run that cannot start leaves none) or nowhere (None); `resume=True`
    continues the run in `run_dir` from its last checkpoint. Ctrl-C / SIGTERM
    (KeyboardInterrupt) ends it cleanly: `interrupted` is set."""
    if resume and not isinstance(run_dir, Path):
        raise InputError("resume: needs the run directory")
    env = envs.make(config.env, **config.env_kwargs)
    if hasattr(env.unwrapped, "split"):  # `mazes:`: the train/test split, as config.yml holds it
        config = config.replace(split=env.unwrapped.split())
    learner = build_learner(config.algo, config.hyperparams, config.seed, env)
    if evaluator is None:
        evaluator = world_evaluator(envs.make_for_evaluation(config.env, **config.env_kwargs))
    state, logger, resumed_at = None, None, None
    if resume:  # the checkpoint, or a fresh start if the run made none
        if (run_dir / learner.checkpoint_file).exists():
            state = learner.resume(run_dir)
        resumed_at = state["monitor"]["timesteps"] if state else 0
        logger = resumed_logger(run_dir, resumed_at, state.get("progress_rows") if state else None)
    try:
        if callable(run_dir):
            run_dir = run_dir()
        if run_dir is not None:
            write_yaml(run_dir / CONFIG_FILE, config.as_dict())  # (resumed: a new budget)
        monitor = TrainingMonitor(
            run_dir,
            learner,
            evaluator,
            config.budget,
            config.eval_every,
            stop_at_optimal=config.stop_at_optimal,
            max_seconds=config.max_seconds,
            progress=progress,
            logger=logger,
            after_eval=[hook.after_eval for hook in hooks],
        )
    except KeyboardInterrupt:
        if isinstance(run_dir, Path) and not resume:  # nothing learned: leave no run directory
            shutil.rmtree(run_dir, ignore_errors=True)
        raise
    if state is not None:
        monitor.restore(state["monitor"], run_dir / learner.checkpoint_file)
    for hook in hooks:
        hook.on_start(learner, config, run_dir, resumed_at)
    return _learn(config, learner, monitor, run_dir, new_run=not resume)


def _learn(
    config: RunConfig, learner: Learner, monitor: TrainingMonitor, run_dir, new_run: bool
) -> RunResult:
    started = time.perf_counter()
    interrupted = False
    try:
        spent = monitor.budget.exhausted(monitor.episodes, monitor.timesteps)
        # (a DQN or PPO checkpoint at the budget's last step, mid-rollout: SB3 ends the rollout
        # and its update past the budget, and so must its resumed run: agents/deep/sb3_resume.py)
        unfinished = getattr(learner, "mid_rollout", lambda: False)()
        if not (monitor.stop or (spent and not unfinished)):
            learner.learn(monitor.budget, monitor)
        monitor.close()
    except InputError:  # (a run that diverged: the last checkpoint stays)
        monitor.abort()
        raise
    except KeyboardInterrupt:
        # Keep the last checkpoint (written atomically at the last evaluation): the learner's
        # in-memory state may be mid-update.
        interrupted = True
        monitor.abort()
        if monitor.last_eval_step is None or run_dir is None:  # nothing kept
            if new_run and run_dir is not None:
                shutil.rmtree(run_dir, ignore_errors=True)
            return RunResult(config, run_dir, learner, None, monitor.timesteps,
                             monitor.episodes, time.perf_counter() - started, True,
                             monitor.best_metrics)  # fmt: skip
        learner.load(run_dir)
    metrics = monitor.last_metrics  # the final policy's, or the kept checkpoint's
    if metrics is None:  # a resumed run with nothing left to do, or stopped before evaluating
        metrics = monitor.evaluate_fn(learner.policy())
    result = RunResult(
        config,
        run_dir,
        learner,
        metrics,
        monitor.last_eval_step if interrupted else monitor.timesteps,
        monitor.last_eval_episodes if interrupted else monitor.episodes,
        time.perf_counter() - started,
        interrupted,
        monitor.best_metrics,
    )
    if run_dir is not None:
        write_json(run_dir / EVAL_FILE, result.eval_json())
    return result
