"""`CompoundMaze-v0`: the compound-action maze of the immune Q-learning paper (seed 000, sec. V).

A 22 x 17 maze with walls drawn as lines between cells, six goals, and actions that cost
different amounts: single steps (1), runs to the next wall (3) and, optionally, wall-following
runs (5). The layout is a text drawing in the `+--+` / `|` style that `render_mode="ansi"` also
prints (see `envs/layouts/README.md`); `parse_layout` reads it into the shared `Grid`, and the
run moves become extra actions of the shared `FiniteModel` through `grid_model(moves=...)`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from envs.grid import (
    DELTAS,
    EAST,
    NORTH,
    SOUTH,
    STEP_NAMES,
    WEST,
    Grid,
    check_markers,
    check_size,
    is_file,
    neighbour_free,
    read_text_file,
)
from envs.grid_world import GridWorld, grid_model, single_step, state_index
from envs.options import check_world_options
from envs.planning import shortest_steps
from safeio.errors import InputError, did_you_mean

LAYOUT_DIR = Path(__file__).parent / "layouts"
DEFAULT_LAYOUT = "compound-22x17"

# Actions 0-3 are the shared single steps (envs.grid: NORTH, EAST, SOUTH, WEST).
NORTH_TO_WALL, EAST_TO_WALL, SOUTH_TO_WALL, WEST_TO_WALL = 4, 5, 6, 7
# The optional wall-following actions (`wall_following=True`).
NORTH_ALONG_WALL, EAST_ALONG_WALL, SOUTH_ALONG_WALL, WEST_ALONG_WALL = 8, 9, 10, 11
ACTION_NAMES = (
    *STEP_NAMES,
    "NORTH-TO-WALL", "EAST-TO-WALL", "SOUTH-TO-WALL", "WEST-TO-WALL",
    "NORTH-ALONG-WALL", "EAST-ALONG-WALL", "SOUTH-ALONG-WALL", "WEST-ALONG-WALL",
)  # fmt: skip

# The paper's costs: "single-step operators cost 1 unit; the compound operators cost 3 units;
# and the wall-following operators cost 5 units".
STEP_COST = 1.0
TO_WALL_COST = 3.0
ALONG_WALL_COST = 5.0
GOAL_REWARD = 100.0

# The drawing's characters. A wall line is `+` corners with `--` (wall) or `  ` (passage)
# between them; a cell line is `|` (wall) or ` ` (passage) between two-character cells.
CORNER, H_WALL, H_OPEN, V_WALL, V_OPEN = "+", "--", "  ", "|", " "
FREE_MARK, GOAL_MARK, SOLID_MARK = ".", "G", "#"
COMMENT = "#"


def resolve_layout(name_or_path: str) -> Path:
    """A bundled layout's name (`compound-22x17`) or a path to a layout file."""
    bundled = LAYOUT_DIR / f"{name_or_path}.txt"
    if "/" not in name_or_path and "\\" not in name_or_path and is_file(bundled):
        return bundled
    path = Path(name_or_path)
    if not is_file(path):
        names = ", ".join(sorted(p.stem for p in LAYOUT_DIR.glob("*.txt")))
        raise InputError(
            f"{name_or_path}: no such layout file{did_you_mean(name_or_path, names.split(', '))} "
            f"(bundled: {names})"
        )
    return path


def load_layout(path: str | Path) -> Grid:
    path = Path(path)
    if not is_file(path):
        raise InputError(f"{path}: no such layout file")
    return parse_layout(read_text_file(path), str(path))


def parse_layout(text: str, source: str) -> Grid:
    """Read a `+--+` drawing (see envs/layouts/README.md); `source` names it in errors.

    Lines starting with `#` and blank lines may come before and after the drawing (comments).
    The drawing alternates wall lines and cell lines, starting and ending with a wall line.
    """
    numbered = [(n + 1, line.rstrip()) for n, line in enumerate(text.splitlines())]
    body = [i for i, (_, line) in enumerate(numbered) if line and not line.startswith(COMMENT)]
    if not body:
        raise InputError(f"{source}: empty layout file (no drawing)")
    drawing = numbered[body[0] : body[-1] + 1]
    for lineno, line in drawing:
        if not line or line.startswith(COMMENT):
            raise InputError(f"{source}:{lineno}: blank or comment line inside the drawing")
    if len(drawing) < 3 or len(drawing) % 2 == 0:
        lineno = drawing[-1][0]
        raise InputError(
            f"{source}:{lineno}: the drawing has {len(drawing)} lines; it needs a wall line, "
            "then a cell line and a wall line for each row (an odd number, at least 3)"
        )
    first_lineno, first = drawing[0]
    width = len(first)
    if width < 4 or (width - 1) % 3:
        raise InputError(
            f"{source}:{first_lineno}: the top wall line is {width} characters long; "
            "expected '+' then '--+' for each column"
        )
    rows, cols = len(drawing) // 2, (width - 1) // 3
    check_size(rows, cols, source)
    for lineno, line in drawing:
        if len(line) != width:
            raise InputError(
                f"{source}:{lineno}: line is {len(line)} characters long, expected {width} "
                f"like line {first_lineno} ({cols} cells of 3 characters, plus 1)"
            )
    # h_open[i, c]: no wall across column c on wall line i (between rows i-1 and i);
    # v_open[r, j]: no wall at separator j of row r (between columns j-1 and j).
    h_open = np.array([_wall_line(line, f"{source}:{n}") for n, line in drawing[0::2]])
    cell_lines = [_cell_line(line, f"{source}:{n}") for n, line in drawing[1::2]]
    v_open = np.array([separators for separators, _ in cell_lines])
    marks = np.array([cells for _, cells in cell_lines])
    _check_border(h_open, v_open, drawing, source)

    free = marks != SOLID_MARK
    passages = np.stack([h_open[:-1], v_open[:, 1:], h_open[1:], v_open[:, :-1]], axis=-1)
    goals = tuple((int(r), int(c)) for r, c in np.argwhere(marks == GOAL_MARK))
    starts = tuple((int(r), int(c)) for r, c in np.argwhere(free & (marks != GOAL_MARK)))
    # A move is open when no wall is drawn and both cells are part of the maze.
    grid = Grid(free, passages & neighbour_free(free), starts, goals, source)
    if not goals:
        raise InputError(f"{source}: no goal (mark at least one cell with {GOAL_MARK})")
    check_markers(grid)
    if not starts:
        raise InputError(f"{source}: every cell is a goal; nothing to start from")
    _check_reachable(grid, [n for n, _ in drawing[1::2]])
    return grid


def _wall_line(line: str, where: str) -> list[bool]:
    """Which columns a wall line leaves open."""
    for col in range(0, len(line), 3):
        if line[col] != CORNER:
            raise InputError(
                f"{where}: column {col + 1}: expected '{CORNER}' (a wall line: corners joined "
                f"by '{H_WALL}' or '{H_OPEN}'), got {line[col]!r}"
            )
    segments = [line[col : col + 2] for col in range(1, len(line), 3)]
    for k, segment in enumerate(segments):
        if segment not in (H_WALL, H_OPEN):
            raise InputError(
                f"{where}: columns {3 * k + 2}-{3 * k + 3}: expected '{H_WALL}' (wall) or "
                f"'{H_OPEN}' (passage), got {segment!r}"
            )
    return [segment == H_OPEN for segment in segments]


def _cell_line(line: str, where: str) -> tuple[list[bool], list[str]]:
    """(which separators are open, each cell's mark: `.` free, `G` goal, `#` solid)."""
    separators = []
    for col in range(0, len(line), 3):
        if line[col] not in (V_WALL, V_OPEN):
            raise InputError(
                f"{where}: column {col + 1}: expected '{V_WALL}' (wall) or ' ' (passage) "
                f"between cells, got {line[col]!r}"
            )
        separators.append(line[col] == V_OPEN)
    marks = []
    for k, col in enumerate(range(1, len(line), 3)):
        cell = line[col : col + 2]
        shown = set(cell.upper()) - {" "}
        if not cell.isascii() or len(shown) > 1 or not shown <= {FREE_MARK, GOAL_MARK, SOLID_MARK}:
            raise InputError(
                f"{where}: columns {col + 1}-{col + 2} (cell column {k}): unknown cell "
                f"{line[col : col + 2]!r} (expected blank or '.' free, 'G' goal, '#' solid)"
            )
        marks.append(shown.pop() if shown else FREE_MARK)
    return separators, marks


def _check_border(h_open, v_open, drawing, source: str) -> None:
    """The outer wall must be closed: a gap would be a passage off the grid."""
    for i, edge in ((0, h_open[0]), (len(drawing) - 1, h_open[-1])):
        if edge.any():
            col = 3 * int(np.argmax(edge)) + 2
            raise InputError(f"{source}:{drawing[i][0]}: column {col}: gap in the outer wall")
    for r, separators in enumerate(v_open):
        for j in (0, -1):
            if separators[j]:
                lineno, line = drawing[2 * r + 1]
                col = 1 if j == 0 else len(line)
                raise InputError(f"{source}:{lineno}: column {col}: gap in the outer wall")


def _check_reachable(grid: Grid, row_lines: list[int]) -> None:
    """Every cell must lead to a goal and every goal be reachable: a walled-off pocket is almost
    always a drawing mistake. Run moves are made of single steps, so single steps decide it."""
    model = grid_model(grid, -1.0, 0.0)
    stranded = np.flatnonzero(shortest_steps(model) < 0)
    if len(stranded):
        r, c = model.cell(int(stranded[0]))
        raise InputError(
            f"{grid.source}:{row_lines[r]}: cell ({r}, {c}) cannot reach any goal "
            f"(walled off; mark it {SOLID_MARK} if it is not part of the maze)"
        )
    walled_in = model.goals[~np.isin(model.goals, model.next_state[~model.is_goal])]
    if len(walled_in):
        r, c = model.cell(int(walled_in[0]))
        raise InputError(
            f"{grid.source}:{row_lines[r]}: goal ({r}, {c}) cannot be reached from any cell"
        )


def _run(grid: Grid, direction: int, keep_going=None) -> np.ndarray:
    """`[r, c]` -> state after repeating single steps in `direction` from every cell at once.

    A run stops when the next step is blocked, on entering a goal (reaching a goal ends the
    episode, even mid-run), or when `keep_going(r, c)` is False (wall following; `r, c` are the
    cells reached so far, as arrays indexed by the starting cell).
    """
    dr, dc = DELTAS[direction]
    r, c = np.indices(grid.shape)
    is_goal = np.zeros(grid.shape, dtype=bool)
    is_goal[tuple(np.array(grid.goals).T)] = True
    moving = grid.free & ~is_goal
    for _ in range(max(grid.shape)):  # no run is longer than the grid
        step = moving & grid.open[r, c, direction]
        r, c = r + dr * step, c + dc * step
        moving = step & ~is_goal[r, c]
        if keep_going is not None:
            moving &= keep_going(r, c)
    return state_index(grid)[r, c]


def run_to_wall(grid: Grid, direction: int) -> np.ndarray:
    return _run(grid, direction)


def along_wall(grid: Grid, direction: int) -> np.ndarray:
    """Move in `direction` while the walls beside the starting cell continue (see the class
    docstring); stay put where the starting cell has no wall on either side."""
    sides = ((direction + 1) % 4, (direction + 3) % 4)  # right and left of `direction`
    # walled[k][r0, c0]: the starting cell (r0, c0) has a wall on side k, so the run follows it.
    walled = [grid.free & ~grid.open[:, :, side] for side in sides]

    def walls_continue(r, c):
        return np.logical_and.reduce(
            [~w | ~grid.open[r, c, side] for w, side in zip(walled, sides, strict=True)]
        )

    moves = _run(grid, direction, walls_continue)
    return np.where(walled[0] | walled[1], moves, state_index(grid))


class CompoundMazeEnv(GridWorld):
    """
    ## Description
    The compound-action maze of seed 000 (Immune Q-learning, section V): a 22 x 17 grid of cells
    with walls drawn between cells and six goals; any non-goal cell can be the start. The
    paper's Fig. 1 is not available, so the bundled layout `compound-22x17` is designed in its
    spirit: rooms and long corridors where running to the wall pays off, goals spread so that
    different starts prefer different goals (`envs/layouts/README.md`). Other layouts are read
    from text drawings in the same `+--+` / `|` format.

    `render()` gives that drawing with the agent as `@` (`ansi`) or an RGB image
    (`rgb_array`); `render(policy_arrows={(r, c): action})` adds a policy's arrows (runs to the
    wall as `>>`, wall following as `>~`, bigger arrow heads in the image).

    ## Action Space
    `Discrete(8)`, or `Discrete(12)` with `wall_following=True`:

    | action | name | cost | effect |
    |---|---|---|---|
    | 0-3 | NORTH, EAST, SOUTH, WEST | 1 | one cell |
    | 4-7 | NORTH-TO-WALL ... WEST-TO-WALL | 3 | run until the next cell is behind a wall |
    | 8-11 | NORTH-ALONG-WALL ... WEST-ALONG-WALL | 5 | run along the wall beside you |

    A move that cannot take a single step stays in place and still costs. Every run stops
    early on entering a goal: reaching a goal ends the episode, even mid-run.

    The paper gives wall-following operators a cost (5 units) but never defines them; this
    definition is ours. X-ALONG-WALL looks at the two sides perpendicular to X (its left and
    right) in the starting cell and remembers which of them have a wall (the outer wall
    counts). With no wall on either side it stays put. Otherwise it steps in direction X
    while the next step is open, and stops in the first cell where one of the remembered walls
    is missing (an opening to the side: a doorway, a corridor branch, the end of the wall), so
    that a single step sideways then goes through the opening. In a corridor it runs to the
    next junction; along a room wall, to the next door.

    ## Observation Space
    `Discrete(n_cells)`: the index of the agent's cell, row-major (`env.unwrapped.model.cells[s]`
    is its (row, col)).

    ## Rewards
    Minus the action's cost on every step; the move that reaches a goal earns `goal_reward`
    minus its cost (100 - 3 = 97 for a run). The optimum from every start is known both in cost
    (Dijkstra) and in number of actions (BFS): `evaluate.py` reports `cost_ratio` and
    `optimality_ratio`.

    ## Starting State
    A uniformly random non-goal cell (any state can be a start, as in the paper);
    `reset(options={"start": (r, c)})` starts at a given cell. `env.unwrapped.starts` lists all
    non-goal cells, and evaluation scores from every one of them.

    ## Episode End
    Terminated on reaching a goal; truncated after `max_episode_steps` (default 4 x cells).

    ## Arguments
    `layout` (a bundled name or a path; default `compound-22x17`), `wall_following` (add
    actions 8-11), `goal_reward`, `max_episode_steps`, `render_mode` (`ansi` or `rgb_array`),
    `random_start` (accepted for the CLIs' exploring starts; every start is random anyway).
    """

    family = "compound"

    def __init__(
        self,
        layout: str = DEFAULT_LAYOUT,
        wall_following: bool = False,
        goal_reward: float = GOAL_REWARD,
        random_start: bool = False,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
    ):
        options = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        check_world_options("CompoundMaze-v0", options)  # envs/options.py
        grid = load_layout(resolve_layout(layout))
        index = state_index(grid)
        moves = [single_step(grid, index, a) for a in (NORTH, EAST, SOUTH, WEST)]
        moves += [run_to_wall(grid, a) for a in (NORTH, EAST, SOUTH, WEST)]
        costs = [STEP_COST] * 4 + [TO_WALL_COST] * 4
        if wall_following:
            moves += [along_wall(grid, a) for a in (NORTH, EAST, SOUTH, WEST)]
            costs += [ALONG_WALL_COST] * 4
        model = grid_model(grid, -1.0, float(goal_reward), moves, costs, goal_pays_cost=True)
        self.layout = layout
        self.wall_following = bool(wall_following)
        self.action_names = ACTION_NAMES[: model.n_actions]
        self._setup(grid, model, random_start, max_episode_steps, render_mode)
