"""Memory caps decided before anything is allocated (issue 38).

A setting that makes a learner allocate gigabytes (a replay buffer of 10**9 transitions, a
rollout of n_steps x n_envs too large, a network of 4 x 16384 units, a Q-table of a world with
millions of states) is refused when the learner is built, with the number it would have needed,
instead of after minutes of allocation (SB3's `np.zeros` reserves the buffer lazily and fills
it as the run goes; torch allocates the network at once). The estimates count what SB3 and the
project allocate for each part (`stable_baselines3/common/buffers.py`, `torch_layers.py`):

- replay buffer (DQN): `buffer_size` x (observation x 2 (observations and next observations,
  one with `optimize_memory_usage`) + action + reward, done and timeout as float32);
- rollout buffer (PPO): `n_steps * n_envs` x (the observation and the action as float32, and
  reward, return, episode start, value, log-probability, advantage, float32 each);
- network: the parameters of the MLP layers (`net_arch` from the features to the heads: DQN's
  Q-head, PPO's policy and value heads) x 4 bytes x the copies training keeps (weights, their
  gradients and Adam's two moments; DQN also its target network): 4 for PPO, 5 for DQN;
- Q-table: states x actions x 8 bytes.

Each part is capped at `max_memory_mb` (a learner setting, default DEFAULT_MAX_MB = 4096 MiB,
raised with `--hp max_memory_mb=N`); a refusal is an `InputError` naming the setting, the MiB
it would need and the cap.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from safeio.errors import InputError

DEFAULT_MAX_MB = 4096
MIB = 2**20


def space_size(space: gym.Space) -> tuple[int, int]:
    """(values, bytes per value) of one observation or action as SB3 stores it raw."""
    if isinstance(space, gym.spaces.Discrete):
        return 1, np.dtype(space.dtype).itemsize
    shape = getattr(space, "shape", None) or (1,)
    return math.prod(shape), np.dtype(space.dtype or np.float32).itemsize


def features(space: gym.Space, policy_kwargs: Mapping[str, Any]) -> int:
    """The width of what the MLP layers read: a named extractor's `features_dim` (its default
    64, ValuePropagation's 5 are small), a one-hot of a Discrete state, else the flat box."""
    extractor_kwargs = policy_kwargs.get("features_extractor_kwargs") or {}
    if policy_kwargs.get("features_extractor_class") is not None:
        return int(extractor_kwargs.get("features_dim", 64))
    if isinstance(space, gym.spaces.Discrete):
        return int(space.n)
    return space_size(space)[0]


def mlp_parameters(inputs: int, layers: Sequence[int], outputs: int) -> int:
    sizes = [inputs, *layers, outputs]
    return sum((a + 1) * b for a, b in zip(sizes, sizes[1:], strict=False))


def network_parameters(algo: str, inputs: int, n_actions: int, net_arch: Any) -> int:
    if algo == "dqn":
        layers = [64, 64] if net_arch is None else list(net_arch)
        return mlp_parameters(inputs, layers, n_actions)
    if net_arch is None:
        net_arch = {"pi": [64, 64], "vf": [64, 64]}
    elif not isinstance(net_arch, Mapping):
        net_arch = {"pi": list(net_arch), "vf": list(net_arch)}
    return mlp_parameters(inputs, net_arch.get("pi", []), n_actions) + mlp_parameters(
        inputs, net_arch.get("vf", []), 1
    )


def sb3_needs(algo: str, kwargs: Mapping[str, Any], obs_space, action_space, n_envs: int):
    """{setting: (bytes, what)} for the parts an SB3 learner of these settings allocates."""
    obs_values, obs_bytes = space_size(obs_space)
    act_values, act_bytes = space_size(action_space)
    policy_kwargs = kwargs.get("policy_kwargs") or {}
    n_actions = int(getattr(action_space, "n", act_values))
    params = network_parameters(
        algo, features(obs_space, policy_kwargs), n_actions, policy_kwargs.get("net_arch")
    )
    needs = {
        "policy_kwargs.net_arch": (params * 4 * (5 if algo == "dqn" else 4),
                                   f"a network of {params:,} parameters"),
    }  # fmt: skip
    if algo == "dqn":
        size = int(kwargs.get("buffer_size", 1_000_000))
        copies = 1 if kwargs.get("optimize_memory_usage") else 2
        per = obs_values * obs_bytes * copies + act_values * act_bytes + 12
        needs["buffer_size"] = (size * per, f"a replay buffer of {size:,} transitions")
    else:
        steps = int(kwargs.get("n_steps", 2048)) * n_envs
        per = 4 * (obs_values + act_values) + 24
        needs["n_steps"] = (steps * per, f"a rollout of n_steps * n_envs = {steps:,} steps")
    return needs


def check_caps(needs: Mapping[str, tuple[int, str]], cap_mb: int, where: str) -> None:
    """InputError for the first part over `cap_mb` MiB: its setting, need and the cap."""
    for setting, (nbytes, what) in needs.items():
        if nbytes > cap_mb * MIB:
            raise InputError(
                f"{where} {setting}: {what} needs {math.ceil(nbytes / MIB):,} MiB, over the "
                f"{cap_mb:,} MiB cap (raise it with --hp max_memory_mb=N)"
            )


def check_table(n_states: int, n_actions: int, cap_mb: int) -> None:
    """A Q-table of `n_states` x `n_actions` float64 within `cap_mb` MiB."""
    nbytes = n_states * n_actions * 8
    what = f"a Q-table of {n_states:,} states x {n_actions} actions"
    check_caps({"the world": (nbytes, what)}, cap_mb, "--env")
