"""A table trained holding each command until its state changed (`hold_until_change`), run
by the exported controller as trained and with `swingmaze_controller.load(DIR, hold=False)`
(deciding at every call), in `benchmarks.robot`'s seated cells: model error 0 / +-10 / +-20 %
x noise off / on x delays 0-300 ms x evaluation seeds 0-2, told the delay; the median of the
seeds per cell (envs/ROBOT-TARGETS.md, part D).

    python -m benchmarks.robot_hold [MODE:EXPORT_DIR]   # default: the shipped seated nao table

Prints a Markdown table; no report of its own (a helper, benchmarks/registry.py).
"""

from __future__ import annotations

import os
import statistics
import sys
from pathlib import Path

from benchmarks.common import RESULTS
from benchmarks.engine import run_all

DEFAULT = ("rotational", RESULTS / "robot_policies" / "bqsa-rotational-nao-s0")
DELAYS_MS = (0, 100, 200, 300)
ERRORS = (0.0, 0.1, 0.2)
SEEDS = (0, 1, 2)


def one_cell(job) -> float:
    """One 600 s episode's settled amplitude (deg): a cell of `benchmarks.robot`'s grid."""
    from benchmarks.robot import world_options
    from benchmarks.robot_common import export_amplitude

    mode, export, hold, delay_ms, error, noise, seed = job
    options = world_options(delay_ms, error, noise)
    return export_amplitude(export, mode, options, seed, 600.0, delay_s=delay_ms / 1000, hold=hold)


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    mode, export = DEFAULT
    if args:
        mode, _, path = args[0].partition(":")
        if len(args) > 1 or mode not in ("rotational", "parametric") or not Path(path).is_dir():
            print(f"error: {' '.join(args)}: expected one MODE:EXPORT_DIR", file=sys.stderr)
            return 2
        export = Path(path)
    cells = [(error, noise, d) for error in ERRORS for noise in (False, True) for d in DELAYS_MS]
    jobs = [(mode, str(export), hold, d, error, noise, seed)
            for hold in (None, False) for error, noise, d in cells for seed in SEEDS]  # fmt: skip
    values = iter(run_all(one_cell, jobs, 2, "episodes"))
    medians = {hold: [statistics.median(next(values) for _ in SEEDS) for _ in cells]
               for hold in (None, False)}  # fmt: skip
    shown = os.path.relpath(export) if Path(export).is_absolute() else export
    print(f"`python -m benchmarks.robot_hold {mode}:{shown}`, median of seeds 0-2, deg:\n")
    print("| model error | noise | delay | as trained (held) | hold=False |")
    print("|---|---|---|---|---|")
    for (error, noise, d), held, free in zip(cells, medians[None], medians[False], strict=True):
        print(f"| +-{error:.0%} | {'on' if noise else 'off'} | {d} ms | {held:.2f} | {free:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
