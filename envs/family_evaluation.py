"""The maze family's test set (`Mazes-v0`, envs/maze_family.py): its BFS optimum
(`test_set_optimum`, `--optimum`), the evaluator that plays every test maze at once
(`TestSetEvaluator`, DESIGN.md's maze metrics) and its pictures (`mosaic`, `first_test_episode`).
Its record in envs/kinds.py names the first two as its evaluator and optimum."""

from __future__ import annotations

import numpy as np

from envs.evaluation import Policy, optimum


def mosaic(env, policy: Policy | None = None, n: int = 16) -> np.ndarray:
    """An RGB picture of the first `n` test mazes, 4 to a row, each with the action `policy`
    takes at every free cell (None: an optimal action, by BFS) and its path from the start."""
    from envs.render import greedy_path, grid_rgb

    world = getattr(env, "unwrapped", env)
    tiles, px = [], 16  # pixels per cell
    for maze in world.test_mazes()[:n]:
        actions = maze_actions(world, maze, policy)
        states = np.arange(maze.model.n_states)
        arrows = {maze.model.cell(s): int(a) for s, a in zip(states, actions, strict=True)}
        path = greedy_path(maze.model, actions, maze.model.starts[0], maze.max_episode_steps)
        tile = grid_rgb(maze.grid, arrows=arrows, cell_px=px, paths=[path])
        tiles.append(tile[: world.rows * px, : world.cols * px])  # the maze, not the frame
    gap = 8
    per_row = min(4, len(tiles))
    h, w, _ = tiles[0].shape
    rows = -(-len(tiles) // per_row)
    image = np.full((rows * (h + gap) - gap, per_row * (w + gap) - gap, 3), 255, dtype=np.uint8)
    for k, tile in enumerate(tiles):
        r, c = divmod(k, per_row)
        image[r * (h + gap) : r * (h + gap) + h, c * (w + gap) : c * (w + gap) + w] = tile
    return image


def maze_actions(world, maze, policy: Policy | None) -> np.ndarray:
    """The action of `policy` (None: an optimal one, by BFS) at each state of a test maze."""
    from envs.evaluation import optimal_costs, toward_goal

    if policy is None:
        return toward_goal(maze.model, optimal_costs(maze.model))
    states = np.arange(maze.model.n_states)
    return np.asarray(policy(np.stack([world.observe(maze, s) for s in states])))


def first_test_episode(env, policy: Policy | None) -> tuple:
    """(grid, cells visited) of `policy`'s episode on the first test maze (`evaluate.py --gif`)."""
    from envs.render import greedy_path

    world = getattr(env, "unwrapped", env)
    maze = world.test_mazes()[0]
    actions = maze_actions(world, maze, policy)
    return maze.grid, greedy_path(maze.model, actions, maze.model.starts[0], maze.max_episode_steps)


def test_set_optimum(env) -> dict:
    """`--optimum`: each test maze's seed, start, goal and BFS optimum."""
    world = getattr(env, "unwrapped", env)
    result: dict = {"maze_seeds": [], "starts": [], "goals": [], "optimal_steps": []}
    result["optimal_return"] = []
    for seed, maze in zip(range(*world.test_seeds), world.test_mazes(), strict=True):
        best = optimum(maze)
        result["maze_seeds"].append(seed)
        result["starts"].append(best["starts"][0])
        result["goals"].append(list(maze.goals[0]))
        result["optimal_steps"].append(best["optimal_steps"][0])
        result["optimal_return"].append(best["optimal_return"][0])
    return result


class TestSetEvaluator:
    """DESIGN.md's maze metrics of a policy over the test set: every test maze played from its
    start, all mazes at once (one batched policy call per step), to the goal or the step cap.

    The policy is deterministic and the observation a function of the maze and the agent's
    cell, so a path that comes back to a cell loops for ever: it is stopped there and scored as
    the rollout to the cap would score it (no goal; the step reward for each step left).
    Metrics: `success_rate`, `optimality_ratio` (mean over mazes of optimal / policy steps, 0 for
    a failure), `percent_of_optimal` (DeepMaze's "% of optimal": 100 x the optimal steps of all
    mazes / the steps taken, a failure counting its cap), `mean_return`, `optimal_return`,
    `mean_steps`, `optimal_steps`, `n_mazes`.
    """

    def __init__(self, env, opt: dict | None = None):
        self.world = getattr(env, "unwrapped", env)
        self.mazes = self.world.test_mazes()
        self.opt = opt or test_set_optimum(self.world)
        self.opt_steps = np.array(self.opt["optimal_steps"], dtype=np.float64)

    def paths(self, policy: Policy) -> dict[str, np.ndarray]:
        mazes, n = self.mazes, len(self.mazes)
        state = np.array([m.model.starts[0] for m in mazes], dtype=np.int64)
        caps = np.array([m.max_episode_steps for m in mazes], dtype=np.int64)
        steps, returns = np.zeros(n, dtype=np.int64), np.zeros(n)
        reached, alive = np.zeros(n, dtype=bool), np.ones(n, dtype=bool)
        visited = [{int(s)} for s in state]
        while alive.any():
            live = np.flatnonzero(alive)
            obs = np.stack([self.world.observe(mazes[i], state[i]) for i in live])
            actions = np.asarray(policy(obs)).reshape(-1)
            for i, a in zip(live, actions, strict=True):
                s_next, reward, terminated = mazes[i].model.step(state[i], int(a))
                state[i], steps[i] = s_next, steps[i] + 1
                returns[i] += reward
                if terminated:
                    reached[i], alive[i] = True, False
                elif steps[i] >= caps[i]:
                    alive[i] = False
                elif int(s_next) in visited[i]:  # a loop: it never arrives
                    returns[i] += mazes[i].step_reward * (caps[i] - steps[i])
                    steps[i], alive[i] = caps[i], False
                else:
                    visited[i].add(int(s_next))
        return {"steps": steps, "return": returns, "reached": reached}

    def __call__(self, policy: Policy) -> dict:
        run = self.paths(policy)
        steps, reached = run["steps"], run["reached"]
        ratio = np.where(reached, self.opt_steps / np.maximum(steps, 1), 0.0)
        return {
            "success_rate": float(reached.mean()),
            "optimality_ratio": float(ratio.mean()),
            "percent_of_optimal": float(100.0 * self.opt_steps.sum() / steps.sum()),
            "mean_return": float(run["return"].mean()),
            "optimal_return": float(np.mean(self.opt["optimal_return"])),
            "mean_steps": float(steps.mean()),
            "optimal_steps": float(self.opt_steps.mean()),
            "n_mazes": len(self.mazes),
        }
