"""Pictures of grid mazes: ASCII (`ansi`) and RGB arrays (`rgb_array`, saved as PNG by callers).

Block mazes draw wall cells; mazes with walls between cells (gym-maze .npy, the compound maze)
draw those walls as lines. Starts are green (a maze with several has a green square in each;
one where more than MARKED_STARTS cells are starts marks none), goals red. An optional policy
is drawn as one arrow per free cell, and optional paths (the cells an episode visited,
`greedy_path`) as orange lines through their centres; `episode_gif` animates one episode.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from envs.grid import DELTAS, EAST, NORTH, SOUTH, WEST, Cell, Grid

WALL_RGB = (40, 40, 48)
FREE_RGB = (245, 245, 240)
START_RGB = (120, 200, 120)
GOAL_RGB = (230, 90, 80)
AGENT_RGB = (60, 110, 220)
ARROW_RGB = (90, 90, 110)
PATH_RGB = (240, 150, 30)
MARKED_STARTS = 16  # more starts (the compound maze: every cell) are not marked
GIF_FRAMES = 200  # most frames of an episode GIF (a longer path is shown every k-th step)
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
    paths: Sequence[list[Cell]] = (),
) -> np.ndarray:
    """RGB image (uint8 [H, W, 3]) of the maze; cells are `cell_px` square; each of `paths`
    the cells an episode visited, in order."""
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
    if 1 < len(grid.starts) <= MARKED_STARTS and px >= 4:  # a green square inside each
        inset = px // 4
        for r, c in grid.starts:
            img[r * px + inset : (r + 1) * px - inset, c * px + inset : (c + 1) * px - inset] = (
                START_RGB
            )
    if arrows and px >= 8:
        for (r, c), a in arrows.items():
            if grid.free[r, c] and (r, c) not in grid.goals:
                _draw_arrow(img, r, c, a, px)
    for path in paths:
        _draw_path(img, path, px)
    return img


def _draw_path(img: np.ndarray, path: list[Cell], px: int) -> None:
    """Straight segments between consecutive cells' centres (moves are along a row or a column;
    a compound run spans several cells in one segment)."""
    w = max(1, px // 6)
    half = w // 2
    for (r0, c0), (r1, c1) in zip(path, path[1:], strict=False):
        ys = sorted((r0 * px + px // 2, r1 * px + px // 2))
        xs = sorted((c0 * px + px // 2, c1 * px + px // 2))
        img[ys[0] - half : ys[1] + w - half, xs[0] - half : xs[1] + w - half] = PATH_RGB


def greedy_path(model, actions: np.ndarray, start: int, max_steps: int) -> list[Cell]:
    """The cells an episode of the table policy `actions` (an action per state) visits from
    state `start` on the world's model, until a goal or `max_steps` moves."""
    s, cells = int(start), [model.cell(int(start))]
    for _ in range(max_steps):
        s, _, terminated = model.step(s, int(actions[s]))
        s = int(s)
        cells.append(model.cell(s))
        if terminated:
            break
    return cells


def episode_gif(grid: Grid, path: list[Cell], fps: float = 10.0) -> bytes:
    """A GIF of an episode along `path`: the agent (blue) and the path so far, one frame per
    step (every k-th step past GIF_FRAMES), holding the last frame for a second."""
    import io

    from PIL import Image

    k = -(-len(path) // GIF_FRAMES)
    shown = list(range(0, len(path), k))
    if shown[-1] != len(path) - 1:
        shown.append(len(path) - 1)
    frames = [grid_rgb(grid, agent=path[i], paths=[path[: i + 1]]) for i in shown]
    frames += [frames[-1]] * int(fps)
    # One palette for all frames, from the first (the start's colour) and the last (the path's).
    both = Image.fromarray(np.concatenate([frames[0], frames[-1]], axis=1))
    palette = both.quantize(colors=32, method=Image.Quantize.MEDIANCUT)
    none = Image.Dither.NONE
    images = [Image.fromarray(f).quantize(palette=palette, dither=none) for f in frames]
    buffer = io.BytesIO()
    images[0].save(buffer, format="GIF", save_all=True, append_images=images[1:],
                   duration=round(1000 / fps), loop=0, optimize=True)  # fmt: skip
    return buffer.getvalue()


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
