"""kill -9 and Ctrl-C at random moments of real runs: what is left behind, and `--resume`.

    python -m benchmarks.faults            # 100 SIGKILLs and 40 SIGINTs over six learners
    python -m benchmarks.faults --quick    # 1 and 1, on q only (a smoke test)
    python -m benchmarks.faults --deep --kills 30 --interrupts 12   # DQN and PPO only

Each trial starts `python train.py ...` exactly as a user would and sends SIGKILL (or SIGINT)
after a random delay: in half of each learner's trials drawn uniformly over the run's whole
length, start-up included; in the other half counted from the first checkpoint's appearance, so
the signal lands while it trains (and sometimes while it saves). Then it checks what the run
directory holds:

- nothing (killed before the directory was made, or it held nothing yet), or
- a run that `evaluate.py RUN --json` scores (exit 0) and `train.py --resume RUN` finishes
  (exit 0); the resumed run's model (the Q-table, the genome, every weight tensor of DQN and
  PPO), its progress.csv rows (wall-clock columns aside) and eval.json (all but wall_seconds)
  must equal those of the uninterrupted run of the same seed, bit for bit. DQN and PPO run on
  FiniteVecEnv (a maze) and on DummyVecEnv (the swing, `mazes:`).

A SIGINT must also end the interrupted run itself with exit 130 and no traceback. The learners
and budgets are chosen so a run lasts a few seconds; the kill delays come from a fixed seed.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import random
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import torch

from benchmarks.common import RESULTS, ROOT, Target, machine_lines, write_results
from benchmarks.engine import add_engine_flag, done, run_all, start_engine

RUNS = RESULTS / "runs" / "faults"
LEARNERS = {
    # name: (train.py flags, model file, what is compared: an npz array or, for model.zip, the
    # weights of policy.pth)
    "q (Python loop)": (["--algo", "q", "--episodes", "3000", "--hp", "explore=boltzmann",
                         "temperature=0.5"], "qtable.npz", "q"),
    "bqsa (compiled)": (["--algo", "bqsa", "--env", "maze:perfect-29x29", "--episodes", "2000"],
                        "qtable.npz", "q"),
    "es": (["--algo", "es", "--episodes", "2000", "--hp", "population=16"], "genome.npz",
           "genome"),
    "dqn": (["--algo", "dqn", "--timesteps", "6000"], "model.zip", "policy.pth"),
    # DummyVecEnv: each world copy replays its episode on resume (agents/deep/sb3_replay.py)
    "ppo (swing)": (["--algo", "ppo", "--env", "swing:rotational", "--timesteps", "2000",
                     "--hp", "n_envs=2", "n_steps=256"], "model.zip", "policy.pth"),
    "dqn (mazes:)": (["--algo", "dqn", "--env", "mazes:perfect-7x7", "--timesteps", "3000"],
                     "model.zip", "policy.pth"),
}  # fmt: skip
COMMON = ["--seed", "7", "--eval-every", "1000"]


def cli(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout
    )


def final_eval(run_dir: Path) -> dict:
    result = json.loads((run_dir / "eval.json").read_text())
    result.pop("wall_seconds", None)
    return result


def model_of(run_dir: Path, model_file: str, key: str) -> dict[str, bytes]:
    """The compared model as bytes: an npz array, or every weight tensor of an SB3 model."""
    if key != "policy.pth":
        return {key: np.load(run_dir / model_file)[key].tobytes()}
    with zipfile.ZipFile(run_dir / model_file) as archive:
        state = torch.load(io.BytesIO(archive.read(key)), weights_only=True)
    return {name: tensor.numpy().tobytes() for name, tensor in state.items()}


def progress_rows(run_dir: Path) -> list[dict]:
    """progress.csv's rows, column by column, the wall-clock columns aside (SB3 orders its
    columns by string hashing, different in every process)."""
    with (run_dir / "progress.csv").open() as f:
        return [{k: v for k, v in row.items() if k not in WALL} for row in csv.DictReader(f)]


WALL = ("time/fps", "time/time_elapsed")


def reference(name: str) -> dict:
    """The uninterrupted run: its length in seconds, final model array and eval.json."""
    flags, model_file, key = LEARNERS[name]
    run_dir = RUNS / f"reference-{''.join(c for c in name if c.isalnum())}"
    shutil.rmtree(run_dir, ignore_errors=True)
    started = time.perf_counter()
    proc = cli("train.py", *flags, *COMMON, "--run-dir", str(run_dir))
    seconds = time.perf_counter() - started
    if proc.returncode != 0:
        raise SystemExit(f"reference run of {name} failed: {proc.stderr}")
    model = model_of(run_dir, model_file, key)
    return {"seconds": seconds, "model": model, "rows": progress_rows(run_dir),
            "eval": final_eval(run_dir), "dir": run_dir}  # fmt: skip


def trial(job: tuple) -> dict:
    """One kill: start the run, kill it after `delay` seconds, check and resume what is left."""
    index, name, sig, delay, after_checkpoint, ref = job
    flags, model_file, key = LEARNERS[name]
    run_dir = RUNS / f"trial-{index:03d}"
    shutil.rmtree(run_dir, ignore_errors=True)
    proc = subprocess.Popen(
        [sys.executable, "train.py", *flags, *COMMON, "--run-dir", str(run_dir)],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    if after_checkpoint:  # the delay counts from the first checkpoint: a kill while it trains
        deadline = time.time() + 120
        while not (run_dir / model_file).exists() and time.time() < deadline:
            time.sleep(0.01)
    time.sleep(delay)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=600)
    record = {"index": index, "learner": name, "signal": sig.name, "delay": round(delay, 3),
              "after_checkpoint": after_checkpoint, "exit": proc.returncode,
              "problems": []}  # fmt: skip
    problems = record["problems"]
    if sig == signal.SIGINT and proc.returncode not in (0, 130):
        problems.append(f"SIGINT ended the run with exit {proc.returncode}")
    if "Traceback" in err:
        problems.append("a traceback on stderr")
    if any(p.name.endswith(".tmp") for p in run_dir.glob("*")) and sig == signal.SIGINT:
        problems.append("a half-written file after Ctrl-C")
    if not run_dir.exists() or not any(run_dir.iterdir()):
        record["left"] = "nothing"
        return record
    has_model = (run_dir / model_file).exists()
    record["left"] = "a checkpoint" if has_model else "config.yml only"
    if has_model and cli("evaluate.py", str(run_dir), "--json").returncode != 0:
        problems.append("evaluate.py failed on the kept checkpoint")
    resumed = cli("train.py", "--resume", str(run_dir))
    if resumed.returncode != 0:
        problems.append(f"--resume exit {resumed.returncode}: {resumed.stderr.strip()[-200:]}")
        return record
    same = {"model": model_of(run_dir, model_file, key) == ref["model"],
            "rows": progress_rows(run_dir) == ref["rows"],
            "eval": final_eval(run_dir) == ref["eval"]}  # fmt: skip
    record["identical"] = all(same.values())
    if not record["identical"]:
        differ = ", ".join(k for k, v in same.items() if not v)
        problems.append(f"the resumed run differs from the uninterrupted one ({differ})")
    shutil.rmtree(run_dir, ignore_errors=True)
    return record


def report(records: list[dict], refs: dict, seconds: float, quick: bool, command: str) -> None:
    kills = [r for r in records if r["signal"] == "SIGKILL"]
    ints = [r for r in records if r["signal"] == "SIGINT"]
    bad = [r for r in records if r["problems"]]
    compared = [r for r in records if "identical" in r]
    lines = ["# Faults: kill -9 and Ctrl-C at random moments, then --resume", "",
             f"Command: `{command}` ({seconds:.0f} s).", "", *machine_lines(), "",
             "| learner | signal | trials | left nothing | config only | checkpoint | "
             "resumed identical | problems |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for name in LEARNERS:
        for sig in ("SIGKILL", "SIGINT"):
            rows = [r for r in records if r["learner"] == name and r["signal"] == sig]
            if not rows:
                continue
            left = [r.get("left") for r in rows]
            same = [r for r in rows if "identical" in r]
            identical = f"{sum(r['identical'] for r in same)}/{len(same)}" if same else "n/a"
            lines.append(
                f"| {name} | {sig} | {len(rows)} | {left.count('nothing')} | "
                f"{left.count('config.yml only')} | {left.count('a checkpoint')} | {identical} | "
                f"{sum(bool(r['problems']) for r in rows)} |"
            )
    lines += ["", "Uninterrupted runs (the kill delays are uniform over these lengths):", ""]
    lines += [f"- {name}: {ref['seconds']:.1f} s" for name, ref in refs.items()]
    if bad:
        lines += ["", "Problems:", ""]
        lines += [f"- trial {r['index']} ({r['learner']}, {r['signal']} at {r['delay']} s): "
                  f"{'; '.join(r['problems'])}" for r in bad]  # fmt: skip
    same = sum(r["identical"] for r in compared)
    targets = [
        Target("SIGKILL at random moments: every run directory evaluates or resumes",
               ">= 100 kills, 0 problems" if not quick else "0 problems",
               f"{len(kills)} kills, {sum(bool(r['problems']) for r in kills)} problems",
               not any(r["problems"] for r in kills) and (quick or len(kills) >= 100)),
        Target("Ctrl-C at random moments: exit 130 (or 0), no traceback, a run or none",
               "0 problems", f"{len(ints)} interrupts, {sum(bool(r['problems']) for r in ints)} "
               "problems", not any(r["problems"] for r in ints)),
        Target("resumed runs (every learner) equal the uninterrupted ones: model, "
               "progress rows, eval.json",
               "all", f"{same}/{len(compared)}", same == len(compared)),
    ]  # fmt: skip
    write_results("faults", quick, "\n".join(lines), targets, command, seconds,
                  trials=records)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="1 kill and 1 interrupt")
    parser.add_argument("--workers", type=int, default=2, help="trials run at once")
    parser.add_argument("--deep", action="store_true", help="only the DQN and PPO learners")
    parser.add_argument("--kills", type=int, default=100, help="SIGKILL trials")
    parser.add_argument("--interrupts", type=int, default=40, help="SIGINT trials")
    add_engine_flag(parser)
    args = parser.parse_args(argv)
    start_engine(args, "benchmarks.faults")
    started = time.perf_counter()
    RUNS.mkdir(parents=True, exist_ok=True)
    names = [n for n in LEARNERS if not args.deep or LEARNERS[n][1] == "model.zip"]
    names = ["q (Python loop)"] if args.quick else names
    refs = {name: reference(name) for name in names}
    rng = random.Random(20261215)
    n_kill, n_int = (1, 1) if args.quick else (args.kills, args.interrupts)
    jobs = []
    for i in range(n_kill + n_int):
        name = names[i % len(names)]
        sig = signal.SIGKILL if i < n_kill else signal.SIGINT
        after_checkpoint = (i // len(names)) % 2 == 1  # each learner gets both kinds
        delay = rng.uniform(0.0, (0.6 if after_checkpoint else 1.1) * refs[name]["seconds"])
        ref = {k: v for k, v in refs[name].items() if k != "dir"}
        jobs.append((i, name, sig, delay, after_checkpoint, ref))
    records = done(run_all(trial, jobs, args.workers, "kills"))
    command = " ".join(
        ["python -m benchmarks.faults", *(argv if argv is not None else sys.argv[1:])]
    )
    report(records, refs, time.perf_counter() - started, args.quick, command)
    for ref in refs.values():
        shutil.rmtree(ref["dir"], ignore_errors=True)
    bad = sum(bool(r["problems"]) for r in records)
    print(f"{len(records)} trials, {bad} with problems -> benchmarks/results/faults.md")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
