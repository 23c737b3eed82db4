"""Atomic file writes: write a temporary file beside the target, then rename it into place.

A reader (or a crash, or Ctrl-C) never sees half a file: the target is either the old version
or the new one. SIGINT and SIGTERM are held while a file is written and renamed (in the main
thread, where Python runs its signal handlers), then delivered: Ctrl-C never lands inside a
save.
"""

from __future__ import annotations

import _signal
import io
import json
import os
import signal
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import yaml

HELD_SIGNALS = (int(signal.SIGINT), int(signal.SIGTERM))


@contextmanager
def signals_held() -> Iterator[None]:
    """Run the block with SIGINT/SIGTERM recorded instead of handled, then hand each one
    received to the handler that was in place (Ctrl-C raises KeyboardInterrupt after the
    block). Outside the main thread signals cannot be handled anyway: nothing changes.
    (`_signal`, the C module under `signal`, because `signal.signal`'s enum conversions cost
    6 us a call, and the compiled loops hold signals for every call: `envs/jit.py`.)"""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []
    previous = {s: _signal.getsignal(s) for s in HELD_SIGNALS}
    for s in HELD_SIGNALS:
        _signal.signal(s, lambda signum, frame: received.append(signum))
    try:
        yield
    finally:
        for s, handler in previous.items():
            _signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        for s in dict.fromkeys(received):
            handler = previous[s]
            if callable(handler):
                handler(s, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(s)  # the default action, now that the file is whole


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    path = Path(path)
    with signals_held():
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give what open() would
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def write_text(path: str | os.PathLike, text: str) -> None:
    write_bytes(path, text.encode())


def save_npz(path: str | os.PathLike, **arrays: np.ndarray) -> None:
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    write_bytes(path, buffer.getvalue())


def write_yaml(path: str | os.PathLike, data: dict) -> None:
    """`data` as YAML (keys in their order), atomically."""
    write_text(path, yaml.safe_dump(data, sort_keys=False))


def write_json(path: str | os.PathLike, data: dict) -> None:
    """`data` as indented JSON with a final newline, atomically."""
    write_text(path, json.dumps(data, indent=2) + "\n")
