"""BFS, value iteration and policy iteration must agree with each other and with an independent
BFS, on generated mazes (hypothesis) and on thin-wall gym-maze arrays."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from envs.evaluation import evaluate_finite
from envs.generators import perfect_maze, random_maze, regular_maze
from envs.grid import block_grid, read_npy
from envs.grid_world import GridWorld, grid_model
from envs.planning import (
    cheapest_costs,
    evaluate_deterministic_policy,
    policy_iteration,
    shortest_steps,
    value_iteration,
)
from tests.conftest import bfs_block, bfs_gym_maze

STEP, GOAL = -0.01, 1.0


def closed_form_value(d: np.ndarray, gamma: float) -> np.ndarray:
    """V*(s) for d >= 1 steps to the goal: d-1 step rewards, then the goal reward."""
    return STEP * (1 - gamma ** (d - 1)) / (1 - gamma) + gamma ** (d - 1) * GOAL


def path_length(model, policy: np.ndarray, start: int) -> int:
    s, n = start, 0
    while not model.is_goal[s] and n <= model.n_states:
        s, n = int(model.next_state[s, policy[s]]), n + 1
    return n


free_masks = st.one_of(
    st.builds(
        lambda n, d, s: random_maze(n, n, d, s),
        st.integers(2, 12),
        st.floats(0.0, 0.6),
        st.integers(0, 10**6),
    ),
    st.builds(
        lambda n, s, m, e: perfect_maze(2 * n + 1, 2 * n + 1, s, m, e),
        st.integers(1, 6),
        st.integers(0, 10**6),
        st.sampled_from(["dfs", "prim"]),
        st.integers(0, 5),
    ),
    st.builds(lambda n, c: regular_maze(2 * n + 1, c), st.integers(1, 6), st.integers(2, 9)),
    # arbitrary wall patterns, not only our generators' (start and goal forced free)
    st.builds(
        lambda n, m, bits: np.array(bits, dtype=bool).reshape(n, m),
        st.just(5),
        st.just(6),
        st.lists(st.booleans(), min_size=30, max_size=30),
    ),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(free=free_masks, gamma=st.sampled_from([0.9, 0.99, 0.999]))
def test_bfs_vi_pi_agree(free, gamma):
    free = free.copy()
    free[0, 0] = free[-1, -1] = True
    grid = block_grid(free, None, None, "generated")
    model = grid_model(grid, STEP, GOAL)
    d = shortest_steps(model)
    start = int(model.starts[0])
    assert d[start] == bfs_block(free)
    assume(d[start] > 0)
    # Dijkstra with unit costs is BFS
    assert np.array_equal(np.where(d >= 0, d, np.inf), cheapest_costs(model))

    reach = d > 0
    v_vi, q_vi, _ = value_iteration(model, gamma)
    v_pi, pi, _ = policy_iteration(model, gamma)
    np.testing.assert_allclose(
        v_vi[reach], closed_form_value(d[reach], gamma), rtol=1e-9, atol=1e-9
    )
    np.testing.assert_allclose(
        v_pi[reach], closed_form_value(d[reach], gamma), rtol=1e-9, atol=1e-9
    )
    greedy_vi = q_vi.argmax(axis=1)
    for s in np.flatnonzero(reach):
        assert path_length(model, greedy_vi, s) == d[s]
        assert path_length(model, pi, s) == d[s]


@settings(max_examples=40, deadline=None)
@given(w=st.integers(1, 7), h=st.integers(1, 7), seed=st.integers(0, 10**6))
def test_thin_wall_mazes_agree_with_independent_bfs(tmp_path_factory, w, h, seed):
    cells = np.random.default_rng(seed).integers(0, 16, size=(w, h))
    path = tmp_path_factory.mktemp("npy") / "m.npy"
    np.save(path, cells)
    model = grid_model(read_npy(path), STEP, GOAL)
    expected = bfs_gym_maze(cells)
    assert shortest_steps(model)[model.starts[0]] == expected


def test_exact_policy_evaluation_of_a_loop():
    """A policy that bumps a wall for ever: V = r / (1 - gamma) exactly."""
    grid = block_grid(np.ones((1, 3), dtype=bool), None, None, "corridor")
    model = grid_model(grid, STEP, GOAL)
    west = np.full(model.n_states, 3)
    v = evaluate_deterministic_policy(model, west, 0.9)
    assert v[0] == pytest.approx(STEP / (1 - 0.9), rel=1e-12)


def test_evaluation_scores_optimal_and_looping_policies():
    class World(GridWorld):
        def __init__(self):
            grid = block_grid(regular_maze(5, 5), None, None, "regular")
            self._setup(grid, grid_model(grid, STEP, GOAL), False, 100, None)

    world = World()
    _, q, _ = value_iteration(world.model, 0.9)
    best = evaluate_finite(world, lambda s: q[s].argmax(-1))
    assert best["optimality_ratio"] == 1.0 and best["success_rate"] == 1.0
    assert best["mean_return"] == pytest.approx(best["optimal_return"])
    stuck = evaluate_finite(world, lambda s: np.zeros_like(s))  # always north: never arrives
    assert stuck["optimality_ratio"] == 0.0 and stuck["success_rate"] == 0.0
    assert stuck["mean_return"] == pytest.approx(100 * STEP)  # the whole step cap
