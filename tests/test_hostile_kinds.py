"""Issue 38: the kinds of hostile input that still ended in a traceback, a hang or an unbounded
allocation, one test each: a run file of the wrong type on disk (a directory, a FIFO), checkpoint
values in range for JSON but not for the run, `--export` under a regular file, `--compare --plot`
over a progress log with no rows, an exported table whose greedy actions disagree with its
Q-table. Each asserts exit code 2, one `error:` line naming the file and the field, no traceback,
within a generous time bound (a hang guard, not a timing)."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

import envs
import swingmaze_controller as controller
from agents.cli import evaluate, train
from agents.runs.training import build_learner
from safeio.errors import InputError
from tests.conftest import HANG_CEILING_S, ROOT
from tests.fuzzing import limits

pytestmark = pytest.mark.hostile

RUNS = {
    "q": ["--algo", "q", "--env", "maze:regular-3x3", "--episodes", "50"],
    "dqn": ["--algo", "dqn", "--env", "maze:regular-3x3", "--timesteps", "300",
            "--hp", "learning_starts=100", "n_envs=1"],
    "es": ["--algo", "es", "--env", "maze:regular-3x3", "--episodes", "20"],
}  # fmt: skip
MORE = {"q": ["--episodes", "60"], "dqn": ["--timesteps", "400"], "es": ["--episodes", "40"]}
BOUND_S = 60  # a hang guard for one CLI call (x HANG_SCALE; on an idle machine: seconds)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("kinds")
    with contextlib.redirect_stdout(io.StringIO()):
        for name, args in RUNS.items():
            assert train.main([*args, "--run-dir", str(root / name)]) == 0
    return root


@pytest.fixture
def copy(runs, tmp_path):
    def make(name: str) -> Path:
        return Path(shutil.copytree(runs / name, tmp_path / name))

    return make


def refused(capfd, main, *argv: str, names: tuple[str, ...]) -> str:
    """Run a CLI in this process: exit 2, one `error:` line holding every one of `names`."""
    from agents.cli.common import run_main

    capfd.readouterr()
    with limits(BOUND_S, megabytes=None):
        try:
            code = run_main(main, list(argv))
        except SystemExit as exc:
            code = exc.code
    _, err = capfd.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, err[-3000:]
    assert len(lines) == 1 and lines[0].startswith("error: "), err[-3000:]
    assert "Traceback" not in err
    for name in names:
        assert name in lines[0], (name, lines[0])
    return lines[0]


# --- a run file of the wrong kind ---------------------------------------------------------------
KIND_CASES = [  # (run, file, command)
    ("q", "qtable.npz", "evaluate"),
    ("q", "qtable.npz", "resume"),
    ("q", "best_qtable.npz", "best"),
    ("q", "progress.csv", "compare"),
    ("q", "progress.csv", "resume"),
    ("q", "eval.json", "compare"),
    ("q", "config.yml", "evaluate"),
    ("dqn", "model.zip", "resume"),
    ("es", "genome.npz", "resume"),
]


def command(run: str, run_dir: Path, kind: str):
    if kind == "resume":
        return train.main, ["--resume", str(run_dir), *MORE[run]]
    if kind == "compare":
        return evaluate.main, ["--compare", str(run_dir)]
    return evaluate.main, [str(run_dir), *(["--best"] if kind == "best" else [])]


@pytest.mark.parametrize("what", ["directory", "fifo"])
@pytest.mark.parametrize(("run", "name", "kind"), KIND_CASES)
def test_a_run_file_of_the_wrong_kind_is_refused(copy, capfd, run, name, kind, what):
    run_dir = copy(run)
    path = run_dir / name
    path.unlink()
    path.mkdir() if what == "directory" else os.mkfifo(path)  # a FIFO would block an open()
    main, argv = command(run, run_dir, kind)
    line = refused(capfd, main, *argv, names=(str(path),))
    assert ("a directory" if what == "directory" else "a FIFO") in line
    assert "not a regular file" in line


# --- checkpoint values no run could have written ------------------------------------------------
def edit_checkpoint(run_dir: Path, change) -> Path:
    """Apply `change(state)` to the checkpoint's JSON state, in whichever file carries it."""
    for name in ("qtable.npz", "genome.npz"):
        path = run_dir / name
        if path.exists():
            arrays = dict(np.load(path))
            state = json.loads(arrays["checkpoint"].tobytes())
            change(state)
            arrays["checkpoint"] = np.frombuffer(json.dumps(state).encode(), np.uint8)
            np.savez(path, **arrays)
            return path
    path = run_dir / "model.zip"
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
    state = json.loads(members["swingmaze_checkpoint.json"])
    change(state)
    members["swingmaze_checkpoint.json"] = json.dumps(state).encode()
    with zipfile.ZipFile(path, "w") as archive:
        for n, content in members.items():
            archive.writestr(n, content)
    return path


def setter(section: str, key: str, value, index: int | None = None):
    def change(state):
        if index is None:
            state[section][key] = value
        else:
            state[section][key][index] = value

    return change


VALUE_CASES = {  # id: (run, change, field)
    "episode-1e30": ("q", setter("learner", "episode", 10**30), "episode"),  # was a hang
    "episode-negative": ("q", setter("learner", "episode", -5), "episode"),
    "episode-past-monitor": ("q", setter("learner", "episode", 51), "episode"),
    "episodes-past-steps": ("q", setter("monitor", "episodes", 10**15), "episodes"),
    "length-infinite": ("q", setter("monitor", "lengths", float("inf"), 0), "lengths"),
    "length-zero": ("q", setter("monitor", "lengths", 0, 0), "lengths"),
    "return-nan": ("q", setter("monitor", "returns", float("nan"), 0), "returns"),
    "window-too-long": ("q", setter("monitor", "returns", [0.0] * 1000), "returns"),
    "best-nan": ("q", setter("monitor", "best_score", [float("nan"), 0.0]), "best_score"),
    "sb3-steps-1e30": ("dqn", setter("learner", "num_timesteps", 10**30), "num_timesteps"),
    "sb3-steps-negative": ("dqn", setter("learner", "num_timesteps", -7), "num_timesteps"),
    "es-steps-1e30": ("es", setter("learner", "env_steps", 10**30), "env_steps"),
    "es-fitness-inf": ("es", setter("learner", "mean_fitness", float("inf")), "mean_fitness"),
}


@pytest.mark.parametrize("case", list(VALUE_CASES))
def test_checkpoint_values_the_run_could_not_have_written(copy, capfd, case):
    run, change, field = VALUE_CASES[case]
    run_dir = copy(run)
    path = edit_checkpoint(run_dir, change)
    refused(capfd, train.main, "--resume", str(run_dir), *MORE[run], names=(str(path), field))


def test_the_unedited_checkpoints_resume(copy, capfd):
    """The cases above differ from a run that resumes in the edited value only."""
    for run in RUNS:
        run_dir = copy(run)
        edit_checkpoint(run_dir, lambda state: None)
        with contextlib.redirect_stdout(io.StringIO()):
            assert train.main(["--resume", str(run_dir), *MORE[run]]) == 0


# --- outputs and curves ---------------------------------------------------------------------
def test_export_under_a_regular_file_is_refused(copy, capfd):
    run_dir = copy("q")
    (run_dir / "afile").write_text("")
    target = run_dir / "afile" / "sub"
    refused(capfd, evaluate.main, str(run_dir), "--export", str(target),
            names=(str(target), str(run_dir / "afile")))  # fmt: skip
    assert not target.exists()


def test_compare_plot_over_a_log_with_a_header_and_no_rows(copy, capfd, tmp_path):
    run_dir = copy("q")
    log = run_dir / "progress.csv"
    log.write_text(log.read_text().splitlines()[0] + "\n")
    png = tmp_path / "curves.png"
    refused(capfd, evaluate.main, "--compare", str(run_dir), "--plot", str(png),
            names=(str(log), "time/total_timesteps"))  # fmt: skip
    assert not png.exists()
    with contextlib.redirect_stdout(io.StringIO()):  # the table alone needs no rows
        assert evaluate.main(["--compare", str(run_dir)]) == 0


# --- the controller -------------------------------------------------------------------------
def test_controller_refuses_greedy_actions_that_disagree_with_the_table(copy, tmp_path):
    run_dir = copy("q")
    out = tmp_path / "export"
    with contextlib.redirect_stdout(io.StringIO()):
        assert evaluate.main([str(run_dir), "--export", str(out)]) == 0
    policy = out / "policy.json"
    meta = json.loads(policy.read_text())
    controller.load(out)  # as exported: accepted
    m = len(meta["actions"])

    def load_with(row: list[float], action: int):
        meta["q_table"][0], meta["greedy_action"][0] = row, action
        policy.write_text(json.dumps(meta))
        return controller.load(out)

    assert load_with([0.0] * (m - 1) + [1.0], m - 1).act(0) == m - 1  # its best: accepted
    load_with([0.5] * m, 0)  # a tie: any best action may be the greedy one
    with pytest.raises(controller.ControllerError, match=r"greedy_action\[0\] disagrees") as info:
        load_with([0.0] * (m - 1) + [1.0], 0)  # whole, in range, but not the best
    assert str(policy) in str(info.value) and "q_table[0]" in str(info.value)


# --- memory caps, decided before allocation -----------------------------------------------
def sb3_learner(algo: str, **hp):
    return build_learner(algo, hp, 0, envs.make("maze:regular-3x3"))


N = 7  # maze:regular-3x3's free cells: the one-hot state's width (checked below)


def hand_count_mlp(sizes: list[int]) -> int:
    """Weights and biases of a chain of Linear layers of these widths."""
    return sum(a * b + b for a, b in zip(sizes, sizes[1:], strict=False))


@pytest.mark.parametrize(
    ("algo", "hp", "setting", "mib"),
    [
        # one-hot of N cells -> 2048 -> 2048 -> 4 Q-values; 5 copies of 4-byte parameters
        ("dqn", {"policy_kwargs": {"net_arch": [2048, 2048]}}, "policy_kwargs.net_arch",
         hand_count_mlp([N, 2048, 2048, 4]) * 4 * 5),
        # policy N -> 8192 -> 4 and value N -> 8192 -> 1; 4 copies
        ("ppo", {"policy_kwargs": {"net_arch": [8192]}}, "policy_kwargs.net_arch",
         (hand_count_mlp([N, 8192, 4]) + hand_count_mlp([N, 8192, 1])) * 4 * 4),
        # a state index (int64) twice, an int64 action, three float32: 36 bytes a transition
        ("dqn", {"buffer_size": 100_000}, "buffer_size", 100_000 * 36),
        # 4 x (observation + action) + 24 bytes a step, float32
        ("ppo", {"n_steps": 32_768, "n_envs": 4}, "n_steps", 32_768 * 4 * 32),
    ],
)  # fmt: skip
def test_memory_caps_refuse_with_the_number_needed(algo, hp, setting, mib):
    assert envs.make("maze:regular-3x3").observation_space.n == N
    need = -(-mib // 2**20)  # MiB, rounded up
    with pytest.raises(InputError, match=rf"--hp {setting}: .* needs {need:,} MiB, over the 1 MiB"):
        sb3_learner(algo, **hp, max_memory_mb=1)
    sb3_learner(algo, **hp, max_memory_mb=need)  # raised to what it needs: built


def test_a_q_table_over_its_cap_is_refused(capfd, tmp_path):
    # an open 300 x 300 maze: 90,000 cells x 4 actions x 8 bytes = 2,880,000 bytes: 3 MiB
    maze = tmp_path / "open.csv"
    maze.write_text("0" * 300 + "\n" + ("0" * 300 + "\n") * 299)
    refused(capfd, train.main, "--algo", "q", "--env", f"maze:{maze}", "--episodes", "1",
            "--hp", "max_memory_mb=2", "--run-dir", str(tmp_path / "run"),
            names=("90,000 states x 4 actions needs 3 MiB", "2 MiB"))  # fmt: skip
    assert not (tmp_path / "run").exists()


def test_an_edited_network_size_is_refused_before_allocation(copy, tmp_path):
    """The reproduced case: 4 x 16384 units in an edited config.yml were refused only when the
    weights failed to load, after a 6.7 GB peak. A fresh interpreter (its peak is its own)
    measures the refusal's peak resident memory: under 2 GB, and no traceback."""
    run_dir = copy("dqn")
    config = yaml.safe_load((run_dir / "config.yml").read_text())
    config["hyperparams"]["policy_kwargs"] = {"net_arch": [16384] * 4}
    (run_dir / "config.yml").write_text(yaml.safe_dump(config))
    probe = (
        "import resource, subprocess, sys\n"
        "p = subprocess.run([sys.executable, 'evaluate.py', sys.argv[1]], capture_output=True,"
        " text=True)\n"
        "print(p.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)\n"
        "sys.stderr.write(p.stderr)\n"
    )
    proc = subprocess.run([sys.executable, "-c", probe, str(run_dir)], cwd=ROOT,
                          capture_output=True, text=True, timeout=HANG_CEILING_S)  # fmt: skip
    code, peak_kib = map(int, proc.stdout.split())
    lines = proc.stderr.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert "policy_kwargs.net_arch" in lines[0] and "MiB" in lines[0]
    assert peak_kib < 2 * 2**20, peak_kib


def test_readers_of_sweep_records_and_yaml_never_open_a_fifo(tmp_path):
    """A FIFO would block `read_text` forever: a trial record is skipped, YAML refused."""
    from agents.sweeps.sweep import read_trial
    from safeio.reading import read_yaml

    trial = tmp_path / "trial-1"
    trial.mkdir()
    (trial / "params.json").write_text('{"alpha": 0.5}')
    (trial / "result.json").write_text('{"complete": true, "objective": 3}\n')
    assert read_trial(trial).objective == 3  # the honest record is read
    for name in ("params.json", "result.json"):
        (trial / name).rename(trial / f"{name}.kept")
        os.mkfifo(trial / name)
        with limits(BOUND_S, megabytes=None):
            assert read_trial(trial) is None
        (trial / name).unlink()
        (trial / f"{name}.kept").rename(trial / name)
    os.mkfifo(tmp_path / "config.yml")
    with limits(BOUND_S, megabytes=None), pytest.raises(InputError, match="a FIFO"):
        read_yaml(tmp_path / "config.yml", 2**20)
