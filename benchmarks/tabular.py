"""Benchmark the tabular learners and exploration rules: episodes until the greedy policy is
optimal from every start, median and IQR over seeds, on the bundled mazes (and the compound maze
when it exists). Seed 000's Fig. 2 and Table 1 are `benchmarks/seed000.py`, which reuses the
runs defined here (`Config`, `run_config`, `Curve`, `fmt_summary`).

    .venv/bin/python -m benchmarks.tabular            # full: 10 seeds, every maze (~12 minutes)
    .venv/bin/python -m benchmarks.tabular --quick    # 3 seeds, small mazes (under a minute)

Writes benchmarks/results/tabular.md (or tabular-quick.md).

Each run is the learner's own preset (hyperparams/<algo>.yml, as `train.py` would resolve it)
with the configuration's overrides; the greedy policy is scored after every episode, so
"episodes until optimal" is exact. Scoring is the world's own evaluator (`envs.evaluation.
FiniteEvaluator`: the policy's action table, every start's path followed at once), without
the mean return.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import envs
from agents.base import Budget
from agents.monitor import TrainingMonitor, is_optimal
from agents.runs.run_config import RunConfig, resolve_config
from agents.runs.training import TrainingHooks, run_training
from benchmarks.common import RESULTS, Target, machine_lines, write_results
from benchmarks.engine import add_engine_flag, done, run_all, start_engine
from envs.evaluation import FiniteEvaluator, finite_world, optimum

# The bundled mazes of seed 001's study (its regular and random families).
SEED001_MAZES = ["regular-3x3", "regular-5x5", "regular-7x7", "regular-9x9",
                 "random-7x7", "random-10x10", "random-15x15"]  # fmt: skip


# -- fast scoring of a greedy policy -------------------------------------------------------------
class FastEvaluator(FiniteEvaluator):
    """The world's evaluator (`envs.evaluation.FiniteEvaluator`, the one train.py uses) without
    `mean_return`, which this benchmark does not need: with many starts (the compound maze)
    paths that never arrive are then not followed to the step cap."""

    def __init__(self, env):
        super().__init__(env, returns=False)


class Curve(TrainingHooks):
    """Keeps the curve of the world's ratio, scored after every episode, until the first
    optimal greedy policy; then (unless `full_curve`) training goes on to the end of the budget
    unscored, so the run's final policy is what a user gets at the end of `train.py`."""

    def __init__(self, full_curve: bool):
        self.full_curve = full_curve
        self.curve: dict[str, list[float]] = {}
        self.solved_at: int | None = None  # episodes until the first optimal policy

    def after_eval(self, monitor: TrainingMonitor, metrics: dict) -> None:
        if self.solved_at is not None and not self.full_curve:
            return  # the final evaluation, at the end of the budget
        for key in ("optimality_ratio", "cost_ratio"):
            if key in metrics:
                self.curve.setdefault(key, []).append(metrics[key])
        if self.solved_at is None and is_optimal(metrics):
            self.solved_at = monitor.episodes
            if not self.full_curve:
                monitor.stop_evaluating()


# -- runs ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Config:
    """One learner setting: `algo` with its preset, plus overrides."""

    name: str
    algo: str
    hp: dict = field(default_factory=dict)
    env_kwargs: dict = field(default_factory=dict)
    preset: str | None = None  # a named preset (`train.py --preset`) on top of the world's

    def __hash__(self) -> int:
        return hash(self.name)


def run_config(config: Config, spec: str, seed: int, episodes: int | None = None) -> RunConfig:
    """The run `train.py --algo ALGO --env SPEC --seed SEED --hp ...` would make (the preset's
    episode budget, else `episodes`, else 500), scored after every episode, no early stop."""
    resolved = resolve_config(
        config.algo, spec, seed=seed, hp=config.hp, env_kwargs=config.env_kwargs,
        preset=config.preset,
    )  # fmt: skip
    budget = Budget(episodes=episodes or resolved.budget.episodes or 500)
    return resolved.replace(budget=budget, eval_every=1, stop_at_optimal=False, max_seconds=None)


@dataclass
class RunResult:
    config: str
    spec: str
    seed: int
    solved_at: int | None  # episodes until the greedy policy was optimal (None: not in budget)
    final_optimal: bool  # the policy at the end of the budget is optimal from every start
    timesteps: int
    seconds: float
    curve: dict[str, list[float]]  # metric -> value after each episode

    @property
    def episodes(self) -> int:
        return len(next(iter(self.curve.values())))

    def first_at(self, threshold: float) -> int | None:
        """Episodes until the world's ratio (cost where it has costs) first reached threshold."""
        ratio = self.curve.get("cost_ratio", self.curve["optimality_ratio"])
        hits = np.flatnonzero(np.asarray(ratio) >= threshold - 1e-12)
        return int(hits[0]) + 1 if len(hits) else None


def run_one(job: tuple[Config, str, int, int | None, bool]) -> RunResult:
    config, spec, seed, budget_episodes, full_curve = job
    run = run_config(config, spec, seed, budget_episodes)
    scorer = FastEvaluator(envs.make_for_evaluation(spec, **run.env_kwargs))  # as train.py scores
    curve = Curve(full_curve)
    result = run_training(run, hooks=[curve], evaluator=scorer)
    return RunResult(
        config.name,
        spec,
        seed,
        curve.solved_at,
        is_optimal(result.metrics),
        result.timesteps,
        result.wall_seconds,
        curve.curve,
    )


@functools.cache
def optimal_moves(spec: str) -> float:
    """Mean optimal path length (moves) over the world's starts."""
    return float(np.mean(optimum(finite_world(envs.make(spec)))["optimal_steps"]))


def summary(values: list[int | None]) -> tuple[float, float, float, int]:
    """(median, q25, q75, solved count); an unsolved run counts as infinitely many episodes."""
    unsolved = 1e18  # stands in for inf, which percentile's interpolation turns into NaN
    x = np.array([unsolved if v is None else v for v in values], dtype=np.float64)
    solved = x[x < unsolved]
    top = solved.max() if len(solved) else -math.inf
    # a quantile that interpolates towards an unsolved run is unbounded too
    q25, median, q75 = (math.inf if q > top else float(q) for q in np.percentile(x, [25, 50, 75]))
    return median, q25, q75, int((x < unsolved).sum())


def fmt_summary(values: list[int | None]) -> str:
    median, q25, q75, solved = summary(values)

    def f(v: float) -> str:
        return "∞" if not math.isfinite(v) else f"{v:.0f}" if v == int(v) else f"{v:.1f}"

    tail = "" if solved == len(values) else f" ({solved}/{len(values)})"
    return f"{f(median)} [{f(q25)}–{f(q75)}]{tail}"


# -- what is run ---------------------------------------------------------------------------------
LEARNERS = [
    Config("q", "q"),
    Config("sarsa", "sarsa"),
    Config("bqsa", "bqsa"),
    Config("bqsa, backward_base=q", "bqsa", {"backward_base": "q"}),
    Config("immune", "immune"),
    # The paper's own loop on every world: Rand(s) starts and a constant N_c (= 1 with the
    # presets' beta: round(0.25 * 4) on the mazes, round(0.125 * 8) on the compound maze), and
    # the seed's greedy a_R, random among ties (with the maze presets' `ties: first` it never
    # settled on 3 of the 12 worlds and on 5 others in 7-9 of 10 runs; why is not analysed yet:
    # a guess is that its behaviour, mostly the farthest clone, seldom walks the scored path).
    Config("immune, Rand(s), N_c const", "immune",
           {"clone_beta_schedule": "constant", "ties": "random"}, {"random_start": True}),
    # The first wave's defaults (e = 0.1 and alpha = 0.5 held constant from Q0 = 0), which
    # reach the optimum sooner on some mazes but often do not end on it.
    Config("q, first-wave", "q", preset="first-wave"),
    Config("sarsa, first-wave", "sarsa", preset="first-wave"),
    Config("bqsa, first-wave", "bqsa", preset="first-wave"),
]  # fmt: skip
RULES = [  # each exploration rule on Q-learning's preset
    Config("q + greedy", "q", {"explore": "greedy"}),
    Config("q + egreedy 0.1", "q", {"explore": "egreedy"}),
    Config("q + egreedy linear 0.2→0 /100 ep", "q",
           {"epsilon": 0.2, "epsilon_schedule": "linear", "epsilon_decay": 100}),
    Config("q + egreedy exp 1→0.01 ×0.95", "q",
           {"epsilon": 1.0, "epsilon_schedule": "exponential", "epsilon_decay": 0.95,
            "epsilon_end": 0.01}),
    Config("q + boltzmann", "q", {"explore": "boltzmann"}),
    Config("q + sa", "q", {"explore": "sa"}),
    Config("q + hypermutation", "q", {"explore": "hypermutation"}),
]  # fmt: skip

REFERENCE = {"plain Q, e = 0.1": 2.6, "with a backward pass": 1.3}  # episodes per move


@dataclass
class Plan:
    seeds: int
    mazes: list[str]
    compound: bool
    maze_budget: int
    compound_budget: int


# 10 seeds keep `make bench` within its 30 minutes (20 seeds: about 20 minutes for this script
# alone, most of it the compound maze); `--seeds 20` for the tighter medians.
FULL = Plan(10, [], True, 1000, 20000)
QUICK = Plan(3, ["regular-5x5", "random-7x7", "perfect-11x11"], False, 500, 2000)


def compound_available() -> bool:
    try:
        envs.make("compound")
    except Exception:  # noqa: BLE001 - any failure means "not built yet"
        return False
    return True


# -- report ----------------------------------------------------------------------------------
def by(results: list[RunResult], config: str, spec: str) -> list[RunResult]:
    return [r for r in results if r.config == config and r.spec == spec]


def episodes_table(results: list[RunResult], configs: list[Config], specs: list[str]) -> str:
    head = "| world (optimal moves) | " + " | ".join(c.name for c in configs) + " |"
    rule = "|---|" + "---|" * len(configs)
    rows = [head, rule]
    for spec in specs:
        cells = []
        for c in configs:
            runs = by(results, c.name, spec)
            final = sum(r.final_optimal for r in runs)
            cells.append(f"{fmt_summary([r.solved_at for r in runs])} · {final}/{len(runs)}")
        rows.append(f"| {spec} ({optimal_moves(spec):.3g}) | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def per_move_table(results: list[RunResult], configs: list[Config], specs: list[str]) -> str:
    perfect = [s for s in specs if "perfect" in s]
    if not perfect:
        return "(no perfect maze in this run)"
    rows = [
        "| learner | " + " | ".join(perfect) + " | mean |",
        "|---|" + "---|" * (len(perfect) + 1),
    ]
    for c in configs:
        cells, values = [], []
        for spec in perfect:
            median, _, _, _ = summary([r.solved_at for r in by(results, c.name, spec)])
            value = median / optimal_moves(spec)
            values.append(value)
            cells.append(f"{value:.2f}" if math.isfinite(value) else "∞")
        mean = float(np.mean(values))
        rows.append(f"| {c.name} | " + " | ".join(cells) + f" | **{mean:.2f}** |")
    return "\n".join(rows)


def rliable_table(results: list[RunResult], configs: list[Config], specs: list[str],
                  budget: Callable[[str], int]) -> str:
    """Per learner over every world: the median and IQM of episodes to optimal per optimal
    move, with 95% stratified bootstrap intervals (rliable; tasks: the worlds, runs: the
    seeds). An unsolved run counts as its whole budget, so its learner's values are bounds."""
    from benchmarks.stats import intervals

    scores, unsolved = {}, {}
    for c in configs:
        per_world = [sorted(by(results, c.name, s), key=lambda r: r.seed) for s in specs]
        n = min(len(runs) for runs in per_world)  # (fewer where a run failed)
        scores[c.name] = np.array(
            [[(r.solved_at or budget(s)) / optimal_moves(s) for r in runs[:n]]
             for s, runs in zip(specs, per_world, strict=True)]
        ).T  # fmt: skip
        unsolved[c.name] = sum(r.solved_at is None for runs in per_world for r in runs[:n])
    estimates = intervals(scores)

    def cell(value: float, ci: list[float]) -> str:
        return f"{value:.2f} [{ci[0]:.2f}–{ci[1]:.2f}]"

    rows = ["| learner | median | IQM | unsolved runs (counted as their budget) |",
            "|---|---|---|---|"]  # fmt: skip
    for c in configs:
        e = estimates[c.name]
        rows.append(f"| {c.name} | {cell(e['median'], e['median_ci'])} | "
                    f"{cell(e['iqm'], e['iqm_ci'])} | {unsolved[c.name] or ''} |")  # fmt: skip
    return "\n".join(rows)


def seconds_table(results: list[RunResult], configs: list[Config]) -> str:
    rows = ["| learner | runs | env steps | seconds | µs per step |", "|---|---|---|---|---|"]
    for c in configs:
        rs = [r for r in results if r.config == c.name]
        steps, secs = sum(r.timesteps for r in rs), sum(r.seconds for r in rs)
        rows.append(
            f"| {c.name} | {len(rs)} | {steps} | {secs:.1f} | {1e6 * secs / max(steps, 1):.1f} |"
        )
    return "\n".join(rows)


PARTS = ("main",)  # seed 000's fig2 and table1: benchmarks/seed000.py


def run_main_part(plan: Plan, specs: list[str], seeds: int, workers: int) -> list[str]:
    configs = LEARNERS + RULES
    jobs = [
        (c, spec, seed, plan.compound_budget if spec == "compound" else plan.maze_budget, False)
        for spec in specs
        for c in configs
        for seed in range(seeds)
    ]
    results = done(run_all(run_one, jobs, workers, "episodes to optimal"))

    def budget(spec: str) -> int:
        return plan.compound_budget if spec == "compound" else plan.maze_budget

    SEED001.update(seed001_rows(results, specs))
    solved = sum(r.solved_at is not None for r in results)
    final = sum(r.final_optimal for r in results)
    TARGETS.append(
        Target(
            "tabular runs optimal within their budget (every learner, maze, seed)",
            "all",
            f"{solved} of {len(results)} reached the optimum; {final} end on an optimal policy",
            None,
        )
    )
    learners = [r for r in results if r.config in {c.name for c in LEARNERS[:5]}]
    TARGETS.append(
        Target(
            "q, sarsa, bqsa (both bases), immune with their default presets: the final policy "
            "optimal on every bundled world and seed",
            "all",
            f"{sum(r.final_optimal for r in learners)} of {len(learners)}",
            all(r.final_optimal for r in learners),
        )
    )
    budgets = f"{plan.maze_budget} episodes on the mazes" + (
        f", {plan.compound_budget} on the compound maze" if "compound" in specs else ""
    )
    return [
        "## Episodes until the greedy policy is optimal from every start",
        f"Median [IQR] over {seeds} seeds (0..{seeds - 1}); (k/n) where only k runs were "
        f"optimal within the budget ({budgets}); ∞ counts an unsolved run. After the `·`: "
        "how many runs end the budget on an optimal policy (the final policy). "
        "Every learner runs its own preset (`hyperparams/<algo>.yml`, as `train.py`) with the "
        "overrides its column names; the greedy policy is scored after every episode until "
        "it is first optimal, then once at the end. The compound maze counts optimal as "
        "cheapest (cost ratio 1) from all its starts.",
        "### Learners",
        episodes_table(results, LEARNERS, specs),
        "### Exploration rules (on Q-learning's preset)",
        episodes_table(results, RULES, specs),
        "### Episodes per move of the optimal path (perfect mazes)",
        "Median episodes to optimal divided by the optimal path length. For scale "
        + ", ".join(f"{k}: {v}" for k, v in REFERENCE.items())
        + ".",
        per_move_table(results, LEARNERS + RULES, specs),
        "### Across the worlds, with 95% intervals (rliable)",
        f"Episodes to optimal per move of the optimal path, over {len(specs)} worlds x the "
        "seeds: the median and the interquartile mean (IQM, the mean of the middle half) of "
        "the runs, each with its 95% stratified bootstrap interval (Agarwal et al. 2021; "
        "2,000 resamples, seeds resampled within each world). Lower is better.",
        rliable_table(results, LEARNERS + RULES, specs, budget),
        "### Cost of the runs",
        f"{len(jobs)} runs; seconds and env steps summed over runs (each episode's scoring "
        "included).",
        seconds_table(results, LEARNERS + RULES),
    ]


# Filled by the parts as they run, for results/tabular.json (benchmarks/report.py reads them).
SEED001: dict[str, dict] = {}
TARGETS: list[Target] = []


def seed001_rows(results: list[RunResult], specs: list[str]) -> dict[str, dict]:
    """Seed 001's table for q and bqsa: median episodes to optimal, the final greedy path's
    moves (median), median seconds, per bundled study maze."""
    rows: dict[str, dict] = {}
    for spec in specs:
        if not spec.startswith("maze:") or spec.split(":")[1] not in SEED001_MAZES:
            continue
        optimal = optimal_moves(spec)
        for algo in ("q", "bqsa"):
            runs = by(results, algo, spec)
            final = [r.curve["optimality_ratio"][-1] for r in runs]
            moves = [optimal / x if x > 0 else math.inf for x in final]
            median_moves = float(np.median(moves))
            rows.setdefault(spec.split(":")[1], {})[algo] = {
                "optimal_moves": f"{optimal:g}",
                "to_optimal": fmt_summary([r.solved_at for r in runs]) + " episodes",
                "final_moves": f"{median_moves:g}" if math.isfinite(median_moves) else "fails",
                "seconds": f"{np.median([r.seconds for r in runs]):.2f}",
            }
    return rows


def merge_report(path: Path, head: list[str], parts: dict[str, str]) -> str:
    """The report with `parts` replaced and the other parts of an existing report kept, so
    `--only` refreshes some parts without rerunning the rest (parts no longer in PARTS, such as
    the seed-000 parts that moved to benchmarks/seed000.py, are dropped)."""
    old: dict[str, str] = {}
    if path.is_file():
        text = path.read_text()
        for name in PARTS:
            begin, end = f"<!-- part: {name} -->", f"<!-- end: {name} -->"
            if begin in text and end in text:
                old[name] = text[text.index(begin) + len(begin) : text.index(end)].strip()
    merged = {**old, **parts}
    body = [f"<!-- part: {n} -->\n{merged[n]}\n<!-- end: {n} -->" for n in PARTS if n in merged]
    return "\n\n".join(head + body) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 seeds, small mazes, tiny budgets")
    parser.add_argument("--seeds", type=int, help="seeds per setting (default 10; quick 3)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument(
        "--only", nargs="+", choices=PARTS, default=list(PARTS),
        help="run these parts; the report keeps the others from its last run",
    )  # fmt: skip
    add_engine_flag(parser)
    args = parser.parse_args(argv)
    start_engine(args, "benchmarks.tabular")
    plan = QUICK if args.quick else FULL
    from envs.maze import bundled_mazes

    mazes = plan.mazes or bundled_mazes()
    seeds = args.seeds or plan.seeds
    has_compound = compound_available()
    specs = [f"maze:{m}" for m in mazes] + (["compound"] if plan.compound and has_compound else [])
    args.out.mkdir(parents=True, exist_ok=True)
    suffix = "-quick" if args.quick else ""
    command = " ".join(["python -m benchmarks.tabular", *(sys.argv[1:] if argv is None else argv)])
    machine = platform.processor() or platform.machine()
    started = time.perf_counter()
    parts: dict[str, str] = {}
    for name in args.only:
        t0 = time.perf_counter()
        sections = run_main_part(plan, specs, seeds, args.workers)
        took = time.perf_counter() - t0
        sections.append(
            f"_`{command}`: this part took {took:.0f} s on {args.workers} worker(s), {machine}, "
            f"Python {platform.python_version()}, numpy {np.__version__}._"
        )
        parts[name] = "\n\n".join(sections)
    report = args.out / f"tabular{suffix}.md"
    head = [
        f"# Tabular learners{' (quick)' if args.quick else ''}",
        "Written by `python -m benchmarks.tabular`"
        + (" --quick" if args.quick else "")
        + "; what the numbers mean and where they agree with the seeds: "
        "`agents/tabular/TABULAR.md`.",
    ]
    text = merge_report(report, head, parts)
    if args.out == RESULTS:
        write_results(
            "tabular",
            args.quick,
            text + "\n\n## Machine\n\n" + "\n".join(machine_lines()),
            TARGETS,
            command,
            time.perf_counter() - started,
            seed001=SEED001,
        )
    else:
        report.write_text(text)
    print(f"wrote {report} ({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
