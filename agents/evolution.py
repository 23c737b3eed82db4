"""Evolutionary neural networks (`--algo es`): small MLP policies evolved by a genetic algorithm.

Seed 002 names "Evolutionary Neural Networks" in its abstract as the study's most promising
learner for the swing ("implemented for solely parametric, and combined parametric and
rotational pumping"), and says nothing more: no network, input encoding, operators, fitness or
budget. Everything below is therefore our choice, made for these worlds and measured with
benchmarks/evolution.py:

**Policy.** An MLP (`hidden`, default one layer of 16 `relu` units; `activation=tanh`) maps an
observation to one output per action; the action is the argmax (the first one on ties).
Inputs: a Box observation flattened and multiplied by fixed constants (`obs_scale`; the swing
preset divides the angle by 0.5 rad and the rate by 1.25 rad/s, so a 30-degree swing gives
inputs of about +-1, and leaves the posture in [0, 1]); a finite world's state index one-hot
encoded (as `envs.observations` and SB3 do), whose first layer has no bias (it would be
redundant there, and a shared bias couples the states: learnt against an action where it is
wrong, it keeps that action out everywhere). The network computes in float64: in numpy during
rollouts and for `policy()`, in torch for export (`torch_policy`: the same layers on the same
float64 numbers, float32 observations in, int64 actions out), so both pick the same actions.
Why relu: with tanh, inputs of about +-1 and N(0, 1/fan_in) weights the units stay near their
linear range, and a linear policy cannot pump parametrically (a half-plane of (angle, rate)
switches twice per swing period, standing pumping four times); tanh runs with sigma 0.3 sat
at 0.45-0.6 of the reference amplitude after 25 generations where relu ones reached it (tanh
with sigma 1 did too, on 3 of 4 seeds).

**Genome.** The flat float64 vector of the layers' weights and biases (`Architecture`: each
layer's (out, in) weight matrix row-major, then its bias, as `torch.nn.Linear` holds them).
Initial genomes: every weight and bias N(0, init_scale^2 / fan_in).

**Generation.** A simple GA in the manner of Such et al. (2017), "Deep Neuroevolution":
1. every genome plays `rollouts` seeded episodes; its fitness is their mean return (the swing's
   reward is the change of mechanical energy, so that is the energy gained), or with
   `fitness=amplitude` their mean final amplitude (`info["amplitude_deg"]`, the last half
   swing; an episode ended over the top scores the angle it reached). All genomes of a
   generation play the same reset seeds, derived from the run seed and the generation number
   (common random numbers: a genome is compared with its rivals on the same starts, and a run
   is reproducible);
2. the genomes are ranked by fitness (stable sort: ties keep population order, elites first);
3. the `elite` best are copied unchanged into the next generation. They play the new seeds
   there too, so a genome that was lucky on one set of starts does not stay on top;
4. the other places go to children: a parent chosen by truncation selection (uniformly among
   the `parents` best) or, with `selection=tournament`, the best of `tournament_size` genomes
   drawn at random; with probability `crossover` a second parent is chosen the same way and the
   child takes each gene from either (uniform crossover); then Gaussian mutation adds
   sigma * N(0, 1) to each gene with probability `mutation_rate` (default 1: every gene).
sigma follows a schedule over generations (`sigma_schedule` constant | linear | exponential,
`sigma_end`, `sigma_decay`, as `agents.schedules`): on the swing wide steps find the pumping
rhythm and smaller ones tune its timing; the maze preset keeps it constant.

Why a GA with truncation and elitism, not CMA-ES or OpenAI-ES (pycma is not installed either):
the fitness is that of a discrete-action rollout, flat almost everywhere in the weights (many
weight vectors give the same action sequence), where ranking needs no gradient estimate or
step-size adaptation to keep moving, and in a deterministic world elitism never loses the best
policy found. Crossover is off by default: the genes of two networks need not line up (hidden
units can be permuted), so swapping them rarely helps; it is there to try (`crossover=0.5`).
Sparse mutation (`mutation_rate`) is for one-hot inputs, where each state has its own weights:
changing 5% of them changes the action of about one state per child, not of all of them.

**Budget.** Every rollout step counts as an environment step and every rollout as an episode
(`monitor.record_episode`); the budget is checked between generations, so a run may pass it by
less than one generation. After each generation the learner reports `monitor.at_step(total
steps)` (evaluation, logging and checkpoint when due), and that generation's
`evolution/best_fitness`, `evolution/mean_fitness`, `evolution/sigma` and
`evolution/generation` go to the logs (progress.csv, TensorBoard) whether or not it was
evaluated. `rollout_steps` caps the rollouts' length (training only: evaluation plays the
world's whole episode).

**Parallelism.** `workers` > 1 evaluates the population in that many processes (multiprocessing,
`spawn` context: no forked copy of torch's threads), each rebuilding the world from its spec.
A genome's fitness depends only on the genome and the generation's seeds, and results come back
in population order, so a run is the same bit for bit whatever the number of workers.
"""

from __future__ import annotations

import math
import multiprocessing
import signal
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import load_env_creator

from agents.base import Budget, Learner
from agents.monitor import TrainingMonitor
from agents.schedules import KINDS, make_schedule
from envs import atomic
from envs.errors import InputError

GENOME_FILE = "genome.npz"
BEST_GENOME_FILE = "best_genome.npz"
FORMAT_VERSION = 1
ACTIVATIONS = ("tanh", "relu")
FITNESS = ("return", "amplitude")
SELECTIONS = ("truncation", "tournament")


# --- the network ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Architecture:
    """Layer sizes (inputs, hidden..., outputs), activation and input encoding of an MLP policy.

    `obs_kind` is `discrete` (the input is a state index, one-hot encoded over `sizes[0]`
    states) or `box` (the flattened observation times `obs_scale`).
    """

    sizes: tuple[int, ...]
    activation: str
    obs_kind: str
    obs_scale: tuple[float, ...]

    @property
    def shapes(self) -> list[tuple[int, int]]:
        return [(n_out, n_in) for n_in, n_out in zip(self.sizes[:-1], self.sizes[1:], strict=True)]

    def has_bias(self, layer: int) -> bool:
        """On a one-hot input the first layer's bias is redundant (each state has its own
        weight column), and a shared one couples the states: a bias against one action, learnt
        where it is wrong, makes it hard to pick anywhere. So that layer has none."""
        return layer > 0 or self.obs_kind != "discrete"

    def layer_sizes(self, layer: int) -> int:
        n_out, n_in = self.shapes[layer]
        return n_out * n_in + (n_out if self.has_bias(layer) else 0)

    @property
    def n_params(self) -> int:
        return sum(self.layer_sizes(k) for k in range(len(self.shapes)))

    def unflatten(self, genome: np.ndarray) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """The genome as [(weight (out, in), bias (out,) or None), ...], views into it."""
        layers, i = [], 0
        for k, (n_out, n_in) in enumerate(self.shapes):
            w = genome[i : i + n_out * n_in].reshape(n_out, n_in)
            i += n_out * n_in
            b = None
            if self.has_bias(k):
                b = genome[i : i + n_out]
                i += n_out
            layers.append((w, b))
        return layers

    def init_genome(self, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
        """Weights and biases N(0, scale^2 / fan_in)."""
        parts = []
        for k, (_, n_in) in enumerate(self.shapes):
            parts.append(rng.normal(0.0, scale / math.sqrt(n_in), self.layer_sizes(k)))
        return np.concatenate(parts)

    def inputs(self, obs: Any) -> np.ndarray:
        """A batch (B, n_in) of float64 network inputs for an observation or a batch of them."""
        if self.obs_kind == "discrete":
            states = np.asarray(obs, dtype=np.int64).reshape(-1)
            return np.eye(self.sizes[0], dtype=np.float64)[states]
        x = np.asarray(obs, dtype=np.float64).reshape(-1, self.sizes[0])
        return x * np.asarray(self.obs_scale, dtype=np.float64)

    def forward(self, layers, x: np.ndarray) -> np.ndarray:
        """Output of the network (B, n_actions) for inputs (B, n_in)."""
        for k, (w, b) in enumerate(layers):
            x = x @ w.T if b is None else x @ w.T + b
            if k < len(layers) - 1:
                x = np.tanh(x) if self.activation == "tanh" else np.maximum(x, 0.0)
        return x

    def act(self, layers, obs: Any) -> np.ndarray:
        """Greedy actions (int64, shape (B,)) for an observation or a batch."""
        if self.obs_kind == "discrete":
            # The first layer on a one-hot input is its weight column: the same numbers as the
            # product with the one-hot vector (that adds exact zeros), only sooner.
            states = np.asarray(obs, dtype=np.int64).reshape(-1)
            x = layers[0][0].T[states]  # no bias (has_bias)
            if len(layers) > 1:
                x = np.tanh(x) if self.activation == "tanh" else np.maximum(x, 0.0)
                x = self.forward(layers[1:], x)
            return x.argmax(axis=-1)
        return self.forward(layers, self.inputs(obs)).argmax(axis=-1)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "sizes": np.array(self.sizes, dtype=np.int64),
            "activation": np.array(self.activation),
            "obs_kind": np.array(self.obs_kind),
            "obs_scale": np.array(self.obs_scale, dtype=np.float64),
        }


def architecture_for(env: gym.Env, hp: dict[str, Any]) -> Architecture:
    """The MLP for `env`'s spaces and the hyperparameters (checked: InputError if bad)."""
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise InputError(f"--algo es: needs a discrete action space, got {env.action_space}")
    hidden = hp["hidden"]
    if isinstance(hidden, int) and not isinstance(hidden, bool):
        hidden = [hidden]
    if not isinstance(hidden, list | tuple) or not all(
        isinstance(h, int) and not isinstance(h, bool) and h >= 1 for h in hidden
    ):
        raise InputError(f"--hp hidden={hp['hidden']}: expected a list of positive layer sizes")
    activation = hp["activation"]
    if activation not in ACTIVATIONS:
        raise InputError(f"--hp activation={activation}: expected one of {', '.join(ACTIVATIONS)}")
    space = env.observation_space
    if isinstance(space, gym.spaces.Discrete):
        if hp["obs_scale"] is not None:
            raise InputError("--hp obs_scale: only for Box observations (states are one-hot)")
        n_in, kind, scale = int(space.n), "discrete", ()
    elif isinstance(space, gym.spaces.Box):
        n_in, kind = int(np.prod(space.shape)), "box"
        raw = 1.0 if hp["obs_scale"] is None else hp["obs_scale"]
        # A list scales the first dimensions (the rest stay as they are): the swing presets
        # scale angle and rate whatever the mode's number of posture inputs.
        values = list(raw) if isinstance(raw, list | tuple) else [raw] * n_in
        try:
            scale = tuple(float(v) for v in values) + (1.0,) * (n_in - len(values))
        except (TypeError, ValueError):
            raise InputError(f"--hp obs_scale={raw}: expected a number or a list") from None
        if len(values) > n_in or not all(math.isfinite(v) for v in scale):
            raise InputError(
                f"--hp obs_scale={raw}: expected a finite number or at most {n_in} of them "
                "(one per observation dimension)"
            )
    else:
        raise InputError(f"--algo es: needs a Discrete or Box observation space, got {space}")
    sizes = (n_in, *(int(h) for h in hidden), int(env.action_space.n))
    return Architecture(sizes, activation, kind, scale)


def torch_module(arch: Architecture, genome: np.ndarray):
    """The network of `genome` as a `torch.nn.Module`: float32 raw observations in (B, n_obs),
    or state indices (B, 1) for a finite world; int64 actions (B,) out, the argmax of float64
    outputs, so the actions equal the numpy policy's."""
    import torch
    from torch import nn

    class MLPPolicy(nn.Module):
        def __init__(self):
            super().__init__()
            self.discrete = arch.obs_kind == "discrete"
            layers: list[nn.Module] = []
            for k, (w, b) in enumerate(arch.unflatten(np.asarray(genome, dtype=np.float64))):
                # skip_init: no random initialisation, so torch's global generator is untouched
                linear = nn.utils.skip_init(
                    nn.Linear, w.shape[1], w.shape[0], bias=b is not None, dtype=torch.float64
                )
                with torch.no_grad():
                    linear.weight.copy_(torch.from_numpy(w.copy()))
                    if b is not None:
                        linear.bias.copy_(torch.from_numpy(b.copy()))
                layers.append(linear)
                if k < len(arch.sizes) - 2:
                    layers.append(nn.Tanh() if arch.activation == "tanh" else nn.ReLU())
            self.net = nn.Sequential(*layers)
            self.register_buffer("obs_scale", torch.tensor(arch.obs_scale, dtype=torch.float64))
            self.register_buffer("states", torch.arange(arch.sizes[0], dtype=torch.float64))

        def logits(self, obs: torch.Tensor) -> torch.Tensor:
            x = obs.to(torch.float64)
            if self.discrete:
                x = (x.reshape(-1, 1) == self.states).to(torch.float64)  # one-hot
            else:
                x = x.reshape(x.shape[0], -1) * self.obs_scale
            return self.net(x)

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            return self.logits(obs).argmax(dim=-1)

    return MLPPolicy().eval()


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
def _positive_int(hp: dict, key: str, minimum: int = 1) -> int:
    value = hp[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise InputError(f"--hp {key}={value}: must be an integer >= {minimum}")
    return value


def _number(hp: dict, key: str, low: float, high: float, low_open: bool = False) -> float:
    value = hp[key]
    ok = isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
    if ok:
        ok = (value > low if low_open else value >= low) and value <= high
    if not ok:
        if high == math.inf:
            wanted = f"a number > {low:g}" if low_open else f"a number >= {low:g}"
        else:
            wanted = f"a number in {'(' if low_open else '['}{low:g}, {high:g}]"
        raise InputError(f"--hp {key}={value}: must be {wanted}")
    return float(value)


class Evolution(Learner):
    """`--algo es`: a GA over the weights of a small MLP policy (module docstring)."""

    algo = "es"
    default_hyperparams = {
        "population": 32,
        "elite": 2,  # copied unchanged into the next generation
        "selection": "truncation",
        "parents": 8,  # truncation: children's parents are drawn from the best `parents`
        "tournament_size": 3,  # tournament: a parent is the best of this many
        "crossover": 0.0,  # probability a child is a uniform crossover of two parents
        "init_scale": 1.0,  # initial weights and biases N(0, init_scale^2 / fan_in)
        "sigma": 0.3,  # mutation step: sigma * N(0, 1) on a gene
        "mutation_rate": 1.0,  # fraction of the genes a mutation changes
        "sigma_schedule": "exponential",
        "sigma_end": 0.02,
        "sigma_decay": 0.98,  # exponential: factor per generation; linear: generations
        "rollouts": 1,  # episodes per genome per generation
        "fitness": "return",  # or amplitude (swing)
        "rollout_steps": None,  # cap on a training rollout's steps; None: the world's episode
        "hidden": [16],
        "activation": "relu",
        "obs_scale": None,  # Box: a multiplier, or a list for the first dimensions; None = 1
        "workers": 1,
    }

    def __init__(self, env: gym.Env, hyperparams: dict[str, Any], seed: int):
        super().__init__(env, hyperparams, seed)
        self.check_hyperparams(hyperparams)
        hp = self.hp
        self.arch = architecture_for(env, hp)
        self.population = _positive_int(hp, "population", 2)
        self.elite = _positive_int(hp, "elite", 0)
        if self.elite >= self.population:
            raise InputError(
                f"--hp elite={self.elite}: must be less than population={self.population}"
            )
        if hp["selection"] not in SELECTIONS:
            raise InputError(
                f"--hp selection={hp['selection']}: expected one of {', '.join(SELECTIONS)}"
            )
        self.parents = _positive_int(hp, "parents")
        if self.parents > self.population:
            raise InputError(
                f"--hp parents={self.parents}: must be at most population={self.population}"
            )
        self.tournament_size = _positive_int(hp, "tournament_size")
        self.crossover = _number(hp, "crossover", 0.0, 1.0)
        self.mutation_rate = _number(hp, "mutation_rate", 0.0, 1.0, low_open=True)
        if hp["sigma_schedule"] not in KINDS:
            raise InputError(
                f"--hp sigma_schedule={hp['sigma_schedule']}: expected one of {', '.join(KINDS)}"
            )
        sigma = _number(hp, "sigma", 0.0, math.inf, low_open=True)
        sigma_end = _number(hp, "sigma_end", 0.0, math.inf)
        sigma_decay = _number(hp, "sigma_decay", 0.0, math.inf)
        try:
            self.sigma_at = make_schedule(hp["sigma_schedule"], sigma, sigma_end, sigma_decay)
        except InputError as exc:
            raise InputError(f"--hp sigma_decay={sigma_decay}: {exc}") from None
        self.rollouts = _positive_int(hp, "rollouts")
        if hp["fitness"] not in FITNESS:
            raise InputError(f"--hp fitness={hp['fitness']}: expected one of {', '.join(FITNESS)}")
        from envs.evaluation import finite_world

        if hp["fitness"] == "amplitude" and finite_world(env) is not None:
            raise InputError("--hp fitness=amplitude: only for the swing (mazes score returns)")
        self.max_steps = None if hp["rollout_steps"] is None else _positive_int(hp, "rollout_steps")
        self.workers = _positive_int(hp, "workers")
        self.config = RolloutConfig(self.arch, hp["fitness"], self.max_steps)
        init_scale = _number(hp, "init_scale", 0.0, math.inf, low_open=True)
        self.genomes = np.stack(
            [self.arch.init_genome(self.rng, init_scale) for _ in range(self.population)]
        )
        self.best = self.genomes[0].copy()
        self.best_fitness = math.nan
        self.mean_fitness = math.nan
        self.generation = 0  # generations evaluated so far
        self.env_steps = 0

    # -- protocol ---------------------------------------------------------------------------
    def learn(self, budget: Budget, monitor: TrainingMonitor) -> None:
        pool = self._pool() if self.workers > 1 else None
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

    def save(self, run_dir: Path) -> None:
        self._write(Path(run_dir) / GENOME_FILE)

    def save_best(self, run_dir: Path) -> None:
        self._write(Path(run_dir) / BEST_GENOME_FILE)

    def load(self, run_dir: Path, name: str = GENOME_FILE) -> None:
        arch, genome, meta = read_genome(Path(run_dir) / name, expected=self.arch)
        self.best = genome
        self.best_fitness = meta["fitness"]
        self.generation = meta["generation"]

    def load_best(self, run_dir: Path) -> None:
        self.load(run_dir, BEST_GENOME_FILE)

    # -- internals --------------------------------------------------------------------------
    def _pool(self):
        spec = self.env.unwrapped.spec
        if spec is None or spec.entry_point is None:
            raise InputError("--hp workers: needs a world built from a spec (envs.make)")
        context = multiprocessing.get_context("spawn")
        return context.Pool(
            self.workers,
            initializer=_worker_init,
            initargs=(spec.entry_point, dict(spec.kwargs), self.config),
        )

    def _evaluate(self, pool, generation: int) -> tuple[np.ndarray, list]:
        seeds = rollout_seeds(self.seed, generation, self.rollouts)
        if pool is None:
            results = [play(self.env, self.config, g, seeds) for g in self.genomes]
        else:
            tasks = [(g, seeds) for g in self.genomes]
            chunk = max(1, math.ceil(len(tasks) / (4 * self.workers)))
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
        sigma = self.sigma_at(self.generation)
        self.generation += 1
        n_children = self.population - self.elite
        children = np.empty((n_children, self.arch.n_params))
        for i in range(n_children):
            child = self.genomes[self._pick(rank, fitness)].copy()
            if self.crossover > 0 and self.rng.random() < self.crossover:
                other = self.genomes[self._pick(rank, fitness)]
                mask = self.rng.random(child.shape) < 0.5
                child[mask] = other[mask]
            noise = sigma * self.rng.standard_normal(child.shape)
            if self.mutation_rate < 1.0:
                noise[self.rng.random(child.shape) >= self.mutation_rate] = 0.0
            child += noise
            children[i] = child
        self.genomes = np.concatenate([self.genomes[rank[: self.elite]], children])

    def _pick(self, rank: np.ndarray, fitness: np.ndarray) -> int:
        if self.hp["selection"] == "truncation":
            return int(rank[self.rng.integers(self.parents)])
        drawn = self.rng.integers(self.population, size=self.tournament_size)
        # The best drawn; among equals the one ranked first (the stable order of `rank`).
        position = np.empty(self.population, dtype=np.int64)
        position[rank] = np.arange(self.population)
        return int(drawn[np.argmin(position[drawn])])

    def _report(self, monitor: TrainingMonitor, budget: Budget) -> bool:
        """Hand the step count to the monitor (which evaluates, logs and checkpoints when
        due) and make sure this generation's `stats()` are logged. The monitor logs them at its
        evaluations only: it evaluates when `eval_every` steps have passed, and at `close()`
        after the last generation; any other generation is logged here, in a row of its own."""
        due = monitor.last_eval_step is None or (
            self.env_steps - monitor.last_eval_step >= monitor.eval_every
        )
        last = budget.exhausted(monitor.episodes, self.env_steps)
        if not due and not last:
            for tag, value in self.stats().items():
                monitor.logger.record(tag, value)
            monitor.logger.record("time/episodes", monitor.episodes)
            monitor.logger.record("time/total_timesteps", self.env_steps)
            monitor.logger.dump(step=self.env_steps)
        return monitor.at_step(self.env_steps)

    def _write(self, path: Path) -> None:
        atomic.save_npz(
            path,
            genome=self.best,
            fitness=np.float64(self.best_fitness),
            generation=np.int64(self.generation),
            version=np.int64(FORMAT_VERSION),
            **self.arch.to_arrays(),
        )


GENOME_KEYS = ("genome", "sizes", "activation", "obs_kind", "obs_scale", "version")


def read_genome(path: Path, expected: Architecture | None = None):
    """(Architecture, genome, {"fitness", "generation"}) from a `genome.npz`; InputError if it
    is missing, corrupt, or (given `expected`) of another architecture."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no genome in this run")
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in GENOME_KEYS if k not in data.files]
            if missing:
                raise InputError(f"{path}: corrupt genome (no {missing[0]})")
            arrays = {k: data[k] for k in data.files}
    except InputError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise InputError(f"{path}: corrupt genome ({exc.__class__.__name__})") from None
    try:
        version = int(arrays["version"])
        sizes = tuple(int(s) for s in arrays["sizes"].reshape(-1))
        arch = Architecture(
            sizes,
            str(arrays["activation"]),
            str(arrays["obs_kind"]),
            tuple(float(v) for v in arrays["obs_scale"].reshape(-1)),
        )
        genome = np.asarray(arrays["genome"], dtype=np.float64).reshape(-1)
        fitness = float(arrays.get("fitness", math.nan))
        generation = int(arrays.get("generation", 0))
    except (TypeError, ValueError) as exc:
        raise InputError(f"{path}: corrupt genome ({exc.__class__.__name__})") from None
    if version != FORMAT_VERSION:
        raise InputError(f"{path}: genome format {version}, expected {FORMAT_VERSION}")
    if (
        len(sizes) < 2
        or min(sizes) < 1
        or arch.activation not in ACTIVATIONS
        or arch.obs_kind not in ("box", "discrete")
        or len(arch.obs_scale) != (sizes[0] if arch.obs_kind == "box" else 0)
    ):
        raise InputError(f"{path}: corrupt genome (bad architecture)")
    if genome.size != arch.n_params:
        raise InputError(
            f"{path}: corrupt genome ({genome.size} weights, the network {list(sizes)} has "
            f"{arch.n_params})"
        )
    if not np.isfinite(genome).all():
        raise InputError(f"{path}: corrupt genome (weights not finite)")
    if expected is not None and arch != expected:
        raise InputError(
            f"{path}: genome of a network {list(sizes)} {arch.activation} ({arch.obs_kind}), "
            f"this run's is {list(expected.sizes)} {expected.activation} ({expected.obs_kind})"
            + (" with other obs_scale" if arch.sizes == expected.sizes else "")
        )
    return arch, genome, {"fitness": fitness, "generation": generation}
