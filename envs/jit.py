"""numba's `njit` (cached), or the plain Python function where numba is missing: the compiled
loops of `envs.planning` and `agents.td_kernels` then run in Python, slower but the same."""

from __future__ import annotations

try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency
    numba = None


def njit(func):
    """`func` compiled by numba (cached on disk), or `func` itself without numba."""
    return numba.njit(cache=True)(func) if numba is not None else func
