"""DQN and PPO on the reference study's mazes: steps and seconds until the greedy policy is
optimal, beside the study's table (seed 001), and the effect of each exploration aid.

    python benchmarks/deep.py            # 3 seeds per study maze, 60 s (120 s) per run at most
    python benchmarks/deep.py --quick    # a few 2-second runs (a smoke test)

Every number in the Markdown it writes (benchmarks/results/deep.md) comes from a run made by
this script; each run's directory is kept under benchmarks/results/runs/deep/ (git-ignored).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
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
    ("preset", []),
    ("no exploring starts", ["env.random_start=false"]),
    ("count bonus 0.1", ["count_bonus=0.1"]),
    ("no count bonus", ["count_bonus=0"]),
    ("training cap 100 steps", ["env.max_episode_steps=100"]),
    ("default training cap (4 x free cells)", ["env.max_episode_steps=FREE4"]),
]  # fmt: skip
ABLATION_MAZES = ["regular-9x9", "perfect-15x15"]


def maze_specs() -> list[tuple[str, str]]:
    specs = [(name, f"maze:{name}") for name in BUNDLED]
    for path in sorted(ANCHORS.glob("maze-sample-*.csv")):
        specs.insert(0, (path.stem, f"maze:{path}"))
    return specs


def run(algo: str, spec: str, seed: int, seconds: float, hp: list[str], out: Path) -> dict:
    """One training run with the preset (stop_at_optimal) under a wall-clock limit; its
    eval.json plus the whole run's wall time."""
    if out.exists():
        shutil.rmtree(out)
    args = ["--algo", algo, "--env", spec, "--seed", str(seed), "--run-dir", str(out),
            "--hp", f"max_seconds={seconds}"]  # fmt: skip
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
    secs = [r["wall_seconds"] for r in optimal]
    return {
        "optimal": f"{len(optimal)}/{len(results)}",
        "steps": f"{statistics.median(steps):,.0f}" if steps else "-",
        "seconds": f"{statistics.median(secs):.1f}" if secs else "-",
        "moves": "/".join(f"{r['mean_steps']:g}" if r["success_rate"] == 1.0 else "no goal"
                          for r in results),  # fmt: skip
        "optimum": f"{results[0]['optimal_steps']:g}",
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="2-second runs, one seed (smoke test)")
    p.add_argument("--seeds", type=int, default=3, help="seeds per study maze")
    p.add_argument("--large-seeds", type=int, default=1, help="seeds per perfect maze")
    p.add_argument("--aid-seeds", type=int, default=1, help="seeds per aids setting")
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args(argv)
    out = args.out or RESULTS / ("deep-quick.md" if args.quick else "deep.md")
    seeds = {"study": args.seeds, "large": args.large_seeds, "aids": args.aid_seeds}
    limit = {"study": 60, "large": 120, "aids": 60}  # the targets, seconds per run
    if args.quick:
        seeds = dict.fromkeys(seeds, 1)
        limit = dict.fromkeys(limit, 2)
    runs_dir = RESULTS / "runs" / ("deep-quick" if args.quick else "deep")
    from tqdm import tqdm

    jobs = [(name, spec, algo, "study") for name, spec in maze_specs() for algo in ("dqn", "ppo")]
    jobs += [(name, f"maze:{name}", algo, "large") for name in LARGE for algo in ("dqn", "ppo")]
    if args.quick:
        jobs = [job for job in jobs if job[0] in ("regular-3x3", "perfect-15x15")]
    aid_jobs = [(name, k, algo) for name in ABLATION_MAZES for k in range(len(AIDS))
                for algo in ("dqn", "ppo")]  # fmt: skip
    if args.quick:
        aid_jobs = aid_jobs[:2]
    total = sum(seeds[g] for *_, g in jobs) + len(aid_jobs) * seeds["aids"]
    load_before = os.getloadavg()[0]
    bar = tqdm(total=total)
    rows = []
    for name, spec, algo, group in jobs:
        results = []
        for seed in range(seeds[group]):
            bar.set_description(f"{algo} {name} s{seed}")
            results.append(run(algo, spec, seed, limit[group], [],
                               runs_dir / f"{name}-{algo}-s{seed}"))  # fmt: skip
            bar.update()
        rows.append((name, algo, group, summarize(results)))
    ablation = []
    for name, k, algo in aid_jobs:
        spec = f"maze:{name}"
        label, hp = AIDS[k]
        hp = [h.replace("FREE4", str(4 * free_cells(spec))) for h in hp]
        results = []
        for seed in range(seeds["aids"]):
            bar.set_description(f"aids {algo} {name} {k} s{seed}")
            results.append(run(algo, spec, seed, limit["aids"], hp,
                               runs_dir / f"{name}-{algo}-aid{k}-s{seed}"))  # fmt: skip
            bar.update()
        ablation.append((name, label, algo, summarize(results)))
    bar.close()
    load = (load_before, os.getloadavg()[0])
    write_report(out, rows, ablation, seeds, limit, load, args.quick)
    print(f"wrote {out}")
    return 0


def write_report(path: Path, rows, ablation, seeds, limit, load, quick: bool) -> None:
    lines = [
        "# DQN and PPO on the study's mazes",
        "",
        f"Written by `python benchmarks/deep.py{' --quick' if quick else ''}` "
        f"(load average {load[0]:.1f} before, {load[1]:.1f} after, on 2 cores). Each run uses "
        "the preset of hyperparams/dqn.yml or ppo.yml and stops at the first evaluation "
        "(every 1,000 steps) at which the greedy policy is optimal from the maze's start, or "
        f"after {limit['study']} s ({limit['large']} s for the perfect mazes), the issue's "
        "targets. Seeds: "
        f"{seeds['study']} per study maze, {seeds['large']} per perfect maze. Steps and "
        "seconds are medians over the runs that reached the optimum; seconds are training "
        "wall clock (evaluations included, start-up not); final moves are each seed's "
        "greedy path length at the end.",
        "",
        "| maze | learner | optimal runs | env steps to optimal | seconds | final moves "
        "| optimum | study: moves | study: minutes |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, algo, _, s in rows:
        study = STUDY.get(name, ("-", "-"))
        lines.append(f"| {name} | {algo} | {s['optimal']} | {s['steps']} | {s['seconds']} "
                     f"| {s['moves']} | {s['optimum']} | {study[0]} | {study[1]} |")  # fmt: skip
    lines += [
        "",
        "## Exploration aids",
        "",
        f"Each aid switched on or off against the preset, {seeds['aids']} seed(s), "
        f"{limit['aids']} s per run.",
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
