"""Bit-identical resume on DummyVecEnv (the swing, `mazes:`, `--hp vec_env=dummy`): each world
copy replays its episode in progress (issue 38; agents/deep/sb3_resume.py keeps the rest).

A world's state (the swing's pymunk bodies, with Chipmunk's cached impulses; a `mazes:` maze and
its cell) is not saved as such: every world is deterministic given the seed or generator state
its last reset started from and the actions taken since. `EpisodeRecorder`, the innermost
wrapper of each copy, keeps those: the reset's seed (SB3 seeds only the first), the world's
generator state just before it, the world's own counter that reset reads (`mazes:` `draws`, the
curriculum's position) and the actions since. On resume each copy is reset from that state and
steps the actions again; the episode must not end before the last one, the observation it ends
on must be the checkpoint's last observation and the world's generator must end where the
checkpoint found it, else the run is refused naming the field. An episode is at most the
world's step limit, a few thousand decisions: a replay takes a fraction of a second.

What the wrappers above count is saved as it is: Monitor's steps (its rewards of the episode are
the replayed ones), CountBonus's visit counts; EncodeObservation counts nothing. A stack of
other wrappers (a VecEnv wrapper SB3 adds, an unknown gym wrapper) is not replayable: its run
resumes as before (`replayable`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from agents import checkpoint
from envs.observations import CountBonus, EncodeObservation
from safeio.errors import InputError

MEMBER = "swingmaze_resume.npz"  # agents/sb3_resume.RESUME_MEMBER (named in errors)
MAX_SEED = 2**32  # SB3's seeds: numpy's range


class EpisodeRecorder(gym.Wrapper):
    """What replays the world's episode in progress (module docstring); transparent."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.reset_seed: int | None = None
        self.reset_rng: dict | None = None  # the world's generator before the reset (seed None)
        self.reset_draws: int | None = None  # `draws` before the reset, where the world has it
        self.actions: list[int] = []

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        world = self.env.unwrapped
        self.reset_seed = None if seed is None else int(seed)
        self.reset_rng = None if seed is not None else checkpoint.generator_state(world.np_random)
        self.reset_draws = getattr(world, "draws", None)
        self.actions = []
        return self.env.reset(seed=seed, options=options)

    def step(self, action):
        self.actions.append(int(action))
        return self.env.step(action)


def stack(env: gym.Env) -> dict[str, Any] | None:
    """The wrappers of one copy as `_wrap` builds them (EncodeObservation? -> CountBonus? ->
    Monitor -> EpisodeRecorder -> world), by role; None for any other stack."""
    found: dict[str, Any] = {}
    for role, kind in (("encode", EncodeObservation), ("bonus", CountBonus)):
        if isinstance(env, kind):
            found[role], env = env, env.env
    if not isinstance(env, Monitor) or not isinstance(env.env, EpisodeRecorder):
        return None
    found["monitor"], found["recorder"] = env, env.env
    if env.env.env is not env.unwrapped:
        return None
    return found


def replayable(vec_env) -> bool:
    return isinstance(vec_env, DummyVecEnv) and all(stack(e) is not None for e in vec_env.envs)


def worlds(vec_env) -> list:
    """The unwrapped world of each copy (FiniteVecEnv keeps them as `worlds`)."""
    if hasattr(vec_env, "worlds"):
        return list(vec_env.worlds)
    return [e.unwrapped for e in vec_env.envs]


# --- capture -----------------------------------------------------------------------------------
def capture(vec_env) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """(JSON, arrays) of every copy's episode in progress, between two steps."""
    stacks = [stack(e) for e in vec_env.envs]
    recorders = [s["recorder"] for s in stacks]
    arrays = {
        "env.action_counts": np.array([len(r.actions) for r in recorders], dtype=np.int64),
        "env.actions": np.array([a for r in recorders for a in r.actions], dtype=np.int64),
    }
    if "bonus" in stacks[0]:
        arrays["env.counts"] = np.stack([s["bonus"].counts for s in stacks])
    state = {
        "reset_seeds": [r.reset_seed for r in recorders],
        "reset_rngs": [r.reset_rng for r in recorders],
        "reset_draws": [r.reset_draws for r in recorders],
        "monitor_steps": [int(s["monitor"].total_steps) for s in stacks],
    }
    return state, arrays


# --- restore -----------------------------------------------------------------------------------
def live_arrays(vec_env, arrays: dict, steps: int, where: Path) -> dict[str, np.ndarray]:
    """The dtype and shape each `env.*` array must have (the actions' length: the counts')."""
    n = vec_env.num_envs
    counts = arrays.get("env.action_counts")
    if not isinstance(counts, np.ndarray) or counts.dtype != np.int64 or counts.shape != (n,):
        raise InputError(f"{where}: member {MEMBER}: env.action_counts is not {n} int64 counts")
    high = steps // n  # each copy takes one step a vector step
    if ((counts < 0) | (counts > high)).any():
        raise InputError(f"{where}: member {MEMBER}: env.action_counts out of range (0 to "
                         f"{high}: the run's steps a copy)")  # fmt: skip
    actions, total = arrays.get("env.actions"), int(counts.sum())
    if (
        not isinstance(actions, np.ndarray)
        or actions.dtype != np.int64
        or actions.shape != (total,)
    ):  # (compared with the array read, not one allocated: the counts are data)
        raise InputError(f"{where}: member {MEMBER}: env.actions is not the {total} int64 "
                         "actions env.action_counts count")  # fmt: skip
    live = {"env.action_counts": counts, "env.actions": actions}
    first = stack(vec_env.envs[0])
    if "bonus" in first:
        live["env.counts"] = np.zeros((n, *first["bonus"].counts.shape), np.int64)
    return live


def check_arrays(vec_env, arrays: dict, steps: int, where: Path) -> None:
    """Ranges of the `env.*` arrays (their dtypes and shapes checked already)."""
    actions = arrays["env.actions"]
    if not ((actions >= 0) & (actions < vec_env.action_space.n)).all():
        raise InputError(f"{where}: member {MEMBER}: env.actions outside the actions")
    if "env.counts" in arrays:
        counts = arrays["env.counts"]
        if (counts < 0).any() or (counts.sum(axis=1) > steps).any():
            raise InputError(f"{where}: member {MEMBER}: env.counts out of range (0 to the "
                             "run's steps)")  # fmt: skip


def restore(vec_env, state: dict, arrays: dict, last_obs: np.ndarray, steps: int,
            where: Path) -> None:  # fmt: skip
    """Replay every copy's episode and put the wrappers' counts back (module docstring)."""
    n = vec_env.num_envs
    fields = {}
    for key in ("reset_seeds", "reset_rngs", "reset_draws", "monitor_steps"):
        fields[key] = checkpoint.field(state, key, list, where)
        if len(fields[key]) != n:
            raise InputError(f"{where}: checkpoint field {key} holds {len(fields[key])} "
                             f"values, {n} copies run")  # fmt: skip
    ends = np.cumsum(arrays["env.action_counts"])
    actions = np.split(arrays["env.actions"], ends[:-1])
    vec_env._reset_seeds()  # SB3 seeds the first reset only: the resumed run's copies were
    vec_env._reset_options()  # seeded when the model was built
    for k, env in enumerate(vec_env.envs):
        found = stack(env)
        recorder, monitor = found["recorder"], found["monitor"]
        seed = fields["reset_seeds"][k]
        if seed is not None and not (isinstance(seed, int) and 0 <= seed < MAX_SEED):
            raise InputError(f"{where}: checkpoint field reset_seeds holds {seed!r}")
        rng = fields["reset_rngs"][k]
        if (rng is None) == (seed is None):  # a seeded reset, or one from the generator
            raise InputError(f"{where}: checkpoint field reset_rngs of copy {k} holds "
                             f"{'no' if rng is None else 'a'} generator state beside "
                             f"{'no' if seed is None else 'a'} seed")  # fmt: skip
        draws = _draws(env.unwrapped, fields["reset_draws"][k], steps, where)
        rewards, obs = replay(env.unwrapped, seed, rng, draws, actions[k].tolist(), where)
        if "encode" in found:
            obs = found["encode"].observation(obs)
        if not np.array_equal(np.asarray(obs), last_obs[k]):
            raise InputError(f"{where}: member {MEMBER}: last_obs of copy {k} is not where its "
                             "replayed episode (env.actions) ends")  # fmt: skip
        recorder.reset_seed, recorder.reset_rng, recorder.reset_draws = seed, rng, draws
        recorder.actions = actions[k].tolist()
        monitor.rewards, monitor.needs_reset = rewards, False
        monitor.total_steps = checkpoint.counter(
            {"monitor_steps": fields["monitor_steps"][k]}, "monitor_steps", where, steps
        )
        if "bonus" in found:
            np.copyto(found["bonus"].counts, arrays["env.counts"][k])


def _draws(world, draws, steps: int, where: Path) -> int | None:
    if not hasattr(world, "draws"):
        if draws is not None:
            raise InputError(f"{where}: checkpoint field reset_draws holds a count this world "
                             "does not keep")  # fmt: skip
        return None
    return checkpoint.counter({"reset_draws": draws}, "reset_draws", where, steps)


def replay(world, seed, rng, draws, actions: list[int], where: Path) -> tuple[list, Any]:
    """Reset `world` as its last reset was and step `actions`: (the rewards, the last
    observation)."""
    if seed is None:
        checkpoint.restore_generator(world.np_random, rng, where)
    if draws is not None:
        world.draws = draws
    obs, _ = world.reset(seed=seed)
    rewards: list = []
    for i, action in enumerate(actions):
        obs, reward, terminated, truncated, _ = world.step(action)
        rewards.append(float(reward))
        if terminated or truncated:
            raise InputError(f"{where}: member {MEMBER}: env.actions end an episode at action "
                             f"{i + 1} of {len(actions)}, before the last")  # fmt: skip
    return rewards, obs
