"""Q-tables on disk: `qtable.npz` with the table and its shape check (never pickle)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from envs import atomic
from envs.errors import InputError

QTABLE_FILE = "qtable.npz"
BEST_QTABLE_FILE = "best_qtable.npz"  # the best evaluated table of the run


def new_qtable(n_states: int, n_actions: int, q_init: float) -> np.ndarray:
    value = float(q_init)
    if not np.isfinite(value):
        raise InputError(f"--hp q_init={q_init}: must be a finite number")
    return np.full((n_states, n_actions), value)


def save_qtable(
    run_dir: Path, q: np.ndarray, name: str = QTABLE_FILE, **extra: np.ndarray
) -> None:
    atomic.save_npz(Path(run_dir) / name, q=q, **extra)


def load_qtable(
    run_dir: Path, shape: tuple[int, int], name: str = QTABLE_FILE
) -> dict[str, np.ndarray]:
    path = Path(run_dir) / name
    if not path.is_file():
        raise InputError(f"{path}: no Q-table in this run")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"{path}: corrupt Q-table ({exc})") from None
    q = arrays.get("q")
    if q is None or q.shape != tuple(shape):
        got = None if q is None else q.shape
        raise InputError(f"{path}: Q-table shape {got} does not fit the world {tuple(shape)}")
    if not np.isfinite(q).all():
        raise InputError(f"{path}: Q-table holds NaN or infinite values")
    return arrays
