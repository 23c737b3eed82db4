"""The controller's policy files and observations, numpy only: reading a file within its caps
(`read_capped`, `parse_json`, `check_header`), checking observations (`discrete_states`), the
`Policy` base every kind shares and `TablePolicy`, a Q-table's greedy actions. `network.py` has
the ONNX kind, `planner.py` the maze planner's; `swingmaze_controller.load` picks one."""

from __future__ import annotations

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
from swingmaze_controller.swing import _check_discretization, discretize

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

    def tell_hold(self, hold: bool) -> None:
        """``False``: decide at every call, not holding a command as the training world held
        it; ``True``: as trained (refused for a policy trained without the hold)."""
        if not isinstance(hold, bool):
            raise ControllerError(f"{self.where}: hold must be true or false, not {hold!r}")
        trained = self.memory is not None and self.memory.trained_hold
        if hold and not trained:
            raise ControllerError(f"{self.where}: hold: this policy was trained without the hold")
        if trained:
            self.memory.hold = hold
            self.memory.reset()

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
