"""The world's evaluation cadence (hyperparams/cadence.yml): what it costs a big tabular run,
and that it changes nothing the learners learn (docs/CADENCE.md).

    nice -n 10 python -m benchmarks.cadence scale    # q on the 241x241 block maze, 2 cadences
    python -m benchmarks.cadence hashes               # digests of learned tables and genomes

`scale`: `train.py --algo q --env maze:block-241x241 --seed 0` (benchmarks/scale.py's maze), in
a process of its own, at the former q cadence (`--eval-freq` 100 x free cells) and at the
world's default, one after the other: the process's CPU seconds, the learning loop's seconds
(`eval.json` wall_seconds), the evaluations, the first optimal evaluation's step, and whether
the final Q-tables are equal bit for bit.

`hashes`: in-memory runs at each tree's default cadence, printing a digest of the final
Q-table or best genome and the step of the best evaluation. Run it in two checkouts
(`PYTHONPATH=<checkout> python -m benchmarks.cadence hashes`): equal digests are the same
learning whatever the cadence; the best steps are what moved.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
HASH_RUNS = (
    ("q", "maze:random-15x15", {"preset": "first-wave", "seed": 5}, None),
    ("q", "maze:random-15x15", {"seed": 5}, None),
    ("sarsa", "compound", {"seed": 1, "episodes": 3000}, None),
    ("es", "maze:regular-5x5", {"seed": 3}, 100_000),
)


def hashes() -> None:
    from agents.base import Budget
    from agents.runs.run_config import resolve_config
    from agents.runs.training import run_training

    for algo, env, kw, timesteps in HASH_RUNS:
        config = resolve_config(algo, env, **kw)
        if timesteps is not None:
            config = config.replace(budget=Budget(timesteps=timesteps))
        result = run_training(config)
        learned = result.learner.best if algo == "es" else result.learner.Q
        digest = hashlib.sha256(np.ascontiguousarray(learned).tobytes()).hexdigest()[:16]
        print(f"{algo} {env} {kw}: eval_every {config.eval_every:,}, {result.timesteps:,} steps, "
              f"sha256 {digest}, best at step {(result.best or {}).get('timesteps')}")  # fmt: skip


def train_run(maze: Path, run_dir: Path, extra: list[str]) -> dict:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    argv = [sys.executable, str(ROOT / "train.py"), "--algo", "q", "--env", f"maze:{maze}",
            "--seed", "0", "--run-dir", str(run_dir), *extra]  # fmt: skip
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    with open(run_dir / "progress.csv") as f:
        evals = [r for r in csv.DictReader(f) if r.get("eval/optimality_ratio")]
    first = next(int(r["time/total_timesteps"]) for r in evals
                 if float(r["eval/optimality_ratio"]) >= 1.0)  # fmt: skip
    result = json.loads((run_dir / "eval.json").read_text())
    with np.load(run_dir / "qtable.npz") as files:
        q = files["q"].copy()
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return {"cpu": cpu, "learning": result["wall_seconds"], "evals": len(evals),
            "first_optimal": first, "steps": result["timesteps"], "q": q}  # fmt: skip


def scale() -> None:
    import envs
    from benchmarks.scale import write_mazes

    (maze,) = write_mazes((241,)).values()
    cells = envs.world_properties(f"maze:{maze}")["free_cells"]
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra in (("former q cadence", ["--eval-freq", str(100 * cells)]),
                             ("world's cadence", [])):  # fmt: skip
            runs[label] = train_run(maze, Path(tmp) / label.replace(" ", "-"), extra)
    print(f"q on block 241x241 ({cells:,} free cells), seed 0:")
    for label, r in runs.items():
        print(f"  {label}: {r['evals']} evaluations, first optimal at step "
              f"{r['first_optimal']:,} of {r['steps']:,}; process CPU {r['cpu']:.1f} s, "
              f"learning loop {r['learning']:.1f} s")  # fmt: skip
    a, b = (r["q"] for r in runs.values())
    print(f"  final Q-tables equal bit for bit: {bool(np.array_equal(a, b))}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=("scale", "hashes"))
    {"scale": scale, "hashes": hashes}[p.parse_args().what]()


if __name__ == "__main__":
    main()
