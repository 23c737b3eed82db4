"""Score a policy of a finite world against the world's optimum, from every start; find the
evaluator and the optimum of any world family.

A policy is a function from observations to actions that also takes a batch (an array of
observations gives an array of actions): `Q[s].argmax(-1)` and SB3's `predict` both do. Its
metrics are those of the rollout, the episode the environment itself would run from each start
until a goal or the step cap (`max_episode_steps`), all starts at once, through the model's
`step`. `FiniteEvaluator` gets the same numbers, bit for bit, from the policy's action table
on worlds of at most `TABLE_STATES` states, and on any world for a policy that declares
`tabulated = True`, a Q-table's greedy policy (`follow`, `greedy_paths`; how: envs/FINITE.md).

`world_evaluator(env)` and `world_optimum(env)` serve every world family: each world class
declares its `family`, whose record in envs/kinds.py names `evaluator_entry_point` and
`optimum_entry_point`, the `"module:name"` of `evaluator(world) -> (policy -> metrics)` and
`optimum(world) -> dict`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

import numpy as np

from envs.finite import FiniteModel
from envs.kinds import KINDS
from envs.planning import cheapest_costs, shortest_steps

Policy = Callable[[np.ndarray], np.ndarray]

# Up to this many states the policy is tabulated in one batched call (agents/deep/sb3.py tabulates
# its network up to the same size; beyond it one batch of every state's observation, e.g. the
# `image` encoding, could take gigabytes).
TABLE_STATES = 4096
FOLLOW_CELLS = 1 << 22  # most (step, start) entries of paths held at once by `follow`
MANY_STARTS = 16  # starts >= states / 16: find who arrives by sweeping all states first
FIRST_BLOCK = 64  # steps of the first block `follow` takes; each next block is twice as long


def finite_world(env):
    """The world under any wrappers, if it is a finite one (has a `model`), else None."""
    world = getattr(env, "unwrapped", env)
    return world if hasattr(world, "model") else None


def _unit_costs(model: FiniteModel) -> bool:
    return bool((model.cost == model.cost.flat[0]).all())


def optimal_costs(model: FiniteModel) -> np.ndarray:
    """Least cost from each state to a goal: BFS where all actions cost the same, else Dijkstra."""
    if _unit_costs(model):
        return shortest_steps(model) * float(model.cost.flat[0])
    return cheapest_costs(model)


def toward_goal(model: FiniteModel, to_go: np.ndarray) -> np.ndarray:
    """An optimal policy for `to_go` (least cost to a goal): an action that lowers it by its own
    cost, the first such action where several do."""
    after = np.where(model.terminated, 0.0, to_go[model.next_state]) + model.cost
    moves = model.next_state != np.arange(model.n_states)[:, None]
    return (np.isclose(after, to_go[:, None]) & moves).argmax(axis=1)


def rollout(world, policy: Policy, starts: np.ndarray) -> dict[str, np.ndarray]:
    """Run `policy` from each start as the env would (until a goal or the step cap)."""
    model: FiniteModel = world.model
    obs_of = getattr(world, "observation_of", None)  # worlds whose obs is not the state index
    n = len(starts)
    state = np.array(starts, dtype=np.int64)
    steps = np.zeros(n, dtype=np.int64)
    ret, cost = np.zeros(n), np.zeros(n)
    done = model.is_goal[state].copy()
    reached = done.copy()
    for _ in range(world.max_episode_steps):
        live = np.flatnonzero(~done)
        if len(live) == 0:
            break
        s = state[live]
        a = np.asarray(policy(obs_of(s) if obs_of else s)).reshape(-1).astype(np.int64)
        s_next, reward, ended = model.step(s, a)
        ret[live] += reward
        cost[live] += model.cost[s, a]
        steps[live] += 1
        reached[live[ended]] = True
        done[live[ended]] = True
        state[live] = s_next
    return {"steps": steps, "return": ret, "cost": cost, "reached": reached}


def policy_table(world, policy: Policy) -> np.ndarray:
    """The policy's action in every state of a finite world, from one batched call."""
    states = np.arange(world.model.n_states)
    obs_of = getattr(world, "observation_of", None)
    return np.asarray(policy(obs_of(states) if obs_of else states)).reshape(-1).astype(np.int64)


def greedy_paths(model: FiniteModel, actions: np.ndarray, cap: int) -> np.ndarray:
    """Steps from every state to a goal following `actions[s]`; inf where the path loops or
    needs more than `cap` steps (the env's step cap, as the rollout)."""
    nxt, _, ends = model.step(np.arange(model.n_states), actions)
    steps = np.where(ends, 1.0, np.inf)
    # A deterministic policy is a functional graph: relaxing along it converges after as many
    # sweeps as the longest path to a goal; looping states stay inf.
    for _ in range(cap):
        new_steps = np.where(ends, 1.0, 1.0 + steps[nxt])
        if np.array_equal(new_steps, steps):
            break
        steps = new_steps
    steps[model.is_goal] = 0.0
    steps[steps > cap] = np.inf
    return steps


def follow(model: FiniteModel, actions: np.ndarray, starts: np.ndarray, cap: int) -> dict:
    """`rollout` on the action table `actions[s]`, no policy calls: the same steps, returns,
    costs and successes, bit for bit (each path's rewards are added in the episode's order)."""
    idx = np.arange(model.n_states)
    nxt, reward, ends = model.step(idx, actions)
    sums = (reward, model.cost[idx, actions])
    state = np.array(starts, dtype=np.int64)
    reached = model.is_goal[state].copy()
    steps, (ret, cost), arrived = _walk(nxt, ends, state[~reached], cap, sums)
    out = {"steps": np.zeros(len(state), dtype=np.int64), "return": np.zeros(len(state))}
    out["cost"] = np.zeros(len(state))
    out["steps"][~reached], out["return"][~reached], out["cost"][~reached] = steps, ret, cost
    reached[~reached] = arrived
    out["reached"] = reached
    return out


def _walk(nxt, ends, starts, cap, tables):
    """Follow the successor table `nxt` from each start for `cap` steps or until a step `ends`
    (None: never), summing each of `tables` (a value per state) along the way in step order.
    Returns (steps taken, [sum per table], whether it ended), one entry per start. Paths
    advance in blocks of doubling length, by jumps `nxt^(2^k)` (envs/FINITE.md)."""
    n = len(starts)
    state = np.array(starts, dtype=np.int64)
    steps = np.zeros(n, dtype=np.int64)
    sums = [np.zeros(n) for _ in tables]
    ended = np.zeros(n, dtype=bool)
    live = np.arange(n)
    jumps = [nxt]  # jumps[k] = nxt^(2^k)
    t, block = 0, FIRST_BLOCK
    while len(live) and t < cap:
        rows = min(block, cap - t, max(1, FOLLOW_CELLS // len(live)))
        path = np.empty((rows, len(live)), dtype=np.int64)
        path[0] = state[live]
        filled, k = 1, 0
        while filled < rows:
            if k == len(jumps):
                jumps.append(jumps[-1][jumps[-1]])
            m = min(filled, rows - filled)
            path[filled : filled + m] = jumps[k][path[:m]]
            filled, k = filled + m, k + 1
        if ends is None:
            hit = np.zeros(len(live), dtype=bool)
            length = np.full(len(live), rows)
        else:
            end = ends[path]
            hit = end.any(axis=0)
            length = np.where(hit, end.argmax(axis=0) + 1, rows)
        taken = np.arange(rows)[:, None] < length if hit.any() else None
        for total, values in zip(sums, tables, strict=True):
            block_values = values[path]
            if taken is not None:
                block_values = np.where(taken, block_values, 0.0)  # x + 0.0 == x
            total[live] = np.add.accumulate(np.vstack([total[live], block_values]), axis=0)[-1]
        steps[live] += length
        ended[live[hit]] = True
        state[live] = nxt[path[length - 1, np.arange(len(live))]]
        live = live[~hit]
        t, block = t + rows, 2 * block
    return steps, sums, ended


def optimum(world) -> dict:
    """The optimum from every start: steps (BFS), return along the cheapest path, and cost."""
    model: FiniteModel = world.model
    steps = shortest_steps(model)
    to_go = optimal_costs(model)
    # The optimal action table once, then its paths (`follow`: the rollout's sums, bit for bit).
    best = follow(model, toward_goal(model, to_go), model.starts, world.max_episode_steps)
    result = {
        "starts": [list(model.cell(s)) for s in model.starts],
        "optimal_steps": [int(steps[s]) for s in model.starts],
        "optimal_return": [float(r) for r in best["return"]],
    }
    if declared(world, "reports_cost"):
        result["optimal_cost"] = [float(to_go[s]) for s in model.starts]
    return result


class FiniteEvaluator:
    """DESIGN.md's maze metrics of policies on one finite world (`env` or the world itself),
    averaged over all starts, with the optimum computed once (`opt`, if the caller has it).

    Worlds of at most `TABLE_STATES` states, and policies that declare `tabulated = True` (a
    Q-table's: a batch of every state costs no more than the table) on any world, are scored on
    the policy's action table (`policy_table`, `follow`); the others by `rollout`. The numbers
    are the rollout's either way. `returns=False` (the tabular benchmark, which scores after
    every episode) leaves out `mean_return`: with many starts, paths that never arrive then
    cost no more than the sweeps of `greedy_paths`, instead of being followed to the step cap.
    """

    def __init__(self, env, opt: dict | None = None, returns: bool = True):
        self.world = finite_world(env)
        self.model: FiniteModel = self.world.model
        self.opt = opt or optimum(self.world)
        self.returns = returns
        self.starts = self.model.starts
        self.opt_steps = np.array(self.opt["optimal_steps"], dtype=np.float64)
        self.opt_cost = np.array(self.opt["optimal_cost"]) if "optimal_cost" in self.opt else None

    def paths(self, policy: Policy) -> dict[str, np.ndarray]:
        """Steps, return, cost and success from each start, as `rollout` gives them (no return
        where `returns` is off; with many starts, cost only where the path arrives)."""
        world, model, cap = self.world, self.model, self.world.max_episode_steps
        if model.n_states > TABLE_STATES and not getattr(policy, "tabulated", False):
            return rollout(world, policy, self.starts)
        actions = policy_table(world, policy)
        if len(self.starts) * MANY_STARTS < model.n_states:
            return follow(model, actions, self.starts, cap)
        # Many starts (the compound maze: every cell): sweeping all states finds who arrives;
        # only those are followed step by step (short paths), the others just summed to the cap.
        reached = np.isfinite(greedy_paths(model, actions, cap)[self.starts])
        run = follow(model, actions, self.starts[reached], cap)
        out = {"steps": np.full(len(self.starts), cap, dtype=np.int64), "reached": reached}
        out["steps"][reached] = run["steps"]
        out["cost"] = np.zeros(len(self.starts))
        out["cost"][reached] = run["cost"]
        if self.returns:
            out["return"] = np.zeros(len(self.starts))
            out["return"][reached] = run["return"]
            nxt, rew, _ = model.step(np.arange(model.n_states), actions)
            _, (ret,), _ = _walk(nxt, None, self.starts[~reached], cap, (rew,))
            out["return"][~reached] = ret
        return out

    def __call__(self, policy: Policy) -> dict:
        run = self.paths(policy)
        reached = run["reached"]
        # A start on a goal needs 0 steps, and a path of 0 steps from it is optimal: ratio 1.
        steps = run["steps"]
        ratio = np.where(
            reached, np.where(steps == 0, 1.0, self.opt_steps / np.maximum(steps, 1)), 0.0
        )
        metrics = {
            "success_rate": float(reached.mean()),
            "optimality_ratio": float(ratio.mean()),
            "mean_return": float(run["return"].mean()) if self.returns else None,
            "optimal_return": float(np.mean(self.opt["optimal_return"])),
            "mean_steps": float(run["steps"].mean()),
            "optimal_steps": float(self.opt_steps.mean()),
            "n_starts": len(self.starts),
        }
        if metrics["mean_return"] is None:
            del metrics["mean_return"]
        if self.opt_cost is not None:
            cost = run["cost"]
            free = (cost == 0) & (self.opt_cost == 0)  # a start on a goal: nothing to pay
            metrics["cost_ratio"] = float(
                np.where(
                    reached, np.where(free, 1.0, self.opt_cost / np.maximum(cost, 1e-12)), 0.0
                ).mean()
            )
        return metrics


def evaluate_finite(world, policy: Policy, opt: dict | None = None) -> dict:
    """DESIGN.md's maze metrics, averaged over all starts (`opt`: the world's `optimum`, when
    the caller has it already)."""
    return FiniteEvaluator(world, opt)(policy)


def declared(env, name: str):
    """What is declared of the world of `env` (any wrappers): its class's `family`, and from
    that family's record (envs/kinds.py) `evaluator_entry_point`, `optimum_entry_point`
    ("module:function", as `gym.register`) or `reports_cost`."""
    family = getattr(env, "unwrapped", env).family
    return family if name == "family" else getattr(KINDS[family], name)


def _load(entry_point: str):
    module, _, name = entry_point.partition(":")
    return getattr(importlib.import_module(module), name)


def world_evaluator(env) -> Callable[[Policy], dict]:
    """The evaluator of the world family `env` belongs to: policy -> metrics. Finite worlds
    score paths from every start against the shortest path (`FiniteEvaluator`, the optimum
    computed once: training evaluates many times)."""
    world = getattr(env, "unwrapped", env)
    return _load(declared(world, "evaluator_entry_point"))(world)


def world_optimum(env) -> dict:
    """`--optimum`: the optimum from every start, or the swing's reference amplitude."""
    world = getattr(env, "unwrapped", env)
    return _load(declared(world, "optimum_entry_point"))(world)
