"""Issue 38: DQN and PPO resume bit for bit. A run SIGKILLed right after one of its checkpoints
and resumed with `train.py --resume` ends with the uninterrupted run's weights (every tensor,
byte for byte), progress.csv rows and eval.json (wall-clock columns aside), with the same seed;
and the state a checkpoint adds for it (agents/deep/sb3_resume.py) is data, checked like the rest.

The kill is real: a forked copy of this process runs train.py's main and SIGKILLs itself once
its K-th checkpoint is on disk (a fork: no second interpreter to start, torch already loaded)."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import shutil
import signal
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

import agents.deep.sb3 as sb3
from agents.cli import train
from agents.deep.sb3_resume import RESUME_MEMBER
from agents.monitor import TrainingMonitor
from tests.fuzzing import limits
from tests.test_hostile_kinds import refused

RUNS = {  # tiny budgets; several steps a rollout, several copies, a count bonus: all state
    "dqn": ["--algo", "dqn", "--env", "maze:regular-5x5", "--timesteps", "1200",
            "--eval-every", "150", "--hp", "train_freq=4", "n_envs=3", "count_bonus=0.1",
            "learning_starts=200"],
    "ppo": ["--algo", "ppo", "--env", "maze:regular-5x5", "--timesteps", "1200",
            "--eval-every", "200", "--hp", "n_steps=20", "n_envs=3", "batch_size=20",
            "count_bonus=0.1"],
}  # fmt: skip
# after which checkpoint each killed run dies; PPO's 7th is at the budget's last step, where its
# last rollout ends: the resumed run must still log that rollout's update (model.zip keeps the
# weights evaluated there, uninterrupted too)
KILLS = {"dqn": (1, 4), "ppo": (2, 5, 7)}
AT_BUDGET = {"ppo": 7}
WALL = ("time/fps", "time/time_elapsed")


def quietly(argv: list[str]) -> int:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return train.main(argv)


def killed_after(k: int, argv: list[str]) -> None:
    """train.py ARGV in a forked child that SIGKILLs itself right after its k-th checkpoint."""
    pid = os.fork()
    if pid == 0:  # the child: never returns into pytest
        try:
            count = [0]
            write = sb3.SB3Learner._write

            def write_then_die(self, path, monitor_state=None, exact=None):
                write(self, path, monitor_state, exact)
                if monitor_state is not None and path.name == sb3.MODEL_FILE:
                    count[0] += 1
                    if count[0] == k:
                        os.kill(os.getpid(), signal.SIGKILL)

            sb3.SB3Learner._write = write_then_die
            quietly(argv)
        finally:
            os._exit(3)  # ran to its end: not killed
    with limits(300, megabytes=None):  # a hang guard (x HANG_SCALE)
        _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL, status


def weights(run_dir: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(run_dir / "model.zip") as archive:
        state = torch.load(io.BytesIO(archive.read("policy.pth")), weights_only=True)
    return {key: tensor.numpy().tobytes() for key, tensor in state.items()}


def rows(run_dir: Path) -> list[dict]:
    with (run_dir / "progress.csv").open() as f:
        return [{k: v for k, v in row.items() if k not in WALL} for row in csv.DictReader(f)]


def evaluation(run_dir: Path) -> dict:
    result = json.loads((run_dir / "eval.json").read_text())
    result.pop("wall_seconds")
    return result


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    root = tmp_path_factory.mktemp("whole")
    for algo, argv in RUNS.items():
        assert quietly([*argv, "--run-dir", str(root / algo)]) == 0
    return root


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    """algo -> run directories killed after their checkpoints (not yet resumed)."""
    root = tmp_path_factory.mktemp("killed")
    made = {}
    for algo, argv in RUNS.items():
        for k in KILLS[algo]:
            run_dir = root / f"{algo}-{k}"
            killed_after(k, [*argv, "--run-dir", str(run_dir)])
            made[algo, k] = run_dir
    return made


@pytest.mark.parametrize(("algo", "k"), [(a, k) for a in RUNS for k in KILLS[a]])
def test_a_killed_run_resumes_to_the_uninterrupted_runs_end(whole, killed, tmp_path, algo, k):
    run_dir = Path(shutil.copytree(killed[algo, k], tmp_path / "run"))
    with zipfile.ZipFile(run_dir / "model.zip") as archive:  # killed between steps, mid-run
        assert RESUME_MEMBER in archive.namelist()
    assert rows(run_dir) != rows(whole / algo)  # it had not finished
    if AT_BUDGET.get(algo) != k:
        assert weights(run_dir) != weights(whole / algo)
    assert quietly(["--resume", str(run_dir)]) == 0
    assert weights(run_dir) == weights(whole / algo)
    assert rows(run_dir) == rows(whole / algo)
    assert evaluation(run_dir) == evaluation(whole / algo)


# --- the state a checkpoint adds is data, checked like the rest ---------------------------------
def edit(run_dir: Path, json_change=None, array_change=None) -> Path:
    path = run_dir / "model.zip"
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    if json_change is not None:
        state = json.loads(members["swingmaze_checkpoint.json"])
        json_change(state["learner"]["exact"])
        members["swingmaze_checkpoint.json"] = json.dumps(state).encode()
    if array_change is not None:
        with np.load(io.BytesIO(members[RESUME_MEMBER])) as data:
            arrays = {name: data[name] for name in data.files}
        array_change(arrays)
        out = io.BytesIO()
        np.savez_compressed(out, **arrays)
        members[RESUME_MEMBER] = out.getvalue()
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)
    return path


def put(key, value):
    return lambda d: d.__setitem__(key, value)


HOSTILE = {  # id: (json change, array change, what the error names)
    "rollout-steps-negative": (put("rollout_steps", -1), None, "rollout_steps"),
    "buffer-pos-past-size": (put("buffer_pos", 10**9), None, "buffer_pos"),
    "rows-negative": (put("progress_rows", -3), None, "progress_rows"),
    "exploration-nan": (put("exploration_rate", float("nan")), None, "exploration_rate"),
    "rewards-nan": (None, lambda a: a["buffer.rewards"].fill(np.nan), "buffer.rewards"),
    "observation-outside": (None, lambda a: a["buffer.observations"].fill(10**6),
                            "buffer.observations"),
    "action-outside": (None, lambda a: a["buffer.actions"].fill(7), "buffer.actions"),
    "states-missing": (None, lambda a: a.pop("env.states"), "env.states"),
    "buffer-reshaped": (None, lambda a: a.__setitem__("buffer.dones", a["buffer.dones"][:, :1]),
                        "buffer.dones"),
    "world-rngs-short": (lambda d: d["world_rngs"].pop(), None, "world_rngs"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(HOSTILE))
def test_a_corrupt_resume_state_is_refused(killed, tmp_path, capfd, case):
    json_change, array_change, field = HOSTILE[case]
    run_dir = Path(shutil.copytree(killed["dqn", KILLS["dqn"][0]], tmp_path / "run"))
    path = edit(run_dir, json_change, array_change)
    refused(capfd, train.main, "--resume", str(run_dir), names=(str(path), field))


# --- Ctrl-C at the worst moment: right after an evaluation, before its checkpoint is written ---
def interrupted_at(monkeypatch, k: int, where: str, argv: list[str]) -> int:
    """train.py ARGV in this process, with SIGINT raised at its k-th evaluation: while its logs
    and checkpoint are written ("logs", inside the monitor's hold) or in an after-eval hook
    ("hook", after it). DQN and PPO write that checkpoint only at the next point between steps:
    the signal must wait for it, or the checkpoint lacks the state that resumes bit for bit."""
    count = [0]
    log_and_save = TrainingMonitor._log_and_save

    def then_interrupt(self, metrics):
        log_and_save(self, metrics)
        count[0] += 1
        if count[0] == k and where == "logs":
            signal.raise_signal(signal.SIGINT)
        elif count[0] == k:
            self.after_eval.append(lambda monitor, m: signal.raise_signal(signal.SIGINT))

    monkeypatch.setattr(TrainingMonitor, "_log_and_save", then_interrupt)
    # A shell's background job (nohup, some CI runners) inherits SIGINT ignored, and Python then
    # installs no KeyboardInterrupt handler: give this process the one a terminal's run has.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        status = quietly(argv)
    finally:
        signal.signal(signal.SIGINT, previous)
    monkeypatch.undo()
    assert count[0] == k  # interrupted there, no later evaluation
    return status


@pytest.mark.parametrize(("algo", "k", "where"), [("dqn", 2, "logs"), ("dqn", 3, "hook"),
                                                  ("ppo", 3, "hook")])  # fmt: skip
def test_ctrl_c_right_after_an_evaluation_resumes_bit_for_bit(
    whole, tmp_path, monkeypatch, algo, k, where
):
    run_dir = tmp_path / "run"
    assert interrupted_at(monkeypatch, k, where, [*RUNS[algo], "--run-dir", str(run_dir)]) == 130
    with zipfile.ZipFile(run_dir / "model.zip") as archive:  # the exact checkpoint, not the
        assert RESUME_MEMBER in archive.namelist()  # one written at once without its state
    assert rows(run_dir) != rows(whole / algo)
    assert quietly(["--resume", str(run_dir)]) == 0
    assert weights(run_dir) == weights(whole / algo)
    assert rows(run_dir) == rows(whole / algo)
    assert evaluation(run_dir) == evaluation(whole / algo)
