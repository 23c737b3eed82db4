"""DQN and PPO on the reference study's mazes: steps and seconds until the greedy policy is
optimal, beside the study's table (seed 001), and the effect of each exploration aid.

    python benchmarks/deep.py            # the full table: 3 seeds per maze and learner
    python benchmarks/deep.py --quick    # every row once on a tiny budget (a smoke test)

Every number in the Markdown it writes (benchmarks/results/deep.md) comes from a run made by
this script; each run's directory is kept under benchmarks/results/runs/deep/ (git-ignored).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import shutil
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import train  # noqa: E402
from envs import atomic  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
ANCHORS = ROOT.parent / "shared" / "anchors" / "prml-csv"

# Seed 001's DQN table: moves and total runtime (minutes) per maze.
STUDY = {
    "maze-sample-3x3": ("4", "0.556"),
    "maze-sample-5x5": ("8", "0.462"),
    "maze-sample-10x10": ("18", "0.993"),
    "regular-3x3": ("4", "0.583"),
    "regular-5x5": ("16", "1.281"),
    "regular-7x7": ("24", "0.896"),
    "regular-9x9": ("DID NOT CONVERGE", "DID NOT CONVERGE"),
    "random-7x7": ("12", "0.753"),
    "random-10x10": ("18", "0.820"),
    "random-15x15": ("28", "4.750"),
}
BUNDLED = ["regular-3x3", "regular-5x5", "regular-7x7", "regular-9x9",
           "random-7x7", "random-10x10", "random-15x15"]  # fmt: skip
LARGE = ["perfect-15x15", "perfect-29x29"]
# (label, extra --hp) for the aids ablation: each aid switched off from the preset in turn.
AIDS = [
    ("preset (exploring starts, no bonus)", []),
    ("no exploring starts", ["env.random_start=false"]),
    ("no exploring starts + count bonus 0.1", ["env.random_start=false", "count_bonus=0.1"]),
    ("exploring starts + count bonus 0.1", ["count_bonus=0.1"]),
    ("exploring starts, truncation at 1x free cells",
     ["env.max_episode_steps=FREE"]),
]  # fmt: skip
ABLATION_MAZES = ["regular-9x9", "perfect-15x15"]


def maze_specs() -> list[tuple[str, str]]:
    specs = [(name, f"maze:{name}") for name in BUNDLED]
    for path in sorted(ANCHORS.glob("maze-sample-*.csv")):
        specs.insert(0, (path.stem, f"maze:{path}"))
    return specs


def run(algo: str, spec: str, seed: int, timesteps: int, hp: list[str], out: Path) -> dict:
    """One training run (stop_at_optimal from the preset); its eval.json plus wall time."""
    if out.exists():
        shutil.rmtree(out)
    args = ["--algo", algo, "--env", spec, "--seed", str(seed), "--timesteps", str(timesteps),
            "--run-dir", str(out)]  # fmt: skip
    for item in hp:
        args += ["--hp", item]
    started = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        train.main(args)
    result = json.loads((out / "eval.json").read_text())
    result["seconds"] = time.perf_counter() - started
    return result


def free_cells(spec: str) -> int:
    import envs

    return int(envs.make(spec).unwrapped.model.n_states)


def summarize(results: list[dict]) -> dict:
    optimal = [r for r in results if r["optimality_ratio"] == 1.0]
    steps = [r["timesteps"] for r in optimal]
    secs = [r["seconds"] for r in optimal]
    return {
        "optimal": f"{len(optimal)}/{len(results)}",
        "steps": f"{statistics.median(steps):,.0f}" if steps else "-",
        "seconds": f"{statistics.median(secs):.1f}" if secs else "-",
        "moves": "/".join(f"{r['mean_steps']:g}" for r in results),
        "optimum": f"{results[0]['optimal_steps']:g}",
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="tiny budget, one seed (smoke test)")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--out", type=Path, default=RESULTS / "deep.md")
    args = p.parse_args(argv)
    seeds = 1 if args.quick else args.seeds
    budget = {"small": 300 if args.quick else 100_000, "large": 300 if args.quick else 300_000}
    runs_dir = RESULTS / "runs" / "deep"
    from tqdm import tqdm

    jobs = [(name, spec, algo, "small") for name, spec in maze_specs() for algo in ("dqn", "ppo")]
    jobs += [(name, f"maze:{name}", algo, "large") for name in LARGE for algo in ("dqn", "ppo")]
    rows = []
    bar = tqdm(total=len(jobs) * seeds + len(AIDS) * len(ABLATION_MAZES) * 2 * seeds)
    for name, spec, algo, size in jobs:
        results = []
        for seed in range(seeds):
            bar.set_description(f"{algo} {name} s{seed}")
            results.append(run(algo, spec, seed, budget[size], [],
                               runs_dir / f"{name}-{algo}-s{seed}"))  # fmt: skip
            bar.update()
        rows.append((name, algo, summarize(results)))

    ablation = []
    for name in ABLATION_MAZES:
        spec = f"maze:{name}"
        for k, (label, hp) in enumerate(AIDS):
            hp = [h.replace("FREE", str(free_cells(spec))) for h in hp]
            for algo in ("dqn", "ppo"):
                results = []
                for seed in range(seeds):
                    bar.set_description(f"aids {algo} {name} s{seed}")
                    results.append(run(algo, spec, seed, budget["small"], hp,
                                       runs_dir / f"{name}-{algo}-aid{k}-s{seed}"))  # fmt: skip
                    bar.update()
                ablation.append((name, label, algo, summarize(results)))
    bar.close()
    write_report(args.out, rows, ablation, seeds, budget, args.quick)
    print(f"wrote {args.out}")
    return 0


def write_report(path: Path, rows, ablation, seeds: int, budget: dict, quick: bool) -> None:
    lines = [
        "# DQN and PPO on the study's mazes",
        "",
        f"Written by `python benchmarks/deep.py{' --quick' if quick else ''}`: {seeds} seed(s) "
        f"per row, budget {budget['small']:,} steps ({budget['large']:,} for the perfect mazes), "
        "presets of hyperparams/dqn.yml and ppo.yml (exploring starts, reward -1 per step and 0 "
        "at the goal, stop at the first evaluation, every 1,000 steps, at which the greedy "
        "policy is optimal from the maze's start). Steps and seconds are medians over the "
        "optimal runs; seconds are wall-clock on this machine, including evaluation and "
        "start-up of the run; moves are the final greedy path length of each seed.",
        "",
        "| maze | learner | optimal runs | env steps to optimal | seconds | final moves "
        "| optimum | study: moves | study: minutes |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, algo, s in rows:
        study = STUDY.get(name, ("-", "-"))
        lines.append(f"| {name} | {algo} | {s['optimal']} | {s['steps']} | {s['seconds']} "
                     f"| {s['moves']} | {s['optimum']} | {study[0]} | {study[1]} |")  # fmt: skip
    lines += [
        "",
        "## Exploration aids",
        "",
        "Each aid switched on or off against the preset, same budget and seeds.",
        "",
        "| maze | setting | learner | optimal runs | env steps to optimal | seconds |",
        "|---|---|---|---|---|---|",
    ]
    for name, label, algo, s in ablation:
        lines.append(f"| {name} | {label} | {algo} | {s['optimal']} | {s['steps']} "
                     f"| {s['seconds']} |")  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic.write_text(path, "\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
