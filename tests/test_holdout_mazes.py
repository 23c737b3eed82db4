"""The held-out maze family (envs/generators.py): the kinds the bundled set lacks, checked with
an independent BFS, and two splits that share no maze."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import bfs_block

import envs
from envs.generators import HOLDOUT, holdout_mazes, marked_csv, perfect_maze, room_maze
from envs.grid import parse_csv


def test_marked_csv_round_trips_border_and_markers():
    free = perfect_maze(7, 9, seed=4)
    for chars in (False, True):
        text = marked_csv(free, [(0, 0), (6, 0)], [(6, 8)], border=True, chars=chars)
        grid = parse_csv(text, "m")
        assert grid.shape == (9, 11)
        assert not grid.free[0].any() and not grid.free[:, 0].any()  # the wall border
        assert np.array_equal(grid.free[1:-1, 1:-1], free)
        assert sorted(grid.starts) == [(1, 1), (7, 1)] and grid.goals == ((7, 9),)
        assert ("#" in text) == chars and ("," in text) != chars


def test_room_is_open_and_connected():
    free = room_maze(10, 12, pillars=0.5, seed=2)
    assert free[::2].all() and free[:, ::2].all()  # even rows and columns stay free
    cells = [tuple(rc) for rc in np.argwhere(free)]
    assert all(bfs_block(free, (0, 0), c) >= 0 for c in cells)


@pytest.mark.parametrize("split", ["tune", "report"])
def test_every_holdout_maze_loads_and_is_what_its_name_says(tmp_path, split):
    mazes = holdout_mazes(split)
    assert len(mazes) == len(HOLDOUT) >= 12
    for name, text in mazes.items():
        path = tmp_path / f"{name}.csv"
        path.write_text(text)
        env = envs.make(f"maze:{path}").unwrapped
        props = env.properties()
        rows, cols = env.grid.shape
        assert 5 <= rows <= 31 and 5 <= cols <= 31, name
        assert f"{rows}x{cols}" in name
        free = env.grid.free
        for s in env.model.starts:  # the world's BFS against an independent one
            d = min(bfs_block(free, env.model.cell(s), g) for g in env.goals)
            assert env.distances[s] == d
        if name.startswith("room"):
            assert props["starts"] == props["free_cells"] - 1
        if name.startswith("loops") or name.startswith("room"):
            assert props["loops"] == 1
        if name.startswith("perfect") or name.startswith("prim"):
            assert props["loops"] == 0
        if "2s3g" in name:
            assert (props["starts"], props["goals"]) == (2, 3)
        if name.endswith("-plain"):
            assert set("".join(text.split()).replace(",", "")) <= {"0", "1"}
            assert env.starts == [(0, 0)] and env.goals == [(rows - 1, cols - 1)]
        if name.endswith("-marked"):
            assert "S" in text and "G" in text


def test_the_two_splits_share_no_maze():
    tune, report = holdout_mazes("tune"), holdout_mazes("report")
    assert tune.keys() == report.keys()
    assert all(tune[name] != report[name] for name in tune)
    assert holdout_mazes("report") == report  # the same seeds give the same files
