"""numba's `njit` (cached), or the plain Python function where numba is missing: the compiled
loops of `envs.planning` and `agents.tabular.td_kernels` then run in Python, slower but the same.

`entry` is for the compiled functions Python calls (not those called from compiled code): it
holds Ctrl-C and SIGTERM for each call and delivers them when the call returns, because two
numba 0.68 faults turn a signal inside a call into something worse than KeyboardInterrupt:

- numba unboxes a `np.random.Generator` argument by calling `ctypes.cast`, Python code in
  which the signal's handler runs; if it raises, numba goes on with the NULL result and the
  process dies (double free or segfault; CI saw `train.py` die of SIGSEGV on Ctrl-C);
- a KeyboardInterrupt raised while numba compiles lands in llvmlite's cache callback, which
  prints "Exception ignored" and drops it: the run goes on as if no Ctrl-C had come.

So Ctrl-C arrives when the call returns: the callers keep their calls short (td_kernels'
`BATCH_STEPS`), and a first, compiling call holds it for a few seconds.
"""

from __future__ import annotations

import functools

from safeio.atomic import signals_held

try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency
    numba = None


def njit(func):
    """`func` compiled by numba (cached on disk), or `func` itself without numba."""
    return numba.njit(cache=True)(func) if numba is not None else func


def entry(func):
    """`njit(func)` for calls from Python, each with Ctrl-C / SIGTERM held until it returns;
    `func` itself without numba (a Python loop must stay interruptible)."""
    if numba is None:  # pragma: no cover - numba is a dependency
        return func
    kernel = njit(func)

    @functools.wraps(func)
    def held(*args, **kwargs):
        with signals_held():
            return kernel(*args, **kwargs)

    return held
