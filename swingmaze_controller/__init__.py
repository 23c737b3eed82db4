"""Run an exported swingmaze policy on a robot: numpy for tables, onnxruntime for networks.

    import swingmaze_controller
    policy = swingmaze_controller.load("export/policy.json")   # or the export directory
    action = policy.act(observation)                            # an int (or an array for a batch)

It imports neither torch nor Stable-Baselines3 nor gymnasium: `pip install ./swingmaze_controller`
(numpy only), with `[onnx]` for networks (onnxruntime). `evaluate.py RUN_DIR --export DIR` writes:

- `policy.json` (every learner): the format name and version, the world, the observation's
  definition, the action names; for tabular learners also the Q-table and the greedy action per
  state (`kind: "table"`); for networks the name and SHA-256 of the ONNX file (`kind: "onnx"`);
  for the maze planner its `log_p` (`kind: "planner"`: mazes of any size, planner.py). Its JSON
  Schema: `policy.schema.json` beside this file.
- `policy.onnx` (DQN, PPO, evolved nets): input `obs` (float32, shape [batch, obs_size], or
  [batch, C, H, W] for an image observation), output `action` (int64, [batch]); the observation
  preprocessing (one-hot, coordinates or image of a maze state) is inside the graph, so it takes
  the observation exactly as the world gives it.

Observations are what the world's `step` returns: a maze's state index; the swing's Box vector
(angle rad, angular velocity rad/s, actuator positions 0-1); a maze family's image (`mazes:`,
`observation.type: "image"`: float32 [3, rows, cols], or [3, k, k] with the world's `view=k`,
channels wall, goal, agent as `observation.channels` lists them). A policy (table or network)
trained on the swing's discrete or phase states also accepts the raw (angle, angular velocity,
...) vector and discretizes it with the rule stored in the file, the same as `envs/swing/env.py`
(tests check they agree).

`act` takes one observation and returns a Python int, or a batch and returns an int64 array:

- discrete worlds: a state index (a scalar), or a batch of them (shape [batch] or [batch, 1]);
- Box worlds (networks): a vector of exactly `obs_size` values, or a batch [batch, obs_size];
- image worlds (networks): one image of exactly `observation.shape` [C, H, W], or a batch of
  them [batch, C, H, W];
- swing tables: a state index, a raw vector of at least 2 values (angle, angular velocity, then
  any others, ignored), or a batch of raw vectors [batch, >= 2] (or of state indices [batch, 1]).

Each observation is checked first and refused with `ControllerError`: a state index must be a
whole number in 0..n-1 (an integral float such as 2.0 is accepted, since the ONNX input is float
anyway; 2.7 is refused, never rounded or truncated); no value may be NaN or infinite (nor overflow
float32 for a network); booleans, strings, None and other non-numbers are refused, and so is any
other shape (a vector of the wrong length, a 3-D array, ...). An ONNX graph's actions are checked
to be valid action indices.

Loading validates everything and raises `ControllerError` (a `ValueError`) with what is wrong and
where: a missing, malformed, truncated or wrong-version file, a table of the wrong shape, an ONNX
file that does not match its recorded checksum, a file over its size cap (`MAX_POLICY_BYTES`,
`MAX_ONNX_BYTES`, checked before anything is read into memory), JSON nested deeper than
`MAX_JSON_DEPTH` (checked before parsing). Nothing here unpickles.
"""


from __future__ import annotations

from pathlib import Path

from swingmaze_controller.errors import ControllerError
from swingmaze_controller.format import FORMAT, VERSION
from swingmaze_controller.network import OnnxPolicy
from swingmaze_controller.policy import (
    MAX_IMAGE_VALUES,
    MAX_JSON_DEPTH,
    MAX_ONNX_BYTES,
    MAX_ONNX_STATES,
    MAX_POLICY_BYTES,
    ONNX_INPUT,
    ONNX_INSTALL,
    ONNX_METADATA_KEY,
    ONNX_OUTPUT,
    POLICY_FILE,
    SCHEMA_FILE,
    Policy,
    TablePolicy,
    check_header,
    discrete_states,
    json_depth,
    parse_json,
    read_capped,
    state_indices,
)
from swingmaze_controller.swing import discretize, harmonics

__all__ = [
    "FORMAT",
    "MAX_IMAGE_VALUES",
    "MAX_JSON_DEPTH",
    "MAX_ONNX_BYTES",
    "MAX_ONNX_STATES",
    "MAX_POLICY_BYTES",
    "ONNX_INPUT",
    "ONNX_INSTALL",
    "ONNX_METADATA_KEY",
    "ONNX_OUTPUT",
    "POLICY_FILE",
    "SCHEMA_FILE",
    "VERSION",
    "ControllerError",
    "OnnxPolicy",
    "Policy",
    "TablePolicy",
    "check_header",
    "discrete_states",
    "discretize",
    "harmonics",
    "json_depth",
    "load",
    "parse_json",
    "read_capped",
    "state_indices",
]


def load(path: str | Path, delay_s: float | None = None, hold: bool | None = None) -> Policy:
    """The policy in `path`: an export directory, its `policy.json`, or a `policy.onnx`.
    `delay_s`: the robot's command delay, for a policy that keeps its commands (memory.py).
    `hold=False`: a table trained holding each command until its state changed decides at every
    call instead (robust to sensor noise at small swings; envs/ROBOT-TARGETS.md, part D);
    None or True: as trained."""
    policy = _load(Path(path))
    if delay_s is not None:
        policy.tell_delay(delay_s)
    if hold is not None:
        policy.tell_hold(hold)
    return policy


def _load(path: Path) -> Policy:
    if path.is_dir():
        path = path / POLICY_FILE
    if not path.is_file():
        raise ControllerError(f"{path}: no such policy file")
    if path.suffix == ".onnx":
        return OnnxPolicy.from_onnx(path)
    meta = parse_json(read_capped(path, MAX_POLICY_BYTES), path)
    if isinstance(meta, dict) and meta.get("kind") == "planner":  # any size: planner.py
        from swingmaze_controller.planner import PlannerPolicy

        return PlannerPolicy(meta, path)
    check_header(meta, path)
    return (TablePolicy if meta["kind"] == "table" else OnnxPolicy)(meta, path)
