"""The maze planner (`--algo planner`, agents/tabular/maze_planner.py,
swingmaze_controller/planner.py): shortest paths at any size and detour length against an
independent BFS, its training against a hand computation, `evaluate.py RUN --env` (played, refused,
unreachable starts) and the export at two sizes against the in-process policy."""

from __future__ import annotations

import json
import math
from collections import deque
from pathlib import Path

import numpy as np
import pytest

import envs
import swingmaze_controller
from agents import ALGOS
from agents.cli import evaluate, train
from benchmarks.maze_kinds import KINDS, make, marked_csv
from swingmaze_controller.planner import free_moves, log_values, plan
from tests.conftest import anchor, bfs_block, bfs_gym_maze, run_here

DELTAS = ((-1, 0), (0, 1), (1, 0), (0, -1))  # N, E, S, W


def bfs_to_goals(free: np.ndarray, goals) -> np.ndarray:
    """Fewest moves from every cell to the nearest goal over free cells (-1: none), by BFS."""
    dist = np.full(free.shape, -1)
    queue = deque(goals)
    for g in goals:
        dist[g] = 0
    while queue:
        r, c = queue.popleft()
        for dr, dc in DELTAS:
            nr, nc = r + dr, c + dc
            inside = 0 <= nr < free.shape[0] and 0 <= nc < free.shape[1]
            if inside and free[nr, nc] and dist[nr, nc] < 0:
                dist[nr, nc] = dist[r, c] + 1
                queue.append((nr, nc))
    return dist


def assert_shortest_everywhere(free, goals, log_p: float) -> np.ndarray:
    """From every free cell a goal can be reached from, the planner's move goes to a free
    neighbour one BFS step closer (so its path is a shortest one); returns the BFS distances."""
    goal_mask = np.zeros(free.shape, dtype=bool)
    goal_mask[tuple(np.array(goals).T)] = True
    actions, reaches = plan(free_moves(free), goal_mask, log_p)
    dist = bfs_to_goals(free, goals)
    assert np.array_equal(reaches, dist >= 0)
    for r, c in np.argwhere(dist > 0):
        dr, dc = DELTAS[actions[r, c]]
        assert dist[r + dr, c + dc] == dist[r, c] - 1, (r, c)
    return dist


@pytest.mark.parametrize("log_p", [math.log(0.99), -1e-4, -30.0])
def test_a_41x41_maze_whose_only_way_round_is_842_steps_is_solved_optimally(log_p):
    free, starts, goals = make("corridors", 41, 0)
    dist = assert_shortest_everywhere(free, goals, log_p)
    (r, c), (gr, gc) = starts[0], goals[0]
    assert abs(r - gr) + abs(c - gc) == 2  # one wall between them, 842 moves round it
    assert dist[starts[0]] == bfs_block(free, starts[0], goals[0]) == 842


def test_a_101x101_detour_of_5102_steps_keeps_its_precision():
    # exp(-30 * 5102) is 0 in any float; the planner's logs are not
    free, starts, goals = make("corridors", 101, 0)
    for log_p in (math.log(0.99), -30.0):
        dist = assert_shortest_everywhere(free, goals, log_p)
    assert dist[starts[0]] == 5102


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_shortest_from_every_cell_of_each_foreign_kind(kind):
    for n in (3, 11, 21):
        free, _, goals = make(kind, n, 1)
        assert_shortest_everywhere(free, goals, math.log(0.99))


def dense_rounds(moves, goals, log_p):
    """The propagation as its definition reads: every round over the whole grid, until no
    value changes (the planner computes only where a value can change)."""
    rows, cols = goals.shape
    v, rounds = np.where(goals, 0.0, -np.inf), 0
    while True:
        rounds += 1
        padded = np.full((rows + 2, cols + 2), -np.inf)
        padded[1:-1, 1:-1] = v
        near = [padded[1 + dr : rows + 1 + dr, 1 + dc : cols + 1 + dc] for dr, dc in DELTAS]
        offers = [np.where(moves[:, :, a], near[a], -np.inf) for a in range(4)]
        new = np.where(goals, v, np.maximum(v, np.max(offers, axis=0) + log_p))
        if np.array_equal(new, v):
            return v, rounds
        v = new


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_the_planner_gives_the_floats_and_rounds_of_whole_grid_sweeps(kind):
    for n, log_p in ((3, -30.0), (11, math.log(0.99)), (21, -1e-4)):
        free, _, goals = make(kind, n, 3)
        goal_mask = np.zeros(free.shape, dtype=bool)
        goal_mask[tuple(np.array(goals).T)] = True
        moves = free_moves(free)
        v, rounds = log_values(moves, goal_mask, log_p)
        expected, expected_rounds = dense_rounds(moves, goal_mask, log_p)
        assert np.array_equal(v, expected) and rounds == expected_rounds


def test_thin_walls_of_a_gym_maze_file():
    from agents.tabular.maze_planner import grid_plan
    from envs.grid import load_grid

    path = anchor("gym-maze/maze2d_10x10.npy")
    grid = load_grid(path)
    greedy, v, _ = grid_plan(grid, math.log(0.99))
    (r, c), steps = grid.starts[0], 0
    while (r, c) not in grid.goals:
        a = int(greedy[r, c])
        assert grid.open[r, c, a]
        r, c, steps = r + DELTAS[a][0], c + DELTAS[a][1], steps + 1
    assert steps == bfs_gym_maze(np.load(path))


# --- training -------------------------------------------------------------------------------
class Counter:
    """The least of a monitor: episodes until the budget."""

    def __init__(self, episodes: int):
        self.budget_episodes, self.episodes, self.timesteps = episodes, 0, 0

    def on_episode(self, episode_return: float, length: int) -> bool:
        self.episodes += 1
        self.timesteps += length
        return self.episodes < self.budget_episodes


def learn(hp: dict, seed: int, episodes: int):
    from agents.base import Budget

    learner = ALGOS["planner"](envs.make("mazes:perfect-7x7"), hp, seed)
    learner.learn(Budget(episodes=episodes), Counter(episodes))
    return learner


def test_greedy_episodes_fit_log_p_to_log_gamma_as_computed_by_hand():
    # epsilon 0: every episode walks a shortest path, so at each step d_t = T - t and the
    # episode's fit is exactly log gamma; log_p moves 30 % of the way there each episode.
    gamma, rate, start, n = 0.9, 0.3, -2.0, 12
    hp = {"epsilon": 0.0, "gamma": gamma, "learning_rate": rate, "init_log_p": start}
    learner = learn(hp, seed=3, episodes=n)
    expected = math.log(gamma) + (start - math.log(gamma)) * (1 - rate) ** n
    assert learner.episodes_fitted == n
    assert learner.log_p == pytest.approx(expected, rel=1e-12)


def test_the_same_seed_fits_the_same_log_p_bit_for_bit():
    hp = {"epsilon": 0.3}
    a, b, other = learn(hp, 5, 15), learn(hp, 5, 15), learn(hp, 6, 15)
    assert a.log_p == b.log_p
    assert a.log_p != other.log_p  # exploration's detours: below log gamma, seed by seed
    assert a.log_p < math.log(0.99)


# --- evaluate.py RUN --env, export ----------------------------------------------------------
@pytest.fixture(scope="module")
def planner_run(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("planner") / "run"
    args = ["--algo", "planner", "--env", "mazes:perfect-7x7", "--episodes", "30"]
    assert train.main([*args, "--run-dir", str(run_dir)]) == 0
    return run_dir


def play(capsys, run_dir: Path, maze: Path) -> dict:
    result = run_here(evaluate.main, capsys, str(run_dir), "--env", f"maze:{maze}", "--json")
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


@pytest.mark.parametrize(
    "text",
    [
        "S.#\n.#.\n..G\n",  # 3x3
        "S...#....#..S\n.##.#.##.#.#.\n.#..#..#...#.\n.#.###.#####.\nS..........#G\n",  # 5x13
    ],
)
def test_evaluate_env_plays_a_3x3_and_a_non_square_maze(tmp_path, capsys, planner_run, text):
    maze = tmp_path / "maze.txt"
    maze.write_text(text)
    metrics = play(capsys, planner_run, maze)
    chars = np.array([list(line) for line in text.split()])
    starts = [tuple(map(int, s)) for s in np.argwhere(chars == "S")]
    goal = tuple(map(int, np.argwhere(chars == "G")[0]))
    optimal = [bfs_block(chars != "#", s, goal) for s in starts]
    assert metrics["n_starts"] == len(starts)
    assert metrics["success_rate"] == 1.0 and metrics["optimality_ratio"] == 1.0
    assert metrics["mean_steps"] == pytest.approx(np.mean(optimal))


def test_a_start_with_no_path_is_a_failure_with_a_note(tmp_path, capsys, planner_run):
    maze = tmp_path / "cut.csv"  # the start (0, 4) is walled off from the goal
    maze.write_text("S,0,1,0,S\n0,0,1,0,0\n0,1,1,1,1\n0,0,0,0,G\n")
    metrics = play(capsys, planner_run, maze)
    assert metrics["n_starts"] == 2
    assert metrics["success_rate"] == 0.5 and metrics["optimality_ratio"] == 0.5
    assert metrics["unreachable_starts"] == [[0, 4]] and "no path" in metrics["note"]
    assert metrics["mean_steps"] == bfs_block(np.array([[1, 1, 0, 1, 1], [1, 1, 0, 1, 1],
        [1, 0, 0, 0, 0], [1, 1, 1, 1, 1]], bool), (0, 0), (3, 4))  # fmt: skip
    maze.write_text("S.S\n###\n..G\n")  # no start reaches the goal
    metrics = play(capsys, planner_run, maze)
    assert metrics["success_rate"] == 0.0 and metrics["unreachable_starts"] == [[0, 0], [0, 2]]


def test_env_is_refused_for_a_q_table_run(tmp_path, capsys):
    run_dir = tmp_path / "q"
    args = ["--algo", "q", "--env", "maze:regular-3x3", "--episodes", "3"]
    assert train.main([*args, "--run-dir", str(run_dir)]) == 0
    capsys.readouterr()
    result = run_here(evaluate.main, capsys, str(run_dir), "--env", "maze:regular-5x5")
    assert result.returncode == 2 and result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: --env maze:regular-5x5: a q run")


@pytest.mark.parametrize("n", [11, 41])
def test_the_export_plays_as_the_run_at_two_sizes(tmp_path, capsys, planner_run, n):
    from agents.tabular.maze_planner import MazePlanner

    out = tmp_path / "export"
    result = run_here(evaluate.main, capsys, str(planner_run), "--export", str(out))
    assert result.returncode == 0, result.stderr
    policy = swingmaze_controller.load(out)
    free, _, goals = make("braided", n, 2)
    maze = tmp_path / "m.txt"
    maze.write_text(marked_csv(free, [], goals))
    env = envs.make(f"maze:{maze}")
    learner = MazePlanner(envs.make("mazes:perfect-7x7"), {}, 0)
    learner.load(planner_run)
    expected = learner.policy_on(env)(np.arange(env.unwrapped.model.n_states))
    cells = env.unwrapped.model.cells
    images = np.zeros((len(cells), 3, n, n), dtype=np.float32)
    images[:, 0] = ~free
    for g in goals:
        images[:, 1][(slice(None), *g)] = 1
    images[np.arange(len(cells)), 2, cells[:, 0], cells[:, 1]] = 1
    assert np.array_equal(policy.act(images), expected)
    policy.reset()  # the robot's other call: a new episode plans the same
    assert np.array_equal(policy.act(images), expected)
    with pytest.raises(swingmaze_controller.ControllerError, match="expected an image"):
        policy.act(images[:, :2])


def test_the_controller_refuses_bad_images_and_bad_planner_files(tmp_path, capsys, planner_run):
    out = tmp_path / "export"
    assert run_here(evaluate.main, capsys, str(planner_run), "--export", str(out)).returncode == 0
    policy = swingmaze_controller.load(out)
    good = np.zeros((3, 3, 4), dtype=np.float32)  # a 3x4 maze: goal (2, 3), agent (0, 0)
    good[1, 2, 3] = good[2, 0, 0] = 1
    assert policy.act(good) in (1, 2)  # east or south: both start a shortest path
    walled = good.copy()
    walled[0, :, 2] = 1  # a wall down column 2: no path
    nan, two, on_wall, no_goal = good.copy(), good.copy(), good.copy(), good.copy()
    nan[0, 1, 1] = np.nan
    two[2, 1, 1] = 1
    on_wall[0, 0, 0] = 1
    no_goal[1] = 0
    for bad, says in [
        (walled, "no goal can be reached"), (nan, "0 or 1"), (two, "one free cell"),
        (on_wall, "one free cell"), (no_goal, "no goal"), (good[:2], "expected an image"),
        (good[None, None], "expected an image"), (good > 0, "not real numbers"),
    ]:  # fmt: skip
        with pytest.raises(swingmaze_controller.ControllerError, match=says):
            policy.act(bad)
    meta = json.loads((out / "policy.json").read_text())
    for log_p in (0.0, "x", None, float("inf")):
        (out / "policy.json").write_text(json.dumps({**meta, "planner": {"log_p": log_p}}))
        with pytest.raises(swingmaze_controller.ControllerError, match="log_p"):
            swingmaze_controller.load(out)


def test_an_image_network_plays_a_maze_that_fits_its_frame(tmp_path):
    # A stand-in for a mazes: network: the planner's own image policy, behind a learner that
    # does not declare plays_any_maze, so the maze goes through the framed images.
    from types import SimpleNamespace

    from agents.runs.play_maze import play_elsewhere
    from agents.tabular.maze_planner import ImagePolicy
    from safeio.errors import InputError

    frame_env = envs.make("mazes:perfect-9x9")
    stand_in = SimpleNamespace(env=frame_env, policy=lambda: ImagePolicy(math.log(0.99)))
    config = {"algo": "ppo", "env": "mazes:perfect-9x9"}
    maze = tmp_path / "m.txt"
    maze.write_text("S...#\n.##.#\n...#G\n.#...\nS..#.\n")  # 5x5 in the 9x9 frame, 2 starts
    metrics, _, _ = play_elsewhere(config, stand_in, f"maze:{maze}")
    free = np.array([[ch != "#" for ch in line] for line in maze.read_text().split()])
    optimal = [bfs_block(free, s, (2, 4)) for s in ((0, 0), (4, 0))]
    assert metrics["optimality_ratio"] == 1.0 and metrics["n_starts"] == 2
    assert metrics["mean_steps"] == np.mean(optimal)
    with pytest.raises(InputError, match="a 11x11 maze; this ppo run sees 9x9"):
        play_elsewhere(config, stand_in, "maze:perfect-11x11")


def test_a_resumed_run_ends_where_the_uninterrupted_one_does_bit_for_bit(tmp_path):
    args = ["--algo", "planner", "--env", "mazes:perfect-7x7", "--eval-every", "60"]
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert train.main([*args, "--episodes", "24", "--run-dir", str(whole)]) == 0
    assert train.main([*args, "--episodes", "9", "--run-dir", str(part)]) == 0
    assert train.main(["--resume", str(part), "--episodes", "24"]) == 0
    ends = [json.loads((run / "planner.json").read_text()) for run in (whole, part)]
    assert ends[0]["log_p"] == ends[1]["log_p"] and ends[1]["episodes_fitted"] > 9


@pytest.mark.parametrize(
    "content", ["not json", '{"log_p": 0.5}', '{"log_p": "x"}', "[1, 2]", '{"log_p": NaN}']
)
def test_a_corrupt_planner_file_is_one_error_line(tmp_path, capsys, planner_run, content):
    import shutil

    run_dir = tmp_path / "run"
    shutil.copytree(planner_run, run_dir)
    (run_dir / "planner.json").write_text(content)
    result = run_here(evaluate.main, capsys, str(run_dir), "--env", "maze:regular-3x3")
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and "planner.json" in lines[0]
