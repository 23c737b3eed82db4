"""Evolutionary neural networks (`--algo es`) on the swing and a maze: the evolved policy's
amplitude against the reference controller's, with generations, environment steps and seconds.

    python -m benchmarks.evolution          # the swing's three modes, regular-5x5 (~5 min)
    python -m benchmarks.evolution --quick  # tiny budgets (a smoke test, < 20 s)

Each run is `train.py --algo es` with the preset (hyperparams/es.yml), seed 0, two worker
processes. Writes benchmarks/results/evolution.md and evolution.png (the `-quick` variants for
`--quick`); every number in them comes from a run made by this script, whose directories are
kept under benchmarks/results/runs/evolution/ (git-ignored).
"""

from __future__ import annotations

import argparse
import csv
import io
import os
import platform
import sys
import time
from pathlib import Path

from agents.runs.run_config import read_config
from benchmarks.common import RESULTS, ROOT, Target, machine_lines, run_command, write_results
from envs.swing.env import RANDOM_START_DEG, REWARDS
from safeio import atomic

TARGET = 0.95  # of the reference amplitude
SWING = ["swing:rotational", "swing:parametric", "swing:combined"]
GOAL, GOAL_SECONDS = 1.0, 120.0  # issue 19: >= 100% of the reference, <= 2 minutes each
MAZE = "maze:regular-5x5"
QUICK_HP = ["population=8", "rollout_steps=100", "elite=1", "parents=3"]
QUICK_STEPS = {"swing": 2400, "maze": 200_000}  # three swing generations of 8 x 100 steps


def run(spec: str, seed: int, hp: list[str], budget: int | None, out: Path) -> dict:
    """One `train.py` run; its eval.json, progress rows and wall time."""
    args = ["--algo", "es", "--env", spec, "--seed", str(seed)]
    if budget is not None:
        args += ["--timesteps", str(budget)]
    for item in hp:
        args += ["--hp", item]
    started = time.perf_counter()
    result = run_command(args, out).eval_json()
    seconds = time.perf_counter() - started
    config = read_config(out)
    with (out / "progress.csv").open(newline="") as f:
        rows = [r for r in csv.DictReader(f) if r.get("evolution/generation")]
    return {"spec": spec, "result": result, "rows": rows, "seconds": seconds,
            "hp": config["hyperparams"], "env": config.get("env_kwargs") or {}}  # fmt: skip


def first_reaching(rows: list[dict], key: str, value: float) -> dict | None:
    for row in rows:
        if row.get(key) and float(row[key]) >= value:
            return row
    return None


def training(hp: dict, env: dict) -> str:
    """What a run's rollouts were: observation, reward, starts, rollouts x decisions."""
    obs = {"phase": "phase states", "harmonics": "phase harmonics"}.get(
        env.get("observation"), "Box"
    )
    if hp.get("hidden") == []:
        obs += ", no hidden layer"
    widest, narrowest = (
        env.get("random_start_deg", RANDOM_START_DEG),
        env.get("random_start_min_deg", 0),
    )
    if not env.get("random_start"):
        start = "the world's start"
    elif narrowest == widest:
        start = f"starts at +-{widest:g} deg"
    elif narrowest > 0:
        start = f"starts at {narrowest:g}-{widest:g} deg either side"
    else:
        start = f"starts within +-{widest:g} deg"
    reward = env.get("reward", REWARDS[0])  # the world's default: the seed's energy
    return f"{obs}, {reward} reward, {start}, {hp['rollouts']} x {hp['rollout_steps']}"


def swing_summary(r: dict) -> dict:
    res = r["result"]
    ref = res["reference_amplitude_deg"]
    for row in r["rows"]:
        if row.get("eval/amplitude_deg"):
            row["ratio"] = float(row["eval/amplitude_deg"]) / ref if ref > 0 else 0.0
    hit = first_reaching(r["rows"], "ratio", TARGET)
    return {
        "world": r["spec"],
        "training": training(r["hp"], r["env"]),
        "amplitude": f"{res['amplitude_deg']:.1f}",
        "reference": f"{ref:.1f}",
        "ratio": f"{res['amplitude_ratio']:.3f}",
        "ok": "yes" if res["amplitude_ratio"] >= TARGET else "no",
        "generations": int(float(r["rows"][-1]["evolution/generation"])),
        "steps": f"{res['timesteps']:,}",
        "hit": "-" if hit is None else
               f"{int(float(hit['evolution/generation']))} ({int(hit['time/total_timesteps']):,})",
        "best": f"{float(r['rows'][-1]['evolution/best_fitness']):.2f}",
        "seconds": f"{r['seconds']:.1f}",
    }  # fmt: skip


def plot(path: Path, swing_runs: list[dict], maze_run: dict | None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = 3 if maze_run is not None else 2
    fig, axes = plt.subplots(1, panels, figsize=(5 * panels, 4))
    for r in swing_runs:
        rows = [row for row in r["rows"] if "ratio" in row]
        x = [int(row["time/total_timesteps"]) for row in rows]
        axes[0].plot(x, [row["ratio"] for row in rows], label=r["spec"])
        gens = [int(float(row["evolution/generation"])) for row in r["rows"]]
        line = axes[1].plot(gens, [float(row["evolution/best_fitness"]) for row in r["rows"]],
                            label=f"{r['spec']} best")  # fmt: skip
        axes[1].plot(gens, [float(row["evolution/mean_fitness"]) for row in r["rows"]], "--",
                     color=line[0].get_color(), label=f"{r['spec']} mean")  # fmt: skip
    axes[0].axhline(TARGET, color="grey", lw=0.8, ls=":", label=f"{TARGET:.0%} of the reference")
    axes[0].set(xlabel="environment steps", ylabel="amplitude / reference amplitude",
                title="swing: greedy policy, 600-s evaluation")  # fmt: skip
    axes[1].set(xlabel="generation", ylabel="fitness: energy gained in a rollout (J)",
                title="swing: fitness of the population")  # fmt: skip
    for ax in axes[:2]:
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    if maze_run is not None:
        rows = maze_run["rows"]
        gens = [int(float(row["evolution/generation"])) for row in rows]
        ratio = [float(row["eval/optimality_ratio"]) if row.get("eval/optimality_ratio") else None
                 for row in rows]  # fmt: skip
        axes[2].plot(gens, [float(row["evolution/best_fitness"]) for row in rows], label="best")
        axes[2].plot(gens, [float(row["evolution/mean_fitness"]) for row in rows], "--",
                     label="mean")  # fmt: skip
        axes[2].plot(gens, ratio, label="optimality ratio (eval)")
        axes[2].set(xlabel="generation", ylabel="fitness: mean return from random starts",
                    title=maze_run["spec"])  # fmt: skip
        axes[2].legend(fontsize=8)
        axes[2].grid(alpha=0.3)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    atomic.write_bytes(path, buffer.getvalue())


def report(png: Path, swing_runs, maze_run, load, wall, quick, command) -> str:
    rows = [swing_summary(r) for r in swing_runs]
    first = swing_runs[0]["hp"]
    pop, elite = first["population"], first["elite"]
    lines = [
        "# Evolutionary neural networks" + (" (quick smoke run)" if quick else ""),
        "",
        f"Command: `{command}` ({wall:.0f} s wall). Each run: `train.py --algo es --env WORLD "
        "--seed 0` with the preset of `hyperparams/es.yml`"
        + (f" and `--hp {' --hp '.join(QUICK_HP)}` on a tiny budget" if quick else "")
        + ", two worker processes (`--hp workers=2`). Machine: "
        f"{platform.machine()}, {os.cpu_count()} CPUs, {platform.system()} {platform.release()}; "
        f"Python {platform.python_version()}; load average (1 min) {load[0]:.1f} before, "
        f"{load[1]:.1f} after (the machine is shared with other jobs).",
        "",
        "## The swing",
        "",
        "Fitness: the energy gained (J) over each genome's training rollouts (column "
        "`training`: the observation, the reward, where the rollouts start and how many of how "
        "many decisions; every genome of a generation plays the same starts); population "
        f"{pop}, elite {elite}. Score: the greedy policy's settled amplitude over a whole 600-s "
        "evaluation episode from the world's start (seed 0), against the reference bang-bang "
        "controller's in the same world (`evaluate.py --optimum --env WORLD`), after every "
        "generation.",
        "",
        f"| world | training | amplitude (deg) | reference (deg) | ratio | >= {TARGET:.0%} "
        f"| generations | env steps | first >= {TARGET:.0%}: generation (steps) "
        "| best fitness (J) | seconds |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in rows:
        lines.append(
            f"| `{s['world']}` | {s['training']} | {s['amplitude']} | {s['reference']} "
            f"| {s['ratio']} | {s['ok']} "
            f"| {s['generations']} | {s['steps']} | {s['hit']} | {s['best']} | {s['seconds']} |"
        )
    if maze_run is not None:
        res, mrows = maze_run["result"], maze_run["rows"]
        hit = first_reaching(mrows, "eval/optimality_ratio", 1.0)
        lines += [
            "",
            "## A maze",
            "",
            f"`{maze_run['spec']}`, one-hot states, hidden layers {maze_run['hp']['hidden']} "
            "(none: a table of action preferences), exploring starts, "
            f"{maze_run['hp']['rollouts']} rollouts per genome from random cells, population "
            f"{maze_run['hp']['population']}, stop once optimal from the maze's start.",
            "",
            "| maze | optimality ratio | generations | env steps | seconds |",
            "|---|---|---|---|---|",
            f"| `{maze_run['spec']}` | {res['optimality_ratio']:.3f} | "
            f"{int(float(hit['evolution/generation'])) if hit else '-'} | "
            f"{res['timesteps']:,} | {maze_run['seconds']:.1f} |",
        ]
    lines += ["", f"![curves]({png.name})", "", "## Machine", "", *machine_lines()]
    return "\n".join(lines)


def targets(swing_runs, maze_run) -> list[Target]:
    found = []
    for r in swing_runs:
        ratio = r["result"]["amplitude_ratio"]
        found.append(Target(f"es on {r['spec']}, seed 0: amplitude / reference amplitude",
                            f">= {GOAL:g}", f"{ratio:.3f}", ratio >= GOAL))  # fmt: skip
        found.append(Target(f"es on {r['spec']}, seed 0: seconds", f"<= {GOAL_SECONDS:g}",
                            f"{r['seconds']:.0f}", r["seconds"] <= GOAL_SECONDS))  # fmt: skip
    if maze_run is not None:
        ratio = maze_run["result"]["optimality_ratio"]
        found.append(Target(f"es on {maze_run['spec']} (one-hot), seed 0: optimality ratio",
                            "1.0", f"{ratio:.3f}", ratio >= 1.0))  # fmt: skip
    return found


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="tiny budgets (a smoke test)")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    suffix = "-quick" if args.quick else ""
    runs_dir = RESULTS / "runs" / f"evolution{suffix}"
    runs_dir.mkdir(parents=True, exist_ok=True)
    load_before = os.getloadavg()[0]
    started = time.perf_counter()
    hp = ["workers=2", *(QUICK_HP if args.quick else [])]
    specs = SWING[:1] if args.quick else SWING
    swing_runs = []
    for spec in specs:
        budget = QUICK_STEPS["swing"] if args.quick else None
        out = runs_dir / f"{spec.replace(':', '-')}-s{args.seed}"
        swing_runs.append(run(spec, args.seed, hp, budget, out))
        print(f"{spec}: {swing_summary(swing_runs[-1])}", flush=True)
    maze_spec = "maze:regular-3x3" if args.quick else MAZE
    maze_run = run(maze_spec, args.seed, hp[:1], QUICK_STEPS["maze"] if args.quick else None,
                   runs_dir / f"{maze_spec.replace(':', '-')}-s{args.seed}")  # fmt: skip
    print(f"{maze_spec}: optimality ratio {maze_run['result']['optimality_ratio']}", flush=True)
    wall = time.perf_counter() - started
    load = (load_before, os.getloadavg()[0])
    png = RESULTS / f"evolution{suffix}.png"
    plot(png, swing_runs, maze_run)
    command = "python -m benchmarks.evolution" + (" --quick" if args.quick else "")
    text = report(png, swing_runs, maze_run, load, wall, args.quick, command)
    out = write_results("evolution", args.quick, text, targets(swing_runs, maze_run), command, wall)
    print(f"wrote {out.relative_to(ROOT)} and {png.relative_to(ROOT)} ({wall:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
