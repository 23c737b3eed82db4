"""Tabular learners and exploration rules: each update rule by hand on a 3-state chain, the
exploration rules' behaviour, optimality of every learner's preset on bundled mazes, and
bit-for-bit reproducibility (DESIGN.md: same seed, same result)."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from stable_baselines3.common.logger import Logger

import envs
from agents import ALGOS
from agents.base import Budget
from agents.cli import train
from agents.monitor import TrainingMonitor
from agents.schedules import make_schedule
from agents.tabular.exploration import (
    Boltzmann,
    EpsilonGreedy,
    ExplorationArgs,
    Explorer,
    Hypermutation,
    SimulatedAnnealing,
    round_half_up,
)
from agents.tabular.learners import BQSA, TabularLearner
from agents.tabular.qtable import load_qtable
from envs.evaluation import world_evaluator
from safeio.errors import InputError

ROOT = Path(__file__).resolve().parent.parent
N, E, S, W = 0, 1, 2, 3


# -- the 3-state chain -------------------------------------------------------------------------
@pytest.fixture
def chain(tmp_path):
    """A 1x4 corridor: states 0, 1, 2 and the goal 3; step reward -1, goal reward +10."""
    path = tmp_path / "chain.csv"
    path.write_text("S, 0, 0, G\n")
    return lambda: envs.make(f"maze:{path}", step_reward=-1.0, goal_reward=10.0)


class Scripted(Explorer):
    """Takes the given actions in order (the learner's exploration rule, replaced)."""

    def __init__(self, actions: list[int]):
        super().__init__(ExplorationArgs(), 4)
        self.actions = list(actions)

    def select(self, q_row, rng) -> int:
        return self.actions.pop(0) if self.actions else N


def quiet_monitor(run_dir: Path, learner, env, episodes: int) -> TrainingMonitor:
    budget = Budget(episodes=episodes)
    return TrainingMonitor(
        run_dir, learner, world_evaluator(env), budget, 10**9, logger=Logger(None, [])
    )


# E, W, E, E, E: 0 -> 1 -> 0 -> 1 -> 2 -> goal (the trailing N is SARSA's A' at the goal).
ACTIONS = [E, W, E, E, E, N]
HP = {"alpha": 0.5, "gamma": 0.9, "q_init": 0.0}


def one_episode(algo: str, chain, tmp_path, **hp) -> np.ndarray:
    env = chain()
    learner = ALGOS[algo](env, {**HP, **hp}, seed=0)
    learner.explorer = Scripted(ACTIONS)
    learner.learn(Budget(episodes=1), quiet_monitor(tmp_path, learner, env, 1))
    return learner.Q


def expected(q0e: float, q1w: float, q1e: float, q2e: float) -> np.ndarray:
    q = np.zeros((4, 4))
    q[0, E], q[1, W], q[1, E], q[2, E] = q0e, q1w, q1e, q2e
    return q


def test_chain_q_learning_by_hand(chain, tmp_path):
    # (0,E,-1,1): .5(-1 + .9*0)             = -0.5
    # (1,W,-1,0): .5(-1 + .9*max Q[0] = 0)   = -0.5
    # (0,E,-1,1): -.5 + .5(-1 + 0 + .5)      = -0.75
    # (1,E,-1,2): .5(-1 + 0)                 = -0.5
    # (2,E,10,goal): .5 * 10                 = 5
    q = one_episode("q", chain, tmp_path)
    np.testing.assert_allclose(q, expected(-0.75, -0.5, -0.5, 5.0), rtol=0, atol=1e-12)


def test_chain_sarsa_by_hand(chain, tmp_path):
    # SARSA bootstraps from the action taken next, not the max:
    # (0,E,-1,1,W): .5(-1 + .9*Q[1,W]=0)          = -0.5
    # (1,W,-1,0,E): .5(-1 + .9*Q[0,E]=-.5)        = -0.725   (Q-learning: -0.5)
    # (0,E,-1,1,E): -.5 + .5(-1 + .9*0 + .5)      = -0.75
    # (1,E,-1,2,E): .5(-1 + 0)                    = -0.5
    # (2,E,10,goal):                              = 5
    q = one_episode("sarsa", chain, tmp_path)
    np.testing.assert_allclose(q, expected(-0.75, -0.725, -0.5, 5.0), rtol=0, atol=1e-12)


def test_chain_bqsa_by_hand(chain, tmp_path):
    # Forward: the SARSA values above. Backward (eq. 3, alpha_b .5, gamma_b .8), j = 5..1:
    # j5 (2,E,10,goal): 5 + .5(10 - 5)                              = 7.5
    # j4 (1,E,-1,2):   -.5 + .5(-1 + .8*7.5 + .5)                    = 2.25
    # j3 (0,E,-1,1):   -.75 + .5(-1 + .8*2.25 + .75)                 = 0.025
    # j2 (1,W,-1,0):   -.725 + .5(-1 + .8*.025 + .725)               = -0.8525
    # j1 (0,E,-1,1):   .025 + .5(-1 + .8*2.25 - .025)                = 0.4125
    # A loop `range(len(M)-1, 0)` leaves the forward values; `range(len(M)-1, 0, -1)` skips j1
    # and leaves Q[0,E] = 0.025.
    q = one_episode("bqsa", chain, tmp_path, alpha_b=0.5, gamma_b=0.8)
    np.testing.assert_allclose(q, expected(0.4125, -0.8525, 2.25, 7.5), rtol=0, atol=1e-12)


def test_chain_backward_q_learning_by_hand(chain, tmp_path):
    # Forward: the Q-learning values. Backward as above:
    # j5: 7.5;  j4: -.5 + .5(-1 + 6 + .5) = 2.25;  j3: -.75 + .5(-1 + 1.8 + .75) = 0.025
    # j2: -.5 + .5(-1 + .8*.025 + .5) = -0.74;  j1: .025 + .5(-1 + 1.8 - .025) = 0.4125
    q = one_episode("bqsa", chain, tmp_path, alpha_b=0.5, gamma_b=0.8, backward_base="q")
    np.testing.assert_allclose(q, expected(0.4125, -0.74, 2.25, 7.5), rtol=0, atol=1e-12)


def test_backward_pass_runs_over_every_transition(chain, tmp_path):
    env = chain()
    learner = BQSA(env, {**HP, "alpha_b": 1.0}, seed=0)
    learner.explorer = Scripted(ACTIONS)
    learner.learn(Budget(episodes=1), quiet_monitor(tmp_path, learner, env, 1))
    assert learner.backward_updates == 5 and learner.memory == []
    # alpha_b = 1: the goal reward reaches the first state in the one pass.
    assert learner.Q[0, E] == pytest.approx(-1 + 0.99 * (-1 + 0.99 * 10))


def test_chain_immune_updates_as_q_learning(chain, tmp_path):
    # Immune Q-learning changes how actions are chosen, not the update (seed 000, section IV).
    q = one_episode("immune", chain, tmp_path)
    np.testing.assert_allclose(q, expected(-0.75, -0.5, -0.5, 5.0), rtol=0, atol=1e-12)
    assert isinstance(ALGOS["immune"](chain(), HP, 0).explorer, Hypermutation)


# -- exploration rules ------------------------------------------------------------------------
def hp(**over) -> ExplorationArgs:
    return ExplorationArgs(**over)


def test_schedules():
    linear = make_schedule("linear", 1.0, 0.1, 10)
    assert linear(0) == 1.0 and linear(5) == pytest.approx(0.55) and linear(50) == 0.1
    exponential = make_schedule("exponential", 1.0, 0.05, 0.5)
    assert exponential(1) == 0.5 and exponential(3) == 0.125 and exponential(10) == 0.05
    with pytest.raises(InputError):
        make_schedule("cosine", 1.0, 0.0, 1.0)
    with pytest.raises(InputError):
        make_schedule("exponential", 1.0, 0.0, 1.5)


def test_egreedy_decays_per_episode():
    rule = EpsilonGreedy(hp(epsilon=1.0, epsilon_schedule="exponential", epsilon_decay=0.5), 4)
    assert rule.stats() == {"train/epsilon": 1.0}
    rule.end_episode()
    rule.end_episode()
    assert rule.stats() == {"train/epsilon": 0.25}
    with pytest.raises(InputError, match=r"^--hp epsilon=1.5: must be a number in \[0, 1\]$"):
        hp(epsilon=1.5)


@pytest.mark.parametrize("temperature", [1e3, 1.0, 1e-3, 1e-300, 5e-324, 0.0])
def test_boltzmann_is_stable(temperature):
    rule = Boltzmann(hp(temperature=temperature, temperature_schedule="constant"), 4)
    rng = np.random.default_rng(0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow / invalid-value warnings either
        for q_row in ([1000.0, 2500.0, 3000.0, -5000.0], [1e6, -1e6, 1e6 - 1, 0.0]):
            p = rule.probabilities(np.array(q_row))
            assert np.isfinite(p).all() and p.sum() == pytest.approx(1.0)
            a = rule.select(np.array(q_row), rng)
            assert 0 <= a < 4
            if temperature <= 1e-3:  # T near 0: the greedy limit
                assert p.argmax() == int(np.argmax(q_row)) and p.max() == pytest.approx(1.0)


def test_boltzmann_samples_the_softmax():
    rule = Boltzmann(hp(temperature=0.5, temperature_schedule="constant"), 3)
    q_row = np.array([1.0, 0.5, 0.0])
    want = np.exp(q_row / 0.5) / np.exp(q_row / 0.5).sum()
    np.testing.assert_allclose(rule.probabilities(q_row), want)
    rng = np.random.default_rng(1)
    counts = np.bincount([rule.select(q_row, rng) for _ in range(20000)], minlength=3)
    np.testing.assert_allclose(counts / 20000, want, atol=0.015)
    ties = rule.probabilities(np.array([2.0, 2.0, -1e4]))
    np.testing.assert_allclose(ties, [0.5, 0.5, 0.0])


def test_sa_metropolis_criterion():
    t = 0.01
    rule = SimulatedAnnealing(hp(temperature=t, temperature_schedule="constant"), 2)
    assert rule.acceptance(0.0) == 1.0  # as good as the greedy action: always accepted
    assert rule.acceptance(-t * math.log(2)) == pytest.approx(0.5)
    assert rule.acceptance(-1e4) == 0.0
    # q = [0, -T ln 2]: a_r is action 1 half the time and then accepted half the time.
    rng = np.random.default_rng(2)
    picks = [rule.select(np.array([0.0, -t * math.log(2)]), rng) for _ in range(20000)]
    assert np.mean(picks) == pytest.approx(0.25, abs=0.015)
    cold = SimulatedAnnealing(hp(temperature=0.0, temperature_schedule="constant"), 2)
    assert all(cold.select(np.array([1.0, 0.0]), rng) == 0 for _ in range(200))
    # Guo et al.'s cooling T_{k+1} = lambda T_k, per episode.
    cooling = SimulatedAnnealing(hp(temperature=1.0, temperature_decay=0.5), 2)
    cooling.end_episode()
    assert cooling.stats() == {"train/temperature": 0.5}


class FixedDraws:
    """An rng whose clone draws are given (the q rows below have no ties to break)."""

    def __init__(self, clones, n_actions=4):
        self.uniforms = (np.array(clones) + 0.5) / n_actions  # floor(u * n) = the clone

    def random(self, size=None):
        assert size == len(self.uniforms)
        return self.uniforms


def literal_hypermutation(q_row, a_r, clones):
    """Seed 000's pseudo-code, line by line."""
    a, fit = a_r, 0.0
    for a_g in clones:
        if abs(q_row[a_g] - q_row[a_r]) > fit:
            a, fit = a_g, abs(q_row[a_g] - q_row[a_r])
    return a


def test_hypermutation_follows_the_pseudo_code():
    q_row = np.array([5.0, 1.0, 4.0, 1.0])  # greedy a_R = 0
    rule = Hypermutation(hp(clone_beta=1.0, clone_beta_schedule="constant", clone_n=4), 4)
    assert rule.n_clones == 8
    for clones in ([2, 2, 0, 2, 0, 2, 2, 0], [0, 2, 3, 1, 0, 0, 2, 0], [0] * 8, [3, 1] * 4):
        want = literal_hypermutation(q_row, 0, clones)
        assert rule.select(q_row, FixedDraws(clones)) == want
    assert rule.select(q_row, FixedDraws([2, 3, 1, 0, 0, 0, 0, 0])) == 3  # first of the most unlike
    assert rule.select(q_row, FixedDraws([0] * 8)) == 0  # no clone differs: stay greedy


def test_hypermutation_clone_count_and_update():
    # N_c = sum_{i=1..n} round(beta N / i): beta 1, N 4, n 4 -> 4 + 2 + 1 + 1
    assert Hypermutation(hp(clone_beta=1.0, clone_n=4), 4).n_clones == 8
    assert Hypermutation(hp(clone_beta=1.0, clone_n=3), 8).n_clones == 8 + 4 + 3
    assert round_half_up(2.5) == 3 and round_half_up(0.5) == 1 and round_half_up(0.49) == 0
    rule = Hypermutation(hp(clone_beta=1.0, clone_beta_decay=0.5, clone_n=1), 4)
    counts = [rule.n_clones]
    for _ in range(4):
        rule.end_episode()  # "update N_c" after each episode
        counts.append(rule.stats()["train/n_clones"])
    assert counts == [4, 2, 1, 1, 0]  # 4, 2, 1, 0.5 -> 1, 0.25 -> 0
    rng = np.random.default_rng(3)
    q_row = np.array([0.0, 1.0, 0.5, -2.0])
    assert all(rule.select(q_row, rng) == 1 for _ in range(100))  # N_c = 0: greedy
    many = Hypermutation(hp(clone_beta=16.0, clone_beta_schedule="constant"), 4)
    picks = [many.select(q_row, rng) for _ in range(200)]
    assert picks.count(3) == 200  # 64 clones: the action least like the greedy one, surely


def test_bad_rule_settings_are_input_errors():
    for bad, key in (
        ({"explore": "softmax"}, "explore"),
        ({"explore": "hypermutation", "clone_n": 0}, "clone_n"),
        ({"explore": "boltzmann", "temperature": -1.0}, "temperature"),
        ({"epsilon_schedule": "linear", "epsilon_decay": 0}, "epsilon_decay"),
    ):
        with pytest.raises(InputError, match=f"^--hp {key}="):
            hp(**bad)
    with pytest.raises(InputError, match="backward_base"):
        ALGOS["bqsa"](envs.make("maze:regular-3x3"), {"backward_base": "sa"}, 0)
    with pytest.raises(InputError, match="unknown hyperparameter"):
        ALGOS["sarsa"].check_hyperparams({"alpha_b": 0.5})


# -- learners on the bundled mazes ------------------------------------------------------------
LEARNERS = {
    "q": [],
    "sarsa": [],
    "bqsa": [],
    "bqsa-q": ["--hp", "backward_base=q"],
    "immune": [],
}


def train_run(tmp_path: Path, algo: str, spec: str, seed: int, *extra: str) -> dict:
    run_dir = tmp_path / f"{algo}-{spec.replace(':', '-')}-{seed}"
    argv = ["--algo", algo, "--env", spec, "--seed", str(seed), "--run-dir", str(run_dir)]
    assert train.main([*argv, *extra]) == 0
    return {
        "eval": json.loads((run_dir / "eval.json").read_text()),
        "q": load_qtable(run_dir, np.load(run_dir / "qtable.npz")["q"].shape)["q"],
    }


@pytest.mark.parametrize("maze", ["regular-9x9", "random-15x15", "perfect-29x29"])
@pytest.mark.parametrize("learner", list(LEARNERS))
def test_preset_reaches_the_optimum(tmp_path, capsys, learner, maze):
    """Each learner's preset finds an optimal greedy policy within its preset's episode budget
    (seed 0). It stops at the first optimal evaluation to keep the suite fast."""
    algo = learner.split("-")[0]
    spec = f"maze:{maze}"
    args = train.build_parser().parse_args(["--algo", algo, "--env", spec])
    budget = train.resolve(args).as_dict()
    run = train_run(
        tmp_path, algo, spec, 0, *LEARNERS[learner],
        "--hp", "stop_at_optimal=true", "--eval-every", "2000",
    )  # fmt: skip
    assert run["eval"]["optimality_ratio"] == 1.0
    assert run["eval"]["episodes"] <= budget["budget"]["episodes"]


@pytest.mark.parametrize(
    "algo,extra",
    [
        # q's maze preset draws nothing (greedy, first of ties, one start): exploring starts do
        ("q", ["--hp", "env.random_start=true"]),
        ("sarsa", ["--hp", "explore=boltzmann"]),
        ("bqsa", ["--hp", "explore=sa"]),
        ("bqsa", ["--hp", "backward_base=q", "--hp", "env.random_start=true"]),
        ("immune", []),
        ("q", ["--hp", "explore=egreedy", "--hp", "epsilon_schedule=linear", "--hp",
               "epsilon=1.0", "--hp", "epsilon_decay=20"]),
    ],
)  # fmt: skip
def test_same_seed_same_q_table(tmp_path, capsys, algo, extra):
    args = ["maze:random-10x10", *extra, "--episodes", "40"]
    first = train_run(tmp_path / "a", algo, args[0], 3, *args[1:])
    again = train_run(tmp_path / "b", algo, args[0], 3, *args[1:])
    other = train_run(tmp_path / "c", algo, args[0], 4, *args[1:])
    assert np.array_equal(first["q"], again["q"])
    assert not np.array_equal(first["q"], other["q"])


def test_save_load_round_trip(tmp_path):
    env = envs.make("maze:regular-5x5")
    learner = ALGOS["bqsa"](env, {}, seed=0)
    learner.learn(Budget(episodes=5), quiet_monitor(tmp_path, learner, env, 5))
    learner.save(tmp_path)
    fresh = ALGOS["bqsa"](env, {}, seed=1)
    fresh.load(tmp_path)
    assert np.array_equal(fresh.Q, learner.Q)


def test_every_tabular_algo_is_registered():
    for algo in ("q", "sarsa", "bqsa", "immune"):
        assert issubclass(ALGOS[algo], TabularLearner)
        assert (ROOT / "hyperparams" / f"{algo}.yml").is_file()


def test_learner_stats_carry_the_rule_values(tmp_path):
    env = envs.make("maze:regular-3x3")
    stats = {
        algo: ALGOS[algo](env, extra, 0).stats()
        for algo, extra in (
            ("q", {}),
            ("sarsa", {"explore": "boltzmann"}),
            ("immune", {}),
            ("bqsa", {}),
        )
    }
    assert "train/epsilon" in stats["q"] and "train/temperature" in stats["sarsa"]
    assert "train/n_clones" in stats["immune"] and "train/backward_updates" in stats["bqsa"]


# -- the benchmark's fast scorer agrees with the world's evaluator ----------------------------
def load_benchmark():
    from benchmarks import tabular

    return tabular


@pytest.mark.parametrize("world", ["maze:random-10x10", "maze:perfect-11x11", "compound"])
def test_benchmark_scorer_matches_the_evaluator(world):
    bench = load_benchmark()
    try:
        env = envs.make(world)
    except InputError:
        pytest.skip(f"{world} not available")
    fast, slow = bench.FastEvaluator(env), world_evaluator(env)
    rng = np.random.default_rng(0)
    model = env.unwrapped.model
    q_opt = ALGOS["vi"](env, {}, 0)
    q_opt.Q = q_opt.solve()
    tables = [rng.normal(size=(model.n_states, model.n_actions)) for _ in range(5)]
    for q in [*tables, q_opt.Q]:
        policy = lambda s, q=q: q[np.asarray(s)].argmax(-1)  # noqa: E731
        got, want = fast(policy), slow(policy)
        for key in got:
            assert got[key] == pytest.approx(want[key], abs=1e-12), key


def test_benchmark_counts_episodes_to_optimal():
    bench = load_benchmark()
    run = bench.run_one((bench.Config("bqsa", "bqsa"), "maze:regular-5x5", 0, 200, False))
    assert run.solved_at == run.episodes and run.first_at(1.0) == run.solved_at
    full = bench.run_one((bench.Config("bqsa", "bqsa"), "maze:regular-5x5", 0, 60, True))
    assert full.episodes == 60 and full.solved_at == run.solved_at  # same seed, same run
