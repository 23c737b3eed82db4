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

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from safeio.errors import InputError

# N, E, S, W as (row, col) changes and the free moves: one code with the robot side's planner.
from swingmaze_controller.planner import DELTAS as DELTAS
from swingmaze_controller.planner import free_moves

# The single steps every grid world has, its actions 0-3, in this order: N, E, S, W.
NORTH, EAST, SOUTH, WEST = 0, 1, 2, 3
STEP_NAMES = ("NORTH", "EAST", "SOUTH", "WEST")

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
    """`[r, c, a]`: cell (r, c) is free and its neighbour in direction a exists and is free
    (one code with the exported planner's, which the robot side runs without envs/)."""
    return free_moves(free)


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


def is_file(path: Path) -> bool:
    """`path.is_file()`, False where the name cannot be a file (too long, a NUL in it...)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False


def cannot_read(path: Path, exc: OSError) -> InputError:
    return InputError(f"{path}: cannot read ({exc.strerror or exc.__class__.__name__})")


def check_file_size(path: Path) -> None:
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise cannot_read(path, exc) from None
    if size > MAX_FILE_BYTES:
        raise InputError(f"{path}: file is {size} bytes, limit is {MAX_FILE_BYTES}")


def read_text_file(path: Path) -> str:
    check_file_size(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise cannot_read(path, exc) from None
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
            # ASCII only: str.upper() maps some other letters onto the tokens ('ſ' -> 'S').
            if (
                not token.isascii()
                or token.upper() not in FREE_TOKENS | WALL_TOKENS | MARKER_TOKENS
            ):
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


def check_npy_header(stream, size: int, where: str) -> None:
    """The .npy at the start of `stream` (`size` bytes in all) must have a header numpy reads
    and hold the data it claims: a 100-byte header may claim terabytes, which `np.load` would
    allocate before reading. Leaves `stream` after the header."""
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(stream)
        else:
            shape, _, dtype = np.lib.format.read_array_header_2_0(stream)
        header_bytes = stream.tell()
    except Exception as exc:  # noqa: BLE001 - numpy's header parser raises many types
        raise InputError(f"{where}: not a readable .npy array ({exc.__class__.__name__})") from None
    if dtype.hasobject:
        raise InputError(f"{where}: holds Python objects (pickled data), refused")
    if math.prod(shape) * dtype.itemsize > size - header_bytes:
        raise InputError(f"{where}: its header claims {shape} {dtype}, more than the file holds")


def read_npy(path: Path) -> Grid:
    """Read a gym-maze cell maze (`maze2d_*.npy`)."""
    check_file_size(path)
    try:
        with path.open("rb") as file:
            check_npy_header(file, os.fstat(file.fileno()).st_size, str(path))
            file.seek(0)
            cells = np.load(file, allow_pickle=False)
    except InputError:
        raise
    except (ValueError, EOFError) as exc:
        raise InputError(f"{path}: not a readable .npy array ({exc})") from None
    except OSError as exc:
        raise cannot_read(path, exc) from None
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


# The last maze file read, by (path, size, modification time): a run builds its world three
# times (preset properties, training, evaluation); a 1000x1000 file takes a second to parse.
_last_read: dict[tuple, Grid] = {}


def load_grid(path: str | os.PathLike) -> Grid:
    """Read a maze file (.csv or any text file in the block format, or gym-maze .npy)."""
    path = Path(path)
    if not is_file(path):
        raise InputError(f"{path}: no such maze file")
    info = path.stat()
    key = (str(path.resolve()), info.st_size, info.st_mtime_ns)
    if key in _last_read:
        return _last_read[key]
    if path.suffix.lower() == ".npy":
        grid = read_npy(path)
    else:
        grid = parse_csv(read_text_file(path), str(path))
    grid.free.flags.writeable = grid.open.flags.writeable = False  # shared: never changed
    _last_read.clear()
    _last_read[key] = grid
    return grid


def to_csv(free: np.ndarray) -> str:
    """The reference study's format: `0, 1, 0` rows, start top-left and goal bottom-right."""
    return "\n".join(", ".join("0" if f else "1" for f in row) for row in free) + "\n"
