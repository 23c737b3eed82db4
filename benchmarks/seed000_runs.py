"""Seed 000's runs (benchmarks/seed000.py): what is run (Fig. 2's rows and readings, Table 1's
clone counts, the plans) and how each run is scored: the world's evaluator plus the paper's own
ratio against the cheapest path, and the environment steps at each episode's end."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import envs
from agents.monitor import TrainingMonitor, is_optimal
from agents.runs.training import run_training
from benchmarks.tabular import (
    Config,
    Curve,
    FastEvaluator,
    RunResult,
    run_config,
)
from envs.evaluation import optimal_costs

SPEC = "compound"


# -- the paper's measure against the path it optimises --------------------------------------------
def cheapest_path_steps(model) -> np.ndarray:
    """Steps from each state along its cheapest path to a goal (gamma = 1: the path of the
    largest total reward); where several paths are cheapest, the one of fewest steps."""
    to_go = optimal_costs(model)
    n = model.n_states
    after = np.where(model.terminated, 0.0, to_go[model.next_state]) + model.cost
    moves = model.next_state != np.arange(n)[:, None]
    best = np.isclose(after, to_go[:, None]) & moves  # the cost-optimal actions
    steps = np.where(model.is_goal, 0.0, np.inf)
    for _ in range(n):  # costs are positive: the cost-optimal graph has no cycle
        via = np.where(model.terminated, 1.0, 1.0 + steps[model.next_state])
        new = np.where(model.is_goal, 0.0, np.where(best, via, np.inf).min(axis=1))
        if np.array_equal(new, steps):
            break
        steps = new
    return steps


class Seed000Evaluator(FastEvaluator):
    """The benchmark's scorer plus `cheapest_steps_ratio`: the paper's Fig. 2 measure, steps on
    the optimal (cheapest) path / steps on the learned path, averaged over all starts (0 where
    the learned path does not arrive; above 1 where a dearer path has fewer steps)."""

    def __init__(self, env):
        super().__init__(env)
        self.cheapest_steps = cheapest_path_steps(self.model)[self.starts]
        self.last: dict | None = None

    def paths(self, policy):
        self.last = super().paths(policy)
        return self.last

    def __call__(self, policy) -> dict:
        metrics = super().__call__(policy)
        steps, reached = self.last["steps"], self.last["reached"]
        ratio = np.where(
            reached, np.where(steps == 0, 1.0, self.cheapest_steps / np.maximum(steps, 1)), 0.0
        )
        metrics["cheapest_steps_ratio"] = float(ratio.mean())
        return metrics


class Seed000Curve(Curve):
    """The benchmark's curve, also keeping the paper's ratio and the env steps after each
    scored episode."""

    def after_eval(self, monitor: TrainingMonitor, metrics: dict) -> None:
        if self.solved_at is not None and not self.full_curve:
            return  # the final evaluation, at the end of the budget
        super().after_eval(monitor, metrics)
        self.curve.setdefault("cheapest_steps_ratio", []).append(metrics["cheapest_steps_ratio"])
        self.curve.setdefault("timesteps", []).append(float(monitor.timesteps))


class Timed:
    """An evaluator that adds up the seconds spent in it (so the learner's own time per step
    is known)."""

    def __init__(self, evaluate):
        self.evaluate, self.seconds = evaluate, 0.0

    def __call__(self, policy) -> dict:
        t0 = time.perf_counter()
        metrics = self.evaluate(policy)
        self.seconds += time.perf_counter() - t0
        return metrics


@dataclass
class Seed000Run(RunResult):
    eval_seconds: float = 0.0  # of `seconds`, spent scoring
    n_episodes: int = 0  # episodes run (the curve stops at the first optimal policy)

    def first_step_at(self, threshold: float) -> int | None:
        """Environment steps until the cost ratio first reached threshold."""
        episode = self.first_at(threshold)
        return None if episode is None else int(self.curve["timesteps"][episode - 1])


def run_seed000(job: tuple[Config, int, int, bool]) -> Seed000Run:
    config, seed, episodes, full_curve = job
    run = run_config(config, SPEC, seed, episodes)
    scorer = Timed(Seed000Evaluator(envs.make_for_evaluation(SPEC, **run.env_kwargs)))
    curve = Seed000Curve(full_curve)
    result = run_training(run, hooks=[curve], evaluator=scorer)
    return Seed000Run(config.name, SPEC, seed, curve.solved_at, is_optimal(result.metrics),
                      result.timesteps, result.wall_seconds, curve.curve, scorer.seconds,
                      result.episodes)  # fmt: skip


# -- what is run ---------------------------------------------------------------------------------
FIG2_BASE = {"alpha": 1.0, "gamma": 1.0}
IMMUNE_NC1 = {"clone_beta": 0.125, "clone_beta_schedule": "constant"}  # round(0.125 * 8) = 1
BOLTZMANN = {"explore": "boltzmann"}
FIG2 = {  # name -> (algo, overrides, kind: greedy / boltzmann / immune)
    "greedy Q": ("q", {"explore": "greedy"}, "greedy"),
    "Boltzmann, T = 3 x0.98/episode (the rule's schedule)": ("q", {**BOLTZMANN, "temperature": 3.0,
        "temperature_schedule": "exponential", "temperature_decay": 0.98}, "boltzmann"),
    "Boltzmann, T = 10 constant": ("q", {**BOLTZMANN, "temperature": 10.0,
        "temperature_schedule": "constant"}, "boltzmann"),
    "Boltzmann, T = 50 constant": ("q", {**BOLTZMANN, "temperature": 50.0,
        "temperature_schedule": "constant"}, "boltzmann"),
    "Boltzmann, T = 100 constant": ("q", {**BOLTZMANN, "temperature": 100.0,
        "temperature_schedule": "constant"}, "boltzmann"),
    "immune, N_c = 1, farthest": ("immune", {**IMMUNE_NC1, "clone_selection": "farthest"},
        "immune"),
    "immune, N_c = 1, roulette": ("immune", {**IMMUNE_NC1, "clone_selection": "roulette"},
        "immune"),
}  # fmt: skip
FIG2_INITS = {"Q0 = 0": 0.0, "Q0 = 100 (optimistic, the presets)": 100.0}
# N_c = 1's two readings are the same rule bit for bit (tests/test_clone_selection.py): the
# roulette row is run from Q0 = 0 only, as a check that the numbers agree.
FIG2_SKIP = {("immune, N_c = 1, roulette", "Q0 = 100 (optimistic, the presets)")}
FIG2_MARKS = (100, 300, 1000)
TABLE1_NC = [0, 1, 2, 4, 8]
SELECTIONS = ("farthest", "roulette")
TABLE1_THRESHOLDS = [0.9, 0.99, 1.0]


@dataclass
class Plan:
    seeds: int
    fig2_episodes: int
    table1_episodes: int
    inits: tuple[str, ...]


FULL = Plan(10, 2000, 1500, tuple(FIG2_INITS))
QUICK = Plan(2, 60, 40, ("Q0 = 0",))


def fig2_config(name: str, init: str) -> Config:
    algo, hp, _ = FIG2[name]
    return Config(f"{name} | {init}", algo, {**FIG2_BASE, **hp, "q_init": FIG2_INITS[init]})


def table1_config(n_clones: int, selection: str) -> Config:
    # N_c = round(beta * 8) with n = 1 on the compound maze's 8 actions; held constant. N_c = 0
    # and 1 are the same rule under both readings: one config each.
    beta = n_clones / 8
    name = f"N_c = {n_clones}" + ("" if n_clones <= 1 else f", {selection}")
    hp = {"clone_beta": beta, "clone_beta_schedule": "constant", "clone_selection": selection}
    return Config(name, "immune", hp)


def table1_configs() -> list[Config]:
    names: dict[str, Config] = {}
    for selection in SELECTIONS:
        for n in TABLE1_NC:
            c = table1_config(n, selection)
            names.setdefault(c.name, c)
    return list(names.values())
