"""Shared test helpers: paths, an independent BFS, and a CLI runner."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import deque
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
ANCHORS = ROOT.parent / "shared" / "anchors"
MAZES = ROOT / "envs" / "mazes"
# Every wall-clock limit in the tests is a hang guard, never a timing (issue 38): a subprocess
# or a wait that runs past it is stuck, not slow. The suite must pass on a machine 4x slower
# with 4 busy processes beside it, where a test that takes 30 s idle can take minutes.
HANG_CEILING_S = 3600


def anchor(relative: str) -> Path:
    """A file of ../shared/anchors/, or skip the test when the reference data is absent."""
    path = ANCHORS / relative
    if not path.is_file():
        pytest.skip(f"reference data {path} not present")
    return path


def read_01_csv(path: Path) -> np.ndarray:
    """Independent reader for the reference study's plain 0/1 files: True = free."""
    rows = [
        line.replace(" ", "").split(",") for line in path.read_text().splitlines() if line.strip()
    ]
    return np.array([[tok == "0" for tok in row] for row in rows])


def bfs_block(free: np.ndarray, start=(0, 0), goal=None) -> int:
    """Fewest 4-neighbour moves from start to goal over free cells (-1 if unreachable)."""
    rows, cols = free.shape
    goal = goal or (rows - 1, cols - 1)
    dist = {start: 0}
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        if (r, c) == goal:
            return dist[(r, c)]
        for nr, nc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
            if 0 <= nr < rows and 0 <= nc < cols and free[nr, nc] and (nr, nc) not in dist:
                dist[(nr, nc)] = dist[(r, c)] + 1
                queue.append((nr, nc))
    return -1


def bfs_gym_maze(cells: np.ndarray) -> int:
    """Fewest moves from (0, 0) to (W-1, H-1) in a gym-maze array indexed [x, y]; a passage is
    open when either cell sets its bit (1 N, 2 E, 4 S, 8 W)."""
    width, height = cells.shape
    steps = {1: (0, -1), 2: (1, 0), 4: (0, 1), 8: (-1, 0)}
    opposite = {1: 4, 4: 1, 2: 8, 8: 2}
    goal = (width - 1, height - 1)
    dist = {(0, 0): 0}
    queue = deque([(0, 0)])
    while queue:
        x, y = queue.popleft()
        if (x, y) == goal:
            return dist[(x, y)]
        for bit, (dx, dy) in steps.items():
            nx, ny = x + dx, y + dy
            if not (0 <= nx < width and 0 <= ny < height) or (nx, ny) in dist:
                continue
            if cells[x, y] & bit or cells[nx, ny] & opposite[bit]:
                dist[(nx, ny)] = dist[(x, y)] + 1
                queue.append((nx, ny))
    return -1


def run_cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=HANG_CEILING_S
    )


def run_here(main, capsys, *argv: str) -> subprocess.CompletedProcess:
    """A CLI's `main(ARGV)` in this process (4 s less than a new interpreter for a DQN run):
    its exit code and output as run_cli gives them. Cases whose warnings or interpreter
    matter run as real processes."""
    from agents.cli.common import run_main

    try:
        code = run_main(main, list(argv))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess([main.__module__, *argv], code, out, err)


def unshare_works() -> bool:
    """Whether this machine can run a command in a private network namespace (root)."""
    import shutil

    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return False
    probe = subprocess.run(["unshare", "-n", "sh", "-c", "ip link set lo up"],
                           capture_output=True)  # fmt: skip
    return probe.returncode == 0


needs_loopback_namespace = pytest.mark.skipif(
    not unshare_works(), reason="needs `unshare -n` (root): Ray on loopback only"
)


def run_on_loopback(check: str, workdir: Path, timeout: int = HANG_CEILING_S) -> dict:
    """`python tests/CHECK WORKDIR` in a network namespace with only loopback up (Ray binds to
    127.0.0.1 there): the one JSON object it prints last. The check's own waits are ceilings
    too (HANG_CEILING_S in all)."""
    script = f"ip link set lo up; exec {sys.executable} {ROOT / 'tests' / check} {workdir}"
    proc = subprocess.run(["unshare", "-n", "sh", "-c", script], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def pytest_collection_modifyitems(session, config, items):
    """The slowest files first (`make bench-quick` runs every benchmark; the sweep on Ray): what
    they find shows within the first minutes, and a parallel run (`pytest -n 2`) starts on them."""
    slow = ("test_benchmarks.py", "test_sweep.py")
    items.sort(key=lambda item: 0 if item.path.name in slow else 1)
