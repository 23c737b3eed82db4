"""Score a policy of a finite world against the world's optimum, from every start.

A policy is a function from observations to actions that also takes a batch (an array of
observations gives an array of actions): `Q[s].argmax(-1)` and SB3's `predict` both do. The
rollout is the episode the environment itself would run: from each start until a goal or the
step cap (`max_episode_steps`), all starts at once.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from envs.finite import FiniteModel
from envs.planning import cheapest_costs, shortest_steps

Policy = Callable[[np.ndarray], np.ndarray]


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
        ret[live] += model.reward[s, a]
        cost[live] += model.cost[s, a]
        steps[live] += 1
        ended = model.terminated[s, a]
        reached[live[ended]] = True
        done[live[ended]] = True
        state[live] = model.next_state[s, a]
    return {"steps": steps, "return": ret, "cost": cost, "reached": reached}


def optimum(world) -> dict:
    """The optimum from every start: steps (BFS), return along the cheapest path, and cost."""
    model: FiniteModel = world.model
    steps = shortest_steps(model)
    to_go = optimal_costs(model)
    best = rollout(world, lambda s: toward_goal(model, to_go)[s], model.starts)
    result = {
        "starts": [list(model.cell(s)) for s in model.starts],
        "optimal_steps": [int(steps[s]) for s in model.starts],
        "optimal_return": [float(r) for r in best["return"]],
    }
    if getattr(world, "reports_cost", False):
        result["optimal_cost"] = [float(to_go[s]) for s in model.starts]
    return result


def evaluate_finite(world, policy: Policy, opt: dict | None = None) -> dict:
    """DESIGN.md's maze metrics, averaged over all starts (`opt`: the world's `optimum`, when
    the caller has it already)."""
    model: FiniteModel = world.model
    opt = opt or optimum(world)
    run = rollout(world, policy, model.starts)
    reached = run["reached"]
    opt_steps = np.array(opt["optimal_steps"], dtype=np.float64)
    ratio = np.where(reached, opt_steps / np.maximum(run["steps"], 1), 0.0)
    metrics = {
        "success_rate": float(reached.mean()),
        "optimality_ratio": float(ratio.mean()),
        "mean_return": float(run["return"].mean()),
        "optimal_return": float(np.mean(opt["optimal_return"])),
        "mean_steps": float(run["steps"].mean()),
        "optimal_steps": float(opt_steps.mean()),
        "n_starts": len(model.starts),
    }
    if "optimal_cost" in opt:
        opt_cost = np.array(opt["optimal_cost"])
        metrics["cost_ratio"] = float(
            np.where(reached, opt_cost / np.maximum(run["cost"], 1e-12), 0.0).mean()
        )
    return metrics


def world_evaluator(env) -> Callable[[Policy], dict]:
    """The evaluator of the world family `env` belongs to: policy -> metrics.

    Finite worlds score paths from every start against the shortest path; the swing scores the
    amplitude of one deterministic episode against its reference pumping controller."""
    world = finite_world(env)
    if world is not None:
        opt = optimum(world)  # once: training evaluates the same world many times
        return lambda policy: evaluate_finite(world, policy, opt)
    from envs.swing_control import evaluate_swing_policy

    kwargs = dict(env.unwrapped.spec.kwargs)

    def evaluate_swing(policy: Policy) -> dict:
        metrics = evaluate_swing_policy(policy, **kwargs)
        metrics["mean_return"] = metrics.pop("mean_reward")
        return metrics

    return evaluate_swing


def world_optimum(env) -> dict:
    """`--optimum`: the optimum from every start, or the swing's reference amplitude."""
    world = finite_world(env)
    if world is not None:
        return optimum(world)
    from envs.swing_control import reference_amplitude

    return reference_amplitude(**env.unwrapped.spec.kwargs)
