"""The compiled episode loops (agents/tabular/td_kernels.py) give the Python loop's results bit
for bit, and the table-based evaluator (envs/evaluation.py) gives the rollout's metrics bit for
bit.

Of each pair the slow one is the reference: the Python loop of agents/tabular/learners.py (its
update rules), which the kernel twins for speed, and the rollout, which the table evaluator
twins."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.logger import Logger

import envs
from agents import ALGOS
from agents.base import Budget
from agents.monitor import TrainingMonitor
from agents.tabular import td_kernels
from agents.tabular.exploration import EpsilonGreedy
from agents.tabular.qtable import GreedyTable
from envs import evaluation
from envs.evaluation import (
    TABLE_STATES,
    FiniteEvaluator,
    finite_world,
    follow,
    optimum,
    policy_table,
    rollout,
    world_evaluator,
)
from envs.generators import marked_csv, perfect_maze
from tests.conftest import HANG_CEILING_S, ROOT

numba = pytest.importorskip("numba")


# -- numba's Generator draws numpy's streams ---------------------------------------------------
@numba.njit(cache=True)
def _numba_draws(rng, n, k):
    floats = np.empty(n)
    ints = np.empty(n, dtype=np.int64)
    for i in range(n):
        floats[i] = rng.random()
        ints[i] = rng.integers(0, k)
    return floats, ints


@pytest.mark.parametrize("k", [1, 2, 3, 4, 8, 368, 2**31 + 11])
def test_numba_generator_draws_numpys_stream(k):
    compiled, python = np.random.default_rng(11), np.random.default_rng(11)
    floats, ints = _numba_draws(compiled, 500, k)
    want_f, want_i = [], []
    for _ in range(500):
        want_f.append(python.random())
        want_i.append(int(python.integers(k)))
    assert np.array_equal(floats, want_f) and np.array_equal(ints, want_i)
    assert compiled.bit_generator.state == python.bit_generator.state  # in place, same place


def test_reset_draw_is_choice():
    """GridWorld.reset draws `choice(explore_starts)`; the kernel draws starts[integers(n)]."""
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    starts = np.arange(7, 90, 3)
    assert [int(a.choice(starts)) for _ in range(200)] == [
        int(starts[b.integers(0, len(starts))]) for _ in range(200)
    ]
    assert a.bit_generator.state == b.bit_generator.state


# -- same Q-tables ---------------------------------------------------------------------------
class Recording(TrainingMonitor):
    """The training monitor without files: records the step count and the Q-table at every
    evaluation, so the test sees what each evaluation would have scored."""

    def __init__(self, learner, budget: Budget, eval_every: int):
        super().__init__(
            Path("."), learner, lambda policy: {}, budget, eval_every, logger=Logger(None, [])
        )
        self.seen: list[tuple[int, int, np.ndarray]] = []

    def evaluate(self) -> dict:
        self.last_eval_step = self.timesteps
        self.seen.append((self.episodes, self.timesteps, self.learner.Q.copy()))
        return {}


class PerEpisode(Recording):
    """Declares no batching: the fast path must then run one episode per kernel call."""

    batches_episodes = False


def train(algo, spec, hp, env_kwargs, fast_path, budget, eval_every=50, seed=3, monitor=None):
    env = envs.make(spec, **env_kwargs)
    learner = ALGOS[algo](env, hp, seed)
    learner.fast_path = fast_path
    monitor = (monitor or Recording)(learner, budget, eval_every)
    learner.learn(budget, monitor)
    return learner, monitor


def assert_same_run(a, ma, b, mb):
    assert np.array_equal(a.Q, b.Q)
    assert (ma.episodes, ma.timesteps) == (mb.episodes, mb.timesteps)
    assert list(ma.returns) == list(mb.returns) and list(ma.lengths) == list(mb.lengths)
    assert len(ma.seen) == len(mb.seen)
    for (ea, ta, qa), (eb, tb, qb) in zip(ma.seen, mb.seen, strict=True):
        assert (ea, ta) == (eb, tb) and np.array_equal(qa, qb)
    assert a.rng.bit_generator.state == b.rng.bit_generator.state
    wa, wb = a.env.unwrapped, b.env.unwrapped
    assert wa.np_random.bit_generator.state == wb.np_random.bit_generator.state
    assert (wa.s, wa.elapsed, wa.lastaction) == (wb.s, wb.elapsed, wb.lastaction)
    assert a.explorer.episode == b.explorer.episode and a.stats() == b.stats()


CASES = {
    "q random-10x10": ("q", "maze:random-10x10", {}, {}),
    "q perfect-11x11 exploring starts": ("q", "maze:perfect-11x11", {}, {"random_start": True}),
    "q regular-5x5 step cap 20": ("q", "maze:regular-5x5", {}, {"max_episode_steps": 20}),
    "q compound": ("q", "compound", {}, {}),
    "q greedy": ("q", "maze:random-7x7", {"explore": "greedy"}, {}),
    "q egreedy exponential": (
        "q",
        "maze:random-10x10",
        {
            "epsilon": 1.0,
            "epsilon_schedule": "exponential",
            "epsilon_decay": 0.95,
            "epsilon_end": 0.01,
        },
        {"random_start": True},
    ),
    "q egreedy linear, q_init 1": (
        "q",
        "maze:regular-7x7",
        {"epsilon": 0.3, "epsilon_schedule": "linear", "epsilon_decay": 40, "q_init": 1.0},
        {},
    ),
    "sarsa perfect-11x11": ("sarsa", "maze:perfect-11x11", {}, {}),
    "sarsa compound": ("sarsa", "compound", {"gamma": 1.0, "alpha": 1.0}, {}),
    "bqsa random-7x7": ("bqsa", "maze:random-7x7", {}, {}),
    "bqsa base q, exploring starts": (
        "bqsa",
        "maze:regular-9x9",
        {"backward_base": "q"},
        {"random_start": True},
    ),
    "immune with egreedy (= q)": ("immune", "maze:random-7x7", {"explore": "egreedy"}, {}),
    "immune (hypermutation, N_c annealed)": ("immune", "maze:random-10x10", {}, {}),
    "immune N_c 2..0, q_init 1, exploring starts": (
        "immune",
        "maze:perfect-11x11",
        {"clone_beta": 0.6, "clone_n": 2, "clone_beta_decay": 0.97, "q_init": 1.0},
        {"random_start": True},
    ),
    "q greedy, first of ties, q_init 1": (
        "q",
        "maze:random-10x10",
        {"explore": "greedy", "ties": "first", "q_init": 1.0, "alpha": 1.0},
        {},
    ),
    "sarsa egreedy, first of ties": ("sarsa", "maze:perfect-11x11", {"ties": "first"}, {}),
    "immune, first of ties": ("immune", "compound", {"ties": "first", "q_init": 100.0}, {}),
    "q hypermutation, constant N_c 3": (
        "q",
        "maze:regular-7x7",
        {"explore": "hypermutation", "clone_beta": 0.75, "clone_beta_schedule": "constant"},
        {},
    ),
}


@pytest.mark.parametrize("case", CASES)
def test_fast_path_gives_the_python_q_table(case):
    algo, spec, hp, env_kwargs = CASES[case]
    budget = Budget(episodes=120)
    a, ma = train(algo, spec, hp, env_kwargs, True, budget)
    b, mb = train(algo, spec, hp, env_kwargs, False, budget)
    assert a.used_fast_path and not b.used_fast_path
    assert_same_run(a, ma, b, mb)
    assert not np.array_equal(a.Q, np.full_like(a.Q, a.Q.flat[0]))  # it learned something


@pytest.mark.parametrize("budget", [Budget(timesteps=2500), Budget(episodes=40, timesteps=10**6)])
def test_fast_path_budgets_and_per_episode_monitors(budget):
    for monitor in (Recording, PerEpisode):
        a, ma = train("sarsa", "maze:random-10x10", {}, {}, True, budget, 7, monitor=monitor)
        b, mb = train("sarsa", "maze:random-10x10", {}, {}, False, budget, 7, monitor=monitor)
        assert a.used_fast_path
        assert_same_run(a, ma, b, mb)


def test_fast_path_learns_on_where_it_stopped():
    runs = []
    for fast_path in (True, False):
        env = envs.make("maze:random-7x7")
        learner = ALGOS["bqsa"](env, {}, 5)
        learner.fast_path = fast_path
        for episodes in (30, 70):  # a second learn() goes on with the world's generator
            learner.learn(Budget(episodes=episodes), Recording(learner, Budget(episodes), 25))
        runs.append(learner)
    assert np.array_equal(runs[0].Q, runs[1].Q)
    assert runs[0].backward_updates == runs[1].backward_updates > 0


def test_fast_path_with_the_training_monitor(tmp_path):
    """The real monitor (evaluating, logging, checkpointing) sees the same metrics."""
    results = []
    for fast_path, sub in ((True, "fast"), (False, "python")):
        (tmp_path / sub).mkdir()
        env = envs.make("maze:perfect-11x11")
        learner = ALGOS["q"](env, {}, 0)
        learner.fast_path = fast_path
        budget = Budget(episodes=60)
        monitor = TrainingMonitor(
            tmp_path / sub, learner, world_evaluator(env), budget, 200, logger=Logger(None, [])
        )
        learner.learn(budget, monitor)
        results.append((learner.Q, monitor.last_metrics, monitor.timesteps))
    assert np.array_equal(results[0][0], results[1][0]) and results[0][1:] == results[1][1:]


class NotEGreedy(EpsilonGreedy):
    """A subclass of a supported rule: the kernel cannot know what it changed."""


@pytest.mark.parametrize(
    "hp, wrap",
    [
        ({"explore": "boltzmann"}, False),
        ({"explore": "sa"}, False),
        ({"explore": "hypermutation", "clone_selection": "roulette"}, False),
        ({}, True),  # a Gymnasium wrapper around the world
        ({"subclass": True}, False),
    ],
)
def test_unsupported_settings_fall_back_to_python(hp, wrap):
    hp = dict(hp)
    subclass = hp.pop("subclass", False)
    env = gym.make("Maze-v0", maze="regular-5x5") if wrap else envs.make("maze:regular-5x5")
    learner = ALGOS["q"](env, hp, 0)
    if subclass:
        learner.explorer = NotEGreedy(learner.args, learner.n_actions)
    budget = Budget(episodes=5)
    learner.learn(budget, Recording(learner, budget, 10**9))
    assert not td_kernels.supported(learner) and not learner.used_fast_path


def test_immune_and_q_defaults_are_fast():
    env = envs.make("maze:regular-5x5")
    assert td_kernels.supported(ALGOS["immune"](env, {}, 0))
    assert td_kernels.supported(ALGOS["q"](env, {}, 0))
    learner = ALGOS["q"](env, {}, 0)
    learner.fast_path = False
    assert not td_kernels.supported(learner)


# -- the table-based evaluator is the rollout ---------------------------------------------------
def old_metrics(world, policy, opt):
    """evaluate_finite as it was: the rollout, one policy call per step."""
    model = world.model
    run = rollout(world, policy, model.starts)
    reached = run["reached"]
    opt_steps = np.array(opt["optimal_steps"], dtype=np.float64)
    ratio = np.where(reached, opt_steps / np.maximum(run["steps"], 1), 0.0)
    metrics = {
        "success_rate": float(reached.mean()),
        "optimality_ratio": float(ratio.mean()),
        "mean_return": float(run["return"].mean()),
        "optimal_return": float(np.mean(opt["optimal_return"])),
        "mean_steps": float(run["steps"].mean()),
        "optimal_steps": float(opt_steps.mean()),
        "n_starts": len(model.starts),
    }
    if "optimal_cost" in opt:
        opt_cost = np.array(opt["optimal_cost"])
        metrics["cost_ratio"] = float(
            np.where(reached, opt_cost / np.maximum(run["cost"], 1e-12), 0.0).mean()
        )
    return metrics, run


@pytest.mark.parametrize(
    "spec", ["maze:random-10x10", "maze:perfect-29x29", "maze:regular-9x9", "compound"]
)
def test_evaluator_is_the_rollout_bit_for_bit(spec):
    env = envs.make(spec)
    world = finite_world(env)
    opt = optimum(world)
    full, short = FiniteEvaluator(world, opt), FiniteEvaluator(env, opt, returns=False)
    q_opt = ALGOS["vi"](env, {}, 0).solve()
    rng = np.random.default_rng(0)
    shape = q_opt.shape
    tables = [rng.normal(size=shape) for _ in range(6)] + [q_opt]
    tables.append(q_opt + 1e-3 * rng.normal(size=shape))  # mostly optimal, some loops
    for q in tables:
        policy = lambda s, q=q: q[np.asarray(s)].argmax(-1)  # noqa: E731
        want, run = old_metrics(world, policy, opt)
        assert full(policy) == want  # every float identical, mean_return included
        got = short(policy)
        assert "mean_return" not in got and all(got[k] == want[k] for k in got)
        table_run = follow(
            world.model, policy_table(world, policy), world.model.starts, world.max_episode_steps
        )
        for key in ("steps", "return", "cost", "reached"):
            assert np.array_equal(table_run[key], run[key]), key


def test_a_q_tables_policy_is_scored_on_its_table_beyond_the_size_limit(tmp_path, monkeypatch):
    """A world past TABLE_STATES: a Q-table's greedy policy (`tabulated`) is scored on its action
    table, not stepped, with the rollout's numbers bit for bit; a plain callable is stepped."""
    free = perfect_maze(91, 91, seed=4, extra_openings=40)
    (tmp_path / "big.csv").write_text(marked_csv(free, starts=[(0, 0), (90, 0)], goals=[(90, 90)]))
    env = envs.make(f"maze:{tmp_path / 'big.csv'}")
    world = finite_world(env)
    assert world.model.n_states > TABLE_STATES
    opt = optimum(world)
    evaluator = FiniteEvaluator(world, opt)
    q_opt = ALGOS["vi"](env, {}, 0).solve()
    rng = np.random.default_rng(1)
    stepped = []
    real_rollout = evaluation.rollout
    monkeypatch.setattr(evaluation, "rollout", lambda *a: stepped.append(1) or real_rollout(*a))
    for q in (q_opt, q_opt + 1e-3 * rng.normal(size=q_opt.shape), rng.normal(size=q_opt.shape)):
        want, _ = old_metrics(world, lambda s, q=q: q[np.asarray(s)].argmax(-1), opt)
        stepped.clear()
        assert evaluator(GreedyTable(q)) == want and not stepped
        assert evaluator(lambda s, q=q: q[np.asarray(s)].argmax(-1)) == want and stepped
    assert want["success_rate"] < 1.0  # the random table fails somewhere: loops are scored too


def test_world_evaluator_is_the_table_evaluator():
    env = envs.make("maze:random-7x7")
    assert isinstance(world_evaluator(env), FiniteEvaluator)


# -- Ctrl-C ----------------------------------------------------------------------------------
FLOOD = """
import os, signal, sys, threading, time
import envs
from agents import ALGOS
from agents.base import Budget
from tests.test_fast import Recording

live = [False]


def interrupt(signum, frame):  # Ctrl-C's KeyboardInterrupt, once per armed stretch
    if live[0]:
        live[0] = False
        raise KeyboardInterrupt


signal.signal(signal.SIGINT, interrupt)
learner = ALGOS["q"](envs.make("maze:random-10x10"), {}, 3)
learner.learn(Budget(timesteps=100), Recording(learner, Budget(timesteps=100), 10))  # compiled
end = time.time() + 600  # a hang guard: the budget is 100 interrupts caught
done = threading.Event()


def flood():
    while not done.is_set() and time.time() < end:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.0005)


threading.Thread(target=flood, daemon=True).start()
runs = caught = 0
while caught < 100 and time.time() < end:
    try:
        live[0] = True
        learner.learn(Budget(timesteps=5000), Recording(learner, Budget(timesteps=5000), 10))
        live[0] = False
        runs += 1
    except KeyboardInterrupt:
        caught += 1
done.set()
live[0] = False
print(learner.used_fast_path, runs, caught)
"""


def test_ctrl_c_at_any_moment_of_the_compiled_loop_is_a_keyboard_interrupt():
    """A SIGINT every half millisecond over short kernel calls until 100 have been caught
    (many Generator unboxings, where numba 0.68 segfaults if a signal handler raises): every
    one arrives as KeyboardInterrupt, and the process lives (CI once saw train.py die of
    SIGSEGV on Ctrl-C)."""
    env = {**os.environ, "PYTHONFAULTHANDLER": "1"}  # a crash prints where it was
    proc = subprocess.run(
        [sys.executable, "-c", FLOOD], cwd=ROOT, env=env, capture_output=True, text=True,
        timeout=HANG_CEILING_S,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    fast, runs, caught = proc.stdout.split()
    assert fast == "True" and int(caught) >= 100, proc.stdout
