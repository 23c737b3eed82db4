"""One evaluation cadence per world (hyperparams/cadence.yml), the same for every learner:
evaluations fall at the first boundary at or after each multiple of `eval_every`, and the
cadence never changes what is learned (issue 37)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

import envs
from agents import ALGOS
from agents.base import Budget
from agents.monitor import TrainingMonitor
from agents.runs.presets import HYPERPARAMS_DIR, is_world_key
from agents.runs.run_config import resolve_config
from agents.runs.training import TrainingHooks, build_learner, run_training
from envs.evaluation import world_evaluator
from envs.maze import MAZE_DIR

MAZE = "maze:regular-5x5"
STEP_LEARNERS = sorted(a for a in ALGOS if getattr(ALGOS[a], "takes_steps", True))


class Steps(TrainingHooks):
    """The step count of every evaluation."""

    def __init__(self):
        self.steps: list[int] = []

    def after_eval(self, monitor, metrics: dict) -> None:
        self.steps.append(monitor.timesteps)


def free_cells(name: str) -> int:
    """Free cells of a bundled block-grid CSV, counted from its text (0, S and G are free)."""
    rows = (MAZE_DIR / f"{name}.csv").read_text().splitlines()
    return sum(cell.strip() != "1" for row in rows for cell in row.split(","))


def test_every_learner_gets_the_worlds_cadence():
    assert "q" in STEP_LEARNERS and "es" in STEP_LEARNERS and "ppo" in STEP_LEARNERS
    for name, expected in (("regular-5x5", 1000), ("random-15x15", None)):
        cells = free_cells(name)
        expected = expected or 1000 * math.ceil(cells / 100)
        cadences = {a: resolve_config(a, f"maze:{name}").eval_every for a in STEP_LEARNERS}
        assert set(cadences.values()) == {expected}, (name, cells, cadences)
    assert free_cells("random-15x15") == 179  # 2,000: the 17,900 was 100 per cell
    for env in ("swing:parametric", "compound"):
        assert len({resolve_config(a, env).eval_every for a in STEP_LEARNERS}) == 1, env
    # --hp and --eval-freq still override it; the seed's study preset keeps its own.
    assert resolve_config("ppo", MAZE, hp={"eval_every": 77}).eval_every == 77
    assert resolve_config("dqn", MAZE, eval_every=33).eval_every == 33
    assert resolve_config("q", "swing", preset="study").eval_every == 6000


def test_no_learner_preset_sets_a_cadence_by_world():
    for path in sorted(HYPERPARAMS_DIR.glob("*.yml")):
        if path.name == "cadence.yml":
            continue
        for key, entry in (yaml.safe_load(path.read_text()) or {}).items():
            if is_world_key(key):
                assert "eval_every" not in (entry or {}), f"{path.name}: {key}"


def evaluation_steps(algo: str, hp: dict, steps: int, **env_kwargs) -> tuple[list[int], int]:
    config = resolve_config(algo, MAZE, seed=2, hp=hp, env_kwargs=env_kwargs)
    config = config.replace(budget=Budget(timesteps=steps))
    hook = Steps()
    run_training(config, hooks=[hook])
    return hook.steps, config.eval_every


def at_multiples(steps: list[int], every: int, boundary: int) -> dict[int, int]:
    """{k: the evaluation for multiple k}, checking that each multiple up to the run's end
    has exactly one, within `boundary` steps after it, and that there is no other (but the
    first, after the first boundary, and the final one)."""
    final = steps[-1]
    middle = steps[1:-1] if steps[-1] % every >= boundary else steps[1:]
    by_multiple = {}
    for step in middle:
        k = step // every
        assert step - k * every < boundary, (step, every, boundary)
        assert k not in by_multiple, (step, by_multiple)
        by_multiple[k] = step
    assert sorted(by_multiple) == list(range(1, final // every + 1)), (steps, every)
    return by_multiple


def test_two_learners_evaluate_at_the_same_multiples():
    """Tabular Q (reports at each episode's end, at most 4 x 17 steps: the world's cap) and
    es (at each generation: 4 genomes x 1 rollout x at most 40 steps) on one world, at its
    default cadence: the k-th evaluation of each is within one boundary after k x 1,000."""
    q_steps, q_every = evaluation_steps("q", {"explore": "egreedy", "q_init": 0.0}, 6000)
    es_hp = {"population": 4, "elite": 2, "parents": 2, "rollouts": 1}
    es_steps, es_every = evaluation_steps("es", es_hp, 6000, max_episode_steps=40)
    assert q_every == es_every == 1000
    q = at_multiples(q_steps, q_every, 4 * 17)
    es = at_multiples(es_steps, es_every, 4 * 40)
    assert sorted(q) == sorted(es) == [1, 2, 3, 4, 5, 6]
    assert all(abs(q[k] - es[k]) < 4 * 40 for k in q)


@pytest.mark.parametrize("fast_path", [True, False])
def test_the_cadence_does_not_change_what_q_learns(fast_path):
    """e-greedy Q-learning (it draws from its RNG at every step): the same Q-table bit for bit
    whether it is evaluated every 7 steps, at the world's cadence or only at the end."""
    tables = []
    for every in (7, None, 10**12):
        config = resolve_config("q", "maze:random-7x7", seed=5, preset="first-wave",
                                episodes=60, eval_every=every)  # fmt: skip
        env = envs.make(config.env, **config.env_kwargs)
        learner = build_learner("q", config.hyperparams, config.seed, env)
        learner.fast_path = fast_path
        tables.append(run_with(config, learner).Q.copy())
    assert all(np.array_equal(tables[0], t) for t in tables[1:])
    assert np.abs(tables[0]).sum() > 0  # it learned something


def test_the_cadence_does_not_change_the_evolved_genome():
    genomes = []
    hp = {"population": 6, "elite": 2, "parents": 2, "rollouts": 2}
    for every in (1, None, 10**12):
        config = resolve_config("es", MAZE, seed=3, eval_every=every, hp=hp)
        config = config.replace(budget=Budget(timesteps=3000))
        genomes.append(run_training(config).learner.best.copy())
    assert all(np.array_equal(genomes[0], g) for g in genomes[1:])


def run_with(config, learner):
    """`learner` trained under `config`'s budget and cadence, in memory (the monitor of
    `run_training`, with the learner built here so the test can pick its path)."""
    evaluator = world_evaluator(envs.make_for_evaluation(config.env, **config.env_kwargs))
    monitor = TrainingMonitor(None, learner, evaluator, config.budget, config.eval_every)
    learner.learn(config.budget, monitor)
    monitor.close()
    assert learner.used_fast_path == learner.fast_path
    return learner
