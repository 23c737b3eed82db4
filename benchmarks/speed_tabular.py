"""Section 2 of the speed report (benchmarks/speed.py): tabular training throughput, the
compiled path of `agents/tabular/td_kernels.py` against a plain Python Q-learning loop that
learns the same Q-table, and each TD learner compiled against its own Python loop."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

import envs
from agents.base import Budget
from agents.runs.run_config import RunConfig
from agents.runs.training import TrainingHooks, run_training

MAZE = "random-10x10"


class PythonLoop(TrainingHooks):
    """Makes a tabular learner run its Python loop instead of the compiled one."""

    def on_start(self, learner, config, run_dir, resumed_at) -> None:
        learner.fast_path = False


def no_score(policy) -> dict:
    """An evaluator that scores nothing: the run's own time alone is measured."""
    return {}


# -- 2. tabular training throughput ------------------------------------------------------------
def plain_q_learning(env, episodes: int, seed: int, alpha=0.5, gamma=0.99, epsilon=0.1):
    """Q-learning as one writes it over the Gymnasium API with numpy. It draws from its
    Generator in our learner's order (the next action is chosen after each update, also after
    an episode's last step; ties broken at random), so it learns the very same Q-table."""
    n_actions = int(env.action_space.n)
    q = np.zeros((int(env.observation_space.n), n_actions))
    rng = np.random.default_rng(seed)

    def act(s):
        if rng.random() < epsilon:
            return int(rng.integers(n_actions))
        best = np.flatnonzero(q[s] == q[s].max())
        return int(best[0]) if len(best) == 1 else int(best[rng.integers(len(best))])

    steps = 0
    for episode in range(episodes):
        s, _ = env.reset(seed=seed if episode == 0 else None)
        a, done = act(s), False
        while not done:
            s_next, r, terminated, truncated, _ = env.step(a)
            target = r if terminated else r + gamma * q[s_next].max()
            q[s, a] += alpha * (target - q[s, a])
            a = act(s_next)
            s, done = s_next, terminated or truncated
            steps += 1
    return q, steps


def time_plain(make_env, episodes: int):
    env = make_env()
    started = time.perf_counter()
    q, steps = plain_q_learning(env, episodes, 0)
    return q, steps, time.perf_counter() - started


def train_ours(algo: str, episodes: int, fast_path: bool, hp=None, eval_every=None, seed=0):
    """(Q, env steps, seconds) of one in-memory run with `algo`'s defaults plus `hp` (no
    preset), evaluation off, or every `eval_every` steps by the world's evaluator."""
    budget = Budget(episodes=episodes)
    config = RunConfig.defaults(
        algo, f"maze:{MAZE}", seed=seed, hp=hp, budget=budget, eval_every=eval_every or 10**12
    )
    hooks = [] if fast_path else [PythonLoop()]
    result = run_training(config, hooks=hooks, evaluator=None if eval_every else no_score)
    assert result.learner.used_fast_path == fast_path
    return result.learner.Q, result.timesteps, result.wall_seconds


def best_of(n: int, run):
    """The run with the least time of n (the least disturbed by other jobs)."""
    results = [run() for _ in range(n)]
    return min(results, key=lambda r: r[-1]), results


def tabular_section(episodes: int, rounds: int) -> tuple[list[str], float, bool]:
    """Section 2 of the speed report: `episodes` per run, the best of `rounds` - 2 (at least 1)."""
    train_ours("q", 2, True)  # compile or load the kernel before timing
    rounds = max(1, rounds - 2)
    rows, same = [], True

    (q_plain, steps, t_plain), _ = best_of(
        rounds, lambda: time_plain(lambda: gym.make("Maze-v0", maze=MAZE), episodes)
    )
    (q_plain_u, _, t_plain_u), _ = best_of(
        rounds, lambda: time_plain(lambda: envs.make(f"maze:{MAZE}"), episodes)
    )
    (q_py, steps_py, t_py), _ = best_of(rounds, lambda: train_ours("q", episodes, False))
    (q_fast, steps_fast, t_fast), _ = best_of(5 * rounds, lambda: train_ours("q", episodes, True))
    same = (
        np.array_equal(q_plain, q_fast)
        and np.array_equal(q_plain_u, q_fast)
        and np.array_equal(q_py, q_fast)
        and steps == steps_py == steps_fast
    )
    rate = steps / t_plain
    rows.append(("plain Python loop over `gym.make('Maze-v0')`", steps, t_plain, 1.0))
    rows.append(
        (
            "plain Python loop over the bare world (`envs.make`)",
            steps,
            t_plain_u,
            t_plain / t_plain_u,
        )
    )
    rows.append(("our `q`, Python loop (`fast_path = False`)", steps, t_py, t_plain / t_py))
    compiled = "our `q`, compiled loop (`agents/tabular/td_kernels.py`)"
    rows.append((compiled, steps, t_fast, t_plain / t_fast))
    (q_e, steps_e, t_e), _ = best_of(rounds, lambda: train_ours("q", episodes, True, None, 500))
    (q_e_py, _, t_e_py), _ = best_of(rounds, lambda: train_ours("q", episodes, False, None, 500))
    same = same and np.array_equal(q_e, q_fast) and np.array_equal(q_e_py, q_fast)
    rows.append(
        (
            "our `q`, compiled, scored every 500 steps (the preset) by the world's evaluator",
            steps_e,
            t_e,
            (steps_e / t_e) / rate,
        )
    )
    rows.append(
        ("our `q`, Python loop, scored every 500 steps", steps_e, t_e_py, (steps_e / t_e_py) / rate)
    )
    table = [
        "| learner | env steps | seconds | steps/s | x plain loop |",
        "|---|---|---|---|---|",
    ]
    for label, n, seconds, ratio in rows:
        table.append(f"| {label} | {n} | {seconds:.3f} | {n / seconds:,.0f} | {ratio:.1f} |")
    others = [
        "| learner | Q-table identical | Python loop steps/s | compiled steps/s | speed-up |",
        "|---|---|---|---|---|",
    ]
    for algo, hp in (("sarsa", {}), ("bqsa", {}), ("bqsa", {"backward_base": "q"})):
        python_loop = lambda algo=algo, hp=hp: train_ours(algo, episodes, False, hp)  # noqa: E731
        compiled = lambda algo=algo, hp=hp: train_ours(algo, episodes, True, hp)  # noqa: E731
        (qa, na, ta), _ = best_of(rounds, python_loop)
        (qb, nb, tb), _ = best_of(3 * rounds, compiled)
        name = algo + (f" ({', '.join(f'{k}={v}' for k, v in hp.items())})" if hp else "")
        identical = np.array_equal(qa, qb) and na == nb
        same = same and identical
        others.append(
            f"| {name} | {'yes' if identical else 'NO'} | {na / ta:,.0f} | "
            f"{nb / tb:,.0f} | {ta / tb:.1f} |"
        )
    text = [
        "## 2. Tabular training throughput (environment steps per second)",
        f"Q-learning (alpha 0.5, gamma 0.99, e-greedy 0.1, seed 0) for {episodes} episodes on "
        f"`maze:{MAZE}`, best of {rounds} runs (compiled: best of {5 * rounds}). Our learners "
        "train through `learn()` with a monitor whose evaluation is off; the plain loop is "
        "`plain_q_learning` in this file, numpy only, drawing as our learner draws. "
        f"**Every row learns the same Q-table, bit for bit: {'yes' if same else 'NO'}** "
        "(`np.array_equal`). Target: compiled >= 10x the plain loop over `gym.make`.",
        "\n".join(table),
        "The other TD learners, compiled against their own Python loop (same world and budget):",
        "\n".join(others),
    ]
    return text, t_plain / t_fast, same
