"""Seed 002 on the swing: amplitude against episode for each learner beside the reference
controllers, the best table of the study's four states and of the tabular presets' phase
observation, and the study's e / alpha / gamma sweeps (its Figs. 2.5-2.10).

    .venv/bin/python -m benchmarks.swing_learning            # full (about 30 minutes, 2 cores)
    .venv/bin/python -m benchmarks.swing_learning --quick    # tiny budgets (a smoke test)

Writes benchmarks/results/swing_learning.md (or swing_learning-quick.md) and PNG plots beside
it. Every run is `train.py`'s own configuration for the command line printed beside it (preset +
overrides), trained in memory by `agents.runs.training.run_training`
(`benchmarks.common.run_command`); the greedy policy is scored by the world's evaluator
(`envs.evaluation.world_evaluator`: one 600 s episode, `eval_seconds`, from rest, or from the
30-degree push of standing pumping; amplitude = mean half swing of its last 10 s, the settled
amplitude) every few episodes. Every world has the default bearings.
"""

from __future__ import annotations

import argparse
import itertools
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from agents import ALGOS
from agents.monitor import TrainingMonitor
from agents.runs.training import TrainingHooks
from benchmarks.common import RESULTS, Target, machine_lines, run_command, write_results
from benchmarks.engine import add_engine_flag, run_all, start_engine
from envs.swing import evaluate_swing_policy, reference_amplitude
from envs.swing.params import ACTION_NAMES
from safeio import atomic

# (spec, world options every run of it gets): the defaults everywhere.
WORLDS: dict[str, list[str]] = {
    "swing:rotational": [],
    "swing:parametric": [],
    "swing:combined": [],
}
TABULAR = ["q", "sarsa", "bqsa", "immune"]
DEEP = ["es", "dqn", "ppo"]
# bqsa with seed 002's own setup (`--preset study`: its four states, the total energy as reward,
# a decision every 0.05 s), beside the default preset.
VARIANTS = {"bqsa, study setup": ("bqsa", ["--preset", "study"])}
TABULAR_ROWS = TABULAR + list(VARIANTS)
# The study's sweeps (its Figs. 2.5-2.10 name the parameters, not all their values); gamma 0 is
# the seated preset's own.
SWEEPS = {
    "epsilon": [0.05, 0.2, 0.5, 0.9],
    "alpha": [0.1, 0.5, 0.9],
    "gamma": [0.0, 0.5, 0.9, 0.99],
}
SWEEP_ALGOS = ["q", "sarsa", "bqsa"]
SWEEP_WORLD = "swing:rotational"
PHASE_BINS = 8  # the tabular presets' phase observation (hyperparams/*.yml `swing`)
STATE_SPACES = {"discrete": "4-state (the study's)", "phase": f"{PHASE_BINS}-phase-bin"}


class AmplitudeCurve(TrainingHooks):
    """Keeps (episodes, amplitude) at each evaluation."""

    def __init__(self):
        self.curve: list[tuple[int, float]] = []

    def after_eval(self, monitor: TrainingMonitor, metrics: dict) -> None:
        self.curve.append((monitor.episodes, metrics["amplitude_deg"]))


def run(argv: list[str]) -> dict:
    """One run of `train.py ARGV` in memory: its amplitude curve and final score."""
    curve = AmplitudeCurve()
    result = run_command(argv, hooks=[curve])
    final = result.metrics
    return {
        "command": "python train.py " + " ".join(argv),
        "curve": curve.curve,
        "amplitude_deg": final["amplitude_deg"],
        "reference_amplitude_deg": final["reference_amplitude_deg"],
        "amplitude_ratio": final["amplitude_ratio"],
        "timesteps": result.timesteps,
        "episodes": result.episodes,
        "seconds": result.wall_seconds,
    }


# -- the best table of a state space: every one of them tried --------------------------------------
def best_table(job: tuple[str, str]) -> tuple[float, tuple[int, ...]]:
    """The best deterministic table (amplitude deg, actions) of the study's four states
    (`discrete`) or of the presets' phase bins (`phase`: one action per bin whatever the
    posture, so 2^8 tables), each scored on the evaluation episode. `job`: (spec, observation)."""
    spec, observation = job
    mode = spec.split(":")[1]
    n_actions = len(ACTION_NAMES[mode])
    kwargs: dict = {"observation": observation}
    n_states = 4
    if observation == "phase":
        kwargs["phase_bins"] = n_states = PHASE_BINS
    scored = []
    for table in itertools.product(range(n_actions), repeat=n_states):
        per_state = np.repeat(np.array(table), n_actions if observation == "phase" else 1)
        metrics = evaluate_swing_policy(lambda s, a=per_state: a[int(s)], mode, **kwargs)
        scored.append((metrics["amplitude_deg"], table))
    return max(scored)


def best_tables(quick: bool, workers: int) -> dict[str, dict[str, tuple[float, tuple]]]:
    """Per world, the best table of each state space (combined's 4^8 phase tables: not tried)."""
    if quick:
        return {}
    jobs = [(spec, "discrete") for spec in WORLDS]
    jobs += [(spec, "phase") for spec in WORLDS if spec != "swing:combined"]
    best: dict[str, dict] = {spec: {} for spec in WORLDS}
    for (spec, observation), result in zip(
        jobs, run_all(best_table, jobs, workers, "best tables"), strict=True
    ):
        if result is not None:
            best[spec][observation] = result
    return best


# -- the report ----------------------------------------------------------------------------------
def seeds_for(spec: str, label: str, quick: bool) -> int:
    """Seeds per learner: 5 for bqsa where issue 19 judges it (seated, standing: 4 of 5 must
    reach 90% of the reference), es 1 (seed 0), 3 for the others (dqn and ppo: 3 of 3 on every
    mode)."""
    if quick:
        return 1
    if label == "bqsa" and spec != "swing:combined":
        return 5
    if label == "es":  # issue 19 judges es on seed 0 (benchmarks/evolution.py times it alone)
        return 1
    return 3 if (spec != "swing:combined" or label in DEEP) else 2


def learner_jobs(
    episodes: int, deep_steps: int | None, quick: bool, extra: list[str]
) -> list[tuple[str, str, int, list]]:
    jobs = []
    for spec, world in WORLDS.items():
        for label in TABULAR_ROWS + [a for a in DEEP if a in ALGOS]:
            algo, flags = VARIANTS.get(label, (label, []))
            # es, dqn and ppo: their presets' budgets (`deep_steps` only for --quick)
            budget = ["--episodes", str(episodes)]
            if label not in TABULAR_ROWS:
                budget = [] if deep_steps is None else ["--timesteps", str(deep_steps)]
            for seed in range(seeds_for(spec, label, quick)):
                argv = ["--algo", algo, "--env", spec, *budget, "--seed", str(seed), *flags]
                if world or extra:
                    argv += ["--hp", *world, *extra]
                jobs.append((spec, label, seed, argv))
    return jobs


def sweep_jobs(
    episodes: int, seeds: int, more: list[str]
) -> list[tuple[str, str, float, int, list]]:
    jobs = []
    for algo in SWEEP_ALGOS:
        for name, values in SWEEPS.items():
            for value in values:
                extra = [f"{name}={value}"]
                if algo == "bqsa" and name != "epsilon":  # its backward pass's the same
                    extra.append(f"{name}_b={value}")
                if name == "epsilon":  # a constant e, as the sweep varies it
                    extra.append("epsilon_schedule=constant")
                for seed in range(seeds):
                    argv = ["--algo", algo, "--env", SWEEP_WORLD, "--episodes", str(episodes),
                            "--seed", str(seed),
                            "--hp", *WORLDS[SWEEP_WORLD], *extra, *more]  # fmt: skip
                    jobs.append((algo, name, value, seed, argv))
    return jobs


def median_iqr(values: list[float]) -> str:
    if len(values) == 1:
        return f"{values[0]:.2f}"
    q1, q2, q3 = np.percentile(values, [25, 50, 75])
    return f"{q2:.2f} [{q1:.2f}, {q3:.2f}]"


def plot_learners(results, references, best, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(WORLDS), figsize=(6 * len(WORLDS), 4), squeeze=False)
    for ax, spec in zip(axes[0], WORLDS, strict=True):
        for algo in TABULAR_ROWS + DEEP:
            runs = [r for (s, a, _), r in results.items() if s == spec and a == algo]
            if not runs:
                continue
            n = min(len(r["curve"]) for r in runs)
            x = [e for e, _ in runs[0]["curve"][:n]]
            y = np.median([[v for _, v in r["curve"][:n]] for r in runs], axis=0)
            ax.plot(x, y, marker=".", label=f"{algo} ({len(runs)} seed{'s' * (len(runs) > 1)})")
        ax.axhline(references[spec], color="k", ls="--", label="reference controller")
        for observation, style in (("discrete", ":"), ("phase", "-.")):
            if observation in best.get(spec, {}):
                ax.axhline(best[spec][observation][0], color="grey", ls=style,
                           label=f"best {STATE_SPACES[observation]} table")  # fmt: skip
        ax.set_title(spec)
        ax.set_xlabel("episode")
        ax.set_ylabel("greedy amplitude (deg)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize="small")
    save(fig, path)


def plot_sweeps(results, reference: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(SWEEPS), figsize=(6 * len(SWEEPS), 7), squeeze=False)
    for col, (name, values) in enumerate(SWEEPS.items()):
        for value in values:
            runs = [
                r for (a, n, v, _), r in results.items() if a == "bqsa" and n == name and v == value
            ]
            n = min(len(r["curve"]) for r in runs)
            x = [e for e, _ in runs[0]["curve"][:n]]
            ys = np.array([[v for _, v in r["curve"][:n]] for r in runs])
            axes[0][col].plot(x, ys.mean(axis=0), marker=".", label=f"{name} = {value}")
            axes[1][col].plot(x, ys.std(axis=0), marker=".", label=f"{name} = {value}")
        axes[0][col].axhline(reference, color="k", ls="--", label="reference controller")
        axes[0][col].set_title(f"bqsa on {SWEEP_WORLD}: {name}")
        axes[0][col].set_ylabel("mean greedy amplitude (deg)")
        axes[1][col].set_ylabel("standard deviation (deg)")
        for row in (0, 1):
            axes[row][col].set_xlabel("episode")
            axes[row][col].grid(alpha=0.3)
            axes[row][col].legend(fontsize="small")
    save(fig, path)


def save(fig, path: Path) -> None:
    import io

    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    atomic.write_bytes(path, buffer.getvalue())


def without_failures(pairs) -> dict:
    """(job key, result) pairs as a dict, less the runs that failed (engine.FAILED names them)."""
    return {key: result for key, result in pairs if result is not None}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny budgets: a smoke test")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    add_engine_flag(parser)
    args = parser.parse_args(argv)
    start_engine(args, "benchmarks.swing_learning")
    quick = args.quick
    episodes, deep_steps = (3, 100) if quick else (100, None)
    sweep_episodes, sweep_seeds = (2, 1) if quick else (60, 5)
    # Quick: 5-second episodes, evaluated every episode over 20 s (budgets mean nothing then).
    extra = ["env.episode_seconds=5", "env.eval_seconds=20", "eval_every=100"] if quick else []
    suffix = "-quick" if quick else ""
    started = time.perf_counter()

    references = {}
    for spec, world in WORLDS.items():
        kwargs = dict(a.removeprefix("env.").split("=") for a in world)
        references[spec] = reference_amplitude(spec.split(":")[1], **kwargs)[
            "reference_amplitude_deg"
        ]
    best = best_tables(quick, args.workers)
    jobs = learner_jobs(episodes, deep_steps, quick, extra)
    learned = without_failures(
        zip(
            [(s, a, seed) for s, a, seed, _ in jobs],
            run_all(run, [j[-1] for j in jobs], args.workers, "learners"),
            strict=True,
        )
    )
    sjobs = sweep_jobs(sweep_episodes, sweep_seeds, extra)
    swept = without_failures(
        zip(
            [j[:4] for j in sjobs],
            run_all(run, [j[-1] for j in sjobs], args.workers, "sweeps"),
            strict=True,
        )
    )

    lines = [
        "# Seed 002: learning to pump the swing",
        "",
        f"Written by `python -m benchmarks.swing_learning{' --quick' if quick else ''}` in "
        f"{time.perf_counter() - started:.0f} s on {os.cpu_count()} cores "
        f"({platform.processor() or platform.machine()}, Python {platform.python_version()}), "
        f"{args.workers} runs at a time; load average at the end "
        f"{open('/proc/loadavg').read().split()[0] if Path('/proc/loadavg').exists() else '?'}.",
        "",
        "Amplitude: the greedy policy's settled amplitude: one 600 s evaluation episode "
        "(`eval_seconds`), mean half swing of its last 10 s (deg), at the end of the run. Default "
        "bearings (lubricated, mu 0.03) in every world. Tabular learners with their `swing` "
        f"preset see the phase observation ({PHASE_BINS} bins x the robot's posture) and the "
        "pendulum reward; `bqsa, study setup` is seed 002's own (`--preset study`: its four "
        "states, the total energy, a decision every 0.05 s). dqn and ppo with their presets see "
        "the same phase states (one-hot) and reward; es (its presets' budgets, seed 0) the phase "
        "states seated, the phase harmonics standing (a linear policy) and the Box observation "
        "combined.",
        "",
        "## Learners against the reference controllers",
        "",
        "| world | reference (deg) | best 4-state table (deg) | best phase table (deg) | learner "
        "| seeds | final amplitude, median [IQR] (deg) | seeds >= 90% | ratio, median | "
        "episodes | s per run |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]

    def table_cell(spec: str, observation: str) -> str:
        found = best.get(spec, {}).get(observation)
        return f"{found[0]:.2f} {found[1]}" if found else "-"

    def hits(spec: str, label: str) -> tuple[int, int]:
        """(runs of `label` on `spec` at >= 90% of the reference, runs)."""
        found = [r["amplitude_ratio"] >= 0.9 for (s, a, _), r in learned.items()
                 if s == spec and a == label]  # fmt: skip
        return sum(found), len(found)

    for spec in WORLDS:
        for algo in TABULAR_ROWS + DEEP:
            runs = [r for (s, a, _), r in learned.items() if s == spec and a == algo]
            if not runs:
                continue
            got, of = hits(spec, algo)
            lines.append(
                f"| `{spec}` | {references[spec]:.2f} | {table_cell(spec, 'discrete')} | "
                f"{table_cell(spec, 'phase')} | {algo} | {len(runs)} | "
                f"{median_iqr([r['amplitude_deg'] for r in runs])} | {got} of {of} | "
                f"{statistics.median(r['amplitude_ratio'] for r in runs):.2f} | "
                f"{runs[0]['episodes']} | {statistics.median(r['seconds'] for r in runs):.1f} |"
            )
    lines += [
        "",
        "A best table is found by trying every table of its state space (the study's four "
        f"states: 2^4 or 4^4; the phase bins: 2^{PHASE_BINS}, one action per bin whatever the "
        "posture) on the evaluation episode: what a perfect tabular learner could reach there. "
        "The four states switch only at the bottom and at the ends themselves, so standing "
        "pumping, whose 0.52 s stand-up must straddle the bottom, cannot outpump the bearings "
        "with any of them.",
        "",
        f"![learners](swing-learners{suffix}.png)",
        "",
        "## The study's sweeps (Figs. 2.5-2.10)",
        "",
        f"`{SWEEP_WORLD}`, {sweep_episodes} episodes, {sweep_seeds} seeds, each value with the "
        "learner's preset otherwise (epsilon sweeps hold e constant; bqsa's backward pass takes "
        "the same alpha and gamma). Final greedy amplitude, median [IQR] (deg):",
        "",
        "| parameter | value | " + " | ".join(SWEEP_ALGOS) + " |",
        "|---|---|" + "---|" * len(SWEEP_ALGOS),
    ]
    for name, values in SWEEPS.items():
        for value in values:
            cells = []
            for algo in SWEEP_ALGOS:
                runs = [r for (a, n, v, _), r in swept.items() if (a, n, v) == (algo, name, value)]
                cells.append(median_iqr([r["amplitude_deg"] for r in runs]))
            lines.append(f"| {name} | {value} | " + " | ".join(cells) + " |")
    lines += ["", f"![sweeps](swing-sweeps{suffix}.png)", "", "## Commands", ""]
    for r in learned.values():
        lines.append(f"- `{r['command']}`: {r['amplitude_deg']:.2f} deg, {r['seconds']:.1f} s")
    lines.append(f"- sweeps: `{next(iter(swept.values()))['command']}` and so on for each value")
    lines += ["", "## Machine", "", *machine_lines()]

    def seconds(spec: str, label: str) -> float:
        runs = [r["seconds"] for (s, a, _), r in learned.items() if s == spec and a == label]
        return max(runs, default=float("nan"))

    targets = [
        Target("rotational reference under the default bearings (deg)", ">= 10",
               f"{references['swing:rotational']:.1f}", references["swing:rotational"] >= 10),
    ]  # fmt: skip
    for spec in ("swing:rotational", "swing:parametric"):
        got, of = hits(spec, "bqsa")
        targets.append(Target(f"bqsa on {spec}: seeds >= 90% of the reference at the end of "
                              f"{episodes} episodes", ">= 4 of 5", f"{got} of {of}",
                              got >= 4 and of >= 5 if not quick else None))  # fmt: skip
    for spec in WORLDS:
        es = learned.get((spec, "es", 0), {})
        ratio = es.get("amplitude_ratio", 0.0)
        # its time alone with two workers (<= 120 s): benchmarks/evolution.py
        targets.append(Target(f"es on {spec}, seed 0: ratio (s, beside another run)", ">= 1.00",
                              f"{ratio:.2f} ({es.get('seconds', float('nan')):.0f} s)",
                              ratio >= 1.0 if not quick else None))  # fmt: skip
        for label in ("dqn", "ppo"):
            got, of = hits(spec, label)
            slow = seconds(spec, label)
            targets.append(Target(f"{label} on {spec}: seeds >= 90% (slowest run)",
                                  "3 of 3, <= 600 s", f"{got} of {of} ({slow:.0f} s)",
                                  (got >= 3 and slow <= 600) if not quick else None))  # fmt: skip
    plot_learners(learned, references, best, RESULTS / f"swing-learners{suffix}.png")
    plot_sweeps(swept, references[SWEEP_WORLD], RESULTS / f"swing-sweeps{suffix}.png")
    command = "python -m benchmarks.swing_learning" + (" --quick" if quick else "")
    out = write_results("swing_learning", quick, "\n".join(lines), targets, command,
                        time.perf_counter() - started)  # fmt: skip
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
