"""Observation encodings of grid worlds for neural learners (`--hp obs=onehot|coords|image`).

- `onehot`: the Discrete state index as it is; SB3 one-hot encodes Discrete spaces itself.
- `coords`: the agent's (row, col) scaled to [0, 1], a Box(2).
- `image`: a 3 x rows x cols float image: walls, goals, the agent. It carries the maze itself,
  for a CNN now and for generalizing across mazes later.

`encode(world, states)` turns a batch of state indices into the encoding, so the evaluator can
score a network policy from every start without stepping the env.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from safeio.errors import InputError

ENCODINGS = ("onehot", "coords", "image")


def encode(world, states: np.ndarray, kind: str) -> np.ndarray:
    states = np.asarray(states, dtype=np.int64)
    if kind == "onehot":
        return states
    cells = world.model.cells[states]
    rows, cols = world.grid.shape
    if kind == "coords":
        scale = np.array([max(rows - 1, 1), max(cols - 1, 1)], dtype=np.float32)
        return (cells / scale).astype(np.float32)
    if kind == "image":
        base = _static_channels(world)
        images = np.repeat(base[None], len(states), axis=0)
        images[np.arange(len(states)), 2, cells[:, 0], cells[:, 1]] = 1.0
        return images
    raise InputError(f"--hp obs={kind}: expected one of {', '.join(ENCODINGS)}")


def _static_channels(world) -> np.ndarray:
    rows, cols = world.grid.shape
    base = np.zeros((3, rows, cols), dtype=np.float32)
    base[0] = ~world.grid.free
    for r, c in world.goals:
        base[1, r, c] = 1.0
    return base


def observation_space(world, kind: str) -> spaces.Space:
    rows, cols = world.grid.shape
    if kind == "onehot":
        return world.observation_space
    if kind == "coords":
        return spaces.Box(0.0, 1.0, shape=(2,), dtype=np.float32)
    if kind == "image":
        return spaces.Box(0.0, 1.0, shape=(3, rows, cols), dtype=np.float32)
    raise InputError(f"--hp obs={kind}: expected one of {', '.join(ENCODINGS)}")


class EncodeObservation(gym.ObservationWrapper):
    """Wraps a grid world so its observations come in the chosen encoding."""

    def __init__(self, env: gym.Env, kind: str):
        super().__init__(env)
        self.kind = kind
        self.world = env.unwrapped
        self.observation_space = observation_space(self.world, kind)

    def observation(self, observation):
        encoded = encode(self.world, np.array([observation]), self.kind)[0]
        return int(encoded) if self.kind == "onehot" else encoded


class CountBonus(gym.Wrapper):
    """Count-based exploration bonus: reward + beta / sqrt(N(s')) for the state reached.

    It uses only visit counts of the agent's own experience, never distances to the goal or the
    optimum, so comparisons with other learners stay fair. Training only: evaluation scores the
    world's true reward.
    """

    def __init__(self, env: gym.Env, beta: float):
        super().__init__(env)
        self.beta = float(beta)
        self.counts = np.zeros(env.unwrapped.model.n_states, dtype=np.int64)

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        s = self.env.unwrapped.s
        self.counts[s] += 1
        return obs, reward + self.beta / np.sqrt(self.counts[s]), terminated, truncated, info
