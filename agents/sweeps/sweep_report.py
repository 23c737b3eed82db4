"""What a sweep leaves beside its trials (`sweeps/<name>/`): `best.yml`, a preset entry to paste
into `hyperparams/<algo>.yml`; `summary.md`, every trial best first; `history.png`, the
objective of each trial in order with the best so far; `importance.png`, how much each
hyperparameter explains the objective (Optuna's fANOVA over the completed trials)."""

from __future__ import annotations

import math
from pathlib import Path

import yaml

from agents.sweeps.sweep import SweepConfig, TrialRecord
from safeio import atomic

BEST_FILE, SUMMARY_FILE = "best.yml", "summary.md"
HISTORY_PNG, IMPORTANCE_PNG = "history.png", "importance.png"


def ranked(sweep: SweepConfig, trials: list[TrialRecord]) -> list[TrialRecord]:
    """The completed trials, best objective first (ties: the earlier trial)."""
    done = [t for t in trials if t.status == "completed" and t.objective is not None]
    sign = -1.0 if sweep.maximize else 1.0
    return sorted(done, key=lambda t: sign * t.objective)


def shown(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def write_report(sweep: SweepConfig, trials: list[TrialRecord], command: str) -> Path | None:
    """Write best.yml, summary.md and the plots; returns best.yml's path (None: no trial
    completed)."""
    best = ranked(sweep, trials)
    directory = sweep.directory
    counts = {s: sum(t.status == s for t in trials) for s in ("completed", "stopped", "failed")}
    lines = [
        f"# Sweep `{directory.name}`: {sweep.algo} on `{sweep.env}`",
        "",
        f"Command: `{command}`. Objective: `{sweep.objective}` "
        f"({'higher' if sweep.maximize else 'lower'} is better) over seeds "
        f"{', '.join(map(str, sweep.seeds))}; {len(trials)} trials of {sweep.trials}: "
        + ", ".join(f"{n} {s}" for s, n in counts.items()) + ".",
        "",
        "| rank | trial | status | objective | last quality | evaluations | "
        + " | ".join(sweep.space) + " |",
        "|---|---|---|---|---|---|" + "---|" * len(sweep.space),
    ]
    order = best + [t for t in trials if t not in best]
    for rank, t in enumerate(order, 1):
        cells = [str(rank) if t in best else "-", t.trial, t.status,
                 "-" if t.objective is None else shown(t.objective),
                 "-" if t.quality is None else shown(t.quality), str(t.evaluations)]  # fmt: skip
        cells += [shown(t.params.get(name, "-")) for name in sweep.space]
        lines.append("| " + " | ".join(cells) + " |")
    faults = [t for t in trials if t.error or t.failures]
    if faults:
        lines += ["", "Trials whose worker died:"]
        lines += [f"- {t.trial} ({t.status}{f', rerun {t.failures}x' if t.failures else ''}): "
                  f"{t.error or 'rerun from its start'}" for t in faults]  # fmt: skip
    if best:
        lines += ["", f"Best: trial {best[0].trial}, written to `{BEST_FILE}`; its runs are in "
                  f"`{Path(best[0].path).name}/seed-*`."]  # fmt: skip
    plots = plot_history(sweep, trials, directory / HISTORY_PNG)
    plots += plot_importance(sweep, best, directory / IMPORTANCE_PNG)
    lines += ["", *(f"![{p.stem}]({p.name})" for p in plots)]
    atomic.write_text(directory / SUMMARY_FILE, "\n".join(lines) + "\n")
    if not best:
        return None
    entry = {sweep.env: {k: plain(v) for k, v in best[0].params.items()}}
    header = (
        f"# {command}\n# objective {sweep.objective} = {shown(best[0].objective)} over seeds "
        f"{list(sweep.seeds)} (trial {best[0].trial}, {len(trials)} trials).\n"
        f"# Paste into hyperparams/{sweep.algo}.yml: the entry for this world.\n"
    )
    atomic.write_text(directory / BEST_FILE, header + yaml.safe_dump(entry, sort_keys=False))
    return directory / BEST_FILE


def plain(value):
    """numpy scalars (Optuna's samples) as the YAML numbers they are."""
    return value.item() if hasattr(value, "item") else value


def plot_history(sweep: SweepConfig, trials: list[TrialRecord], path: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points = [(i, t.objective) for i, t in enumerate(trials, 1)
              if t.status == "completed" and t.objective is not None]  # fmt: skip
    if not points:
        return []
    fig, ax = plt.subplots(figsize=(6, 3.5))
    xs, ys = zip(*points, strict=True)
    ax.plot(xs, ys, "o", label="trial")
    pick = max if sweep.maximize else min
    ax.step(xs, [pick(ys[: i + 1]) for i in range(len(ys))], where="post", label="best so far")
    ax.set_xlabel("trial")
    ax.set_ylabel(sweep.objective)
    ax.set_title(f"{sweep.algo} on {sweep.env}")
    ax.legend()
    fig.tight_layout()
    atomic.write_bytes(path, figure_png(fig))
    plt.close(fig)
    return [path]


def plot_importance(sweep: SweepConfig, best: list[TrialRecord], path: Path) -> list[Path]:
    """Optuna's fANOVA importance of each hyperparameter over the completed trials (needs at
    least two trials that differ)."""
    import optuna

    if len(best) < 2 or len({t.objective for t in best}) < 2:
        return []
    distributions = {name: dim.optuna() for name, dim in sweep.space.items()}
    study = optuna.create_study(direction="maximize" if sweep.maximize else "minimize")
    for t in best:
        params = {k: plain(v) for k, v in t.params.items() if k in distributions}
        if len(params) == len(distributions) and math.isfinite(t.objective):
            study.add_trial(optuna.trial.create_trial(
                params=params, distributions=distributions, value=t.objective))  # fmt: skip
    try:
        importance = optuna.importance.get_param_importances(study, normalize=True)
    except (RuntimeError, ValueError):  # too few distinct trials for the evaluator
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 0.5 + 0.4 * len(importance)))
    names = list(importance)[::-1]
    ax.barh(names, [importance[n] for n in names])
    ax.set_xlabel(f"importance for {sweep.objective} (fANOVA, sums to 1)")
    fig.tight_layout()
    atomic.write_bytes(path, figure_png(fig))
    plt.close(fig)
    return [path]


def figure_png(fig) -> bytes:
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    return buffer.getvalue()
