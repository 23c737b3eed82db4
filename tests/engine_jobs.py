"""Jobs for tests/test_engine.py and tests/ray_engine_check.py: module-level, so that worker
processes (a ProcessPoolExecutor's or Ray's) can import them."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path


def job(spec: tuple[str, int, str]) -> int | list[str]:
    """`(kind, n, marker_dir)`: "ok" gives 2n; "raise" raises; "die" ends its worker process
    every time; "die-once" ends it the first time (a marker file remembers) and then gives 2n;
    "sockets" gives the local addresses of every listening socket (`ss`) while it runs."""
    kind, n, marker_dir = spec
    if kind == "sockets":
        out = subprocess.run(["ss", "-Hltun"], capture_output=True, text=True).stdout
        return [line.split()[4] for line in out.splitlines() if len(line.split()) > 4]
    if kind == "raise":
        raise ValueError(f"job {n} is bad")
    if kind == "die" or (kind == "die-once" and not (Path(marker_dir) / f"{n}").exists()):
        Path(marker_dir, f"{n}").touch()
        os._exit(3)
    return 2 * n
