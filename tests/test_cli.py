"""The spine end to end: train.py and evaluate.py flags, run directories, TensorBoard tags,
errors, Ctrl-C, reproducibility, and the issue's learning targets."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.cli import evaluate, train
from envs.generators import BUNDLED
from tests.conftest import HANG_CEILING_S, ROOT, anchor, run_cli, run_here

DESIGN_TAGS = {
    "rollout/ep_rew_mean",
    "rollout/ep_len_mean",
    "eval/mean_reward",
    "eval/success_rate",
    "eval/optimality_ratio",
    "time/episodes",
    "time/fps",
}


def train_run(tmp_path: Path, *args: str) -> tuple[Path, dict]:
    run_dir = tmp_path / "run"
    assert train.main([*args, "--run-dir", str(run_dir)]) == 0
    return run_dir, json.loads((run_dir / "eval.json").read_text())


def anchor_specs() -> list[str]:
    names = [
        "prml-csv/maze-sample-3x3.csv",
        "prml-csv/maze-sample-5x5.csv",
        "prml-csv/maze-sample-10x10.csv",
        "gym-maze/maze2d_3x3.npy",
        "gym-maze/maze2d_5x5.npy",
        "gym-maze/maze2d_10x10.npy",
        "gym-maze/maze2d_100x100.npy",
    ]
    return names


@pytest.mark.parametrize("algo", ["vi", "pi"])
@pytest.mark.parametrize("maze", sorted(BUNDLED))
def test_planners_are_optimal_on_bundled_mazes(tmp_path, algo, maze):
    _, result = train_run(tmp_path, "--algo", algo, "--env", f"maze:{maze}")
    assert result["optimality_ratio"] == 1.0 and result["success_rate"] == 1.0


@pytest.mark.parametrize("algo", ["vi", "pi"])
@pytest.mark.parametrize("name", anchor_specs())
def test_planners_are_optimal_on_anchor_mazes(tmp_path, algo, name):
    path = anchor(name)
    _, result = train_run(tmp_path, "--algo", algo, "--env", f"maze:{path}")
    assert result["optimality_ratio"] == 1.0


@pytest.mark.parametrize(
    "spec", ["maze:random-10x10", "prml-csv/maze-sample-10x10.csv", "gym-maze/maze2d_10x10.npy"]
)
def test_q_learning_is_optimal_on_10x10_mazes_within_500_episodes(tmp_path, spec):
    if not spec.startswith("maze:"):
        spec = f"maze:{anchor(spec)}"
    run_dir, result = train_run(tmp_path, "--algo", "q", "--env", spec, "--episodes", "500")
    assert result["optimality_ratio"] == 1.0
    assert result["episodes"] <= 500


def test_run_directory_layout_and_last_line(tmp_path):
    run_dir = tmp_path / "r"
    proc = run_cli(
        "train.py",
        "--algo",
        "q",
        "--env",
        "maze:regular-5x5",
        "--episodes",
        "50",
        "--eval-every",
        "100",
        "--run-dir",
        str(run_dir),
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == f"run: {run_dir}"
    names = {p.name for p in run_dir.iterdir()}
    assert {"config.yml", "qtable.npz", "best_qtable.npz", "progress.csv", "eval.json"} <= names
    assert any(n.startswith("events.out.tfevents") for n in names)
    config = yaml.safe_load((run_dir / "config.yml").read_text())
    assert config["algo"] == "q" and config["env"] == "maze:regular-5x5" and config["seed"] == 0
    # fully resolved: the preset's values are there, with the entry that chose each
    assert config["hyperparams"]["alpha"] == 1.0 and config["hyperparams"]["gamma"] == 0.99
    assert config["preset"]["sources"]["alpha"] == "maze"
    assert config["preset"]["sources"]["gamma"] == "default"
    assert config["budget"] == {"episodes": 50, "timesteps": None}
    # evaluate.py scores the run the same way train.py did
    scored = run_cli("evaluate.py", str(run_dir), "--json")
    assert scored.returncode == 0, scored.stderr
    saved = json.loads((run_dir / "eval.json").read_text())
    for key, value in json.loads(scored.stdout).items():
        assert saved[key] == value
    assert set(saved["best"]) >= set(json.loads(scored.stdout)) | {"timesteps", "episodes"}


def test_default_run_dir_gets_a_suffix_when_taken(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # the default run directory is relative to it
    for expected in ("q-s3", "q-s3-1"):
        proc = run_here(
            train.main,
            capsys,
            "--algo",
            "q",
            "--env",
            "maze:regular-3x3",
            "--episodes",
            "5",
            "--seed",
            "3",
        )
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.strip().endswith(f"checkpoints/maze-regular-3x3/{expected}")


def test_tensorboard_events_have_the_design_tags(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    run_dir, _ = train_run(
        tmp_path,
        "--algo",
        "q",
        "--env",
        "maze:random-7x7",
        "--episodes",
        "100",
        "--eval-every",
        "200",
    )
    events = EventAccumulator(str(run_dir))
    events.Reload()
    tags = set(events.Tags()["scalars"])
    assert DESIGN_TAGS <= tags
    steps = [e.step for e in events.Scalars("eval/optimality_ratio")]
    assert steps == sorted(steps) and steps[-1] > 0  # x axis: environment steps


def test_same_seed_same_q_table(tmp_path):
    def q_table(seed: int, name: str) -> np.ndarray:
        args = "--algo q --env maze:perfect-11x11 --episodes 80 --hp env.random_start=true"
        run_dir = tmp_path / name
        train.main([*args.split(), "--seed", str(seed), "--run-dir", str(run_dir)])
        return np.load(run_dir / "qtable.npz")["q"]

    assert np.array_equal(q_table(5, "a"), q_table(5, "b"))
    assert not np.array_equal(q_table(5, "c"), q_table(6, "d"))


def test_optimum_json_contract(capsys):
    assert evaluate.main(["--optimum", "--env", "maze:regular-5x5", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result == {
        "starts": [[0, 0]],
        "optimal_steps": [16],
        "optimal_return": [pytest.approx(1 - 15 * 0.1 / 25)],
    }


def test_compare_prints_a_table_and_plots(tmp_path, capsys):
    runs = []
    for algo in ("q", "vi"):
        run_dir = tmp_path / algo
        train.main(
            [
                "--algo",
                algo,
                "--env",
                "maze:random-7x7",
                *(["--episodes", "60"] if algo == "q" else []),  # (a planner takes no budget)
                "--run-dir",
                str(run_dir),
            ]
        )
        runs.append(str(run_dir))
    capsys.readouterr()
    plot = tmp_path / "curves.png"
    assert evaluate.main(["--compare", *runs, "--plot", str(plot)]) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0] == "runs:" and table[1].split()[:4] == ["run", "algo", "env", "seed"]
    assert [line.split()[0] for line in table[2:4]] == runs  # full names, one line per run
    groups = table[table.index("") + 3 :]  # after the blank line, the title and the header
    assert [line.split()[:3] for line in groups] == [["q", "on", "maze:random-7x7"],
                                                     ["vi", "on", "maze:random-7x7"]]  # fmt: skip
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_render_writes_png(tmp_path):
    out = tmp_path / "maze.png"
    proc = run_cli("evaluate.py", "--optimum", "--env", "maze:perfect-11x11", "--render", str(out))
    assert proc.returncode == 0 and out.read_bytes()[:4] == b"\x89PNG"


BAD_COMMANDS = {
    "unknown algo": (["train.py", "--algo", "nope"], "--algo"),
    "unknown world": (["train.py", "--algo", "q", "--env", "moon:x"], "unknown world 'moon'"),
    "unknown hp": (["train.py", "--algo", "q", "--hp", "alpah=0.1"], "--hp alpah"),
    "hp without =": (["train.py", "--algo", "q", "--hp", "alpha"], "expected key=value"),
    "bad alpha": (["train.py", "--algo", "q", "--hp", "alpha=3"], "alpha=3.0"),
    "bad env option": (["train.py", "--algo", "q", "--hp", "env.colour=red"], "bad environment"),
    "bad episodes": (["train.py", "--algo", "q", "--episodes", "0"], "--episodes 0"),
    "bad explore": (["train.py", "--algo", "q", "--hp", "explore=psychic"], "explore=psychic"),
    "vi bad gamma": (["train.py", "--algo", "vi", "--hp", "gamma=1"], "gamma=1"),
    "missing run": (["evaluate.py", "no/such/run"], "no/such/run"),
    "optimum without env": (["evaluate.py", "--optimum"], "--optimum needs --env"),
}


@pytest.mark.parametrize("case", sorted(BAD_COMMANDS))
def test_bad_commands_get_one_error_line(tmp_path, case):
    args, expected = BAD_COMMANDS[case]
    proc = run_cli(*(str(ROOT / args[0]), *args[1:]), cwd=tmp_path)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and expected in lines[0], lines
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "checkpoints").exists()


@pytest.mark.parametrize("damage", ["qtable", "config", "missing-model"])
def test_corrupt_run_gets_one_error_line(tmp_path, damage):
    run_dir, _ = train_run(tmp_path, "--algo", "q", "--env", "maze:regular-3x3", "--episodes", "5")
    if damage == "qtable":
        (run_dir / "qtable.npz").write_bytes(b"not a zip")
    elif damage == "config":
        (run_dir / "config.yml").write_text("algo: [unclosed")
    else:
        (run_dir / "qtable.npz").unlink()
    proc = run_cli("evaluate.py", str(run_dir), "--json")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(run_dir) in lines[0]
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_stops_cleanly_and_keeps_the_checkpoint(tmp_path, capsys, sig):
    run_dir = tmp_path / "long"
    proc = subprocess.Popen(
        [
            sys.executable,
            "train.py",
            "--algo",
            "q",
            "--env",
            "maze:perfect-29x29",
            "--episodes",
            "10000000",
            "--eval-every",
            "2000",
            "--hp",
            "env.random_start=true",
            "--run-dir",
            str(run_dir),
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A shell's background job (CI, nohup) inherits SIGINT ignored; give the child the
        # default disposition a terminal's Ctrl-C meets.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        # A crash (CI once saw SIGSEGV here: envs/jit.py) prints where it was to stderr.
        env={**os.environ, "PYTHONFAULTHANDLER": "1"},
    )
    deadline = time.time() + HANG_CEILING_S  # (a hang guard)
    while not (run_dir / "qtable.npz").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(0.3)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=HANG_CEILING_S)
    assert proc.returncode == 130, err[-3000:]
    assert "Traceback" not in err
    assert "interrupted" in out and out.strip().splitlines()[-1] == f"run: {run_dir}"
    result = json.loads((run_dir / "eval.json").read_text())
    assert result["interrupted"] is True
    assert not [p for p in os.listdir(run_dir) if p.endswith(".tmp")]  # nothing half-written
    assert run_here(evaluate.main, capsys, str(run_dir), "--json").returncode == 0


def test_training_only_options_do_not_change_evaluation(tmp_path):
    """A 5-step training cap and exploring starts shape training only: evaluation still scores
    the 48-move path of regular-9x9 from the maze's own start, with the default cap."""
    _, result = train_run(
        tmp_path,
        "--algo",
        "vi",
        "--env",
        "maze:regular-9x9",
        "--hp",
        "env.max_episode_steps=5",
        "--hp",
        "env.random_start=true",
    )
    assert result["optimality_ratio"] == 1.0 and result["n_starts"] == 1


def test_max_seconds_ends_a_run_on_a_scored_policy(tmp_path):
    run_dir, result = train_run(tmp_path, "--algo", "q", "--env", "maze:perfect-29x29",
                                "--episodes", "100000000", "--eval-every", "500",
                                "--hp", "max_seconds=0.5")  # fmt: skip
    assert result["episodes"] < 100000000 and not result["interrupted"]
    config = yaml.safe_load((run_dir / "config.yml").read_text())
    assert config["max_seconds"] == 0.5


@pytest.mark.parametrize(
    "args",
    [["--seed", "-1"], ["--hp", "alpha=abc"], ["--hp", "q_init=nan"], ["--hp", "q_init=.inf"],
     ["--hp", "epsilon=.nan"], ["--hp", "env_kwargs=abc"]],
)  # fmt: skip
def test_bad_values_are_one_error_line_and_write_nothing(tmp_path, args):
    run_dir = tmp_path / "run"
    proc = run_cli("train.py", "--algo", "q", "--env", "maze:regular-3x3", "--run-dir",
                   str(run_dir), *args)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in proc.stderr
    assert not run_dir.exists()


def test_run_dir_that_is_a_file_is_one_error_line(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    proc = run_cli("train.py", "--algo", "q", "--env", "maze:regular-3x3", "--run-dir", str(target))
    assert proc.returncode == 2 and proc.stderr.startswith("error: --run-dir")
    assert target.read_text() == "x"
