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

import envs.swing as swing
import swingmaze_controller as controller
from agents.cli import evaluate, train
from agents.runs.training import load_run
from envs.swing import SwingEnv, discrete_state, small_oscillation_omega
from swingmaze_controller.swing import grid_bin
from tests.conftest import HANG_CEILING_S, ROOT, run_cli, run_here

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
    # The tabular swing presets' observation: phase bins x posture (combined: lean and lift).
    "bqsa-swing-phase": ["--algo", "bqsa", "--env", "swing:combined", "--episodes", "3",
                         "--hp", "env.episode_seconds=5", "env.eval_seconds=5"],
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
                      "--hp", "env.episode_seconds=10", "env.eval_seconds=10",
                      "env.observation=box", "env.hold_until_change=false"],
    "es-maze": ["--algo", "es", "--env", "maze:regular-5x5", "--timesteps", "3000"],
    "es-swing": ["--algo", "es", "--env", "swing:combined", "--timesteps", "1000",
                 "--hp", "population=4", "parents=2", "env.episode_seconds=5"],
    # es's seated preset: a network over the phase states (ONNX with the phase discretization).
    "es-swing-phase": ["--algo", "es", "--env", "swing:rotational", "--timesteps", "800",
                       "--hp", "population=4", "parents=2", "rollout_steps=50",
                       "env.episode_seconds=5", "env.eval_seconds=5"],
    # es's standing preset: a linear policy on the phase's harmonics (a Box of 5).
    "es-swing-harmonics": ["--algo", "es", "--env", "swing:parametric", "--timesteps", "800",
                           "--hp", "population=4", "parents=2", "rollout_steps=50",
                           "env.observation=harmonics", "env.episode_seconds=5",
                           "env.eval_seconds=5"],
}  # fmt: skip


def train_and_export(root: Path, runs: dict[str, list[str]]) -> dict[str, tuple[Path, Path]]:
    """Each run of `runs` (name -> train.py arguments) trained once into `root` and exported
    in its default format: name -> (run directory, export directory)."""
    made = {}
    for name, args in runs.items():
        run_dir, export_dir = root / name, root / f"{name}-export"
        cadence = [] if args[1] in ("vi", "pi") else ["--eval-every", "100000"]  # (planners: none)
        assert train.main([*args, *cadence, "--run-dir", str(run_dir)]) == 0
        assert evaluate.main([str(run_dir), "--export", str(export_dir)]) == 0
        made[name] = (run_dir, export_dir)
    return made


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each run trained once and exported in its default format."""
    return train_and_export(tmp_path_factory.mktemp("export"), RUNS)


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
        if world.observation == "phase":  # and the posture entries, 0 to 1, as the Box has them
            posture = rng.uniform(0, 1, (N_SAMPLES, len(world.posture_names)))
            obs = np.column_stack([obs, posture])
        return obs
    low = np.maximum(space.low, -4.0)
    high = np.minimum(space.high, 4.0)
    obs = rng.uniform(low, high, size=(N_SAMPLES, space.shape[0])).astype(np.float32)
    obs[:10] = 0.0
    return obs


def env_state(env, raw: np.ndarray) -> np.ndarray:
    """The swing env's own discretization of raw (angle, velocity) pairs."""
    world = env.unwrapped
    if world.observation == "phase":
        return np.array([phase_of(world, row) for row in raw])
    if world.grid is None:
        return np.array([discrete_state(a, w) for a, w in raw])
    n_angle, n_velocity = world.grid
    half_w = world.grid_angle * small_oscillation_omega()
    return np.array(
        [
            grid_bin(a, world.grid_angle, n_angle) * n_velocity + grid_bin(w, half_w, n_velocity)
            for a, w in raw
        ]
    )


def phase_of(world, row: np.ndarray) -> int:
    """The env's phase state of a raw [angle, rate, *posture] (posture scaled 0 to 1), by its
    own posture rule and centres."""
    values = dict(zip(world.posture_names, row[2:], strict=True))
    lean = values.get("lean", 0.0) * swing.LEAN_RANGE
    lift = values.get("lift", 0.0) * swing.LIFT_STROKE
    posture = world._posture_index(lean, lift)
    offset = row[0] - world.phase_centres[posture]
    phase = swing.phase_state(offset, row[1], small_oscillation_omega(), world.phase_bins)
    return phase * world.action_space.n + posture


@pytest.mark.parametrize("name", list(RUNS))
def test_controller_acts_as_the_trained_policy(runs, name):
    run_dir, export_dir = runs[name]
    _, env, learner = load_run(run_dir)
    obs = sample_observations(env, np.random.default_rng(0))
    policy = controller.load(export_dir)
    if "discretization" in policy.observation and obs.ndim == 2:
        states = env_state(env, obs)
        if isinstance(policy, controller.TablePolicy):
            # The file's rule gives the env's states (whatever the table's actions are).
            np.testing.assert_array_equal([policy.state(o) for o in obs], states)
        expected = learner.policy()(states)
        # The states themselves (a column: a flat array is one raw vector) give the same
        # actions as the raw vectors they come from.
        np.testing.assert_array_equal(policy.act(states.reshape(-1, 1)), expected)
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
    _, env, learner = load_run(run_dir)
    meta = json.loads((export_dir / "policy.json").read_text())
    assert np.array_equal(np.array(meta["q_table"]), learner.Q)  # floats round-trip
    assert meta["world"]["states"] == env.unwrapped.model.cells.tolist()
    assert meta["actions"] == ["NORTH", "EAST", "SOUTH", "WEST"]


def test_swing_table_records_its_thresholds(runs):
    meta = json.loads((runs["bqsa-swing-grid"][1] / "policy.json").read_text())
    d = meta["observation"]["discretization"]
    assert d["kind"] == "grid" and d["angle"]["bins"] == 5 and d["angular_velocity"]["bins"] == 6
    assert d["angle"]["half_range"] == pytest.approx(math.radians(30))
    phase = json.loads((runs["bqsa-swing-phase"][1] / "policy.json").read_text())
    d = phase["observation"]["discretization"]
    assert d["kind"] == "phase" and d["bins"] == 8 and len(d["centres"]) == 4
    assert phase["observation"]["n"] == 32
    signs = json.loads((runs["q-swing-signs"][1] / "policy.json").read_text())
    assert signs["observation"]["labels"][0] == "positive angle, positive velocity"
    assert signs["actions"] == ["seated", "extended"]


def test_a_table_exports_to_onnx_too(runs, tmp_path):
    run_dir, _ = runs["q-maze"]
    assert evaluate.main([str(run_dir), "--export", str(tmp_path), "--format", "onnx"]) == 0
    _, env, learner = load_run(run_dir)
    states = np.arange(env.observation_space.n)
    got = controller.load(tmp_path).act(states.astype(np.float32))
    np.testing.assert_array_equal(got, learner.policy()(states))


def test_a_harmonics_network_takes_the_raw_swing_vector_too(runs, tmp_path):
    # The controller computes the harmonics from what the robot reads (angle, rate, lift), by
    # the rule in policy.json, as the env does from its state: the same inputs, the same actions.
    _, export_dir = runs["es-swing-harmonics"]
    policy = controller.load(export_dir)
    rule = policy.observation["features"]
    box = SwingEnv(mode="parametric", episode_seconds=20.0)
    harmonic = SwingEnv(mode="parametric", observation="harmonics", episode_seconds=20.0)
    raw, features = [box.reset(seed=0)[0]], [harmonic.reset(seed=0)[0]]
    rng = np.random.default_rng(0)
    for _ in range(399):
        action = int(rng.integers(2))
        raw.append(box.step(action)[0])
        features.append(harmonic.step(action)[0])
    raw, features = np.array(raw), np.array(features)
    computed = [controller.harmonics(rule, row.astype(np.float64).tolist()) for row in raw]
    np.testing.assert_allclose(computed, features, atol=1e-5)
    actions = policy.act(features)
    np.testing.assert_array_equal(policy.act(raw), actions)
    assert len(np.unique(actions)) > 1
    assert policy.act(raw[7]) == actions[7]
    with pytest.raises(controller.ControllerError, match="or a raw vector of 3"):
        policy.act(raw[:, :2])
    broken = _copy(export_dir, tmp_path / "copy")
    meta = json.loads((broken / "policy.json").read_text())
    meta["observation"]["features"]["omega"] = -1.0
    (broken / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(controller.ControllerError, match="harmonics features: omega"):
        controller.load(broken)
    meta["observation"]["features"]["omega"] = 2.5
    meta["observation"]["features"]["posture"][0]["index"] = 3  # the raw vector has 3 values
    (broken / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(controller.ControllerError, match="posture index past the raw vector"):
        controller.load(broken)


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
        [sys.executable, "-c", code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=HANG_CEILING_S,
    )
    assert result.returncode == 0, result.stderr


# --- image worlds (mazes:) --------------------------------------------------------------------
# Tiny runs on a new maze per episode: the default value-propagation net (traced with all its
# rounds), the CNN, the CNN on a 5 x 5 view, and DQN's Q-network on value propagation. (A
# learning rate of 1e-5 keeps the CNN near its varied initial policy: at the default one update
# already makes it answer one action everywhere, which would make the comparison weak; so does
# the preset's 11 x 11 frame of 5 to 11-cell mazes, so these runs train on 7 x 7 mazes only.)
MAZES_BASE = ["--env", "mazes:perfect-7x7", "--seed", "0", "--hp", "n_envs=2", "n_steps=128",
              "batch_size=64", "env.min_train_size=7", "env.max_train_size=7"]  # fmt: skip
MAZES_RUNS = {
    "ppo-mazes-vprop": ["--algo", "ppo", "--timesteps", "256", *MAZES_BASE],
    "ppo-mazes-cnn": ["--algo", "ppo", "--timesteps", "256", *MAZES_BASE, "image_net=cnn",
                      "learning_rate=0.00001"],
    "ppo-mazes-view": ["--algo", "ppo", "--timesteps", "256", *MAZES_BASE, "image_net=cnn",
                       "learning_rate=0.00001", "env.view=5"],
    "dqn-mazes-vprop": ["--algo", "dqn", "--env", "mazes:perfect-7x7", "--seed", "0",
                        "--timesteps", "200", "--hp", "learning_starts=50"],
}  # fmt: skip


@pytest.fixture(scope="module")
def image_runs(tmp_path_factory):
    """Each image-world run trained once and exported (ONNX, the default for networks)."""
    return train_and_export(tmp_path_factory.mktemp("export-mazes"), MAZES_RUNS)


def maze_images(env) -> tuple[np.ndarray, np.ndarray]:
    """The first 10 test mazes' start images, and their images at every free cell."""
    world = env.unwrapped
    mazes = world.test_mazes()[:10]
    starts = np.stack([world.observe(m, m.model.starts[0]) for m in mazes])
    every = np.stack([world.observe(m, s) for m in mazes for s in range(len(m.model.cells))])
    return starts, every


@pytest.mark.parametrize("name", list(MAZES_RUNS))
def test_image_controller_acts_as_the_trained_policy(image_runs, name):
    run_dir, export_dir = image_runs[name]
    _, env, learner = load_run(run_dir)
    policy = controller.load(export_dir)
    starts, every = maze_images(env)
    assert every.shape[1:] == env.observation_space.shape
    expected = learner.policy()(starts)  # SB3's deterministic predict on the raw image
    # One image gives one int, as a control loop wants it; a batch gives the same actions.
    got = [policy.act(obs) for obs in starts]
    assert all(type(a) is int for a in got)
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(policy.act(starts), expected)
    expected_every = learner.policy()(every)
    np.testing.assert_array_equal(policy.act(every), expected_every)
    assert len(np.unique(expected_every)) > 1  # a policy that varies, or the check is weak


def test_image_export_files_are_valid(image_runs):
    for name, (_, export_dir) in image_runs.items():
        meta = json.loads((export_dir / "policy.json").read_text())
        jsonschema.validate(meta, SCHEMA)
        side = 5 if "view" in name else 7
        obs = meta["observation"]
        assert obs["type"] == "image" and obs["shape"] == [3, side, side]
        assert obs["channels"] == ["wall", "goal", "agent"]
        assert obs["view"] == (5 if "view" in name else None)
        assert meta["world"]["env"] == "mazes:perfect-7x7" and meta["world"]["family"] == "mazes"
        assert meta["world"]["env_kwargs"].get("view") == (5 if "view" in name else None)
        assert meta["actions"] == ["NORTH", "EAST", "SOUTH", "WEST"]
        graph = onnx.load(export_dir / "policy.onnx")
        onnx.checker.check_model(graph)
        dims = graph.graph.input[0].type.tensor_type.shape.dim
        assert [d.dim_param or d.dim_value for d in dims] == ["batch", 3, side, side]
        bare = controller.load(export_dir / "policy.onnx")  # the embedded metadata
        assert bare.observation == obs


def test_export_traces_every_round_and_restores_the_extractor(image_runs):
    from agents.deep.value_propagation import ValuePropagation
    from agents.export import export

    _, env, learner = load_run(image_runs["ppo-mazes-vprop"][0])
    module = export.policy_module(learner, env)
    parts = [m for m in module.modules() if isinstance(m, ValuePropagation)]
    assert parts
    with export.exhaustive(module):
        assert all(m.exhaustive for m in parts)
    assert not any(m.exhaustive or "exhaustive" in m.__dict__ for m in parts)
    export.onnx_graph(module, env, {})
    assert not any(m.exhaustive for m in parts)  # the learner's own policy: as it was


IMAGE_BAD = [  # the 7 x 7 maze's [3, 7, 7] image
    (np.zeros((7, 7, 3)), r"shape \[7, 7, 3\]: expected an image \[3, 7, 7\]"),
    (np.zeros((3, 7, 6)), "shape"),
    (np.zeros((1, 1, 3, 7, 7)), "shape"),
    (np.zeros(147), "shape"),  # the image flattened: not silently reshaped
    (np.zeros((2, 147)), "shape"),
    (0.0, "shape"),
    ([], "shape"),
    (np.full((3, 7, 7), math.nan), r"nan \(at index \[0, 0, 0\]\) is NaN or infinite"),
    (np.where(np.arange(2 * 147).reshape(2, 3, 7, 7) == 200, math.inf, 0.0),
     r"inf \(at index \[1, 1, 0, 4\]\) is NaN or infinite"),
    (np.full((3, 7, 7), 1e39), "overflows float32"),
    (np.zeros((3, 7, 7), dtype=bool), "booleans"),
    (np.full((3, 7, 7), "0"), "strings"),
    (None, "not real numbers"),
]  # fmt: skip


@pytest.mark.hostile
@pytest.mark.parametrize("observation, message", IMAGE_BAD)
def test_bad_image_observations_are_refused(image_runs, observation, message):
    policy = controller.load(image_runs["ppo-mazes-vprop"][1])
    with pytest.raises(controller.ControllerError, match=message):
        policy.act(observation)


def test_an_empty_image_batch_gives_no_actions(image_runs):
    policy = controller.load(image_runs["ppo-mazes-cnn"][1])
    got = policy.act(np.zeros((0, 3, 7, 7), dtype=np.float32))
    assert got.shape == (0,) and got.dtype == np.int64


@pytest.mark.hostile
@pytest.mark.parametrize(
    "observation, message",
    [
        ({"type": "image", "shape": [3, 7]}, r"observation.shape must be \[channels, rows, cols\]"),
        ({"type": "image", "shape": [3, 0, 7]}, "each >= 1"),
        ({"type": "image", "shape": [3, True, 7]}, "each >= 1"),
        ({"type": "image", "shape": [3, 7.0, 7]}, "each >= 1"),
        ({"type": "image", "shape": "3x7x7"}, "each >= 1"),
        ({"type": "image", "shape": [3, 1024, 1024]}, "over the limit 1048576"),
        ({"type": "image", "shape": [3, 5, 5]}, r"graph takes input of shape \['batch', 3, 7, 7\]"),
        ({"type": "image", "shape": [1, 7, 7]}, "metadata's images need"),
        ({"type": "box", "shape": [147], "quantities": []}, "takes 7 values"),
        ({"type": "picture", "shape": [3, 7, 7]}, "discrete, box or image"),
    ],
)  # fmt: skip
def test_bad_image_metadata_is_refused(image_runs, tmp_path, observation, message):
    export_dir = _copy(image_runs["ppo-mazes-vprop"][1], tmp_path / "copy")
    _edit(export_dir / "policy.json", observation=observation)
    with pytest.raises(controller.ControllerError, match=message):
        controller.load(export_dir)
