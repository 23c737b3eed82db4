"""Exact solutions of a finite deterministic world: shortest paths, value and policy iteration.

All of them read the world's `FiniteModel` (its `P` table in array form). They must agree:
the BFS distance d(s) to the nearest goal, the Dijkstra cost, and the optimal values of value
iteration and policy iteration (for a constant step reward r and goal reward g,
V*(s) = r (1 - gamma^(d-1)) / (1 - gamma) + gamma^(d-1) g). The tests check it on generated mazes.
"""

from __future__ import annotations

import heapq

import numpy as np

from envs.finite import FiniteModel
from envs.jit import entry, njit

UNREACHABLE = -1


@entry
def _reverse_graph(next_state, is_goal):
    """The states one action away from each state, as CSR arrays: the predecessors of `t` are
    `preds[indptr[t]:indptr[t + 1]]` (nothing leaves a goal; staying put is no move)."""
    n_states, n_actions = next_state.shape
    indptr = np.zeros(n_states + 1, dtype=np.int64)
    for s in range(n_states):
        if not is_goal[s]:
            for a in range(n_actions):
                t = next_state[s, a]
                if t != s:
                    indptr[t + 1] += 1
    for t in range(n_states):
        indptr[t + 1] += indptr[t]
    preds = np.empty(indptr[n_states], dtype=np.int64)
    fill = indptr[:-1].copy()
    for s in range(n_states):
        if not is_goal[s]:
            for a in range(n_actions):
                t = next_state[s, a]
                if t != s:
                    preds[fill[t]] = s
                    fill[t] += 1
    return indptr, preds


@entry
def _bfs(indptr, preds, goals, n_states):
    """Breadth-first search from the goals over the reverse graph: distances, -1 unreached."""
    dist = np.full(n_states, -1, dtype=np.int64)
    queue = np.empty(n_states, dtype=np.int64)
    head, tail = 0, 0
    for g in goals:
        if dist[g] == -1:
            dist[g] = 0
            queue[tail] = g
            tail += 1
    while head < tail:
        s = queue[head]
        head += 1
        for k in range(indptr[s], indptr[s + 1]):
            p = preds[k]
            if dist[p] == -1:
                dist[p] = dist[s] + 1
                queue[tail] = p
                tail += 1
    return dist


def shortest_steps(model: FiniteModel) -> np.ndarray:
    """Fewest actions from each state to a goal (BFS backwards from the goals); -1 if none."""
    next_state = np.ascontiguousarray(model.next_state, dtype=np.int64)
    indptr, preds = _reverse_graph(next_state, np.asarray(model.is_goal, dtype=np.bool_))
    goals = np.asarray(model.goals, dtype=np.int64)
    return _bfs(indptr, preds, goals, model.n_states)


@entry
def _closes_a_cycle(u, v, n_states):
    """Whether the undirected edges (u[i], v[i]) hold a cycle (union-find, path halving)."""
    parent = np.arange(n_states)
    for i in range(len(u)):
        a, b = u[i], v[i]
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        while parent[b] != b:
            parent[b] = parent[parent[b]]
            b = parent[b]
        if a == b:
            return True  # this edge joins two states already joined
        parent[a] = b
    return False


def has_loops(model: FiniteModel) -> bool:
    """Whether two states are joined by more than one route: the graph of moves between
    distinct states (taken both ways) has a cycle."""
    n = model.n_states
    moving = model.next_state != np.arange(n)[:, None]
    s, a = np.nonzero(moving)
    t = model.next_state[s, a]
    keys = np.sort(np.minimum(s, t).astype(np.int64) * n + np.maximum(s, t))
    if len(keys) == 0:
        return False
    keys = keys[np.concatenate([[True], keys[1:] != keys[:-1]])]  # each pair once
    return bool(_closes_a_cycle(keys // n, keys % n, n))


def cheapest_costs(model: FiniteModel) -> np.ndarray:
    """Least total action cost from each state to a goal (Dijkstra backwards); inf if none."""
    best = np.full(model.n_states, np.inf)
    heap = [(0.0, int(g)) for g in model.goals]
    # Edge costs of the reverse graph: the cheapest action from s that lands on s'.
    into: list[list[tuple[int, float]]] = [[] for _ in range(model.n_states)]
    for s in range(model.n_states):
        if model.is_goal[s]:
            continue
        for a in range(model.n_actions):
            t = int(model.next_state[s, a])
            if t != s:
                into[t].append((s, float(model.cost[s, a])))
    while heap:
        c, s = heapq.heappop(heap)
        if c >= best[s]:
            continue
        best[s] = c
        for p, w in into[s]:
            if c + w < best[p]:
                heapq.heappush(heap, (c + w, p))
    return best


def model_arrays(model: FiniteModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The model's next states, rewards and terminations as the compiled kernels take them."""
    return (
        np.ascontiguousarray(model.next_state, dtype=np.int64),
        np.ascontiguousarray(model.reward, dtype=np.float64),
        np.ascontiguousarray(model.terminated, dtype=np.bool_),
    )


def q_from_v(model: FiniteModel, v: np.ndarray, gamma: float) -> np.ndarray:
    """One Bellman backup: Q(s, a) = r(s, a) + gamma * V(s') (0 after termination)."""
    return model.reward + gamma * np.where(model.terminated, 0.0, v[model.next_state])


def value_iteration(
    model: FiniteModel, gamma: float, tol: float = 0.0, max_iters: int = 1_000_000
) -> tuple[np.ndarray, np.ndarray, int]:
    """Value iteration, V(s) <- max_a [r + gamma V(s')], until no value changes by more than
    `tol`; returns (V, Q, sweeps).

    Gauss-Seidel sweeps (Sutton and Barto, 4.5) in the order of each state's distance to a goal
    (BFS; states that reach none last), each backup reading the values already updated in the
    sweep: the goal's news crosses the whole maze in one sweep instead of one step per
    iteration, and the discounted step penalties settle in a few sweeps whatever gamma. The
    default tol = 0 iterates to the floating-point fixed point (a looser tolerance stops too early
    on long mazes: the goal moves a value d moves away by about gamma^d, 4e-13 for gym-maze's
    100x100 at gamma 0.99). A 999x999 maze takes seconds; sweeping every state at once, one step
    of news per sweep, took 159 s.
    """
    steps = shortest_steps(model)
    order = np.argsort(np.where(steps < 0, np.iinfo(np.int64).max, steps), kind="stable")
    v = np.zeros(model.n_states)
    sweeps = _gauss_seidel(*model_arrays(model), order, v, float(gamma), float(tol), int(max_iters))
    return v, q_from_v(model, v, gamma), sweeps


@entry
def _gauss_seidel(next_state, reward, terminated, order, v, gamma, tol, max_iters):
    """Sweeps of in-place backups over `order` until the largest change is <= tol."""
    for sweep in range(1, max_iters + 1):
        largest = 0.0
        for s in order:
            best = -np.inf
            for a in range(next_state.shape[1]):
                q = reward[s, a] if terminated[s, a] else reward[s, a] + gamma * v[next_state[s, a]]
                if q > best:
                    best = q
            change = abs(best - v[s])
            if change > largest:
                largest = change
            v[s] = best
        if largest <= tol:
            return sweep
    return max_iters


def evaluate_deterministic_policy(
    model: FiniteModel, policy: np.ndarray, gamma: float
) -> np.ndarray:
    """Solve V = r_pi + gamma V(next_pi) exactly for a deterministic policy.

    In a deterministic world a policy makes each state point to one successor, so the linear
    system is solved by pointer jumping (`_policy_values`): after k rounds, (acc, disc, ptr)
    sum the discounted rewards over the next 2^k steps, hold the discount left and the state
    reached. The discount left falls to zero (gamma^(2^k), or 0 once an episode terminates)
    within ~60 rounds.
    """
    policy = np.ascontiguousarray(policy, dtype=np.int64)
    return _evaluate_policy(*model_arrays(model), float(gamma), policy)


@entry
def _evaluate_policy(next_state, reward, terminated, gamma, policy):
    return _policy_values(next_state, reward, terminated, gamma, policy)


@njit
def _policy_values(next_state, reward, terminated, gamma, policy):
    """`evaluate_deterministic_policy`'s pointer jumping, on the model's arrays."""
    n = next_state.shape[0]
    ptr, nxt = np.empty(n, np.int64), np.empty(n, np.int64)
    acc, disc = np.empty(n), np.empty(n)
    new_acc, new_disc = np.empty(n), np.empty(n)
    for s in range(n):
        a = policy[s]
        ptr[s] = next_state[s, a]
        acc[s] = reward[s, a]
        disc[s] = 0.0 if terminated[s, a] else gamma
    for _ in range(128):
        if disc.max() * max(1.0, np.abs(acc).max()) < 1e-300:
            break
        for s in range(n):
            new_acc[s] = acc[s] + disc[s] * acc[ptr[s]]
            new_disc[s] = disc[s] * disc[ptr[s]]
            nxt[s] = ptr[ptr[s]]
        acc, new_acc = new_acc, acc
        disc, new_disc = new_disc, disc
        ptr, nxt = nxt, ptr
    return acc


def policy_iteration(
    model: FiniteModel, gamma: float, max_iters: int = 100_000
) -> tuple[np.ndarray, np.ndarray, int]:
    """Alternate exact policy evaluation and greedy improvement until the policy is stable.

    Starts from the all-zeros policy; improvement keeps the current action unless another is
    better by more than rounding (a few ulps of V), so the loop cannot cycle between equal
    actions, yet still sees the gamma^d-sized gains of long mazes. Returns (V, policy, iters).
    Evaluation and improvement run in one compiled loop (`_policy_iteration`): from the
    all-zeros policy a maze takes about as many iterations as its longest path has moves
    (1,553 on a 241x241 block maze), each a few passes over the states.
    """
    policy = np.zeros(model.n_states, dtype=np.int64)
    v = np.zeros(model.n_states)
    iters = _policy_iteration(*model_arrays(model), float(gamma), int(max_iters), policy, v)
    return v, policy, iters


@entry
def _policy_iteration(next_state, reward, terminated, gamma, max_iters, policy, v):
    """`policy_iteration`'s loop, in place on `policy` and `v`; the improvement does what
    `q_from_v` and an argmax would, in the same order, so the same floats."""
    n_actions = next_state.shape[1]
    eps16 = 16 * np.finfo(np.float64).eps
    for it in range(1, max_iters + 1):
        v[:] = _policy_values(next_state, reward, terminated, gamma, policy)
        changed = False
        for s in range(len(v)):  # greedy improvement, kept unless better by more than rounding
            best, best_q, current = 0, -np.inf, 0.0
            for a in range(n_actions):
                q = reward[s, a] + gamma * (0.0 if terminated[s, a] else v[next_state[s, a]])
                if q > best_q:
                    best, best_q = a, q
                if a == policy[s]:
                    current = q
            if best_q > current + eps16 * max(abs(v[s]), 1e-300):
                policy[s] = best
                changed = True
        if not changed:
            return it
    return max_iters
