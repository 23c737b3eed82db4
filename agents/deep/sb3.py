"""Stable-Baselines3 DQN and PPO as learners of the common protocol.

The adapter builds the (vectorized) training env with the chosen observation encoding and
exploration aids, hands SB3 our logger so its `train/*` tags land in the same event file, and
reports episodes and steps to the `TrainingMonitor` through an SB3 callback, which evaluates
the deterministic policy with the world's own evaluator every `eval_every` steps.

Settings (`agents.deep.sb3_args.SB3Args`): the adapter's own plus any constructor argument of the
SB3 class (`learning_rate`, `buffer_size`, `n_steps`, `policy_kwargs`, ...), checked against its
signature.
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable, Mapping
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.vec_env import DummyVecEnv

import envs
from agents import checkpoint, memory
from agents.args import setting
from agents.base import Budget, Learner
from agents.deep.finite_vec_env import FiniteVecEnv
from agents.deep.networks import GridCNN, IndexActorCriticPolicy, IndexDQNPolicy, OneHotLinear
from agents.deep.sb3_args import EntropyArgs, SB3Args
from agents.deep.sb3_replay import EpisodeRecorder, replayable
from agents.deep.sb3_resume import (
    RESUME_MEMBER,
    ExactDQNMixin,
    ExactPPOMixin,
    SteppedRolloutBuffer,
    capture,
    count_rows,
    restore,
    restore_logged,
)
from agents.deep.value_propagation import ValuePropagation, ValuePropagationPolicy
from agents.monitor import TrainingMonitor
from agents.safe_load import OPTIMIZER_MEMBER, load_sb3_optimizer, load_sb3_weights
from agents.schedules import EntropySchedule, schedule_from
from envs.evaluation import finite_world
from envs.grid_world import GridWorld
from envs.observations import CountBonus, EncodeObservation, encode
from safeio import atomic
from safeio.errors import InputError
from safeio.reading import check_regular
from safeio.validate import Rule

MODEL_FILE = "model.zip"
BEST_MODEL_FILE = "best_model.zip"


def _optimizers_without_dynamo() -> None:
    """torch wraps `Optimizer.add_param_group`, `state_dict`, `zero_grad`, ... in
    `torch._compile._disable_dynamo`, which imports `torch._dynamo` (1.4 s, a third of
    `evaluate.py RUN`'s start) on the first call, only to mark them as not to be compiled. We
    never `torch.compile`, so each is marked with itself: the same call, no import. (A private
    torch attribute: should it change, this does nothing and dynamo is imported as before.)"""
    for attribute in vars(torch.optim.Optimizer).values():
        wrapped = getattr(attribute, "__wrapped__", None)
        if callable(wrapped) and getattr(wrapped, "__dynamo_disable", None) is None:
            wrapped.__dynamo_disable = wrapped


_optimizers_without_dynamo()


OPTIMIZERS = {"adam": torch.optim.Adam, "sgd": torch.optim.SGD}


@dataclass(frozen=True)
class DQNArgs(SB3Args):
    """DQN's settings; beside SB3Args the Q-network's optimizer and, for the one-hot table
    (`obs=onehot`, `policy_kwargs.net_arch=[]`), its starting values (agents/deep/DQN.md)."""

    sb3_class: ClassVar[type[BaseAlgorithm]] = DQN
    # SB3's Adam, or plain SGD: on the mean loss of a batch of B, learning rate B * a moves a
    # sampled Q-value the share a of the way to its target (a table's update, error-sized)
    optimizer: str = setting("adam", Rule("str", choices=tuple(OPTIMIZERS)))
    # every Q(s, a) at the start: the weights 0, the output biases q_init and not trained;
    # null: SB3's random initialization
    q_init: float | None = setting(None, Rule("number", optional=True))

    def check(self) -> None:
        super().check()
        kwargs = self.sb3_kwargs.get("policy_kwargs") or {}
        if self.optimizer == "sgd" and kwargs.get("optimizer_kwargs"):
            raise InputError(
                "--hp policy_kwargs.optimizer_kwargs: Adam's; optimizer=sgd takes none"
            )
        if self.q_init is not None and (self.obs != "onehot" or kwargs.get("net_arch") != []):
            raise InputError(
                f"--hp q_init={self.q_init}: sets the one-hot table's values; needs obs=onehot "
                "and policy_kwargs={net_arch: []}"
            )


@dataclass(frozen=True)
class PPOArgs(EntropyArgs):
    sb3_class: ClassVar[type[BaseAlgorithm]] = PPO


class BudgetProgress:
    """SB3's progress (1 -> 0, what its schedules read: DQN's epsilon, PPO's clip range) as the
    share of *our* budget left, episodes or steps, whichever is nearer its end.

    SB3 counts progress in steps of `total_timesteps`. An episode budget has no step total:
    `learn` passes SB3 10**12 steps and MonitorCallback stops the run, so by SB3's own count
    epsilon would stay at `exploration_initial_eps` for the whole run (measured on the mazes:
    DQN preset before this: a random walk throughout). `budget_left` is set by `learn`."""

    budget_left: Callable[[], float] | None = None

    def _update_current_progress_remaining(self, num_timesteps: int, total_timesteps: int):
        if self.budget_left is None:
            super()._update_current_progress_remaining(num_timesteps, total_timesteps)
        else:
            self._current_progress_remaining = self.budget_left()

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "budget_left"]  # a closure over the monitor


class BudgetDQN(ExactDQNMixin, BudgetProgress, DQN):
    """SB3's DQN, its progress read from our budget (`BudgetProgress`), checkpointed between
    steps (agents/deep/sb3_resume.py)."""


class BudgetPPO(ExactPPOMixin, BudgetProgress, EntropySchedule, PPO):
    """SB3's PPO, its progress read from our budget (`BudgetProgress`), checkpointed between
    steps (agents/deep/sb3_resume.py)."""


class MonitorCallback(BaseCallback):
    """Feeds SB3's episodes and step count to the TrainingMonitor; stops when it says so."""

    def __init__(self, monitor: TrainingMonitor):
        super().__init__()
        self.monitor = monitor

    def _on_step(self) -> bool:
        model = self.model
        model.rollout_steps += 1  # (PPO's rollout buffer sets its own count after `add`)
        model.rollout_episodes += int(np.sum(self.locals["dones"]))
        for info in self.locals["infos"]:
            if "episode" in info:
                self.monitor.record_episode(info["episode"]["r"], info["episode"]["l"])
        monitor = self.monitor
        monitor.at_step(self.num_timesteps)
        # SB3 stops by itself at total_timesteps, after its last update; returning False there
        # would make PPO drop the final rollout's update. Only stop early on our own reasons.
        episodes = monitor.budget.episodes
        return not (monitor.stop or (episodes is not None and monitor.episodes >= episodes))

    def _on_rollout_end(self) -> None:
        self.model.flush()  # DQN: the rollout's steps done, its update to come


class SB3Learner(Learner):
    sb3_class: ClassVar[type[BaseAlgorithm]]
    index_policy: ClassVar[type[BasePolicy]]  # MlpPolicy on a state index (see `_policy`)
    # The policy over ValuePropagation's features (`image_net=vprop`); None: SB3's own.
    vprop_policy: ClassVar[type[BasePolicy] | None] = None
    args_class = SB3Args
    args: SB3Args
    resumed_at = 0  # the step a resumed run continues from (0: `learn` starts afresh)
    checkpoint_file = MODEL_FILE

    def __init__(self, env: gym.Env, hyperparams: Mapping[str, Any], seed: int):
        super().__init__(env, hyperparams, seed)
        args = self.args
        torch.set_num_threads(args.torch_threads)
        self.world = finite_world(env)
        self.obs_kind = args.obs if self.world is not None else None
        if self.world is None and args.count_bonus > 0:
            raise InputError("--hp count_bonus: needs a world with discrete states")
        self.vec_env = self._vectorize(env, args.n_envs)
        # checkpoints that resume bit for bit: a FiniteVecEnv's whole state is in arrays, a
        # DummyVecEnv's copies replay their episodes (agents/deep/sb3_replay.py)
        self.exact = isinstance(self.vec_env, FiniteVecEnv) or replayable(self.vec_env)
        self._pending: tuple[Path, dict] | None = None  # a checkpoint asked for mid-step
        self._hold: ExitStack | None = None  # Ctrl-C/SIGTERM held until it is written
        self.progress_rows: int | None = None  # the rows progress.csv holds (exact runs)
        sb3_kwargs = dict(args.sb3_kwargs)
        if self.exact and self.sb3_class is BudgetPPO:
            if sb3_kwargs.get("rollout_buffer_class") is None:
                sb3_kwargs["rollout_buffer_class"] = SteppedRolloutBuffer
        if isinstance(sb3_kwargs.get("train_freq"), list):  # YAML's [n, unit]: SB3's tuple
            sb3_kwargs["train_freq"] = tuple(sb3_kwargs["train_freq"])
        # An image: a maze's `obs=image` encoding, or a world that shows itself as one (`mazes:`).
        image_world = getattr(env.unwrapped, "image_observation", False)
        if image_world and args.obs != "image":
            raise InputError(
                f"--hp obs={args.obs}: this world's observation is an image; use image"
            )
        if self.obs_kind == "image" or image_world:
            sb3_kwargs["policy_kwargs"] = self._image_policy_kwargs(sb3_kwargs.get("policy_kwargs"))
        sb3_kwargs["policy_kwargs"] = self._own_policy_kwargs(sb3_kwargs.get("policy_kwargs"))
        space = self.vec_env.observation_space
        needs = memory.sb3_needs(self.algo, sb3_kwargs, space, env.action_space, args.n_envs)
        memory.check_caps(needs, args.max_memory_mb, "--hp")  # before SB3 allocates any of it
        try:
            self.model = self.sb3_class(
                self._policy(sb3_kwargs.get("policy_kwargs")),
                self.vec_env,
                seed=seed,
                verbose=0,
                device="cpu",
                **sb3_kwargs,
            )
        except (TypeError, ValueError, AssertionError) as exc:
            raise InputError(f"--algo {self.algo}: bad hyperparameters ({exc})") from None
        except MemoryError:
            raise InputError(
                f"--algo {self.algo}: out of memory building the model (buffer_size, "
                "n_steps * n_envs or net_arch too large)"
            ) from None
        self.exact = self.exact and self.model.env is self.vec_env  # no VecEnv wrapper of SB3's
        if isinstance(getattr(self.model, "rollout_buffer", None), SteppedRolloutBuffer):
            self.model.rollout_buffer.model = self.model
        self._after_build()

    def _own_policy_kwargs(self, policy_kwargs: dict | None) -> dict | None:
        """Hook: `policy_kwargs` with what the learner's own settings add (DQN's optimizer)."""
        return policy_kwargs

    def _after_build(self) -> None:
        """Hook: runs once the SB3 model is built (DQN's starting Q-values)."""

    def _policy(self, policy_kwargs: dict | None):
        """`--hp policy`; SB3's MLP on the one-hot state of a finite world is `index_policy`,
        the same network reading its first layer's columns (agents/deep/networks.py), and over
        ValuePropagation's features `vprop_policy` where the learner has one."""
        extractor = (policy_kwargs or {}).get("features_extractor_class")
        if extractor is ValuePropagation and self.vprop_policy is not None:
            return self.vprop_policy
        one_hot = self.obs_kind == "onehot" and self.args.policy == "MlpPolicy"
        return self.index_policy if one_hot and extractor is None else self.args.policy

    def _vectorize(self, env: gym.Env, n_envs: int):
        kind = self.args.vec_env
        grid_world = isinstance(env, GridWorld)  # unwrapped: FiniteVecEnv does the wrappers' job
        if kind == "finite" and not grid_world:
            raise InputError("--hp vec_env=finite: needs a maze or the compound maze")
        copies = [env] + [envs.remake(env) for _ in range(n_envs - 1)]
        self.worlds = [e.unwrapped for e in copies]
        if kind == "dummy" or not grid_world:
            return DummyVecEnv([lambda e=e: self._wrap(e) for e in copies])
        return FiniteVecEnv(copies, self.obs_kind, self.args.count_bonus)

    def _image_policy_kwargs(self, policy_kwargs: dict | None) -> dict:
        """The CNN over the maze image unless `image_net=mlp` or the user named an extractor."""
        policy_kwargs = dict(policy_kwargs or {})
        extractor = {"cnn": GridCNN, "vprop": ValuePropagation}.get(self.args.image_net)
        if extractor is not None:
            policy_kwargs.setdefault("features_extractor_class", extractor)
        return policy_kwargs

    def _wrap(self, env: gym.Env) -> gym.Env:
        """world -> EpisodeRecorder (what replays the episode on resume) -> Monitor (true
        returns) -> count bonus -> observation encoding."""
        wrapped: gym.Env = Monitor(EpisodeRecorder(env))
        if self.args.count_bonus > 0:
            wrapped = CountBonus(wrapped, self.args.count_bonus)
        if self.obs_kind is not None:
            wrapped = EncodeObservation(wrapped, self.obs_kind)
        return wrapped

    def learn(self, budget: Budget, monitor: TrainingMonitor) -> None:
        self.model.set_logger(monitor.logger)
        total = budget.timesteps if budget.timesteps is not None else 10**12
        done, self.resumed_at = self.resumed_at, 0  # resumed: SB3 continues its counter
        if total <= done and self.mid_rollout():  # SB3 went on to the rollout's end: so do we
            total, self.model.iterations_left = done + 1, 1

        def budget_left() -> float:
            used = [monitor.episodes / budget.episodes] if budget.episodes else []
            used += [self.model.num_timesteps / budget.timesteps] if budget.timesteps else []
            return 1.0 - min(max(used, default=0.0), 1.0)

        self.model.budget_left = budget_left
        callback = MonitorCallback(monitor)
        if self.exact:
            count_rows(self, monitor.logger)
            self.model.between_steps = lambda: self._between_steps(callback)
        pending_logged = getattr(self.model, "pending_logged", None)
        if pending_logged:  # what the checkpoint had recorded for its next row
            restore_logged(monitor.logger, pending_logged)
            self.model.pending_logged = None
        try:
            self.model.learn(
                total_timesteps=max(total - done, 0),
                callback=callback,
                reset_num_timesteps=done == 0,
            )
            self._write_pending()  # stopped by the callback mid-step: not between steps
        except KeyboardInterrupt:
            self._write_pending()  # Ctrl-C mid-step: the evaluated weights, not yet updated
            raise
        except ValueError as exc:  # torch's check of the action distribution's parameters
            if "invalid values" not in str(exc):
                raise
            raise InputError(
                f"--algo {self.algo}: training diverged at step {self.model.num_timesteps:,} "
                "(NaN in the policy's outputs); the last checkpoint is kept (--resume), or "
                "try a lower learning_rate"
            ) from None
        finally:
            self.model.between_steps = self.model.iterations_left = None
            self._pending = None
            self._release()

    def mid_rollout(self) -> bool:
        """Resumed from a checkpoint written in the middle of a rollout (or before its update)."""
        return bool(self.exact and self.model.continue_from is not None
                    and any(self.model.continue_from))  # fmt: skip

    def policy(self):
        model, world, kind = self.model, self.world, self.obs_kind

        def act(obs):
            if world is not None:
                obs = encode(world, np.atleast_1d(obs), kind)
            return model.predict(obs, deterministic=True)[0]

        return act

    def _write(self, path: Path, monitor_state: dict | None = None, exact=None) -> None:
        buffer = io.BytesIO()
        self.model.save(buffer)
        if monitor_state is not None:  # a checkpoint: our state as one more member, as JSON
            state = self.checkpoint_state(monitor_state)
            if exact is not None:  # and what resumes it bit for bit (agents/deep/sb3_resume.py)
                state["learner"]["exact"] = exact[0]
            with zipfile.ZipFile(buffer, "a") as archive:
                archive.writestr(checkpoint.ZIP_MEMBER, checkpoint.to_json_bytes(state))
                if exact is not None:
                    archive.writestr(RESUME_MEMBER, exact[1])
        atomic.write_bytes(path, buffer.getvalue())

    def save(self, run_dir: Path, monitor_state: dict | None = None) -> None:
        if monitor_state is not None and self.model.between_steps is not None:
            self._pending = (Path(run_dir) / MODEL_FILE, monitor_state)  # written between steps
            return
        self._write(Path(run_dir) / MODEL_FILE, monitor_state)

    def keep_signals_held(self, hold: ExitStack) -> None:
        """A checkpoint waiting for the point between steps keeps Ctrl-C and SIGTERM held until
        it is written with its exact state (`_between_steps`, at most a step later); then
        `_release` hands them to their handlers (Ctrl-C raises there)."""
        if self._pending is not None:
            self._hold = hold.pop_all()

    def _release(self) -> None:
        hold, self._hold = self._hold, None
        if hold is not None:
            hold.close()

    def _between_steps(self, callback: MonitorCallback) -> None:
        """Write the checkpoint the monitor asked for, now that no step is half done."""
        if self._pending is None:
            return
        (path, monitor_state), self._pending = self._pending, None
        model = self.model
        last_obs, starts = model._last_obs, model._last_episode_starts
        if isinstance(model, PPO):  # inside the step's end: what SB3 assigns next
            last_obs, starts = callback.locals["new_obs"], callback.locals["dones"]
        state, arrays = capture(model, self.vec_env, last_obs, starts)
        state["progress_rows"] = self.progress_rows
        self._write(path, monitor_state, (state, arrays))
        self._release()

    def _write_pending(self) -> None:
        if self._pending is not None:
            (path, monitor_state), self._pending = self._pending, None
            self._write(path, monitor_state)
        self._release()

    def training_state(self) -> dict:
        """SB3's counters; the step counter drives its schedules. A checkpoint written between
        steps adds `exact` (agents/deep/sb3_resume.py): with it a resumed run replays the
        uninterrupted one; without it (a stopped run) it continues."""
        return {"num_timesteps": self.model.num_timesteps, "n_updates": self.model._n_updates}

    def restore_training_state(self, state: dict, where: Path | str) -> None:
        self.model.num_timesteps = checkpoint.counter(state, "num_timesteps", where)
        self.model._n_updates = checkpoint.counter(state, "n_updates", where)
        self.resumed_at = self.model.num_timesteps  # the next `learn` goes on from here
        if "exact" in state and self.exact:
            return  # `resume` restores the buffers, generators and the rollout
        if isinstance(self.model, DQN):
            # The replay buffer is not in the checkpoint (SB3 would pickle it): refill it for
            # learning_starts steps before training on it again.
            self.model.learning_starts += self.model.num_timesteps

    def resume(self, run_dir: Path) -> dict:
        """Weights, optimizer state and counters of `model.zip`; never SB3's unpickling load."""
        path = Path(run_dir) / MODEL_FILE
        names = (OPTIMIZER_MEMBER, checkpoint.ZIP_MEMBER, RESUME_MEMBER)
        members = self._read(path, names, optional=(RESUME_MEMBER,))  # one read
        load_sb3_optimizer(self.model, path, members[OPTIMIZER_MEMBER])
        state = checkpoint.from_json_bytes(members[checkpoint.ZIP_MEMBER], path)
        # SB3's step counter is the monitor's (it reports every step): no more
        checkpoint.counter(state["learner"], "num_timesteps", path, state["monitor"]["timesteps"])
        self.restore_training_state(state["learner"], path)
        exact = state["learner"].get("exact")
        if exact is not None and self.exact:
            if RESUME_MEMBER not in members:
                raise InputError(f"{path}: member {RESUME_MEMBER} missing")
            restore(self.model, self.vec_env, exact, members[RESUME_MEMBER], path)
            self.progress_rows = checkpoint.counter(exact, "progress_rows", path)
            state["progress_rows"] = self.progress_rows
        else:  # the replay put each copy's counters back
            self.restore_world_progress(state["monitor"]["episodes"])
        return state

    def restore_world_progress(self, episodes: int) -> None:
        """A world whose training draws follow a curriculum (`mazes:` `final_min_train_size`)
        counts its copy's episodes in `draws`; resumed without the exact state (a checkpoint
        written at a stop), each copy goes on from its share of the run's episodes."""
        for world in self.worlds:
            if hasattr(world, "draws"):
                world.draws = episodes // len(self.worlds)

    def save_best(self, run_dir: Path) -> None:
        self._write(Path(run_dir) / BEST_MODEL_FILE)

    def load(self, run_dir: Path) -> None:
        """The weights of `model.zip` into the model built from the run's config.

        Never SB3's `load`, which unpickles values of the zip (a run directory is data, not
        code): agents/safe_load.py reads only `policy.pth`, with torch's weights_only loader.
        """
        self._read(Path(run_dir) / MODEL_FILE)

    def load_best(self, run_dir: Path) -> None:
        """The same for `best_model.zip`."""
        self._read(Path(run_dir) / BEST_MODEL_FILE)

    def _read(
        self, path: Path, extra: tuple[str, ...] = (), optional: tuple[str, ...] = ()
    ) -> dict[str, bytes]:
        check_regular(path, missing="no model in this run")
        return load_sb3_weights(self.model, path, extra, optional)


class DQNLearner(SB3Learner):
    algo = "dqn"
    sb3_class = BudgetDQN
    args_class = DQNArgs
    index_policy = IndexDQNPolicy
    args: DQNArgs

    def _own_policy_kwargs(self, policy_kwargs: dict | None) -> dict | None:
        if self.args.optimizer == "adam":
            return policy_kwargs
        return {**(policy_kwargs or {}), "optimizer_class": OPTIMIZERS[self.args.optimizer]}

    def _after_build(self) -> None:
        if self.args.q_init is None:
            return
        policy = self.model.policy
        for net in (policy.q_net, policy.q_net_target):
            table = net.q_net[0]  # OneHotLinear: net_arch [] on the one-hot state (DQNArgs.check)
            if not isinstance(table, OneHotLinear):
                raise InputError(f"--hp q_init={self.args.q_init}: needs a maze's one-hot table")
            with torch.no_grad():
                table.weight.zero_()
                table.bias.fill_(self.args.q_init)
            table.bias.requires_grad_(False)  # no gradient: the optimizer leaves it


class PPOLearner(SB3Learner):
    algo = "ppo"
    sb3_class = BudgetPPO
    args_class = PPOArgs
    index_policy = IndexActorCriticPolicy
    vprop_policy = ValuePropagationPolicy
    args: PPOArgs

    def _after_build(self) -> None:
        if self.args.ent_coef_schedule != "constant":
            self.model.ent_coef_at = schedule_from(self.args, "ent_coef")
