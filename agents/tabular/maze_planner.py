"""`--algo planner`: a size-free maze planner (value propagation, swingmaze_controller/planner.py)
with its one learned number fitted by Monte-Carlo returns on the world's own episodes.

What is structure and what is learned (docs/PLANNER.md):

- structure: the propagation map `p = (1 - wall) * exp(log_p)`: walls, the grid's edge and thin
  walls pass no value on, whatever the maze's size or the detour's length; the rounds run until
  the values settle; the policy moves to the open neighbour of highest value (N, E, S, W on
  ties). With one `log_p < 0` on every free cell the value is `log_p` times the distance to the
  nearest goal, so the greedy policy is a shortest path for *any* learned `log_p`.
- learned: `log_p`, the value of one step: the planner's `exp(log v)` at a cell is its estimate
  of the discounted return from there (reward 1 at the goal, discount `gamma`). Training plays
  epsilon-greedy episodes of the world (a new maze each episode on `mazes:`) and moves `log_p`
  towards the least-squares fit of `log v(s_t) = d(s_t) * log_p` to the observed `log G_t =
  (T - t) * log gamma` of each episode that reached the goal (`learning_rate` of the way per
  episode; the fit is exact when the episode followed a shortest path: `log_p = log gamma`,
  below it by the detours exploration made).

Settings: `gamma`, `learning_rate`, `epsilon`, `init_log_p`. The model is `planner.json`
(`log_p`, and at a checkpoint the training state `--resume` needs: JSON, never pickle). The
same seed gives the same `log_p` bit for bit, resumed or not.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents import checkpoint
from agents.args import Args, setting
from agents.base import Budget, Learner, Monitor
from agents.safe_load import read_capped
from envs.grid import Grid
from envs.kinds import KINDS
from safeio import atomic
from safeio.errors import InputError
from safeio.validate import Rule
from swingmaze_controller import FORMAT, VERSION
from swingmaze_controller.planner import CHANNELS, KIND, free_moves, greedy_actions, log_values

PLANNER_FILE, BEST_FILE = "planner.json", "best_planner.json"


@dataclass(frozen=True)
class MazePlannerArgs(Args):
    """The planner's settings (the propagation itself has none)."""

    # the discount of the returns the value is fitted to
    gamma: float = setting(0.99, Rule("number", 0.0, 1.0, low_open=True, high_open=True))
    # how far log_p moves towards each episode's least-squares fit
    learning_rate: float = setting(0.1, Rule("number", 0.0, 1.0, low_open=True))
    # exploration of the training episodes: a random action with this probability
    epsilon: float = setting(0.1, Rule("number", 0.0, 1.0))
    # log_p before training (log 0.5: a step halves the value)
    init_log_p: float = setting(-0.6931471805599453, Rule("number", high=0.0, high_open=True))


def grid_plan(grid: Grid, log_p: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(greedy action per cell, log values, rounds) of a `Grid` (its own moves: thin walls too)."""
    goals = np.zeros(grid.shape, dtype=bool)
    goals[tuple(np.array(grid.goals).T)] = True
    v, rounds = log_values(grid.open, goals, log_p)
    return greedy_actions(grid.open, v), v, rounds


class GridTablePolicy:
    """The planner's policy on one finite grid world, as a table over its states."""

    tabulated = True

    def __init__(self, world, log_p: float):
        greedy, v, _ = grid_plan(world.grid, log_p)
        cells = world.model.cells
        self.table = greedy[cells[:, 0], cells[:, 1]]
        self.reaches = np.isfinite(v[cells[:, 0], cells[:, 1]])

    def __call__(self, states):
        return self.table[np.asarray(states, dtype=np.int64)]


class ImagePolicy:
    """The planner's policy on maze images [batch, 3 (wall, goal, agent), rows, cols]: each
    distinct maze planned once (a `mazes:` evaluation asks 100 mazes at every step)."""

    def __init__(self, log_p: float):
        self.log_p = log_p
        self.plans: dict[bytes, np.ndarray] = {}

    def __call__(self, obs) -> np.ndarray:
        obs = np.asarray(obs)
        single = obs.ndim == 3
        images = obs.reshape(-1, *obs.shape[-3:]) > 0.5
        actions = np.zeros(len(images), dtype=np.int64)
        for i, (wall, goal, agent) in enumerate(images):
            key = np.packbits(np.stack([wall, goal])).tobytes() + bytes(str(wall.shape), "ascii")
            if key not in self.plans:
                moves = free_moves(~wall)
                v, _ = log_values(moves, goal & ~wall, self.log_p)
                self.plans[key] = greedy_actions(moves, v)
            actions[i] = self.plans[key][agent][0]
        return actions[0] if single else actions


class MazePlanner(Learner):
    algo = "planner"
    args_class = MazePlannerArgs
    args: MazePlannerArgs
    checkpoint_file = PLANNER_FILE
    plays_any_maze = True  # evaluate.py --env: any maze file, any size

    def __init__(self, env: gym.Env, hyperparams: Mapping[str, Any], seed: int):
        super().__init__(env, hyperparams, seed)
        world = env.unwrapped
        if not KINDS[world.family].plannable:
            planned = " or ".join(f"{k.family}:" for k in KINDS.values() if k.plannable)
            raise InputError(f"--algo planner: plans mazes ({planned}), not {world.family}")
        if getattr(world, "view", None):
            raise InputError("--algo planner: plans the whole maze; --hp env.view shows a window")
        self.log_p = float(self.args.init_log_p)
        self.episodes_fitted = 0
        self.env_seeded = False

    # --- playing ---------------------------------------------------------------------------
    def policy(self):
        return self.policy_on(self.env)

    def policy_on(self, env: gym.Env):
        """The policy on `env`'s observations: maze images (`mazes:`) or a maze's states."""
        world = env.unwrapped
        if getattr(world, "image_observation", False):
            return ImagePolicy(self.log_p)
        return GridTablePolicy(world, self.log_p)

    # --- learning --------------------------------------------------------------------------
    def learn(self, budget: Budget, monitor: Monitor) -> None:
        env, world_env, args = self.env, self.env.unwrapped, self.args
        while not budget.exhausted(monitor.episodes, monitor.timesteps):
            seed, self.env_seeded = (None if self.env_seeded else self.seed), True
            env.reset(seed=seed)
            world = getattr(world_env, "world", world_env)  # `mazes:`: this episode's maze
            greedy, v, _ = grid_plan(world.grid, self.log_p)
            cells = world.model.cells
            distance = np.round(v / self.log_p)  # steps to the nearest goal (inf: none)
            ep_return, visited, done, terminated = 0.0, [], False, False
            while not done:
                r, c = cells[world_env.s]
                visited.append(distance[r, c])
                if self.rng.random() < args.epsilon:
                    action = int(self.rng.integers(4))
                else:
                    action = int(greedy[r, c])
                _, reward, terminated, truncated, _ = env.step(action)
                ep_return += float(reward)
                done = terminated or truncated
            if terminated:
                self.fit(np.array(visited))
            if not monitor.on_episode(ep_return, len(visited)):
                break

    def fit(self, d: np.ndarray) -> None:
        """One episode that reached the goal from cells at distances `d` (in step order):
        move log_p towards argmin sum (d_t log_p - (T - t) log gamma)^2."""
        to_go = np.arange(len(d), 0, -1, dtype=np.float64)  # T - t
        keep = np.isfinite(d) & (d > 0)
        if not keep.any():
            return
        d, to_go = d[keep], to_go[keep]
        target = float(np.dot(d, to_go) / np.dot(d, d)) * math.log(self.args.gamma)
        self.log_p += self.args.learning_rate * (target - self.log_p)
        self.episodes_fitted += 1

    def stats(self) -> dict[str, float]:
        return {"train/log_p": self.log_p, "train/episodes_fitted": self.episodes_fitted}

    # --- files -----------------------------------------------------------------------------
    def _write(self, path: Path, state: dict | None = None) -> None:
        model = {"log_p": self.log_p, "episodes_fitted": self.episodes_fitted}
        if state is not None:  # a checkpoint: what --resume needs, in the same file
            model["checkpoint"] = json.loads(checkpoint.to_json_bytes(state))
        atomic.write_json(path, model)

    def save(self, run_dir: Path, monitor_state: dict | None = None) -> None:
        state = None if monitor_state is None else self.checkpoint_state(monitor_state)
        self._write(Path(run_dir) / PLANNER_FILE, state)

    def training_state(self) -> dict:
        world_rng = self.env.unwrapped.np_random
        return {
            **super().training_state(),
            "world_rng": checkpoint.generator_state(world_rng),
            "episodes_fitted": self.episodes_fitted,
        }

    def resume(self, run_dir: Path) -> dict:
        """The checkpoint's log_p, generators and counters (planner.json)."""
        path = Path(run_dir) / PLANNER_FILE
        data = self._read(path)
        if not isinstance(data.get("checkpoint"), dict):
            raise InputError(f"{path}: holds no training state (not a checkpoint)")
        state = checkpoint.from_json_bytes(json.dumps(data.get("checkpoint")).encode(), path)
        learner = state["learner"]
        super().restore_training_state(learner, path)
        checkpoint.restore_generator(self.env.unwrapped.np_random, learner.get("world_rng"), path)
        self.episodes_fitted = checkpoint.field(learner, "episodes_fitted", int, path)
        self.env_seeded = True
        return state

    def save_best(self, run_dir: Path) -> None:
        self._write(Path(run_dir) / BEST_FILE)

    def _read(self, path: Path) -> dict:
        try:
            data = json.loads(read_capped(path, checkpoint.MAX_BYTES))
        except (ValueError, RecursionError):
            raise InputError(f"{path}: corrupt planner file (not JSON)") from None
        log_p = data.get("log_p") if isinstance(data, dict) else None
        if isinstance(log_p, bool) or not isinstance(log_p, int | float):
            raise InputError(f"{path}: corrupt planner file (no number log_p)")
        if not (math.isfinite(log_p) and log_p < 0):
            raise InputError(f"{path}: log_p {log_p!r} must be finite and below 0")
        self.log_p = float(log_p)
        return data

    def load(self, run_dir: Path) -> None:
        self._read(Path(run_dir) / PLANNER_FILE)

    def load_best(self, run_dir: Path) -> None:
        self._read(Path(run_dir) / BEST_FILE)


def export_meta(config: dict, learner: MazePlanner, fmt: str | None) -> dict:
    """The planner's `policy.json` (`kind: "planner"`): its log_p; the controller runs the
    propagation (swingmaze_controller/planner.py) on an image of any rows x cols."""
    if fmt not in (None, "json"):
        raise InputError(f"--format {fmt}: a planner exports as json (its log_p; any maze size)")
    return {
        "format": FORMAT,
        "version": VERSION,
        "kind": KIND,
        "algo": learner.algo,
        "seed": int(config["seed"]),
        "world": {"env": config["env"], "family": learner.env.unwrapped.family},
        "observation": {
            "type": "image",
            "shape": [len(CHANNELS), None, None],
            "channels": list(CHANNELS),
            "view": None,
            "description": "one maze of any rows x cols: 1 = wall / goal / the agent's cell",
        },
        "actions": list(learner.env.unwrapped.action_names),
        "planner": {
            "log_p": learner.log_p,
            "propagation": "swingmaze_controller/planner.py: log_values, greedy_actions",
        },
    }
