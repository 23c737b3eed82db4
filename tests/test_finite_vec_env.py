"""FiniteVecEnv steps every copy of a grid world at once; it must give what SB3's DummyVecEnv
over Monitor -> CountBonus -> EncodeObservation gives, transition for transition."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import envs
from agents.cli import train
from agents.deep.finite_vec_env import FiniteVecEnv
from envs.observations import CountBonus, EncodeObservation
from tests.conftest import run_cli


def _pair(spec: str, kwargs: dict, obs: str, beta: float, n: int):
    def copies():
        first = envs.make(spec, **kwargs)
        return [first] + [envs.remake(first) for _ in range(n - 1)]

    def wrap(world):
        env = Monitor(world)
        if beta > 0:
            env = CountBonus(env, beta)
        return EncodeObservation(env, obs)

    dummy = DummyVecEnv([lambda w=w: wrap(w) for w in copies()])
    return FiniteVecEnv(copies(), obs, beta), dummy


@pytest.mark.parametrize(
    ("spec", "kwargs", "obs", "beta"),
    [
        # exploring starts, the study's reward, a short cap (so episodes also end truncated)
        (
            "maze:regular-5x5",
            {"random_start": True, "step_reward": -1, "goal_reward": 0, "max_episode_steps": 12},
            "onehot",
            0.1,
        ),  # fmt: skip
        ("maze:random-7x7", {"random_start": True, "max_episode_steps": 30}, "coords", 0.0),
        ("maze:regular-3x3", {"random_start": True}, "image", 0.5),
        ("compound", {"random_start": True}, "onehot", 0.0),
    ],
)
def test_it_steps_as_dummy_vec_env_over_the_wrappers(spec, kwargs, obs, beta):
    fast, slow = _pair(spec, kwargs, obs, beta, n=3)
    fast.seed(7), slow.seed(7)
    np.testing.assert_array_equal(fast.reset(), slow.reset())
    actions = np.random.default_rng(3).integers(0, fast.action_space.n, size=(1500, 3))
    ended = {"terminated": 0, "truncated": 0}
    for a in actions:
        o1, r1, d1, i1 = fast.step(a)
        o2, r2, d2, i2 = slow.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert r1.dtype == r2.dtype and (r1 == r2).all()  # bit for bit, the bonus included
        np.testing.assert_array_equal(d1, d2)
        for x, y, done in zip(i1, i2, d1, strict=True):
            assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
            assert ("episode" in x) == ("episode" in y) == done
            if done:
                np.testing.assert_array_equal(x["terminal_observation"], y["terminal_observation"])
                assert (x["episode"]["r"], x["episode"]["l"]) == (
                    y["episode"]["r"],
                    y["episode"]["l"],
                )
                ended["truncated" if x["TimeLimit.truncated"] else "terminated"] += 1
    assert ended["terminated"] > 0
    if "max_episode_steps" in kwargs:
        assert ended["truncated"] > 0


def _policy_bytes(run_dir) -> bytes:
    with zipfile.ZipFile(run_dir / "model.zip") as archive:
        return archive.read("policy.pth")


@pytest.mark.parametrize("algo", ["dqn", "ppo"])
def test_training_through_it_gives_the_dummy_vec_envs_weights(tmp_path, algo):
    def run(vec_env: str) -> bytes:
        run_dir = tmp_path / vec_env
        args = ["--algo", algo, "--env", "maze:regular-5x5", "--timesteps", "3000", "--seed", "4",
                "--hp", "stop_at_optimal=false", "n_envs=3", "count_bonus=0.1",
                f"vec_env={vec_env}", "--run-dir", str(run_dir)]  # fmt: skip
        assert train.main(args) == 0
        return _policy_bytes(run_dir)

    assert run("finite") == run("dummy")


def test_auto_picks_it_for_grid_worlds_only():
    from agents.deep.sb3 import PPOLearner

    maze = PPOLearner(envs.make("maze:regular-3x3"), {}, seed=0)
    assert isinstance(maze.vec_env, FiniteVecEnv)
    swing = PPOLearner(envs.make("swing:rotational"), {}, seed=0)
    assert isinstance(swing.vec_env, DummyVecEnv)


@pytest.mark.parametrize(
    ("env", "value", "message"),
    [
        ("maze:regular-3x3", "fast", "error: --hp vec_env=fast: expected one of auto, finite"),
        ("swing:rotational", "finite", "error: --hp vec_env=finite: needs a maze"),
    ],
)
def test_bad_vec_env_is_an_input_error(env, value, message):
    proc = run_cli("train.py", "--algo", "ppo", "--env", env, "--hp", f"vec_env={value}")
    assert proc.returncode == 2 and proc.stderr.startswith(message), proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_reset_options_serve_the_next_reset_only_as_in_dummy_vec_env():
    kwargs = {"random_start": True, "max_episode_steps": 5}
    fast, slow = _pair("maze:regular-5x5", kwargs, "onehot", 0.0, n=2)
    cell = tuple(int(x) for x in fast.worlds[0].model.cells[5])
    for vec in (fast, slow):
        vec.seed(1)
        vec.reset()
        vec.set_options({"start": cell})  # for the next reset(), not the episodes' own resets
    actions = np.random.default_rng(0).integers(0, 4, size=(40, 2))
    for a in actions:
        np.testing.assert_array_equal(fast.step(a)[0], slow.step(a)[0])
    first = fast.reset()
    np.testing.assert_array_equal(first, slow.reset())
    assert first.tolist() == [5, 5]
    assert fast.env_is_wrapped(Monitor) == [True, True]
