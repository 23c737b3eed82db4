"""Grid mazes as data: the `Grid` type and the readers and writer of maze files.

A `Grid` is a rectangle of cells, some free, with the moves that are open from each free cell.
Block mazes (CSV) block a move by a wall *cell*; gym-maze `.npy` mazes and the compound maze block
it by a wall *between* cells. Both become the same `open` array, so one environment, one shortest
path routine and one renderer serve every maze.

File formats (see README, "Maze files"):
- CSV block grid, one token per cell: `0`/`.` free, `1`/`#` wall, `S` start, `G` goal. Tokens are
  comma separated (spaces and indentation allowed); a line without commas is one character per
  cell. No `G`: the goal is the bottom-right cell. No `S`: the start is the top-left cell for a
  plain 0/1 grid (the reference study's format), otherwise every free non-goal cell is a start.
- gym-maze `.npy`: int array [x, y] of cells; bit set = passage open (1=N, 2=E, 4=S, 8=W); a
  passage is open when either side says so. Start top-left, goal bottom-right.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from envs.errors import InputError

# Action order shared by every grid world: N, E, S, W.
NORTH, EAST, SOUTH, WEST = 0, 1, 2, 3
DELTAS = ((-1, 0), (0, 1), (1, 0), (0, -1))

# The size limit: 2**20 cells (1024x1024; 1000x1000 loads) keeps the model arrays ~100 MB.
MAX_CELLS = 1 << 20
MAX_FILE_BYTES = 64 << 20

FREE_TOKENS = {"0", "."}
WALL_TOKENS = {"1", "#"}
MARKER_TOKENS = {"S", "G"}

Cell = tuple[int, int]


@dataclass(frozen=True)
class Grid:
    """A maze: `free[r, c]`, `open[r, c, a]` (move a from free cell (r, c) is possible), starts,
    goals, and `source` (the file or generator it came from, for error messages)."""

    free: np.ndarray
    open: np.ndarray
    starts: tuple[Cell, ...]
    goals: tuple[Cell, ...]
    source: str

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape

    @property
    def has_thin_walls(self) -> bool:
        """True when some wall stands between two free neighbours (npy and compound mazes)."""
        return bool((self.open != neighbour_free(self.free)).any())


def neighbour_free(free: np.ndarray) -> np.ndarray:
    """`[r, c, a]`: cell (r, c) is free and its neighbour in direction a exists and is free."""
    rows, cols = free.shape
    padded = np.zeros((rows + 2, cols + 2), dtype=bool)
    padded[1:-1, 1:-1] = free
    result = np.zeros((rows, cols, 4), dtype=bool)
    for a, (dr, dc) in enumerate(DELTAS):
        result[:, :, a] = free & padded[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
    return result


def block_grid(
    free: np.ndarray, starts: list[Cell] | None, goals: list[Cell] | None, source: str
) -> Grid:
    """A block maze from its free-cell mask; starts/goals default to top-left/bottom-right."""
    free = np.asarray(free, dtype=bool)
    rows, cols = free.shape
    goals = goals or [(rows - 1, cols - 1)]
    starts = starts or [(0, 0)]
    grid = Grid(free, neighbour_free(free), tuple(starts), tuple(goals), source)
    check_markers(grid)
    return grid


def check_markers(grid: Grid) -> None:
    """Starts and goals must be free cells; there must be something to walk on."""
    if not grid.free.any():
        raise InputError(f"{grid.source}: no free cell")
    for kind, cells in (("start", grid.starts), ("goal", grid.goals)):
        for r, c in cells:
            if not grid.free[r, c]:
                raise InputError(f"{grid.source}: {kind} ({r}, {c}) is on a wall")


def check_file_size(path: Path) -> None:
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise InputError(f"{path}: file is {size} bytes, limit is {MAX_FILE_BYTES}")


def read_text_file(path: Path) -> str:
    check_file_size(path)
    data = path.read_bytes()
    if b"\0" in data:
        raise InputError(f"{path}: not a text file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file (not UTF-8)") from None


def check_size(rows: int, cols: int, source: str) -> None:
    if rows * cols > MAX_CELLS:
        raise InputError(
            f"{source}: maze has {rows}x{cols} = {rows * cols} cells, limit is {MAX_CELLS}"
        )


def parse_csv(text: str, source: str) -> Grid:
    """Parse the CSV block format; `source` names the file in error messages."""
    lines = text.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    first = 0
    while first < len(lines) and not lines[first].strip():
        first += 1
    if first == len(lines):
        raise InputError(f"{source}: empty maze file")
    rows: list[list[str]] = []
    width = None
    for lineno in range(first, len(lines)):
        line = lines[lineno].strip()
        where = f"{source}:{lineno + 1}"
        if not line:
            raise InputError(f"{where}: empty row")
        tokens = [t.strip() for t in line.split(",")] if "," in line else list(line)
        for col, token in enumerate(tokens):
            if token.upper() not in FREE_TOKENS | WALL_TOKENS | MARKER_TOKENS:
                shown = repr(token) if token else "an empty cell"
                raise InputError(
                    f"{where}: unknown token {shown} in column {col + 1} (expected 0 . 1 # S G)"
                )
        if width is None:
            width = len(tokens)
        elif len(tokens) != width:
            raise InputError(f"{where}: row has {len(tokens)} cells, expected {width}")
        rows.append([t.upper() for t in tokens])
    check_size(len(rows), width, source)
    cells = np.array(rows)
    free = ~np.isin(cells, list(WALL_TOKENS))
    starts = [tuple(map(int, rc)) for rc in np.argwhere(cells == "S")]
    goals = [tuple(map(int, rc)) for rc in np.argwhere(cells == "G")]
    plain_01 = bool(np.isin(cells, ["0", "1"]).all())
    n_rows, n_cols = free.shape
    if not goals:
        goals = [(n_rows - 1, n_cols - 1)]
    if not starts and not plain_01:
        # A drawn maze without S: any free cell may be the start (as in the immune Q paper).
        starts = [tuple(map(int, rc)) for rc in np.argwhere(free) if tuple(rc) not in goals]
    return block_grid(free, starts, goals, source)


def read_npy(path: Path) -> Grid:
    """Read a gym-maze cell maze (`maze2d_*.npy`)."""
    check_file_size(path)
    try:
        cells = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise InputError(f"{path}: not a readable .npy array ({exc})") from None
    if cells.ndim != 2 or cells.size == 0 or not np.issubdtype(cells.dtype, np.integer):
        raise InputError(
            f"{path}: expected a 2-D integer array of cells, got {cells.dtype} {cells.shape}"
        )
    if cells.min() < 0 or cells.max() > 15:
        raise InputError(f"{path}: cell values must be 0..15 (passage bits N=1 E=2 S=4 W=8)")
    bits = cells.T.astype(np.int64)  # [x, y] -> [row, col]
    check_size(*bits.shape, str(path))
    rows, cols = bits.shape
    free = np.ones((rows, cols), dtype=bool)
    own = np.stack([(bits >> k) & 1 for k in range(4)], axis=-1).astype(bool)  # N E S W
    opened = own.copy()
    # The neighbour's opposite bit opens the same passage (gym-maze sets only one side).
    opened[1:, :, NORTH] |= own[:-1, :, SOUTH]
    opened[:-1, :, SOUTH] |= own[1:, :, NORTH]
    opened[:, 1:, WEST] |= own[:, :-1, EAST]
    opened[:, :-1, EAST] |= own[:, 1:, WEST]
    opened &= neighbour_free(free)  # nothing opens off the grid
    grid = Grid(free, opened, ((0, 0),), ((rows - 1, cols - 1),), str(path))
    check_markers(grid)
    return grid


def load_grid(path: str | os.PathLike) -> Grid:
    """Read a maze file (.csv or any text file in the block format, or gym-maze .npy)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such maze file")
    if path.suffix.lower() == ".npy":
        return read_npy(path)
    return parse_csv(read_text_file(path), str(path))


def to_csv(free: np.ndarray) -> str:
    """The reference study's format: `0, 1, 0` rows, start top-left and goal bottom-right."""
    return "\n".join(", ".join("0" if f else "1" for f in row) for row in free) + "\n"
