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
    q_from_v,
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
        family = "maze"  # (GridWorld's subclasses declare theirs)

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


def synchronous_value_iteration(model, gamma: float) -> np.ndarray:
    """Value iteration as the textbook writes it: every state from the last sweep's values,
    until none changes (the floating-point fixed point)."""
    v = np.zeros(model.n_states)
    while True:
        after = np.where(model.terminated, 0.0, v[model.next_state])
        v_new = (model.reward + gamma * after).max(axis=1)
        if np.array_equal(v_new, v):
            return v
        v = v_new


@pytest.mark.parametrize("spec", ["maze:random-10x10", "maze:perfect-29x29", "compound"])
@pytest.mark.parametrize("gamma", [0.9, 0.99])
def test_gauss_seidel_sweeps_reach_the_textbook_fixed_point_bit_for_bit(spec, gamma):
    import envs

    model = envs.make(spec).unwrapped.model
    v, q, sweeps = value_iteration(model, gamma)
    assert np.array_equal(v, synchronous_value_iteration(model, gamma))
    assert np.array_equal(q, q_from_v(model, v, gamma)) and sweeps >= 1


def test_planners_solve_a_path_of_thousands_of_moves_with_their_presets(tmp_path):
    """A serpentine of 5,000 moves: at gamma 0.99 the goal's signal (0.99^d, 1e-22) is below
    the resolution of the summed step penalties and the greedy policy is lost far from the goal;
    the planners' preset for paths past 4,000 moves raises gamma and plans it exactly."""
    import envs
    from agents.runs.run_config import resolve_config
    from agents.runs.training import run_training
    from envs.generators import marked_csv

    free = regular_maze(99, 101)
    path = tmp_path / "snake.csv"
    path.write_text(marked_csv(free, starts=[(0, 0)], goals=[(98, 100)], border=False))
    moves = bfs_block(free, goal=(98, 100))
    assert moves > 4000
    for algo in ("vi", "pi"):
        config = resolve_config(algo, f"maze:{path}")
        assert config.hyperparams["gamma"] == 1 - 1 / (4 * moves)
        result = run_training(config, None)
        assert result.metrics["optimality_ratio"] == 1.0
    model = envs.make(f"maze:{path}").unwrapped.model
    _, q, _ = value_iteration(model, 0.99)
    start = int(model.starts[0])
    assert path_length(model, q.argmax(axis=1), start) != moves  # lost at gamma 0.99
