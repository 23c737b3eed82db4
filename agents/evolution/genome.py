"""The network an evolved genome encodes, and its file: `Architecture` (layer sizes, activation,
input encoding), the genome's layout as a flat float64 vector, the same network in torch for
export, and `genome.npz` (never pickle; capped in size). agents/evolution/EVOLUTION.md has the
reasons.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from agents.safe_load import load_npz
from safeio.errors import InputError
from safeio.reading import check_regular

GENOME_FILE = "genome.npz"
BEST_GENOME_FILE = "best_genome.npz"
FORMAT_VERSION = 1
MAX_GENOME_BYTES = 256 * 2**20  # a genome file unpacks to at most this (populations are small)
ACTIVATIONS = ("tanh", "relu")


# --- the network ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Architecture:
    """Layer sizes (inputs, hidden..., outputs), activation and input encoding of an MLP policy.

    `obs_kind` is `discrete` (the input is a state index, one-hot encoded over `sizes[0]`
    states) or `box` (the flattened observation times `obs_scale`).
    """

    sizes: tuple[int, ...]
    activation: str
    obs_kind: str
    obs_scale: tuple[float, ...]

    @property
    def shapes(self) -> list[tuple[int, int]]:
        return [(n_out, n_in) for n_in, n_out in zip(self.sizes[:-1], self.sizes[1:], strict=True)]

    def has_bias(self, layer: int) -> bool:
        """On a one-hot input the first layer's bias is redundant (each state has its own
        weight column), and a shared one couples the states: a bias against one action, learnt
        where it is wrong, makes it hard to pick anywhere. So that layer has none."""
        return layer > 0 or self.obs_kind != "discrete"

    def layer_sizes(self, layer: int) -> int:
        n_out, n_in = self.shapes[layer]
        return n_out * n_in + (n_out if self.has_bias(layer) else 0)

    @property
    def n_params(self) -> int:
        return sum(self.layer_sizes(k) for k in range(len(self.shapes)))

    def unflatten(self, genome: np.ndarray) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """The genome as [(weight (out, in), bias (out,) or None), ...], views into it."""
        layers, i = [], 0
        for k, (n_out, n_in) in enumerate(self.shapes):
            w = genome[i : i + n_out * n_in].reshape(n_out, n_in)
            i += n_out * n_in
            b = None
            if self.has_bias(k):
                b = genome[i : i + n_out]
                i += n_out
            layers.append((w, b))
        return layers

    def init_genome(self, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
        """Weights and biases N(0, scale^2 / fan_in)."""
        parts = []
        for k, (_, n_in) in enumerate(self.shapes):
            parts.append(rng.normal(0.0, scale / math.sqrt(n_in), self.layer_sizes(k)))
        return np.concatenate(parts)

    def inputs(self, obs: Any) -> np.ndarray:
        """A batch (B, n_in) of float64 network inputs for an observation or a batch of them."""
        if self.obs_kind == "discrete":
            states = np.asarray(obs, dtype=np.int64).reshape(-1)
            return np.eye(self.sizes[0], dtype=np.float64)[states]
        x = np.asarray(obs, dtype=np.float64).reshape(-1, self.sizes[0])
        return x * np.asarray(self.obs_scale, dtype=np.float64)

    def forward(self, layers, x: np.ndarray) -> np.ndarray:
        """Output of the network (B, n_actions) for inputs (B, n_in)."""
        for k, (w, b) in enumerate(layers):
            x = x @ w.T if b is None else x @ w.T + b
            if k < len(layers) - 1:
                x = np.tanh(x) if self.activation == "tanh" else np.maximum(x, 0.0)
        return x

    def act(self, layers, obs: Any) -> np.ndarray:
        """Greedy actions (int64, shape (B,)) for an observation or a batch."""
        if self.obs_kind == "discrete":
            # The first layer on a one-hot input is its weight column: the same numbers as the
            # product with the one-hot vector (that adds exact zeros), only sooner.
            states = np.asarray(obs, dtype=np.int64).reshape(-1)
            x = layers[0][0].T[states]  # no bias (has_bias)
            if len(layers) > 1:
                x = np.tanh(x) if self.activation == "tanh" else np.maximum(x, 0.0)
                x = self.forward(layers[1:], x)
            return x.argmax(axis=-1)
        return self.forward(layers, self.inputs(obs)).argmax(axis=-1)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "sizes": np.array(self.sizes, dtype=np.int64),
            "activation": np.array(self.activation),
            "obs_kind": np.array(self.obs_kind),
            "obs_scale": np.array(self.obs_scale, dtype=np.float64),
        }


def architecture_for(
    env: gym.Env, hidden: int | Sequence[int], activation: str, obs_scale: Any
) -> Architecture:
    """The MLP for `env`'s spaces with the (checked: `ESArgs`) `hidden` layer sizes (one int:
    one layer) and `activation`; `obs_scale` is checked against the observation space here
    (InputError if bad)."""
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise InputError(f"--algo es: needs a discrete action space, got {env.action_space}")
    if isinstance(hidden, int):
        hidden = [hidden]
    space = env.observation_space
    if isinstance(space, gym.spaces.Discrete):
        if obs_scale is not None:
            raise InputError("--hp obs_scale: only for Box observations (states are one-hot)")
        n_in, kind, scale = int(space.n), "discrete", ()
    elif isinstance(space, gym.spaces.Box):
        n_in, kind = int(np.prod(space.shape)), "box"
        raw = 1.0 if obs_scale is None else obs_scale
        # A list scales the first dimensions (the rest stay as they are): the swing presets
        # scale angle and rate whatever the mode's number of posture inputs.
        values = list(raw) if isinstance(raw, list | tuple) else [raw] * n_in
        try:
            scale = tuple(float(v) for v in values) + (1.0,) * (n_in - len(values))
        except (TypeError, ValueError):
            raise InputError(f"--hp obs_scale={raw}: expected a number or a list") from None
        if len(values) > n_in or not all(math.isfinite(v) for v in scale):
            raise InputError(
                f"--hp obs_scale={raw}: expected a finite number or at most {n_in} of them "
                "(one per observation dimension)"
            )
    else:
        raise InputError(f"--algo es: needs a Discrete or Box observation space, got {space}")
    sizes = (n_in, *(int(h) for h in hidden), int(env.action_space.n))
    return Architecture(sizes, activation, kind, scale)


def torch_module(arch: Architecture, genome: np.ndarray):
    """The network of `genome` as a `torch.nn.Module`: float32 raw observations in (B, n_obs),
    or state indices (B, 1) for a finite world; int64 actions (B,) out, the argmax of float64
    outputs, so the actions equal the numpy policy's."""
    import torch
    from torch import nn

    class MLPPolicy(nn.Module):
        def __init__(self):
            super().__init__()
            self.discrete = arch.obs_kind == "discrete"
            layers: list[nn.Module] = []
            for k, (w, b) in enumerate(arch.unflatten(np.asarray(genome, dtype=np.float64))):
                # skip_init: no random initialisation, so torch's global generator is untouched
                linear = nn.utils.skip_init(
                    nn.Linear, w.shape[1], w.shape[0], bias=b is not None, dtype=torch.float64
                )
                with torch.no_grad():
                    linear.weight.copy_(torch.from_numpy(w.copy()))
                    if b is not None:
                        linear.bias.copy_(torch.from_numpy(b.copy()))
                layers.append(linear)
                if k < len(arch.sizes) - 2:
                    layers.append(nn.Tanh() if arch.activation == "tanh" else nn.ReLU())
            self.net = nn.Sequential(*layers)
            self.register_buffer("obs_scale", torch.tensor(arch.obs_scale, dtype=torch.float64))
            self.register_buffer("states", torch.arange(arch.sizes[0], dtype=torch.float64))

        def logits(self, obs: torch.Tensor) -> torch.Tensor:
            x = obs.to(torch.float64)
            if self.discrete:
                x = (x.reshape(-1, 1) == self.states).to(torch.float64)  # one-hot
            else:
                x = x.reshape(x.shape[0], -1) * self.obs_scale
            return self.net(x)

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            return self.logits(obs).argmax(dim=-1)

    return MLPPolicy().eval()


GENOME_KEYS = ("genome", "sizes", "activation", "obs_kind", "obs_scale", "version")
# The dtype kinds each array may have: integers (i, u), real numbers (f too), text (U).
GENOME_KINDS = {
    "version": "iu", "sizes": "iu", "generation": "iu", "genome": "iuf", "obs_scale": "iuf",
    "fitness": "iuf", "activation": "U", "obs_kind": "U",
}  # fmt: skip


def read_genome(path: Path, expected: Architecture | None = None, arrays: dict | None = None):
    """(Architecture, genome, {"fitness", "generation"}) from a `genome.npz` (or its `arrays`,
    already loaded); InputError if it is missing, corrupt, or (given `expected`) of another
    architecture."""
    path = Path(path)
    if arrays is None:
        check_regular(path, missing="no genome in this run")
        arrays = load_npz(path, MAX_GENOME_BYTES, "genome")
    missing = [k for k in GENOME_KEYS if k not in arrays]
    if missing:
        raise InputError(f"{path}: corrupt genome (no {missing[0]})")
    for key, kinds in GENOME_KINDS.items():  # (a complex genome would cast with a warning)
        if key in arrays and arrays[key].dtype.kind not in kinds:
            raise InputError(f"{path}: corrupt genome ({key} of dtype {arrays[key].dtype})")
    try:
        version = int(arrays["version"])
        sizes = tuple(int(s) for s in arrays["sizes"].reshape(-1))
        arch = Architecture(
            sizes,
            str(arrays["activation"]),
            str(arrays["obs_kind"]),
            tuple(float(v) for v in arrays["obs_scale"].reshape(-1)),
        )
        genome = np.asarray(arrays["genome"], dtype=np.float64).reshape(-1)
        fitness = float(arrays.get("fitness", math.nan))
        generation = int(arrays.get("generation", 0))
    except (TypeError, ValueError, OverflowError) as exc:  # (int() of an infinity overflows)
        raise InputError(f"{path}: corrupt genome ({exc.__class__.__name__})") from None
    if version != FORMAT_VERSION:
        raise InputError(f"{path}: genome format {version}, expected {FORMAT_VERSION}")
    if (
        len(sizes) < 2
        or min(sizes) < 1
        or arch.activation not in ACTIVATIONS
        or arch.obs_kind not in ("box", "discrete")
        or len(arch.obs_scale) != (sizes[0] if arch.obs_kind == "box" else 0)
    ):
        raise InputError(f"{path}: corrupt genome (bad architecture)")
    if genome.size != arch.n_params:
        raise InputError(
            f"{path}: corrupt genome ({genome.size} weights, the network {list(sizes)} has "
            f"{arch.n_params})"
        )
    if not np.isfinite(genome).all():
        raise InputError(f"{path}: corrupt genome (weights not finite)")
    if expected is not None and arch != expected:
        raise InputError(
            f"{path}: genome of a network {list(sizes)} {arch.activation} ({arch.obs_kind}), "
            f"this run's is {list(expected.sizes)} {expected.activation} ({expected.obs_kind})"
            + (" with other obs_scale" if arch.sizes == expected.sizes else "")
        )
    return arch, genome, {"fitness": fitness, "generation": generation}
