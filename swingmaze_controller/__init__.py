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

import hashlib
import json
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from swingmaze_controller.errors import ControllerError, _is_int
from swingmaze_controller.format import FORMAT, VERSION
from swingmaze_controller.memory import CommandMemory, SelfStart
from swingmaze_controller.swing import (
    _check_discretization,
    _check_phase_rule,
    _phase_plane,  # noqa: F401 - the package's names, as before the split
    discretize,
    harmonics,
)

POLICY_FILE = "policy.json"
SCHEMA_FILE = Path(__file__).with_name("policy.schema.json")
ONNX_INPUT, ONNX_OUTPUT = "obs", "action"
ONNX_METADATA_KEY = "swingmaze"  # the policy.json metadata, embedded in the ONNX file too
ONNX_INSTALL = "pip install 'swingmaze-controller[onnx]' (or onnxruntime)"

# The largest policy.json the exporter can write is a table of 2^20 states (the maze readers'
# cell limit) x 12 actions (the compound maze with wall following) at ~25 bytes per float:
# ~336 MB measured; a 1000x1000 maze's table (4 actions) measures 104-120 MB. 512 MiB leaves room
# above both and stops a hostile file from filling memory (parsing takes ~7 bytes per byte).
MAX_POLICY_BYTES = 512 * 2**20
# An ONNX file is one protobuf, which cannot exceed 2 GiB; the largest network we export (a one-hot
# DQN/PPO on 2^20 states: a 2^20 x 64 float32 first layer) is ~256 MiB. 1 GiB covers it 4 times.
MAX_ONNX_BYTES = 2**30
# Exports nest 3 or 4 levels (policy > world > states > [row, col]); 32 leaves room for nested
# world options and stays far below the parser's recursion limit (about 1000).
MAX_JSON_DEPTH = 32
# The ONNX input is float32, which holds every whole number only up to 2^24.
MAX_ONNX_STATES = 2**24
# The largest image a world gives is a 255 x 255 maze family's 3 x 255 x 255 (195,075 values);
# 2^20 values (4 MiB of float32 per image) leaves room and bounds what a hostile file asks for.
MAX_IMAGE_VALUES = 2**20


def load(path: str | Path, delay_s: float | None = None) -> Policy:
    """The policy in `path`: an export directory, its `policy.json`, or a `policy.onnx`.
    `delay_s`: the robot's command delay, for a policy that keeps its commands (memory.py)."""
    policy = _load(Path(path))
    if delay_s is not None:
        policy.tell_delay(delay_s)
    return policy


def _load(path: Path) -> Policy:
    path = Path(path)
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


def read_capped(path: Path, cap: int) -> bytes:
    """The bytes of `path`, refused when over `cap`: by its size before reading, and by reading
    at most cap + 1 bytes (a file that grows, or reports no size, cannot slip past)."""
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size > cap:
                raise ControllerError(f"{path}: {size} bytes, over the {cap}-byte limit")
            data = f.read(cap + 1)
    except OSError as exc:
        raise ControllerError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    if len(data) > cap:
        raise ControllerError(f"{path}: over the {cap}-byte limit")
    return data


_STRUCTURE = b'[]{}"'
_OTHER_BYTES = bytes(b for b in range(256) if b not in _STRUCTURE)
_STRINGS = re.compile(rb'"[^"]*"')


def json_depth(data: bytes) -> int:
    """How deep the JSON text `data` nests arrays and objects (brackets inside strings do not
    count): exact for valid JSON, found without parsing it, so without recursion."""
    # Without its escaped backslashes and then its escaped quotes, a JSON text's quotes pair up
    # around its strings; drop all but brackets and quotes, then the strings.
    plain = data.replace(b"\\\\", b"").replace(b'\\"', b"")
    skeleton = _STRINGS.sub(b"", plain.translate(None, delete=_OTHER_BYTES))
    if not skeleton:
        return 0
    codes = np.frombuffer(skeleton, dtype=np.uint8)
    opens = (codes == ord("[")) | (codes == ord("{"))
    closes = (codes == ord("]")) | (codes == ord("}"))
    return max(int((opens.astype(np.int64) - closes).cumsum().max()), 0)


def parse_json(data: bytes, where: Path | str) -> Any:
    """The UTF-8 JSON text `data` parsed, refused when nested deeper than MAX_JSON_DEPTH (checked
    first), not text or not valid JSON."""
    depth = json_depth(data)
    if depth > MAX_JSON_DEPTH:
        raise ControllerError(f"{where}: JSON nested {depth} deep, over the limit {MAX_JSON_DEPTH}")
    try:
        return json.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise ControllerError(f"{where}: not a text file") from None
    except RecursionError:  # (the depth check above should make this unreachable)
        raise ControllerError(f"{where}: JSON nested too deeply") from None
    except ValueError as exc:  # JSONDecodeError, or an integer of over 4300 digits
        raise ControllerError(f"{where}: not valid JSON, truncated? ({exc})") from None


def check_header(meta: Any, where: Path) -> None:
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ControllerError(f'{where}: not a {FORMAT} file (no "format": "{FORMAT}")')
    if not _is_int(meta.get("version")) or meta["version"] != VERSION:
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
        if not _is_int(obs.get("n")) or obs["n"] < 1:
            raise ControllerError(f"{where}: observation.n must be a positive integer")
    elif obs.get("type") == "box":
        shape = obs.get("shape")
        if not (isinstance(shape, list) and len(shape) == 1 and _is_int(shape[0])) or shape[0] < 1:
            raise ControllerError(f"{where}: observation.shape must be [size], size >= 1")
    elif obs.get("type") == "image":
        shape = obs.get("shape")
        sizes = shape if isinstance(shape, list) else []
        if len(sizes) != 3 or not all(_is_int(n) and n >= 1 for n in sizes):
            raise ControllerError(
                f"{where}: observation.shape must be [channels, rows, cols], each >= 1"
            )
        if math.prod(shape) > MAX_IMAGE_VALUES:
            raise ControllerError(
                f"{where}: an image of {math.prod(shape)} values {shape}, over the limit "
                f"{MAX_IMAGE_VALUES}"
            )
    else:
        raise ControllerError(f"{where}: observation.type must be discrete, box or image")
    if not meta["actions"] or not all(isinstance(a, str) for a in meta["actions"]):
        raise ControllerError(f"{where}: actions must be a non-empty list of names")


# --- observations --------------------------------------------------------------------------------
def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _numbers(observation: Any) -> np.ndarray:
    """The observation as an array of real numbers; booleans, strings, None, objects refused."""
    try:
        obs = np.asarray(observation)
    except (TypeError, ValueError) as exc:  # ragged nesting
        raise ControllerError(f"observation {_short(observation)}: not an array ({exc})") from None
    if obs.dtype.kind not in "iuf":
        what = {"b": "booleans", "U": "strings", "S": "bytes", "c": "complex numbers"}
        if obs.dtype == object and _is_int(observation):
            kind = "an integer beyond 64 bits"
        else:
            kind = what.get(obs.dtype.kind, f"{obs.dtype} values")
        raise ControllerError(f"observation {_short(observation)}: {kind}, not real numbers")
    return obs


def _first(obs: np.ndarray, bad: np.ndarray) -> str:
    """The first offending value, and where it is in a batch."""
    index = tuple(int(i) for i in np.argwhere(bad)[0])
    value = obs[index].item()
    return f"{value!r}" if obs.ndim == 0 else f"{value!r} (at index {list(index)})"


def _check_finite(obs: np.ndarray) -> None:
    if obs.dtype.kind == "f":
        bad = ~np.isfinite(obs)
        if bad.any():
            raise ControllerError(f"observation value {_first(obs, bad)} is NaN or infinite")


def state_indices(obs: np.ndarray, n: int) -> np.ndarray:
    """Validated state indices (int64) from an array of numbers: whole numbers in 0..n-1."""
    _check_finite(obs)
    if obs.dtype.kind == "f":
        fractional = obs != np.floor(obs)
        if fractional.any():
            raise ControllerError(f"state {_first(obs, fractional)} is not a whole number")
    outside = (obs < 0) | (obs >= n)
    if outside.any():
        raise ControllerError(f"state {_first(obs, outside)} outside 0..{n - 1}")
    return obs.astype(np.int64)


def _shape_error(obs: np.ndarray, expected: str) -> ControllerError:
    return ControllerError(f"observation of shape {list(obs.shape)}: expected {expected}")


def discrete_states(observation, n: int, d: dict | None) -> tuple[np.ndarray, bool]:
    """The states (int64, one per observation, each in 0..n-1) of a discrete observation and
    whether it was one observation: state indices (one, [batch] or [batch, 1]), or with a
    discretization `d` raw [angle, angular_velocity, ...] vectors (one or [batch, k])."""
    obs = _numbers(observation)
    if obs.ndim == 0:
        return state_indices(obs.reshape(1), n), True
    if obs.ndim == 2 and obs.shape[1] == 1:  # a batch of state indices as a column
        return state_indices(obs[:, 0], n), False
    if d is None:
        if obs.ndim == 1:
            return state_indices(obs, n), False
        raise _shape_error(obs, "a state index or a batch of them ([batch] or [batch, 1])")
    if obs.ndim not in (1, 2) or obs.shape[-1] < 2:
        raise _shape_error(
            obs,
            "a state index, a raw [angle, angular_velocity, ...] vector, or a batch of "
            "those vectors [batch, >= 2]",
        )
    _check_finite(obs)
    rows = obs.reshape(-1, obs.shape[-1]).astype(np.float64)
    needs = 1 + max((p["index"] for p in d.get("posture", ())), default=1)
    if rows.shape[1] < needs:
        raise _shape_error(obs, f"raw vectors of >= {needs} values (angle, rate, posture)")
    states = [discretize(d, float(r[0]), float(r[1]), r.tolist()) for r in rows]
    return np.array(states, dtype=np.int64), obs.ndim == 1


class Policy:
    """What the robot side calls: `act(observation) -> action` (an int, or an array for a
    batch); any observation it cannot act on raises ControllerError."""

    def __init__(self, meta: dict, where: Path):
        self.meta = meta
        self.where = where
        self.actions: list[str] = meta["actions"]
        self.observation: dict = meta["observation"]
        flight = self.observation.get("in_flight")  # the commands it keeps (memory.py)
        self.memory = None if flight is None else CommandMemory(
            flight, len(self.actions), where, ControllerError
        )
        start = self.observation.get("start")  # seed 002's self-start script (memory.py)
        self.start = None if start is None else SelfStart(start, where, ControllerError)

    def tell_delay(self, delay_s: float) -> None:
        """The robot's command delay, in place of the trained one (memory.py)."""
        if self.memory is None:
            raise ControllerError(f"{self.where}: delay_s: this policy keeps no commands in flight")
        self.memory.tell(delay_s, self.meta, self.where)

    def reset(self) -> None:
        """A new episode (the robot seated and lowered): forget the commands sent."""
        if self.memory is not None:
            self.memory.reset()
        if self.start is not None:
            self.start.reset()

    def act(self, observation):
        """The action for an observation (memory.py: once per decision if it keeps commands)."""
        memory = self.memory
        if self.start is not None and self.start.running:  # the self-start, open loop
            action = self.start.next()
            return action if memory is None else memory.remember(action)
        if memory is None:
            return self._act(observation)
        obs = _numbers(observation)
        if isinstance(self, TablePolicy) or getattr(self, "discrete", False):
            return memory.table_act(self, obs)  # a table, or a network over the states
        return memory.remember(self._act(memory.box(self, obs)))

    def _act(self, observation):
        raise NotImplementedError

    def action_name(self, action) -> str:
        """The name of action index `action` (a whole number in 0..len(actions)-1)."""
        index = _numbers(action)
        if index.ndim != 0:
            raise _shape_error(index, "one action index")
        if index.dtype.kind == "f" and not (np.isfinite(index) and index == np.floor(index)):
            raise ControllerError(f"action {index.item()!r} is not a whole number")
        if not 0 <= index < len(self.actions):
            raise ControllerError(f"action {index.item()!r} outside 0..{len(self.actions) - 1}")
        return self.actions[int(index)]


class TablePolicy(Policy):
    """A Q-table's greedy actions; numpy only."""

    def __init__(self, meta: dict, where: Path):
        super().__init__(meta, where)
        n, m = self.observation.get("n"), len(self.actions)
        if self.observation["type"] != "discrete":
            raise ControllerError(f"{where}: a table needs a discrete observation")
        try:
            q = np.array(meta.get("q_table"), dtype=np.float64)
            greedy = np.array(meta.get("greedy_action"))
        except (TypeError, ValueError, OverflowError):
            raise ControllerError(f"{where}: q_table / greedy_action are not numbers") from None
        if q.shape != (n, m):
            raise ControllerError(f"{where}: q_table has shape {q.shape}, expected ({n}, {m})")
        if not np.isfinite(q).all():
            raise ControllerError(f"{where}: q_table holds NaN or infinite values")
        if (
            greedy.shape != (n,)
            or greedy.dtype.kind not in "iu"
            or greedy.min() < 0
            or greedy.max() >= m
        ):
            raise ControllerError(
                f"{where}: greedy_action must hold {n} whole-number actions in 0..{m - 1}"
            )
        greedy, rows = greedy.astype(np.int64), np.arange(n)
        for s in np.flatnonzero(q[rows, greedy] < q.max(axis=1))[:1]:  # an edited table?
            raise ControllerError(f"{where}: greedy_action[{s}] disagrees with q_table[{s}]")
        self.q_table, self.greedy_action = q, greedy
        self.discretization = self.observation.get("discretization")
        if self.discretization is not None:
            codes = 1 if self.memory is None else self.memory.n_codes
            _check_discretization(self.discretization, n // codes, where)

    def states(self, observation) -> tuple[np.ndarray, bool]:
        """The table's states (int64, one per observation) and whether it was one observation."""
        return discrete_states(observation, len(self.greedy_action), self.discretization)

    def state(self, observation):
        """The table's state for an observation (an int), or for a batch (an array): a state
        index, or a raw vector to discretize."""
        states, single = self.states(observation)
        return int(states[0]) if single else states

    def _act(self, observation):
        states, single = self.states(observation)
        return int(self.greedy_action[states[0]]) if single else self.greedy_action[states]


class OnnxPolicy(Policy):
    """A network exported to ONNX, run by onnxruntime (imported only here)."""

    def __init__(self, meta: dict, where: Path):
        super().__init__(meta, where)
        model = meta.get("model")
        if not isinstance(model, str) or not model or Path(model).name != model:
            raise ControllerError(f"{where}: 'model' must name the ONNX file beside it")
        onnx_path = where.with_name(model)
        if not onnx_path.is_file():
            raise ControllerError(f"{onnx_path}: the ONNX file of {where.name} is missing")
        data = read_capped(onnx_path, MAX_ONNX_BYTES)
        if hashlib.sha256(data).hexdigest() != meta.get("sha256"):
            raise ControllerError(f"{onnx_path}: checksum differs from {where.name} (truncated?)")
        self._start(data, onnx_path)

    @classmethod
    def from_onnx(cls, path: Path) -> OnnxPolicy:
        """Load a bare `policy.onnx` with the metadata embedded in it."""
        data = read_capped(path, MAX_ONNX_BYTES)
        self = cls.__new__(cls)
        session = _session(data, path)
        raw = session.get_modelmeta().custom_metadata_map.get(ONNX_METADATA_KEY)
        if raw is None:
            raise ControllerError(f"{path}: no {ONNX_METADATA_KEY} metadata (not exported by us?)")
        meta = parse_json(raw.encode("utf-8", errors="replace"), f"{path}: embedded metadata")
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
        self.discrete = self.observation["type"] == "discrete"
        shape = inputs[ONNX_INPUT].shape
        image = self.observation["type"] == "image"
        self.image = tuple(self.observation["shape"]) if image else None  # [C, H, W]
        if self.image is not None:  # the graph's input must be [batch, C, H, W]
            if len(shape) != 4 or tuple(shape[1:]) != self.image:
                shown = ", ".join(map(str, self.image))
                raise ControllerError(
                    f"{path}: the graph takes input of shape {list(shape)}; the metadata's "
                    f"images need [batch, {shown}]"
                )
            return
        self.obs_size = 1 if self.discrete else self.observation["shape"][0]
        if self.discrete and self.observation["n"] > MAX_ONNX_STATES:
            raise ControllerError(
                f"{path}: {self.observation['n']} states; the float32 input holds state indices "
                f"exactly only up to {MAX_ONNX_STATES}"
            )
        self.discretization = self.observation.get("discretization") if self.discrete else None
        if self.discretization is not None:
            codes = 1 if self.memory is None else self.memory.n_codes
            _check_discretization(self.discretization, self.observation["n"] // codes, path)
        self.features = None if self.discrete else self.observation.get("features")
        if self.features is not None:  # the swing's harmonics: also computed from a raw vector
            if not isinstance(self.features, dict) or self.features.get("kind") != "harmonics":
                raise ControllerError(f"{path}: unknown observation features (harmonics)")
            _check_phase_rule(self.features, path, "harmonics features")
            raw = self.obs_size - 2  # [angle, rate, *posture]
            if raw < 2 or any(p["index"] >= raw for p in self.features["posture"]):
                raise ControllerError(f"{path}: harmonics: posture index past the raw vector")
        if len(shape) != 2 or shape[-1] != self.obs_size:
            raise ControllerError(
                f"{path}: the graph takes {shape[-1] if shape else shape} values per "
                f"observation, the metadata says {self.obs_size}"
            )

    def _batch(self, observation) -> tuple[np.ndarray, bool]:
        """The validated float32 input ([batch, obs_size], or [batch, C, H, W] for an image)
        and whether it was one observation."""
        obs = _numbers(observation)
        if self.image is not None:
            image = self.image
            if obs.shape != image and (obs.ndim != 4 or obs.shape[1:] != image):
                shown = ", ".join(map(str, image))
                raise _shape_error(obs, f"an image [{shown}] or a batch of them [batch, {shown}]")
            return _float32(obs, (-1, *image)), obs.ndim == 3
        if self.discrete:
            states, single = discrete_states(obs, self.observation["n"], self.discretization)
            return states.astype(np.float32).reshape(-1, 1), single
        size = self.obs_size
        raw = size - 2 if self.features is not None else None  # [angle, rate, *posture]
        if obs.ndim in (1, 2) and obs.shape[-1] == raw:
            _check_finite(obs)
            rows = obs.reshape(-1, raw).astype(np.float64).tolist()
            features = [harmonics(self.features, r) for r in rows]
            obs = np.array(features).reshape(*obs.shape[:-1], size)
        if obs.ndim not in (1, 2) or obs.shape[-1] != size:
            also = f", or a raw vector of {raw} (or [batch, {raw}])" if raw else ""
            raise _shape_error(
                obs, f"a vector of {size} values or a batch of them [batch, {size}]{also}"
            )
        return _float32(obs, (-1, size)), obs.ndim == 1

    def _act(self, observation):
        batch, single = self._batch(observation)
        if len(batch) == 0:
            return np.empty(0, dtype=np.int64)
        try:
            actions = np.asarray(self.session.run([ONNX_OUTPUT], {ONNX_INPUT: batch})[0])
        except Exception as exc:  # onnxruntime's own exception types, for a broken graph
            raise ControllerError(f"{self.where}: onnxruntime cannot run it ({exc})") from None
        if (
            actions.shape != (len(batch),)
            or actions.dtype.kind not in "iu"
            or actions.min() < 0
            or actions.max() >= len(self.actions)
        ):
            raise ControllerError(
                f"{self.where}: the graph returned {_short(actions)}, not {len(batch)} actions "
                f"in 0..{len(self.actions) - 1}"
            )
        actions = actions.astype(np.int64)
        return int(actions[0]) if single else actions


def _float32(obs: np.ndarray, shape: tuple) -> np.ndarray:
    """Finite numbers `obs` as the float32 batch of `shape`; NaN, inf and overflow refused."""
    _check_finite(obs)
    with np.errstate(over="ignore"):  # (an overflow is reported below)
        batch = obs.reshape(shape).astype(np.float32)
    overflow = ~np.isfinite(batch).reshape(obs.shape)
    if overflow.any():
        raise ControllerError(f"observation value {_first(obs, overflow)} overflows float32")
    return batch


def _session(data: bytes, path: Path):
    try:
        import onnxruntime
    except ImportError:  # the package's `[onnx]` extra; a table needs nothing but numpy
        raise ControllerError(f"{path}: an ONNX policy needs onnxruntime: {ONNX_INSTALL}") from None
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = 1  # a robot's controller loop: one small net, one thread
    try:
        return onnxruntime.InferenceSession(
            data, sess_options=options, providers=["CPUExecutionProvider"]
        )
    except Exception as exc:  # onnxruntime raises its own exception types for any bad graph
        raise ControllerError(f"{path}: onnxruntime cannot load it ({exc})") from None
