"""`evaluate.py RUN_DIR --env maze:FILE|maze:NAME|mazes:SPEC`: a run's policy played zero-shot on
another maze, from every start of it, scored with the usual metrics.

Who can: a planner run (`--algo planner`) on any maze of any size (thin walls of gym-maze .npy
files included), and a network trained on maze images (`mazes:`) on a block maze that fits its
frame (placed in the frame's top-left corner, walled around, as the family places its test
mazes in a larger frame). Every other run (a Q-table of one maze, the swing, the compound maze)
plays only its own world: `--env` is refused with an InputError.

A start no goal can be reached from (the maze reader refuses such a file for training) is
scored as a failure: success 0 and optimality 0 for it, listed in `unreachable_starts` with a
`note`; the step and return means are then over the starts that can reach a goal.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

import envs
from envs.evaluation import world_evaluator
from envs.grid import Grid, load_grid
from envs.grid_world import grid_model
from envs.kinds import KINDS, WorldKind
from envs.maze import GOAL_REWARD, STEP_PENALTY, MazeEnv, resolve_maze
from envs.planning import shortest_steps
from safeio.errors import InputError


class GridMaze(MazeEnv):
    """`Maze-v0` on a `Grid` already read (and cut to the starts that can reach a goal)."""

    def __init__(self, grid: Grid, spec: str):
        model = grid_model(grid, -STEP_PENALTY / grid.free.size, GOAL_REWARD)
        self.maze = spec
        self._setup(grid, model, False, None, None)


class FramedImages:
    """A maze image network's policy over the states of a maze that fits its frame."""

    def __init__(self, policy, world, frame: tuple[int, ...]):
        grid, model = world.grid, world.model
        rows, cols = grid.shape
        static = np.zeros((len(model.cells), *frame), dtype=np.float32)
        static[:, 0] = 1.0
        static[:, 0, :rows, :cols] = ~grid.free
        for r, c in grid.goals:
            static[:, 1, r, c] = 1.0
        static[np.arange(len(model.cells)), 2, model.cells[:, 0], model.cells[:, 1]] = 1.0
        self.images, self.policy = static, policy

    def __call__(self, states):
        return np.asarray(self.policy(self.images[np.asarray(states, dtype=np.int64)]))


def _player(config: dict, learner, spec: str):
    """(world -> policy on its states) for `learner`, or InputError if it cannot play `spec`."""
    if getattr(learner, "plays_any_maze", False):
        return learner.policy_on
    space = getattr(learner.env, "observation_space", None)
    trained = _kind(str(config["env"]))
    if trained.framed_images and getattr(learner.env.unwrapped, "view", 1) is None:
        frame = tuple(space.shape)

        def framed(env):
            grid = env.unwrapped.grid
            if grid.shape[0] > frame[1] or grid.shape[1] > frame[2] or grid.has_thin_walls:
                raise InputError(
                    f"--env {spec}: a {grid.shape[0]}x{grid.shape[1]} maze"
                    + (" with thin walls" if grid.has_thin_walls else "")
                    + f"; this {config['algo']} run sees {frame[1]}x{frame[2]} block mazes "
                    "(--algo planner plays any maze)"
                )
            return FramedImages(learner.policy(), env.unwrapped, frame)

        return framed
    raise InputError(
        f"--env {spec}: a {config['algo']} run on {config['env']} plays only the world it was "
        "trained on; --env takes a run that plays any maze (--algo planner, e.g. "
        "checkpoints/pretrained/maze-planner)"
    )


NO_KIND = WorldKind("", "", "", "", {})  # an unknown spec kind: plays nothing, is not framed


def _kind(spec: str) -> WorldKind:
    return KINDS.get(spec.partition(":")[0], NO_KIND)


def play_elsewhere(config: dict, learner, spec: str) -> tuple[dict, object, object]:
    """(metrics, world, policy) of the run's policy on the world `spec`."""
    name = spec.partition(":")[2]
    player = _player(config, learner, spec)
    played = _kind(spec).played_elsewhere  # envs/kinds.py: "file", "test_set" or ""
    if played == "test_set":
        env = envs.make_for_evaluation(spec)
        if not getattr(learner, "plays_any_maze", False):
            raise InputError(f"--env {spec}: give a maze file or name (maze:FILE) to this run")
        return world_evaluator(env)(player(env)), env, None
    if played != "file" or not name:
        raise InputError(f"--env {spec}: expected maze:FILE, maze:NAME or mazes:FAMILY-RxC")
    grid = load_grid(resolve_maze(name))
    # Which starts reach a goal: BFS on the world's own model (not the planner's values).
    distances = shortest_steps(grid_model(grid, 0.0, 1.0))
    index = np.full(grid.shape, -1, dtype=np.int64)
    index[grid.free] = np.arange(int(grid.free.sum()))
    lost = [s for s in grid.starts if distances[index[s]] < 0]
    kept = tuple(s for s in grid.starts if distances[index[s]] >= 0)
    if not kept:
        metrics = {"success_rate": 0.0, "optimality_ratio": 0.0, "n_starts": len(lost)}
        return _noted(metrics, lost, len(lost)), None, None
    if lost:
        env = GridMaze(dataclasses.replace(grid, starts=kept), name)
    else:
        env = envs.make_for_evaluation(spec)
    started = time.perf_counter()
    policy = player(env)
    plan_seconds = time.perf_counter() - started
    metrics = world_evaluator(env)(policy)
    if getattr(learner, "plays_any_maze", False):
        metrics["plan_seconds"] = plan_seconds
    if lost:
        share = len(kept) / (len(kept) + len(lost))
        metrics["success_rate"] *= share
        metrics["optimality_ratio"] *= share
        metrics["n_starts"] = len(kept) + len(lost)
        metrics = _noted(metrics, lost, metrics["n_starts"])
    return metrics, env, policy


def _noted(metrics: dict, lost: list, n: int) -> dict:
    metrics["unreachable_starts"] = [list(map(int, s)) for s in lost]
    metrics["note"] = (
        f"{len(lost)} of {n} starts cannot reach any goal (no path): scored success 0, "
        "optimality 0; the step and return means are over the other starts"
    )
    return metrics
