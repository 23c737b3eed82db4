"""Maze files: the CSV and .npy readers against independent readers and BFS, the bundled
mazes against their recipes, and every malformed input against the error contract."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import envs
from envs.generators import BUNDLED, bundled_csv, perfect_maze, random_maze, regular_maze
from envs.grid import MAX_CELLS, load_grid, parse_csv
from envs.maze import bundled_mazes
from safeio.errors import InputError
from tests.conftest import MAZES, anchor, bfs_block, bfs_gym_maze, read_01_csv, run_cli

PRML = {"maze-sample-3x3.csv": 4, "maze-sample-5x5.csv": 8, "maze-sample-10x10.csv": 18}
GYM = {
    "maze2d_3x3.npy": 4,
    "maze2d_5x5.npy": 14,
    "maze2d_10x10.npy": 62,
    "maze2d_100x100.npy": 2844,
}


def optimum_json(capsys, spec: str) -> dict:
    from agents.cli import evaluate

    assert evaluate.main(["--optimum", "--env", spec, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("name,steps", PRML.items())
def test_reference_csv_optimum_equals_bfs(capsys, name, steps):
    path = anchor(f"prml-csv/{name}")
    result = optimum_json(capsys, f"maze:{path}")
    assert result["starts"] == [[0, 0]]
    assert result["optimal_steps"] == [bfs_block(read_01_csv(path))] == [steps]


@pytest.mark.parametrize("name,steps", GYM.items())
def test_gym_maze_optimum_equals_bfs(capsys, name, steps):
    path = anchor(f"gym-maze/{name}")
    result = optimum_json(capsys, f"maze:{path}")
    cells = np.load(path, allow_pickle=False)
    assert result["optimal_steps"] == [bfs_gym_maze(cells)] == [steps]
    # gym-maze's reward: +1 at the goal, -0.1/(W*H) for every other step.
    assert result["optimal_return"][0] == pytest.approx(1 - (steps - 1) * 0.1 / cells.size)


@pytest.mark.parametrize("name", sorted(BUNDLED))
def test_bundled_optimum_equals_bfs(capsys, name):
    result = optimum_json(capsys, f"maze:{name}")
    assert result["optimal_steps"] == [bfs_block(read_01_csv(MAZES / f"{name}.csv"))]


@pytest.mark.parametrize("name", sorted(BUNDLED))
def test_bundled_files_are_their_recipes(name):
    assert (MAZES / f"{name}.csv").read_text() == bundled_csv(name)


def test_every_bundled_file_has_a_recipe():
    assert bundled_mazes() == sorted(BUNDLED)


def test_student_npy_with_walled_off_cells_loads_and_skips_them():
    path = anchor("student-csv/maze2d_regular_5x5.npy")
    world = envs.make(f"maze:{path}", random_start=True).unwrapped
    unreachable = int((world.distances < 0).sum())
    assert unreachable == 2  # as the anchors README says
    for seed in range(50):
        s, _ = world.reset(seed=seed)
        assert world.distances[s] > 0


# -- the families --------------------------------------------------------------------------
@pytest.mark.parametrize("n,steps", [(3, 4), (5, 16), (7, 24)])
def test_regular_matches_the_study(n, steps):
    """The reference study's regular mazes need 4, 16 and 24 moves (seed 001's table)."""
    assert bfs_block(regular_maze(n, n)) == steps


@pytest.mark.parametrize("n", [3, 5, 9, 15])
def test_regular_forces_the_long_way(n):
    """The route winds through the corridors: k = (n-1)/2 wall rows, k corridors of n-1 moves and
    2 moves per wall row, plus the last corridor when the last gap is on the left. And there is
    no shortcut: walling any cell of a corridor's middle disconnects the goal."""
    free = regular_maze(n, n)
    k = (n - 1) // 2
    assert bfs_block(free) == (k + (k % 2 == 0)) * (n - 1) + 2 * k
    for r in range(0, n - 1, 2):
        cut = free.copy()
        cut[r, n // 2] = False
        assert bfs_block(cut) == -1


@pytest.mark.parametrize("n,seed", [(7, 0), (10, 3), (15, 9), (12, 5)])
def test_random_has_manhattan_optimum_and_broad_routes(n, seed):
    """As in the study (random 7x7: 12, 10x10: 18, 15x15: 28 moves), the optimum is the
    Manhattan distance; and walls cover roughly the density asked for."""
    free = random_maze(n, n, density=0.3, seed=seed)
    assert bfs_block(free) == 2 * (n - 1)
    assert 0.1 < 1 - free.mean() < 0.4


@pytest.mark.parametrize("method", ["dfs", "prim"])
@pytest.mark.parametrize("n,seed", [(11, 0), (15, 1), (21, 2)])
def test_perfect_is_a_spanning_tree(method, n, seed):
    """Perfect: every cell reachable and exactly one route between two cells (edges = cells-1)."""
    free = perfect_maze(n, n, seed=seed, method=method)
    cells = free[::2, ::2]
    assert cells.all()
    edges = free[1::2, ::2].sum() + free[::2, 1::2].sum()
    assert edges == cells.size - 1
    assert bfs_block(free) > 0


def test_perfect_extra_openings_add_loops():
    closed = perfect_maze(15, 15, seed=4)
    opened = perfect_maze(15, 15, seed=4, extra_openings=10)
    assert opened.sum() == closed.sum() + 10
    assert bfs_block(opened) <= bfs_block(closed)


def test_same_seed_same_maze():
    assert np.array_equal(random_maze(9, 9, seed=1), random_maze(9, 9, seed=1))
    assert np.array_equal(perfect_maze(9, 9, seed=1), perfect_maze(9, 9, seed=1))


# -- the format ------------------------------------------------------------------------------
def test_markers_and_no_comma_lines():
    grid = parse_csv("S..#\n.#..\n...G\n", "t.csv")
    assert grid.starts == ((0, 0),) and grid.goals == ((2, 3),)
    assert grid.free.tolist()[0] == [True, True, True, False]


def test_drawn_maze_without_start_makes_every_cell_a_start():
    grid = parse_csv("..#\n..G\n", "t.csv")
    assert set(grid.starts) == {(0, 0), (0, 1), (1, 0), (1, 1)}


def test_indentation_spaces_and_no_final_newline():
    grid = parse_csv("  0, 1, 0\n  0 ,0, 0\n0, 1, 0", "t.csv")
    assert grid.shape == (3, 3) and grid.starts == ((0, 0),) and grid.goals == ((2, 2),)


def test_several_goals():
    grid = parse_csv("S,0,G\n0,1,0\nG,0,0", "t.csv")
    assert set(grid.goals) == {(0, 2), (2, 0)}


def test_1000x1000_loads(tmp_path):
    free = np.ones((1000, 1000), dtype=bool)
    free[1::2, :-1] = False  # serpentine-like bands keep it a real maze
    path = tmp_path / "big.csv"
    path.write_text("\n".join("".join("." if f else "#" for f in row) for row in free))
    env = envs.make(f"maze:{path}").unwrapped
    assert env.observation_space.n == int(free.sum())


BAD_FILES = {
    "ragged.csv": ("0, 0, 0\n0, 0\n0, 0, 0\n", ":2: row has 2 cells, expected 3"),
    "token.csv": ("0, 0, 0\n0, x, 0\n0, 0, 0\n", ":2: unknown token 'x' in column 2"),
    "empty.csv": ("\n  \n", "empty maze file"),
    "binary.csv": (b"\x00\x01\x02\xff", "not a text file"),
    "walls.csv": ("1, 1\n1, 1\n", "no free cell"),
    "unreachable.csv": ("0, 1, 0\n1, 1, 0\n0, 0, 0\n", "start (0, 0) cannot reach any goal"),
    "startwall.csv": ("1, 0\n0, 0\n", "start (0, 0) is on a wall"),
    "goalwall.csv": ("0, 0\n0, 1\n", "goal (1, 1) is on a wall"),
    "gap.csv": ("0, 0\n\n0, 0\n", ":2: empty row"),
    "bad.npy": (b"\x93NUMPY garbage", "not a readable .npy array"),
    "huge.csv": ("\n".join(["." * 1025] * 1025), "cells, limit is 1048576"),
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_maze_gets_one_error_line(tmp_path, name):
    content, expected = BAD_FILES[name]
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    run_dir = tmp_path / "run"
    proc = run_cli("train.py", "--algo", "vi", "--env", f"maze:{path}", "--run-dir", str(run_dir))
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert str(path) in lines[0] and expected in lines[0]
    assert "Traceback" not in proc.stderr + proc.stdout
    assert not run_dir.exists()


def test_oversized_grid_is_refused(tmp_path):
    side = int(MAX_CELLS**0.5) + 1
    path = tmp_path / "huge.csv"
    path.write_text("\n".join("." * side for _ in range(side)))
    with pytest.raises(InputError, match=f"{path}: maze has {side}x{side}"):
        load_grid(path)


def test_unknown_bundled_name_lists_the_bundled_ones():
    with pytest.raises(InputError, match="random-10x10"):
        envs.make("maze:no-such-maze")


def test_missing_file():
    with pytest.raises(InputError, match="no such maze file"):
        envs.make("maze:" + str(Path("nowhere") / "x.csv"))
