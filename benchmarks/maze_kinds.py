"""Maze kinds the project's generators (envs/generators.py: DFS/Prim perfect mazes, random walls,
rooms) do not make, for the planner benchmark (benchmarks/planner.py) and its tests.

Each generator takes an odd side n >= 3 and a numpy
generator, and returns (free mask, starts, goals); `marked_csv` writes one as a maze file with
S and G markers (no S: every free non-goal cell is a start, the loader's rule).

- `division`: recursive division (walls split chambers, one gap each), plus a few gaps more so
  some routes loop;
- `braided`: a randomized Prim spanning tree on the odd lattice with 15 % of its remaining
  walls knocked out (loops everywhere: shortest paths are not the only paths);
- `spiral`: a square spiral corridor, start at the outer end, goal at the centre;
- `corridors`: a serpentine of full-width corridors with the start and the goal on either
  side of one wall: the only way round is the whole serpentine (~n^2 / 2 moves: 842 at 41,
  5,102 at 101);
- `arena`: an open room with random pillars (20 %), 3 goals and 4 starts (under 7 a side: no
  pillars, 1 goal, 1 start);
- `many_starts`: a `braided` maze whose every free non-goal cell is a start, 2 goals.
"""

from __future__ import annotations

import numpy as np

Maze = tuple[np.ndarray, list[tuple[int, int]], list[tuple[int, int]]]


def _cell(free: np.ndarray, rng: np.random.Generator, avoid=()) -> tuple[int, int]:
    cells = [tuple(map(int, c)) for c in np.argwhere(free) if tuple(c) not in set(avoid)]
    return cells[int(rng.integers(len(cells)))]


def _far_corners(free: np.ndarray) -> tuple[tuple[int, int], tuple[int, int]]:
    rows, cols = free.shape
    return (0, 0), (rows - 1 - (rows - 1) % 2, cols - 1 - (cols - 1) % 2)


def division(n: int, rng: np.random.Generator) -> Maze:
    free = np.ones((n, n), dtype=bool)
    chambers = [(0, n - 1, 0, n - 1)]  # inclusive bounds of passage rows / cols (even indices)
    while chambers:
        r0, r1, c0, c1 = chambers.pop()
        if r1 - r0 < 2 and c1 - c0 < 2:
            continue
        horizontal = (r1 - r0 > c1 - c0) or (r1 - r0 == c1 - c0 and rng.random() < 0.5)
        if horizontal:
            wall = int(rng.choice(np.arange(r0 + 1, r1, 2)))
            gap = int(rng.choice(np.arange(c0, c1 + 1, 2)))
            free[wall, c0 : c1 + 1] = False
            free[wall, gap] = True
            chambers += [(r0, wall - 1, c0, c1), (wall + 1, r1, c0, c1)]
        else:
            wall = int(rng.choice(np.arange(c0 + 1, c1, 2)))
            gap = int(rng.choice(np.arange(r0, r1 + 1, 2)))
            free[r0 : r1 + 1, wall] = False
            free[gap, wall] = True
            chambers += [(r0, r1, c0, wall - 1), (r0, r1, wall + 1, c1)]
    _knock(free, rng, 0.05)
    start, goal = _far_corners(free)
    return free, [start], [goal]


def _knock(free: np.ndarray, rng: np.random.Generator, share: float) -> None:
    """Open `share` of the walls that separate two passages (odd row xor odd col)."""
    rows, cols = free.shape
    walls = [
        (r, c) for r in range(rows) for c in range(cols) if not free[r, c] and (r % 2) != (c % 2)
    ]
    for k in rng.permutation(len(walls))[: int(share * len(walls))]:
        free[walls[k]] = True


def braided(n: int, rng: np.random.Generator) -> Maze:
    free = np.zeros((n, n), dtype=bool)
    start = (2 * int(rng.integers((n + 1) // 2)), 2 * int(rng.integers((n + 1) // 2)))
    free[start] = True
    frontier = []

    def add(r: int, c: int) -> None:
        for dr, dc in ((-2, 0), (2, 0), (0, -2), (0, 2)):
            if 0 <= r + dr < n and 0 <= c + dc < n and not free[r + dr, c + dc]:
                frontier.append((r + dr, c + dc, r, c))

    add(*start)
    while frontier:
        r, c, pr, pc = frontier.pop(int(rng.integers(len(frontier))))
        if free[r, c]:
            continue
        free[r, c] = free[(r + pr) // 2, (c + pc) // 2] = True
        add(r, c)
    _knock(free, rng, 0.15)
    s, g = _far_corners(free)
    return free, [s], [g]


def spiral(n: int, rng: np.random.Generator) -> Maze:  # noqa: ARG001 - one maze per n
    free = np.zeros((n, n), dtype=bool)
    r, c, dr, dc = 0, 0, 0, 1
    free[0, 0] = True
    while True:
        moved = False
        for _ in range(4):  # go on straight while the cell two ahead is still wall
            r2, c2 = r + 2 * dr, c + 2 * dc
            if 0 <= r2 < n and 0 <= c2 < n and not free[r2, c2]:
                free[r + dr, c + dc] = free[r2, c2] = True
                r, c, moved = r2, c2, True
                break
            dr, dc = dc, -dr  # turn right
        if not moved:
            break
    return free, [(0, 0)], [(r, c)]


def corridors(n: int, rng: np.random.Generator) -> Maze:  # noqa: ARG001 - one maze per n
    """A serpentine over columns 2.. entered at the bottom from a corridor down column 0; the
    start (0, 0) and the goal (0, 2) are two cells apart, on either side of the wall (0, 1)."""
    free = np.zeros((n, n), dtype=bool)
    free[:, 0] = True
    free[n - 1, 1] = True
    row = n - 1
    going_right = True
    while row >= 0:
        free[row, 2:] = True
        if row >= 2:  # the turn up to the next corridor, at the far end
            free[row - 1, n - 1 if going_right else 2] = True
        going_right = not going_right
        row -= 2
    return free, [(0, 0)], [(0, 2)]


def arena(n: int, rng: np.random.Generator) -> Maze:
    small = n < 7
    free = rng.random((n, n)) >= (0.0 if small else 0.2)
    goals: list[tuple[int, int]] = []
    for _ in range(1 if small else 3):
        goals.append(_cell(free, rng, goals))
    reach = reachable(free, goals)  # the starts: cells a goal can be reached from
    starts: list[tuple[int, int]] = []
    for _ in range(1 if small else 4):
        starts.append(_cell(reach, rng, goals + starts))
    return free, starts, goals


def reachable(free: np.ndarray, goals) -> np.ndarray:
    """The free cells from which a goal can be reached (a flood fill from the goals)."""
    seen = np.zeros_like(free)
    stack = list(goals)
    for cell in stack:
        seen[cell] = True
    while stack:
        r, c = stack.pop()
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            inside = 0 <= nr < free.shape[0] and 0 <= nc < free.shape[1]
            if inside and free[nr, nc] and not seen[nr, nc]:
                seen[nr, nc] = True
                stack.append((nr, nc))
    return seen


def many_starts(n: int, rng: np.random.Generator) -> Maze:
    free, _, _ = braided(n, rng)
    goals = [_cell(free, rng)]
    goals.append(_cell(free, rng, goals))
    return free, [], goals


KINDS = {
    "division": division,
    "braided": braided,
    "spiral": spiral,
    "corridors": corridors,
    "arena": arena,
    "many_starts": many_starts,
}


def make(kind: str, n: int, seed: int) -> Maze:
    """The `kind` maze of side n for `seed` (the same maze for the same three). `spiral` and
    `corridors` are one layout per n, turned and mirrored by the seed (8 orientations; seed 0:
    as drawn)."""
    rng = np.random.default_rng([seed, n, list(KINDS).index(kind)])
    free, starts, goals = KINDS[kind](n, rng)
    if kind in ("spiral", "corridors") and seed:
        free, starts, goals = oriented(free, starts, goals, int(rng.integers(8)))
    return free, starts, goals


def oriented(free: np.ndarray, starts, goals, k: int) -> Maze:
    """The square maze turned by k % 4 quarter turns, then mirrored left-right if k >= 4."""
    n = free.shape[0]

    def move(cell):
        r, c = cell
        for _ in range(k % 4):  # np.rot90: (r, c) -> (n - 1 - c, r)
            r, c = n - 1 - c, r
        return (r, n - 1 - c) if k >= 4 else (r, c)

    free = np.rot90(free, k % 4)
    free = free[:, ::-1] if k >= 4 else free
    return np.ascontiguousarray(free), [move(s) for s in starts], [move(g) for g in goals]


def marked_csv(free: np.ndarray, starts, goals) -> str:
    """The maze as a character file: `#` wall, `.` free, `S` start, `G` goal (no S: every free
    non-goal cell is a start)."""
    rows = [["." if f else "#" for f in row] for row in free]
    for r, c in starts:
        rows[r][c] = "S"
    for r, c in goals:
        rows[r][c] = "G"
    return "\n".join("".join(row) for row in rows) + "\n"
