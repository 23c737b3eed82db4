"""The maze planner (`--algo planner`): propagation of the goals' value over a maze of any size.

numpy only: the training side (agents/tabular/maze_planner.py), `evaluate.py --env` and the robot's
controller (`swingmaze_controller.load` of a `kind: "planner"` export) run this one code.

The planner's map is `p = (1 - wall) * exp(log_p)`: a move into a wall, off the grid or through
a thin wall passes nothing on (structure), and a free cell passes a goal's value on with the
factor `exp(log_p)`, the one learned number (agents/tabular/maze_planner.py fits it). In log space,
from `v = 0` on the goals and `-inf` elsewhere, rounds of

    v[c] = max(v[c], log_p + max over c's open moves a of v[neighbour(c, a)])

run until `v` no longer changes (MVProp's max-propagation, in logs). No frame, no padding, no
round count: each round settles at least one more cell or is the last, so at most `free cells
+ 1` rounds run, and a cell no goal can be reached from keeps `-inf`. The greedy policy moves to
the open neighbour of the highest `v`, the first of equals in the order N, E, S, W.

Why it is exact at any size (docs/PLANNER.md): with one `log_p < 0` on every free cell, the
value of a cell d moves from the nearest goal is `0 + log_p + ... + log_p` (d additions, in the
same order whatever the path), so equal distances give bit-identical floats (exact ties) and a
farther cell a strictly lower one: each addition rounds by at most half a unit in the last
place of |v| <= d |log_p|, under 2^-33 of a step for d <= 2^20 cells, whatever `log_p`. In linear
space the value would be 0.99^5000 = 1.5e-22 (float64 still holds it; float32's normal range
ends at ~8,700 moves): the logs need no floor at all.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from swingmaze_controller.format import FORMAT, VERSION, ControllerError

KIND = "planner"
DELTAS = ((-1, 0), (0, 1), (1, 0), (0, -1))  # (row, col) change of N, E, S, W
CHANNELS = ("wall", "goal", "agent")
# A planner plays mazes up to the maze readers' limit: 2^20 cells (envs/grid.py MAX_CELLS).
MAX_CELLS = 1 << 20


def free_moves(free: np.ndarray) -> np.ndarray:
    """`open[r, c, a]`: move a leads from free cell (r, c) to a free cell inside the grid."""
    rows, cols = free.shape
    padded = np.zeros((rows + 2, cols + 2), dtype=bool)
    padded[1:-1, 1:-1] = free
    moves = np.zeros((rows, cols, 4), dtype=bool)
    for a, (dr, dc) in enumerate(DELTAS):
        moves[:, :, a] = free & padded[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
    return moves


def _neighbours(v: np.ndarray) -> list[np.ndarray]:
    """`v` at each cell's N, E, S, W neighbour (-inf beyond the grid)."""
    rows, cols = v.shape
    padded = np.full((rows + 2, cols + 2), -np.inf)
    padded[1:-1, 1:-1] = v
    return [padded[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols] for dr, dc in DELTAS]


def log_values(moves: np.ndarray, goals: np.ndarray, log_p: float) -> tuple[np.ndarray, int]:
    """The settled log values (float64 [rows, cols], 0 on goals, -inf where no goal can be
    reached) of the maze with open moves `moves` [rows, cols, 4] and goal cells `goals`, and the
    rounds it took.

    Each round computes `v[c] = max(v[c], log_p + max over c's open moves of v[neighbour])`
    only where it can change: at the cells with an open move onto a cell that changed in the
    round before (the frontier), which the round gives the frontier's value plus `log_p` (every
    frontier cell holds the same float, the others' neighbours were settled earlier and are
    higher, and a settled cell never rises again). The same floats and rounds as sweeping the
    whole grid each round (a test checks it), at a cost of the cells touched rather than rounds
    x grid: what makes a 999x999 serpentine's ~500,000 rounds take seconds.
    """
    if not (math.isfinite(log_p) and log_p < 0):
        raise ValueError(f"log_p {log_p!r}: must be a finite negative number")
    rows, cols = goals.shape
    n = rows * cols
    v = np.where(goals, 0.0, -np.inf).reshape(-1)
    settled = np.append(goals.reshape(-1), True)  # [n]: the sentinel "no cell", always settled
    # takers[cell, a]: the cell whose open move a leads onto `cell` (n: none)
    takers = np.full((n + 1, 4), n, dtype=np.int64)
    index = np.arange(n).reshape(rows, cols)
    for a, (dr, dc) in enumerate(DELTAS):
        from_cells = index[max(-dr, 0) : rows - max(dr, 0), max(-dc, 0) : cols - max(dc, 0)]
        onto = from_cells + dr * cols + dc
        opened = moves[:, :, a].reshape(-1)[from_cells]
        takers[onto[opened], a] = from_cells[opened]
    frontier, value, rounds = np.flatnonzero(settled[:n]), 0.0, 0
    while True:  # each round settles >= 1 cell or is the last: at most free cells + 1 rounds
        rounds += 1
        offered = takers[frontier].reshape(-1)
        frontier = np.unique(offered[~settled[offered]])
        if not frontier.size:
            return v.reshape(rows, cols), rounds
        value = value + log_p
        v[frontier] = value
        settled[frontier] = True


def greedy_actions(moves: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The action (0-3: N, E, S, W) at each cell towards its open neighbour of highest `v`, the
    first of equals; 0 where no neighbour leads to a goal (`reaches` tells those cells)."""
    near = _neighbours(v)
    return np.stack([np.where(moves[:, :, a], near[a], -np.inf) for a in range(4)]).argmax(axis=0)


def plan(moves: np.ndarray, goals: np.ndarray, log_p: float) -> tuple[np.ndarray, np.ndarray]:
    """(greedy action per cell, whether a goal can be reached from it) of a maze."""
    v, _ = log_values(moves, goals, log_p)
    return greedy_actions(moves, v), np.isfinite(v)


def check_log_p(value, where) -> float:
    """A planner file's `log_p`: a finite negative number."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ControllerError(f"{where}: planner.log_p must be a number")
    if not (math.isfinite(value) and value < 0):
        raise ControllerError(f"{where}: planner.log_p {value!r} must be finite and below 0")
    return float(value)


def _image(observation) -> np.ndarray:
    """One maze image [3, rows, cols] or a batch [batch, 3, rows, cols] of 0s and 1s."""
    try:
        obs = np.asarray(observation)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise ControllerError(f"observation: not an array ({exc})") from None
    if obs.dtype.kind not in "iuf":
        raise ControllerError(f"observation of {obs.dtype} values: not real numbers")
    if obs.ndim not in (3, 4) or obs.shape[-3] != len(CHANNELS) or 0 in obs.shape:
        raise ControllerError(
            f"observation of shape {list(obs.shape)}: expected an image [3, rows, cols] or a "
            "batch [batch, 3, rows, cols]"
        )
    rows, cols = obs.shape[-2:]
    if rows * cols > MAX_CELLS:
        raise ControllerError(f"image of {rows}x{cols} cells: over the limit {MAX_CELLS}")
    if not np.isin(obs, (0, 1)).all():
        raise ControllerError("image values must be 0 or 1 (wall, goal, agent channels)")
    return obs


class PlannerPolicy:
    """An exported planner: `act(image)` plans the maze of the image (channels wall, goal,
    agent as `observation.channels`; any rows x cols from 1 x 1 up to MAX_CELLS cells) and
    returns the action at the agent's cell (an int; an int64 array for a batch). The plan of
    the last maze is kept, so a robot that asks at every step of one maze plans once. Any image
    it cannot act on (another shape, values other than 0 and 1, no agent or two, the agent on a
    wall, no goal, no path from the agent to a goal) raises ControllerError."""

    def __init__(self, meta: dict, where: Path):
        if meta.get("format") != FORMAT or meta.get("version") != VERSION:
            raise ControllerError(f"{where}: not a {FORMAT} file of version {VERSION}")
        obs, planner = meta.get("observation"), meta.get("planner")
        if not isinstance(obs, dict) or obs.get("type") != "image":
            raise ControllerError(f"{where}: a planner takes an image observation")
        if obs.get("channels") != list(CHANNELS):
            raise ControllerError(f"{where}: a planner's channels must be {list(CHANNELS)}")
        if meta.get("actions") != ["NORTH", "EAST", "SOUTH", "WEST"]:
            raise ControllerError(f"{where}: a planner's actions are NORTH, EAST, SOUTH, WEST")
        if not isinstance(planner, dict):
            raise ControllerError(f"{where}: missing or malformed 'planner'")
        self.meta, self.where = meta, where
        self.actions: list[str] = meta["actions"]
        self.observation: dict = obs
        self.log_p = check_log_p(planner.get("log_p"), where)
        self._last: tuple[bytes, tuple, np.ndarray, np.ndarray] | None = None

    def tell_delay(self, delay_s: float) -> None:
        """A planner keeps no commands in flight: a delay is refused, as for any such policy."""
        raise ControllerError(f"{self.where}: delay_s: this policy keeps no commands in flight")

    def tell_hold(self, hold: bool) -> None:
        """A planner decides at every call: ``False`` changes nothing, ``True`` is refused."""
        if not isinstance(hold, bool):
            raise ControllerError(f"{self.where}: hold must be true or false, not {hold!r}")
        if hold:
            raise ControllerError(f"{self.where}: hold: this policy was trained without the hold")

    def reset(self) -> None:
        """A new episode (the controller contract's other call): a planner keeps no history;
        its cached plan is of a maze, not of an episode, and stays."""

    def _plan(self, wall: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = wall.tobytes() + goal.tobytes()
        if self._last is None or self._last[0] != key or self._last[1] != wall.shape:
            free = ~wall
            self._last = (key, wall.shape, *plan(free_moves(free), goal & free, self.log_p))
        return self._last[2], self._last[3]

    def act(self, observation):
        obs = _image(observation)
        rows, cols = obs.shape[-2:]
        images = obs.reshape(-1, 3, rows, cols) != 0
        actions = np.empty(len(images), dtype=np.int64)
        for i, (wall, goal, agent) in enumerate(images):
            if agent.sum() != 1 or (agent & wall).any():
                raise ControllerError(f"image {i}: the agent channel must mark one free cell")
            if not (goal & ~wall).any():
                raise ControllerError(f"image {i}: no goal on a free cell")
            greedy, reaches = self._plan(wall, goal)
            if not reaches[agent].any():
                raise ControllerError(f"image {i}: no goal can be reached from the agent's cell")
            actions[i] = greedy[agent][0]
        return int(actions[0]) if obs.ndim == 3 else actions
