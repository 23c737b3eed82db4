"""Bit-identical resume of DQN and PPO (issue 38): what a checkpoint keeps so that a run killed
at any checkpoint and resumed with `train.py --resume` ends with the uninterrupted run's weights,
progress rows and evaluation, with the same seed.

The monitor evaluates inside SB3's step callback, in the middle of an environment step (the
transition not yet stored). The checkpoint that evaluation asks for is written at the next point
where the whole state is in attributes and the weights are still those evaluated: DQN at the
start of its next step (`_sample_action`) or at the end of the rollout (before the update),
PPO once the step's transition is in the rollout buffer. A run stopped by its callback (a budget
of episodes, stop_at_optimal, max_seconds) writes it at once instead, as before (not exact:
such a run is resumed to go on, not to replay). Ctrl-C and SIGTERM stay held from the
evaluation until the checkpoint is written (`SB3Learner.keep_signals_held`), so an interrupt
at any moment leaves the exact checkpoint (or the previous one).

What it keeps beside SB3's weights and optimizer state (the zip's own members):
- JSON (`exact` in the checkpoint's learner section): SB3's counters (episodes, the DQN target
  network's call counter, the exploration rate, the progress, the steps and episodes of the
  rollout being collected, PPO's completed rollouts), the episode-info window, the values
  logged since the last row (SB3 writes them with the next one), the generators of Python's
  `random`, of the action space and of each world copy.
- arrays (RESUME_MEMBER, a compressed npz inside model.zip: one atomic write for all): the
  replay or rollout buffer, the last observation and episode starts, the state of each world
  copy (FiniteVecEnv: cell, steps, return, visit counts; DummyVecEnv: the episode each copy
  replays, agents/deep/sb3_replay.py), torch's and numpy's global generators.

Every world is exact, on either vec env (the swing, `mazes:` and `vec_env=dummy` through the
replay). Every value read back is checked against the live model's
own arrays (names, dtypes, shapes), observation and action ranges, finite numbers and counters
within what the run could have counted; a mismatch is an `InputError` naming the file and field.
"""

from __future__ import annotations

import io
import random
import zipfile
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.type_aliases import RolloutReturn, TrainFreq
from stable_baselines3.common.utils import obs_as_tensor

from agents import checkpoint
from agents.deep import sb3_replay
from agents.deep.finite_vec_env import FiniteVecEnv
from agents.deep.sb3_replay import worlds
from agents.safe_load import key_difference, load_npz_bytes
from safeio.errors import InputError

RESUME_MEMBER = "swingmaze_resume.npz"
MAX_RESUME_BYTES = 1 << 30  # unpacked: the replay buffer's cap (agents/memory.py) and a margin


def count_rows(learner, logger) -> None:
    """Count the rows the logger writes (SB3's CSV writer: one a dump) in the learner's
    `progress_rows`, so a resumed run keeps exactly those its checkpoint had seen
    (agents/runs/resume.py)."""
    if learner.progress_rows is None:  # a new run, or one resumed from an older checkpoint
        learner.progress_rows = getattr(logger, "rows_kept", 0)
    if getattr(logger, "counted_by", None) is learner:
        return
    dump = logger.dump

    def counted(step: int = 0) -> None:
        dump(step)
        learner.progress_rows += 1

    logger.dump, logger.counted_by = counted, learner


class ExactResumeMixin:
    """What BudgetDQN and BudgetPPO add: the hook between steps, the rollout's position and,
    for a resumed run, the point its first `collect_rollouts` continues from. Inert unless the
    learner sets `between_steps` (a run on FiniteVecEnv)."""

    between_steps = None  # set by the learner: writes a checkpoint the monitor asked for
    rollout_steps = 0  # vector steps of the rollout being collected
    rollout_episodes = 0
    rollouts_done = 0  # completed rollouts (PPO's `iteration`)
    iterations_before = 0  # PPO: rollouts of the run before this `learn`
    continue_from: tuple[int, int] | None = None  # (steps, episodes) of a resumed rollout
    # rollouts `learn` may still collect (None: no limit): 1 when a checkpoint at the budget's
    # last step resumes, for SB3 ends that rollout and its update past the budget
    iterations_left: int | None = None

    def last_iteration_done(self) -> bool:
        """Whether the rollouts allowed are spent (then `collect_rollouts` stops the run)."""
        if self.iterations_left is None:
            return False
        self.iterations_left -= 1
        return self.iterations_left < 0

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "between_steps", "iterations_left"]

    def flush(self) -> None:
        if self.between_steps is not None:
            self.between_steps()


class ExactDQNMixin(ExactResumeMixin):
    def collect_rollouts(self, env, callback, train_freq: TrainFreq, replay_buffer, **kwargs):
        if self.last_iteration_done():
            return RolloutReturn(0, 0, False)
        steps, episodes = self.continue_from or (0, 0)
        self.continue_from = None
        self.rollout_steps, self.rollout_episodes = steps, episodes
        if not (steps or episodes):
            return super().collect_rollouts(env, callback, train_freq, replay_buffer, **kwargs)
        # a resumed rollout: only what it had left (none: it ended at the checkpoint)
        left = train_freq.frequency - (steps if train_freq.unit.value == "step" else episodes)
        rollout = RolloutReturn(0, 0, True)
        if left > 0:
            rollout = super().collect_rollouts(
                env, callback, TrainFreq(left, train_freq.unit), replay_buffer, **kwargs
            )
        return RolloutReturn(rollout.episode_timesteps + steps * env.num_envs,
                             rollout.n_episodes + episodes, rollout.continue_training)  # fmt: skip

    def _sample_action(self, *args, **kwargs):
        self.flush()  # between steps: the last step wholly done, none of this one begun
        return super()._sample_action(*args, **kwargs)


class ExactPPOMixin(ExactResumeMixin):
    def collect_rollouts(self, env, callback, rollout_buffer, n_rollout_steps: int) -> bool:
        if self.last_iteration_done():
            return False
        steps, _ = self.continue_from or (0, 0)
        self.continue_from = None
        if steps == n_rollout_steps:  # resumed with the rollout collected: SB3's end of it
            with torch.no_grad():
                values = self.policy.predict_values(obs_as_tensor(self._last_obs, self.device))
            rollout_buffer.compute_returns_and_advantage(values, self._last_episode_starts)
            callback.update_locals(locals())
            callback.on_rollout_end()
            done = True
        else:
            rollout_buffer.keep_once = steps > 0  # a resumed rollout keeps its first `steps`
            done = super().collect_rollouts(env, callback, rollout_buffer, n_rollout_steps - steps)
        if done:
            self.rollouts_done += 1
        return done

    def dump_logs(self, iteration: int = 0) -> None:
        super().dump_logs(iteration + self.iterations_before)  # SB3 counts from this `learn`


class SteppedRolloutBuffer(RolloutBuffer):
    """SB3's RolloutBuffer with the between-steps hook after each `add`; `keep_once` makes the
    next `reset` keep a resumed rollout's first steps."""

    model = None
    keep_once = False

    def reset(self) -> None:
        if self.keep_once:
            self.keep_once = False
            return
        super().reset()

    def add(self, *args, **kwargs) -> None:
        super().add(*args, **kwargs)
        if self.model is not None:
            self.model.rollout_steps = self.buffer_size if self.full else self.pos
            self.model.flush()


# --- what a checkpoint keeps -------------------------------------------------------------------
def buffer_arrays(buffer, filled: int | None = None) -> dict[str, np.ndarray]:
    """The buffer's arrays; of a replay buffer only the `filled` rows (the rest are the zeros
    SB3 allocated, and a 1M-transition buffer is slow to compress)."""
    arrays = {k: v for k, v in vars(buffer).items() if isinstance(v, np.ndarray)}
    if filled is None or isinstance(buffer, RolloutBuffer):
        return arrays
    return {k: v[:filled] for k, v in arrays.items()}


def filled_rows(buffer, pos: int, full: bool) -> int | None:
    return None if isinstance(buffer, RolloutBuffer) else (buffer.buffer_size if full else pos)


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """`np.savez_compressed`'s format at zlib level 1 (a checkpoint is written at every
    evaluation: speed over size)."""
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as archive:
        for name, array in arrays.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asarray(array), allow_pickle=False)
    return out.getvalue()


def capture(model, vec_env, last_obs, episode_starts) -> tuple[dict[str, Any], bytes]:
    """(the JSON state, the npz bytes) of `model` between two steps; `last_obs` and
    `episode_starts` are what the model's next step starts from."""
    buffer = model.replay_buffer if hasattr(model, "replay_buffer") else model.rollout_buffer
    np_state = np.random.get_state()
    filled = filled_rows(buffer, buffer.pos, buffer.full)
    arrays = {f"buffer.{k}": v for k, v in buffer_arrays(buffer, filled).items()}
    arrays.update({
        "last_obs": np.asarray(last_obs),
        "episode_starts": np.asarray(episode_starts),
        "torch_rng": torch.get_rng_state().numpy(),
        "numpy_rng": np_state[1],
    })  # fmt: skip
    replayed = None
    if isinstance(vec_env, FiniteVecEnv):
        arrays.update(finite_arrays(vec_env))
    else:  # DummyVecEnv: each copy's episode to replay (agents/deep/sb3_replay.py)
        replayed, world_arrays = sb3_replay.capture(vec_env)
        arrays.update(world_arrays)
    python_state = random.getstate()
    state = {
        "buffer_pos": int(buffer.pos),
        "buffer_full": bool(buffer.full),
        "rollout_steps": int(model.rollout_steps),
        "rollout_episodes": int(model.rollout_episodes),
        "rollouts_done": int(model.rollouts_done),
        "episode_num": int(model._episode_num),
        "n_calls": int(getattr(model, "_n_calls", 0)),
        "exploration_rate": float(getattr(model, "exploration_rate", 0.0)),
        "progress_remaining": float(model._current_progress_remaining),
        "ep_info": [dict(info) for info in model.ep_info_buffer or ()],
        "ep_success": [bool(x) for x in model.ep_success_buffer or ()],
        "logged": logged_values(model.logger),
        "numpy_rng": [int(np_state[2]), int(np_state[3]), float(np_state[4])],
        "python_rng": [python_state[0], list(python_state[1]), python_state[2]],
        "action_rng": checkpoint.generator_state(model.action_space.np_random),
        "world_rngs": [checkpoint.generator_state(w.np_random) for w in worlds(vec_env)],
    }
    if replayed is not None:
        state["replay"] = replayed
    return state, npz_bytes(arrays)


def finite_arrays(vec_env: FiniteVecEnv) -> dict[str, np.ndarray]:
    return {"env.states": vec_env._states, "env.elapsed": vec_env._elapsed,
            "env.returns": vec_env._returns, "env.counts": vec_env._counts}  # fmt: skip


def logged_values(logger) -> list:
    """[key, value, dtype, excluded] of what was recorded since the last row (dtype: a numpy
    scalar's, so the row shows the same digits)."""
    values = []
    for key, value in logger.name_to_value.items():
        dtype = value.dtype.str if isinstance(value, np.generic) else None
        number = value.item() if isinstance(value, np.generic) else value
        excluded = logger.name_to_excluded.get(key)
        if isinstance(excluded, str):
            excluded = [excluded]
        values.append([key, number, dtype, list(excluded) if excluded else None])
    return values


def restore(model, vec_env, state: Any, raw: bytes, where: Path) -> None:
    """Put `model` and `vec_env` back where `capture` found them; every value checked."""
    if not isinstance(state, dict):
        raise InputError(f"{where}: checkpoint field exact is not a mapping")
    arrays = load_npz_bytes(raw, f"{where}: member {RESUME_MEMBER}", MAX_RESUME_BYTES)
    buffer = model.replay_buffer if hasattr(model, "replay_buffer") else model.rollout_buffer
    size = buffer.buffer_size
    pos = checkpoint.counter(state, "buffer_pos", where, size)
    full = checkpoint.field(state, "buffer_full", bool, where)
    filled = filled_rows(buffer, pos, full)
    live = {f"buffer.{k}": v for k, v in buffer_arrays(buffer, filled).items()}
    live.update({
        "episode_starts": np.zeros(vec_env.num_envs, bool),
        "torch_rng": torch.get_rng_state().numpy(), "numpy_rng": np.random.get_state()[1],
    })  # fmt: skip
    finite = isinstance(vec_env, FiniteVecEnv)
    if finite:
        live.update(finite_arrays(vec_env))
    else:
        live.update(sb3_replay.live_arrays(vec_env, arrays, model.num_timesteps, where))
        replayed = checkpoint.field(state, "replay", dict, where)
    _check_arrays(arrays, live, vec_env, where)
    if finite:
        _check_finite(arrays, vec_env, where)
    else:
        sb3_replay.check_arrays(vec_env, arrays, model.num_timesteps, where)
    steps = checkpoint.counter(state, "rollout_steps", where, model.num_timesteps)
    episodes = checkpoint.counter(state, "rollout_episodes", where, model.num_timesteps)
    rollouts = checkpoint.counter(state, "rollouts_done", where, model.num_timesteps)
    if isinstance(buffer, RolloutBuffer) and (full != (steps == size) or pos != steps):
        raise InputError(f"{where}: checkpoint field rollout_steps {steps} does not match the "
                         f"rollout buffer (position {pos} of {size})")  # fmt: skip
    for name, value in arrays.items():
        if name.startswith("buffer."):
            np.copyto(getattr(buffer, name.removeprefix("buffer."))[: len(value)], value)
        elif name.startswith("env.") and finite:
            np.copyto(getattr(vec_env, "_" + name.removeprefix("env.")), value)
    buffer.pos, buffer.full = pos, full
    if finite:
        for world, cell in zip(vec_env.worlds, vec_env._states.tolist(), strict=True):
            world.s = cell
    else:  # replay each copy's episode (after the buffers: a refusal leaves them unread)
        sb3_replay.restore(vec_env, replayed, arrays, arrays["last_obs"], model.num_timesteps,
                           where)  # fmt: skip
    model._last_obs = arrays["last_obs"].copy()
    model._last_episode_starts = arrays["episode_starts"].copy()
    model._episode_num = checkpoint.counter(state, "episode_num", where, model.num_timesteps)
    if hasattr(model, "_n_calls"):
        model._n_calls = checkpoint.counter(state, "n_calls", where, model.num_timesteps)
        model.exploration_rate = _unit(state, "exploration_rate", where)
    model._current_progress_remaining = _unit(state, "progress_remaining", where)
    model.rollouts_done = model.iterations_before = rollouts
    model.continue_from = (steps, episodes)
    window = model._stats_window_size
    model.ep_info_buffer = deque(_episode_infos(state, where), maxlen=window)
    success = checkpoint.field(state, "ep_success", list, where)
    if not all(isinstance(x, bool) for x in success):
        raise InputError(f"{where}: checkpoint field ep_success holds a non-boolean")
    model.ep_success_buffer = deque(success, maxlen=window)
    model.pending_logged = _logged(state, where)
    _restore_generators(model, vec_env, state, arrays, where)


def _unit(state: dict, key: str, where: Path) -> float:
    value = checkpoint.finite(state, key, where)
    if not 0.0 <= value <= 1.0:
        raise InputError(f"{where}: checkpoint field {key} {value} out of range (0 to 1)")
    return value


def _check_arrays(arrays: dict, live: dict, vec_env, where: Path) -> None:
    obs_space = vec_env.observation_space
    obs_shape = getattr(obs_space, "shape", ()) or ()
    live["last_obs"] = np.zeros((vec_env.num_envs, *obs_shape), dtype=obs_space.dtype)
    problem = key_difference(live, arrays)
    if problem:
        raise InputError(f"{where}: member {RESUME_MEMBER} {problem}")
    for name, want in live.items():
        got = arrays[name]
        if got.dtype != want.dtype or got.shape != want.shape:
            raise InputError(f"{where}: member {RESUME_MEMBER}: {name} is {got.dtype} "
                             f"{got.shape}, this run's is {want.dtype} {want.shape}")  # fmt: skip
        if got.dtype.kind == "f" and not np.isfinite(got).all():
            raise InputError(f"{where}: member {RESUME_MEMBER}: {name} holds NaN or infinity")
    for name in ("buffer.observations", "buffer.next_observations", "last_obs"):
        if name in arrays and not _in_space(arrays[name], obs_space):
            raise InputError(f"{where}: member {RESUME_MEMBER}: {name} outside the observations")
    if "buffer.actions" in arrays:
        actions = arrays["buffer.actions"]
        if not ((actions >= 0) & (actions < vec_env.action_space.n)).all():
            raise InputError(f"{where}: member {RESUME_MEMBER}: buffer.actions outside the actions")


def _check_finite(arrays: dict, vec_env: FiniteVecEnv, where: Path) -> None:
    model = vec_env.model
    states, elapsed = arrays["env.states"], arrays["env.elapsed"]
    if not ((states >= 0) & (states < model.n_states)).all():
        raise InputError(f"{where}: member {RESUME_MEMBER}: env.states outside the world")
    if not ((elapsed >= 0) & (elapsed <= vec_env._max_steps)).all():
        raise InputError(f"{where}: member {RESUME_MEMBER}: env.elapsed past the episode limit")
    if (arrays["env.counts"] < 0).any():
        raise InputError(f"{where}: member {RESUME_MEMBER}: env.counts negative")


def _in_space(values: np.ndarray, space) -> bool:
    if isinstance(space, spaces.Discrete):
        return bool(((values >= 0) & (values < space.n)).all())
    return bool(((values >= space.low) & (values <= space.high)).all())


def _episode_infos(state: dict, where: Path) -> list[dict]:
    infos = checkpoint.field(state, "ep_info", list, where)
    for info in infos:
        if not (isinstance(info, dict) and {"r", "l"} <= set(info)):
            raise InputError(f"{where}: checkpoint field ep_info holds a malformed episode")
        checkpoint.finite(info, "r", where)
        checkpoint.counter(info, "l", where)
    return infos


def _logged(state: dict, where: Path) -> list:
    logged = checkpoint.field(state, "logged", list, where)
    out = []
    for entry in logged:
        try:
            key, value, dtype, excluded = entry
            if not isinstance(key, str) or not isinstance(value, (int, float)):
                raise TypeError
            scalar = np.dtype(dtype).type(value) if dtype is not None else value
            excluded = None if excluded is None else tuple(str(x) for x in excluded)
        except (TypeError, ValueError):
            raise InputError(f"{where}: checkpoint field logged holds a malformed value") from None
        out.append((key, scalar, excluded))
    return out


def restore_logged(logger, logged: list) -> None:
    for key, value, excluded in logged:
        logger.record(key, value, excluded)


def _restore_generators(model, vec_env, state: dict, arrays: dict, where: Path) -> None:
    try:
        torch.set_rng_state(torch.from_numpy(arrays["torch_rng"].copy()))
        pos, has_gauss, cached = checkpoint.field(state, "numpy_rng", list, where)
        np.random.set_state(("MT19937", arrays["numpy_rng"], int(pos), int(has_gauss),
                             float(cached)))  # fmt: skip
        version, internal, gauss = checkpoint.field(state, "python_rng", list, where)
        random.setstate((version, tuple(internal), gauss))
    except (TypeError, ValueError, RuntimeError, OverflowError):
        raise InputError(f"{where}: checkpoint's generator states are corrupt") from None
    checkpoint.restore_generator(model.action_space.np_random, state.get("action_rng"), where)
    rngs = checkpoint.field(state, "world_rngs", list, where)
    copies = worlds(vec_env)
    if len(rngs) != len(copies):
        raise InputError(f"{where}: checkpoint field world_rngs holds {len(rngs)} generators, "
                         f"{len(copies)} copies run")  # fmt: skip
    for k, (world, rng_state) in enumerate(zip(copies, rngs, strict=True)):
        if isinstance(vec_env, FiniteVecEnv):
            checkpoint.restore_generator(world.np_random, rng_state, where)
        elif checkpoint.generator_state(world.np_random) != rng_state:  # replayed: must agree
            raise InputError(f"{where}: checkpoint field world_rngs of copy {k} is not where "
                             "its replayed episode leaves the world's generator")  # fmt: skip
