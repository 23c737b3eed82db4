"""Pictures of grid mazes: ASCII (`ansi`) and RGB arrays (`rgb_array`, saved as PNG by callers).

Block mazes draw wall cells; mazes with walls between cells (gym-maze .npy, the compound maze)
draw those walls as lines. An optional policy is drawn as one arrow per free cell.
"""

from __future__ import annotations

import numpy as np

from envs.grid import DELTAS, EAST, NORTH, SOUTH, WEST, Cell, Grid

WALL_RGB = (40, 40, 48)
FREE_RGB = (245, 245, 240)
START_RGB = (120, 200, 120)
GOAL_RGB = (230, 90, 80)
AGENT_RGB = (60, 110, 220)
ARROW_RGB = (90, 90, 110)
ARROW_CHARS = "^>v<"


def grid_ansi(grid: Grid, agent: Cell | None = None, arrows: dict[Cell, int] | None = None) -> str:
    """Text picture: `#` wall, `S` start, `G` goal, `@` agent, arrows for a policy."""
    if grid.has_thin_walls:
        return _thin_wall_ansi(grid, agent, arrows)
    rows, cols = grid.shape
    lines = []
    for r in range(rows):
        line = []
        for c in range(cols):
            line.append(_cell_char(grid, (r, c), agent, arrows))
        lines.append("".join(line))
    return "\n".join(lines) + "\n"


def _cell_char(grid: Grid, cell: Cell, agent, arrows) -> str:
    if not grid.free[cell]:
        return "#"
    if cell == agent:
        return "@"
    if cell in grid.goals:
        return "G"
    if arrows is not None and cell in arrows:
        return ARROW_CHARS[arrows[cell] % 4] if arrows[cell] < 4 else "*"
    if cell in grid.starts and len(grid.starts) == 1:
        return "S"
    return "."


def _thin_wall_ansi(grid: Grid, agent, arrows) -> str:
    """`+--+` drawing: a wall between two cells is `|` or `--`, an open passage is blank."""
    rows, cols = grid.shape
    out = []
    for r in range(rows):
        top = "+"
        mid = "|" if not grid.open[r, 0, WEST] else " "
        for c in range(cols):
            top += ("  " if grid.open[r, c, NORTH] else "--") + "+"
            mid += _cell_text(grid, (r, c), agent, arrows)
            mid += "|" if not grid.open[r, c, EAST] else " "
        out += [top, mid]
    out.append("+" + "--+" * cols)
    return "\n".join(out) + "\n"


def _cell_text(grid: Grid, cell: Cell, agent, arrows) -> str:
    """A cell of the `+--+` drawing is two characters wide, room to show the compound maze's
    long moves: a run to the wall doubles its arrow (`>>`), a wall-following run adds `~`."""
    char = _cell_char(grid, cell, agent, arrows)
    if char == "*":  # an action >= 4, which the one-character block drawing cannot tell apart
        action = arrows[cell]
        arrow = ARROW_CHARS[action % 4]
        return arrow * 2 if action < 8 else arrow + "~"
    return f"{char} "


def grid_rgb(
    grid: Grid,
    agent: Cell | None = None,
    arrows: dict[Cell, int] | None = None,
    cell_px: int | None = None,
) -> np.ndarray:
    """RGB image (uint8 [H, W, 3]) of the maze; cells are `cell_px` square."""
    rows, cols = grid.shape
    px = cell_px or int(np.clip(640 // max(rows, cols), 2, 32))
    img = np.empty((rows * px, cols * px, 3), dtype=np.uint8)
    colour = np.where(grid.free[..., None], FREE_RGB, WALL_RGB).astype(np.uint8)
    for cells, rgb in (
        (grid.starts if len(grid.starts) == 1 else (), START_RGB),
        (grid.goals, GOAL_RGB),
        ([agent] if agent else [], AGENT_RGB),
    ):
        for r, c in cells:
            colour[r, c] = rgb
    img[:] = np.repeat(np.repeat(colour, px, axis=0), px, axis=1)
    if grid.has_thin_walls and px >= 4:
        _draw_thin_walls(img, grid, px)
    if arrows and px >= 8:
        for (r, c), a in arrows.items():
            if grid.free[r, c] and (r, c) not in grid.goals:
                _draw_arrow(img, r, c, a, px)
    return img


def _draw_thin_walls(img: np.ndarray, grid: Grid, px: int) -> None:
    w = max(1, px // 8)
    rows, cols = grid.shape
    for r in range(rows):
        for c in range(cols):
            if not grid.free[r, c]:
                continue
            y, x = r * px, c * px
            if not grid.open[r, c, NORTH]:
                img[y : y + w, x : x + px] = WALL_RGB
            if not grid.open[r, c, SOUTH]:
                img[y + px - w : y + px, x : x + px] = WALL_RGB
            if not grid.open[r, c, WEST]:
                img[y : y + px, x : x + w] = WALL_RGB
            if not grid.open[r, c, EAST]:
                img[y : y + px, x + px - w : x + px] = WALL_RGB


def _draw_arrow(img: np.ndarray, r: int, c: int, action: int, px: int) -> None:
    """A short shaft from the cell centre in the action's direction, with a dot at its tip."""
    direction = action % 4
    cy, cx = r * px + px // 2, c * px + px // 2
    dy, dx = DELTAS[direction]
    length = px // 2 - max(1, px // 8) - 1
    for k in range(length):
        img[cy + dy * k, cx + dx * k] = ARROW_RGB
    tip_y, tip_x = cy + dy * (length - 1), cx + dx * (length - 1)
    half = 1 if action < 4 else 2  # run-to-wall moves get a bigger head
    img[tip_y - half : tip_y + half + 1, tip_x - half : tip_x + half + 1] = ARROW_RGB
