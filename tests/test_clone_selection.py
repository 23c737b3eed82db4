"""Hypermutation's two readings of how a drawn clone becomes the action (issue 20):
`farthest` (the pseudo-code's loop, the default) and `roulette` (a clone with probability
proportional to its affinity |Q(s, a_g) - Q(s, a_R)|)."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

import envs
from agents import ALGOS
from agents.tabular.exploration import ExplorationArgs, Hypermutation, make_explorer
from agents.tabular.td_kernels import supported
from safeio.errors import InputError


def rule(n_clones: int, selection: str = "roulette", n_actions: int = 4) -> Hypermutation:
    beta = n_clones / n_actions  # N_c = round(beta * N) with clone_n = 1
    args = ExplorationArgs(explore="hypermutation", clone_beta=beta,
                           clone_beta_schedule="constant", clone_selection=selection)  # fmt: skip
    explorer = make_explorer(args, n_actions)
    assert explorer.n_clones == n_clones
    return explorer


def test_roulette_picks_each_action_with_the_hand_computed_probability():
    # a_R = 0; affinities |Q(a) - Q(a_R)| = 0, 4, 1, 4. Two clones, each of the 16 ordered
    # pairs with probability 1/16, then a clone by affinity / total affinity:
    #   P(0) = (0, 0) only = 1/16
    #   P(2) = (2, 2) + (2, 0) + (0, 2) + 1/5 of (2, 1), (1, 2), (2, 3), (3, 2) = 3/16 + 4/80
    #   P(1) = P(3) = (1 - P(0) - P(2)) / 2 by symmetry
    q_row = np.array([5.0, 1.0, 4.0, 1.0])
    p2 = Fraction(3, 16) + Fraction(4, 80)
    want = [Fraction(1, 16), (1 - Fraction(1, 16) - p2) / 2, p2, (1 - Fraction(1, 16) - p2) / 2]
    assert want == [Fraction(1, 16), Fraction(7, 20), Fraction(19, 80), Fraction(7, 20)]
    explorer, rng, draws = rule(2), np.random.default_rng(20), 40000
    counts = np.bincount([explorer.select(q_row, rng) for _ in range(draws)], minlength=4)
    for action, p in enumerate(want):
        se = math.sqrt(float(p) * (1 - float(p)) / draws)  # binomial standard error
        assert counts[action] / draws == pytest.approx(float(p), abs=5 * se), action


def test_roulette_given_the_clones_is_proportional_to_affinity():
    class Clones:  # the N_c clone draws fixed, the wheel's draw from a seeded generator
        def __init__(self, clones):
            self.clones, self.wheel = clones, np.random.default_rng(1)

        def random(self, size=None):
            if size is None:
                return self.wheel.random()
            return (np.array(self.clones) + 0.5) / 4

    q_row = np.array([5.0, 1.0, 4.0, 1.0])  # affinities 0, 4, 1, 4
    explorer, draws = rule(4), 20000
    rng = Clones([2, 3, 0, 2])  # affinities 1, 4, 0, 1: actions 2 with 2/6, 3 with 4/6
    counts = np.bincount([explorer.select(q_row, rng) for _ in range(draws)], minlength=4)
    assert counts[0] == counts[1] == 0
    se = math.sqrt((1 / 3) * (2 / 3) / draws)
    assert counts[2] / draws == pytest.approx(1 / 3, abs=5 * se)


def test_no_clones_or_no_affinity_give_the_greedy_action():
    rng = np.random.default_rng(0)
    q_row = np.array([0.0, 2.0, -1.0, 0.5])
    assert all(rule(0).select(q_row, rng) == 1 for _ in range(200))  # N_c = 0: a_R
    # one best action: a_R only when all 8 clones are a_R itself ((1/4)^8 per pick)
    picks = [rule(8).select(np.array([1.0, 1.0, 3.0, 1.0]), rng) for _ in range(400)]
    assert picks.count(2) < 3
    # an all-equal row: every affinity 0, so the pick is a_R, the greedy tie-break itself
    tie = np.full(4, 3.0)
    for seed in range(20):
        want = int(np.random.default_rng(seed).integers(4))  # argmax_random_tie's draw
        assert rule(8).select(tie, np.random.default_rng(seed)) == want


def test_n_c_one_is_the_same_rule_bit_for_bit():
    q_row = np.array([0.0, 3.0, 1.0, 3.0])
    a, b = rule(1, "farthest"), rule(1, "roulette")
    ra, rb = np.random.default_rng(5), np.random.default_rng(5)
    assert [a.select(q_row, ra) for _ in range(500)] == [b.select(q_row, rb) for _ in range(500)]


def test_default_is_farthest_and_other_values_are_input_errors():
    assert ExplorationArgs().clone_selection == "farthest"
    learner = ALGOS["immune"](envs.make("maze:regular-3x3"), {}, 0)
    assert learner.args.clone_selection == "farthest" and not learner.explorer.roulette
    with pytest.raises(InputError, match="clone_selection"):
        rule(2, "closest")
    with pytest.raises(InputError, match="clone_selection"):
        ALGOS["immune"](envs.make("maze:regular-3x3"), {"clone_selection": "nearest"}, 0)


@pytest.mark.parametrize("selection, compiled", [("farthest", True), ("roulette", False)])
def test_only_farthest_clones_run_compiled(selection, compiled):
    env = envs.make("maze:regular-3x3")
    learner = ALGOS["q"](env, {"explore": "hypermutation", "clone_selection": selection}, 0)
    assert supported(learner) == compiled  # agents/tabular/td_kernels.py compiles `farthest` only
