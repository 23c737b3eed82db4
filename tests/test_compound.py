"""CompoundMaze-v0 (issue 3): the checkers, the optimum against an independent reading of the
drawing, value iteration's cost-optimality, hand-checked moves, and malformed layouts."""

from __future__ import annotations

import heapq
import json
import warnings
from collections import deque
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import envs
from envs.compound import (
    EAST_ALONG_WALL,
    EAST_TO_WALL,
    NORTH_TO_WALL,
    SOUTH_TO_WALL,
    WEST_TO_WALL,
    CompoundMazeEnv,
    parse_layout,
)
from envs.evaluation import evaluate_finite
from envs.grid import EAST, NORTH, SOUTH, WEST
from envs.planning import value_iteration
from envs.render import grid_ansi
from safeio.errors import InputError
from tests.conftest import ROOT, run_cli

LAYOUT = ROOT / "envs" / "layouts" / "compound-22x17.txt"

# --- An independent reading of the drawing: characters at their positions, nothing shared ----


def cell_text(lines: list[str], r: int, c: int) -> str:
    return lines[2 * r + 1][3 * c + 1 : 3 * c + 3]


def read_drawing(path: Path):
    """(rows, cols, goals, blocked(cell, direction)) straight from the `+--+` text."""
    text = path.read_text().splitlines()
    lines = [line.rstrip() for line in text if line.startswith(("+", "|"))]
    rows, cols = len(lines) // 2, (len(lines[0]) - 1) // 3
    goals = {(r, c) for r in range(rows) for c in range(cols) if "G" in cell_text(lines, r, c)}

    def blocked(cell, direction):
        (r, c), (dr, dc) = cell, direction
        if dr:  # the wall line above (dr = -1) or below (dr = 1) the cell's line
            return lines[2 * r + 1 + dr][3 * c + 1] == "-"
        return lines[2 * r + 1][3 * c + (0 if dc < 0 else 3)] == "|"

    return rows, cols, goals, blocked


def drawing_moves(path: Path):
    """Every cell's eight moves as (cost, destination): steps, and runs that stop at a wall or
    on a goal."""
    rows, cols, goals, blocked = read_drawing(path)
    moves = {}
    for cell in ((r, c) for r in range(rows) for c in range(cols)):
        moves[cell] = []
        for d in ((-1, 0), (0, 1), (1, 0), (0, -1)):  # N E S W
            step = cell if blocked(cell, d) else (cell[0] + d[0], cell[1] + d[1])
            moves[cell].append((1, step))
        for d in ((-1, 0), (0, 1), (1, 0), (0, -1)):
            here = cell
            while not blocked(here, d) and (here == cell or here not in goals):
                here = (here[0] + d[0], here[1] + d[1])
            moves[cell].append((3, here))
    return goals, moves


def cheapest(start, goals, moves) -> tuple[float, int]:
    """Dijkstra from one start: (least cost, fewest actions among the least-cost paths)."""
    best = {start: (0, 0)}
    heap = [(0, 0, start)]
    while heap:
        cost, n, cell = heapq.heappop(heap)
        if cell in goals:
            return cost, n
        if best[cell] < (cost, n):
            continue
        for w, nxt in moves[cell]:
            if (cost + w, n + 1) < best.get(nxt, (np.inf, 0)):
                best[nxt] = (cost + w, n + 1)
                heapq.heappush(heap, (cost + w, n + 1, nxt))
    raise AssertionError(f"{start} reaches no goal")


def fewest(start, goals, moves) -> int:
    """BFS from one start: the fewest actions to a goal, whatever they cost."""
    dist, queue = {start: 0}, deque([start])
    while queue:
        cell = queue.popleft()
        if cell in goals:
            return dist[cell]
        for _, nxt in moves[cell]:
            if nxt not in dist:
                dist[nxt] = dist[cell] + 1
                queue.append(nxt)
    raise AssertionError(f"{start} reaches no goal")


@pytest.fixture(scope="module")
def independent():
    """{start: (least cost, fewest actions, fewest actions on a least-cost path)}."""
    goals, moves = drawing_moves(LAYOUT)
    result = {}
    for start in sorted(set(moves) - goals):
        cost, actions_on_cheapest = cheapest(start, goals, moves)
        result[start] = (cost, fewest(start, goals, moves), actions_on_cheapest)
    return result


# --- The world ---------------------------------------------------------------------------------


def test_default_layout_is_22_by_17_with_six_goals_and_every_other_cell_a_start():
    world = gym.make("CompoundMaze-v0").unwrapped
    assert world.grid.shape == (17, 22)
    assert len(world.goals) == 6
    assert world.action_space.n == 8 and world.observation_space.n == 17 * 22
    assert len(world.starts) == 17 * 22 - 6 and not set(world.starts) & set(world.goals)
    # The layout file's drawing is exactly what the ansi renderer prints for it.
    drawing = [line for line in LAYOUT.read_text().splitlines() if line.startswith(("+", "|"))]
    assert grid_ansi(world.grid).splitlines() == drawing


@pytest.mark.parametrize("wall_following", [False, True])
def test_gymnasium_and_sb3_checkers_pass(wall_following):
    for mode in ("ansi", "rgb_array"):
        env = gym.make("CompoundMaze-v0", wall_following=wall_following, render_mode=mode)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            gym_check_env(env.unwrapped)
    sb3_check_env(envs.make("compound", wall_following=wall_following), warn=True)


def test_to_wall_moves_land_where_the_drawing_says():
    env = envs.make("compound")
    # Row 10 from the east edge: no `|` until the west wall of the column-10 corridor, whose
    # east wall has a door in this row, so the run ends in the corridor at (10, 10).
    env.reset(options={"start": (10, 21)})
    _, reward, terminated, _, info = env.step(WEST_TO_WALL)
    assert info["cell"] == (10, 10) and reward == -3 and not terminated
    # Up the corridor: doors across the main corridor at column 10, then the goal at (0, 10).
    _, reward, terminated, _, info = env.step(NORTH_TO_WALL)
    assert info["cell"] == (0, 10) and reward == 100 - 3 and terminated
    # Column 12 from the top: the wall line under row 3 (`+--+` from column 11) stops it.
    env.reset(options={"start": (0, 12)})
    assert env.step(SOUTH_TO_WALL)[4]["cell"] == (3, 12)
    # Row 3 eastwards passes nothing until the goal at (3, 20): a run stops on a goal.
    _, reward, terminated, _, info = env.step(EAST_TO_WALL)
    assert info["cell"] == (3, 20) and terminated and reward == 97
    # A blocked move stays put and still costs.
    for action, cost in ((NORTH, 1), (NORTH_TO_WALL, 3)):
        env.reset(options={"start": (0, 1)})
        _, reward, _, _, info = env.step(action)
        assert info["cell"] == (0, 1) and reward == -cost


def test_wall_following_runs_to_the_next_opening():
    env = envs.make("compound", wall_following=True)
    assert env.action_space.n == 12
    # Main corridor, west end: walls above and below; the first door (above column 2) stops it.
    env.reset(options={"start": (8, 0)})
    _, reward, _, _, info = env.step(EAST_ALONG_WALL)
    assert info["cell"] == (8, 2) and reward == -5
    # Along the NW room's south wall (wall below, open above): to the door below column 8.
    env.reset(options={"start": (4, 0)})
    assert env.step(EAST_ALONG_WALL)[4]["cell"] == (4, 8)
    assert env.step(SOUTH)[4]["cell"] == (5, 8)
    # In the open middle of the NW room there is no wall beside the agent: it stays put.
    env.reset(options={"start": (2, 2)})
    assert env.step(EAST_ALONG_WALL)[4]["cell"] == (2, 2)
    # Actions 0-7 are the same with or without the extended set.
    plain = envs.make("compound").unwrapped.model
    assert (env.unwrapped.model.next_state[:, :8] == plain.next_state).all()
    assert (env.unwrapped.model.cost[:, :8] == plain.cost).all()


def test_reset_draws_from_every_non_goal_cell():
    env = envs.make("compound")
    seen = {env.reset(seed=seed)[1]["cell"] for seed in range(3000)}
    world = env.unwrapped
    assert seen <= set(world.starts) and len(seen) > 0.95 * len(world.starts)


def test_render_draws_walls_goals_and_long_moves():
    env = envs.make("compound", render_mode="ansi")
    env.reset(options={"start": (0, 1)})
    text = env.render()
    assert text.splitlines()[1].startswith("|G  @  .")
    arrows = {(0, 1): WEST, (0, 2): WEST_TO_WALL}
    assert env.render(policy_arrows=arrows).splitlines()[1].startswith("|G  @  <<")
    image = envs.make("compound", render_mode="rgb_array").render()
    assert image.dtype == np.uint8 and image.shape[2] == 3
    assert image.shape[0] / 17 == image.shape[1] / 22  # square cells


# --- The optimum and value iteration -----------------------------------------------------------


def test_optimum_cli_equals_independent_dijkstra_and_bfs_from_every_start(independent):
    proc = run_cli("evaluate.py", "--optimum", "--env", "compound", "--json")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    starts = [tuple(s) for s in result["starts"]]
    assert sorted(starts) == sorted(independent)
    assert result["optimal_cost"] == [independent[s][0] for s in starts]
    assert result["optimal_steps"] == [independent[s][1] for s in starts]
    assert result["optimal_return"] == [100.0 - independent[s][0] for s in starts]


def test_value_iteration_is_cost_optimal(tmp_path, independent):
    # gamma close to 1: discounting would otherwise trade cost for fewer actions (see below).
    run_dir = tmp_path / "vi"
    args = ("--algo", "vi", "--env", "compound", "--hp", "gamma=0.999999")
    proc = run_cli("train.py", *args, "--run-dir", str(run_dir))
    assert proc.returncode == 0, proc.stderr
    metrics = json.loads((run_dir / "eval.json").read_text())
    assert metrics["cost_ratio"] == 1.0 and metrics["success_rate"] == 1.0
    # Cheapest is not fewest: the fewest actions often take runs (3 each) where a few single
    # steps (1 each) are cheaper, so a cost-optimal policy takes more actions than the BFS
    # optimum and its optimality_ratio is below 1. VI follows, from every start, a least-cost
    # path with the fewest actions among least-cost paths (the discounted +100 breaks ties).
    expected = np.mean([fewest / on_cheapest for _, fewest, on_cheapest in independent.values()])
    assert metrics["optimality_ratio"] == pytest.approx(expected) and expected < 0.9


def test_discounting_at_0_99_is_not_cost_optimal():
    """With the default gamma 0.99 the +100 is discounted by ~1% per action, which makes a
    3-unit run worth more than a cheaper detour of single steps: VI is then not cost-optimal."""
    world = envs.make("compound").unwrapped
    _, q, _ = value_iteration(world.model, 0.99)
    metrics = evaluate_finite(world, lambda s: q[s].argmax(-1))
    assert 0.99 < metrics["cost_ratio"] < 1.0


# --- Malformed layouts ---------------------------------------------------------------------------

GOOD = "+--+--+\n|G    |\n+  +--+\n|.  . |\n+--+--+\n"
MALFORMED = {
    "empty": ("# only a comment\n\n", 0, "empty layout"),
    "ragged": ("+--+--+\n|G    |\n+  +--+\n|.  .|\n+--+--+\n", 4, "characters long"),
    "unknown cell": ("+--+--+\n|G  X |\n+  +--+\n|.  . |\n+--+--+\n", 2, "unknown cell"),
    "bad corner": ("+--+--+\n|G    |\n+  *--+\n|.  . |\n+--+--+\n", 3, "expected '+'"),
    "bad wall": ("+--+--+\n|G    |\n+ -+--+\n|.  . |\n+--+--+\n", 3, "expected '--'"),
    "border gap": ("+--+--+\n|G    |\n+  +--+\n .  . |\n+--+--+\n", 4, "gap in the outer wall"),
    "no goal": ("+--+--+\n|.    |\n+  +--+\n|.  . |\n+--+--+\n", 0, "no goal"),
    "walled off": ("+--+--+\n|G    |\n+--+--+\n|.  . |\n+--+--+\n", 4, "cannot reach any goal"),
    "goal walled in": (
        "+--+--+--+\n|G |G    |\n+--+  +  +\n|#  .  . |\n+--+--+--+\n",
        2,
        "goal (0, 0)",
    ),
    "no bottom line": ("+--+--+\n|G    |\n+  +--+\n|.  . |\n", 4, "odd number"),
    "not text": ("+--+\x00", 0, "not a text file"),
}


def test_good_small_layout_reads():
    grid = parse_layout(GOOD, "good")
    assert grid.shape == (2, 2) and grid.goals == ((0, 0),)
    assert grid.open[0, 0, EAST] and not grid.open[0, 1, 2] and grid.open[1, 0, NORTH]


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_layout_names_file_and_line(tmp_path, case):
    text, line, words = MALFORMED[case]
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(InputError) as err:
        CompoundMazeEnv(layout=str(path))
    message = str(err.value)
    assert message.startswith(f"{path}:{line}:" if line else f"{path}:"), message
    assert words in message


# Each CLI run takes seconds (imports), so a few cases stand for all: the reader is the same.
CLI_CASES = [
    ("train.py", "walled off"),
    ("evaluate.py", "ragged"),
    ("evaluate.py", "not text"),
]


@pytest.mark.parametrize("script, case", CLI_CASES)
def test_malformed_layout_cli_contract(tmp_path, script, case):
    """Exit 2, one `error:` line naming the file, no traceback, no run directory or picture."""
    path = tmp_path / "bad.txt"
    path.write_text(MALFORMED[case][0])
    written = tmp_path / "run" if script == "train.py" else tmp_path / "optimum.png"
    if script == "train.py":
        args = ("--algo", "vi", "--env", f"compound:{path}", "--run-dir", str(written))
    else:
        args = ("--optimum", "--env", f"compound:{path}", "--render", str(written))
    proc = run_cli(script, *args)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}:"), proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    assert not written.exists()


def test_unknown_layout_name_is_an_input_error():
    with pytest.raises(InputError, match="no such layout file"):
        envs.make("compound:no-such-layout")
