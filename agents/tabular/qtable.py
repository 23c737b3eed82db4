"""Q-tables on disk: `qtable.npz` with the table and its shape check (never pickle)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from agents import checkpoint
from agents.safe_load import load_npz
from safeio import atomic
from safeio.errors import InputError

QTABLE_FILE = "qtable.npz"
BEST_QTABLE_FILE = "best_qtable.npz"  # the best evaluated table of the run


class GreedyTable:
    """The greedy policy of a Q-table: `policy(obs) = Q[obs].argmax(-1)` (the first best
    action where several tie), for one observation or a batch.

    `tabulated = True` declares that a batch of every state costs no more than the table itself,
    so the evaluator scores it on its action table at any size (envs/evaluation.py)."""

    tabulated = True

    def __init__(self, q: np.ndarray):
        self.q = q

    def __call__(self, obs):
        return self.q[np.asarray(obs, dtype=np.int64)].argmax(axis=-1)


def new_qtable(n_states: int, n_actions: int, q_init: float) -> np.ndarray:
    value = float(q_init)
    if not np.isfinite(value):
        raise InputError(f"--hp q_init={q_init}: must be a finite number")
    return np.full((n_states, n_actions), value)


def save_qtable(run_dir: Path, q: np.ndarray, name: str = QTABLE_FILE, **extra: np.ndarray) -> None:
    atomic.save_npz(Path(run_dir) / name, q=q, **extra)


def load_qtable(
    run_dir: Path, shape: tuple[int, int], name: str = QTABLE_FILE
) -> dict[str, np.ndarray]:
    """The arrays of a Q-table file, `q` checked against the world's `shape`. The file may
    unpack to no more than the table, a checkpoint's state and a little slack."""
    path = Path(run_dir) / name
    limit = 8 * shape[0] * shape[1] + checkpoint.MAX_BYTES + 2**20
    arrays = load_npz(path, limit, "Q-table")
    q = arrays.get("q")
    if q is None or q.shape != tuple(shape) or q.dtype.kind != "f":
        got = None if q is None else f"{q.dtype} {q.shape}"
        raise InputError(f"{path}: Q-table {got} does not fit the world {tuple(shape)}")
    if not np.isfinite(q).all():
        raise InputError(f"{path}: Q-table holds NaN or infinite values")
    arrays["q"] = q.astype(np.float64)
    return arrays
