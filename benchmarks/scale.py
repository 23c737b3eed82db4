"""Big mazes: time to the optimum, evaluation's share and peak memory against maze size, with
the defaults a user gets (no flags).

    python -m benchmarks.scale            # block mazes 31-241 a side, gym-maze's 100x100 sample
    python -m benchmarks.scale --quick    # the 31x31 maze, q and vi (a smoke test)

The mazes: `perfect_maze(n, n, seed=1000 + n, extra_openings=n)` (block mazes with loops, start
top left, goal bottom right) for n = 31, 61, 121, 241, the 100x100 sample of gym-maze
(`../shared/anchors/gym-maze/maze2d_100x100.npy`, left out when absent), and a 999x999 block
maze for loading, planning (`vi`) and starting to train. None of them is on the tuning set the
presets were chosen on (hyperparams/q.yml). Each run is `python train.py --algo A --env
maze:FILE` in a process of its own (its peak memory is that process's), one at a time: the
seconds are the measurement. Inside it `train.main` runs with a stopwatch on the monitor's
evaluations (scoring, logs, checkpoints), whose share of the learning time is reported.

Time to the optimum: the seconds (and environment steps) of the evaluation from which the
greedy policy stays optimal to the end of the run; the growth exponent is the slope of
log(steps to the optimum) against log(free cells x optimal moves) over the block mazes.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common import RESULTS, ROOT, Target, machine_lines, write_results

ANCHOR = ROOT.parent / "shared" / "anchors" / "gym-maze" / "maze2d_100x100.npy"
BLOCKS = (31, 61, 121, 241)
TABULAR = ("q", "sarsa", "bqsa", "immune", "vi", "pi")
DEEP = ("dqn", "ppo")
DEEP_SIZES = (61,)  # the target size (a 31x31 run would add minutes, not a target)
DEEP_SECONDS = 300  # the limit for dqn and ppo on the 61x61 maze
TD_SECONDS, PLANNER_SECONDS = 60.0, 10.0
BIG = 999  # the 1000x1000 check: a block maze of 999 x 999 cells
BIG_SECONDS, BIG_GIB = 30.0, 4.0
MAZES = RESULTS / "runs" / "scale" / "mazes"


def write_mazes(sizes) -> dict[str, Path]:
    from envs.generators import marked_csv, perfect_maze
    from safeio import atomic

    MAZES.mkdir(parents=True, exist_ok=True)
    out = {}
    for n in sizes:
        path = MAZES / f"block-{n}x{n}.csv"
        if not path.is_file():
            free = perfect_maze(n, n, seed=1000 + n, extra_openings=n)
            text = marked_csv(free, starts=[(0, 0)], goals=[(n - 1, n - 1)], border=False)
            atomic.write_text(path, text)
        out[f"block {n}x{n}"] = path
    return out


def one_run(algo: str, maze: str, run_dir: str, extra: list[str]) -> dict:
    """Inside the run's own process: `train.main` with the evaluations timed."""
    from agents import monitor as monitor_module
    from agents.runs.training import TrainingHooks

    spent = {"eval": 0.0}
    evaluate = monitor_module.TrainingMonitor.evaluate

    def timed(self):
        started = time.perf_counter()
        try:
            return evaluate(self)
        finally:
            spent["eval"] += time.perf_counter() - started

    monitor_module.TrainingMonitor.evaluate = timed
    curve: list[tuple[int, float, bool]] = []

    class Watch(TrainingHooks):
        def on_start(self, learner, config, run_dir, resumed_at):
            self.started = time.perf_counter()

        def after_eval(self, monitor, metrics):
            optimal = monitor_module.is_optimal(metrics)
            curve.append((monitor.timesteps, time.perf_counter() - self.started, optimal))

    started = time.perf_counter()
    from benchmarks.common import run_command

    argv = ["--algo", algo, "--env", f"maze:{maze}", *extra]
    result = run_command(argv, Path(run_dir), hooks=[Watch()])
    last_bad = max((i for i, c in enumerate(curve) if not c[2]), default=-1)
    stays = curve[last_bad + 1] if last_bad + 1 < len(curve) else None
    import resource

    return {
        "peak_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,  # Linux: KiB
        "seconds": time.perf_counter() - started,
        "learning_s": result.wall_seconds,
        "eval_s": spent["eval"],
        "timesteps": result.timesteps,
        "episodes": result.episodes,
        "optimal": monitor_module.is_optimal(result.metrics),
        "optimality_ratio": result.metrics["optimality_ratio"],
        "to_optimum_steps": stays[0] if stays else None,
        "to_optimum_s": stays[1] if stays else None,
        "evaluations": len(curve),
    }


def measure(algo: str, maze: Path, name: str, extra: list[str]) -> dict:
    """A run in a fresh process: its result, wall time and peak resident memory."""
    run_dir = RESULTS / "runs" / "scale" / name.replace(" ", "-") / algo
    argv = [sys.executable, "-m", "benchmarks.scale", "--one", algo, str(maze), str(run_dir),
            *extra]  # fmt: skip
    started = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    out, err = proc.communicate()
    wall = time.perf_counter() - started
    if proc.returncode != 0:
        tail = err.decode(errors="replace").strip().splitlines()[-1:] or ["?"]
        return {"algo": algo, "maze": name, "error": tail[0], "process_s": wall}
    record = json.loads(out.decode().strip().splitlines()[-1])
    record.update(algo=algo, maze=name, process_s=wall)
    return record


def world_size(path: Path) -> tuple[int, int]:
    import envs

    world = envs.make(f"maze:{path}").unwrapped
    return int(world.model.n_states), int(world.properties()["optimal_steps"])


def slope(xs: list[float], ys: list[float]) -> float | None:
    if len(xs) < 2:
        return None
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def plot(rows: list[dict], sizes: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for algo in sorted({r["algo"] for r in rows}):
        pts = [(sizes[r["maze"]][0], r["to_optimum_s"]) for r in rows
               if r["algo"] == algo and r.get("to_optimum_s") and r["maze"].startswith("block")]
        if len(pts) >= 2:
            pts.sort()
            ax.plot(*zip(*pts, strict=True), marker="o", label=algo)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("free cells")
    ax.set_ylabel("seconds to the optimum (stays optimal)")
    ax.set_title("Block mazes 31-241 a side, default presets")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def big_check(quick: bool) -> list[dict]:
    """The 999x999 block maze: `vi` loads, plans and scores it; `q` loads it and trains one
    episode (it starts training). Whole processes, with their peak memory."""
    if quick:
        return []
    (path,) = write_mazes([BIG]).values()
    out = []
    for algo, extra in (("vi", []), ("q", ["--episodes", "1"])):
        out.append(measure(algo, path, f"block {BIG}x{BIG}", extra))
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--one"]:
        print(json.dumps(one_run(argv[1], argv[2], argv[3], argv[4:])))
        return 0
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the 31x31 maze, q and vi only")
    args = p.parse_args(argv)
    started = time.perf_counter()
    mazes = write_mazes(BLOCKS[:1] if args.quick else BLOCKS)
    if ANCHOR.is_file() and not args.quick:
        mazes["gym-maze 100x100"] = ANCHOR
    sizes = {name: world_size(path) for name, path in mazes.items()}
    jobs = [(a, name) for name in mazes for a in (("q", "vi") if args.quick else TABULAR)]
    if not args.quick:
        jobs += [(a, f"block {n}x{n}") for n in DEEP_SIZES for a in DEEP]
    rows = []
    from tqdm import tqdm

    for algo, name in tqdm(jobs, desc="scale", unit="run"):
        extra = ["--hp", f"max_seconds={DEEP_SECONDS}"] if algo in DEEP else []
        rows.append(measure(algo, mazes[name], name, extra))
    big = big_check(args.quick)
    plot_path = RESULTS / ("scale-quick.png" if args.quick else "scale.png")
    plot([r for r in rows if "error" not in r], sizes, plot_path)
    markdown, targets = report(rows, big, sizes, args.quick, plot_path.name)
    command = "python -m benchmarks.scale" + (" --quick" if args.quick else "")
    out = write_results("scale", args.quick, markdown + "\n\n## Machine\n\n"
                        + "\n".join(machine_lines()), targets, command,
                        time.perf_counter() - started, runs=rows, big=big,
                        sizes={k: list(v) for k, v in sizes.items()})  # fmt: skip
    print(f"wrote {out} ({time.perf_counter() - started:.0f} s)")
    return 0


def _cell(r: dict | None) -> str:
    if r is None:
        return "-"
    if "error" in r:
        return f"failed: {r['error']}"
    share = r["eval_s"] / max(r["seconds"], 1e-9)
    of_learning = r["eval_s"] / max(r["learning_s"], 1e-9)
    reach = (f"optimal at {r['to_optimum_s']:.1f} s, {r['to_optimum_steps']:,} steps"
             if r["to_optimum_s"] is not None else f"not optimal ({r['optimality_ratio']:.2f})")
    return (f"{reach}; run {r['seconds']:.1f} s, eval {share:.0%} of it "
            f"({of_learning:.0%} of learning), {r['peak_mib']:.0f} MiB")  # fmt: skip


def report(rows, big, sizes, quick, plot_name) -> tuple[str, list[Target]]:
    names = list(sizes)
    algos = [a for a in (*TABULAR, *DEEP) if any(r["algo"] == a for r in rows)]
    find = {(r["algo"], r["maze"]): r for r in rows}
    lines = [
        "# Big mazes: defaults, no flags",
        "",
        __doc__.split("\n\n", 2)[2].strip(),
        "",
        "Each cell: when the final policy became optimal for good (seconds from the start of "
        "learning, environment steps); the run's seconds (`train.main` as a user runs it: "
        "imports, the world, the optimum, learning, evaluations, writing the run) and the "
        "evaluations' share of them (scoring, logs, checkpoints; in brackets their share of the "
        "learning loop alone, which on the small mazes lasts well under a second); the "
        "process's peak memory. The target reads the share of the run.",
        "",
        "| maze | free cells | optimal moves | " + " | ".join(algos) + " |",
        "|---|---|---|" + "---|" * len(algos),
    ]
    for name in names:
        cells, moves = sizes[name]
        lines.append(f"| {name} | {cells:,} | {moves:,} | "
                     + " | ".join(_cell(find.get((a, name))) for a in algos) + " |")
    lines += ["", f"![seconds to the optimum against free cells]({plot_name})", ""]
    lines += ["## Growth", "", "| learner | exponent of steps to the optimum in cells x moves | "
              "exponent of seconds in free cells | steps / (cells x moves) |", "|---|---|---|---|"]
    growth = {}
    for a in algos:
        pts = [(sizes[n], find[(a, n)]) for n in names if n.startswith("block")
               and (a, n) in find and find[(a, n)].get("to_optimum_steps")]
        if a in ("vi", "pi") or len(pts) < 2:
            continue
        work = [c * m for (c, m), _ in pts]
        steps = [r["to_optimum_steps"] for _, r in pts]
        k_steps = slope(work, steps)
        k_secs = slope([c for (c, _), _ in pts], [r["to_optimum_s"] for _, r in pts])
        ratios = ", ".join(f"{s / w:.1f}" for s, w in zip(steps, work, strict=True))
        growth[a] = k_steps
        lines.append(f"| {a} | {k_steps:.2f} | {k_secs:.2f} | {ratios} |")
    if big:
        lines += ["", f"## A {BIG}x{BIG} block maze", "",
                  "| run | process seconds | peak memory | result |", "|---|---|---|---|"]
        for r in big:
            what = "failed: " + r["error"] if "error" in r else (
                f"optimality {r['optimality_ratio']:.2f}, {r['timesteps']:,} steps")
            lines.append(f"| {r['algo']} | {r['process_s']:.1f} | "
                         f"{(r.get('peak_mib') or 0) / 1024:.2f} GiB | {what} |")
    return "\n".join(lines), targets(rows, big, sizes, growth, quick)


def targets(rows, big, sizes, growth, quick) -> list[Target]:
    out = []
    big_mazes = [n for n in sizes if n in ("block 241x241", "gym-maze 100x100")]
    for algo in TABULAR:
        limit = PLANNER_SECONDS if algo in ("vi", "pi") else TD_SECONDS
        rs = [r for r in rows if r["algo"] == algo and r["maze"] in big_mazes]
        if not rs:
            continue
        ok = all(r.get("optimal") and r["seconds"] <= limit for r in rs)
        out.append(Target(f"{algo}: final policy optimal on " + " and ".join(big_mazes),
                          f"<= {limit:g} s each",
                          "; ".join(f"{r['maze']}: " + ("failed" if "error" in r else
                                    f"{'optimal' if r['optimal'] else 'not optimal'}, "
                                    f"{r['seconds']:.1f} s") for r in rs), ok))  # fmt: skip
    for algo in DEEP:
        rs = [r for r in rows if r["algo"] == algo and r["maze"] == "block 61x61"]
        for r in rs:
            ok = "error" not in r and r["optimal"] and r["seconds"] <= DEEP_SECONDS
            out.append(Target(f"{algo}: optimal on the 61x61 block maze", f"<= {DEEP_SECONDS} s",
                              _cell(r), ok))
    shares = [(r["eval_s"] / max(r["seconds"], 1e-9), r) for r in rows
              if "error" not in r and r["algo"] in TABULAR[:4]]
    if shares:
        worst, r = max(shares, key=lambda x: x[0])
        learning = max((x["eval_s"] / max(x["learning_s"], 1e-9), x) for _, x in shares
                       if x["learning_s"] >= 1.0) if any(x["learning_s"] >= 1.0
                                                         for _, x in shares) else None
        extra = (f"; of the learning loop where it lasts >= 1 s: worst {learning[0]:.0%} "
                 f"({learning[1]['algo']}, {learning[1]['maze']})") if learning else ""
        out.append(Target("evaluation's share of a run's time, q/sarsa/bqsa/immune, every "
                          "maze", "<= 10%", f"worst {worst:.0%} ({r['algo']}, {r['maze']})"
                          + extra, worst <= 0.10))  # fmt: skip
    if growth:
        worst = max(growth.values())
        out.append(Target("steps to the optimum grow no faster than cells x optimal moves",
                          "exponent <= 1", ", ".join(f"{a} {k:.2f}" for a, k in growth.items()),
                          worst <= 1.0 + 0.05))
    for r in big:
        ok = "error" not in r and r["process_s"] <= BIG_SECONDS and r["peak_mib"] / 1024 <= BIG_GIB
        out.append(Target(f"{BIG}x{BIG} maze: `{r['algo']}` loads, "
                          + ("plans and scores" if r["algo"] == "vi" else "starts training"),
                          f"<= {BIG_SECONDS:g} s, <= {BIG_GIB:g} GiB",
                          "failed" if "error" in r else
                          f"{r['process_s']:.1f} s, {r['peak_mib'] / 1024:.2f} GiB", ok))
    return out


if __name__ == "__main__":
    sys.exit(main())
