"""Every learner with its default preset and no flags on mazes no preset was tuned on: what a
user gets at the end of a run on their own maze.

    python -m benchmarks.holdout                  # the report split, 3 seeds, every learner
    python -m benchmarks.holdout --split tune     # the tuning split (other mazes, other seeds)
    python -m benchmarks.holdout --algos q bqsa   # some learners only
    python -m benchmarks.holdout --quick          # two small mazes, one seed (a smoke test)

The mazes are `envs.generators.holdout_mazes(split)`: wall borders with S/G markers, loops, open
rooms where every cell is a start, several starts and goals, non-square mazes and the reference
study's plain 0/1 files, 5 to 31 cells a side. The `tune` and `report` splits are drawn from
disjoint generator seeds and trained with disjoint learner seeds (TUNE_SEEDS, REPORT_SEEDS):
presets are chosen on `tune`, RESULTS.md quotes `report`. Each run is
`python train.py --algo A --env maze:FILE --seed S` (plus `--run-dir`), exactly what a user
types; the final policy is the one `evaluate.py RUN` scores, the best one `evaluate.py RUN
--best`. Runs are kept under benchmarks/results/runs/holdout/ (git-ignored).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import envs
from agents.monitor import is_optimal
from benchmarks.common import (
    RESULTS,
    Target,
    machine_lines,
    run_command,
    write_results,
)
from benchmarks.engine import add_engine_flag, done, run_all, start_engine
from envs.generators import holdout_mazes
from safeio import atomic

TUNE_SEEDS = (500, 501, 502)
REPORT_SEEDS = (1000, 1001, 1002)
TABULAR = ("q", "sarsa", "bqsa", "immune", "vi", "pi")
DEEP = ("dqn", "ppo")
ALGOS = (*TABULAR, *DEEP, "es")
# The targets: share of runs whose final policy is optimal, and seconds per run.
TARGET = {**{a: (1.0, 10.0) for a in TABULAR}, **{a: (0.95, 120.0) for a in DEEP}}
ES_SECONDS = 20  # es has no target on mazes: measured within this limit (max_seconds)


def run_job(job: tuple) -> dict:
    """One `train.py` run with the default preset: its eval.json, wall time and command."""
    algo, maze, path, seed, extra, out = job
    out = Path(out)
    args = ["--algo", algo, "--env", f"maze:{path}", "--seed", str(seed), *extra]
    started = time.perf_counter()
    run = run_command(args, out)
    result = run.eval_json()
    config = (out / "config.yml").read_text()
    code = 130 if run.interrupted else 0
    result.update(algo=algo, maze=maze, seed=seed, exit=code, config=config,
                  seconds=time.perf_counter() - started,
                  command="python train.py " + " ".join(args))  # fmt: skip
    return result


def summarize(runs: list[dict]) -> dict:
    final = sum(is_optimal(r) for r in runs)
    best = sum(is_optimal(r.get("best", r)) for r in runs)
    secs = [r["seconds"] for r in runs]
    return {
        "runs": len(runs),
        "final": final,
        "best": best,
        "median_s": statistics.median(secs),
        "worst_s": max(secs),
        "failed": [f"{r['maze']} s{r['seed']} ({r['optimality_ratio']:.2f})"
                   for r in runs if not is_optimal(r)],  # fmt: skip
    }


def write_mazes(split: str, quick: bool) -> dict[str, Path]:
    folder = RESULTS / "runs" / "holdout" / "mazes" / split
    folder.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, text in holdout_mazes(split).items():
        if quick and name not in ("perfect-11x11-marked", "room-7x9"):
            continue
        path = folder / f"{name}.csv"
        atomic.write_text(path, text)
        paths[name] = path
    return paths


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--split", choices=("tune", "report"), default="report")
    p.add_argument("--algos", nargs="+", choices=ALGOS, default=list(ALGOS))
    p.add_argument("--quick", action="store_true", help="two small mazes, one seed, no deep runs")
    p.add_argument("--preset", help="a named preset for every run (train.py --preset)")
    p.add_argument("--mazes", nargs="+", metavar="NAME", help="only these mazes (for tuning)")
    p.add_argument("--hp", nargs="+", default=[], metavar="KEY=VALUE",
                   help="extra --hp for every run (for tuning on the tune split; the reported "
                        "runs use none)")  # fmt: skip
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="runs at a time (each trains on one thread)")  # fmt: skip
    add_engine_flag(p)
    args = p.parse_args(argv)
    start_engine(args, "benchmarks.holdout")
    started = time.perf_counter()
    seeds = TUNE_SEEDS if args.split == "tune" else REPORT_SEEDS
    algos = args.algos
    if args.quick:
        seeds, algos = seeds[:1], [a for a in algos if a not in DEEP]
    mazes = write_mazes(args.split, args.quick)
    if args.mazes:
        mazes = {name: path for name, path in mazes.items() if name in args.mazes}
    tag = f"holdout-{args.split}" + ("-quick" if args.quick else "")
    runs_dir = RESULTS / "runs" / tag
    jobs = []
    for algo in algos:
        extra = ("--hp", f"max_seconds={2 if args.quick else ES_SECONDS}") if algo == "es" else ()
        extra += tuple(x for item in args.hp for x in ("--hp", item))
        if args.preset:
            extra += ("--preset", args.preset)
        for name, path in mazes.items():
            for seed in seeds:
                jobs.append((algo, name, str(path), seed, extra,
                             str(runs_dir / name / f"{algo}-s{seed}")))  # fmt: skip
    # Deep runs first: the longest, so the two workers finish together.
    jobs.sort(key=lambda j: (j[0] not in DEEP, j[0] != "es"))
    results = done(run_all(run_job, jobs, args.workers, f"holdout ({args.split})"))
    by_algo = {a: [r for r in results if r["algo"] == a] for a in algos}
    command = "python -m benchmarks.holdout" + (f" --split {args.split}") + (
        " --quick" if args.quick else ""
    )
    if set(algos) != set(ALGOS):
        command += " --algos " + " ".join(algos)
    if args.preset:
        command += f" --preset {args.preset}"
    if args.mazes:
        command += " --mazes " + " ".join(args.mazes)
    if args.hp:
        command += " --hp " + " ".join(args.hp)
    markdown = report(by_algo, mazes, seeds, args, command)
    name = "holdout" if args.split == "report" else "holdout-tune"
    out = write_results(
        name, args.quick, markdown + "\n\n## Machine\n\n" + "\n".join(machine_lines()),
        targets(by_algo), command, time.perf_counter() - started,
        summary={a: summarize(rs) for a, rs in by_algo.items()},
        runs=[{k: r[k] for k in ("algo", "maze", "seed", "seconds", "optimality_ratio",
                                 "success_rate", "timesteps", "episodes", "command")}
              | {"best_optimality_ratio": r.get("best", r)["optimality_ratio"]}
              for r in results],
    )  # fmt: skip
    print(f"wrote {out} ({time.perf_counter() - started:.0f} s)")
    return 0


def targets(by_algo: dict[str, list[dict]]) -> list[Target]:
    out = []
    for algo, runs in by_algo.items():
        s = summarize(runs)
        if algo not in TARGET:
            out.append(Target(f"{algo} on the held-out mazes (no target)", "measured",
                              f"final {s['final']}/{s['runs']} optimal, best "
                              f"{s['best']}/{s['runs']}, median {s['median_s']:.1f} s", None))
            continue
        share, seconds = TARGET[algo]
        met = s["final"] >= share * s["runs"] and s["worst_s"] <= seconds
        out.append(Target(
            f"{algo}: final policy optimal from every start, default preset, each run <= "
            f"{seconds:g} s", f">= {share:.0%} of the runs",
            f"{s['final']}/{s['runs']} ({s['final'] / s['runs']:.0%}), worst {s['worst_s']:.1f} s"
            + (f"; not optimal: {', '.join(s['failed'][:6])}" if s["failed"] else ""),
            met,
        ))  # fmt: skip
    return out


def extra_flags(args) -> str:
    """The flags a tuning run added to every command, as Markdown."""
    flags = [f"--hp {h}" for h in args.hp] + ([f"--preset {args.preset}"] if args.preset else [])
    return " ".join(f"`{f}`" for f in flags)


def report(by_algo, mazes, seeds, args, command: str) -> str:
    lines = [
        f"# Held-out mazes ({args.split} split): default presets, no flags",
        "",
        f"Written by `{command}`, {args.workers} runs at a time. {len(mazes)} mazes of "
        f"`envs.generators.holdout_mazes('{args.split}')` x seeds "
        f"{', '.join(map(str, seeds))}; each run is `python train.py --algo A --env maze:FILE "
        "--seed S` with " + (extra_flags(args) or "nothing else")
        + " (es: `--hp max_seconds=" + str(ES_SECONDS) + "`). "
        "*Final* is the policy at the end of the run (what `evaluate.py RUN` scores), *best* the "
        "best evaluated one (`evaluate.py RUN --best`); a run counts when its policy is optimal "
        "from every start of the maze. Seconds: the whole `train.main` call (start-up, "
        "training, evaluations, writing the run).",
        "",
        "| learner | runs | final optimal | best optimal | median s | worst s |",
        "|---|---|---|---|---|---|",
    ]
    for algo, runs in by_algo.items():
        s = summarize(runs)
        lines.append(f"| {algo} | {s['runs']} | {s['final']} ({s['final'] / s['runs']:.0%}) "
                     f"| {s['best']} ({s['best'] / s['runs']:.0%}) | {s['median_s']:.1f} "
                     f"| {s['worst_s']:.1f} |")  # fmt: skip
    lines += ["", "## Per maze", "", "Final optimality ratio per seed (best in brackets where "
              "it differs), and the maze's properties as the presets see them.", ""]
    header = "| maze | free cells | starts | optimum (max) | " + " | ".join(by_algo) + " |"
    lines += [header, "|" + "---|" * (4 + len(by_algo))]
    for name, path in mazes.items():
        u = envs.make(f"maze:{path}").unwrapped
        d = u.distances[u.model.starts]
        cells = []
        for runs in by_algo.values():
            mine = [r for r in runs if r["maze"] == name]
            cell = []
            for r in mine:
                f, b = r["optimality_ratio"], r.get("best", r)["optimality_ratio"]
                cell.append(f"{f:.2f}" + (f" ({b:.2f})" if b != f else ""))
            cells.append(" ".join(cell))
        lines.append(f"| {name} | {u.model.n_states} | {len(u.model.starts)} | {d.max()} | "
                     + " | ".join(cells) + " |")  # fmt: skip
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
