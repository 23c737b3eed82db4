"""An SB3 VecEnv that steps every copy of a finite grid world at once, through its model.

`FiniteVecEnv(worlds, obs_kind, count_bonus)` steps all copies with one `FiniteModel.step`
instead of one wrapper stack per copy (why: envs/FINITE.md). It gives what
`DummyVecEnv([Monitor -> CountBonus -> EncodeObservation over world_k])` gives, transition for
transition (tests/test_finite_vec_env.py compares the two):
- Each copy keeps its own world object and resets through it (`world.reset()`), so the starts
  come from the same random streams, seeded as SB3 seeds its copies (`seed + k`).
- The count bonus adds `beta / sqrt(N_k(s'))` with copy k's own visit counts, as one
  `CountBonus` wrapper per copy does; the episode statistics (`info["episode"]`, Monitor's
  `r`, `l`, `t`) count the world's true reward.
- `info` holds what SB3 and the training monitor read: `TimeLimit.truncated`, and at an episode's
  end `terminal_observation` and `episode`. The world's own `cell` and `cost` are left out.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecEnv

from envs.observations import CountBonus, EncodeObservation, encode, observation_space


class FiniteVecEnv(VecEnv):
    """`worlds`: the copies, all of one finite grid world (a `GridWorld`, unwrapped)."""

    def __init__(self, worlds: Sequence[gym.Env], obs_kind: str, count_bonus: float = 0.0):
        first = worlds[0]
        self.worlds = list(worlds)
        self.world = first
        self.obs_kind = obs_kind
        self.beta = float(count_bonus)
        model = first.model
        self.model = model
        self._max_steps = np.array([w.max_episode_steps for w in self.worlds], dtype=np.int64)
        n = len(self.worlds)
        self._counts = np.zeros((n, model.n_states), dtype=np.int64)
        self._copies = np.arange(n)
        self._states = np.zeros(n, dtype=np.int64)
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._returns = np.zeros(n)  # the world's reward, without the bonus (as Monitor's)
        self._start_time = time.time()
        self._actions: np.ndarray | None = None
        super().__init__(n, observation_space(first, obs_kind), first.action_space)

    def _observe(self, states: np.ndarray) -> np.ndarray:
        # A copy: SB3 keeps the observation while the states move on.
        return encode(self.world, states.copy(), self.obs_kind)

    def _reset_copy(self, k: int, seed: int | None = None, options=None) -> dict[str, Any]:
        state, info = self.worlds[k].reset(seed=seed, options=options or None)
        self._states[k], self._elapsed[k], self._returns[k] = state, 0, 0.0
        return info

    def reset(self):
        for k in range(self.num_envs):
            # Seeds and options (set_options) serve this reset only, as in DummyVecEnv.
            self.reset_infos[k] = self._reset_copy(k, self._seeds[k], self._options[k])
        self._reset_seeds()
        self._reset_options()
        return self._observe(self._states)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.int64).reshape(self.num_envs)

    def step_wait(self):
        s, a = self._states, self._actions
        s_next, reward, terminated = self.model.step(s, a)
        self._elapsed += 1
        self._returns += reward
        truncated = ~terminated & (self._elapsed >= self._max_steps)
        if self.beta > 0:
            self._counts[self._copies, s_next] += 1
            reward = reward + self.beta / np.sqrt(self._counts[self._copies, s_next])
        self._states = s_next
        for w, k in zip(self.worlds, s_next.tolist(), strict=True):
            w.s = k  # the world objects follow, for render() and a later reset
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{"TimeLimit.truncated": bool(t)} for t in truncated]
        if dones.any():
            terminal = self._observe(s_next)
            now = round(time.time() - self._start_time, 6)
            for k in np.flatnonzero(dones).tolist():
                info = infos[k]
                info["terminal_observation"] = terminal[k]
                info["episode"] = {
                    "r": round(float(self._returns[k]), 6),
                    "l": int(self._elapsed[k]),
                    "t": now,
                }
                self.reset_infos[k] = self._reset_copy(k)
        return self._observe(self._states), reward.astype(np.float32), dones, infos

    def close(self) -> None:
        for world in self.worlds:
            world.close()

    # --- the VecEnv interface over the world objects ---------------------------------------------
    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.worlds[k], attr_name) for k in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for k in self._get_indices(indices):
            setattr(self.worlds[k], attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list:
        return [
            getattr(self.worlds[k], method_name)(*method_args, **method_kwargs)
            for k in self._get_indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices=None) -> list[bool]:
        # It stands in for these wrappers (SB3's evaluate_policy asks about Monitor).
        stands_in = (Monitor, EncodeObservation) + ((CountBonus,) if self.beta > 0 else ())
        wrapped = any(issubclass(w, wrapper_class) for w in stands_in)
        return [wrapped for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [world.render() for world in self.worlds]
