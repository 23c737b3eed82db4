"""Mazes never seen: held-out performance of PPO and DQN trained on a stream of random mazes,
beside DeepMaze's (DVAE paper) table, with the curve against training episodes and the
overfitting study.

    python -m benchmarks.generalization            # 3 seeds per size, two runs at a time
    python -m benchmarks.generalization --quick    # tiny budgets (a smoke test)

Every run is `train.py --algo ALGO --env mazes:perfect-RxC` with the presets as a user gets
them, plus only `--episodes N` (the table's budget) and the report split: run seeds 19-21 and
the test mazes of seeds 60,000-60,099 (`--hp env.test_seeds=[60000, 60100]`), neither used
while choosing the presets (run seeds 0 and 4-7, test seeds 0-1,099: envs/GENERALIZATION.md).
Earlier splits were retired once the presets changed after their runs had been seen: run
seeds 1-3 on test seeds 10,000-10,099 (the discount's instability; gamma then changed), run
seeds 7-9 on test seeds 20,000-20,099 (a stalled seed; PPO's heads then split), run seeds
10-12 on test seeds 30,000-30,099 (21x21 below target; the curriculum then changed) and run
seeds 13-15 on test seeds 40,000-40,099 (a curriculum that was not kept: envs/GENERALIZATION.md,
"Full-size training mazes") and run seeds 16-18 on test seeds 50,000-50,099 (11x11 below target;
its training frame then grew). The number reported
for a run is its *final* policy's, at the end of its N episodes, on all 100 held-out mazes.
The overfitting study trains on a fixed pool of 10 / 100 / 1,000 mazes or on all of them, and
scores each final policy on its own training mazes (up to 100 of them) and on the held-out ones.
Writes results/generalization.md, .json and .png; run directories under
results/runs/generalization/ (git-ignored).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import statistics
import time
from pathlib import Path

from benchmarks.common import RESULTS, Target, machine_lines, run_command, write_results
from benchmarks.engine import add_engine_flag, done, run_all, start_engine

REPORT_TEST_SEEDS = [60000, 60100]
SEEDS = (19, 20, 21)
# DeepMaze (Andersen et al. 2018, the DVAE paper): PPO-D, performance in % of optimal at N
# training episodes, as quoted by issue 18.
DVAE = {"11x11": (99.35, 2453), "21x21": (96.41, 2904)}
TARGETS = {"11x11": (99.5, 2000), "21x21": (97.0, 3000)}  # % of optimal within N episodes
POOLS = (10, 100, 1000)  # every training seed: the DVAE table's 11x11 run of the same seed
MINUTES = 30  # the limit per run


# --quick: a smoke test of the script (numbers mean nothing): a few capped episodes each, 10
# test mazes, no pools beyond two.
QUICK = ("--hp", "env.max_episode_steps=40", "--hp", "n_envs=2", "--hp", "eval_every=64")


def job_argv(job: tuple) -> list[str]:
    """The train.py command line of a job."""
    algo, size, seed, episodes, extra, _, quick = job
    test_seeds = [REPORT_TEST_SEEDS[0], REPORT_TEST_SEEDS[0] + 10] if quick else REPORT_TEST_SEEDS
    return ["--algo", algo, "--env", f"mazes:perfect-{size}", "--seed", str(seed),
            "--episodes", str(episodes), "--hp", f"env.test_seeds={test_seeds}", *extra,
            *(QUICK if quick else ())]  # fmt: skip


def run_job(job: tuple) -> dict:
    """One training run; its final evaluation, curve and wall time."""
    started = time.perf_counter()
    run_command(job_argv(job), Path(job[5]))
    return collect(job, time.perf_counter() - started)


def collect(job: tuple, seconds: float) -> dict:
    """A finished run's record, read from its run directory."""
    algo, size, seed, episodes, extra, out, _ = job
    final = json.loads((Path(out) / "eval.json").read_text())
    return {
        "name": Path(out).name,
        "algo": algo,
        "size": size,
        "seed": seed,
        "episodes": episodes,
        "extra": list(extra),
        "command": "python train.py "
        + " ".join(a if " " not in a else f"'{a}'" for a in job_argv(job)),
        "seconds": seconds,
        "final": {k: final[k] for k in ("optimality_ratio", "success_rate", "percent_of_optimal")},
        "curve": curve(Path(out)),
        "train_pool": pool_score(Path(out), extra),
    }


def curve(run_dir: Path) -> list[tuple[int, float]]:
    """(training episodes, held-out optimality ratio) at each periodic evaluation."""
    with open(run_dir / "progress.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("eval/optimality_ratio")]
    return [(int(float(r["time/episodes"])), float(r["eval/optimality_ratio"])) for r in rows]


def pool_score(run_dir: Path, extra: tuple) -> float | None:
    """A pool run's final policy on its own training mazes (the first 100 of the pool)."""
    pools = [int(e.split("=", 1)[1]) for e in extra if e.startswith("env.train_seeds=")]
    if not pools:
        return None
    import envs
    from agents.runs.training import load_run
    from envs.evaluation import world_evaluator

    config, _, learner = load_run(run_dir)
    # The run's own world (its pool, frame and curriculum), its pool's mazes made the test set.
    world = envs.make(config["env"], **config["env_kwargs"])
    world.unwrapped.score_on_training_mazes(min(pools[0], 100))
    return world_evaluator(world)(learner.policy())["optimality_ratio"]


def jobs_for(quick: bool, runs_dir: Path) -> list[tuple]:
    seeds = SEEDS[:1] if quick else SEEDS
    budget = {"11x11": 2000, "21x21": 3000} if not quick else {"11x11": 3, "21x21": 3}
    jobs = []
    for size in ("11x11", "21x21"):
        for seed in seeds:
            jobs.append(("ppo", size, seed, budget[size], (), runs_dir / f"ppo-{size}-s{seed}"))
    extra_runs = [("dqn", ()), ("ppo", ("--hp", "image_net=cnn"))]  # one seed each, 11x11
    for algo, extra in extra_runs:
        name = f"{algo}-{'cnn' if extra else 'preset'}-11x11-s{seeds[0]}"
        jobs.append((algo, "11x11", seeds[0], budget["11x11"], extra, runs_dir / name))
    for pool in POOLS[:2] if quick else POOLS:
        extra = ("--hp", f"env.train_seeds={pool}")
        jobs.append(("ppo", "11x11", seeds[0], budget["11x11"], extra, runs_dir / f"pool-{pool}"))
    return [(a, s, seed, n, tuple(e), str(out), quick) for a, s, seed, n, e, out in jobs]


def median(values) -> float:
    return statistics.median(values) if values else float("nan")


def at_episodes(run: dict, n: int) -> float | None:
    """The held-out ratio of the last evaluation at or before `n` episodes."""
    points = [ratio for episodes, ratio in run["curve"] if episodes <= n]
    return points[-1] if points else None


def is_main(run: dict) -> bool:
    """A run of the DVAE table: PPO with the presets as they are."""
    return run["algo"] == "ppo" and not run["extra"] and not run["name"].startswith("pool-")


def main_rows(runs: list[dict]) -> dict[str, list[dict]]:
    return {size: [r for r in runs if is_main(r) and r["size"] == size] for size in DVAE}


def report(runs: list[dict], quick: bool, seconds: float) -> tuple[str, list[Target]]:
    rows = main_rows(runs)
    command = "python -m benchmarks.generalization" + " --quick" * quick
    lines = [
        "# Mazes never seen", "",
        f"`{command}`: `train.py --algo ppo --env mazes:perfect-RxC --episodes N` with the "
        f"presets, run seeds {SEEDS[0]}-{SEEDS[-1]}, scored on the 100 held-out mazes of "
        f"seeds {REPORT_TEST_SEEDS[0]:,}-{REPORT_TEST_SEEDS[1] - 1:,} "
        "(neither used in choosing the presets). Each number is a run's final policy, at the "
        "end of its N training episodes; optimality = mean over mazes of optimal / policy "
        "steps (0 for a failure), % of optimal = 100 x all optimal steps / all steps taken "
        "(envs/GENERALIZATION.md).", "",
        "## Beside DeepMaze (DVAE paper, PPO-D)", "",
        "| maze | DVAE: % of optimal at episodes | ours: episodes | optimality, median (seeds) "
        "| % of optimal, median | success, median | minutes per run, median |",
        "|---|---|---|---|---|---|---|",
    ]  # fmt: skip
    targets = []
    for size, group in rows.items():
        if not group:
            continue
        dvae, dvae_n = DVAE[size]
        ratios = [r["final"]["optimality_ratio"] for r in group]
        pct = [r["final"]["percent_of_optimal"] for r in group]
        success = [r["final"]["success_rate"] for r in group]
        minutes = [r["seconds"] / 60 for r in group]
        shown = ", ".join(f"{x:.3f}" for x in ratios)
        lines.append(
            f"| {size} | {dvae:.2f}% at {dvae_n:,} | {group[0]['episodes']:,} | "
            f"{median(ratios):.3f} ({shown}) | {median(pct):.2f}% | {median(success):.2f} | "
            f"{median(minutes):.1f} |"
        )
        goal, n = TARGETS[size]
        # Met where both readings of "% of optimal" reach it: the mean per-maze ratio and the
        # ratio of all steps (which a failure, counted at its cap, pulls down much further).
        targets.append(Target(
            f"PPO on held-out {size} mazes within {n:,} training episodes (median of "
            f"{len(group)} seeds)", f">= {goal}% of optimal (both readings)",
            f"{100 * median(ratios):.2f}% (optimality ratio), {median(pct):.2f}% (all steps)",
            100 * median(ratios) >= goal and median(pct) >= goal,
        ))  # fmt: skip
        slowest = max(minutes)
        targets.append(Target(f"PPO run time on {size}", f"<= {MINUTES} min each",
                              f"{slowest:.1f} min at most", slowest <= MINUTES))  # fmt: skip
    lines += ["", "## Held-out optimality against training episodes", "",
              "![held-out optimality against training episodes](generalization"
              + "-quick" * quick + ".png)", ""]  # fmt: skip
    for size, group in rows.items():
        marks = [
            n for n in (250, 500, 1000, 1500, 2000, 3000) if group and n <= group[0]["episodes"]
        ]
        if not marks:
            continue
        cells = []
        for n in marks:
            points = [v for v in (at_episodes(r, n) for r in group) if v is not None]
            cells.append(f"{median(points):.2f}" if points else "-")
        lines += [f"{size}, median over seeds of the last evaluation at or before:", "",
                  "| " + " | ".join(f"{n:,} episodes" for n in marks) + " |",
                  "|" + "---|" * len(marks), "| " + " | ".join(cells) + " |", ""]  # fmt: skip
    lines += [
        f"## Other learners and networks (11x11, seed {SEEDS[0]})",
        "",
        "| run | episodes | held-out optimality | % of optimal | minutes |",
        "|---|---|---|---|---|",
    ]
    for r in runs:
        if r["name"].startswith("pool-") or is_main(r):
            continue
        final = r["final"]
        lines.append(f"| `{r['command'].removeprefix('python train.py ')}` | "
                     f"{r['episodes']:,} | {final['optimality_ratio']:.3f} | "
                     f"{final['percent_of_optimal']:.2f}% | {r['seconds'] / 60:.1f} |")  # fmt: skip
    lines += ["", f"## Overfitting: a fixed pool of training mazes (11x11, seed {SEEDS[0]})", "",
              "| training mazes | own mazes, optimality | held-out, optimality "
              "| held-out % of optimal |",
              "|---|---|---|---|"]  # fmt: skip
    pools = [r for r in runs if r["name"].startswith("pool-")]
    seed = pools[0]["seed"] if pools else None
    every = [r for r in rows["11x11"] if r["seed"] == seed]  # the same seed on every maze
    for r in pools + every:
        own = "-" if r["train_pool"] is None else f"{r['train_pool']:.3f}"
        label = r["name"].removeprefix("pool-") if r in pools else "all (the table's run)"
        lines.append(f"| {label} | {own} | {r['final']['optimality_ratio']:.3f} | "
                     f"{r['final']['percent_of_optimal']:.2f}% |")  # fmt: skip
    lines += ["", "## Machine", "", *machine_lines(), "", f"Took {seconds / 60:.1f} minutes."]
    return "\n".join(lines) + "\n", targets


def plot(runs: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, (size, group) in zip(axes, main_rows(runs).items(), strict=True):
        for r in group:
            episodes, ratio = zip(*r["curve"], strict=True) if r["curve"] else ((), ())
            ax.plot(episodes, ratio, label=f"seed {r['seed']}")
        dvae, n = DVAE[size]
        ax.plot([n], [dvae / 100], "k*", markersize=10, label="DVAE PPO-D")
        ax.set(title=f"PPO, held-out perfect {size} mazes", xlabel="training episodes")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("optimality ratio on 100 held-out mazes")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="tiny budgets, one seed (smoke test)")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="runs at a time (each trains on one thread)")  # fmt: skip
    p.add_argument("--report-only", action="store_true",
                   help="report the runs already on disk, training nothing")  # fmt: skip
    add_engine_flag(p)
    args = p.parse_args(argv)
    started = time.perf_counter()
    runs_dir = RESULTS / "runs" / ("generalization-quick" if args.quick else "generalization")
    jobs = jobs_for(args.quick, runs_dir)
    if args.report_only:  # the runs that finished (eval.json written), each its own minutes
        finished = [j for j in jobs if (Path(j[5]) / "eval.json").is_file()]
        runs = [collect(j, json.loads((Path(j[5]) / "eval.json").read_text())["wall_seconds"])
                for j in finished]  # fmt: skip
        missing = [Path(j[5]).name for j in jobs if j not in finished]
    else:
        start_engine(args, "benchmarks.generalization")
        runs = done(run_all(run_job, jobs, args.workers, "generalization runs"))
        missing = []
    suffix = "-quick" * args.quick
    plot(runs, RESULTS / f"generalization{suffix}.png")
    markdown, targets = report(runs, args.quick, time.perf_counter() - started)
    if args.report_only:
        took = markdown.rsplit("Took ", 1)
        markdown = took[0] + (
            "Reported with `--report-only` from the runs on disk (their minutes are in the "
            "tables above).\n"
        )
    if missing:
        markdown += "\n## Not run\n\nStopped before they finished: " + ", ".join(missing) + ".\n"
        targets.append(Target("runs of the benchmark that finished", f"{len(jobs)}",
                              f"{len(runs)}", False))  # fmt: skip
    command = "python -m benchmarks.generalization" + " --quick" * args.quick
    command += " --report-only" * args.report_only
    out = write_results("generalization", args.quick, markdown, targets, command,
                        time.perf_counter() - started, runs=runs)  # fmt: skip
    print(f"wrote {out} ({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
