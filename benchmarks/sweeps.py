"""Sweeps on Ray (issue 17): a `sweep.py` search against the preset it would replace, judged on
seeds the sweep never used, and what Ray costs against plain worker processes.

    .venv/bin/python -m benchmarks.sweeps           # 20 trials x 3 seeds; 40 short runs
    .venv/bin/python -m benchmarks.sweeps --quick   # 1 trial x 1 seed, no overhead runs

Writes benchmarks/results/sweeps.md / .json. Ray here binds to the machine's external interface
even when told 127.0.0.1, so unless `RAY_ADDRESS` names a cluster the script re-runs itself in a
private network namespace with only loopback up (`unshare -n`, as root) where it binds to
127.0.0.1; without `unshare` it runs as it is (a laptop's Ray, on its own network).
"""

from __future__ import annotations

import argparse
import hashlib
import multiprocessing
import os
import shutil
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from agents.monitor import is_optimal
from agents.runs.run_config import resolve_config
from agents.runs.training import run_training
from benchmarks.common import RESULTS, Target, machine_lines, write_results
from benchmarks.engine import reexec_on_loopback, run_all
from safeio.errors import InputError

WORLD = "maze:random-10x10"
REPORT_SEEDS = tuple(range(1000, 1010))  # disjoint from the sweep's tuning seeds (500+)
# One short run (about a second, Python loop): immune with the roulette reading, which with
# N_c <= 1 is the default rule bit for bit but is not compiled (the compiled one takes ms).
SHORT = ("immune", "maze:random-10x10", 1000, {"clone_selection": "roulette"})
# Steps to optimal are counted at evaluations: every 500 steps (the maze preset's 100 per free
# cell would round every run up to a multiple of 7,500 on this 75-cell maze).
EVAL_EVERY = 500


def steps_to_optimal(hp: dict, seed: int, episodes: int | None) -> float:
    """Env steps until the greedy policy is optimal (twice the run's steps if never), for the
    world's preset plus `hp`."""
    config = resolve_config("q", WORLD, seed=seed, hp=hp, episodes=episodes,
                            eval_every=EVAL_EVERY)
    result = run_training(config.replace(stop_at_optimal=True))
    return float(result.timesteps) if is_optimal(result.metrics or {}) else 2.0 * result.timesteps


def short_run(seed: int) -> str:
    """One short in-memory run; the digest of its Q-table (the same whatever runs it)."""
    algo, world, episodes, hp = SHORT
    result = run_training(resolve_config(algo, world, seed=seed, episodes=episodes, hp=hp))
    return hashlib.sha256(result.learner.Q.tobytes()).hexdigest()[:16]


def ray_overhead(n: int) -> dict:
    """`n` short runs as Ray tasks on a 2-CPU local Ray, and two at a time in plain processes."""
    import ray

    started = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    init_s = time.perf_counter() - started
    try:
        task = ray.remote(num_cpus=1)(short_run)
        # Warm every worker (imports, compiled kernels) before timing: four at once, so the
        # second worker gets some too.
        ray.get([task.remote(seed) for seed in range(4)])
        t0 = time.perf_counter()
        through_ray = ray.get([task.remote(seed) for seed in range(n)])
        ray_s = time.perf_counter() - t0
    finally:
        ray.shutdown()
    with ProcessPoolExecutor(2) as pool:
        list(pool.map(short_run, range(4)))  # the same warm-up
        t0 = time.perf_counter()
        plain = list(pool.map(short_run, range(n)))
        plain_s = time.perf_counter() - t0
    return {"runs": n, "ray_s": ray_s, "plain_s": plain_s, "init_s": init_s,
            "same": through_ray == plain}  # fmt: skip


def two_nodes_same_table(seeds: int) -> tuple[bool, int, float, float]:
    """benchmarks/tabular.py's runs (its quick plan: every learner and rule on its small
    mazes) on a two-node local Ray cluster (`ray.cluster_utils.Cluster`, one CPU each) and in
    two plain processes: (the same results?, runs, seconds on the cluster, seconds plain)."""
    from ray.cluster_utils import Cluster

    from benchmarks import tabular

    plan = tabular.QUICK
    jobs = [(c, spec, seed, plan.compound_budget if spec == "compound" else plan.maze_budget,
             False) for spec in [f"maze:{m}" for m in plan.mazes]
            for c in tabular.LEARNERS + tabular.RULES for seed in range(seeds)]  # fmt: skip
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    cluster.add_node(num_cpus=1)
    os.environ["RAY_ADDRESS"] = cluster.address
    try:
        t0 = time.perf_counter()
        on_cluster = run_all(tabular.run_one, jobs, 2, "two-node cluster")
        cluster_s = time.perf_counter() - t0
    finally:
        del os.environ["RAY_ADDRESS"]
        cluster.shutdown()
    t0 = time.perf_counter()
    plain = run_all(tabular.run_one, jobs, 2, "two processes")
    plain_s = time.perf_counter() - t0

    def table(results):  # everything but the wall clock
        return [(r.config, r.spec, r.seed, r.solved_at, r.final_optimal, r.timesteps, r.curve)
                for r in results]  # fmt: skip

    return table(on_cluster) == table(plain), len(jobs), cluster_s, plain_s


def run_the_sweep(trials: int, seeds: int, episodes: int | None, where: Path) -> tuple:
    import yaml

    from agents.cli import sweep

    where.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(where / "sweeps", ignore_errors=True)
    argv = ["--algo", "q", "--env", WORLD, "--trials", str(trials), "--seeds", str(seeds),
            "--objective", "steps_to_optimal", "--name", "bench", "--cpus", "2",
            "--hp", f"eval_every={EVAL_EVERY}"]  # fmt: skip
    if episodes:
        argv += ["--episodes", str(episodes)]
    cwd = Path.cwd()
    os.chdir(where)
    started = time.perf_counter()
    try:
        code = sweep.main(argv)
    finally:
        os.chdir(cwd)
    seconds = time.perf_counter() - started
    if code != 0:
        raise InputError(f"sweep.py {' '.join(argv)}: exit {code}")
    best = yaml.safe_load((where / "sweeps" / "bench" / "best.yml").read_text())
    return best[WORLD], seconds, "python sweep.py " + " ".join(argv)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny budgets: a smoke test")
    args = parser.parse_args(argv)
    reexec_on_loopback("benchmarks.sweeps")
    # Worker processes made after Ray has run in this process must not be forked from it.
    multiprocessing.set_start_method("spawn", force=True)
    started = time.perf_counter()
    trials, seeds, episodes, n_short, report = (
        (1, 1, 40, 0, REPORT_SEEDS[:1]) if args.quick else (20, 3, None, 40, REPORT_SEEDS)
    )
    runs = RESULTS / "runs" / "sweeps"
    best, sweep_s, command = run_the_sweep(trials, seeds, episodes, runs)
    preset = [steps_to_optimal({}, s, episodes) for s in report]
    tuned = [steps_to_optimal(best, s, episodes) for s in report]
    mean_preset, mean_tuned = sum(preset) / len(preset), sum(tuned) / len(tuned)
    # (quick: no overhead runs; a second Ray start costs more than the smoke test is worth)
    overhead = ray_overhead(n_short) if n_short else {"runs": 0, "ray_s": 0.0, "plain_s": 1.0,
                                                      "init_s": 0.0, "same": True}  # fmt: skip
    ratio = overhead["ray_s"] / overhead["plain_s"]
    cluster = None if args.quick else two_nodes_same_table(seeds=3)
    targets = [
        Target(f"a sweep of {trials} trials x {seeds} seeds of q on `{WORLD}`", "<= 180 s",
               f"{sweep_s:.0f} s", sweep_s <= 180),
        Target(f"best.yml against the preset, env steps to optimal on seeds "
               f"{report[0]}-{report[-1]} (not the sweep's)", "best <= preset",
               f"{mean_tuned:.0f} vs {mean_preset:.0f}", mean_tuned <= mean_preset),
        Target(f"{n_short} short runs through Ray (2 CPUs) / two plain processes", "<= 1.1x",
               f"{ratio:.2f}x (same Q-tables: {'yes' if overhead['same'] else 'NO'})",
               ratio <= 1.1 and overhead["same"]),
    ]  # fmt: skip
    if cluster is not None:
        same, n_runs, cluster_s, plain_s = cluster
        targets.append(Target(f"benchmarks/tabular.py's quick runs ({n_runs}) on a two-node local "
                              "cluster against one machine", "the same table",
                              "the same" if same else "DIFFERENT", same))  # fmt: skip
    rows = "\n".join(f"| {s} | {p:.0f} | {t:.0f} |"
                     for s, p, t in zip(report, preset, tuned, strict=True))  # fmt: skip
    text = "\n\n".join([
        f"# Sweeps on Ray{' (quick)' if args.quick else ''}",
        f"Written by `python -m benchmarks.sweeps{' --quick' if args.quick else ''}`.",
        "\n".join(machine_lines()),
        "## The sweep",
        f"`{command}` (its trials in `results/runs/sweeps/sweeps/bench/`, git-ignored) took "
        f"{sweep_s:.0f} s. Its best settings: `{best}`.",
        "Judged on seeds it never saw: environment steps until the greedy policy is optimal "
        "from every start (the run stops there; twice the run's steps if never), the world's "
        "preset (`hyperparams/q.yml`) against the preset plus the sweep's best.yml.",
        "| seed | preset | preset + best.yml |\n|---|---|---|\n" + rows,
        "## Ray's overhead",
        f"{n_short} runs of `{SHORT[0]}` on `{SHORT[1]}` ({SHORT[2]} episodes, in memory) as "
        f"Ray tasks on a local 2-CPU Ray: {overhead['ray_s']:.2f} s; the same runs two at a time "
        f"in a ProcessPoolExecutor: {overhead['plain_s']:.2f} s (both after four warm-up runs, "
        "so that every worker has imported and loaded the kernels; Ray's start, "
        f"{overhead['init_s']:.1f} s, not counted). Ratio {ratio:.2f}.",
        "(two nodes: the full run only)" if cluster is None else (
            f"## Two nodes\n\nbenchmarks/tabular.py's quick plan, {cluster[1]} runs, as Ray "
            f"tasks on a two-node `ray.cluster_utils.Cluster` (one CPU per node): {cluster[2]:.0f} "
            f"s; two plain processes: {cluster[3]:.0f} s. Every run's result (episodes to "
            f"optimal, final policy, steps, the whole curve) is "
            f"{'the same' if cluster[0] else 'NOT the same'} on both."),
        "| measure | target | measured | met |\n|---|---|---|---|\n" + "\n".join(
            f"| {t.what} | {t.target} | {t.measured} | {'yes' if t.met else 'no'} |"
            for t in targets),
    ])  # fmt: skip
    this = f"python -m benchmarks.sweeps{' --quick' if args.quick else ''}"
    out = write_results("sweeps", args.quick, text, targets, this, time.perf_counter() - started)
    print(text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
