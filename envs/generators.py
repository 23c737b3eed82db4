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
- `room`: an open room with pillars, where every free cell is a start.

`marked_csv` writes a free-cell mask as a user would draw it (a wall border, `S`/`G` markers,
`#`/`.` characters or `1`/`0` tokens). `holdout_mazes(split)` is a family of such files that no
preset was tuned on (benchmarks/holdout.py): the `tune` and `report` splits come from disjoint
generator seeds.

`python -m envs.generators` rewrites the bundled files in envs/mazes/ from BUNDLED; a test checks
that every bundled file is exactly what its recipe gives.
"""

from __future__ import annotations

import argparse

import numpy as np

from envs.grid import to_csv
from safeio.atomic import write_text
from safeio.errors import InputError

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


def room_maze(rows: int, cols: int, pillars: float = 0.3, seed: int = 0) -> np.ndarray:
    """An open room: every cell free but pillars, drawn with probability `pillars` on the cells
    at odd (row, col); the even rows and columns stay free, so every free cell is connected."""
    if rows < 2 or cols < 2:
        raise InputError(f"room {rows}x{cols}: needs at least 2x2")
    rng = np.random.default_rng(seed)
    free = np.ones((rows, cols), dtype=bool)
    odd = np.zeros((rows, cols), dtype=bool)
    odd[1::2, 1::2] = True
    free[odd & (rng.random((rows, cols)) < pillars)] = False
    return free


def random_free_cells(free: np.ndarray, n: int, rng: np.random.Generator, avoid=()) -> list:
    """`n` distinct free cells, none of them in `avoid`."""
    avoid = set(avoid)
    cells = [tuple(map(int, rc)) for rc in np.argwhere(free) if tuple(rc) not in avoid]
    return [cells[k] for k in rng.choice(len(cells), size=n, replace=False)]


def marked_csv(
    free: np.ndarray,
    starts: list | None = None,
    goals: list | None = None,
    border: bool = True,
    chars: bool = False,
) -> str:
    """A maze file as a user draws one: an optional wall border, `S`/`G` markers (cells of
    `free`'s coordinates), and `#.SG` characters (`chars`) or comma-separated `1,0,S,G`."""
    free = np.asarray(free, dtype=bool)
    wall, empty = ("#", ".") if chars else ("1", "0")
    tokens = np.where(free, empty, wall).astype(object)
    for kind, cells in (("S", starts or []), ("G", goals or [])):
        for r, c in cells:
            tokens[r, c] = kind
    if border:
        rows, cols = tokens.shape
        framed = np.full((rows + 2, cols + 2), wall, dtype=object)
        framed[1:-1, 1:-1] = tokens
        tokens = framed
    sep = "" if chars else ","
    return "\n".join(sep.join(row) for row in tokens.tolist()) + "\n"


# The held-out family: (name, kind, arguments), seeds added by `holdout_mazes`. Sizes are the
# file's (a border adds two), 5 to 31 cells a side. Kinds the bundled set lacks: a wall border
# with S/G markers, loops, open rooms where every cell is a start, several starts and goals,
# non-square mazes, and the reference study's plain 0/1 style.
HOLDOUT = (
    ("perfect-5x5-marked", "perfect", {"rows": 3, "cols": 3, "chars": True}),
    ("perfect-11x11-marked", "perfect", {"rows": 9, "cols": 9, "chars": True}),
    ("prim-15x15-marked", "perfect", {"rows": 13, "cols": 13, "method": "prim"}),
    ("perfect-31x31-plain", "perfect", {"rows": 31, "cols": 31, "plain": True}),
    ("prim-29x29-plain", "perfect", {"rows": 29, "cols": 29, "method": "prim", "plain": True}),
    ("loops-21x21-marked", "perfect", {"rows": 19, "cols": 19, "extra_openings": 20}),
    ("loops-25x25-plain", "perfect", {"rows": 25, "cols": 25, "extra_openings": 30,
                                      "plain": True}),
    ("room-7x9", "room", {"rows": 5, "cols": 7}),
    ("room-12x12", "room", {"rows": 10, "cols": 10, "chars": True}),
    ("multi-17x17-2s3g", "perfect", {"rows": 15, "cols": 15, "extra_openings": 8,
                                     "n_starts": 2, "n_goals": 3}),
    ("perfect-11x23-marked", "perfect", {"rows": 9, "cols": 21}),
    ("random-9x17-plain", "random", {"rows": 9, "cols": 17, "density": 0.3, "plain": True}),
    ("random-19x19-marked", "random", {"rows": 17, "cols": 17, "density": 0.35}),
    ("loops-13x27-3s", "perfect", {"rows": 11, "cols": 25, "extra_openings": 12,
                                   "n_starts": 3, "chars": True}),
)  # fmt: skip
HOLDOUT_SEEDS = {"tune": 10_000, "report": 20_000}  # disjoint generator seeds per split


def holdout_maze(name: str, kind: str, args: dict, seed: int) -> str:
    """One maze file of the held-out family as text."""
    args = dict(args)
    plain, chars = args.pop("plain", False), args.pop("chars", False)
    n_starts, n_goals = args.pop("n_starts", 1), args.pop("n_goals", 1)
    rng = np.random.default_rng(seed + 7)
    if kind == "room":
        free = room_maze(**args, seed=seed)
        goals = random_free_cells(free, 1, rng)
        return marked_csv(free, None, goals, border=True, chars=chars)  # no S: all are starts
    free = (random_maze if kind == "random" else perfect_maze)(**args, seed=seed)
    if plain:
        return to_csv(free)  # start top-left, goal bottom-right
    rows, cols = free.shape
    if n_starts == 1 and n_goals == 1:
        starts, goals = [(0, 0)], [(rows - 1, cols - 1)]
    else:
        goals = random_free_cells(free, n_goals, rng)
        starts = random_free_cells(free, n_starts, rng, avoid=goals)
    return marked_csv(free, starts, goals, border=True, chars=chars)


def holdout_mazes(split: str = "report") -> dict[str, str]:
    """The held-out family's files of one split (`tune` or `report`): name -> text."""
    if split not in HOLDOUT_SEEDS:
        raise InputError(f"split {split!r}: expected one of {', '.join(HOLDOUT_SEEDS)}")
    base = HOLDOUT_SEEDS[split]
    return {name: holdout_maze(name, kind, args, base + k)
            for k, (name, kind, args) in enumerate(HOLDOUT)}  # fmt: skip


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
