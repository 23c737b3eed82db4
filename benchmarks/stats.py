"""Multi-seed statistics as the field reports them now (Agarwal et al. 2021, rliable): for each
learner on the held-out mazes, the median and the interquartile mean (IQM) of its runs' scores
with 95% stratified bootstrap intervals, and a performance profile (the share of runs scoring
above each threshold), over the runs `benchmarks/holdout.py` recorded.

    .venv/bin/python -m benchmarks.stats            # from results/holdout.json
    .venv/bin/python -m benchmarks.stats --quick    # from results/holdout-quick.json

Nothing is trained here: the scores are the recorded runs'. A run's score is its final policy's
`optimality_ratio` (shortest-path steps over the policy's, from every start; 0 for a start that
never arrives); tasks are the mazes, runs the seeds. Writes results/stats.md / .json and
results/stats-profile.png.
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import time
import warnings

import numpy as np

from benchmarks.common import RESULTS, Target, results_path, write_results
from safeio import atomic

REPS = 2000  # bootstrap resamples (rliable's default for profiles; 50,000 for its intervals)
TAUS = np.linspace(0.0, 1.0, 41)


def score_matrix(runs: list[dict]) -> tuple[dict[str, np.ndarray], list[str]]:
    """learner -> (seeds x mazes) array of final optimality ratios; the mazes in order. Only
    complete grids: a learner missing a (maze, seed) run is left out."""
    mazes = sorted({r["maze"] for r in runs})
    seeds = sorted({r["seed"] for r in runs})
    scores = {}
    for algo in dict.fromkeys(r["algo"] for r in runs):
        grid = {(r["maze"], r["seed"]): r.get("optimality_ratio", 0.0) for r in runs
                if r["algo"] == algo}  # fmt: skip
        if len(grid) == len(mazes) * len(seeds):
            scores[algo] = np.array([[grid[(m, s)] for m in mazes] for s in seeds], dtype=float)
    return scores, mazes


def intervals(scores: dict[str, np.ndarray], reps: int = REPS) -> dict[str, dict]:
    """learner -> median and IQM with their 95% stratified bootstrap intervals (rliable)."""
    from rliable import library as rly
    from rliable import metrics

    # rliable hands arch a RandomState, which arch (7.x) warns it will stop taking one day.
    warnings.filterwarnings("ignore", category=FutureWarning, module="arch")

    def aggregate(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_median(x), metrics.aggregate_iqm(x)])

    point, ci = rly.get_interval_estimates(
        scores, aggregate, reps=reps, random_state=np.random.RandomState(0)
    )
    return {
        algo: {
            "median": float(point[algo][0]),
            "median_ci": [float(ci[algo][0][0]), float(ci[algo][1][0])],
            "iqm": float(point[algo][1]),
            "iqm_ci": [float(ci[algo][0][1]), float(ci[algo][1][1])],
        }
        for algo in scores
    }


def profile_png(scores: dict[str, np.ndarray], reps: int = REPS) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library as rly

    profiles, cis = rly.create_performance_profile(scores, TAUS, reps=reps)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for algo, profile in profiles.items():
        ax.plot(TAUS, profile, label=algo, drawstyle="steps-post")
        ax.fill_between(TAUS, cis[algo][0], cis[algo][1], alpha=0.15, step="post")
    ax.set_xlabel("optimality ratio of the final policy (tau)")
    ax.set_ylabel("fraction of runs scoring > tau")
    ax.set_title("Performance profiles on the held-out mazes (95% bootstrap bands)")
    ax.legend(fontsize=8, ncol=3)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return buffer.getvalue()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="from the quick holdout runs")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    source = results_path("holdout", args.quick, ".json")
    runs = json.loads(source.read_text())["runs"]
    scores, mazes = score_matrix(runs)
    reps = 100 if args.quick else REPS
    stats = intervals(scores, reps)
    png = RESULTS / f"stats-profile{'-quick' if args.quick else ''}.png"
    atomic.write_bytes(png, profile_png(scores, reps))
    seeds = next(iter(scores.values())).shape[0] if scores else 0
    rows = [f"| {a} | {s['median']:.3f} [{s['median_ci'][0]:.3f}, {s['median_ci'][1]:.3f}] | "
            f"{s['iqm']:.3f} [{s['iqm_ci'][0]:.3f}, {s['iqm_ci'][1]:.3f}] |"
            for a, s in stats.items()]  # fmt: skip
    text = "\n\n".join([
        f"# Multi-seed statistics{' (quick)' if args.quick else ''}",
        f"Written by `python -m benchmarks.stats{' --quick' if args.quick else ''}` from "
        f"`results/{source.name}` ({len(mazes)} mazes x {seeds} seeds per learner): each run's "
        "final `optimality_ratio`; median and interquartile mean (IQM: the mean of the middle "
        f"50% of runs) with 95% stratified bootstrap intervals, {reps} resamples (rliable).",
        "| learner | median [95% CI] | IQM [95% CI] |\n|---|---|---|\n" + "\n".join(rows),
        f"![performance profiles]({png.name})",
    ])  # fmt: skip
    learners = len({r["algo"] for r in runs})
    targets = [Target("learners with a complete grid of runs", str(learners), str(len(scores)),
                      None)]  # fmt: skip
    write_results("stats", args.quick, text, targets, f"python -m benchmarks.stats"
                  f"{' --quick' if args.quick else ''}", time.perf_counter() - started,
                  intervals=stats)  # fmt: skip
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
