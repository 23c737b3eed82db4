"""The training monitor: what every learner reports to, like an SB3 callback.

Tabular learners call `on_episode(return, length)` after each episode; SB3 adapters call
`record_episode` and `at_step` from their callback. At each multiple of `eval_every`
environment steps (the first report at or after it: `steps_to_next_eval`) the monitor scores
the greedy policy with the world's own evaluator, logs DESIGN.md's TensorBoard tags through
SB3's logger (so tabular and SB3 curves share one x axis: environment steps), and checkpoints
the learner atomically; it also keeps the best evaluated model (`save_best`).
Each checkpoint carries the monitor's `state()` (agents/checkpoint.py), which `restore` puts
back when `train.py --resume` continues the run.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from agents.base import Budget, Learner
from agents.checkpoint import field
from safeio.atomic import signals_held
from safeio.errors import InputError

if TYPE_CHECKING:
    from stable_baselines3.common.logger import Logger

# eval metric -> TensorBoard tag (the same for every learner)
EVAL_TAGS = {
    "mean_return": "eval/mean_reward",
    "success_rate": "eval/success_rate",
    "optimality_ratio": "eval/optimality_ratio",
    "cost_ratio": "eval/cost_ratio",
    "amplitude_deg": "eval/amplitude_deg",
}
EPISODE_WINDOW = 100  # SB3's rollout/ep_rew_mean averages the last 100 episodes


class NullLogger:
    """Stands in for SB3's logger where nothing should be written (benchmarks keep their curves
    in memory)."""

    def record(self, *args, **kwargs) -> None:
        """Drop the value."""

    def dump(self, *args, **kwargs) -> None:
        """Nothing to write."""

    def close(self) -> None:
        """Nothing to close."""


def signal_safe_logger(folder: Path, output_formats: list) -> Logger:
    """SB3's logger writing `output_formats` into `folder`, whose `dump` (ours and SB3's own,
    in its learning loop) holds Ctrl-C and SIGTERM until the row is written: an interrupt inside
    the TensorBoard writer's queue could leave its lock taken, and `close` would then hang."""
    from stable_baselines3.common.logger import Logger

    class SignalSafeLogger(Logger):
        def dump(self, step: int = 0) -> None:
            with signals_held():
                super().dump(step)

    return SignalSafeLogger(str(folder), output_formats)


def is_optimal(metrics: dict) -> bool:
    """Optimal from every start: the cheapest paths where actions cost differently (compound
    maze: a cheapest path may take more actions than the shortest), else the shortest."""
    key = "cost_ratio" if "cost_ratio" in metrics else "optimality_ratio"
    return metrics.get(key, 0.0) >= 1.0 - 1e-12


def score_of(metrics: dict) -> tuple:
    """What "better" means for keeping the best model: the optimality measure of the world,
    then the return."""
    quality = metrics.get(
        "cost_ratio", metrics.get("optimality_ratio", metrics.get("amplitude_ratio", 0.0))
    )
    return (quality, metrics.get("mean_return", 0.0))


def finite_numbers(values, key: str, where, low: float = -math.inf, high: float = math.inf):
    """`values` as floats, each finite and within [low, high] (an InputError naming `key`)."""
    numbers = []
    for x in values:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise TypeError(key)
        if not (math.isfinite(x) and low <= x <= high):
            bounds = f" from {low:g} to {high:g}" if math.isfinite(low + high) else ""
            raise InputError(
                f"{where}: checkpoint field {key} holds {x}, not a finite number{bounds}"
            )
        numbers.append(float(x))
    return numbers


class TrainingMonitor:
    batches_episodes = True  # (the Monitor protocol, agents/base.py)

    def __init__(
        self,
        run_dir: Path | None,
        learner: Learner,
        evaluate: Callable[[object], dict],
        budget: Budget,
        eval_every: int,
        stop_at_optimal: bool = False,
        max_seconds: float | None = None,
        progress: bool = False,
        logger: Logger | None = None,
        after_eval: Sequence[Callable[[TrainingMonitor, dict], None]] = (),
    ):
        self.run_dir = None if run_dir is None else Path(run_dir)
        self.learner = learner
        self.evaluate_fn = evaluate
        self.budget = budget
        self.eval_every = eval_every
        self.stop_at_optimal = stop_at_optimal
        self.max_seconds = max_seconds
        self.after_eval = list(after_eval)
        if self.run_dir is None:  # in memory: no logs, no checkpoints
            logger = NullLogger()
        elif logger is None:
            from stable_baselines3.common.logger import make_output_format  # imports torch

            formats = [make_output_format(f, str(self.run_dir)) for f in ("csv", "tensorboard")]
            logger = signal_safe_logger(self.run_dir, formats)
        self.logger = logger
        self.episodes = 0
        self.timesteps = 0
        self.returns: deque[float] = deque(maxlen=EPISODE_WINDOW)
        self.lengths: deque[int] = deque(maxlen=EPISODE_WINDOW)
        self.last_eval_step: int | None = None
        self.last_eval_episodes = 0
        self.last_metrics: dict | None = None  # this session's last evaluation
        self.best_score: tuple | None = None
        self.best_metrics: dict | None = None
        self.stop = False
        self.started = time.perf_counter()
        by_episodes = budget.episodes is not None
        self.bar = tqdm(
            total=budget.episodes if by_episodes else budget.timesteps,
            unit="ep" if by_episodes else "step",
            disable=not progress,
            dynamic_ncols=True,
        )

    # -- hooks the learners call ------------------------------------------------------------
    def on_episode(self, episode_return: float, length: int) -> bool:
        """A tabular learner finished an episode; returns False when training should stop."""
        self.record_episode(episode_return, length)
        return self.at_step(self.timesteps + length)

    def record_episode(self, episode_return: float, length: int) -> None:
        """Count a finished episode (SB3 adapters call this for each `info["episode"]`)."""
        self.episodes += 1
        self.returns.append(float(episode_return))
        self.lengths.append(int(length))
        if self.budget.episodes is not None:
            self.bar.update(1)

    def at_step(self, timesteps: int) -> bool:
        """Training has taken `timesteps` environment steps in all; evaluate when due.
        Returns False when training should stop (budget spent or optimal)."""
        if self.budget.episodes is None:
            self.bar.update(timesteps - self.timesteps)
        self.timesteps = timesteps
        if self.steps_to_next_eval() == 0:
            self.evaluate()
        return not (self.stop or self.budget.exhausted(self.episodes, self.timesteps))

    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    def evaluate(self) -> dict:
        """Score the greedy policy now, log it and checkpoint the learner. Ctrl-C and SIGTERM
        are held until the logs and checkpoints are written (a KeyboardInterrupt inside the
        TensorBoard writer's queue could leave its lock taken, and `close` then hangs). A
        learner that writes its checkpoint later (DQN and PPO: at the next point between
        steps) keeps them held until then (`keep_signals_held`): a Ctrl-C delivered between
        would leave a checkpoint without the state that resumes it bit for bit."""
        metrics = self.evaluate_fn(self.learner.policy())
        with ExitStack() as hold:
            if self.run_dir is not None:
                hold.enter_context(signals_held())
            self._log_and_save(metrics)
            self.learner.keep_signals_held(hold)
        for callback in self.after_eval:
            callback(self, metrics)
        return metrics

    def stop_evaluating(self) -> None:
        """No more evaluations (nor checkpoints) until `close`, which scores the final policy."""
        self.eval_every = 1 << 62

    def _log_and_save(self, metrics: dict) -> None:
        if self.run_dir is not None:
            self._log(metrics)
        self.keep_if_best(metrics)  # first: the checkpoint's state then records the best
        optimal_stop = self.stop_at_optimal and is_optimal(metrics)
        if self.run_dir is not None:
            self.learner.save(self.run_dir, {**self.state(), "stop": optimal_stop})
        # Set after the checkpoint is on disk: a Ctrl-C before this keeps the previous one.
        self.last_metrics, self.last_eval_step = metrics, self.timesteps
        self.last_eval_episodes = self.episodes
        # Out of time is checked at evaluations, so the run ends on a scored policy; a resumed
        # run gets max_seconds afresh.
        out_of_time = self.max_seconds is not None and self.elapsed() >= self.max_seconds
        self.stop = self.stop or optimal_stop or out_of_time
        if not self.bar.disable:
            shown = ("optimality_ratio", "success_rate")
            self.bar.set_postfix({k: f"{metrics[k]:.3f}" for k in shown if k in metrics})

    def _log(self, metrics: dict) -> None:
        """The evaluation's row of the logs (progress.csv, TensorBoard)."""
        if self.returns:
            self.logger.record("rollout/ep_rew_mean", sum(self.returns) / len(self.returns))
            self.logger.record("rollout/ep_len_mean", sum(self.lengths) / len(self.lengths))
        for key, tag in EVAL_TAGS.items():
            if key in metrics:
                self.logger.record(tag, metrics[key])
        for tag, value in self.learner.stats().items():
            self.logger.record(tag, value)
        elapsed = max(self.elapsed(), 1e-9)
        self.logger.record("time/episodes", self.episodes)
        self.logger.record("time/total_timesteps", self.timesteps)
        self.logger.record("time/fps", int(self.timesteps / elapsed))
        self.logger.dump(step=self.timesteps)

    def keep_if_best(self, metrics: dict) -> None:
        """Save the learner as the run's best if `metrics` beat every earlier evaluation (the
        first of equals is kept); `best_metrics` then holds them, with the step and episode."""
        score = score_of(metrics)
        if self.best_score is not None and score <= self.best_score:
            return
        if self.run_dir is not None:
            self.learner.save_best(self.run_dir)  # first the file, then the record of it
        self.best_score = score
        self.best_metrics = {**metrics, "timesteps": self.timesteps, "episodes": self.episodes}

    def state(self) -> dict:
        """The counters a resumed run needs (JSON values): steps, episodes, the episode windows,
        the best evaluation so far; a checkpoint adds whether stop_at_optimal stopped the run."""
        return {
            "episodes": self.episodes,
            "timesteps": self.timesteps,
            "returns": list(self.returns),
            "lengths": list(self.lengths),
            "best_score": None if self.best_score is None else list(self.best_score),
            "best_metrics": self.best_metrics,
        }

    def restore(self, state: dict, where: Path | str) -> None:
        """Continue from a checkpoint's `state()`: the checkpoint is this run's last evaluation."""
        self.episodes = field(state, "episodes", int, where)
        self.timesteps = field(state, "timesteps", int, where)
        best, best_metrics = state.get("best_score"), state.get("best_metrics")
        returns = field(state, "returns", list, where)
        lengths = field(state, "lengths", list, where)
        window = min(self.episodes, EPISODE_WINDOW)  # what record_episode kept
        for key, values in (("returns", returns), ("lengths", lengths)):
            if len(values) != window:
                raise InputError(
                    f"{where}: checkpoint field {key} holds {len(values)} episodes, "
                    f"{window} expected (the last of {self.episodes})"
                )
        try:
            self.returns.extend(finite_numbers(returns, "returns", where))
            self.lengths.extend(
                int(x) for x in finite_numbers(lengths, "lengths", where, 1, self.timesteps)
            )
            self.best_score = (
                None if best is None else tuple(finite_numbers(best, "best_score", where))
            )
        except TypeError:
            raise InputError(
                f"{where}: checkpoint's episode windows or best score corrupt"
            ) from None
        if (best is None) != (best_metrics is None) or (best is not None and len(best) != 2):
            raise InputError(f"{where}: checkpoint field best_score does not match best_metrics")
        if best_metrics is not None and not isinstance(best_metrics, dict):
            raise InputError(f"{where}: checkpoint's best_metrics is not a mapping")
        self.best_metrics = best_metrics
        self.stop = field(state, "stop", bool, where)
        self.last_eval_step, self.last_eval_episodes = self.timesteps, self.episodes
        if self.budget.episodes is not None:
            self.bar.update(self.episodes)
        else:
            self.bar.update(self.timesteps)

    def steps_to_next_eval(self) -> int:
        """Environment steps until the next evaluation is due (0: due now, or never done).
        Evaluations fall on the multiples of `eval_every`: the first call of `at_step` at or
        after each multiple evaluates (a learner reports at its own boundaries: an episode's
        end, a vector step, a generation), so every learner on a world logs its evaluations at
        the same multiples, within one boundary, and a late one does not delay the next."""
        if self.last_eval_step is None:
            return 0
        next_multiple = (self.last_eval_step // self.eval_every + 1) * self.eval_every
        return max(next_multiple - self.timesteps, 0)

    def log(self, values: dict[str, float], step: int) -> None:
        """A row of its own in the logs at `step` (with `time/episodes`), between evaluations."""
        for tag, value in values.items():
            self.logger.record(tag, value)
        self.logger.record("time/episodes", self.episodes)
        self.logger.record("time/total_timesteps", step)
        self.logger.dump(step=step)

    def close(self) -> None:
        """Evaluate the final policy if the last evaluation is stale, then close the logs."""
        if self.last_eval_step != self.timesteps:
            self.evaluate()
        self.abort()

    def abort(self) -> None:
        """Close the progress bar and the logs without evaluating (Ctrl-C)."""
        self.bar.close()
        self.logger.close()
