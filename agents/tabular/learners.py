"""Tabular learners: a Q-table, one episode loop, and each algorithm's update rule.

`QTableAgent` holds the table (greedy policy, save/load); `TabularLearner` adds the episode loop
shared by every temporal-difference learner, and its behaviour policy is any exploration rule of
`agents.tabular.exploration` (`--hp explore=...`). An algorithm only writes `step_update` (and, if
it needs one, `end_episode`): its update rule on one screen, CleanRL style, named as in its seed.

- `q`: Watkins' Q-learning (seed 001; seed 002, Fig. 2.1).
- `sarsa`: on-policy TD (seed 002, Fig. 2.2).
- `bqsa`: backward Q-learning based SARSA (Wang, Li and Lin 2013; seed 002, section 2.3);
  `--hp backward_base=q` gives backward Q-learning on Q-learning.
- `immune`: immune Q-learning (seed 000, section IV): Q-learning with hypermutation selection.

This loop and these update rules are the reference: `agents/tabular/td_kernels.py` is their compiled
twin, kept for speed, which reproduces them bit for bit (tests/test_fast.py checks it).
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym

from agents import checkpoint
from agents.args import setting
from agents.base import Budget, Learner
from agents.memory import DEFAULT_MAX_MB, check_table
from agents.monitor import TrainingMonitor
from agents.tabular import td_kernels
from agents.tabular.exploration import EXPLORE, ExplorationArgs, make_explorer
from agents.tabular.qtable import (
    BEST_QTABLE_FILE,
    QTABLE_FILE,
    GreedyTable,
    load_qtable,
    new_qtable,
    save_qtable,
)
from safeio.errors import InputError
from safeio.validate import Rule

STEP_SIZE = Rule("number", 0.0, 1.0, low_open=True)
DISCOUNT = Rule("number", 0.0, 1.0)


@dataclass(frozen=True)
class TDArgs(ExplorationArgs):
    """A TD learner's settings: the exploration rules' (`ExplorationArgs`), then its update
    rule's (listed first, as config.yml always has)."""

    shown_first: ClassVar[tuple[str, ...]] = ("alpha", "gamma", "q_init")
    alpha: float = setting(0.5, STEP_SIZE, "must be in (0, 1]")  # step size
    gamma: float = setting(0.99, DISCOUNT, "must be in [0, 1]")  # discount
    q_init: float = 0.0  # every Q(s, a) at the start (seed 000: "arbitrarily")
    # the cap on the Q-table's memory, MiB (agents/memory.py)
    max_memory_mb: int = setting(DEFAULT_MAX_MB, Rule("int", 1, 2**40))


@dataclass(frozen=True)
class BQSAArgs(TDArgs):
    """BQSA's: the forward rule's, and the backward pass's own step size and discount."""

    backward_base: str = setting("sarsa", Rule("str", choices=("sarsa", "q")))  # forward rule
    # the backward pass's step size (1.0 locks onto the first route in mazes with loops: bqsa.yml)
    alpha_b: float = setting(0.5, STEP_SIZE, "must be in (0, 1]")
    gamma_b: float = setting(0.99, DISCOUNT, "must be in [0, 1]")  # the backward pass's discount


@dataclass(frozen=True)
class ImmuneArgs(TDArgs):
    """Immune Q-learning's: Q-learning's, exploring by hypermutation."""

    explore: str = setting("hypermutation", EXPLORE)


class QTableAgent(Learner):
    """A learner whose model is a Q-table over a finite world; its policy is argmax Q."""

    checkpoint_file = QTABLE_FILE

    def __init__(self, env: gym.Env, hyperparams: Mapping[str, Any], seed: int):
        super().__init__(env, hyperparams, seed)
        if not isinstance(env.observation_space, gym.spaces.Discrete) or not isinstance(
            env.action_space, gym.spaces.Discrete
        ):
            raise InputError(
                f"--algo {self.algo}: needs a world with discrete states and actions, "
                f"got {env.observation_space} / {env.action_space}"
            )
        self.n_states = int(env.observation_space.n)
        self.n_actions = int(env.action_space.n)
        cap = getattr(self.args, "max_memory_mb", DEFAULT_MAX_MB)
        check_table(self.n_states, self.n_actions, cap)  # before the table is allocated
        self.Q = new_qtable(self.n_states, self.n_actions, self.initial_value())

    def initial_value(self) -> float:
        """Every Q(s, a) of a new table (a hook)."""
        return 0.0

    def policy(self) -> GreedyTable:
        return GreedyTable(self.Q)

    def save(self, run_dir: Path, monitor_state: dict | None = None) -> None:
        extra = {}
        if monitor_state is not None:
            extra[checkpoint.NPZ_KEY] = checkpoint.to_array(self.checkpoint_state(monitor_state))
        save_qtable(run_dir, self.Q, **extra)

    def load(self, run_dir: Path) -> None:
        self.Q = load_qtable(run_dir, (self.n_states, self.n_actions))["q"]

    def resume(self, run_dir: Path) -> dict:
        arrays = load_qtable(run_dir, (self.n_states, self.n_actions))
        where = Path(run_dir) / QTABLE_FILE
        state = checkpoint.from_array(arrays.get(checkpoint.NPZ_KEY), where)
        self.Q = arrays["q"]
        # the explorer counts the episodes the monitor counted: no more
        checkpoint.counter(state["learner"], "episode", where, state["monitor"]["episodes"])
        self.restore_training_state(state["learner"], where)
        return state

    def save_best(self, run_dir: Path) -> None:
        save_qtable(run_dir, self.Q, BEST_QTABLE_FILE)

    def load_best(self, run_dir: Path) -> None:
        self.Q = load_qtable(run_dir, (self.n_states, self.n_actions), BEST_QTABLE_FILE)["q"]


class TabularLearner(QTableAgent):
    """Episode loop for TD learners. Subclasses implement `step_update`.

    `learn` runs the compiled loop of `agents.tabular.td_kernels` when it reproduces this one
    exactly (a bare finite world, q / sarsa / bqsa, greedy or e-greedy exploration): the same
    Q-table, bit for bit, many times faster. `fast_path = False` forces the Python loop;
    `used_fast_path` says which loop the last `learn` ran.
    """

    args_class = TDArgs
    args: TDArgs
    fast_path = True
    # The compiled loop's name for this update rule (agents/tabular/td_kernels.py KERNELS), None:
    # Python loop only. A subclass that overrides `step_update`, `end_episode` or `act` gets None
    # unless it declares its own: the kernel cannot know what it changed.
    kernel: ClassVar[str | None] = None

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        hooks = ("step_update", "end_episode", "act")
        if "kernel" not in vars(cls) and any(h in vars(cls) for h in hooks):
            cls.kernel = None

    def __init__(self, env: gym.Env, hyperparams: Mapping[str, Any], seed: int):
        super().__init__(env, hyperparams, seed)
        self.explorer = make_explorer(self.args, self.n_actions)
        self.env_seeded = False  # the first reset seeds the world (not again when resumed)

    def initial_value(self) -> float:
        return self.args.q_init

    def first_reset_seed(self) -> int | None:
        """The seed of the next `env.reset`: the run's seed the first time, then None."""
        seeded, self.env_seeded = self.env_seeded, True
        return None if seeded else self.seed

    def training_state(self) -> dict:
        world_rng = self.env.unwrapped.np_random
        return {
            **super().training_state(),
            "world_rng": checkpoint.generator_state(world_rng),
            "episode": self.explorer.episode,
        }

    def restore_training_state(self, state: dict, where: Path | str) -> None:
        super().restore_training_state(state, where)
        checkpoint.restore_generator(self.env.unwrapped.np_random, state.get("world_rng"), where)
        self.explorer.restore(checkpoint.field(state, "episode", int, where))
        self.env_seeded = True

    def act(self, s: int) -> int:
        """The behaviour policy: the exploration rule applied to Q(s, .)."""
        return self.explorer.select(self.Q[s], self.rng)

    @abstractmethod
    def step_update(self, s: int, a: int, r: float, s_next: int, terminated: bool) -> int:
        """Learn from one transition and return the next action to take in `s_next`."""

    def end_episode(self) -> None:
        """Hook after each episode (backward passes, schedule updates)."""
        self.explorer.end_episode()

    def learn(self, budget: Budget, monitor: TrainingMonitor) -> None:
        self.used_fast_path = td_kernels.learn(self, budget, monitor)
        if not self.used_fast_path:
            self.learn_python(budget, monitor)

    def learn_python(self, budget: Budget, monitor: TrainingMonitor) -> None:
        """The episode loop in Python: any world, any exploration rule, any update rule."""
        while not budget.exhausted(monitor.episodes, monitor.timesteps):
            s, _ = self.env.reset(seed=self.first_reset_seed())
            a = self.act(s)
            ep_return, length, done = 0.0, 0, False
            while not done:
                s_next, r, terminated, truncated, _ = self.env.step(a)
                a = self.step_update(s, a, float(r), s_next, terminated)
                s = s_next
                ep_return += float(r)
                length += 1
                done = terminated or truncated
            self.end_episode()
            if not monitor.on_episode(ep_return, length):
                break

    def stats(self) -> dict[str, float]:
        return self.explorer.stats()


class QLearning(TabularLearner):
    """Watkins' Q-learning (seed 001):
    Q(s, a) <- Q(s, a) + alpha [r + gamma max_a' Q(s', a') - Q(s, a)], off-policy."""

    algo = "q"
    kernel = "q"

    def step_update(self, s: int, a: int, r: float, s_next: int, terminated: bool) -> int:
        alpha, gamma = self.args.alpha, self.args.gamma
        target = r if terminated else r + gamma * self.Q[s_next].max()
        self.Q[s, a] += alpha * (target - self.Q[s, a])
        return self.act(s_next)


class SARSA(TabularLearner):
    """SARSA (seed 002, Fig. 2.2; Rummery and Niranjan 1994), on-policy: A' is chosen first by
    the behaviour policy and is both the bootstrap and the next action taken:
    Q(S, A) <- Q(S, A) + alpha [R + gamma Q(S', A') - Q(S, A)]."""

    algo = "sarsa"
    kernel = "sarsa"

    def step_update(self, s: int, a: int, r: float, s_next: int, terminated: bool) -> int:
        alpha, gamma = self.args.alpha, self.args.gamma
        a_next = self.act(s_next)
        # Q(terminal, .) = 0; a truncated episode still bootstraps from Q(S', A').
        target = r if terminated else r + gamma * self.Q[s_next, a_next]
        self.Q[s, a] += alpha * (target - self.Q[s, a])
        return a_next


class BQSA(TabularLearner):
    """Backward Q-learning based SARSA (Wang, Li and Lin 2013; seed 002, section 2.3).

    Each step: the forward rule (SARSA, eq. 1; or Q-learning with `backward_base=q`) while the
    quadruple (s_t, a_t, r_t+1, s_t+1) is recorded in M (eq. 2). When the episode ends, Q-learning
    runs over M in reverse, j = N, N-1, ..., 1 (eq. 3):
    Q(s_j, a_j) <- Q(s_j, a_j) + alpha_b [r_j+1 + gamma_b max_a Q(s_j+1, a) - Q(s_j, a_j)],
    so the reward at the end of the episode reaches its first state in one pass.

    Interpretation: the pass also runs after a truncated episode (the seed only speaks of the
    terminal state); its updates are valid for any recorded transition, and M records whether
    each one terminated, so Q(terminal, .) = 0 is respected.
    """

    algo = "bqsa"
    kernel = "bqsa"
    args_class = BQSAArgs
    args: BQSAArgs
    FORWARD = {"sarsa": SARSA.step_update, "q": QLearning.step_update}

    def __init__(self, env: gym.Env, hyperparams: Mapping[str, Any], seed: int):
        super().__init__(env, hyperparams, seed)
        self.forward = self.FORWARD[self.args.backward_base]
        self.memory: list[tuple[int, int, float, int, bool]] = []  # M
        self.backward_updates = 0

    def step_update(self, s: int, a: int, r: float, s_next: int, terminated: bool) -> int:
        self.memory.append((s, a, r, s_next, terminated))  # eq. 2
        return self.forward(self, s, a, r, s_next, terminated)  # eq. 1

    def end_episode(self) -> None:
        alpha_b, gamma_b = self.args.alpha_b, self.args.gamma_b
        for s, a, r, s_next, terminated in reversed(self.memory):  # eq. 3, j = N, ..., 1
            target = r if terminated else r + gamma_b * self.Q[s_next].max()
            self.Q[s, a] += alpha_b * (target - self.Q[s, a])
        self.backward_updates += len(self.memory)
        self.memory.clear()
        super().end_episode()

    def stats(self) -> dict[str, float]:
        return {**super().stats(), "train/backward_updates": float(self.backward_updates)}

    def training_state(self) -> dict:
        return {**super().training_state(), "backward_updates": self.backward_updates}

    def restore_training_state(self, state: dict, where: Path | str) -> None:
        super().restore_training_state(state, where)
        self.backward_updates = checkpoint.field(state, "backward_updates", int, where)


class ImmuneQLearning(QLearning):
    """Immune Q-learning (Ji, Wu and Sid-Ahmed 2007; seed 000, section IV): Q-learning whose
    behaviour policy is hypermutation (`agents.tabular.exploration.Hypermutation`, which also owns
    the N_c update after each episode). The seed's Rand(s), a random initial state per episode, is
    the world's own start distribution: every cell on the compound maze; on the one-start
    bundled mazes pass `--hp env.random_start=true`.

    Interpretations of what the paper leaves open are listed on `Hypermutation` and in
    agents/tabular/TABULAR.md. Any other `--hp explore=` turns it back into plain Q-learning.
    """

    algo = "immune"
    args_class = ImmuneArgs
