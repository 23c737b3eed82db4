"""Evolutionary neural networks (`--algo es`): small MLP policies evolved by a genetic algorithm.

Seed 002 names "Evolutionary Neural Networks" as its most promising swing learner and says
nothing more; everything here is our choice, measured with benchmarks/evolution.py and
explained in agents/evolution/EVOLUTION.md. In short: an MLP (`hidden`, `activation`; one-hot
inputs on finite worlds, scaled Box inputs on the swing) whose flat float64 weights are the genome
(`agents/evolution/genome.py`: the network, its torch twin and `genome.npz`). Each generation every
genome plays `rollouts` episodes on the same seeds, the `elite` best survive unchanged, the
others are children of truncation (or tournament) selection with optional uniform `crossover`
and Gaussian mutation of scale `sigma` (on a schedule). Every rollout step counts as an
environment step; `workers` > 1 plays the population in processes with the same result bit for
bit. A checkpoint holds the population and the generator, so a resumed run continues bit for
bit.
"""

from __future__ import annotations

import math
import multiprocessing
import signal
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator

from agents import checkpoint
from agents.args import NON_NEGATIVE, POSITIVE, PROBABILITY, Args, setting
from agents.base import Budget, Learner
from agents.evolution.genome import (
    ACTIVATIONS,
    BEST_GENOME_FILE,
    FORMAT_VERSION,
    GENOME_FILE,
    MAX_GENOME_BYTES,
    Architecture,
    architecture_for,
    read_genome,
    torch_module,
)
from agents.monitor import TrainingMonitor
from agents.safe_load import load_npz
from agents.schedules import KINDS, checked_decay, schedule_from
from safeio import atomic
from safeio.errors import InputError
from safeio.reading import check_regular
from safeio.validate import Rule

FITNESS = ("return", "amplitude")
SELECTIONS = ("truncation", "tournament")
SCHEDULE = Rule("str", choices=KINDS)


# --- rollouts (in this process or in workers) ------------------------------------------------
@dataclass(frozen=True)
class RolloutConfig:
    arch: Architecture
    fitness: str
    max_steps: int | None


def episode_score(fitness: str, episode_return: float, info: dict, terminated: bool) -> float:
    if fitness == "return":
        return episode_return
    if terminated and info.get("over_the_top"):
        return abs(float(info["angle_deg"]))
    return float(info.get("amplitude_deg", 0.0))


def play(env: gym.Env, config: RolloutConfig, genome: np.ndarray, seeds) -> tuple:
    """Fitness of one genome: its mean score over one episode per seed.
    Returns (fitness, [(return, length), ...])."""
    arch = config.arch
    layers = arch.unflatten(genome)
    episodes, scores = [], []
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        ret, n = 0.0, 0
        while True:
            action = int(arch.act(layers, obs)[0])
            obs, reward, terminated, truncated, info = env.step(action)
            ret += float(reward)
            n += 1
            if terminated or truncated or (config.max_steps is not None and n >= config.max_steps):
                break
        episodes.append((ret, n))
        scores.append(episode_score(config.fitness, ret, info, terminated))
    return float(np.mean(scores)), episodes


_WORKER: dict[str, Any] = {}


def _worker_init(entry_point: str, kwargs: dict, config: RolloutConfig) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    import envs  # noqa: F401  (registers the worlds, as in the parent)

    _WORKER["env"] = load_env_creator(entry_point)(**kwargs)
    _WORKER["config"] = config


def _worker_play(task: tuple[np.ndarray, list[int]]) -> tuple:
    genome, seeds = task
    return play(_WORKER["env"], _WORKER["config"], genome, seeds)


def rollout_seeds(seed: int, generation: int, k: int) -> list[int]:
    """The `k` reset seeds every genome of `generation` plays."""
    return [int(s) for s in np.random.SeedSequence([seed, generation]).generate_state(k)]


# --- the learner ---------------------------------------------------------------------------------
MAX_WORKERS = 1024
MAX_ROLLOUTS = 100_000  # episodes per genome per generation
# population x weights per genome: half of what a genome file may unpack to (float64), so the
# checkpoint of any run that starts can be read back.
MAX_POPULATION_WEIGHTS = MAX_GENOME_BYTES // 16


def count(default: int | None, high: int) -> Any:
    """A setting that counts from 1 to `high` (or is None, when that is its default)."""
    rule = Rule("int", 1, high, optional=default is None)
    return setting(default, rule, f"must be an integer from 1 to {high}")


def layer_sizes(value: Any) -> bool:
    """A list of layer sizes, or one size (one layer), each an integer >= 1."""
    sizes = [value] if isinstance(value, int) and not isinstance(value, bool) else value
    return isinstance(sizes, list | tuple) and all(
        isinstance(h, int) and not isinstance(h, bool) and h >= 1 for h in sizes
    )


@dataclass(frozen=True)
class ESArgs(Args):
    """The GA's settings (agents/evolution/EVOLUTION.md has the reasons for the defaults)."""

    population: int = setting(32, Rule("int", 2))  # genomes per generation
    elite: int = setting(2, Rule("int", 0))  # copied unchanged into the next generation
    selection: str = setting("truncation", Rule("str", choices=SELECTIONS))  # picks the parents
    parents: int = setting(8, Rule("int", 1))  # truncation: parents are drawn from the best ones
    tournament_size: int = count(3, MAX_ROLLOUTS)  # tournament: a parent is the best of this many
    crossover: float = setting(0.0, PROBABILITY)  # chance a child is a uniform crossover of two
    init_scale: float = setting(1.0, POSITIVE)  # initial weights N(0, init_scale^2 / fan_in)
    sigma: float = setting(0.3, POSITIVE)  # mutation step: sigma * N(0, 1) on a gene
    mutation_rate: float = setting(1.0, Rule("number", 0.0, 1.0, low_open=True))  # genes changed
    sigma_schedule: str = setting("exponential", SCHEDULE)  # sigma over generations
    sigma_end: float = setting(0.02, NON_NEGATIVE)  # the schedule's end
    sigma_decay: float = setting(0.98, NON_NEGATIVE)  # exponential: per generation; linear: count
    rollouts: int = count(1, MAX_ROLLOUTS)  # episodes per genome per generation
    fitness: str = setting("return", Rule("str", choices=FITNESS))  # amplitude: the swing's
    rollout_steps: int | None = count(None, 2**31 - 1)  # a rollout's cap; None: the world's
    # the hidden layers' sizes (one int: one layer), and their activation
    hidden: int | list[int] = setting([16], layer_sizes, "expected a list of positive layer sizes")
    activation: str = setting("relu", Rule("str", choices=ACTIVATIONS))
    # Box: a multiplier, or a list for the first dimensions; None = 1 (`architecture_for`)
    obs_scale: float | list[float] | None = None
    workers: int = count(1, MAX_WORKERS)  # processes playing the population (the same result)

    def check(self) -> None:
        super().check()
        if self.elite >= self.population:
            raise InputError(
                f"--hp elite={self.elite}: must be less than population={self.population}"
            )
        if self.parents > self.population:
            raise InputError(
                f"--hp parents={self.parents}: must be at most population={self.population}"
            )
        checked_decay(self, "sigma")


class Evolution(Learner):
    """`--algo es`: a GA over the weights of a small MLP policy (module docstring)."""

    algo = "es"
    args_class = ESArgs
    args: ESArgs
    checkpoint_file = GENOME_FILE

    def __init__(self, env: gym.Env, hyperparams: Mapping[str, Any], seed: int):
        super().__init__(env, hyperparams, seed)
        args = self.args
        self.arch = architecture_for(env, args.hidden, args.activation, args.obs_scale)
        if args.population * self.arch.n_params > MAX_POPULATION_WEIGHTS:
            raise InputError(
                f"--hp population={args.population}: {args.population} genomes of "
                f"{self.arch.n_params} weights is over {MAX_POPULATION_WEIGHTS} in all "
                "(a smaller population or hidden)"
            )
        from envs.evaluation import finite_world

        if args.fitness == "amplitude" and finite_world(env) is not None:
            raise InputError("--hp fitness=amplitude: only for the swing (mazes score returns)")
        self.sigma_at = schedule_from(args, "sigma")
        self.config = RolloutConfig(self.arch, args.fitness, args.rollout_steps)
        self.genomes = np.stack(
            [self.arch.init_genome(self.rng, args.init_scale) for _ in range(args.population)]
        )
        self.best = self.genomes[0].copy()
        self.best_fitness = math.nan
        self.mean_fitness = math.nan
        self.generation = 0  # generations evaluated so far
        self.env_steps = 0

    # -- protocol ---------------------------------------------------------------------------
    def learn(self, budget: Budget, monitor: TrainingMonitor) -> None:
        pool = self._pool() if self.args.workers > 1 else None
        try:
            while not budget.exhausted(monitor.episodes, monitor.timesteps):
                fitness, episodes = self._evaluate(pool, self.generation)
                for ret, length in episodes:
                    monitor.record_episode(ret, length)
                    self.env_steps += length
                self._select(fitness)
                if not self._report(monitor, budget):
                    break
        finally:
            if pool is not None:
                pool.terminate()
                pool.join()

    def policy(self):
        arch, layers = self.arch, self.arch.unflatten(self.best.copy())

        single = 0 if arch.obs_kind == "discrete" else 1  # ndim of one observation

        def act(obs):
            actions = arch.act(layers, obs)
            return actions if np.ndim(obs) > single else actions[0]

        return act

    def torch_policy(self):
        """The best genome as a torch module: float32 observations (B, n_obs), or state indices
        as a float32 column (B, 1), to int64 actions (B,), equal to `policy()`'s."""
        return torch_module(self.arch, self.best)

    def stats(self) -> dict[str, float]:
        return {
            "evolution/best_fitness": self.best_fitness,
            "evolution/mean_fitness": self.mean_fitness,
            "evolution/sigma": self.sigma_at(max(self.generation - 1, 0)),
            "evolution/generation": float(self.generation),
        }

    def save(self, run_dir: Path, monitor_state: dict | None = None) -> None:
        self._write(Path(run_dir) / GENOME_FILE, monitor_state)

    def save_best(self, run_dir: Path) -> None:
        self._write(Path(run_dir) / BEST_GENOME_FILE)

    def load(self, run_dir: Path, name: str = GENOME_FILE, arrays: dict | None = None) -> None:
        arch, genome, meta = read_genome(Path(run_dir) / name, self.arch, arrays)
        self.best = genome
        self.best_fitness = meta["fitness"]
        self.generation = meta["generation"]

    def load_best(self, run_dir: Path) -> None:
        self.load(run_dir, BEST_GENOME_FILE)

    def training_state(self) -> dict:
        return {
            **super().training_state(),
            "env_steps": self.env_steps,
            "mean_fitness": self.mean_fitness,
        }

    def resume(self, run_dir: Path) -> dict:
        """The checkpoint's best genome, whole population, generator and counters."""
        path = Path(run_dir) / GENOME_FILE
        check_regular(path, missing="no genome in this run")
        arrays = load_npz(path, MAX_GENOME_BYTES, "genome")  # read once: genome and state
        self.load(run_dir, arrays=arrays)
        state = checkpoint.from_array(arrays.get(checkpoint.NPZ_KEY), path)
        population = arrays.get("population")
        if (
            population is None
            or population.shape != self.genomes.shape
            or population.dtype != np.float64
        ):
            raise InputError(f"{path}: checkpoint's population does not fit this run's")
        if not np.isfinite(population).all():
            raise InputError(f"{path}: checkpoint's population holds NaN or infinite weights")
        self.genomes = population.copy()
        learner = state["learner"]
        self.restore_training_state(learner, path)
        self.env_steps = checkpoint.counter(
            learner, "env_steps", path, state["monitor"]["timesteps"]
        )
        self.mean_fitness = checkpoint.finite(learner, "mean_fitness", path)
        return state

    # -- internals --------------------------------------------------------------------------
    def _pool(self):
        spec = self.env.unwrapped.spec
        if spec is None or spec.entry_point is None:
            raise InputError("--hp workers: needs a world built from a spec (envs.make)")
        context = multiprocessing.get_context("spawn")
        return context.Pool(
            self.args.workers,
            initializer=_worker_init,
            initargs=(spec.entry_point, dict(spec.kwargs), self.config),
        )

    def _evaluate(self, pool, generation: int) -> tuple[np.ndarray, list]:
        seeds = rollout_seeds(self.seed, generation, self.args.rollouts)
        if pool is None:
            results = [play(self.env, self.config, g, seeds) for g in self.genomes]
        else:
            tasks = [(g, seeds) for g in self.genomes]
            chunk = max(1, math.ceil(len(tasks) / (4 * self.args.workers)))
            results = pool.map(_worker_play, tasks, chunksize=chunk)
        fitness = np.array([f for f, _ in results], dtype=np.float64)
        episodes = [e for _, eps in results for e in eps]
        return fitness, episodes

    def _select(self, fitness: np.ndarray) -> None:
        """Rank, keep the elite, breed the rest (module docstring, steps 2-4)."""
        rank = np.argsort(-fitness, kind="stable")
        self.best = self.genomes[rank[0]].copy()
        self.best_fitness = float(fitness[rank[0]])
        self.mean_fitness = float(fitness.mean())
        args = self.args
        sigma = self.sigma_at(self.generation)
        self.generation += 1
        n_children = args.population - args.elite
        children = np.empty((n_children, self.arch.n_params))
        for i in range(n_children):
            child = self.genomes[self._pick(rank, fitness)].copy()
            if args.crossover > 0 and self.rng.random() < args.crossover:
                other = self.genomes[self._pick(rank, fitness)]
                mask = self.rng.random(child.shape) < 0.5
                child[mask] = other[mask]
            noise = sigma * self.rng.standard_normal(child.shape)
            if args.mutation_rate < 1.0:
                noise[self.rng.random(child.shape) >= args.mutation_rate] = 0.0
            child += noise
            children[i] = child
        self.genomes = np.concatenate([self.genomes[rank[: args.elite]], children])

    def _pick(self, rank: np.ndarray, fitness: np.ndarray) -> int:
        args = self.args
        if args.selection == "truncation":
            return int(rank[self.rng.integers(args.parents)])
        drawn = self.rng.integers(args.population, size=args.tournament_size)
        # The best drawn; among equals the one ranked first (the stable order of `rank`).
        position = np.empty(args.population, dtype=np.int64)
        position[rank] = np.arange(args.population)
        return int(drawn[np.argmin(position[drawn])])

    def _report(self, monitor: TrainingMonitor, budget: Budget) -> bool:
        """Hand the step count to the monitor (which evaluates, logs and checkpoints when
        due) and make sure this generation's `stats()` are logged. The monitor logs them at its
        evaluations only: it evaluates when `eval_every` steps have passed, and at `close()`
        after the last generation; any other generation is logged here, in a row of its own."""
        due = self.env_steps - monitor.timesteps >= monitor.steps_to_next_eval()
        last = budget.exhausted(monitor.episodes, self.env_steps)
        if not due and not last:
            monitor.log(self.stats(), self.env_steps)
        return monitor.at_step(self.env_steps)

    def _write(self, path: Path, monitor_state: dict | None = None) -> None:
        extra = {}
        if monitor_state is not None:  # a checkpoint: all a resumed run needs
            extra[checkpoint.NPZ_KEY] = checkpoint.to_array(self.checkpoint_state(monitor_state))
            extra["population"] = self.genomes
        atomic.save_npz(
            path,
            genome=self.best,
            fitness=np.float64(self.best_fitness),
            generation=np.int64(self.generation),
            version=np.int64(FORMAT_VERSION),
            **self.arch.to_arrays(),
            **extra,
        )
