"""The robot-side controller against hostile input: every observation it cannot act on (out of
range, fractional, NaN/inf, booleans, strings, wrong shapes) is a ControllerError; batches give
arrays equal to acting on each element; policy.json and ONNX files over their size caps, and
JSON nested too deeply, are refused before they are read or parsed. The truth is independent of
the controller: the greedy actions as written in policy.json, the swing env's own binning."""

from __future__ import annotations

import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import onnx
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import swingmaze_controller as controller
from agents.cli import evaluate
from agents.export.export import dump_json
from agents.runs.training import load_run
from envs.compound import ACTION_NAMES
from envs.grid import MAX_CELLS
from envs.swing import discrete_state, small_oscillation_omega
from swingmaze_controller.swing import grid_bin
from tests.test_export import train_and_export

pytestmark = pytest.mark.hostile  # counted by benchmarks/hostile.py

# Tiny runs, one per kind of policy file and observation (a few seconds in all).
RUNS = {
    "maze-table": ["--algo", "q", "--env", "maze:regular-5x5", "--episodes", "60"],
    "swing-signs": ["--algo", "q", "--env", "swing:rotational", "--episodes", "1",
                    "--hp", "env.observation=discrete", "env.episode_seconds=1"],
    "swing-grid": ["--algo", "bqsa", "--env", "swing:combined", "--episodes", "1",
                   "--hp", "env.observation=discrete", "env.grid=[5,6]",
                   "env.episode_seconds=1"],
    "maze-onnx": ["--algo", "dqn", "--env", "maze:regular-5x5", "--timesteps", "200",
                  "--hp", "learning_starts=50"],
    "swing-box-onnx": ["--algo", "ppo", "--env", "swing:parametric", "--timesteps", "64",
                       "--hp", "env.episode_seconds=1", "env.eval_seconds=1", "n_steps=64",
                       "batch_size=64", "env.observation=box", "env.hold_until_change=false"],
}  # fmt: skip
HYPOTHESIS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@pytest.fixture(scope="module")
def exports(tmp_path_factory):
    """name -> (run directory, export directory)."""
    return train_and_export(tmp_path_factory.mktemp("hostile"), RUNS)


@pytest.fixture(scope="module")
def policies(exports):
    return {name: controller.load(export_dir) for name, (_, export_dir) in exports.items()}


def written_greedy(exports, name) -> np.ndarray:
    """The greedy actions as policy.json holds them, read without the controller."""
    return np.array(json.loads((exports[name][1] / "policy.json").read_text())["greedy_action"])


# --- hostile observations -----------------------------------------------------------------------
N_MAZE = 17  # maze:regular-5x5's free cells
DISCRETE_BAD = [
    (-1, "outside"),
    (N_MAZE, "outside"),
    (10**6, "outside"),
    (np.int64(-5), "outside"),
    (2**70, "beyond 64 bits"),
    (2.7, "not a whole number"),
    (-0.5, "not a whole number"),
    (np.float32(16.5), "not a whole number"),
    (1e300, "outside"),
    (math.nan, "NaN or infinite"),
    (math.inf, "NaN or infinite"),
    (-math.inf, "NaN or infinite"),
    (True, "booleans"),
    (False, "booleans"),
    (np.bool_(True), "booleans"),
    ("3", "strings"),
    (b"3", "bytes"),
    (None, "not real numbers"),
    ({}, "not real numbers"),
    (1 + 0j, "complex"),
    (np.datetime64("2024-01-01"), "not real numbers"),
    ([[[0]]], "shape"),
    (np.zeros((2, 2)), "shape"),
    (np.zeros((1, 1, 1)), "shape"),
    ([[0], [1, 2]], "not an array"),
    ([0, 2.5, 1], r"2\.5 \(at index \[1\]\)"),
    ([0, N_MAZE], "outside"),
    (np.array([[0.0], [math.nan]]), "NaN or infinite"),
    ([True, False], "booleans"),
    (["0", "1"], "strings"),
]
SWING_TABLE_BAD = [
    ([math.nan, 0.0], "NaN or infinite"),
    ([0.0, math.inf], "NaN or infinite"),
    ([-math.inf, 0.0], "NaN or infinite"),
    ([0.1, 0.2, math.nan], "NaN or infinite"),  # a NaN actuator reading too
    ([0.1], "shape"),
    ([], "shape"),
    ([[[0.1, 0.2]]], "shape"),
    ([[0.1, 0.2], [math.nan, 0.0]], r"NaN or infinite"),
    (np.zeros((3, 0)), "shape"),
    (30, "outside"),
    (-1, "outside"),
    (2.7, "not a whole number"),
    (math.nan, "NaN or infinite"),
    (True, "booleans"),
    ([True, False], "booleans"),
    (["0.1", "0.2"], "strings"),
    (None, "not real numbers"),
]
BOX_BAD = [  # the parametric swing: angle, angular velocity, lift (3 values)
    ([0.0, 0.0], "shape"),
    ([0.0, 0.0, 0.0, 0.0], "shape"),
    (0.5, "shape"),
    (np.zeros((2, 2)), "shape"),
    (np.zeros((1, 2, 3)), "shape"),
    (np.zeros(6), "shape"),  # two observations flattened: not silently a batch
    ([math.nan, 0.0, 0.0], "NaN or infinite"),
    ([0.0, math.inf, 0.0], "NaN or infinite"),
    ([[0.0, 0.0, 0.0], [0.0, 0.0, -math.inf]], "NaN or infinite"),
    ([1e39, 0.0, 0.0], "overflows float32"),
    ([True, False, True], "booleans"),
    (["a", "b", "c"], "strings"),
    (None, "not real numbers"),
]
CASES = (
    [("maze-table", obs, m) for obs, m in DISCRETE_BAD]
    + [("maze-onnx", obs, m) for obs, m in DISCRETE_BAD]
    + [("swing-grid", obs, m) for obs, m in SWING_TABLE_BAD]
    + [("swing-signs", obs, m.replace("outside", "outside 0..3")) for obs, m in SWING_TABLE_BAD
       if not (isinstance(obs, int) and obs == 30)]
    + [("swing-box-onnx", obs, m) for obs, m in BOX_BAD]
)  # fmt: skip


@pytest.mark.parametrize(
    "name, observation, message", CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)]
)
def test_hostile_observations_are_refused(policies, name, observation, message):
    with pytest.raises(controller.ControllerError, match=message):
        policies[name].act(observation)


def test_a_fractional_state_is_never_truncated(policies, exports):
    """act(2.7) does not act on state 2; an integral float (2.0) is state 2."""
    for name in ("maze-table", "maze-onnx"):
        policy = policies[name]
        for bad in (2.7, 2.0000001, np.float64(1.5), np.array([2.999])):
            with pytest.raises(controller.ControllerError, match="whole number"):
                policy.act(bad)
        assert policy.act(2.0) == policy.act(2) == policy.act(np.float32(2.0))
    greedy = written_greedy(exports, "maze-table")
    assert policies["maze-table"].act(2.0) == greedy[2]


def test_swing_tables_map_no_nan_to_a_state(policies):
    for name in ("swing-signs", "swing-grid"):
        with pytest.raises(controller.ControllerError, match="NaN or infinite"):
            policies[name].state([math.nan, math.nan])
        with pytest.raises(controller.ControllerError, match="NaN or infinite"):
            controller.discretize(policies[name].discretization, 0.0, math.nan)


def test_action_names_are_checked(policies):
    policy = policies["maze-table"]
    assert policy.action_name(np.int64(1)) == "EAST" == policy.action_name(1.0)
    for bad, message in ((-1, "outside"), (4, "outside"), (1.5, "whole number"),
                         (True, "booleans"), ([0, 1], "one action index")):  # fmt: skip
        with pytest.raises(controller.ControllerError, match=message):
            policy.action_name(bad)


# --- batches ------------------------------------------------------------------------------------
def assert_batch_is_elementwise(policy, batch) -> np.ndarray:
    got = policy.act(batch)
    singles = [policy.act(o) for o in np.asarray(batch)]
    assert all(type(a) is int for a in singles)  # one observation: a Python int
    assert isinstance(got, np.ndarray) and got.dtype == np.int64 and got.shape == (len(singles),)
    np.testing.assert_array_equal(got, singles)
    return got


def test_batches_of_state_indices(policies, exports, tmp_path):
    states = np.arange(N_MAZE)
    greedy = written_greedy(exports, "maze-table")
    table = policies["maze-table"]
    # A 1-D batch raised before; the truth is the file's greedy action per state.
    np.testing.assert_array_equal(assert_batch_is_elementwise(table, states), greedy)
    np.testing.assert_array_equal(table.act(states.reshape(-1, 1)), greedy)
    np.testing.assert_array_equal(table.act(states.tolist()), greedy)
    np.testing.assert_array_equal(table.act(states.astype(np.float32)), greedy)
    np.testing.assert_array_equal(table.act(states.astype(np.uint8)), greedy)
    # The same table exported as an ONNX lookup acts the same, single or batched.
    run_dir = exports["maze-table"][0]
    assert evaluate.main([str(run_dir), "--export", str(tmp_path), "--format", "onnx"]) == 0
    lookup = controller.load(tmp_path)
    np.testing.assert_array_equal(assert_batch_is_elementwise(lookup, states), greedy)
    # The DQN's graph against the trained network.
    _, _, learner = load_run(exports["maze-onnx"][0])
    network = policies["maze-onnx"]
    np.testing.assert_array_equal(
        assert_batch_is_elementwise(network, states), learner.policy()(states)
    )
    np.testing.assert_array_equal(network.act(states.reshape(-1, 1)), learner.policy()(states))
    for policy in (table, lookup, network):  # an empty batch is an empty array
        empty = policy.act(np.array([], dtype=np.int64))
        assert isinstance(empty, np.ndarray) and empty.shape == (0,)


def env_state(grid_policy: bool, raw: np.ndarray, env) -> np.ndarray:
    """The swing env's discretization (its own grid and bounds, envs/swing/observing.py; the
    rules are swingmaze_controller/swing.py's, one copy): what the export's rule must give."""
    world = env.unwrapped
    if not grid_policy:
        return np.array([discrete_state(a, w) for a, w in raw[:, :2]])
    n_angle, n_velocity = world.grid
    half_w = world.grid_angle * small_oscillation_omega()
    return np.array(
        [grid_bin(a, world.grid_angle, n_angle) * n_velocity + grid_bin(w, half_w, n_velocity)
         for a, w in raw[:, :2]]
    )  # fmt: skip


@pytest.mark.parametrize("name", ["swing-signs", "swing-grid"])
def test_batches_of_raw_swing_vectors(policies, exports, name):
    policy = policies[name]
    _, env, _ = load_run(exports[name][0])
    rng = np.random.default_rng(1)
    raw = np.column_stack(
        [rng.uniform(-math.pi, math.pi, 300), rng.uniform(-6, 6, 300), rng.uniform(0, 1, (300, 2))]
    )
    raw[:10, :2] = 0.0
    states = env_state(name == "swing-grid", raw, env)
    # Vectors with actuator values after (angle, velocity), and the bare pair.
    for batch in (raw, raw[:, :2], raw.astype(np.float32).astype(np.float64)):
        expected_states = env_state(name == "swing-grid", batch, env)
        np.testing.assert_array_equal(policy.state(batch), expected_states)
        np.testing.assert_array_equal(
            assert_batch_is_elementwise(policy, batch), policy.greedy_action[expected_states]
        )
    np.testing.assert_array_equal([policy.state(o) for o in raw], states)
    # A batch of state indices as a column.
    column = np.arange(policy.observation["n"]).reshape(-1, 1)
    np.testing.assert_array_equal(policy.act(column), written_greedy(exports, name))


def test_huge_finite_swing_values_land_in_the_edge_bins(policies):
    """Clipped like `grid_bin`, not an OverflowError; angle 0 is bin 2 of 5."""
    grid = policies["swing-grid"]
    assert grid.state([0.0, 1e308]) == 2 * 6 + 5
    assert grid.state([0.0, -sys.float_info.max]) == 2 * 6 + 0
    assert grid.state([sys.float_info.max, 0.0]) in range(30)  # any angle wraps into a bin
    assert policies["swing-signs"].state([0.0, 1e308]) == 0


def test_batches_of_box_vectors(policies, exports):
    policy = policies["swing-box-onnx"]
    _, env, learner = load_run(exports["swing-box-onnx"][0])
    rng = np.random.default_rng(2)
    low, high = np.maximum(env.observation_space.low, -4), np.minimum(env.observation_space.high, 4)
    batch = rng.uniform(low, high, size=(200, 3)).astype(np.float32)
    np.testing.assert_array_equal(
        assert_batch_is_elementwise(policy, batch), learner.policy()(batch)
    )
    np.testing.assert_array_equal(policy.act(batch.astype(np.float64).tolist()), policy.act(batch))
    assert policy.act(np.zeros((0, 3))).shape == (0,)


@HYPOTHESIS
@given(
    st.one_of(
        st.integers(-(2**63), 2**63 - 1),
        st.floats(allow_nan=True, allow_infinity=True),
        st.floats(-1, N_MAZE + 1),
        st.integers(-2, N_MAZE + 2),
    )
)
def test_any_scalar_is_its_state_or_refused(policies, exports, value):
    """The only outcomes for a number: the greedy action of that whole state, or an error."""
    greedy = written_greedy(exports, "maze-table")
    valid = math.isfinite(value) and value == int(value) and 0 <= value < N_MAZE
    for name in ("maze-table", "maze-onnx"):
        if valid:
            action = policies[name].act(value)
            assert type(action) is int and 0 <= action < 4
            if name == "maze-table":
                assert action == greedy[int(value)]
        else:
            with pytest.raises(controller.ControllerError):
                policies[name].act(value)


# --- broken graphs ------------------------------------------------------------------------------
def test_a_graph_returning_invalid_actions_is_refused(exports, tmp_path):
    """A graph that returns its input as the action (17 states, 4 actions)."""
    from onnx import TensorProto, helper

    meta = json.loads((exports["maze-onnx"][1] / "policy.json").read_text())
    graph = helper.make_graph(
        [
            helper.make_node("Constant", [], ["shape"], value=helper.make_tensor(
                "shape", TensorProto.INT64, [1], [-1])),
            helper.make_node("Reshape", ["obs", "shape"], ["flat"]),
            helper.make_node("Cast", ["flat"], ["action"], to=TensorProto.INT64),
        ],
        "echo",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", 1])],
        [helper.make_tensor_value_info("action", TensorProto.INT64, ["batch"])],
    )  # fmt: skip
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    entry = model.metadata_props.add()
    entry.key, entry.value = controller.ONNX_METADATA_KEY, json.dumps(meta)
    path = tmp_path / "policy.onnx"
    path.write_bytes(model.SerializeToString())
    policy = controller.load(path)
    assert policy.act(3) == 3
    with pytest.raises(controller.ControllerError, match="not 2 actions in 0..3"):
        policy.act([1, 5])


# --- files: size and nesting caps ---------------------------------------------------------------
def _copy(export_dir: Path, dest: Path) -> Path:
    shutil.copytree(export_dir, dest)
    return dest


def test_legitimate_exports_load_within_the_caps(exports):
    for _, export_dir in exports.values():
        data = (export_dir / "policy.json").read_bytes()
        assert controller.json_depth(data) <= 4 < controller.MAX_JSON_DEPTH
        assert len(data) < controller.MAX_POLICY_BYTES
        controller.load(export_dir)


def test_the_policy_cap_covers_the_largest_export():
    """The largest table the exporter writes: MAX_CELLS states x 12 compound actions, each Q
    value at its longest repr; measured on 1024 states, scaled up (the layout is extra)."""
    n = 1024
    q = -np.random.default_rng(0).uniform(1, 9.9, size=(n, len(ACTION_NAMES))) * 1e-5
    meta = {"states": [[1023, 1023]] * n, "q_table": q.tolist(), "greedy_action": [11] * n}
    per_state = len(dump_json(meta).encode())
    assert len(repr(float(q[0, 0]))) >= 22
    layout = (2 * 1024 + 1) * (3 * 1024 + 1)  # a compound drawing of 1024x1024 cells
    largest = per_state * MAX_CELLS // n + layout
    assert 300e6 < largest < controller.MAX_POLICY_BYTES


def test_a_nesting_bomb_is_refused(exports, tmp_path):
    bomb = tmp_path / "policy.json"
    bomb.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(controller.ControllerError, match="nested 100000 deep"):
        controller.load(bomb)
    objects = tmp_path / "objects.json"
    objects.write_text('{"a": ' * 100_000 + "1" + "}" * 100_000)
    with pytest.raises(controller.ControllerError, match="nested 100000 deep"):
        controller.load(objects)
    # Inside a real export (policy > world > env_kwargs > x): at the cap loads, one more is refused.
    export_dir = _copy(exports["maze-table"][1], tmp_path / "copy")
    meta = json.loads((export_dir / "policy.json").read_text())
    for depth in (controller.MAX_JSON_DEPTH - 3, controller.MAX_JSON_DEPTH - 2):
        meta["world"]["env_kwargs"]["x"] = json.loads("[" * depth + "]" * depth)
        (export_dir / "policy.json").write_text(json.dumps(meta))
        if 3 + depth > controller.MAX_JSON_DEPTH:
            with pytest.raises(
                controller.ControllerError, match="nested 33 deep, over the limit 32"
            ):
                controller.load(export_dir)
        else:
            controller.load(export_dir)
    # Brackets, escaped quotes and backslashes inside strings are not nesting.
    meta["world"]["env_kwargs"]["x"] = ['\\"[[[[' * 50, "\\", '"{{{{' * 50, "\\\\[" * 50]
    (export_dir / "policy.json").write_text(json.dumps(meta))
    assert controller.load(export_dir).act(0) == written_greedy(exports, "maze-table")[0]


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=False) | st.text('[]{}"\\a\n'),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text('[]{}"\\a'), inner, max_size=3)
    ),
    max_leaves=30,
)


def reference_depth(value) -> int:
    if isinstance(value, list):
        return 1 + max((reference_depth(v) for v in value), default=0)
    if isinstance(value, dict):
        return 1 + max((reference_depth(v) for v in value.values()), default=0)
    return 0


@HYPOTHESIS
@given(JSON_VALUES, st.booleans())
def test_json_depth_is_the_nesting_depth(value, ascii_only):
    text = json.dumps(value, ensure_ascii=ascii_only, indent=1 if ascii_only else None)
    assert controller.json_depth(text.encode()) == reference_depth(value)


def test_oversized_files_are_refused_before_reading(exports, tmp_path):
    big = tmp_path / "policy.json"
    with big.open("wb") as f:  # sparse: reading it would take 512 MiB
        f.truncate(controller.MAX_POLICY_BYTES + 1)
    with pytest.raises(controller.ControllerError, match="over the 536870912-byte limit"):
        controller.load(big)
    export_dir = _copy(exports["maze-onnx"][1], tmp_path / "copy")
    with (export_dir / "policy.onnx").open("r+b") as f:
        f.truncate(controller.MAX_ONNX_BYTES + 1)
    for path in (export_dir, export_dir / "policy.onnx"):
        with pytest.raises(controller.ControllerError, match="over the 1073741824-byte limit"):
            controller.load(path)


def test_a_file_larger_than_its_size_says_is_refused(monkeypatch):
    """/proc files report size 0: the read itself stops at the cap."""
    status = Path("/proc/self/status")
    if not status.is_file():
        pytest.skip("no /proc")
    monkeypatch.setattr(controller, "MAX_POLICY_BYTES", 10)
    with pytest.raises(controller.ControllerError, match="over the 10-byte limit"):
        controller.load(status)


def test_hostile_json_values_are_refused(exports, tmp_path):
    export_dir = _copy(exports["maze-table"][1], tmp_path / "copy")
    path = export_dir / "policy.json"
    original = json.loads(path.read_text())
    for change, message in [
        ({"version": True}, "format version True"),
        ({"observation": {**original["observation"], "n": True}}, "positive integer"),
        ({"greedy_action": [1.5] * N_MAZE}, "whole-number actions"),
        ({"greedy_action": [True] * N_MAZE}, "whole-number actions"),
    ]:
        path.write_text(json.dumps({**original, **change}))
        with pytest.raises(controller.ControllerError, match=message):
            controller.load(export_dir)
    path.write_text('{"format": "swingmaze-policy", "version": 1' + ', "n": ' + "9" * 5000 + "}")
    with pytest.raises(controller.ControllerError, match="not valid JSON"):
        controller.load(export_dir)


def test_embedded_onnx_metadata_nesting_bomb_is_refused(exports, tmp_path):
    model = onnx.load(exports["maze-onnx"][1] / "policy.onnx")
    for entry in model.metadata_props:
        if entry.key == controller.ONNX_METADATA_KEY:
            entry.value = "[" * 100_000 + "]" * 100_000
    path = tmp_path / "policy.onnx"
    path.write_bytes(model.SerializeToString())
    with pytest.raises(controller.ControllerError, match="nested 100000 deep"):
        controller.load(path)


def test_hostile_onnx_metadata_is_refused(exports, tmp_path):
    export_dir = _copy(exports["maze-onnx"][1], tmp_path / "copy")
    path = export_dir / "policy.json"
    original = json.loads(path.read_text())
    for observation, message in [
        ({"type": "discrete", "n": 2**24 + 1}, "exactly only up to 16777216"),
        ({"type": "box", "shape": [0], "quantities": []}, r"size >= 1"),
        ({"type": "box", "shape": [True], "quantities": []}, r"must be \[size\]"),
        # An image's metadata on a graph of state indices ([batch, 1]).
        ({"type": "image", "shape": [3, 5, 5]}, r"graph takes input of shape \['batch', 1\]"),
    ]:
        path.write_text(json.dumps({**original, "observation": observation}))
        with pytest.raises(controller.ControllerError, match=message):
            controller.load(export_dir)
