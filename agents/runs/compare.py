"""`evaluate.py --compare`: runs grouped by learner and setting, the mean over seeds with a 95%
stratified bootstrap interval (rliable), as a table and as curves with the interval shaded.

A group is the runs whose config.yml agree on everything but the seed (algo, world, world
options, hyperparameters, budget, cadence, preset). Its label is `ALGO on ENV`, plus the
settings that tell it apart from other groups of the same learner and world (`alpha=0.5`).
Values that are not finite numbers (a damaged eval.json) are shown per run and left out of the
group's statistics; the table says over how many seeds each mean is.

Curves: each seed's evaluation curve is a step function (the policy scored at a step holds until
the next evaluation); on the union of the group's evaluation steps, from the step at which every
seed has been evaluated once, each seed contributes its last value so far, and the band is the
pointwise 95% interval of the mean over seeds.
"""

from __future__ import annotations

import io
import json
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from safeio import atomic

SETTING_FIELDS = ("algo", "env", "env_kwargs", "hyperparams", "budget", "eval_every",
                  "stop_at_optimal", "max_seconds")  # fmt: skip
REPS = 2000  # bootstrap resamples
CURVE_POINTS = 1000  # most points of a group's plotted curve (the bootstrap runs at each)
CI_NOTE = "mean over seeds [95% stratified bootstrap interval, rliable, 2000 resamples]"


@dataclass
class Group:
    algo: str
    env: str
    setting: dict  # the flattened setting (SETTING_FIELDS and the preset's name)
    runs: list[str] = field(default_factory=list)
    results: list[dict] = field(default_factory=list)
    curves: list[dict] = field(default_factory=list)
    label: str = ""


def flatten(value, prefix: str = "") -> dict:
    """{"hyperparams": {"alpha": 0.5}} -> {"hyperparams.alpha": "0.5"} (values as JSON text)."""
    if isinstance(value, dict) and value:
        out = {}
        for key, item in value.items():
            out.update(flatten(item, f"{prefix}{key}."))
        return out
    return {prefix.rstrip("."): json.dumps(value, sort_keys=True, default=str)}


def group_runs(rows: Sequence[tuple[str, dict, dict, dict]]) -> list[Group]:
    """(run, config, eval.json, curves) per run -> groups in the order first seen, labelled."""
    groups: dict[str, Group] = {}
    for run, config, result, curves in rows:
        setting = flatten({k: config.get(k) for k in SETTING_FIELDS})
        setting["preset"] = json.dumps((config.get("preset") or {}).get("name"), default=str)
        key = json.dumps(setting, sort_keys=True)
        group = groups.setdefault(key, Group(str(config["algo"]), str(config["env"]), setting))
        group.runs.append(run)
        group.results.append(result)
        group.curves.append(curves)
    for group in groups.values():
        peers = [g for g in groups.values() if (g.algo, g.env) == (group.algo, group.env)]
        keys = sorted({k for g in peers for k in g.setting})
        differ = [k for k in keys if len({g.setting.get(k) for g in peers}) > 1]
        shown = [f"{_short(k)}={group.setting.get(k, 'unset')}" for k in differ]
        group.label = " ".join([f"{group.algo} on {group.env}", *shown])
    return list(groups.values())


def _short(key: str) -> str:
    for prefix, short in (("hyperparams.", ""), ("env_kwargs.", "env."), ("budget.", "")):
        if key.startswith(prefix):
            return short + key[len(prefix) :]
    return key


def finite(value) -> float | None:
    """A real, finite number as a float, else None (a bool, a string, NaN, a list...)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    try:
        number = float(value)
    except OverflowError:  # an int past float's range
        return None
    return number if math.isfinite(number) else None


def mean_intervals(samples: dict[str, np.ndarray]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """name -> (seeds x points) array -> (mean per point, [2, points] 95% interval): rliable's
    stratified bootstrap (each point's seeds resampled), seeded, so the same runs give the same
    numbers. A single seed has no interval: it is the value itself."""
    out = {name: (x.mean(axis=0), np.stack([x.mean(axis=0)] * 2)) for name, x in samples.items()}
    several = {name: x for name, x in samples.items() if x.shape[0] > 1}
    if several:
        from rliable import library as rly

        # rliable hands arch a RandomState, which arch (7.x) warns it will stop taking one day.
        warnings.filterwarnings("ignore", category=FutureWarning, module="arch")
        # rliable's StratifiedBootstrap draws its resamples from numpy's global generator
        # (`np.random.choice`), whatever `random_state` says: seed that one for the call, and
        # put back the caller's state after.
        state = np.random.get_state()
        np.random.seed(0)
        try:
            point, ci = rly.get_interval_estimates(
                several,
                lambda x: np.mean(x, axis=0),
                reps=REPS,
                random_state=np.random.RandomState(0),
            )
        finally:
            np.random.set_state(state)
        out.update({name: (np.asarray(point[name]), np.asarray(ci[name])) for name in several})
    return out


def group_table(groups: list[Group], keys: Sequence[str]) -> list[str]:
    """The groups' lines: label, seeds, and per metric `mean [low, high]` (`n=K` where only K
    seeds had a number; a single seed's value has no interval)."""
    samples, counts = {}, {}
    for i, group in enumerate(groups):
        for key in keys:
            values = [v for v in (finite(r.get(key)) for r in group.results) if v is not None]
            counts[i, key] = len(values)
            if values:
                samples[f"{i}:{key}"] = np.array(values)[:, None]
    stats = mean_intervals(samples)
    header = ["group", "seeds", *keys]
    table = [header]
    for i, group in enumerate(groups):
        cells = [group.label, str(len(group.runs))]
        for key in keys:
            if counts[i, key] == 0:
                cells.append("-")
                continue
            mean, ci = stats[f"{i}:{key}"]
            cell = f"{mean[0]:.4g}"
            if counts[i, key] > 1:  # one seed: its value, no interval
                cell += f" [{ci[0][0]:.4g}, {ci[1][0]:.4g}]"
            cells.append(
                cell if counts[i, key] == len(group.runs) else f"{cell} n={counts[i, key]}"
            )
        table.append(cells)
    return aligned(table)


def aligned(table: list[list[str]]) -> list[str]:
    """Plain columns, each as wide as its widest cell: no name is cut."""
    widths = [max(len(row[c]) for row in table) for c in range(len(table[0]))]
    return ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
            for row in table]  # fmt: skip


def group_curve(curves: list[list[tuple[float, float]]]) -> tuple[np.ndarray, np.ndarray] | None:
    """Seeds' step curves -> (steps, seeds x steps values) on the union of their steps (at most
    CURVE_POINTS of them), from the first step every seed has a value at; None without a
    finite point in every seed."""
    clean = [sorted((x, y) for x, y in c if math.isfinite(x) and math.isfinite(y)) for c in curves]
    if not clean or any(not c for c in clean):
        return None
    start = max(c[0][0] for c in clean)
    steps = np.array(sorted({x for c in clean for x, _ in c if x >= start}))
    if len(steps) > CURVE_POINTS:  # evenly thinned, the first and the last kept
        steps = steps[np.unique(np.linspace(0, len(steps) - 1, CURVE_POINTS).round().astype(int))]
    values = np.empty((len(clean), len(steps)))
    for i, c in enumerate(clean):
        xs = np.array([x for x, _ in c])
        ys = np.array([y for _, y in c])
        values[i] = ys[np.searchsorted(xs, steps, side="right") - 1]
    return steps, values


def plot_groups(path: Path, groups: list[Group], metrics: Sequence[str], log_steps: bool) -> None:
    """Each group's mean curve per metric, its 95% interval shaded; log x axis with `log_steps`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bands = {}
    for metric in metrics:
        for i, group in enumerate(groups):
            curve = group_curve([c.get(metric, []) for c in group.curves])
            if curve is not None:
                bands[metric, i] = curve
    stats = mean_intervals({f"{m}|{i}": v for (m, i), (_, v) in bands.items()})
    shown = [m for m in metrics if any(key[0] == m for key in bands)] or list(metrics[:1])
    fig, axes = plt.subplots(1, len(shown), figsize=(6 * len(shown), 4), squeeze=False)
    for ax, metric in zip(axes[0], shown, strict=True):
        for i, group in enumerate(groups):
            if (metric, i) not in bands:
                continue
            steps = bands[metric, i][0]
            mean, ci = stats[f"{metric}|{i}"]
            seeds = len(group.runs)
            marker = "o" if len(steps) == 1 else None  # (a planner's one evaluation)
            label = f"{group.label} ({seeds})"
            (line,) = ax.plot(steps, mean, drawstyle="steps-post", marker=marker, label=label)
            ax.fill_between(steps, ci[0], ci[1], step="post", alpha=0.25, color=line.get_color())
        ax.set_xlabel("environment steps" + (" (log)" if log_steps else ""))
        if log_steps:
            ax.set_xscale("log")
        ax.set_title(metric)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize="small", title="group (seeds): mean, 95% CI shaded")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    atomic.write_bytes(path, buffer.getvalue())
