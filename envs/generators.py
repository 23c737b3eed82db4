"""Seeded generators of block mazes (start top-left, goal bottom-right), and the bundled files.

Three families, as in the reference study (seed 001) and DeepMaze:
- `random`: random wall cells at a given density around a guaranteed monotone (right/down) route,
  so the shortest path has the Manhattan length, as the study's random mazes did (7x7: 12,
  10x10: 18, 15x15: 28 moves), and many equally short routes exist ("broad route space").
- `regular`: serpentine corridors; every other row is a wall with a gap alternately at the right
  and the left end, so the only route winds through every corridor (180-degree turns).
- `perfect`: perfect mazes (exactly one route between any two cells) by randomized depth-first
  search or randomized Prim on the cells at even coordinates of an odd-sized block grid;
  `extra_openings` knocks out that many more walls to make loops.

`python -m envs.generators` rewrites the bundled files in envs/mazes/ from BUNDLED; a test checks
that every bundled file is exactly what its recipe gives.
"""

from __future__ import annotations

import argparse

import numpy as np

from envs.atomic import write_text
from envs.errors import InputError
from envs.grid import to_csv

DEFAULT_DENSITY = 0.3


def random_maze(
    rows: int, cols: int, density: float = DEFAULT_DENSITY, seed: int = 0
) -> np.ndarray:
    """Free-cell mask: random walls at `density`, around a random monotone start-goal route."""
    if rows < 2 or cols < 2:
        raise InputError(f"random maze {rows}x{cols}: needs at least 2x2")
    if not 0.0 <= density < 1.0:
        raise InputError(f"density={density}: must be in [0, 1)")
    rng = np.random.default_rng(seed)
    free = rng.random((rows, cols)) >= density
    # The guaranteed route: a random order of (rows-1) downs and (cols-1) rights.
    moves = rng.permutation([1] * (rows - 1) + [0] * (cols - 1))
    r = c = 0
    free[0, 0] = True
    for down in moves:
        r, c = (r + 1, c) if down else (r, c + 1)
        free[r, c] = True
    return free


def regular_maze(rows: int, cols: int) -> np.ndarray:
    """Serpentine: free corridors on even rows, wall rows between with alternating end gaps."""
    if rows < 3 or rows % 2 == 0 or cols < 2:
        raise InputError(f"regular maze {rows}x{cols}: needs an odd number of rows >= 3, cols >= 2")
    free = np.ones((rows, cols), dtype=bool)
    for k, r in enumerate(range(1, rows, 2)):
        free[r] = False
        free[r, cols - 1 if k % 2 == 0 else 0] = True
    return free


def perfect_maze(
    rows: int, cols: int, seed: int = 0, method: str = "dfs", extra_openings: int = 0
) -> np.ndarray:
    """A perfect maze on an odd-sized block grid: cells at even (row, col), walls between."""
    if rows < 3 or cols < 3 or rows % 2 == 0 or cols % 2 == 0:
        raise InputError(f"perfect maze {rows}x{cols}: needs odd sizes >= 3")
    if method not in ("dfs", "prim"):
        raise InputError(f"method={method!r}: expected dfs or prim")
    rng = np.random.default_rng(seed)
    cell_rows, cell_cols = rows // 2 + 1, cols // 2 + 1
    free = np.zeros((rows, cols), dtype=bool)
    visited = np.zeros((cell_rows, cell_cols), dtype=bool)

    def neighbours(r: int, c: int) -> list[tuple[int, int]]:
        steps = ((-1, 0), (0, 1), (1, 0), (0, -1))
        return [
            (r + dr, c + dc)
            for dr, dc in steps
            if 0 <= r + dr < cell_rows and 0 <= c + dc < cell_cols
        ]

    def carve(a: tuple[int, int], b: tuple[int, int]) -> None:
        visited[b] = True
        free[2 * b[0], 2 * b[1]] = True
        free[a[0] + b[0], a[1] + b[1]] = True  # the wall block between a and b

    visited[0, 0] = free[0, 0] = True
    if method == "dfs":
        stack = [(0, 0)]
        while stack:
            here = stack[-1]
            options = [n for n in neighbours(*here) if not visited[n]]
            if not options:
                stack.pop()
                continue
            there = options[rng.integers(len(options))]
            carve(here, there)
            stack.append(there)
    else:  # randomized Prim: grow from a random frontier edge
        frontier = [((0, 0), n) for n in neighbours(0, 0)]
        while frontier:
            here, there = frontier.pop(int(rng.integers(len(frontier))))
            if visited[there]:
                continue
            carve(here, there)
            frontier += [(there, n) for n in neighbours(*there) if not visited[n]]
    if extra_openings:
        walls = [
            (r, c) for r in range(rows) for c in range(cols) if not free[r, c] and (r + c) % 2 == 1
        ]  # walls between two cells
        for k in rng.permutation(len(walls))[:extra_openings]:
            free[walls[k]] = True
    return free


# name -> (generator, keyword arguments): the recipe of every bundled maze.
BUNDLED: dict[str, tuple] = {
    **{f"regular-{n}x{n}": (regular_maze, {"rows": n, "cols": n}) for n in (3, 5, 7, 9)},
    **{
        f"random-{n}x{n}": (
            random_maze,
            {"rows": n, "cols": n, "density": DEFAULT_DENSITY, "seed": n},
        )
        for n in (7, 10, 15)
    },
    **{
        f"perfect-{n}x{n}": (perfect_maze, {"rows": n, "cols": n, "seed": n, "method": "dfs"})
        for n in (11, 15, 21, 29)
    },
}


def bundled_csv(name: str) -> str:
    generator, kwargs = BUNDLED[name]
    return to_csv(generator(**kwargs))


def main(argv: list[str] | None = None) -> None:
    from envs.maze import MAZE_DIR

    parser = argparse.ArgumentParser(description="Rewrite the bundled mazes from their recipes.")
    parser.parse_args(argv)
    for name in BUNDLED:
        write_text(MAZE_DIR / f"{name}.csv", bundled_csv(name))
        print(f"wrote {MAZE_DIR / name}.csv")


if __name__ == "__main__":
    main()
