"""Seed 000 (Ji, Wu and Sid-Ahmed 2007, immune Q-learning) on the compound maze: Fig. 2 and
Table 1 under each reading the paper's text allows, side by side, and a verdict per claim
computed from the numbers (issue 20).

    .venv/bin/python -m benchmarks.seed000 --workers 2   # full: 10 seeds (20 min, 2 shared cores)
    .venv/bin/python -m benchmarks.seed000 --quick       # 2 seeds, tiny budgets (a smoke test)

Writes benchmarks/results/seed000.md / .json (or seed000-quick.*) and seed000-fig2.png beside
them. The runs (set up in benchmarks/seed000_runs.py) are benchmarks/tabular.py's (each
learner's preset for `compound` with the overrides its row names, the greedy policy scored by
the world's evaluator after every episode); here the scorer also measures the paper's own
ratio against the cheapest path, and a hook records the environment steps at each episode's
end.

Readings (what the paper leaves open, and each choice we try):
- Boltzmann's temperature: the exploration rule's decaying schedule (T = 3, x0.98 per episode)
  and constant temperatures on the scale of the Q-values (T = 10, 50, 100).
- Which clone becomes the action: `farthest` (the pseudo-code's loop: the drawn clone whose
  Q differs most from the greedy action's) or `roulette` (a clone with probability proportional
  to that affinity: "it will be used in the algorithm to decide the probability of next
  action"); `--hp clone_selection`, agents/tabular/exploration.py.
- Table 1's "iterations": episodes, or environment steps, to the threshold (the same runs).
- Q0: 0 (the paper: "arbitrarily") and the optimistic 100 of the compound presets.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from benchmarks.common import RESULTS, Target, machine_lines, write_results
from benchmarks.engine import add_engine_flag, done, run_all, start_engine
from benchmarks.seed000_runs import (
    FIG2,
    FIG2_INITS,
    FIG2_MARKS,
    FIG2_SKIP,
    FULL,
    QUICK,
    SELECTIONS,
    TABLE1_NC,
    TABLE1_THRESHOLDS,
    Plan,
    Seed000Run,
    fig2_config,
    run_seed000,
    table1_configs,
)
from benchmarks.tabular import (
    RunResult,
    compound_available,
    fmt_summary,
    summary,
)


# -- Fig. 2 ----------------------------------------------------------------------------------------
def padded(curve: list[float], n: int) -> np.ndarray:
    """A curve to n episodes; a run stopped early keeps its last value."""
    out = np.asarray(curve[:n], dtype=np.float64)
    return np.concatenate([out, np.full(n - len(out), out[-1] if len(out) else 0.0)])


def fig2_marks(episodes: int) -> list[int]:
    return [e for e in FIG2_MARKS if e < episodes] + [episodes]


def fig2_medians(runs: list[RunResult], key: str, episodes: int) -> list[float]:
    """Median over seeds of each run's ratio (mean over starts) at each mark."""
    curves = np.array([padded(r.curve[key], episodes) for r in runs])
    return [float(np.median(curves[:, e - 1])) for e in fig2_marks(episodes)]


def plot_fig2(groups: dict[tuple[str, str], list[RunResult]], episodes: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    inits = sorted({init for _, init in groups}, key=list(FIG2_INITS).index)
    metrics = [
        ("cost_ratio", "cheapest cost / learned path cost"),
        ("cheapest_steps_ratio", "steps on the cheapest path / on the learned path (the paper's)"),
    ]
    fig, axes = plt.subplots(len(inits), 2, figsize=(13, 4.4 * len(inits)), squeeze=False)
    x = np.arange(1, episodes + 1)
    for row, init in enumerate(inits):
        for col, (key, label) in enumerate(metrics):
            ax = axes[row][col]
            for (name, i), runs in groups.items():
                if i != init:
                    continue
                curves = np.array([padded(r.curve[key], episodes) for r in runs])
                style = "--" if "roulette" in name else "-"
                ax.plot(x, np.median(curves, axis=0), style, label=name, lw=1.3)
                lo, hi = np.percentile(curves, [25, 75], axis=0)
                ax.fill_between(x, lo, hi, alpha=0.12)
            ax.set_xscale("log")
            ax.set_ylim(0, 1.05 if key == "cost_ratio" else None)
            ax.set_xlabel("episode")
            ax.set_ylabel(label, fontsize=9)
            ax.set_title(f"{init}: {label.split(' (')[0]}", fontsize=10)
            ax.legend(loc="upper left", fontsize=7)
    n = len(next(iter(groups.values())))
    fig.suptitle(f"Seed 000 Fig. 2 on the compound maze: median over {n} seeds (band: IQR)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def fig2_verdict(medians: dict[tuple[str, str], dict[str, list[float]]], key: str) -> dict:
    """Per init and Boltzmann reading: does immune > Boltzmann > greedy hold at every mark
    (medians over seeds)? `order` maps (init, Boltzmann row) to True / False."""
    order = {}
    for init in FIG2_INITS:
        greedy = medians.get(("greedy Q", init), {}).get(key)
        immune = medians.get(("immune, N_c = 1, farthest", init), {}).get(key)
        if greedy is None or immune is None:
            continue
        for name, (_, _, kind) in FIG2.items():
            if kind != "boltzmann" or (name, init) not in medians:
                continue
            b = medians[(name, init)][key]
            order[(init, name)] = all(g < v < i for g, v, i in zip(greedy, b, immune, strict=True))
    return order


def run_fig2_part(plan: Plan, workers: int, out: Path, suffix: str) -> tuple[list[str], dict]:
    configs = [
        fig2_config(name, init)
        for init in plan.inits
        for name in FIG2
        if (name, init) not in FIG2_SKIP
    ]
    jobs = [(c, s, plan.fig2_episodes, True) for c in configs for s in range(plan.seeds)]
    results = done(run_all(run_seed000, jobs, workers, "Fig. 2"))
    groups: dict[tuple[str, str], list[RunResult]] = {}
    for r in results:
        name, init = r.config.split(" | ")
        groups.setdefault((name, init), []).append(r)
    png = out / f"seed000-fig2{suffix}.png"
    plot_fig2(groups, plan.fig2_episodes, png)
    marks = fig2_marks(plan.fig2_episodes)
    keys = ("cost_ratio", "cheapest_steps_ratio", "optimality_ratio")
    medians = {g: {k: fig2_medians(runs, k, plan.fig2_episodes) for k in keys}
               for g, runs in groups.items()}  # fmt: skip
    head = " | ".join(f"ep {e}" for e in marks)
    lines = [
        f"| Q0 | learner | cost ratio: {head} | paper's ratio (cheapest path): {head} | "
        "episodes to cost ratio 0.9 | to cost-optimal |",
        "|---|---|" + "---|" * (2 * len(marks) + 2),
    ]
    for (name, init), runs in groups.items():
        cost = " | ".join(f"{v:.3f}" for v in medians[(name, init)]["cost_ratio"])
        paper = " | ".join(f"{v:.3f}" for v in medians[(name, init)]["cheapest_steps_ratio"])
        to90 = fmt_summary([r.first_at(0.9) for r in runs])
        lines.append(f"| {init} | {name} | {cost} | {paper} | {to90} | "
                     f"{fmt_summary([r.solved_at for r in runs])} |")  # fmt: skip
    fewest = ["| Q0 | learner | " + head + " |", "|---|---|" + "---|" * len(marks)]
    for (name, init), _ in groups.items():
        v = " | ".join(f"{x:.3f}" for x in medians[(name, init)]["optimality_ratio"])
        fewest.append(f"| {init} | {name} | {v} |")
    same = None
    far = groups.get(("immune, N_c = 1, farthest", "Q0 = 0"))
    rou = groups.get(("immune, N_c = 1, roulette", "Q0 = 0"))
    if far and rou:
        same = all(a.curve == b.curve for a, b in zip(far, rou, strict=True))
    data = {
        "marks": marks,
        "medians": {f"{n} | {i}": m for (n, i), m in medians.items()},
        "to_0.9": {
            f"{n} | {i}": summary([r.first_at(0.9) for r in runs])[0]
            for (n, i), runs in groups.items()
        },  # fmt: skip
        "order_cost": {f"{i} | {n}": v for (i, n), v in fig2_verdict(medians, keys[0]).items()},
        "order_paper": {f"{i} | {n}": v for (i, n), v in fig2_verdict(medians, keys[1]).items()},
        "nc1_readings_identical": same,
    }
    sections = [
        "## Fig. 2: optimal / learned path against episode (compound maze)",
        f"Median over {plan.seeds} seeds (0..{plan.seeds - 1}) of each run's ratio averaged "
        f"over all 368 starts, after episodes {', '.join(map(str, marks))} of "
        f"{plan.fig2_episodes}; alpha 1, gamma 1, each episode from a random cell (Rand(s)). "
        "**Cost ratio**: cheapest cost / learned path's cost (1: cost-optimal from every start). "
        "**Paper's ratio**: steps on the optimal path / steps on the learned path (the paper's "
        "Fig. 2 measure), the optimal path being the one the paper optimises, the cheapest "
        "(largest total reward, gamma = 1; fewest steps among equally cheap ones); a dearer "
        "path with fewer steps scores above 1, so this ratio is not capped at 1. Episodes to "
        "0.9: median [IQR] (k/n reached) of the cost ratio.",
        f"![Fig. 2]({png.name})",
        "\n".join(lines),
        "The ratio the earlier benchmark plotted as the paper's, steps on the *fewest-action* "
        "path / steps on the learned path (a cost-optimal policy scores below 1 on it), for "
        "comparison (medians):",
        "\n".join(fewest),
    ]
    if same is not None:
        sections.append(
            "N_c = 1 under both clone readings: "
            + ("identical curves, seed for seed (one clone: the same rule)." if same
               else "**the curves differ** (they should not: one clone is the same rule).")
        )  # fmt: skip
    return sections, data


# -- Table 1 ---------------------------------------------------------------------------------------
def table1_rows(results: list[Seed000Run]) -> tuple[list[str], dict]:
    eps = " | ".join(f"episodes to {t:g}" for t in TABLE1_THRESHOLDS)
    stp = " | ".join(f"steps to {t:g}" for t in TABLE1_THRESHOLDS)
    rows = [f"| N_c, selection | {eps} | {stp} | steps per episode | µs per step (learning) "
            "| ms per episode (learning) |",
            "|---|" + "---|" * (2 * len(TABLE1_THRESHOLDS) + 3)]  # fmt: skip
    data = {}
    for c in table1_configs():
        runs = [r for r in results if r.config == c.name]
        if not runs:
            continue
        cells = [fmt_summary([r.first_at(t) for r in runs]) for t in TABLE1_THRESHOLDS]
        cells += [fmt_summary([r.first_step_at(t) for r in runs]) for t in TABLE1_THRESHOLDS]
        steps = sum(r.timesteps for r in runs)
        episodes = sum(r.n_episodes for r in runs)
        learn = sum(r.seconds - r.eval_seconds for r in runs)
        cost = f"{steps / episodes:.0f} | {1e6 * learn / steps:.1f} | {1e3 * learn / episodes:.2f}"
        rows.append(f"| {c.name} | " + " | ".join(cells) + f" | {cost} |")
        data[c.name] = {
            "n_clones": round(c.hp["clone_beta"] * 8),
            "episodes_to": {
                f"{t:g}": summary([r.first_at(t) for r in runs])[0] for t in TABLE1_THRESHOLDS
            },  # fmt: skip
            "steps_to": {
                f"{t:g}": summary([r.first_step_at(t) for r in runs])[0] for t in TABLE1_THRESHOLDS
            },  # fmt: skip
            "us_per_step": 1e6 * learn / steps,
            "ms_per_episode": 1e3 * learn / episodes,
        }
    return rows, data


def reading_series(data: dict, selection: str, unit: str, threshold: str) -> list[float]:
    """Median iterations to `threshold` for N_c in TABLE1_NC under one reading."""
    out = []
    for n in TABLE1_NC:
        name = f"N_c = {n}" + ("" if n <= 1 else f", {selection}")
        out.append(data[name][unit][threshold] if name in data else math.nan)
    return out


def falls(series: list[float]) -> bool | None:
    """Iterations fall as N_c grows: each finite and lower than the last (N_c = 0, greedy,
    may be unsolved). None where no N_c >= 1 reached the threshold (nothing to compare)."""
    tail = series[1:]
    if not any(math.isfinite(v) for v in tail):
        return None
    ok = all(math.isfinite(v) for v in tail)
    ok = ok and all(tail[i + 1] < tail[i] for i in range(len(tail) - 1))
    return ok and (not math.isfinite(series[0]) or series[1] < series[0])


def run_table1_part(plan: Plan, workers: int) -> tuple[list[str], dict]:
    configs = table1_configs()
    jobs = [(c, s, plan.table1_episodes, False) for c in configs for s in range(plan.seeds)]
    results = done(run_all(run_seed000, jobs, workers, "Table 1"))
    rows, data = table1_rows(results)
    readings = {}
    lines = ["| reading | threshold | " + " | ".join(f"N_c = {n}" for n in TABLE1_NC)
             + " | falls as N_c grows |", "|---|---|" + "---|" * (len(TABLE1_NC) + 1)]  # fmt: skip
    for selection in SELECTIONS:
        for unit, label in (("episodes_to", "episodes"), ("steps_to", "env steps")):
            for t in TABLE1_THRESHOLDS:
                series = reading_series(data, selection, unit, f"{t:g}")
                ok = falls(series)
                readings[f"{selection} | {label} | {t:g}"] = ok
                cells = " | ".join("∞" if not math.isfinite(v) else f"{v:.0f}" for v in series)
                shown = {True: "yes", False: "no", None: "none reached it"}[ok]
                lines.append(f"| {selection}, {label} | {t:g} | {cells} | {shown} |")
    sections = [
        "## Table 1: iterations against N_c (compound maze)",
        f"Immune Q-learning's compound preset (alpha 1, gamma 1, Q0 = 0) with N_c held "
        f"constant; {plan.seeds} seeds, budget {plan.table1_episodes} episodes. The same runs "
        "counted two ways: episodes, and environment steps, until the mean cost ratio over all "
        "starts first reaches each threshold (median [IQR], (k/n) reached). N_c = 0 (greedy) "
        "and N_c = 1 are the same rule under both selection readings. Time per step and per "
        "episode leave out the scoring after each episode.",
        "\n".join(rows),
        "Medians by reading (the claim: iterations fall as N_c grows):",
        "\n".join(lines),
    ]
    return sections, {"rows": data, "falls": readings}


# -- verdicts --------------------------------------------------------------------------------------
def linear_fit_r2(x: list[float], y: list[float]) -> tuple[float, float]:
    """(slope, R^2) of the least-squares line y = a + b x."""
    xs, ys = np.asarray(x, float), np.asarray(y, float)
    b, a = np.polyfit(xs, ys, 1)
    residual = ys - (a + b * xs)
    total = ((ys - ys.mean()) ** 2).sum()
    return float(b), float(1 - (residual**2).sum() / total) if total > 0 else 0.0


def verdicts(fig2: dict | None, table1: dict | None) -> tuple[list[str], list[Target]]:
    lines, targets = [], []
    if fig2 is None:
        lines.append("- **Fig. 2** (immune > Boltzmann > greedy): not testable here (no run).")
    else:
        for key, what in (("order_cost", "cost ratio"), ("order_paper", "paper's ratio")):
            order = fig2[key]
            yes = [k for k, v in order.items() if v]
            no = [k for k, v in order.items() if not v]
            marks = ", ".join(map(str, fig2["marks"]))
            if yes:
                text = (f"**reproduced** on the {what} (medians at episodes {marks}) by "
                        + "; ".join(yes) + (f"; not by {'; '.join(no)}" if no else ""))  # fmt: skip
            else:
                text = (
                    f"**contradicted under every reading tried** on the {what} ({len(no)} readings)"
                )
            lines.append(f"- **Fig. 2** (ratio higher for immune than Boltzmann, much better than "
                         f"greedy), {what}: {text}.")  # fmt: skip
            targets.append(Target(f"seed 000 Fig. 2: immune > Boltzmann > greedy ({what})",
                                  "holds under some reading", f"{len(yes)} of {len(order)} "
                                  "(Q0, Boltzmann) readings", bool(yes)))  # fmt: skip
    if table1 is None:
        lines.append("- **Table 1** (iterations fall as N_c grows): not testable here (no run).")
        return lines, targets
    falls_by = table1["falls"]
    yes = [k for k, v in falls_by.items() if v]
    tested = [k for k, v in falls_by.items() if v is not None]
    untested = [k for k, v in falls_by.items() if v is None]
    if yes:
        text = f"**reproduced** by {'; '.join(yes)} (of {len(tested)} readings tested)"
    elif tested:
        text = (
            f"**contradicted under every reading tried** ({len(tested)} of selection | "
            "iterations | threshold: " + "; ".join(tested) + ")"
        )
    else:
        text = "**not testable**: no N_c reached any threshold within the budget"
    if untested and tested:
        text += f"; not testable (no N_c reached the threshold): {'; '.join(untested)}"
    lines.append(f"- **Table 1** (convergence speed increases with N_c; N_c in "
                 f"{TABLE1_NC}): {text}.")  # fmt: skip
    targets.append(Target("seed 000 Table 1: iterations fall as N_c grows", "some reading",
                          f"{len(yes)} of {len(tested)} readings tested",
                          bool(yes) if tested else None))  # fmt: skip
    rows = table1["rows"]
    for selection in SELECTIONS:
        pts = [
            (v["n_clones"], v["us_per_step"])
            for name, v in rows.items()
            if v["n_clones"] >= 1 and (v["n_clones"] == 1 or name.endswith(selection))
        ]
        if len(pts) < 3:
            continue
        slope, r2 = linear_fit_r2([p[0] for p in pts], [p[1] for p in pts])
        rising = slope > 0 and r2 >= 0.9
        per_step = ", ".join(f"{y:.1f}" for _, y in sorted(pts))
        lines.append(
            f"- **Time per iteration linear in N_c** ({selection}, µs per env step for N_c = "
            f"{', '.join(str(p[0]) for p in sorted(pts))}: {per_step}; slope {slope:.2f} µs per "
            f"clone, R² {r2:.2f}): "
            + ("**reproduced**" if rising else "**not reproduced**")
            + " (rising with R² >= 0.9 counts; timings share 2 cores with other work)."
        )
    return lines, targets


# -- main ------------------------------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 seeds, tiny budgets")
    parser.add_argument("--seeds", type=int, help="seeds per setting (default 10; quick 2)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=RESULTS)
    add_engine_flag(parser)
    args = parser.parse_args(argv)
    start_engine(args, "benchmarks.seed000")
    plan = QUICK if args.quick else FULL
    if args.seeds:
        plan = Plan(args.seeds, plan.fig2_episodes, plan.table1_episodes, plan.inits)
    args.out.mkdir(parents=True, exist_ok=True)
    suffix = "-quick" if args.quick else ""
    command = " ".join(["python -m benchmarks.seed000", *(sys.argv[1:] if argv is None else argv)])
    started = time.perf_counter()
    sections = [f"# Seed 000 under each reading{' (quick)' if args.quick else ''}",
                f"Written by `python -m benchmarks.seed000{' --quick' if args.quick else ''}`"
                "; what the numbers mean: `agents/tabular/TABULAR.md`."]  # fmt: skip
    fig2 = table1 = None
    if not compound_available():
        sections.append("Skipped: `envs.make('compound')` fails.")
    else:
        t0 = time.perf_counter()
        fig2_sections, fig2 = run_fig2_part(plan, args.workers, args.out, suffix)
        t1 = time.perf_counter()
        table1_sections, table1 = run_table1_part(plan, args.workers)
        t2 = time.perf_counter()
        lines, targets = verdicts(fig2, table1)
        sections += ["## Verdicts", "Computed from the tables below.", "\n".join(lines),
                     "Not the paper's: the episode cap (4 x cells = 1496 steps, then the "
                     "episode is truncated) is the world's, not in the paper; Q0 = 0 and "
                     "N_c = 1 (Fig. 2) are our choices (the paper initialises Q "
                     "\"arbitrarily\" and gives no N_c for Fig. 2, nor which N_c values Table 1 "
                     "tried); so are the Boltzmann temperatures, the 0.9 / 0.99 / 1 thresholds "
                     "and the budgets."]  # fmt: skip
        sections += fig2_sections + [f"_Fig. 2 took {t1 - t0:.0f} s._"]
        sections += table1_sections + [f"_Table 1 took {t2 - t1:.0f} s._"]
    took = time.perf_counter() - started
    sections.append(
        f"_`{command}`: {took:.0f} s on {args.workers} worker(s), "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"numpy {np.__version__}._"
    )
    text = "\n\n".join(sections)
    if fig2 is None:
        targets = []
    if args.out == RESULTS:
        path = write_results("seed000", args.quick,
                             text + "\n\n## Machine\n\n" + "\n".join(machine_lines()), targets,
                             command, took, fig2=fig2, table1=table1)  # fmt: skip
    else:
        path = args.out / f"seed000{suffix}.md"
        path.write_text(text + "\n")
    print(f"wrote {path} ({took:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
