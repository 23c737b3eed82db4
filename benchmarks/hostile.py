"""The hostile-input suite: how many hostile cases there are, and whether every one ends in
success or one clean error.

    python -m benchmarks.hostile           # the suite, the CLI cases as real processes, limits
    python -m benchmarks.hostile --quick   # no pytest, an eighth of the CLI cases, small limits

Three parts:

1. The tests marked `hostile` (`pytest -m hostile`, part of `make test`): fuzzed maze files,
   layouts, run files and flags (hypothesis), hostile observations and policy files for the
   controller, planted pickles, malformed and foreign run directories, bad values of every
   hyperparameter and world option. Counted per file from pytest's JUnit report.
2. Hostile command lines run as real processes (`CLI_CASES`): each must exit 0, or exit 2 with
   exactly one stderr line starting `error: `, no traceback, and leave no run directory.
3. Limits that take longer than a unit test should: a 2 MB `qtable.npz` that unpacks to 2 GB,
   and the time a 1000x1000 maze takes from `python train.py` to its first training step
   (target: under 10 s).
"""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile
from collections import Counter
from pathlib import Path

import numpy as np

from benchmarks.common import ROOT, Target, machine_lines, write_results

BIG_MAZE_SECONDS = 10.0


def cli(*args: str, cwd: Path = ROOT, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout
    )


def suite() -> tuple[Counter, Counter, float]:
    """(cases per file, outcomes) of `pytest -m hostile`."""
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "junit.xml"
        started = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "pytest", "-m", "hostile", "-q", "-p", "no:cacheprovider",
             f"--junitxml={report}"],
            cwd=ROOT, capture_output=True, text=True, timeout=3600,
        )  # fmt: skip
        seconds = time.perf_counter() - started
        per_file: Counter = Counter()
        outcomes: Counter = Counter()
        for case in ET.parse(report).getroot().iter("testcase"):
            per_file[case.get("classname", "?").split(".")[-1]] += 1
            kinds = {child.tag for child in case}
            outcomes["failed" if kinds & {"failure", "error"} else
                     "skipped" if "skipped" in kinds else "passed"] += 1  # fmt: skip
    return per_file, outcomes, seconds


def zip_bomb(path: Path, gigabytes: float) -> None:
    """A qtable.npz whose `q` member holds `gigabytes` of zeros (2 GB: a 2 MB file)."""
    header = np.lib.format
    buffer = io.BytesIO()
    header.write_array_header_1_0(buffer, {"descr": "<f8", "fortran_order": False,
                                           "shape": (int(gigabytes * 2**27),)})  # fmt: skip
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        with z.open("q.npy", "w", force_zip64=True) as member:
            member.write(buffer.getvalue())
            zeros = bytes(2**24)
            for _ in range(int(gigabytes * 2**30) // 2**24):
                member.write(zeros)


def cli_cases(tmp: Path, quick: bool) -> list[tuple[str, list[str]]]:
    """(what, argv) of hostile command lines; made in `tmp` (a trained run to spoil, files).
    `quick`: a 0.25 GB bomb and every eighth case."""
    run = tmp / "run"
    subprocess.run([sys.executable, "train.py", "--algo", "q", "--env", "maze:random-7x7",
                    "--episodes", "20", "--run-dir", str(run)], cwd=ROOT, capture_output=True,
                   check=True)  # fmt: skip
    bomb_run = tmp / "bomb"
    bomb_run.mkdir()
    (bomb_run / "config.yml").write_text((run / "config.yml").read_text())
    zip_bomb(bomb_run / "qtable.npz", 0.25 if quick else 2.0)
    (tmp / "bad.csv").write_text("0,0\n0,x\n")
    (tmp / "Ｓ.csv").write_text("Ｓ,0\n0,G\n")
    (tmp / "empty.csv").write_text("")
    (tmp / "file").write_text("x")
    out = tmp / "out"
    train = ["train.py", "--run-dir", str(out)]
    cases = [
        ("a 2 MB qtable.npz that unpacks to 2 GB (evaluate)", ["evaluate.py", str(bomb_run)]),
        ("the same, resumed", ["train.py", "--resume", str(bomb_run)]),
        ("a maze with an unknown token", [*train, "--algo", "q", "--env", f"maze:{tmp}/bad.csv"]),
        ("a full-width S as the start", [*train, "--algo", "q", "--env", f"maze:{tmp}/Ｓ.csv"]),
        ("an empty maze file", [*train, "--algo", "q", "--env", f"maze:{tmp}/empty.csv"]),
        ("/dev/zero as a maze", [*train, "--algo", "q", "--env", "maze:/dev/zero"]),
        ("a directory as a maze", [*train, "--algo", "q", "--env", f"maze:{tmp}"]),
        ("--seed -1", [*train, "--algo", "q", "--seed", "-1"]),
        ("--seed 2**32", [*train, "--algo", "q", "--seed", str(2**32)]),
        ("--episodes 0", [*train, "--algo", "q", "--episodes", "0"]),
        ("--eval-every -5", [*train, "--algo", "q", "--eval-every", "-5"]),
        ("--hp alpha=true", [*train, "--algo", "q", "--hp", "alpha=true"]),
        ("--hp alpha=nan", [*train, "--algo", "q", "--hp", "alpha=.nan"]),
        ("--hp q_init=.inf", [*train, "--algo", "q", "--hp", "q_init=.inf"]),
        ("--hp gamma=2", [*train, "--algo", "sarsa", "--hp", "gamma=2"]),
        ("--hp env_kwargs=abc", [*train, "--algo", "q", "--hp", "env_kwargs=abc"]),
        ("a fractional step cap", [*train, "--algo", "q", "--hp", "env.max_episode_steps=2.5"]),
        ("a string as a boolean", [*train, "--algo", "q", "--hp", "env.random_start=abc"]),
        ("--hp env.goal_reward=.nan", [*train, "--algo", "q", "--hp", "env.goal_reward=.nan"]),
        ("DQN batch_size=0", [*train, "--algo", "dqn", "--hp", "batch_size=0"]),
        ("DQN buffer_size=-1", [*train, "--algo", "dqn", "--hp", "buffer_size=-1"]),
        ("DQN gamma=2", [*train, "--algo", "dqn", "--hp", "gamma=2"]),
        ("PPO n_steps=0", [*train, "--algo", "ppo", "--hp", "n_steps=0"]),
        ("PPO learning_rate=-1", [*train, "--algo", "ppo", "--hp", "learning_rate=-1"]),
        ("es population=1", [*train, "--algo", "es", "--hp", "population=1"]),
        ("es hidden=[0]", [*train, "--algo", "es", "--hp", "hidden=[0]"]),
        ("swing push of NaN", [*train, "--algo", "q", "--env", "swing",
                               "--hp", "env.initial_push_deg=.nan"]),
        ("swing mode unknown", [*train, "--algo", "q", "--env", "swing:flying"]),
        ("vi on the swing", [*train, "--algo", "vi", "--env", "swing"]),
        ("--run-dir that is a file", ["train.py", "--algo", "q", "--run-dir", str(tmp / "file")]),
        ("--resume of a file", ["train.py", "--resume", str(tmp / "file")]),
        ("--resume of nothing", ["train.py", "--resume", str(tmp / "nowhere")]),
        ("--resume with --algo", ["train.py", "--resume", str(run), "--algo", "q"]),
        ("evaluate a missing run", ["evaluate.py", str(tmp / "nowhere")]),
        ("--render into a missing folder", ["evaluate.py", str(run), "--render", f"{tmp}/n/x.png"]),
        ("--export onto a file", ["evaluate.py", str(run), "--export", str(tmp / "file")]),
        ("--compare of a non-run", ["evaluate.py", "--compare", str(tmp)]),
        ("--optimum of an unknown world", ["evaluate.py", "--optimum", "--env", "sea:x"]),
    ]  # fmt: skip
    return cases[::8] if quick else cases


def check(proc: subprocess.CompletedProcess, out: Path) -> str | None:
    """None if the process ended as the contract says, else what went wrong."""
    err = proc.stderr.strip().splitlines()
    if "Traceback" in proc.stderr:
        return "a traceback"
    if proc.returncode == 0:
        return None
    if proc.returncode != 2:
        return f"exit {proc.returncode}"
    if len(err) != 1 or not err[0].startswith("error: "):
        return f"stderr is not one error line: {err[:3]}"
    if out.exists():
        return "a run directory was left behind"
    return None


def big_maze_startup(tmp: Path, side: int) -> float:
    """Seconds from `python train.py` on a side x side maze to its first training step (the
    learner's `learn` is replaced by an exit, through a tiny wrapper script)."""
    rng = np.random.default_rng(0)
    free = rng.random((side, side)) >= 0.2
    free[0, 0] = free[-1, -1] = True
    from envs.grid import to_csv

    (tmp / "big.csv").write_text(to_csv(free))
    script = tmp / "first_step.py"
    script.write_text(
        "import sys, time\n"
        "from agents.cli import train\nfrom agents.tabular import learners\n"
        "from agents.cli.common import run_main\n"
        "def learn(self, budget, monitor):\n"
        "    print('first-step', time.time(), flush=True)\n    raise SystemExit(0)\n"
        "learners.TabularLearner.learn = learn\n"
        "run_main(train.main, sys.argv[1:])\n"
    )
    started = time.time()
    proc = cli(str(script), "--algo", "q", "--env", f"maze:{tmp}/big.csv", "--run-dir",
               str(tmp / "big-run"))  # fmt: skip
    line = [x for x in proc.stdout.splitlines() if x.startswith("first-step")]
    if not line:
        raise SystemExit(f"the {side}x{side} run failed: {proc.stderr[-500:]}")
    return float(line[0].split()[1]) - started


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the pytest suite")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    lines = ["# Hostile input: every case ends in success or one clean error", "",
             f"Command: `python -m benchmarks.hostile{' --quick' if args.quick else ''}`.", "",
             *machine_lines(), ""]  # fmt: skip
    targets = []
    n_suite = failed = 0
    if not args.quick:
        per_file, outcomes, seconds = suite()
        n_suite, failed = sum(per_file.values()), outcomes["failed"]
        lines += [f"## The tests marked `hostile` ({n_suite} cases, {seconds:.0f} s)", "",
                  "| file | cases |", "|---|---|"]  # fmt: skip
        lines += [f"| {name} | {n} |" for name, n in sorted(per_file.items())]
        lines += ["", f"Outcomes: {dict(outcomes)}.", ""]
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        cases = cli_cases(tmp, args.quick)
        problems = []
        lines += [f"## Hostile command lines as real processes ({len(cases)} cases)", "",
                  "| case | exit | first stderr line |", "|---|---|---|"]  # fmt: skip
        for what, case in cases:
            proc = cli(*case)
            problem = check(proc, tmp / "out")
            first = (proc.stderr.strip().splitlines() or [""])[0][:120].replace("|", "\\|")
            lines.append(f"| {what} | {proc.returncode} | {first} |")
            if problem:
                problems.append(f"{what}: {problem}")
        side = 300 if args.quick else 1000
        seconds_big = big_maze_startup(tmp, side)
    lines += ["", f"{side}x{side} maze: {seconds_big:.1f} s from `python train.py` to the first "
              "training step.", ""]  # fmt: skip
    if problems:
        lines += ["Problems:", "", *[f"- {p}" for p in problems]]
    total = n_suite + len(cases)
    if not args.quick:
        targets.append(
            Target(
                "hostile cases, in make test and here",
                ">= 350",
                f"{total} ({n_suite} tests + {len(cases)} processes)",
                total >= 350,
            )
        )
    targets += [
        Target("hostile cases ending in success or exit 2 with one error line", "100%",
               f"{total - failed - len(problems)}/{total}", not failed and not problems),
        Target(f"a {side}x{side} maze starts training within", f"{BIG_MAZE_SECONDS:.0f} s",
               f"{seconds_big:.1f} s", seconds_big < BIG_MAZE_SECONDS),
    ]  # fmt: skip
    write_results("hostile", args.quick, "\n".join(lines), targets,
                  "python -m benchmarks.hostile", time.perf_counter() - started,
                  cases=total)  # fmt: skip
    print(f"{total} hostile cases, {failed + len(problems)} problems -> "
          "benchmarks/results/hostile.md")  # fmt: skip
    return 1 if failed or problems else 0


if __name__ == "__main__":
    sys.exit(main())
