"""Run an exported swingmaze policy on a robot: numpy for tables, onnxruntime for networks.

    import swingmaze_controller
    policy = swingmaze_controller.load("export/policy.json")   # or the export directory
    action = policy.act(observation)                            # an int (or an array for a batch)

This package imports neither torch nor Stable-Baselines3 nor gymnasium: copy the folder beside
the robot's code. `evaluate.py RUN_DIR --export DIR` writes what it loads:

- `policy.json` (every learner): the format name and version, the world, the observation's
  definition, the action names; for tabular learners also the Q-table and the greedy action per
  state (`kind: "table"`); for networks the name and SHA-256 of the ONNX file (`kind: "onnx"`).
  `policy.schema.json` beside this file is its JSON Schema.
- `policy.onnx` (DQN, PPO, evolved nets): input `obs` (float32, shape [batch, obs_size]), output
  `action` (int64, [batch]); the observation preprocessing (one-hot, coordinates or image of a
  maze state) is inside the graph, so it takes the observation exactly as the world gives it.

Observations are what the world's `step` returns: a maze's state index; the swing's Box vector
(angle rad, angular velocity rad/s, actuator positions 0-1). A table trained on the swing's
discrete states also accepts the raw (angle, angular velocity, ...) vector and discretizes it
with the thresholds stored in the file, the same rule as `envs/swing.py` (tests check they agree).

Loading validates everything and raises `ControllerError` (a `ValueError`) with what is wrong and
where: a missing, malformed, truncated or wrong-version file, a table of the wrong shape, an ONNX
file that does not match its recorded checksum. Nothing here unpickles.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "swingmaze-policy"
VERSION = 1
POLICY_FILE = "policy.json"
SCHEMA_FILE = Path(__file__).with_name("policy.schema.json")
ONNX_INPUT, ONNX_OUTPUT = "obs", "action"
ONNX_METADATA_KEY = "swingmaze"  # the policy.json metadata, embedded in the ONNX file too


class ControllerError(ValueError):
    """A policy file that cannot be used, with what is wrong and where."""


def load(path: str | Path) -> TablePolicy | OnnxPolicy:
    """The policy in `path`: an export directory, its `policy.json`, or a `policy.onnx`."""
    path = Path(path)
    if path.is_dir():
        path = path / POLICY_FILE
    if not path.is_file():
        raise ControllerError(f"{path}: no such policy file")
    if path.suffix == ".onnx":
        return OnnxPolicy.from_onnx(path)
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise ControllerError(f"{path}: not a text file") from None
    except json.JSONDecodeError as exc:
        raise ControllerError(f"{path}: not valid JSON, truncated? ({exc})") from None
    check_header(meta, path)
    if meta["kind"] == "table":
        return TablePolicy(meta, path)
    return OnnxPolicy(meta, path)


def check_header(meta: Any, where: Path) -> None:
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ControllerError(f'{where}: not a {FORMAT} file (no "format": "{FORMAT}")')
    if meta.get("version") != VERSION:
        raise ControllerError(
            f"{where}: format version {meta.get('version')!r}; this controller reads {VERSION}"
        )
    for key, kind in (("kind", str), ("observation", dict), ("actions", list), ("world", dict)):
        if not isinstance(meta.get(key), kind):
            raise ControllerError(f"{where}: missing or malformed {key!r}")
    if meta["kind"] not in ("table", "onnx"):
        raise ControllerError(f"{where}: unknown kind {meta['kind']!r} (table or onnx)")
    obs = meta["observation"]
    if obs.get("type") == "discrete":
        if not isinstance(obs.get("n"), int) or obs["n"] < 1:
            raise ControllerError(f"{where}: observation.n must be a positive integer")
    elif obs.get("type") == "box":
        shape = obs.get("shape")
        if not (isinstance(shape, list) and len(shape) == 1 and isinstance(shape[0], int)):
            raise ControllerError(f"{where}: observation.shape must be [size]")
    else:
        raise ControllerError(f"{where}: observation.type must be discrete or box")
    if not meta["actions"] or not all(isinstance(a, str) for a in meta["actions"]):
        raise ControllerError(f"{where}: actions must be a non-empty list of names")


class Policy:
    """What the robot side calls: `act(observation) -> action`."""

    def __init__(self, meta: dict, where: Path):
        self.meta = meta
        self.where = where
        self.actions: list[str] = meta["actions"]
        self.observation: dict = meta["observation"]

    def act(self, observation):
        raise NotImplementedError

    def action_name(self, action: int) -> str:
        return self.actions[int(action)]


class TablePolicy(Policy):
    """A Q-table's greedy actions; numpy only."""

    def __init__(self, meta: dict, where: Path):
        super().__init__(meta, where)
        n, m = self.observation.get("n"), len(self.actions)
        if self.observation["type"] != "discrete":
            raise ControllerError(f"{where}: a table needs a discrete observation")
        try:
            q = np.array(meta.get("q_table"), dtype=np.float64)
            greedy = np.array(meta.get("greedy_action"), dtype=np.int64)
        except (TypeError, ValueError):
            raise ControllerError(f"{where}: q_table / greedy_action are not numbers") from None
        if q.shape != (n, m):
            raise ControllerError(f"{where}: q_table has shape {q.shape}, expected ({n}, {m})")
        if not np.isfinite(q).all():
            raise ControllerError(f"{where}: q_table holds NaN or infinite values")
        if greedy.shape != (n,) or greedy.min() < 0 or greedy.max() >= m:
            raise ControllerError(f"{where}: greedy_action must hold {n} actions in 0..{m - 1}")
        self.q_table, self.greedy_action = q, greedy
        self.discretization = self.observation.get("discretization")
        if self.discretization is not None:
            _check_discretization(self.discretization, n, where)

    def state(self, observation) -> int:
        """The table's state for an observation: a state index, or a raw vector to discretize."""
        obs = np.asarray(observation)
        if obs.ndim == 0:
            s = int(obs)
        elif self.discretization is not None:
            s = discretize(self.discretization, float(obs[0]), float(obs[1]))
        else:
            raise ControllerError(f"{self.where}: expects a state index, got {observation!r}")
        if not 0 <= s < len(self.greedy_action):
            raise ControllerError(f"state {s} outside 0..{len(self.greedy_action) - 1}")
        return s

    def act(self, observation) -> int:
        return int(self.greedy_action[self.state(observation)])


def _check_discretization(d: Any, n: int, where: Path) -> None:
    kind = d.get("kind") if isinstance(d, dict) else None
    if kind == "signs":
        expected = 4
    elif kind == "grid":
        try:
            sizes = [int(d[q]["bins"]) for q in ("angle", "angular_velocity")]
            halves = [float(d[q]["half_range"]) for q in ("angle", "angular_velocity")]
        except (KeyError, TypeError, ValueError):
            raise ControllerError(
                f"{where}: grid discretization needs bins and half_range"
            ) from None
        if min(sizes) < 1 or min(halves) <= 0:
            raise ControllerError(f"{where}: grid bins must be >= 1 and half_range > 0")
        expected = sizes[0] * sizes[1]
    else:
        raise ControllerError(f"{where}: unknown discretization {kind!r} (signs or grid)")
    if expected != n:
        raise ControllerError(f"{where}: the discretization gives {expected} states, table {n}")


def discretize(d: dict, angle: float, angular_velocity: float) -> int:
    """The swing's discrete state (envs/swing.py: `discrete_state` and the `grid` option)."""
    angle = (angle + math.pi) % (2 * math.pi) - math.pi
    if d["kind"] == "signs":  # 0 (+, +), 1 (+, -), 2 (-, -), 3 (-, +); zero counts as positive
        if angle >= 0.0:
            return 0 if angular_velocity >= 0.0 else 1
        return 2 if angular_velocity < 0.0 else 3
    bins = []
    for quantity, value in (("angle", angle), ("angular_velocity", angular_velocity)):
        half, n = float(d[quantity]["half_range"]), int(d[quantity]["bins"])
        bins.append(min(max(int((value + half) / (2 * half) * n), 0), n - 1))
    return bins[0] * int(d["angular_velocity"]["bins"]) + bins[1]


class OnnxPolicy(Policy):
    """A network exported to ONNX, run by onnxruntime (imported only here)."""

    def __init__(self, meta: dict, where: Path):
        super().__init__(meta, where)
        model = meta.get("model")
        if not isinstance(model, str) or Path(model).name != model:
            raise ControllerError(f"{where}: 'model' must name the ONNX file beside it")
        onnx_path = where.with_name(model)
        if not onnx_path.is_file():
            raise ControllerError(f"{onnx_path}: the ONNX file of {where.name} is missing")
        data = onnx_path.read_bytes()
        if hashlib.sha256(data).hexdigest() != meta.get("sha256"):
            raise ControllerError(f"{onnx_path}: checksum differs from {where.name} (truncated?)")
        self._start(data, onnx_path)

    @classmethod
    def from_onnx(cls, path: Path) -> OnnxPolicy:
        """Load a bare `policy.onnx` with the metadata embedded in it."""
        data = path.read_bytes()
        self = cls.__new__(cls)
        session = _session(data, path)
        raw = session.get_modelmeta().custom_metadata_map.get(ONNX_METADATA_KEY)
        if raw is None:
            raise ControllerError(f"{path}: no {ONNX_METADATA_KEY} metadata (not exported by us?)")
        try:
            meta = json.loads(raw)
        except json.JSONDecodeError:
            raise ControllerError(f"{path}: corrupt embedded metadata") from None
        check_header(meta, path)
        Policy.__init__(self, meta, path)
        self._start(data, path, session)
        return self

    def _start(self, data: bytes, path: Path, session=None) -> None:
        self.session = session if session is not None else _session(data, path)
        inputs = {i.name: i for i in self.session.get_inputs()}
        outputs = {o.name for o in self.session.get_outputs()}
        if ONNX_INPUT not in inputs or ONNX_OUTPUT not in outputs:
            raise ControllerError(f"{path}: needs input {ONNX_INPUT!r} and output {ONNX_OUTPUT!r}")
        self.obs_size = (
            1 if self.observation["type"] == "discrete" else self.observation["shape"][0]
        )
        if inputs[ONNX_INPUT].shape[-1] != self.obs_size:
            raise ControllerError(
                f"{path}: the graph takes {inputs[ONNX_INPUT].shape[-1]} values per "
                f"observation, the metadata says {self.obs_size}"
            )

    def act(self, observation):
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == (0 if self.obs_size == 1 else 1)  # one observation, not a batch
        batch = obs.reshape(-1, self.obs_size)
        actions = self.session.run([ONNX_OUTPUT], {ONNX_INPUT: batch})[0]
        return int(actions[0]) if single else actions


def _session(data: bytes, path: Path):
    import onnxruntime

    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = 1  # a robot's controller loop: one small net, one thread
    try:
        return onnxruntime.InferenceSession(
            data, sess_options=options, providers=["CPUExecutionProvider"]
        )
    except Exception as exc:  # onnxruntime raises its own exception types for any bad graph
        raise ControllerError(f"{path}: onnxruntime cannot load it ({exc})") from None
