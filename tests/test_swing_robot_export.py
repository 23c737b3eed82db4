"""Exported swing policies that keep the commands in flight (issue 35): the controller, given
only what the robot gives it (reset(), then one raw observation per decision), computes the
state the training world computed, and acts as the trained policy."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

import swingmaze_controller as controller
from agents.cli import evaluate, train
from envs.swing import SwingEnv

SCHEMA = json.loads(controller.SCHEMA_FILE.read_text())
SHORT = ["env.episode_seconds=5", "env.eval_seconds=5"]
RUNS = {
    "bqsa-predicted": ["--algo", "bqsa", "--env", "swing:rotational", "--episodes", "3",
                       "--hp", "env.action_delay_s=0.2", "env.in_flight=predicted", *SHORT],
    "bqsa-history": ["--algo", "bqsa", "--env", "swing:combined", "--episodes", "3",
                     "--hp", "env.action_delay_s=0.12", "env.in_flight=history", *SHORT],
    # es's seated preset (a network over the phase states, held): ONNX with the predicted state
    "es-phase-predicted": ["--algo", "es", "--env", "swing:rotational", "--timesteps", "400",
                           "--hp", "population=4", "parents=2", "rollout_steps=50",
                           "env.action_delay_s=0.2", "env.in_flight=predicted", *SHORT],
    "es-box-history": ["--algo", "es", "--env", "swing:rotational", "--timesteps", "400",
                       "--hp", "population=4", "parents=2", "rollout_steps=50",
                       "env.observation=box", "env.hold_until_change=false",
                       "env.action_delay_s=0.1", "env.in_flight=history", *SHORT],
}  # fmt: skip


@pytest.fixture(scope="module")
def exports(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("robot-export")
    made = {}
    for name, args in RUNS.items():
        run_dir, export_dir = root / name, root / f"{name}-export"
        assert train.main([*args, "--eval-every", "100000", "--run-dir", str(run_dir)]) == 0
        assert evaluate.main([str(run_dir), "--export", str(export_dir)]) == 0
        made[name] = export_dir
    return made


def _world(meta: dict) -> dict:
    kwargs = dict(meta["world"]["env_kwargs"])
    kwargs["mode"] = meta["world"]["env"].split(":")[1]
    kwargs.pop("eval_seconds", None)
    kwargs["hold_until_change"] = False  # the robot decides every 0.05 s
    return kwargs


@pytest.mark.parametrize("name", ["bqsa-predicted", "bqsa-history"])
def test_a_table_keeps_its_commands_and_computes_the_worlds_state(exports, name):
    meta = json.loads((exports[name] / "policy.json").read_text())
    jsonschema.validate(meta, SCHEMA)
    assert meta["observation"]["in_flight"]["kind"] == name.split("-")[1]
    policy = controller.load(exports[name])
    raw_env = SwingEnv(**{**_world(meta), "observation": "box", "in_flight": "none"})
    own_env = SwingEnv(**_world(meta))
    raw, _ = raw_env.reset(seed=3)
    own, _ = own_env.reset(seed=3)
    policy.reset()
    rng = np.random.default_rng(0)
    for _ in range(150):
        # The state the controller computes from the raw vector and its own memory is the
        # world's; then a random command (so every history comes up), remembered as sent.
        assert policy.memory.table_state(policy, np.asarray(raw)) == own
        assert policy.memory.table_state(policy, np.asarray(own)) == own  # taken as it is
        action = int(rng.integers(len(meta["actions"])))
        policy.memory.remember(action)
        raw, *_ = raw_env.step(action)
        own, *_ = own_env.step(action)


@pytest.mark.parametrize("name", ["bqsa-predicted", "bqsa-history", "es-phase-predicted"])
def test_the_robot_asking_every_decision_moves_the_swing_as_the_held_training_world(exports, name):
    """The training world holds each action until its state changes (and a new command until
    it lands); the robot asks the controller every 0.05 s. The controller holds as the world
    held, so the swing moves the same, bit for bit."""
    meta = json.loads((exports[name] / "policy.json").read_text())
    assert meta["observation"]["in_flight"]["hold"] is True
    policy = controller.load(exports[name])
    twin = controller.load(exports[name])  # the trained policy on the held world's states
    world = {**_world(meta), "hold_until_change": True, "episode_seconds": 30}
    held = SwingEnv(**world)
    robot = SwingEnv(**{**world, "observation": "box", "in_flight": "none",
                        "hold_until_change": False})  # fmt: skip
    state, _ = held.reset(seed=2)
    raw, _ = robot.reset(seed=2)
    policy.reset()
    done = False
    while not done:
        state, _, over, truncated, _ = held.step(int(twin._act(np.int64(state))))
        done = over or truncated
    for _ in range(robot.max_steps):
        raw, *_ = robot.step(policy.act(raw))
    assert held.world.steps == robot.world.steps
    assert held.world.read_state() == robot.world.read_state()


def test_a_network_appends_its_commands_to_the_raw_observation(exports):
    meta = json.loads((exports["es-box-history"] / "policy.json").read_text())
    jsonschema.validate(meta, SCHEMA)
    assert meta["observation"]["in_flight"] == {"kind": "history", "commands": 2, "delay_s": 0.1}
    assert meta["observation"]["shape"] == [6]
    policy = controller.load(exports["es-box-history"])
    twin = controller.load(exports["es-box-history"])  # fed the world's own observation
    raw_env = SwingEnv(**{**_world(meta), "observation": "box", "in_flight": "none"})
    own_env = SwingEnv(**_world(meta))
    raw, _ = raw_env.reset(seed=1)
    own, _ = own_env.reset(seed=1)
    policy.reset()
    for _ in range(100):
        action = policy.act(raw)
        assert action == twin.act(own)
        raw, *_ = raw_env.step(action)
        own, *_ = own_env.step(action)
        assert np.array_equal(own[:4], raw) and own[4:].tolist() == list(policy.memory.sent)


def test_reset_forgets_the_commands_and_a_batch_is_refused(exports):
    policy = controller.load(exports["bqsa-predicted"])
    env = SwingEnv(action_delay_s=0.2, episode_seconds=5)
    first = []
    for _ in range(2):
        obs, _ = env.reset(seed=0)
        policy.reset()
        actions = []
        for _ in range(60):
            actions.append(policy.act(obs))
            obs, *_ = env.step(actions[-1])
        first.append(actions)
    assert first[0] == first[1]
    with pytest.raises(controller.ControllerError, match="one"):
        policy.act(np.zeros((3, 4)))


@pytest.mark.parametrize(
    "flight, message",
    [
        ({"kind": "future"}, "kind must be one of"),
        ({"kind": "history", "commands": 99}, "commands must be 0..20"),
        ({"kind": "predicted", "shift": "0.5"}, "shift must be a number"),
    ],
)
def test_bad_in_flight_metadata_is_refused(exports, tmp_path, flight, message):
    meta = json.loads((exports["bqsa-predicted"] / "policy.json").read_text())
    meta["observation"]["in_flight"] = flight
    (tmp_path / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(controller.ControllerError, match=message):
        controller.load(tmp_path)
