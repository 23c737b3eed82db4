"""The training state a checkpoint carries so `train.py --resume` can continue a run.

A learner's model file (`qtable.npz`, `genome.npz`, `model.zip`) holds, beside the model, one
JSON document: the monitor's counters (`TrainingMonitor.state`) and the learner's own state
(random generators, schedules, counters). It lives in the same file as the model, so one atomic
rename writes both: a kill at any moment leaves a model and the state of the same step.

The document is data read from a run directory: decoded with `json`, size-capped, and every
value checked where it is used (`InputError` naming the file).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from safeio.errors import InputError

NPZ_KEY = "checkpoint"  # the entry of qtable.npz / genome.npz
ZIP_MEMBER = "swingmaze_checkpoint.json"  # the member added to an SB3 model.zip
FORMAT_VERSION = 1
MAX_BYTES = 64 * 2**20  # the monitor's windows and a few generator states: kilobytes
MAX_COUNT = 2**53  # steps and episodes a run may have counted (exact in a float, in TensorBoard)


def to_json_bytes(state: dict[str, Any]) -> bytes:
    return json.dumps({"version": FORMAT_VERSION, **state}).encode()


def to_array(state: dict[str, Any]) -> np.ndarray:
    """The state as an npz entry (uint8 bytes of JSON: `np.load` never unpickles it)."""
    return np.frombuffer(to_json_bytes(state), dtype=np.uint8)


def from_json_bytes(raw: bytes, where: Path | str) -> dict[str, Any]:
    if len(raw) > MAX_BYTES:
        raise InputError(f"{where}: checkpoint state over {MAX_BYTES} bytes")
    try:
        state = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise InputError(f"{where}: corrupt checkpoint state ({exc.__class__.__name__})") from None
    if not isinstance(state, dict) or state.get("version") != FORMAT_VERSION:
        raise InputError(f"{where}: checkpoint state of another format")
    for part in ("monitor", "learner"):
        if not isinstance(state.get(part), dict):
            raise InputError(f"{where}: checkpoint state has no {part} section")
    for key in ("timesteps", "episodes"):  # read before the monitor restores the rest
        value = field(state["monitor"], key, int, where)
        if not 0 <= value <= MAX_COUNT:
            raise InputError(f"{where}: checkpoint's {key} {value} out of range")
    # every episode takes one step at least: more episodes than steps no run could have written
    counter(state["monitor"], "episodes", where, state["monitor"]["timesteps"])
    return state


def from_array(array: np.ndarray | None, where: Path | str) -> dict[str, Any]:
    if array is None:
        raise InputError(f"{where}: holds no training state (saved before --resume existed?)")
    if array.dtype != np.uint8 or array.ndim != 1:
        raise InputError(f"{where}: corrupt checkpoint state")
    return from_json_bytes(array.tobytes(), where)


def generator_state(rng: np.random.Generator) -> dict[str, Any]:
    return rng.bit_generator.state


def restore_generator(rng: np.random.Generator, state: Any, where: Path | str) -> None:
    """Put `rng` back where `generator_state` found it; a state of another kind is an error."""
    kind = type(rng.bit_generator).__name__
    if not isinstance(state, dict) or state.get("bit_generator") != kind:
        raise InputError(f"{where}: checkpoint holds no {kind} generator state")
    try:
        rng.bit_generator.state = state
    except (TypeError, ValueError, KeyError, OverflowError) as exc:
        raise InputError(f"{where}: bad generator state ({exc.__class__.__name__})") from None


def counter(section: dict[str, Any], key: str, where: Path | str, high: int = MAX_COUNT) -> int:
    """`section[key]`, an int from 0 to `high` (what the run could have counted: a learner's
    episodes no more than the monitor's, ...); else an InputError naming the field."""
    value = field(section, key, int, where)
    if not 0 <= value <= high:
        raise InputError(f"{where}: checkpoint field {key} {value} out of range (0 to {high})")
    return value


def finite(section: dict[str, Any], key: str, where: Path | str) -> float:
    """`section[key]`, a finite number (JSON's Infinity and NaN parse, but no run wrote them)."""
    value = float(field(section, key, (int, float), where))
    if not math.isfinite(value):
        raise InputError(f"{where}: checkpoint field {key} is {value}, not a finite number")
    return value


def field(section: dict[str, Any], key: str, kind: type | tuple, where: Path | str) -> Any:
    """`section[key]`, which must be of `kind` (bool never passes for int)."""
    value = section.get(key)
    if not isinstance(value, kind) or (isinstance(value, bool) and kind in (int, float)):
        raise InputError(f"{where}: checkpoint field {key} missing or of the wrong type")
    return value
