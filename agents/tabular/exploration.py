"""Exploration rules: how a tabular learner picks an action from its Q-values.

Each rule is a small class with `select(q_row, rng) -> action`, `end_episode()` and `stats()`;
learners compose with any of them through `--hp explore=<name>`:

- `greedy`: always the best-valued action (seed 000's "basic Q-learning").
- `egreedy`: a uniformly random action with probability epsilon (fixed, linear or exponential
  decay over episodes: seed 002 decays it from 1 at a constant rate).
- `boltzmann`: softmax over Q / T with a temperature schedule.
- `sa`: the Metropolis criterion of SA-Q-learning (Guo et al. 2004).
- `hypermutation`: immune Q-learning's clonal action selection (seed 000, section IV).

Ties between equal Q-values break at random, so an all-zero table explores instead of always
taking action 0. Schedules run over finished episodes (`self.episode`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agents.args import NON_NEGATIVE, PROBABILITY, Args, setting
from agents.schedules import KINDS, checked_decay, schedule_from
from safeio.validate import Rule

CLONE_SELECTIONS = ("farthest", "roulette")
TIES = ("random", "first")  # how the greedy action is picked among equally valued ones

# Past exp(-MAX_EXP) ~ 1e-304 a weight is taken as exactly 0; clipping there first keeps
# (Q - max Q) / T finite however small T is.
MAX_EXP = 700.0


def argmax_random_tie(q_row: np.ndarray, rng: np.random.Generator) -> int:
    # Python lists beat numpy for the 4-8 actions of a row: this runs once per env step.
    row = q_row.tolist()
    best_value = max(row)
    best = [a for a, v in enumerate(row) if v == best_value]
    return best[0] if len(best) == 1 else best[int(rng.integers(len(best)))]


def first_best(q_row: np.ndarray) -> int:
    """The first of the best-valued actions: the greedy policy's own choice (`GreedyTable`)."""
    row = q_row.tolist()
    return row.index(max(row))


def uniform_action(n_actions: int, rng: np.random.Generator) -> int:
    """A uniformly random action as floor(U * n): one draw of `Generator.random` costs a
    quarter of `Generator.integers`, and this runs once per env step or clone."""
    return int(rng.random() * n_actions)


def boltzmann_weights(row: list[float], temperature: float) -> list[float]:
    """exp((Q - max Q) / T) for each action: the best weighs exactly 1, nothing overflows for Q
    in the thousands or T near 0, and a weight past exp(-MAX_EXP) is exactly 0. T = 0 is the
    greedy limit (1 for the best actions, else 0)."""
    best = max(row)
    if temperature <= 0.0:
        return [1.0 if v == best else 0.0 for v in row]
    weights = []
    for v in row:
        z = max(v - best, -MAX_EXP * temperature) / temperature
        weights.append(0.0 if z <= -MAX_EXP else math.exp(z))
    return weights


class Explorer:
    """Base rule: greedy. Subclasses override `select`; `episode` counts finished episodes."""

    def __init__(self, args: ExplorationArgs, n_actions: int):
        self.args = args
        self.n_actions = n_actions
        self.episode = 0
        self.first_tie = args.ties == "first"

    def greedy(self, q_row: np.ndarray, rng: np.random.Generator) -> int:
        """The best-valued action; among ties a uniform draw (`ties=random`) or the first, as
        the learned policy picks it (`ties=first`, no draw)."""
        return first_best(q_row) if self.first_tie else argmax_random_tie(q_row, rng)

    def select(self, q_row: np.ndarray, rng: np.random.Generator) -> int:
        return self.greedy(q_row, rng)

    def end_episode(self) -> None:
        self.episode += 1

    def restore(self, episode: int) -> None:
        """Continue the schedules from `episode` finished episodes (a resumed run)."""
        self.episode = episode

    def stats(self) -> dict[str, float]:
        """Values worth logging (e.g. the current epsilon)."""
        return {}


class Greedy(Explorer):
    """Always the best-valued action (seed 000's "basic Q-learning")."""


class EpsilonGreedy(Explorer):
    """With probability epsilon a uniformly random action, else the greedy one."""

    def __init__(self, args: ExplorationArgs, n_actions: int):
        super().__init__(args, n_actions)
        self.epsilon = schedule_from(args, "epsilon")

    def select(self, q_row: np.ndarray, rng: np.random.Generator) -> int:
        if rng.random() < self.epsilon(self.episode):
            return int(rng.integers(len(q_row)))
        return self.greedy(q_row, rng)

    def stats(self) -> dict[str, float]:
        return {"train/epsilon": self.epsilon(self.episode)}


class Boltzmann(Explorer):
    """Softmax: P(a) proportional to exp(Q(s, a) / T), T on a schedule over episodes.

    Computed as exp((Q - max Q) / T), so the best action weighs exactly 1 and nothing overflows
    for Q in the thousands; T = 0 (or a schedule ending there) is the greedy limit.
    """

    def __init__(self, args: ExplorationArgs, n_actions: int):
        super().__init__(args, n_actions)
        self.temperature = schedule_from(args, "temperature")

    def probabilities(self, q_row: np.ndarray) -> np.ndarray:
        weights = np.array(boltzmann_weights(q_row.tolist(), self.temperature(self.episode)))
        return weights / weights.sum()

    def select(self, q_row: np.ndarray, rng: np.random.Generator) -> int:
        # Lists, not numpy: for 4-8 actions numpy's per-call overhead dominates.
        weights = boltzmann_weights(q_row.tolist(), self.temperature(self.episode))
        u = rng.random() * sum(weights)
        for a, w in enumerate(weights):
            u -= w
            if u < 0.0:
                return a
        return max(a for a, w in enumerate(weights) if w > 0.0)  # rounding left u >= 0

    def stats(self) -> dict[str, float]:
        return {"train/temperature": self.temperature(self.episode)}


class SimulatedAnnealing(Explorer):
    """SA-Q-learning's Metropolis criterion (Guo et al. 2004): draw a random action a_r; take
    it over the greedy a_p when xi < exp((Q(s, a_r) - Q(s, a_p)) / T), xi ~ U(0, 1).

    A random action as good as the greedy one is always accepted; worse ones less often as T
    cools (T_{k+1} = decay * T_k per episode with the exponential schedule, as Guo et al.).
    """

    def __init__(self, args: ExplorationArgs, n_actions: int):
        super().__init__(args, n_actions)
        self.temperature = schedule_from(args, "temperature")

    def acceptance(self, gap: float) -> float:
        """Metropolis probability of a move that changes Q by `gap` (<= 0 against a_p)."""
        return boltzmann_weights([0.0, min(gap, 0.0)], self.temperature(self.episode))[1]

    def select(self, q_row: np.ndarray, rng: np.random.Generator) -> int:
        a_p = self.greedy(q_row, rng)
        a_r = uniform_action(len(q_row), rng)
        if rng.random() < self.acceptance(float(q_row[a_r] - q_row[a_p])):
            return a_r
        return a_p

    def stats(self) -> dict[str, float]:
        return {"train/temperature": self.temperature(self.episode)}


def round_half_up(x: float) -> int:
    """Seed 000's round(.), "toward the closest integer"; halves go up (Python rounds to even)."""
    return int(math.floor(x + 0.5))


class Hypermutation(Explorer):
    """Immune Q-learning's action selection (seed 000, section IV):

        a = a_R (greedy); fit = 0
        for i = 1..N_c:  a_g = rand(A(s))
                         if |Q(s, a_g) - Q(s, a_R)| > fit:  a = a_g; fit = |Q(s, a_g) - Q(s, a_R)|

    so `a` ends as the first drawn clone whose value differs most from the greedy one, and stays
    a_R when no clone differs (N_c = 0 is greedy). The clone count follows clonal selection,
    N_c = sum_{i=1..n} round(beta * N / i), recomputed after every episode ("update N_c").

    Interpretations (the paper leaves these open; agents/tabular/TABULAR.md has the full list): a_R
    is the action of the current policy R, the greedy one; clones are drawn with replacement, a_R
    included; N, "the total number of Ab's", is the number of actions (the antibodies that can
    answer the antigen s); n, the number of selected antibodies, is `clone_n`; round() rounds
    halves up; the update after each episode moves beta along its schedule (`clone_beta_*`,
    exponential decay by default), so N_c shrinks to 0 and the rule anneals into greedy
    selection, as the paper wants exploration that "knows when to stop".

    Taken literally the rule prefers the drawn action *least* like the greedy one (for a greedy
    a_R: the worst drawn), i.e. it explores away from the greedy route; Q-learning, off-policy,
    still learns the greedy values from it.

    `clone_selection` picks the reading of how a clone becomes the action. `farthest` (default):
    the loop above. `roulette`: the N_c clones are drawn the same way, then one is taken with
    probability proportional to its affinity |Q(s, a_g) - Q(s, a_R)| (a_R when every affinity is
    0 or N_c = 0). It rests on the paper's "the strength and specificity of the Ag-Ab interaction
    are measured by the affinity of their match" and "We compare the value of a policy to the
    mutation state ... and it will be used in the algorithm to decide the probability of next
    action in combination with hypermutation mechanism" (seed 000, sections III and IV). With
    N_c = 1 both readings are the same rule, bit for bit (a lone positive clone needs no draw).
    """

    def __init__(self, args: ExplorationArgs, n_actions: int):
        super().__init__(args, n_actions)
        self.beta = schedule_from(args, "clone_beta")
        self.n_selected = args.clone_n
        self.roulette = args.clone_selection == "roulette"
        self.n_clones = self.clone_count()

    def clone_count(self) -> int:
        """N_c of the current episode."""
        return self.clones_at(self.episode)

    def clones_at(self, episode: int) -> int:
        """N_c = sum_{i=1..n} round(beta * N / i) (clonal selection, de Castro & Von Zuben)
        with beta of `episode`."""
        beta = self.beta(episode)
        return sum(round_half_up(beta * self.n_actions / i) for i in range(1, self.n_selected + 1))

    def select(self, q_row: np.ndarray, rng: np.random.Generator) -> int:
        if self.roulette:
            return self.select_roulette(q_row, rng)
        a_r = self.greedy(q_row, rng)
        row, n = q_row.tolist(), len(q_row)
        a, fit = a_r, 0.0
        for u in rng.random(self.n_clones).tolist():  # N_c clones, one draw for all
            a_g = int(u * n)  # uniform over A(s), as `uniform_action`
            if abs(row[a_g] - row[a_r]) > fit:
                a, fit = a_g, abs(row[a_g] - row[a_r])
        return a

    def select_roulette(self, q_row: np.ndarray, rng: np.random.Generator) -> int:
        """The same N_c clones, then one of them with probability affinity / total affinity
        (one more uniform draw, only when two or more clones have a positive affinity)."""
        a_r = self.greedy(q_row, rng)
        row, n = q_row.tolist(), len(q_row)
        clones, affinities = [], []
        for u in rng.random(self.n_clones).tolist():
            a_g = int(u * n)
            affinity = abs(row[a_g] - row[a_r])
            if affinity > 0.0:
                clones.append(a_g)
                affinities.append(affinity)
        if len(clones) <= 1:
            return clones[0] if clones else a_r
        u = rng.random() * sum(affinities)
        for a_g, affinity in zip(clones, affinities, strict=True):
            u -= affinity
            if u < 0.0:
                return a_g
        return clones[-1]  # rounding left u >= 0

    def end_episode(self) -> None:
        super().end_episode()
        self.n_clones = self.clone_count()

    def restore(self, episode: int) -> None:
        super().restore(episode)
        self.n_clones = self.clone_count()

    def stats(self) -> dict[str, float]:
        return {"train/n_clones": float(self.n_clones)}


EXPLORERS: dict[str, type[Explorer]] = {
    "greedy": Greedy,
    "egreedy": EpsilonGreedy,
    "boltzmann": Boltzmann,
    "sa": SimulatedAnnealing,
    "hypermutation": Hypermutation,
}
EXPLORE = Rule("str", choices=tuple(EXPLORERS))
SCHEDULE = Rule("str", choices=KINDS)


@dataclass(frozen=True)
class ExplorationArgs(Args):
    """The exploration rules' settings, every rule's whichever `explore` picks (an `epsilon=2`
    is an error with `explore=greedy` too). A scheduled value `<name>` runs over episodes from
    `<name>` to `<name>_end` by `<name>_schedule` and `<name>_decay` (agents/schedules.py)."""

    explore: str = setting("egreedy", EXPLORE)  # the rule (EXPLORERS)
    # the greedy action among equal values: a uniform draw, or the first (as the learned policy
    # and its export pick it, so training walks the very path that will be scored)
    ties: str = setting("random", Rule("str", choices=TIES))
    # egreedy: a uniformly random action with probability epsilon
    epsilon: float = setting(0.1, PROBABILITY)  # at the first episode
    epsilon_schedule: str = setting("constant", SCHEDULE)  # how it moves over episodes
    epsilon_end: float = setting(0.0, PROBABILITY)  # where the schedule ends
    epsilon_decay: float = 1.0  # exponential: factor per episode; linear: episodes (`check`)
    # boltzmann and sa: the temperature T (T_{k+1} = decay * T_k when exponential, as Guo et
    # al.); the mazes' rewards are O(1): T ~ 1e-3 separates a step's value; scale T with them
    temperature: float = setting(0.001, NON_NEGATIVE)  # at the first episode
    temperature_schedule: str = setting("exponential", SCHEDULE)  # over episodes
    temperature_end: float = setting(0.0, NON_NEGATIVE)  # the floor
    temperature_decay: float = 0.98  # factor per episode (linear: episodes)
    # hypermutation: N_c = sum_{i=1..clone_n} round(clone_beta * N / i), N = number of actions
    # (beta 0.25, n 1: one clone per step on 4-action mazes, annealed to none in ~14 episodes)
    clone_beta: float = setting(0.25, NON_NEGATIVE)  # beta at the first episode
    clone_beta_schedule: str = setting("exponential", SCHEDULE)  # "update N_c" per episode
    clone_beta_end: float = setting(0.0, NON_NEGATIVE)  # the floor
    clone_beta_decay: float = 0.95  # factor per episode (linear: episodes)
    clone_n: int = setting(1, Rule("int", 1))  # n, the selected antibodies
    # which drawn clone becomes the action: `farthest` (the pseudo-code's literal loop) or
    # `roulette` (a clone with probability proportional to its affinity |Q(s,a_g) - Q(s,a_R)|)
    clone_selection: str = setting("farthest", Rule("str", choices=CLONE_SELECTIONS))

    def check(self) -> None:
        super().check()
        for name in ("epsilon", "temperature", "clone_beta"):
            checked_decay(self, name)


def make_explorer(args: ExplorationArgs, n_actions: int) -> Explorer:
    return EXPLORERS[args.explore](args, n_actions)
