"""The ten-start mazes of benchmarks/tenstarts.py (issue 38, item 5): each file has ten `S`
cells and one `G`, all on free cells, each start reaching the goal (a BFS of our own), and
the world reads them as a ten-start maze."""

from __future__ import annotations

from collections import deque

import pytest

import envs
from benchmarks.tenstarts import MAZES, ten_start_mazes


def bfs_steps(grid: list[list[str]], start: tuple[int, int]) -> int | None:
    """Moves from `start` to the nearest `G`, walls `1`, None when no `G` is reachable."""
    rows, cols = len(grid), len(grid[0])
    seen, todo = {start}, deque([(start, 0)])
    while todo:
        (r, c), d = todo.popleft()
        if grid[r][c] == "G":
            return d
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= nr < rows and 0 <= nc < cols and grid[nr][nc] != "1" and (nr, nc) not in seen:
                seen.add((nr, nc))
                todo.append(((nr, nc), d + 1))
    return None


@pytest.mark.parametrize("split", sorted(MAZES))
def test_ten_start_mazes(split, tmp_path):
    texts = ten_start_mazes(split)
    assert len(texts) == len(MAZES[split])
    for name, text in texts.items():
        grid = [line.split(",") for line in text.splitlines()]
        cells = [(r, c) for r, row in enumerate(grid) for c, v in enumerate(row)]
        starts = [rc for rc in cells if grid[rc[0]][rc[1]] == "S"]
        assert len(starts) == 10 and sum(grid[r][c] == "G" for r, c in cells) == 1, name
        steps = [bfs_steps(grid, s) for s in starts]
        assert None not in steps, name
        path = tmp_path / f"{name}.csv"
        path.write_text(text)
        props = envs.world_properties(f"maze:{path}")
        assert props["starts"] == 10, name
        assert props["optimal_steps"] == max(steps), name
    assert ten_start_mazes(split) == texts  # the same files every time


def test_the_tune_split_has_a_loop_maze_as_large_as_the_checks():
    """Item 1 of the second pass: a preset tuned on `tune` has met the check split's hardest
    kind, loops at 31x31 (loops-31x31-10s failed there with the first defaults)."""

    def largest_loop_maze(split: str) -> int:
        return max(a["rows"] * a["cols"] for _, _, a in MAZES[split] if a.get("extra_openings"))

    assert largest_loop_maze("tune") >= largest_loop_maze("check")
    names = [{name for name, _, _ in MAZES[split]} for split in sorted(MAZES)]
    assert not set.intersection(*names)
