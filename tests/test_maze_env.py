"""Maze-v0 as a Gymnasium env: the checkers, the P table, step semantics, starts, rendering."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import envs
from envs.grid import EAST, NORTH, SOUTH, WEST
from tests.conftest import anchor


@pytest.mark.parametrize("maze", ["random-10x10", "regular-5x5", "perfect-11x11"])
def test_checkers_pass(maze):
    gym_check_env(gym.make("Maze-v0", maze=maze).unwrapped, skip_render_check=False)
    sb3_check_env(envs.make(f"maze:{maze}"), warn=True)


def test_checkers_pass_on_gym_maze_file():
    path = anchor("gym-maze/maze2d_10x10.npy")
    gym_check_env(gym.make("Maze-v0", maze=str(path)).unwrapped)
    sb3_check_env(envs.make(f"maze:{path}"))


def test_gym_make_and_envs_make_give_the_same_world():
    a = gym.make("Maze-v0", maze="random-15x15").unwrapped
    b = envs.make("maze:random-15x15").unwrapped
    assert a.P == b.P and a.starts == b.starts == [(0, 0)] and a.goals == b.goals == [(14, 14)]


def test_p_table_matches_the_grid():
    """In the 3x3 study maze `0 1 0 / 0 0 0 / 0 1 0`, walk the P table by hand."""
    path = anchor("prml-csv/maze-sample-3x3.csv")
    env = envs.make(f"maze:{path}").unwrapped
    cell = {v: k for k, v in enumerate(map(tuple, env.model.cells))}
    step = -0.1 / 9
    assert env.P[cell[0, 0]][EAST] == [(1.0, cell[0, 0], step, False)]  # wall at (0, 1)
    assert env.P[cell[0, 0]][NORTH] == [(1.0, cell[0, 0], step, False)]  # off the grid
    assert env.P[cell[0, 0]][SOUTH] == [(1.0, cell[1, 0], step, False)]
    assert env.P[cell[1, 2]][SOUTH] == [(1.0, cell[2, 2], 1.0, True)]  # onto the goal
    assert env.P[cell[2, 2]][WEST] == [(1.0, cell[2, 2], 0.0, True)]  # goals absorb


def test_step_reward_truncation_and_configurable_reward():
    env = envs.make("maze:regular-3x3", step_reward=-1, goal_reward=0, max_episode_steps=4)
    env.reset(seed=0)
    _, r, term, trunc, info = env.step(NORTH)  # bump
    assert (r, term, trunc, info["cell"]) == (-1.0, False, False, (0, 0))
    env.step(EAST)
    env.step(EAST)
    _, r, term, trunc, _ = env.step(EAST)  # bump at the east edge
    assert (r, term, trunc) == (-1.0, False, True)  # the cap, not a goal
    env.reset()
    for a in (EAST, EAST, SOUTH):
        env.step(a)
    _, r, term, trunc, _ = env.step(SOUTH)
    assert (r, term, trunc) == (0.0, True, False)  # a goal on the last step is no truncation


def test_exploring_starts_cover_free_non_goal_cells_and_default_starts_do_not():
    env = envs.make("maze:random-7x7", random_start=True).unwrapped
    seen = {env.reset(seed=k)[0] for k in range(400)}
    reachable = set(np.flatnonzero(env.distances > 0).tolist())
    assert seen == reachable
    plain = envs.make("maze:random-7x7").unwrapped
    assert {plain.reset(seed=k)[0] for k in range(20)} == {int(plain.model.starts[0])}


def test_reset_option_start_and_seeding():
    env = envs.make("maze:random-10x10", random_start=True)
    obs, info = env.reset(options={"start": (0, 1)})
    assert info["cell"] == (0, 1)
    a = [env.reset(seed=7)[0] for _ in range(1)] + [env.reset()[0] for _ in range(5)]
    b = [env.reset(seed=7)[0] for _ in range(1)] + [env.reset()[0] for _ in range(5)]
    assert a == b


def test_render_modes():
    env = envs.make("maze:regular-5x5", render_mode="ansi")
    env.reset()
    text = env.render()
    assert text.splitlines()[0] == "@...." and text.splitlines()[1] == "####."
    env = envs.make("maze:regular-5x5", render_mode="rgb_array")
    env.reset()
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert img.shape[0] == img.shape[1] > 0


def test_thin_wall_ascii_rendering():
    path = anchor("gym-maze/maze2d_3x3.npy")
    env = envs.make(f"maze:{path}", render_mode="ansi")
    env.reset()
    lines = env.render().splitlines()
    assert len(lines) == 7 and lines[0] == "+--+--+--+" and lines[1].startswith("|@")


@pytest.mark.parametrize("spec", ["maze:regular-5x5", "compound"])
def test_the_model_step_is_the_one_transition(spec):
    """`FiniteModel.step` on arrays is the model's arrays; on scalars it is what the env steps."""
    world = envs.make(spec).unwrapped
    model = world.model
    s = np.repeat(np.arange(model.n_states), model.n_actions)
    a = np.tile(np.arange(model.n_actions), model.n_states)
    s_next, reward, terminated = model.step(s, a)
    assert s_next.dtype == np.int64 and reward.dtype == np.float64 and terminated.dtype == bool
    shape = (model.n_states, model.n_actions)
    assert np.array_equal(s_next.reshape(shape), model.next_state)
    assert np.array_equal(reward.reshape(shape), model.reward)
    assert np.array_equal(terminated.reshape(shape), model.terminated)
    rng = np.random.default_rng(0)
    world.reset(seed=0)
    for _ in range(200):
        state, action = world.s, int(rng.integers(model.n_actions))
        want = tuple(x.item() for x in model.step(state, action))
        obs, r, term, _, info = world.step(action)
        assert (obs, r, term) == want and info["cost"] == model.cost[state, action]
        if term:
            world.reset()


def test_each_world_class_declares_its_family_and_actions():
    from envs.evaluation import FiniteEvaluator, declared, world_evaluator

    maze, compound = envs.make("maze:regular-5x5"), envs.make("compound", wall_following=True)
    assert declared(maze, "family") == "maze" and declared(compound, "family") == "compound"
    assert maze.unwrapped.action_names == ("NORTH", "EAST", "SOUTH", "WEST")
    names = compound.unwrapped.action_names
    assert len(names) == compound.action_space.n == 12 and names[:4] == maze.unwrapped.action_names
    assert names[4] == "NORTH-TO-WALL" and names[-1] == "WEST-ALONG-WALL"
    assert len(envs.make("compound").unwrapped.action_names) == 8
    assert isinstance(world_evaluator(compound), FiniteEvaluator)
    swing = envs.make("swing:rotational")
    assert declared(swing, "family") == "swing"
    assert declared(swing, "evaluator_entry_point") == "envs.swing.control:evaluator"
