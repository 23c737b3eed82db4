"""DQN and PPO on the reference study's mazes: steps and seconds until the greedy policy is
optimal, beside the study's table (seed 001), and the effect of each exploration aid.

    python -m benchmarks.deep            # 3 seeds per study maze, 60 s (120 s) per run at most,
                                         # two runs at a time
    python -m benchmarks.deep --quick    # a few 2-second runs (a smoke test)

Every number in the Markdown it writes (benchmarks/results/deep.md) comes from a run made by
this script; each run's directory is kept under benchmarks/results/runs/deep/ (git-ignored).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from agents.runs.run_config import load_preset
from benchmarks.common import (
    RESULTS,
    ROOT,
    Target,
    machine_lines,
    run_command,
    write_results,
)
from benchmarks.engine import add_engine_flag, done, run_all, start_engine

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
ABLATION_MAZES = ["regular-9x9", "perfect-15x15"]
ALGOS = ("dqn", "ppo")
LIMIT = {"study": 60, "large": 120, "aids": 60}  # the issue's targets, seconds per run


def maze_specs() -> list[tuple[str, str]]:
    specs = [(name, f"maze:{name}") for name in BUNDLED]
    for path in sorted(ANCHORS.glob("maze-sample-*.csv")):
        specs.insert(0, (path.stem, f"maze:{path}"))
    return specs


def run_job(job: tuple) -> dict:
    """One training run with the preset (stop_at_optimal) under a wall-clock limit: its
    eval.json plus the whole run's wall time. A module-level function, for the worker pool."""
    algo, spec, seed, seconds, hp, out = job
    args = ["--algo", algo, "--env", spec, "--seed", str(seed), "--hp", f"max_seconds={seconds}"]
    for item in hp:
        args += ["--hp", item]
    started = time.perf_counter()
    result = run_command(args, Path(out)).eval_json()
    result["seconds"] = time.perf_counter() - started
    result["command"] = "python train.py " + " ".join([*args, "--run-dir", str(out)])
    return result


def free_cells(spec: str) -> int:
    import envs

    return int(envs.make(spec).unwrapped.model.n_states)


def aid_settings(algo: str, spec: str) -> list[tuple[str, list[str]]]:
    """Each exploration aid of the preset switched the other way, one at a time."""
    preset = load_preset(algo, spec)
    bonus = preset.get("count_bonus", 0) or 0
    capped = "max_episode_steps" in preset.get("env_kwargs", {})
    return [
        ("no exploring starts", ["env.random_start=false"]),
        ("no count bonus", ["count_bonus=0"]) if bonus
        else ("count bonus 0.1", ["count_bonus=0.1"]),
        ("default training cap (4 x free cells)",
         [f"env.max_episode_steps={4 * free_cells(spec)}"]) if capped
        else ("training cap 100 steps", ["env.max_episode_steps=100"]),
    ]  # fmt: skip


def preset_table() -> list[str]:
    """The settings that differ between the mazes' presets, as load_preset resolves them."""
    lines = ["| learner | mazes | exploring starts | count bonus | training cap | hidden layers "
             "| envs x steps | evaluated every |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for algo in ALGOS:
        mazes = [("study mazes", "maze:regular-9x9")] + [(n, f"maze:{n}") for n in LARGE]
        for label, spec in mazes:
            hp = load_preset(algo, spec)
            env = hp.get("env_kwargs", {})
            cap = env.get("max_episode_steps", "4 x free cells")
            rollout = f"{hp.get('n_envs', 1)} x {hp['n_steps']}" if "n_steps" in hp else "-"
            lines.append(f"| {algo} | {label} | {'yes' if env.get('random_start') else 'no'} "
                         f"| {hp.get('count_bonus', 0) or '-'} | {cap} "
                         f"| {hp['policy_kwargs']['net_arch']} | {rollout} "
                         f"| {hp['eval_every']:,} steps |")  # fmt: skip
    return lines


def optimal(r: dict) -> bool:
    return r["optimality_ratio"] == 1.0


def summarize(results: list[dict]) -> dict:
    won = [r for r in results if optimal(r)]
    steps = [r["timesteps"] for r in won]
    secs = [r["wall_seconds"] for r in won]
    moves = [r["mean_steps"] if r["success_rate"] == 1.0 else math.inf for r in results]
    median_moves = statistics.median(moves)
    return {
        "optimal": f"{len(won)}/{len(results)}",
        "all_optimal": len(won) == len(results),
        "steps": f"{statistics.median(steps):,.0f}" if steps else "-",
        "seconds": f"{statistics.median(secs):.1f}" if secs else "-",
        "moves": "/".join(f"{m:g}" if math.isfinite(m) else "no goal" for m in moves),
        "median_moves": f"{median_moves:g}" if math.isfinite(median_moves) else "fails",
        "optimum": f"{results[0]['optimal_steps']:g}",
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="2-second runs, one seed (smoke test)")
    p.add_argument("--seeds", type=int, default=3, help="seeds per study maze")
    p.add_argument("--large-seeds", type=int, default=3, help="seeds per perfect maze")
    p.add_argument("--aid-seeds", type=int, default=1, help="seeds per aids setting")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="runs at a time (each trains on one thread)")  # fmt: skip
    add_engine_flag(p)
    args = p.parse_args(argv)
    start_engine(args, "benchmarks.deep")
    started = time.perf_counter()
    seeds = {"study": args.seeds, "large": args.large_seeds, "aids": args.aid_seeds}
    limit = dict(LIMIT)
    if args.quick:
        seeds = dict.fromkeys(seeds, 1)
        limit = dict.fromkeys(limit, 2)
    runs_dir = RESULTS / "runs" / ("deep-quick" if args.quick else "deep")

    groups = [(name, spec, algo, "study") for name, spec in maze_specs() for algo in ALGOS]
    groups += [(name, f"maze:{name}", algo, "large") for name in LARGE for algo in ALGOS]
    aid_groups = []
    for name in ABLATION_MAZES:
        for algo in ALGOS:
            for label, hp in aid_settings(algo, f"maze:{name}"):
                aid_groups.append((name, label, algo, hp))
    if args.quick:
        groups = [g for g in groups if g[0] in ("regular-3x3", "perfect-15x15")]
        aid_groups = aid_groups[:1]
    jobs = [(algo, spec, seed, limit[group], (), str(runs_dir / f"{name}-{algo}-s{seed}"))
            for name, spec, algo, group in groups for seed in range(seeds[group])]  # fmt: skip
    jobs += [(algo, f"maze:{name}", seed, limit["aids"], tuple(hp),
              str(runs_dir / f"{name}-{algo}-{label.replace(' ', '_')}-s{seed}"))
             for name, label, algo, hp in aid_groups for seed in range(seeds["aids"])]  # fmt: skip
    results = iter(run_all(run_job, jobs, args.workers, "dqn/ppo runs"))

    rows = [(name, algo, group, done(next(results) for _ in range(seeds[group])))
            for name, _, algo, group in groups]  # fmt: skip
    ablation = [(name, label, algo, done(next(results) for _ in range(seeds["aids"])))
                for name, label, algo, _ in aid_groups]  # fmt: skip
    rows = [row for row in rows if row[3]]  # (a group whose every run failed: FAILED says so)
    ablation = [row for row in ablation if row[3]]
    # The preset's row of the ablation: the main table's first seeds of that maze.
    for name in ABLATION_MAZES:
        for algo in ALGOS:
            main_runs = [runs for n, a, _, runs in rows if (n, a) == (name, algo)]
            if main_runs:
                ablation.append((name, "preset", algo, main_runs[0][: seeds["aids"]]))
    ablation.sort(key=lambda row: (ABLATION_MAZES.index(row[0]), row[1] != "preset"))

    command = "python -m benchmarks.deep" + (" --quick" if args.quick else "")
    markdown = report(rows, ablation, seeds, limit, args.workers, command)
    out = write_results(
        "deep", args.quick, markdown + "\n\n## Machine\n\n" + "\n".join(machine_lines()),
        targets(rows, limit), command, time.perf_counter() - started, seed001=seed001(rows),
        runs=[r["command"] for _, _, _, runs in rows for r in runs],
    )  # fmt: skip
    print(f"wrote {out} ({time.perf_counter() - started:.0f} s)")
    return 0


def seed001(rows) -> dict[str, dict]:
    """Seed 001's table for dqn and ppo (benchmarks/report.py merges it with q and bqsa)."""
    table: dict[str, dict] = {}
    for name, algo, _, runs in rows:
        s = summarize(runs)
        table.setdefault(name, {})[algo] = {
            "optimal_moves": s["optimum"],
            "to_optimal": f"{s['steps']} steps ({s['optimal']} optimal)",
            "final_moves": s["median_moves"],
            "seconds": s["seconds"],
            "study": list(STUDY[name]) if name in STUDY else None,
        }
    return table


def targets(rows, limit) -> list[Target]:
    out = []
    for algo in ALGOS:
        study = [(name, summarize(runs)) for name, a, group, runs in rows
                 if a == algo and group == "study"]  # fmt: skip
        failing = [f"{name} {s['optimal']}" for name, s in study if not s["all_optimal"]]
        out.append(Target(
            f"{algo}: every study maze optimal (every seed), each run within {limit['study']} s",
            f"{len(study)}/{len(study)} mazes",
            f"{len(study) - len(failing)}/{len(study)}"
            + (f" (short: {', '.join(failing)})" if failing else ""),
            not failing,
        ))  # fmt: skip
        for name, a, group, runs in rows:
            if a == algo and group == "large":
                s = summarize(runs)
                out.append(Target(
                    f"{algo}: {name} optimal within {limit['large']} s",
                    "optimal", f"{s['optimal']} runs optimal; steps {s['steps']}, "
                    f"{s['seconds']} s; final moves {s['moves']} (optimum {s['optimum']})",
                    s["all_optimal"],
                ))  # fmt: skip
    return out


def rliable_lines(rows) -> list[str]:
    """Per learner over every maze of the main table: the median and IQM of the final policy's
    optimality ratio and of env steps per optimal move, with 95% stratified bootstrap intervals
    (rliable; tasks: the mazes, runs: the seeds). A run that never reached the optimum counts
    the steps it ran, so its learner's steps are bounds."""
    from benchmarks.stats import intervals

    ratio, steps, unsolved = {}, {}, {}
    for algo in ALGOS:
        mazes = [runs for _, a, _, runs in rows if a == algo]
        if not mazes:
            continue
        n = min(len(runs) for runs in mazes)  # (fewer where a run failed)
        ratio[algo] = np.array([[r["optimality_ratio"] for r in runs[:n]] for runs in mazes]).T
        steps[algo] = np.array([[r["timesteps"] / r["optimal_steps"] for r in runs[:n]]
                                for runs in mazes]).T  # fmt: skip
        unsolved[algo] = sum(not optimal(r) for runs in mazes for r in runs[:n])
    if not ratio:
        return []
    by_ratio, by_steps = intervals(ratio), intervals(steps)

    def cell(e: dict, key: str, fmt: str) -> str:
        low, high = e[f"{key}_ci"]
        return f"{e[key]:{fmt}} [{low:{fmt}}–{high:{fmt}}]"

    lines = [
        "## Across the mazes, with 95% intervals (rliable)", "",
        f"Over the {next(iter(ratio.values())).shape[1]} mazes of the table above x their "
        "seeds: the median and the interquartile mean (IQM, "
        "the mean of the middle half) of the runs, each with its 95% stratified bootstrap "
        "interval (Agarwal et al. 2021; 2,000 resamples, seeds resampled within each maze).", "",
        "| learner | final optimality ratio: median | IQM | env steps per optimal move: median "
        "| IQM | runs not optimal (steps counted as run) |",
        "|---|---|---|---|---|---|",
    ]  # fmt: skip
    for algo in ratio:
        r, s = by_ratio[algo], by_steps[algo]
        lines.append(f"| {algo} | {cell(r, 'median', '.3f')} | {cell(r, 'iqm', '.3f')} | "
                     f"{cell(s, 'median', ',.0f')} | {cell(s, 'iqm', ',.0f')} | "
                     f"{unsolved[algo] or ''} |")  # fmt: skip
    return [*lines, ""]


def report(rows, ablation, seeds, limit, workers: int, command: str) -> str:
    lines = [
        "# DQN and PPO on the study's mazes",
        "",
        f"Written by `{command}`, {workers} runs at a time (each trains on one thread, "
        "so each has about one of the 2 cores). Each run uses "
        "the preset of hyperparams/dqn.yml or ppo.yml (the table of presets below) and stops "
        "at the first evaluation at which the greedy policy is optimal from the maze's start, or "
        f"after {limit['study']} s ({limit['large']} s for the perfect mazes), the issue's "
        f"targets. Seeds 0-{seeds['study'] - 1} per study maze, 0-{seeds['large'] - 1} per "
        "perfect maze. *Optimal runs* counts the runs whose final policy (the one the run "
        "ends with, `eval.json`) is optimal; with `stop_at_optimal` it is the first optimal "
        "one. Steps and seconds are medians over the runs that reached the optimum; "
        "seconds are training wall clock (evaluations included, start-up not); final moves "
        "are each seed's greedy path length at the end. Each run's command is in "
        "`results/deep.json` (`runs`).",
        "",
        "| maze | learner | optimal runs | env steps to optimal | seconds | final moves "
        "| optimum | study: moves | study: minutes |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, algo, _, runs in rows:
        s = summarize(runs)
        study = STUDY.get(name, ("-", "-"))
        lines.append(f"| {name} | {algo} | {s['optimal']} | {s['steps']} | {s['seconds']} "
                     f"| {s['moves']} | {s['optimum']} | {study[0]} | {study[1]} |")  # fmt: skip
    lines += ["", *rliable_lines(rows)]
    lines += [
        "## Exploration aids",
        "",
        "Each aid of the preset switched the other way, one at a time (the preset's row is the "
        f"table above), seeds 0-{seeds['aids'] - 1}, {limit['aids']} s per run. The presets "
        "(read from hyperparams/*.yml, which say why; a network of hidden layers [] is linear "
        "in the one-hot state):",
        "",
        *preset_table(),
        "",
        "| maze | setting | learner | optimal runs | env steps to optimal | seconds "
        "| final moves |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, label, algo, runs in ablation:
        s = summarize(runs)
        lines.append(f"| {name} | {label} | {algo} | {s['optimal']} | {s['steps']} "
                     f"| {s['seconds']} | {s['moves']} |")  # fmt: skip
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
