"""`train.py --resume RUN_DIR`: a killed or interrupted run continues from its last checkpoint,
and tabular and `es` runs end bit for bit where an uninterrupted run of the same seed ends."""

from __future__ import annotations

import csv
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from agents import checkpoint
from agents.cli import train
from agents.cli.common import run_main
from agents.monitor import TrainingMonitor
from tests.conftest import HANG_CEILING_S, ROOT, run_cli

pytestmark = pytest.mark.hostile  # counted by benchmarks/hostile.py


class Killed(BaseException):
    """Stands for kill -9: nothing of train.py's handlers runs."""


def killed_after(monkeypatch, checkpoints: int) -> None:
    """Make the run die right after its `checkpoints`-th checkpoint is on disk."""
    original = TrainingMonitor._log_and_save
    count = [0]

    def dying(self, metrics):
        original(self, metrics)
        count[0] += 1
        if count[0] == checkpoints:
            raise Killed

    monkeypatch.setattr(TrainingMonitor, "_log_and_save", dying)


def train_quietly(argv: list[str], capsys) -> int:
    code = train.main(argv)
    capsys.readouterr()
    return code


def progress_rows(run_dir: Path) -> list[dict]:
    """progress.csv without the wall-clock columns."""
    with open(run_dir / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    return [
        {k: v for k, v in r.items() if k not in ("time/fps", "time/time_elapsed")} for r in rows
    ]


def final_eval(run_dir: Path) -> dict:
    result = json.loads((run_dir / "eval.json").read_text())
    result.pop("wall_seconds")
    return result


CASES = {
    "q-compiled": (["--algo", "q"], "qtable.npz", "q"),
    "q-boltzmann": (["--algo", "q", "--hp", "explore=boltzmann", "temperature=0.5"],
                    "qtable.npz", "q"),
    "sarsa": (["--algo", "sarsa", "--hp", "explore=egreedy", "epsilon=0.2"], "qtable.npz", "q"),
    "bqsa": (["--algo", "bqsa"], "qtable.npz", "q"),
    "immune": (["--algo", "immune", "--hp", "env.random_start=true"], "qtable.npz", "q"),
    "es": (["--algo", "es", "--hp", "population=8", "parents=4"], "genome.npz", "genome"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("kill_at", [1, 3])
def test_a_killed_run_resumes_bit_for_bit(case, kill_at, tmp_path, monkeypatch, capsys):
    flags, model_file, key = CASES[case]
    budget = ["--episodes", "400" if case == "es" else "150"]
    argv = [*flags, "--env", "maze:random-10x10", "--seed", "3", "--eval-every", "150", *budget]
    whole, resumed = tmp_path / "whole", tmp_path / "resumed"
    assert train_quietly([*argv, "--run-dir", str(whole)], capsys) == 0
    with monkeypatch.context() as m:
        killed_after(m, kill_at)
        with pytest.raises(Killed):
            train.main([*argv, "--run-dir", str(resumed)])
    assert not (resumed / "eval.json").exists()
    assert train_quietly(["--resume", str(resumed)], capsys) == 0

    a, b = np.load(whole / model_file), np.load(resumed / model_file)
    assert np.array_equal(a[key], b[key])
    if "population" in a.files:
        assert np.array_equal(a["population"], b["population"])
    assert final_eval(whole) == final_eval(resumed)
    assert progress_rows(whole) == progress_rows(resumed)  # no repeated or missing steps


def test_resume_after_a_real_sigkill(tmp_path, capsys):
    """kill -9 at a random moment of a Python-loop run: it resumes to the uninterrupted one."""
    argv = ["--algo", "q", "--env", "maze:random-10x10", "--episodes", "1000",
            "--eval-every", "500", "--hp", "explore=boltzmann", "temperature=0.5"]  # fmt: skip
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    assert train_quietly([*argv, "--run-dir", str(whole)], capsys) == 0
    proc = subprocess.Popen(
        [sys.executable, "train.py", *argv, "--run-dir", str(killed)],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + HANG_CEILING_S  # (a hang guard)
    while not (killed / "qtable.npz").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(random.Random(0).uniform(0.0, 0.5))
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=HANG_CEILING_S)
    proc = run_cli("train.py", "--resume", str(killed))
    assert proc.returncode == 0, proc.stderr
    assert np.array_equal(np.load(whole / "qtable.npz")["q"], np.load(killed / "qtable.npz")["q"])
    assert final_eval(whole) == final_eval(killed)


def test_a_run_killed_before_its_first_checkpoint_starts_again(tmp_path, capsys):
    argv = ["--algo", "bqsa", "--env", "maze:random-10x10", "--episodes", "60"]
    whole, early = tmp_path / "whole", tmp_path / "early"
    train_quietly([*argv, "--run-dir", str(whole)], capsys)
    early.mkdir()
    shutil.copy(whole / "config.yml", early / "config.yml")  # all a run has before its checkpoint
    assert train_quietly(["--resume", str(early)], capsys) == 0
    assert np.array_equal(np.load(whole / "qtable.npz")["q"], np.load(early / "qtable.npz")["q"])
    assert final_eval(whole) == final_eval(early)


def test_resuming_a_finished_run_changes_nothing_and_a_new_budget_extends_it(tmp_path, capsys):
    argv = ["--algo", "q", "--env", "maze:random-10x10", "--eval-every", "100"]
    short, long = tmp_path / "short", tmp_path / "long"
    train_quietly([*argv, "--episodes", "80", "--run-dir", str(short)], capsys)
    before = np.load(short / "qtable.npz")["q"]
    assert train_quietly(["--resume", str(short)], capsys) == 0
    assert np.array_equal(before, np.load(short / "qtable.npz")["q"])
    assert final_eval(short)["episodes"] == 80

    assert train_quietly(["--resume", str(short), "--episodes", "200"], capsys) == 0
    assert final_eval(short)["episodes"] == 200
    train_quietly([*argv, "--episodes", "200", "--run-dir", str(long)], capsys)
    # Training continued from episode 80 with the generators where they were: the table is
    # that of a 200-episode run (its evaluations came at other steps, which changes nothing).
    assert np.array_equal(np.load(long / "qtable.npz")["q"], np.load(short / "qtable.npz")["q"])


@pytest.mark.parametrize("algo", ["dqn", "ppo"])
def test_deep_runs_continue_their_step_counter(algo, tmp_path, monkeypatch, capsys):
    run_dir = tmp_path / algo
    argv = ["--algo", algo, "--env", "maze:random-10x10", "--timesteps", "2500",
            "--eval-every", "500", "--run-dir", str(run_dir)]  # fmt: skip
    with monkeypatch.context() as m:
        killed_after(m, 2)
        with pytest.raises(Killed):
            train.main(argv)
    with zipfile.ZipFile(run_dir / "model.zip") as z:
        state = json.loads(z.read(checkpoint.ZIP_MEMBER))
    step = state["monitor"]["timesteps"]
    assert step > 0 and state["learner"]["num_timesteps"] == step
    capsys.readouterr()
    assert train_quietly(["--resume", str(run_dir)], capsys) == 0
    result = final_eval(run_dir)
    assert result["timesteps"] >= 2500 and not result["interrupted"]
    ours = [int(r["time/total_timesteps"]) for r in progress_rows(run_dir) if r["time/episodes"]]
    assert ours == sorted(ours)  # the stopped run's rows after the checkpoint were dropped
    assert run_cli("evaluate.py", str(run_dir), "--json").returncode == 0


def test_ctrl_c_before_the_first_checkpoint_leaves_no_run(tmp_path, monkeypatch, capsys):
    def interrupt(self, metrics):
        raise KeyboardInterrupt

    monkeypatch.setattr(TrainingMonitor, "_log_and_save", interrupt)
    run_dir = tmp_path / "run"
    code = train.main(["--algo", "q", "--env", "maze:random-10x10", "--run-dir", str(run_dir)])
    assert code == 130 and not run_dir.exists()


def corrupt_checkpoint(run_dir: Path, document: bytes) -> None:
    arrays = dict(np.load(run_dir / "qtable.npz"))
    arrays[checkpoint.NPZ_KEY] = np.frombuffer(document, dtype=np.uint8)
    np.savez(run_dir / "qtable.npz", **arrays)


def good_state(run_dir: Path) -> dict:
    return json.loads(np.load(run_dir / "qtable.npz")[checkpoint.NPZ_KEY].tobytes())


@pytest.mark.parametrize(
    "spoil",
    [
        lambda d: (d / "config.yml").unlink(),
        lambda d: (d / "config.yml").write_text("algo: nope\nenv: maze:random-10x10\nseed: 0\n"),
        lambda d: corrupt_checkpoint(d, b"{not json"),
        lambda d: corrupt_checkpoint(d, b"[" * 100000),
        lambda d: corrupt_checkpoint(d, json.dumps({"version": 99}).encode()),
        lambda d: corrupt_checkpoint(
            d,
            json.dumps(
                {**good_state(d), "learner": {"rng": {"bit_generator": "MT19937"}}}
            ).encode(),
        ),
        lambda d: corrupt_checkpoint(
            d,
            json.dumps(
                {**good_state(d), "monitor": {**good_state(d)["monitor"], "episodes": "x"}}
            ).encode(),
        ),
        lambda d: corrupt_checkpoint(
            d,
            json.dumps(
                {**good_state(d), "monitor": {**good_state(d)["monitor"], "returns": [[1]]}}
            ).encode(),
        ),
        lambda d: (d / "progress.csv").write_text("a,b\n1,2\n"),
        lambda d: (d / "qtable.npz").write_bytes(b"PK\x03\x04garbage"),
    ],
    ids=[
        "no-config",
        "foreign-algo",
        "bad-json",
        "nested-json",
        "other-format",
        "other-rng",
        "bad-counter",
        "bad-window",
        "foreign-progress",
        "broken-zip",
    ],  # fmt: skip
)
def test_a_bad_run_directory_is_one_clean_error(spoil, tmp_path, capsys):
    run_dir = tmp_path / "run"
    train_quietly(["--algo", "q", "--env", "maze:random-10x10", "--episodes", "30",
                   "--eval-every", "100", "--run-dir", str(run_dir)], capsys)  # fmt: skip
    os.remove(run_dir / "eval.json")
    spoil(run_dir)
    with pytest.raises(SystemExit) as exit_info:
        run_main(train.main, ["--resume", str(run_dir)])
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_info.value.code == 2 and len(err) == 1 and err[0].startswith("error: "), err


@pytest.mark.parametrize(
    "extra", [["--algo", "q"], ["--seed", "1"], ["--hp", "alpha=0.1"], ["--env", "maze:x"]]
)
def test_resume_takes_the_runs_own_settings(extra, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        run_main(train.main, ["--resume", str(tmp_path), *extra])
    assert exit_info.value.code == 2
    assert "--resume takes the run's own settings" in capsys.readouterr().err


def test_resume_never_unpickles_a_planted_model(tmp_path, monkeypatch, capsys):
    """--resume reads weights, optimizer state and our JSON only: SB3's pickled values in a
    stranger's model.zip stay bytes."""
    from tests.test_untrusted_runs import rewrite_zip, serialized

    run_dir = tmp_path / "dqn"
    argv = ["--algo", "dqn", "--env", "maze:regular-3x3", "--timesteps", "600",
            "--eval-every", "200", "--run-dir", str(run_dir)]  # fmt: skip
    with monkeypatch.context() as m:
        killed_after(m, 2)
        with pytest.raises(Killed):
            train.main(argv)
    marker = tmp_path / "pwned"
    with zipfile.ZipFile(run_dir / "model.zip") as z:
        data = json.loads(z.read("data"))
    data["observation_space"] = serialized(marker)
    data["planted"] = serialized(marker)
    rewrite_zip(run_dir / "model.zip", data=json.dumps(data).encode())
    assert train_quietly(["--resume", str(run_dir)], capsys) == 0
    assert not marker.exists()
