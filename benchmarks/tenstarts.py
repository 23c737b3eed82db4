"""PPO with its default preset on mazes with ten start cells (issue 38, item 5).

    python -m benchmarks.tenstarts --split tune     # the mazes and seeds to tune a preset on
    python -m benchmarks.tenstarts --split check    # other mazes, other seeds: nobody tuned here
    python -m benchmarks.tenstarts --write DIR      # only write both splits' maze files
    python -m benchmarks.tenstarts --split tune --mazes NAME --seeds 0 --tag T --hp KEY=VALUE
                                                    # a variant, its runs under <split>-T/

Each maze is a file a user would draw: a wall border, ten `S` cells and one `G`, drawn from
`envs.generators` (perfect mazes, perfect mazes with loops, a random maze, open rooms) with
generator seeds disjoint per split. Each run is `python train.py --algo ppo --env maze:FILE
--seed S`, a subprocess, so its wall seconds and CPU seconds (user + sys, from the children's
rusage) are its own. The final optimality ratio is eval.json's. Runs go under
benchmarks/results/runs/tenstarts/ (git-ignored); the rows are printed and, for a whole split
with the defaults, written to benchmarks/results/tenstarts-<split>.json.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from envs.generators import (
    marked_csv,
    perfect_maze,
    random_free_cells,
    random_maze,
    room_maze,
)
from safeio import atomic

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"
N_STARTS = 10
# (name, generator, arguments): sizes are the file's (the border adds two), 11 to 31 a side.
MAZES = {
    "tune": (
        ("perfect-11x11-10s", perfect_maze, {"rows": 9, "cols": 9}),
        ("loops-13x13-10s", perfect_maze, {"rows": 11, "cols": 11, "extra_openings": 8}),
        ("perfect-15x15-10s", perfect_maze, {"rows": 13, "cols": 13, "method": "prim"}),
        ("loops-21x21-10s", perfect_maze, {"rows": 19, "cols": 19, "extra_openings": 20}),
        ("perfect-25x25-10s", perfect_maze, {"rows": 23, "cols": 23}),
        ("room-15x15-10s", room_maze, {"rows": 13, "cols": 13}),
        ("perfect-31x31-10s", perfect_maze, {"rows": 29, "cols": 29}),
        ("loops-31x31-10s-b", perfect_maze, {"rows": 29, "cols": 29, "extra_openings": 40}),
        ("loops-27x27-10s", perfect_maze, {"rows": 25, "cols": 25, "extra_openings": 34}),
    ),
    "check": (
        ("perfect-13x13-10s", perfect_maze, {"rows": 11, "cols": 11}),
        ("loops-15x15-10s", perfect_maze, {"rows": 13, "cols": 13, "extra_openings": 12}),
        ("random-12x12-10s", random_maze, {"rows": 10, "cols": 10, "density": 0.3}),
        ("loops-25x25-10s", perfect_maze, {"rows": 23, "cols": 23, "extra_openings": 30}),
        ("prim-21x21-10s", perfect_maze, {"rows": 19, "cols": 19, "method": "prim"}),
        ("room-13x17-10s", room_maze, {"rows": 11, "cols": 15}),
        ("loops-31x31-10s", perfect_maze, {"rows": 29, "cols": 29, "extra_openings": 40}),
    ),
}  # fmt: skip
GENERATOR_SEEDS = {"tune": 38_100, "check": 38_200}
RUN_SEEDS = {"tune": (0, 1), "check": (2, 3)}


def ten_start_mazes(split: str) -> dict[str, str]:
    """name -> maze file text: ten `S` cells and one `G` on free cells of a bordered maze."""
    out = {}
    for k, (name, generator, args) in enumerate(MAZES[split]):
        seed = GENERATOR_SEEDS[split] + k
        free = generator(**args, seed=seed)
        rng = np.random.default_rng(seed + 7)
        goals = random_free_cells(free, 1, rng)
        starts = random_free_cells(free, N_STARTS, rng, avoid=goals)
        out[name] = marked_csv(free, starts, goals, border=True)
    return out


def write_mazes(split: str, folder: Path) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, text in ten_start_mazes(split).items():
        paths[name] = folder / f"{name}.csv"
        atomic.write_text(paths[name], text)
    return paths


def run_one(path: Path, seed: int, run_dir: Path, extra: list[str]) -> dict:
    """One `train.py` subprocess: final optimality ratio, wall and CPU seconds."""
    argv = [sys.executable, "train.py", "--algo", "ppo", "--env", f"maze:{path}",
            "--seed", str(seed), "--run-dir", str(run_dir), *extra]  # fmt: skip
    shutil.rmtree(run_dir, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    result = {"exit": proc.returncode, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1)}
    if proc.returncode == 0:
        record = json.loads((run_dir / "eval.json").read_text())
        result["optimality_ratio"] = record["optimality_ratio"]
        result["steps"] = record.get("timesteps", record.get("steps"))
    else:
        result["stderr"] = proc.stderr.strip().splitlines()[-1:]
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", choices=sorted(MAZES), default="check")
    parser.add_argument("--seeds", type=int, nargs="+", help="run seeds (default: the split's)")
    parser.add_argument("--mazes", nargs="+", help="maze names (default: the split's)")
    parser.add_argument("--write", type=Path, help="only write both splits' maze files here")
    parser.add_argument("--hp", nargs="*", default=[], help="passed to train.py --hp")
    parser.add_argument("--tag", default="", help="run folder suffix, to keep variants apart")
    args = parser.parse_args(argv)
    if args.write is not None:
        for split in MAZES:
            write_mazes(split, args.write / split)
        return 0
    unknown = sorted(set(args.mazes or ()) - {name for name, _, _ in MAZES[args.split]})
    if unknown:
        names = ", ".join(unknown)
        print(f"error: --mazes: not in the {args.split} split: {names}", file=sys.stderr)
        return 2
    if args.tag and not re.fullmatch(r"[A-Za-z0-9._-]+", args.tag) or args.tag.startswith("."):
        print(f"error: --tag {args.tag!r}: letters, digits, . _ - only", file=sys.stderr)
        return 2
    base = RESULTS / "runs" / "tenstarts"
    paths = write_mazes(args.split, base / "mazes" / args.split)
    extra = ["--hp", *args.hp] if args.hp else []
    rows = []
    for name, path in paths.items():
        if args.mazes and name not in args.mazes:
            continue
        for seed in args.seeds or RUN_SEEDS[args.split]:
            folder = base / (f"{args.split}-{args.tag}" if args.tag else args.split)
            result = run_one(path, seed, folder / f"{name}-s{seed}", extra)
            rows.append({"maze": name, "seed": seed, **result})
            print(json.dumps(rows[-1]), flush=True)
    if args.seeds or args.mazes or args.hp:
        return 0  # a part of the split, or other settings: printed only
    load = os.getloadavg()[0]
    atomic.write_text(
        RESULTS / f"tenstarts-{args.split}.json",
        json.dumps({"hp": args.hp, "loadavg_1min_at_end": load, "runs": rows}, indent=1) + "\n",
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
