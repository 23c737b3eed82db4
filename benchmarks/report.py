"""Gather the benchmarks' reports into benchmarks/RESULTS.md: the machine, every target with
what was measured, seed 001's table for all four learners, then each benchmark's own report.

    .venv/bin/python -m benchmarks.report            # after the full runs (make bench)
    .venv/bin/python -m benchmarks.report --quick    # after make bench-quick: RESULTS-quick.md

Nothing here measures: every number comes from a benchmark's `results/<name>.json` / `.md`,
written by its last run (`benchmarks/common.py`).
"""

from __future__ import annotations

import argparse
import re
import sys

from benchmarks.common import ROOT, machine_lines, read_results
from safeio import atomic

# (name, title, what it reproduces), in the order RESULTS.md shows them
BENCHMARKS = [
    ("holdout", "Held-out mazes", "what a user gets on mazes no preset was tuned on"),
    ("stats", "Multi-seed statistics", "median and IQM with bootstrap intervals, profiles"),
    ("tabular", "Tabular learners", "seed 001's mazes (q, bqsa), every learner and rule"),
    ("scale", "Big mazes", "time to the optimum, evaluation's share and memory against size"),
    ("seed000", "Seed 000 under each reading", "seed 000's Fig. 2 and Table 1, each reading"),
    ("deep", "DQN and PPO", "seed 001's DQN table, and each exploration aid's effect"),
    ("generalization", "Mazes never seen", "DeepMaze's held-out table, curve, overfitting"),
    ("planner", "Maze planner", "the shipped planner on foreign mazes 11-101: optimal, seconds"),
    ("swing_learning", "Learning to swing", "seed 002's amplitude curves, e / alpha / gamma"),
    ("swing_bearings", "The swing's bearings", "which bearings let seated pumping self-start"),
    ("evolution", "Evolved networks", "seed 002's evolutionary nets on the swing"),
    ("speed", "Speed", "env.step, tabular throughput, SB3 overhead, swing real-time factor"),
    ("swing_speed", "Swing simulation speed", "simulated seconds per wall-clock second"),
    ("hostile", "Hostile input", "every hostile case ends in success or one clean error"),
    ("faults", "Faults", "kill -9 and Ctrl-C at random moments, then --resume"),
    ("sweeps", "Sweeps on Ray", "a sweep's best.yml against the preset, and Ray's overhead"),
    ("controller_latency", "Controller latency", "p50/p99 of the exported controller's act()"),
    ("robot", "The swing on a robot", "delay x model error x noise, and the robot in the loop"),
]  # fmt: skip
SEED001_LEARNERS = ["q", "bqsa", "dqn", "ppo"]


def demoted(markdown: str, prefix: str) -> str:
    """A report's headings one level down, and its relative links pointed into results/."""
    lines = []
    for line in markdown.splitlines():
        if line.startswith("#"):
            line = "#" + line
        lines.append(re.sub(r"\]\((?!https?:|/|#|\.\./)([^)]+)\)", rf"]({prefix}\1)", line))
    return "\n".join(lines)


def targets_table(records: dict[str, dict]) -> list[str]:
    rows = ["| benchmark | what | target | measured | met |", "|---|---|---|---|---|"]
    for name, _, _ in BENCHMARKS:
        record = records.get(name)
        for t in (record or {}).get("targets", []):
            met = {True: "yes", False: "**no**", None: "-"}[t["met"]]
            rows.append(f"| {name} | {t['what']} | {t['target']} | {t['measured']} | {met} |")
    return rows


def seed001_table(records: dict[str, dict]) -> list[str]:
    """Every study maze x {q, bqsa, dqn, ppo}: episodes (or steps) and seconds to optimal,
    final moves against the optimum, beside the study's DQN numbers."""
    rows: dict[str, dict] = {}
    for name in ("tabular", "deep"):
        for maze, by_algo in ((records.get(name) or {}).get("seed001") or {}).items():
            rows.setdefault(maze, {}).update(by_algo)
    if not rows:
        return ["_No seed 001 data yet: run `make bench`._"]
    head = "| maze | optimal moves | study DQN: moves, minutes | " + " | ".join(
        f"{a}: to optimal, final moves, s" for a in SEED001_LEARNERS
    )
    lines = [head + " |", "|---|---|---|" + "---|" * len(SEED001_LEARNERS)]
    for maze in sorted(rows, key=_maze_order):
        by_algo = rows[maze]
        any_entry = next(iter(by_algo.values()))
        study = any_entry.get("study") or next(
            (e.get("study") for e in by_algo.values() if e.get("study")), None
        )
        cells = []
        for algo in SEED001_LEARNERS:
            e = by_algo.get(algo)
            if e is None:
                cells.append("-")
                continue
            cells.append(f"{e['to_optimal']}, {e['final_moves']}, {e['seconds']}")
        study_cell = f"{study[0]}, {study[1]}" if study else "-"
        lines.append(
            f"| {maze} | {any_entry.get('optimal_moves', '-')} | {study_cell} | "
            + " | ".join(cells)
            + " |"
        )
    lines.append("")
    lines.append(
        "To optimal: median episodes (q, bqsa) or environment steps (dqn, ppo) until the greedy "
        "policy is optimal, over the seeds each benchmark lists; final moves: the greedy path "
        "at the end (median); s: median wall-clock seconds of training."
    )
    return lines


def _maze_order(maze: str) -> tuple:
    family, _, size = maze.rpartition("-")
    return (family, int(size.split("x")[0]) if size.split("x")[0].isdigit() else 0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="gather the --quick runs")
    args = parser.parse_args(argv)
    reports, records = {}, {}
    for name, _, _ in BENCHMARKS:
        reports[name], records[name] = read_results(name, args.quick)
    total = sum(r.get("seconds", 0.0) for r in records.values() if r)
    suffix = "-quick" if args.quick else ""
    lines = [
        "# Results" + (" (quick smoke run: tiny budgets, numbers mean nothing)" * args.quick),
        "",
        "Regenerated by `make bench" + ("-quick" if args.quick else "") + "`: each script in "
        "`benchmarks/` writes its report to `benchmarks/results/`, and `benchmarks/report.py` "
        "gathers them here. No number below is typed by hand.",
        "",
        f"The benchmarks' own run time: {total / 60:.1f} minutes in all "
        + "("
        + ", ".join(f"{n} {r['seconds']:.0f} s" for n, r in records.items() if r)
        + ").",
        "",
        "## Machine",
        "",
        *machine_lines(),
        "",
        "## Targets",
        "",
        *targets_table(records),
        "",
        "## Seed 001: every study maze, four learners",
        "",
        *seed001_table(records),
        "",
    ]
    for name, title, what in BENCHMARKS:
        lines += [f"## {title}", "", f"_{what}; `benchmarks/{name}.py`._", ""]
        if reports[name] is None:
            lines += [f"_Not run yet: `python -m benchmarks.{name}{' --quick' * args.quick}`._", ""]
            continue
        record = records[name] or {}
        if record:
            lines += [
                f"_Last run: `{record.get('command', '?')}`, {record.get('seconds', 0):.0f} s, "
                f"load average {record.get('load_average', '?')}._",
                "",
            ]
        body = reports[name].splitlines()
        if body and body[0].startswith("# "):  # the section's own title stands for it
            body = body[1:]
        lines += [demoted("\n".join(body), "results/").strip("\n"), ""]
    out = ROOT / "benchmarks" / f"RESULTS{suffix}.md"
    atomic.write_text(out, "\n".join(lines).rstrip("\n") + "\n")
    print(f"wrote {out.relative_to(ROOT)} ({len(lines)} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
