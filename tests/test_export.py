"""Export for the robot controller: for each learner kind the exported controller acts as the
trained policy does on 1000 sampled observations; every policy.json fits the schema; bad files
are refused with a clear error; the controller runs without torch or SB3."""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import onnx
import pytest

import evaluate
import swingmaze_controller as controller
import train
from envs.swing import discrete_state, small_oscillation_omega
from envs.swing.env import _bin
from tests.conftest import ROOT, run_cli, run_here

N_SAMPLES = 1000
SCHEMA = json.loads(controller.SCHEMA_FILE.read_text())

# (name, train.py arguments): one run per learner kind and observation kind.
RUNS = {
    "q-maze": ["--algo", "q", "--env", "maze:regular-5x5", "--episodes", "60"],
    "vi-compound": ["--algo", "vi", "--env", "compound"],
    "q-swing-signs": ["--algo", "q", "--env", "swing:rotational", "--episodes", "3",
                      "--hp", "env.observation=discrete", "env.episode_seconds=5"],
    "bqsa-swing-grid": ["--algo", "bqsa", "--env", "swing:combined", "--episodes", "3",
                        "--hp", "env.observation=discrete", "env.grid=[5,6]",
                        "env.episode_seconds=5"],
    "dqn-maze-onehot": ["--algo", "dqn", "--env", "maze:regular-5x5", "--timesteps", "1500"],
    "ppo-maze-coords": ["--algo", "ppo", "--env", "maze:random-7x7", "--timesteps", "1024",
                        "--hp", "obs=coords"],
    "ppo-maze-image": ["--algo", "ppo", "--env", "maze:regular-5x5", "--timesteps", "1024",
                       "--hp", "obs=image", "image_net=mlp"],
    # The CNN's actions vary only once it has learnt (one agent pixel moves between states):
    # on the 3x3 maze 6,144 steps are enough for two actions (the 5x5 maze took 35k steps).
    # (4 copies of 128 steps and a [64, 64] head on the CNN: the maze preset's 64 linear
    # copies are tuned for the one-hot state.)
    "ppo-maze-cnn": ["--algo", "ppo", "--env", "maze:regular-3x3", "--timesteps", "6144",
                     "--hp", "obs=image", "learning_rate=0.003", "n_envs=4", "n_steps=128",
                     "batch_size=128", "policy_kwargs={net_arch: [64, 64]}"],
    "ppo-swing-box": ["--algo", "ppo", "--env", "swing:parametric", "--timesteps", "1024",
                      "--hp", "env.episode_seconds=10"],
    "es-maze": ["--algo", "es", "--env", "maze:regular-5x5", "--timesteps", "3000"],
    "es-swing": ["--algo", "es", "--env", "swing:combined", "--timesteps", "1000",
                 "--hp", "population=4", "parents=2", "env.episode_seconds=5"],
}  # fmt: skip


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each run trained once and exported in its default format."""
    root = tmp_path_factory.mktemp("export")
    made = {}
    for name, args in RUNS.items():
        run_dir = root / name
        assert train.main([*args, "--eval-every", "100000", "--run-dir", str(run_dir)]) == 0
        assert evaluate.main([str(run_dir), "--export", str(root / f"{name}-export")]) == 0
        made[name] = (run_dir, root / f"{name}-export")
    return made


def sample_observations(env, rng: np.random.Generator) -> np.ndarray:
    """Observations as the world gives them: state indices, or raw swing vectors (for a
    discrete swing table too, so the file's thresholds are exercised)."""
    space = env.observation_space
    world = env.unwrapped
    if hasattr(world, "model"):
        return rng.integers(space.n, size=N_SAMPLES)
    if hasattr(space, "n") or space.shape is None:  # a discrete swing: raw angle, velocity
        obs = np.column_stack(
            [rng.uniform(-math.pi, math.pi, N_SAMPLES), rng.uniform(-4, 4, N_SAMPLES)]
        )
        obs[:20] = 0.0  # the boundaries: zero counts as positive
        obs[20:40, 1] = 0.0
        return obs
    low = np.maximum(space.low, -4.0)
    high = np.minimum(space.high, 4.0)
    obs = rng.uniform(low, high, size=(N_SAMPLES, space.shape[0])).astype(np.float32)
    obs[:10] = 0.0
    return obs


def env_state(env, raw: np.ndarray) -> np.ndarray:
    """The swing env's own discretization of raw (angle, velocity) pairs."""
    world = env.unwrapped
    if world.grid is None:
        return np.array([discrete_state(a, w) for a, w in raw])
    n_angle, n_velocity = world.grid
    half_w = world.grid_angle * small_oscillation_omega()
    return np.array(
        [
            _bin(a, world.grid_angle, n_angle) * n_velocity + _bin(w, half_w, n_velocity)
            for a, w in raw
        ]
    )


@pytest.mark.parametrize("name", list(RUNS))
def test_controller_acts_as_the_trained_policy(runs, name):
    run_dir, export_dir = runs[name]
    _, env, learner = evaluate.load_run(run_dir)
    obs = sample_observations(env, np.random.default_rng(0))
    policy = controller.load(export_dir)
    if isinstance(policy, controller.TablePolicy) and obs.ndim == 2:
        states = env_state(env, obs)
        # The file's thresholds give the env's states (whatever the table's actions are).
        np.testing.assert_array_equal([policy.state(o) for o in obs], states)
        expected = learner.policy()(states)
    else:
        expected = learner.policy()(obs)
    if isinstance(policy, controller.OnnxPolicy):
        got = policy.act(obs if obs.ndim == 2 else obs.astype(np.float32))
    else:
        got = np.array([policy.act(o) for o in obs])
    np.testing.assert_array_equal(np.asarray(got), np.asarray(expected))
    if "discretization" not in policy.observation:  # (there the states are checked above)
        assert len(np.unique(expected)) > 1  # a policy that varies, or the check is weak
    # One observation gives one int, as a control loop wants it.
    assert isinstance(policy.act(obs[0]), int)


@pytest.mark.parametrize("name", list(RUNS))
def test_export_files_are_valid(runs, name):
    _, export_dir = runs[name]
    meta = json.loads((export_dir / "policy.json").read_text())
    jsonschema.validate(meta, SCHEMA)
    if meta["kind"] == "onnx":
        onnx.checker.check_model(onnx.load(export_dir / "policy.onnx"))
        assert meta["onnx"]["opset"] >= 17
        # A bare policy.onnx carries its metadata and loads on its own.
        bare = controller.load(export_dir / "policy.onnx")
        assert bare.actions == meta["actions"]
    else:
        rows = (export_dir / "qtable.csv").read_text().splitlines()
        assert len(rows) == 1 + meta["observation"]["n"]
        header = rows[0].split(",")
        assert header[-1] == "greedy" and f"Q({meta['actions'][0]})" in header
        q = np.array(meta["q_table"])
        assert float(rows[1].split(",")[-1 - len(meta["actions"])]) == q[0, 0]


def test_json_export_holds_the_table_exactly(runs):
    run_dir, export_dir = runs["q-maze"]
    _, env, learner = evaluate.load_run(run_dir)
    meta = json.loads((export_dir / "policy.json").read_text())
    assert np.array_equal(np.array(meta["q_table"]), learner.Q)  # floats round-trip
    assert meta["world"]["states"] == env.unwrapped.model.cells.tolist()
    assert meta["actions"] == ["NORTH", "EAST", "SOUTH", "WEST"]


def test_swing_table_records_its_thresholds(runs):
    meta = json.loads((runs["bqsa-swing-grid"][1] / "policy.json").read_text())
    d = meta["observation"]["discretization"]
    assert d["kind"] == "grid" and d["angle"]["bins"] == 5 and d["angular_velocity"]["bins"] == 6
    assert d["angle"]["half_range"] == pytest.approx(math.radians(30))
    signs = json.loads((runs["q-swing-signs"][1] / "policy.json").read_text())
    assert signs["observation"]["labels"][0] == "positive angle, positive velocity"
    assert signs["actions"] == ["seated", "extended"]


def test_a_table_exports_to_onnx_too(runs, tmp_path):
    run_dir, _ = runs["q-maze"]
    assert evaluate.main([str(run_dir), "--export", str(tmp_path), "--format", "onnx"]) == 0
    _, env, learner = evaluate.load_run(run_dir)
    states = np.arange(env.observation_space.n)
    got = controller.load(tmp_path).act(states.astype(np.float32))
    np.testing.assert_array_equal(got, learner.policy()(states))


# --- bad files ------------------------------------------------------------------------------
def _copy(export_dir: Path, dest: Path) -> Path:
    dest.mkdir()
    for f in export_dir.iterdir():
        (dest / f.name).write_bytes(f.read_bytes())
    return dest


def _edit(path: Path, **changes):
    meta = json.loads(path.read_text())
    meta.update(changes)
    path.write_text(json.dumps(meta))


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda d: (d / "policy.json").write_text((d / "policy.json").read_text()[:200]),
         "not valid JSON"),
        (lambda d: _edit(d / "policy.json", version=2), "format version 2"),
        (lambda d: _edit(d / "policy.json", format="other"), "not a swingmaze-policy file"),
        (lambda d: _edit(d / "policy.json", q_table=[[0.0, 1.0]]), "q_table has shape"),
        (lambda d: _edit(d / "policy.json", greedy_action=[9] * 25), "greedy_action"),
        (lambda d: (d / "policy.json").write_bytes(b"\xff\xfe\x00garbage"), "not a text file"),
        (lambda d: (d / "policy.json").unlink(), "no such policy file"),
    ],
)  # fmt: skip
def test_bad_table_files_are_refused(runs, tmp_path, damage, message):
    export_dir = _copy(runs["q-maze"][1], tmp_path / "copy")
    damage(export_dir)
    with pytest.raises(controller.ControllerError, match=message):
        controller.load(export_dir)


def test_bad_onnx_files_are_refused(runs, tmp_path):
    export_dir = _copy(runs["dqn-maze-onehot"][1], tmp_path / "copy")
    onnx_path = export_dir / "policy.onnx"
    data = onnx_path.read_bytes()
    onnx_path.write_bytes(data[: len(data) // 2])
    with pytest.raises(controller.ControllerError, match="checksum"):
        controller.load(export_dir)
    with pytest.raises(controller.ControllerError, match="onnxruntime cannot load"):
        controller.load(onnx_path)
    # A graph of the right checksum but the wrong observation size.
    onnx_path.write_bytes(data)
    _edit(export_dir / "policy.json", observation={"type": "box", "shape": [3], "quantities": []})
    with pytest.raises(controller.ControllerError, match="takes 1 values"):
        controller.load(export_dir)
    onnx_path.unlink()
    with pytest.raises(controller.ControllerError, match="missing"):
        controller.load(export_dir)
    meta = json.loads((runs["dqn-maze-onehot"][1] / "policy.json").read_text())
    assert meta["sha256"] == hashlib.sha256(data).hexdigest()


def test_export_cli_errors(runs, tmp_path, capsys):
    run_dir, _ = runs["dqn-maze-onehot"]
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for args, message in [
        ([str(run_dir), "--export", str(tmp_path / "o"), "--format", "json"], "is a network"),
        ([str(run_dir), "--export", str(a_file)], "not a directory"),
        ([str(run_dir), "--format", "onnx"], "--format goes with --export"),
    ]:
        here = "json" in args  # in this process (a DQN run's load costs 4 s in a new one)
        result = run_here(evaluate.main, capsys, *args) if here else run_cli("evaluate.py", *args)
        assert result.returncode == 2, result.stderr
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0]
    assert not (tmp_path / "o").exists()


def test_controller_needs_neither_torch_nor_sb3(runs):
    code = (
        "import sys, numpy as np, swingmaze_controller as c\n"
        f"t = c.load({str(runs['q-maze'][1])!r}); t.act(0)\n"
        f"n = c.load({str(runs['ppo-maze-coords'][1])!r}); n.act(np.zeros((3, 1), np.float32))\n"
        "bad = [m for m in ('torch', 'stable_baselines3', 'gymnasium', 'envs', 'agents')"
        " if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
