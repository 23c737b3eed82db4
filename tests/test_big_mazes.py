"""Mazes past the bundled sizes with the default presets (issue 21): the first-of-ties greedy
rule, the budget and the evaluation cadence that scale with the maze."""

from __future__ import annotations

import numpy as np
import pytest

from agents.runs.run_config import resolve_config
from agents.runs.training import run_training
from agents.tabular.exploration import ExplorationArgs, Greedy
from envs.generators import marked_csv, perfect_maze, room_maze
from tests.conftest import bfs_block


def room(tmp_path, n=21, seed=0):
    free = room_maze(n, n, seed=seed)
    path = tmp_path / "room.csv"
    path.write_text(marked_csv(free, starts=[(0, 0)], goals=[(n - 1, n - 1)], border=False))
    return free, path


def greedy_moves(result, free) -> int:
    """Moves of the final Q-table's first-best-action path from the start (-1: never arrives),
    walked here on the grid itself."""
    world = result.learner.env.unwrapped
    q, cells = result.learner.Q, [tuple(c) for c in world.model.cells]
    index = {c: i for i, c in enumerate(cells)}
    steps = {0: (-1, 0), 1: (0, 1), 2: (1, 0), 3: (0, -1)}  # N E S W
    here, goal = (0, 0), (free.shape[0] - 1, free.shape[1] - 1)
    for moves in range(4 * free.size):
        if here == goal:
            return moves
        dr, dc = steps[int(np.argmax(q[index[here]]))]
        r, c = here[0] + dr, here[1] + dc
        if 0 <= r < free.shape[0] and 0 <= c < free.shape[1] and free[r, c]:
            here = (r, c)
    return -1


def test_first_of_ties_breaks_no_draw():
    args = ExplorationArgs.from_mapping({"explore": "greedy", "ties": "first"}, "q")
    rng = np.random.default_rng(0)
    before = rng.bit_generator.state
    assert Greedy(args, 4).select(np.array([0.5, 0.7, 0.2, 0.7]), rng) == 1
    assert rng.bit_generator.state == before


@pytest.mark.parametrize("algo", ["q", "sarsa", "bqsa", "immune"])
def test_default_presets_learn_the_shortest_path_across_an_open_room(tmp_path, algo):
    """One start in a corner, the goal in the other, many routes of equal length: the final
    policy walks a shortest one (an independent BFS on the grid)."""
    free, path = room(tmp_path)
    result = run_training(resolve_config(algo, f"maze:{path}"), None)
    assert greedy_moves(result, free) == bfs_block(free) > 0
    assert result.metrics["optimality_ratio"] == 1.0


def test_random_ties_leave_the_scored_path_on_a_stale_wall_bump(tmp_path):
    """Why the maze presets break ties to the first action: with uniform draws the training
    episodes wander among equal values while the scored policy, which takes the first, stops
    against a wall whose stale value ties the best move."""
    free, path = room(tmp_path)
    result = run_training(resolve_config("q", f"maze:{path}", hp={"ties": "random"}), None)
    assert greedy_moves(result, free) == -1 and result.metrics["success_rate"] == 0.0


def test_budget_and_cadence_grow_with_the_maze(tmp_path):
    free = perfect_maze(61, 61, seed=3, extra_openings=61)
    path = tmp_path / "block.csv"
    path.write_text(marked_csv(free, starts=[(0, 0)], goals=[(60, 60)], border=False))
    config = resolve_config("q", f"maze:{path}")
    cells = int(free.sum())
    assert config.budget.episodes == 2 * cells
    assert config.eval_every == 1000 * -(-cells // 100)  # hyperparams/cadence.yml, every learner
    result = run_training(config, None)
    assert result.metrics["optimality_ratio"] == 1.0
    assert greedy_moves(result, free) == bfs_block(free, goal=(60, 60))
