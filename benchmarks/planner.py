"""The shipped maze planner (checkpoints/pretrained/maze-planner) on maze kinds the project's
generators do not make (benchmarks/maze_kinds.py: recursive division, braided Prim, spirals,
long corridors, open arenas with several goals, many starts), sizes 11, 21, 41 and 101:
optimality against BFS, success, seconds to plan, and `evaluate.py --env` with its start-up.

    .venv/bin/python -m benchmarks.planner            # 10 per kind and size, and 999x999 (~1 min)
    .venv/bin/python -m benchmarks.planner --quick    # 1 maze per kind, sizes 11 and 41

Every maze is written as a character file and played as a user would play it: `play_elsewhere`
(what `evaluate.py RUN --env maze:FILE` runs) from every start; the optimum is the world's BFS.
`plan_seconds` is the planner's propagation and greedy table for the maze (the policy's
construction), timed in this process. Writes benchmarks/results/planner.md and .json.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.common import ROOT, Target, machine_lines, write_results
from benchmarks.maze_kinds import KINDS, make, marked_csv

RUN = ROOT / "checkpoints" / "pretrained" / "maze-planner"
SIZES, QUICK_SIZES = (11, 21, 41, 101), (11, 41)
SEEDS, QUICK_SEEDS = 10, 1
# The benchmark's mazes: seeds 1000 + k (the tests use seeds 0-2 of the same generators).
SEED_BASE = 1000
STARTUP_KINDS = ("corridors", "spiral", "many_starts")  # the longest plans, the most starts
SCALE_SIZE = 999  # full runs only: beyond the targets' sizes, near the loader's 2^20 cells


def play_all(sizes, seeds: int, folder: Path) -> list[dict]:
    from agents.runs.play_maze import play_elsewhere
    from agents.runs.training import load_run

    config, _, learner = load_run(RUN)
    rows = []
    for n in sizes:
        for kind in KINDS:
            for k in range(seeds):
                path = folder / f"{kind}-{n}-{k}.txt"
                path.write_text(marked_csv(*make(kind, n, SEED_BASE + k)))
                metrics, _, _ = play_elsewhere(config, learner, f"maze:{path}")
                rows.append({"kind": kind, "size": n, "seed": SEED_BASE + k, **metrics})
            print(f"{n}x{n} {kind} done", flush=True)
    return rows


def startup_runs(folder: Path, n: int) -> list[dict]:
    """`evaluate.py RUN --env maze:FILE --json` as a new process, wall time with start-up."""
    runs = []
    for kind in STARTUP_KINDS:
        path = folder / f"startup-{kind}-{n}.txt"
        path.write_text(marked_csv(*make(kind, n, SEED_BASE)))
        argv = [sys.executable, "evaluate.py", str(RUN), "--env", f"maze:{path}", "--json"]
        started = time.perf_counter()
        proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, check=True)
        seconds = time.perf_counter() - started
        metrics = json.loads(proc.stdout)
        runs.append({"kind": kind, "size": n, "seconds": seconds, **metrics})
    return runs


def scale_runs(folder: Path) -> list[dict]:
    """The longest detours the loader allows room for: 999x999 serpentine and spiral."""
    from agents.runs.play_maze import play_elsewhere
    from agents.runs.training import load_run

    config, _, learner = load_run(RUN)
    runs = []
    for kind in ("corridors", "spiral"):
        path = folder / f"scale-{kind}-{SCALE_SIZE}.txt"
        path.write_text(marked_csv(*make(kind, SCALE_SIZE, 0)))
        metrics, _, _ = play_elsewhere(config, learner, f"maze:{path}")
        runs.append({"kind": kind, "size": SCALE_SIZE, **metrics})
        print(f"{SCALE_SIZE}x{SCALE_SIZE} {kind} done", flush=True)
    return runs


def table(rows: list[dict]) -> list[str]:
    lines = [
        "| size | kind | mazes | optimal (ratio 1.0) | success | starts | optimal steps "
        "(largest mean) | plan s (mean) | plan s (max) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for n in sorted({r["size"] for r in rows}):
        for kind in KINDS:
            group = [r for r in rows if r["size"] == n and r["kind"] == kind]
            optimal = sum(r["optimality_ratio"] == 1.0 for r in group)
            success = statistics.mean(r["success_rate"] for r in group)
            plans = [r["plan_seconds"] for r in group]
            lines.append(
                f"| {n}x{n} | {kind} | {len(group)} | {optimal}/{len(group)} | "
                f"{100 * success:.0f} % | {sum(r['n_starts'] for r in group)} | "
                f"{max(r['optimal_steps'] for r in group):.0f} | {statistics.mean(plans):.4f} | "
                f"{max(plans):.4f} |"
            )
    return lines


def size_table(rows: list[dict]) -> list[str]:
    """One line per size: every kind together (docs/PLANNER.md quotes it)."""
    lines = [
        "| size | mazes | optimal (ratio 1.0 from every start) | success | starts "
        "| longest optimum (moves) | plan s, max |",
        "|---|---|---|---|---|---|---|",
    ]
    for n in sorted({r["size"] for r in rows}):
        group = [r for r in rows if r["size"] == n]
        optimal = sum(r["optimality_ratio"] == 1.0 for r in group)
        success = statistics.mean(r["success_rate"] for r in group)
        lines.append(
            f"| {n}x{n} | {len(group)} | {optimal}/{len(group)} | {100 * success:.0f} % | "
            f"{sum(r['n_starts'] for r in group):,} | "
            f"{max(r['optimal_steps'] for r in group):,.0f} | "
            f"{max(r['plan_seconds'] for r in group):.4f} |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="1 maze per kind, sizes 11 and 41")
    args = parser.parse_args(argv)
    sizes, seeds = (QUICK_SIZES, QUICK_SEEDS) if args.quick else (SIZES, SEEDS)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        rows = play_all(sizes, seeds, Path(tmp))
        startup = startup_runs(Path(tmp), max(sizes))
        scale = [] if args.quick else scale_runs(Path(tmp))
    elapsed = time.perf_counter() - started
    optimal = sum(r["optimality_ratio"] == 1.0 for r in rows) / len(rows)
    success = min(r["success_rate"] for r in rows)
    plan_max = {n: max(r["plan_seconds"] for r in rows if r["size"] == n) for n in sizes}
    slowest = max(startup, key=lambda r: r["seconds"])
    targets = [
        Target("mazes solved optimally from every start (ratio 1.0)", ">= 99 %",
               f"{100 * optimal:.1f} % of {len(rows)}", optimal >= 0.99),
        Target("success from every start", "100 %", f"{100 * success:.0f} % (worst maze)",
               success == 1.0),
    ]  # fmt: skip
    for n, limit in ((41, 0.2), (101, 2.0)):
        if n in plan_max:
            targets.append(Target(f"planning a {n}x{n} maze (slowest)", f"<= {limit} s",
                                  f"{plan_max[n]:.3f} s", plan_max[n] <= limit))  # fmt: skip
    targets.append(Target(
        f"`evaluate.py RUN --env maze:FILE --json` on {max(sizes)}x{max(sizes)}, start-up "
        "included (slowest)", "<= 30 s",
        f"{slowest['seconds']:.1f} s ({slowest['kind']})", slowest["seconds"] <= 30.0,
    ))  # fmt: skip
    command = "python -m benchmarks.planner" + (" --quick" if args.quick else "")
    summary = ["| what | target | measured | met |", "|---|---|---|---|"] + [
        f"| {t.what} | {t.target} | {t.measured} | {'yes' if t.met else 'no'} |" for t in targets
    ]
    startup_lines = ["| maze | starts | optimality | wall s (new process) |", "|---|---|---|---|"]
    startup_lines += [
        f"| {r['kind']} {r['size']}x{r['size']} | {r['n_starts']} | {r['optimality_ratio']:.3f} | "
        f"{r['seconds']:.2f} |"
        for r in startup
    ]
    scale_lines = ["| maze | optimal steps | optimality | plan s |", "|---|---|---|---|"]
    scale_lines += [
        f"| {r['kind']} {r['size']}x{r['size']} | {r['optimal_steps']:,.0f} | "
        f"{r['optimality_ratio']:.3f} | {r['plan_seconds']:.2f} |"
        for r in scale
    ]
    text = "\n\n".join(
        [
            f"# Maze planner on foreign mazes{' (quick)' if args.quick else ''}",
            f"Written by `{command}` in {elapsed:.0f} s: the shipped run "
            f"`checkpoints/pretrained/maze-planner` played zero-shot on {len(rows)} mazes "
            f"({seeds} per kind and size, seeds {SEED_BASE}-{SEED_BASE + seeds - 1} of "
            "benchmarks/maze_kinds.py; `spiral` and `corridors` are one layout per size in 8 "
            "orientations, so seeds repeat layouts), every start of each, against the world's "
            "BFS. Planning times are of one process on a shared machine (2 cores).",
            "\n".join(summary),
            "## Per size",
            "\n".join(size_table(rows)),
            "## Per size and kind",
            "\n".join(table(rows)),
            "## evaluate.py with its start-up",
            "\n".join(startup_lines),
            *(["## Beyond the targets: 999x999", "\n".join(scale_lines)] if scale else []),
            "## Machine",
            "\n".join(machine_lines()),
        ]
    )
    write_results("planner", args.quick, text, targets, command, elapsed,
                  mazes=rows, startup=startup, scale=scale)  # fmt: skip
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
