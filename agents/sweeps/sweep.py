"""Hyperparameter sweeps: Optuna's TPE sampler proposes settings, Ray Tune runs the trials
wherever Ray has CPUs (a local Ray, or a cluster), a scheduler prunes the trials whose
evaluation curve falls behind. `sweep.py` is the CLI; `run_sweep(SweepConfig)` the library call.

Each trial trains `algo` on `env` with the world's preset plus the sampled settings, once per
seed, through `agents.runs.training.run_training`: each seed is a normal run directory
(`sweeps/<name>/trials/trial-<id>/seed-<S>/`: config.yml, TensorBoard, eval.json), which
`evaluate.py` and TensorBoard read as any run. After every evaluation the trial reports to Tune
the world's quality measure (`optimality_ratio`, `cost_ratio` where actions cost differently,
the swing's `amplitude_ratio`), which the pruner compares across trials, and the running
objective. A resumed sweep reads its completed trials back from the JSON Tune wrote (nothing of
Ray's pickled state is loaded) and gives them to the sampler as evaluated points.

Objectives (over the trial's seeds, `OBJECTIVES`): `steps_to_optimal` (mean environment steps
until the greedy policy is optimal, each run stopping there; a run that never gets there counts
twice its steps), `final` (mean quality of the policy a run ends with), `best` (mean quality of
its best evaluated policy).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from agents.monitor import TrainingMonitor, is_optimal
from agents.runs.run_config import resolve_config
from agents.runs.training import RunResult, TrainingHooks, run_training
from agents.sweeps.search_space import Dimension
from envs.kinds import KINDS
from safeio.errors import InputError
from safeio.reading import check_regular, file_kind

MAX_TUNE_FILE_BYTES = 64 * 2**20  # a trial's params.json, result.json, Tune's state: kilobytes

# objective -> whether larger is better
OBJECTIVES = {"steps_to_optimal": False, "final": True, "best": True}
SWEEP_FILE = "sweep.yml"  # the sweep's own settings, which `--resume` reads back
TRIALS_DIR = "trials"  # sweeps/<name>/trials/trial-<id>/: Tune's records and the seeds' runs
PRUNERS = ("asha", "median", "none")


@dataclass(frozen=True)
class SweepConfig:
    """One sweep: what is searched, over which seeds, judged how, and where it is written."""

    algo: str
    env: str
    trials: int
    seeds: tuple[int, ...]
    objective: str
    space: dict[str, Dimension]
    directory: Path  # sweeps/<name>
    hp: dict = field(default_factory=dict)  # fixed settings on top of the preset
    env_kwargs: dict = field(default_factory=dict)
    episodes: int | None = None
    timesteps: int | None = None
    concurrent: int = 0  # trials at once (0: as many as Ray has CPUs)
    pruner: str = "asha"
    grace: int = 3  # evaluations every trial gets before the pruner may stop it
    sampler_seed: int = 0

    @property
    def maximize(self) -> bool:
        return OBJECTIVES[self.objective]

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["seeds"] = list(self.seeds)
        d["directory"] = str(self.directory)
        d["space"] = {name: dim.as_dict() for name, dim in self.space.items()}
        return d


def quality(metrics: dict) -> float:
    """The world's measure of how good a policy is, 1 at the optimum (the swing: the share of
    its reference controller's amplitude)."""
    for key in ("cost_ratio", "optimality_ratio", "amplitude_ratio"):
        if key in metrics:
            return float(metrics[key])
    return 0.0


@dataclass
class SeedOutcome:
    seed: int
    final: float
    best: float
    steps_to_optimal: float  # twice the run's steps if it never got there
    timesteps: int
    optimal: bool


def outcome(seed: int, result: RunResult, first_optimal: int | None) -> SeedOutcome:
    best = quality(result.best or {})
    steps = float(first_optimal) if first_optimal is not None else 2.0 * max(result.timesteps, 1)
    return SeedOutcome(seed, quality(result.metrics or {}), best, steps, result.timesteps,
                       first_optimal is not None)  # fmt: skip


def objective_of(outcomes: list[SeedOutcome], objective: str) -> float:
    values = [getattr(o, objective) for o in outcomes]
    return float(sum(values) / len(values)) if values else math.nan


class TuneReporter(TrainingHooks):
    """Reports every evaluation of one seed's run to Ray Tune: the quality (the pruner's
    curve), the running objective (finished seeds and this one so far), and the step count."""

    def __init__(self, sweep: SweepConfig, done: list[SeedOutcome], seed: int):
        self.sweep, self.done, self.seed = sweep, done, seed
        self.first_optimal: int | None = None
        self.best = 0.0

    def after_eval(self, monitor: TrainingMonitor, metrics: dict) -> None:
        from ray import tune

        q = quality(metrics)
        self.best = max(self.best, q)
        if self.first_optimal is None and is_optimal(metrics):
            self.first_optimal = monitor.timesteps
        steps = self.first_optimal if self.first_optimal is not None else 2 * monitor.timesteps
        now = SeedOutcome(self.seed, q, self.best, float(steps), monitor.timesteps, False)
        tune.report(
            {
                "quality": q,
                "objective": objective_of([*self.done, now], self.sweep.objective),
                "seed": self.seed,
                "timesteps": monitor.timesteps,
                "complete": False,
            }
        )


def run_trial(params: dict[str, Any], sweep: SweepConfig) -> None:
    """One trial (a Ray Tune function trainable): every seed of the sweep with `params` on top
    of the world's preset; the last report carries the trial's objective, `complete`."""
    from ray import tune

    # The seeds' runs go straight into the sweep's directory (Tune stages its own records in a
    # local session directory and copies them over when the trial ends).
    trial_id = tune.get_context().get_trial_id()
    trial_dir = sweep.directory / TRIALS_DIR / f"trial-{trial_id}"  # (absolute: run_sweep)
    done: list[SeedOutcome] = []
    for seed in sweep.seeds:
        config = resolve_config(
            sweep.algo, sweep.env, seed=seed, hp={**sweep.hp, **params},
            env_kwargs=sweep.env_kwargs, episodes=sweep.episodes, timesteps=sweep.timesteps,
        )  # fmt: skip
        if sweep.objective == "steps_to_optimal":
            config = config.replace(stop_at_optimal=True)
        run_dir = trial_dir / f"seed-{seed}"
        if run_dir.exists():  # a retried trial starts its seeds afresh
            shutil.rmtree(run_dir)
        run_dir.mkdir(parents=True)
        reporter = TuneReporter(sweep, done, seed)
        result = run_training(config, run_dir, hooks=[reporter])
        done.append(outcome(seed, result, reporter.first_optimal))
    tune.report(
        {
            "quality": done[-1].final,
            "objective": objective_of(done, sweep.objective),
            "seed": sweep.seeds[-1],
            "timesteps": sum(o.timesteps for o in done),
            "complete": True,
            "optimal_runs": sum(o.optimal for o in done),
        }
    )


def check_sweep(sweep: SweepConfig) -> None:
    """Everything a user can get wrong, before Ray starts: the world, the budget, the fixed
    settings with a point of the space (`resolve_config` checks them as train.py would)."""
    if sweep.objective not in OBJECTIVES:
        raise InputError(f"--objective {sweep.objective}: one of {', '.join(OBJECTIVES)}")
    if sweep.pruner not in PRUNERS:
        raise InputError(f"--pruner {sweep.pruner}: one of {', '.join(PRUNERS)}")
    if sweep.trials < 1 or not sweep.seeds:
        raise InputError("--trials and --seeds: at least one each")
    both = sorted(set(sweep.hp) & set(sweep.space))
    if both:
        raise InputError(f"--hp {both[0]}: also in the search space (drop one)")
    sample = {name: dim.corners()[0] for name, dim in sweep.space.items()}
    config = resolve_config(sweep.algo, sweep.env, seed=sweep.seeds[0], hp={**sweep.hp, **sample},
                            env_kwargs=sweep.env_kwargs, episodes=sweep.episodes,
                            timesteps=sweep.timesteps)  # fmt: skip
    kind = KINDS.get(config.env.partition(":")[0])
    if sweep.objective == "steps_to_optimal" and kind is not None and not kind.reaches_optimum:
        raise InputError("--objective steps_to_optimal: the swing has no optimum to reach; "
                         "use final or best")  # fmt: skip


def scheduler(sweep: SweepConfig):
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler, MedianStoppingRule

    if sweep.pruner == "asha":
        return ASHAScheduler(time_attr="training_iteration", metric="quality", mode="max",
                             max_t=1 << 30, grace_period=sweep.grace)  # fmt: skip
    if sweep.pruner == "median":
        return MedianStoppingRule(time_attr="training_iteration", metric="quality", mode="max",
                                  grace_period=sweep.grace, min_samples_required=3)  # fmt: skip
    return FIFOScheduler()


def tuner(sweep: SweepConfig, earlier: list[TrialRecord]):
    """The Ray Tune `Tuner` of the sweep's remaining trials; Optuna's sampler starts from the
    `earlier` completed trials (a resumed sweep), told their objectives."""
    import optuna
    from ray import tune
    from ray.tune.logger import CSVLoggerCallback, JsonLoggerCallback
    from ray.tune.search import ConcurrencyLimiter
    from ray.tune.search.optuna import OptunaSearch

    search = OptunaSearch(
        space={name: dim.optuna() for name, dim in sweep.space.items()},
        metric="objective",
        mode="max" if sweep.maximize else "min",
        sampler=optuna.samplers.TPESampler(seed=sweep.sampler_seed + len(earlier)),
        points_to_evaluate=[t.params for t in earlier] or None,
        evaluated_rewards=[t.objective for t in earlier] or None,
    )
    if sweep.concurrent:
        search = ConcurrencyLimiter(search, max_concurrent=sweep.concurrent)
    return tune.Tuner(
        tune.with_parameters(run_trial, sweep=sweep),
        tune_config=tune.TuneConfig(
            search_alg=search,
            scheduler=scheduler(sweep),
            num_samples=sweep.trials - len(earlier),
            trial_dirname_creator=lambda trial: f"trial-{trial.trial_id}",
        ),
        run_config=tune.RunConfig(
            name=TRIALS_DIR,
            storage_path=str(sweep.directory.resolve()),
            failure_config=tune.FailureConfig(max_failures=2),  # a dead worker: retried
            callbacks=[JsonLoggerCallback(), CSVLoggerCallback()],  # our runs log themselves
            verbose=1,
        ),
    )


@dataclass
class TrialRecord:
    """How one trial ended: `status` completed, stopped (pruned, or cut off by an interrupted
    sweep) or failed (after its retries)."""

    trial: str
    params: dict
    status: str
    objective: float | None
    quality: float | None
    evaluations: int
    path: str
    error: str = ""
    failures: int = 0  # times its worker died and Tune ran it again


def read_failures(root: Path) -> dict[str, int]:
    """trial id -> how often Tune restarted it, from the JSON of Tune's latest experiment
    state (its pickled members are left alone)."""
    states = sorted(root.glob("experiment_state-*.json"))
    try:
        if states:
            check_regular(states[-1], MAX_TUNE_FILE_BYTES)  # (a FIFO would block the read)
        doc = json.loads(states[-1].read_text()) if states else {}
        failures = {}
        for entry in doc.get("trial_data", []):
            info, run = (json.loads(part) for part in entry)
            failures[str(info["trial_id"])] = int(run.get("num_failures", 0))
        return failures
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return {}


def read_trial(path: Path) -> TrialRecord | None:
    """A trial's record from the JSON Tune wrote beside it (params.json, result.json): data,
    never unpickled. None where the trial had not started."""
    try:
        check_regular(path / "params.json", MAX_TUNE_FILE_BYTES)  # (a FIFO would block)
        params = json.loads((path / "params.json").read_text())
        results = path / "result.json"
        if results.exists():
            check_regular(results, MAX_TUNE_FILE_BYTES)
        lines = results.read_text().splitlines() if results.exists() else []
        last = json.loads(lines[-1]) if lines else {}
    except (OSError, ValueError):
        return None
    if not isinstance(params, dict) or not isinstance(last, dict):
        return None
    error = path / "error.txt"
    status = "completed" if last.get("complete") else "failed" if error.exists() else "stopped"
    message = ""  # a completed trial with an error was retried after it (a dead worker)
    if error.exists() and file_kind(error) is None and error.stat().st_size <= MAX_TUNE_FILE_BYTES:
        message = (error.read_text(errors="replace").strip().splitlines() or [""])[-1][:200]
    return TrialRecord(
        trial=path.name.removeprefix("trial-"), params=params, status=status,
        objective=last.get("objective"), quality=last.get("quality"),
        evaluations=int(last.get("training_iteration", 0)), path=str(path), error=message,
    )  # fmt: skip


def read_trials(sweep: SweepConfig) -> list[TrialRecord]:
    """Every trial of the sweep so far, in the order they were made."""
    root = sweep.directory / TRIALS_DIR
    paths = sorted(root.glob("trial-*"), key=lambda p: p.stat().st_mtime) if root.is_dir() else []
    trials = [r for r in map(read_trial, paths) if r is not None]
    failures = read_failures(root)
    for t in trials:
        t.failures = failures.get(t.trial, 0)
    return trials


def _fit_noting_ctrl_c(tuner_) -> bool:
    """`tuner_.fit()`; True if a Ctrl-C ended it. Tune replaces the SIGINT handler while it
    runs and, on a Ctrl-C, puts back the one it found: ours, whose return marks the interrupt
    (a trial pruned by the scheduler is stopped too, but not interrupted)."""
    import signal

    if threading.current_thread() is not threading.main_thread():
        tuner_.fit()
        return False
    before = signal.getsignal(signal.SIGINT)

    def put_back(sig, frame):  # a Ctrl-C after Tune's: the caller's own handling
        signal.signal(signal.SIGINT, before)
        signal.raise_signal(signal.SIGINT)

    signal.signal(signal.SIGINT, put_back)
    try:
        tuner_.fit()
        return signal.getsignal(signal.SIGINT) is put_back
    finally:
        signal.signal(signal.SIGINT, before)


def run_sweep(sweep: SweepConfig) -> tuple[list[TrialRecord], bool]:
    """Run the sweep's trials on the Ray the caller connected to, after those it completed
    already (a resumed sweep); returns every trial, and whether a Ctrl-C stopped the sweep.
    The caller writes the report (`agents.sweeps.sweep_report.write_report`)."""
    started = time.perf_counter()
    sweep = dataclasses.replace(sweep, directory=sweep.directory.resolve())  # (for the workers)
    earlier = [t for t in read_trials(sweep) if t.status == "completed"]
    interrupted = False
    if len(earlier) < sweep.trials:
        interrupted = _fit_noting_ctrl_c(tuner(sweep, earlier))
    trials = read_trials(sweep)
    for t in trials:  # what a worker's death looks like to the user: named, not hidden
        if t.status == "failed":
            print(f"trial {t.trial} failed: {t.error}")
        elif t.failures:
            print(f"trial {t.trial}: its worker died {t.failures} time(s); rerun, {t.status}")
    print(f"{len(trials)} trials in {time.perf_counter() - started:.0f} s")
    return trials, interrupted
