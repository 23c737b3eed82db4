"""The TD learners' episode loop compiled (numba) for finite worlds, bit for bit the same
Q-tables as the Python loop of `agents.tabular.learners`.

A twin kept for speed (the compiled loop is the one a large maze needs): the reference is
`agents/tabular/learners.py`, its episode loop and each learner's `step_update`, which this kernel
follows statement for statement; tests/test_fast.py holds the two equal, Q-table for Q-table.

`run_episodes` is a pure function of arrays and named scalars: the world's transition arrays,
the Q-table and the two generators it updates in place, and the update rule as its parameters
(`forward` rule, `alpha`, `gamma`, the optional `backward` pass with `alpha_b`, `gamma_b`), the
exploration rule, and the batch's limits. A learner declares its rule's name as its class's
`kernel` (`agents/tabular/learners.py`); `rule_parameters` reads the rule's values from its `args`.

`TabularLearner.learn` hands its run here when `supported` says the world and the learner are
ones the kernel reproduces exactly:

- the world is a bare `GridWorld` (`envs.make` gives one; no Gymnasium wrapper, whose step
  could change the dynamics) with GridWorld's own `reset` and `step`: its transitions are the
  `FiniteModel` arrays, its starts the model's starts, or the exploring starts with
  `random_start=True`, and its step cap `max_episode_steps`;
- the learner declares a `kernel` of KERNELS: `q` (also `immune`, which is q with
  hypermutation), `sarsa` or `bqsa` (either backward base), with their own update rules;
- the exploration rule is `greedy`, `egreedy` (any epsilon schedule) or `hypermutation` with
  `clone_selection=farthest` (any clone schedule): the rules a large maze needs.

Anything else (Boltzmann, SA, roulette clones, a replaced explorer, wrapped envs, subclasses
that override a hook) runs the Python loop. numba missing: the Python loop too.

Why the tables are identical: numba's `np.random.Generator` calls the same bit generator
through its C interface and implements `random()` and `integers(0, n)` with numpy's own
algorithms (Lemire's bounded integers, `integers(0, 1)` drawing nothing), so a kernel that
makes the Python loop's calls in the Python loop's order leaves the generator in the same
state with the same draws (tests/test_fast.py checks the streams and the Q-tables). The
learner's generator makes the exploration draws; the world's `np_random` makes the reset
draws (`starts[integers(0, n)]`, which is what `Generator.choice(starts)` draws), in place, so
both generators end where the Python loop would leave them. The arithmetic is the same IEEE
operations in the same order (no fastmath, so no fused multiply-adds).

Episodes run in batches inside one kernel call: a batch ends at the first episode after which
the `TrainingMonitor` would evaluate (every `eval_every` steps) or the budget would be spent
(or after `BATCH_EPISODES` episodes or `BATCH_STEPS` steps), so evaluations see the same
Q-table as in the Python loop. A monitor that does not declare `batches_episodes = True` gets
one `on_episode` call per episode.
"""

from __future__ import annotations

import numpy as np

from envs.jit import entry, njit, numba

# forward update rules and exploration rules, as the kernel knows them
Q_LEARNING, SARSA = 0, 1
GREEDY, EGREEDY, HYPERMUTATION = 0, 1, 2
BATCH_EPISODES = 4096  # most episodes per kernel call (the size of its output arrays)
# A call ends with the episode that reaches this many steps: Ctrl-C (which Python sees only
# between calls) then stops training within a fraction of a second, as in the Python loop.
BATCH_STEPS = 1 << 20


@njit
def _greedy(q, s, rng, first_tie):
    """`Explorer.greedy` on Q(s, .): the best action; among ties the first (`first_tie`) or a
    uniform draw (`argmax_random_tie`)."""
    n = q.shape[1]
    best = q[s, 0]
    best_a = 0
    for a in range(1, n):
        if q[s, a] > best:
            best = q[s, a]
            best_a = a
    if first_tie:
        return best_a
    count = 0
    first = 0
    for a in range(n - 1, -1, -1):
        if q[s, a] == best:
            count += 1
            first = a
    if count == 1:
        return first
    k = rng.integers(0, count)
    for a in range(n):
        if q[s, a] == best:
            if k == 0:
                return a
            k -= 1
    return first  # not reached


@njit
def _act(q, s, explore, rate, rng, first_tie):
    """The exploration rule's `select` on Q(s, .), with this episode's `rate`: epsilon for
    `EpsilonGreedy`, N_c for `Hypermutation` (farthest clone), unused for `Greedy`."""
    n = q.shape[1]
    if explore == EGREEDY and rng.random() < rate:
        return rng.integers(0, n)
    a_r = _greedy(q, s, rng, first_tie)
    if explore != HYPERMUTATION:
        return a_r
    a, fit = a_r, 0.0
    for _ in range(int(rate)):  # N_c clones, uniform over A(s) as `uniform_action`
        a_g = int(rng.random() * n)
        gap = abs(q[s, a_g] - q[s, a_r])
        if gap > fit:
            a, fit = a_g, gap
    return a


@njit
def _row_max(q, s):
    best = q[s, 0]
    for a in range(1, q.shape[1]):
        if q[s, a] > best:
            best = q[s, a]
    return best


@entry  # Ctrl-C held for each call: envs/jit.py says why
def run_episodes(
    q,
    next_state,
    reward,
    terminated,
    starts,
    rates,
    rng,
    env_rng,
    returns,
    lengths,
    forward,
    alpha,
    gamma,
    backward,
    alpha_b,
    gamma_b,
    explore,
    first_tie,
    cap,
    max_episodes,
    max_steps,
    s0,
    ep0,
):
    """Whole episodes of `TabularLearner.learn`, updating `q`, `rng` and `env_rng` in place.

    The world: `next_state`, `reward`, `terminated` (S x A arrays), `starts` (its reset
    draws `starts[env_rng.integers(n)]`) and the step cap `cap`. The update rule: `forward`
    (Q_LEARNING or SARSA) with step size `alpha` and discount `gamma`; `backward`: then BQSA's
    pass over the episode, Q-learning in reverse with `alpha_b` and `gamma_b`. Exploration:
    `explore` (GREEDY, EGREEDY or HYPERMUTATION), episode k's rate `rates[ep0 + k]` (its
    epsilon, or its clone count N_c), ties broken as `Explorer.greedy` (`first_tie`). The
    batch: at most
    `max_episodes` episodes, ending with the episode that reaches `max_steps` steps; the first
    episode starts in `s0` (-1: drawn). Writes each episode's return and length into `returns`
    and `lengths`; returns (episodes, steps, last state, last action, last episode's length).
    """
    q_rule = forward == Q_LEARNING
    size = 64 if backward else 1
    mem_s = np.empty(size, np.int64)
    mem_a = np.empty(size, np.int64)
    mem_r = np.empty(size, np.float64)
    mem_n = np.empty(size, np.int64)
    mem_t = np.empty(size, np.bool_)
    total, k, s, last_a, length = 0, 0, 0, 0, 0
    while k < max_episodes and total < max_steps:
        if k == 0 and s0 >= 0:
            s = s0
        else:  # GridWorld.reset: starts[integers(n)], or choice(explore_starts)
            s = starts[env_rng.integers(0, starts.shape[0])]
        rate = rates[ep0 + k]
        a = _act(q, s, explore, rate, rng, first_tie)
        ep_return = 0.0
        length = 0
        while True:
            s_next = next_state[s, a]
            r = reward[s, a]
            term = terminated[s, a]
            length += 1
            if backward:  # eq. 2: record the quadruple in M
                if length > mem_s.shape[0]:
                    grow = 2 * mem_s.shape[0]
                    mem_s2 = np.empty(grow, np.int64)
                    mem_a2 = np.empty(grow, np.int64)
                    mem_r2 = np.empty(grow, np.float64)
                    mem_n2 = np.empty(grow, np.int64)
                    mem_t2 = np.empty(grow, np.bool_)
                    mem_s2[: length - 1] = mem_s[: length - 1]
                    mem_a2[: length - 1] = mem_a[: length - 1]
                    mem_r2[: length - 1] = mem_r[: length - 1]
                    mem_n2[: length - 1] = mem_n[: length - 1]
                    mem_t2[: length - 1] = mem_t[: length - 1]
                    mem_s, mem_a, mem_r, mem_n, mem_t = mem_s2, mem_a2, mem_r2, mem_n2, mem_t2
                j = length - 1
                mem_s[j], mem_a[j], mem_r[j], mem_n[j], mem_t[j] = s, a, r, s_next, term
            if q_rule:  # QLearning.step_update
                target = r if term else r + gamma * _row_max(q, s_next)
                q[s, a] += alpha * (target - q[s, a])
                a_next = _act(q, s_next, explore, rate, rng, first_tie)
            else:  # SARSA.step_update
                a_next = _act(q, s_next, explore, rate, rng, first_tie)
                target = r if term else r + gamma * q[s_next, a_next]
                q[s, a] += alpha * (target - q[s, a])
            last_a = a
            a = a_next
            s = s_next
            ep_return += r
            if term or length >= cap:
                break
        if backward:  # eq. 3: Q-learning over M in reverse
            for j in range(length - 1, -1, -1):
                sj, aj, rj = mem_s[j], mem_a[j], mem_r[j]
                target = rj if mem_t[j] else rj + gamma_b * _row_max(q, mem_n[j])
                q[sj, aj] += alpha_b * (target - q[sj, aj])
        returns[k] = ep_return
        lengths[k] = length
        total += length
        k += 1
    return k, total, s, last_a, length


# -- dispatch --------------------------------------------------------------------------------
KERNELS = ("q", "sarsa", "bqsa")  # the update rules a learner's `kernel` may name
FORWARD = {"q": Q_LEARNING, "sarsa": SARSA}


def rule_parameters(kernel: str, args) -> dict[str, int | float | bool]:
    """`run_episodes`'s update-rule parameters for a learner that declares `kernel` (one of
    KERNELS) and holds the settings `args` (`TDArgs`; `BQSAArgs` for bqsa)."""
    backward = kernel == "bqsa"
    return {
        "forward": FORWARD[args.backward_base if backward else kernel],
        "alpha": args.alpha,
        "gamma": args.gamma,
        "backward": backward,
        "alpha_b": args.alpha_b if backward else 0.0,
        "gamma_b": args.gamma_b if backward else 0.0,
    }


def _explore_kind(explorer) -> int | None:
    from agents.tabular.exploration import EpsilonGreedy, Explorer, Greedy, Hypermutation

    if type(explorer) in (Greedy, Explorer):
        return GREEDY
    if type(explorer) is EpsilonGreedy:
        return EGREEDY
    if type(explorer) is Hypermutation and not explorer.roulette:
        return HYPERMUTATION
    return None


def _world(env):
    from envs.grid_world import GridWorld

    if not isinstance(env, GridWorld) or env.unwrapped is not env:
        return None
    cls = type(env)
    if cls.step is not GridWorld.step or cls.reset is not GridWorld.reset:
        return None
    return env


def supported(learner) -> bool:
    """Whether `learn` would run `learner` in the compiled loop."""
    if numba is None or not learner.fast_path:
        return False
    if type(learner).kernel not in KERNELS or _explore_kind(learner.explorer) is None:
        return False
    if _world(learner.env) is None or not isinstance(learner.rng, np.random.Generator):
        return False
    q = learner.Q
    return isinstance(q, np.ndarray) and q.dtype == np.float64 and q.flags.c_contiguous


def _remaining(budget, episodes: int, timesteps: int) -> tuple[int, int]:
    big = np.iinfo(np.int64).max // 4
    eps = big if budget.episodes is None else budget.episodes - episodes
    steps = big if budget.timesteps is None else budget.timesteps - timesteps
    return eps, steps


class _Rates:
    """The rule's rate for episodes 0..n-1, extended by doubling: epsilon(episode), or N_c
    (`Hypermutation.clones_at`), one call per episode as the Python loop makes (the rule's own
    code, so the same numbers)."""

    def __init__(self, explorer, explore: int):
        self.schedule = {EGREEDY: getattr(explorer, "epsilon", None),
                         HYPERMUTATION: getattr(explorer, "clones_at", None)}.get(
            explore, lambda episode: 0.0)  # fmt: skip
        self.values = np.zeros(0)

    def upto(self, n: int) -> np.ndarray:
        if n > len(self.values):
            size = max(n, 2 * len(self.values), 64)
            self.values = np.array([float(self.schedule(e)) for e in range(size)])
        return self.values


def learn(learner, budget, monitor) -> bool:
    """Run `TabularLearner.learn` in the compiled loop; False (having done nothing) when
    `supported` says no."""
    if not supported(learner):
        return False
    rule = rule_parameters(type(learner).kernel, learner.args)
    explorer = learner.explorer
    explore = _explore_kind(explorer)
    world = _world(learner.env)
    model = world.model
    next_state = np.ascontiguousarray(model.next_state, dtype=np.int64)
    reward = np.ascontiguousarray(model.reward, dtype=np.float64)
    terminated = np.ascontiguousarray(model.terminated, dtype=np.bool_)
    starts = np.ascontiguousarray(
        world.explore_starts if world.random_start else model.starts, dtype=np.int64
    )
    returns = np.zeros(BATCH_EPISODES)
    lengths = np.zeros(BATCH_EPISODES, dtype=np.int64)
    rates = _Rates(explorer, explore)
    batchable = getattr(monitor, "batches_episodes", False)
    s0 = -1
    if not budget.exhausted(monitor.episodes, monitor.timesteps):
        seed = learner.first_reset_seed()
        if seed is not None:  # the first reset, in Python, seeds the world
            s0, _ = world.reset(seed=seed)
    while not budget.exhausted(monitor.episodes, monitor.timesteps):
        max_eps, max_steps = _remaining(budget, monitor.episodes, monitor.timesteps)
        if batchable:
            eps2, steps2 = _remaining(monitor.budget, monitor.episodes, monitor.timesteps)
            max_eps, max_steps = min(max_eps, eps2), min(max_steps, steps2)
            max_steps = min(max_steps, max(monitor.steps_to_next_eval(), 1))
        else:
            max_eps = 1
        max_steps = int(max(1, min(max_steps, BATCH_STEPS)))
        max_eps = int(max(1, min(max_eps, max_steps, BATCH_EPISODES)))
        ep0 = explorer.episode
        table = rates.upto(ep0 + max_eps)
        n, steps, last_s, last_a, last_len = run_episodes(
            learner.Q,
            next_state,
            reward,
            terminated,
            starts,
            table,
            learner.rng,
            world.np_random,
            returns,
            lengths,
            **rule,
            explore=explore,
            first_tie=explorer.first_tie,
            cap=world.max_episode_steps,
            max_episodes=max_eps,
            max_steps=max_steps,
            s0=s0,
            ep0=ep0,
        )
        s0 = -1
        world.s, world.lastaction, world.elapsed = last_s, last_a, last_len
        if rule["backward"]:
            learner.backward_updates += steps
        keep_going = True
        for k in range(n):
            explorer.end_episode()
            keep_going = monitor.on_episode(float(returns[k]), int(lengths[k]))
            if not keep_going:
                break
        if not keep_going:
            break
    return True
