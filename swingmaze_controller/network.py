"""The controller's ONNX kind: a network exported to ONNX, run by onnxruntime (imported only
here, on first use: the package's `[onnx]` extra)."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from swingmaze_controller.errors import ControllerError
from swingmaze_controller.policy import (
    MAX_ONNX_BYTES,
    MAX_ONNX_STATES,
    ONNX_INPUT,
    ONNX_INSTALL,
    ONNX_METADATA_KEY,
    ONNX_OUTPUT,
    Policy,
    _check_finite,
    _first,
    _numbers,
    _shape_error,
    _short,
    check_header,
    discrete_states,
    parse_json,
    read_capped,
)
from swingmaze_controller.swing import _check_discretization, _check_phase_rule, harmonics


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
