"""A run directory is data, never code (issue 15): a DQN or PPO `model.zip` whose SB3 `data`
JSON carries pickled payloads is never unpickled by `evaluate.py RUN --json` or `--export`; the
honest weights load and act exactly as SB3's own loader made them act; damaged files are refused
with exit code 2 and one `error:` line naming the file."""

from __future__ import annotations

import base64
import io
import json
import pathlib
import pickle
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

import swingmaze_controller as controller
from agents import safe_load
from agents.cli import evaluate, train
from agents.runs.training import load_run
from envs.evaluation import world_evaluator
from safeio.errors import InputError
from tests.conftest import run_cli, run_here

pytestmark = pytest.mark.hostile  # counted by benchmarks/hostile.py

RUNS = {
    "dqn": ["--algo", "dqn", "--env", "maze:regular-3x3", "--timesteps", "600"],
    "ppo": ["--algo", "ppo", "--env", "maze:regular-3x3", "--timesteps", "256",
            "--hp", "n_steps=64"],
}  # fmt: skip


class Payload:
    """Unpickling it creates `marker`: proof that someone unpickled the file."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


def serialized(marker: Path) -> dict:
    """A value as SB3 writes a cloudpickled one into `data`: base64 of the pickle."""
    return {":serialized:": base64.b64encode(pickle.dumps(Payload(marker))).decode()}


def rewrite_zip(path: Path, **changes) -> None:
    """Rewrite the zip at `path` with members replaced (bytes) or removed (None)."""
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    for name, content in changes.items():
        name = name.replace("__", ".")
        if content is None:
            members.pop(name, None)
        else:
            members[name] = content
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)
    path.write_bytes(buffer.getvalue())


def plant_payloads(path: Path, marker: Path) -> None:
    """SB3's `data` with a new serialized key and serialized payloads in place of real ones."""
    with zipfile.ZipFile(path) as archive:
        data = json.loads(archive.read("data"))
    data["innocent_looking_key"] = serialized(marker)
    for key in ("policy_class", "observation_space", "lr_schedule"):
        data[key] = serialized(marker)
    rewrite_zip(path, data=json.dumps(data).encode())


def policy_bytes(path: Path) -> bytes:
    with zipfile.ZipFile(path) as archive:
        return archive.read("policy.pth")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each algorithm trained once; the honest evaluation of its model.zip."""
    root = tmp_path_factory.mktemp("honest")
    made = {}
    for algo, args in RUNS.items():
        run_dir = root / algo
        assert train.main([*args, "--run-dir", str(run_dir)]) == 0
        _, env, learner = load_run(run_dir)
        metrics = world_evaluator(env)(learner.policy())
        made[algo] = (run_dir, json.loads(json.dumps(metrics)))
    return made


@pytest.fixture
def copy_run(runs, tmp_path):
    def copy(algo: str) -> Path:
        return Path(shutil.copytree(runs[algo][0], tmp_path / algo))

    return copy


def evaluate_here(capsys, *argv: str) -> subprocess.CompletedProcess:
    return run_here(evaluate.main, capsys, *argv)


def assert_one_error_line(proc, path: Path) -> None:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert str(path) in lines[0] and "Traceback" not in proc.stderr


def test_the_payload_is_live_for_sb3s_own_loader(copy_run, tmp_path):
    """The attack is real: SB3's loader runs it (so the tests below would catch a regression)."""
    from stable_baselines3 import DQN

    run_dir, marker = copy_run("dqn"), tmp_path / "pwned"
    plant_payloads(run_dir / "model.zip", marker)
    try:
        DQN.load(run_dir / "model.zip", device="cpu")
    except Exception:  # noqa: BLE001 - the payload's return value is no valid field
        pass
    assert marker.exists()


@pytest.mark.parametrize("algo", list(RUNS))
def test_the_loader_gives_sb3s_weights_and_actions(runs, algo):
    """Behaviour for good files is unchanged: the same tensors, bit for bit, and actions."""
    from agents.deep.sb3 import MODEL_FILE

    run_dir, _ = runs[algo]
    _, env, learner = load_run(run_dir)
    trusted = learner.sb3_class.load(run_dir / MODEL_FILE, device="cpu")  # our own honest file
    mine, sb3s = learner.model.policy.state_dict(), trusted.policy.state_dict()
    assert mine.keys() == sb3s.keys()
    for key in mine:
        assert torch.equal(mine[key], sb3s[key]), key
    ours = learner.policy()
    learner.model = trusted
    theirs = learner.policy()
    states = np.arange(env.observation_space.n)
    for obs in (states, *states):
        np.testing.assert_array_equal(ours(obs), theirs(obs))


@pytest.mark.parametrize("algo", list(RUNS))
def test_planted_payloads_never_run_on_json(runs, copy_run, tmp_path, capsys, algo):
    run_dir, marker = copy_run(algo), tmp_path / "pwned"
    plant_payloads(run_dir / "model.zip", marker)
    argv = (str(run_dir), "--json")  # a real process for DQN, this one for PPO
    proc = run_cli("evaluate.py", *argv) if algo == "dqn" else evaluate_here(capsys, *argv)
    assert not marker.exists()
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == runs[algo][1]  # the honest weights' evaluation


@pytest.mark.parametrize("algo", list(RUNS))
def test_planted_payloads_never_run_on_export(runs, copy_run, tmp_path, capsys, algo):
    run_dir, marker = copy_run(algo), tmp_path / "pwned"
    plant_payloads(run_dir / "model.zip", marker)
    export_dir = tmp_path / "export"
    argv = (str(run_dir), "--export", str(export_dir))  # a real process for PPO
    proc = run_cli("evaluate.py", *argv) if algo == "ppo" else evaluate_here(capsys, *argv)
    assert not marker.exists()
    assert proc.returncode == 0, proc.stderr
    _, env, honest = load_run(runs[algo][0])
    states = np.arange(env.observation_space.n)
    got = controller.load(export_dir).act(states.astype(np.float32))
    np.testing.assert_array_equal(np.asarray(got), np.asarray(honest.policy()(states)))


def test_best_model_payloads_never_run(copy_run, tmp_path, capsys):
    from agents.deep.sb3 import BEST_MODEL_FILE

    run_dir, marker = copy_run("ppo"), tmp_path / "pwned"
    honest = torch.load(io.BytesIO(policy_bytes(run_dir / BEST_MODEL_FILE)), weights_only=True)
    plant_payloads(run_dir / BEST_MODEL_FILE, marker)
    proc = evaluate_here(capsys, str(run_dir), "--json")  # reads model.zip beside it
    assert proc.returncode == 0, proc.stderr
    _, _, learner = load_run(run_dir)
    learner.load_best(run_dir)
    assert not marker.exists()
    loaded = learner.model.policy.state_dict()
    assert loaded.keys() == honest.keys()
    assert all(torch.equal(loaded[k], v) for k, v in honest.items())
    rewrite_zip(run_dir / BEST_MODEL_FILE, policy__pth=b"not torch")
    with pytest.raises(InputError, match=str(run_dir / BEST_MODEL_FILE)):
        learner.load_best(run_dir)


def pickled_objects(marker: Path) -> bytes:
    """torch.save of arbitrary objects (a payload among tensors): weights_only refuses it."""
    buffer = io.BytesIO()
    torch.save({"q_net.q_net.0.weight": Payload(marker)}, buffer)
    return buffer.getvalue()


def wrong_shapes(policy: bytes) -> bytes:
    state = torch.load(io.BytesIO(policy), weights_only=True)
    buffer = io.BytesIO()
    torch.save({k: torch.zeros(*v.shape, 2) for k, v in state.items()}, buffer)
    return buffer.getvalue()


@pytest.mark.parametrize(
    ("damage", "flag"),
    [("empty", "--json"), ("empty", "--export"), ("pickled_objects", "--json"),
     ("pickled_objects", "--export"), ("plain_pickle", "--json"), ("wrong_shapes", "--json")],
)  # fmt: skip
def test_bad_model_files_exit_2_with_one_line(copy_run, tmp_path, capsys, damage, flag):
    run_dir, marker = copy_run("dqn"), tmp_path / "pwned"
    model = run_dir / "model.zip"
    if damage == "empty":
        model.write_bytes(b"")
    elif damage == "pickled_objects":
        rewrite_zip(model, policy__pth=pickled_objects(marker))
    elif damage == "plain_pickle":  # protocol 4: torch warns about it, which must not show
        rewrite_zip(model, policy__pth=pickle.dumps(Payload(marker), protocol=4))
    else:
        rewrite_zip(model, policy__pth=wrong_shapes(policy_bytes(model)))
    extra = ["--export", str(tmp_path / "export")] if flag == "--export" else ["--json"]
    # Real processes where a stray warning would show (torch warns about plain pickles) and
    # for one case of each flag; the others in this one.
    here = damage in ("pickled_objects", "wrong_shapes")
    proc = (evaluate_here(capsys, str(run_dir), *extra) if here
            else run_cli("evaluate.py", str(run_dir), *extra))  # fmt: skip
    assert not marker.exists()
    assert_one_error_line(proc, model)
    assert proc.stdout == ""


def damaged(model: Path, damage: str, marker: Path, other: Path) -> None:
    """Damage `model` in place (`other`: a PPO model.zip, for a foreign network)."""
    policy = policy_bytes(model)
    if damage == "not_a_zip":
        model.write_text("algo: dqn\n")
    elif damage == "truncated":
        model.write_bytes(model.read_bytes()[: model.stat().st_size // 2])
    elif damage == "no_policy":
        rewrite_zip(model, policy__pth=None)
    elif damage == "no_data":
        rewrite_zip(model, data=None)
    elif damage == "data_not_json":
        rewrite_zip(model, data=b"\x80\x04 a pickle, not JSON")
    elif damage == "data_a_list":
        rewrite_zip(model, data=b"[1, 2]")
    elif damage == "policy_not_torch":
        rewrite_zip(model, policy__pth=b"\x00" * 64)
    elif damage == "policy_plain_pickle":
        rewrite_zip(model, policy__pth=pickle.dumps(Payload(marker)))
    elif damage == "policy_a_list":
        buffer = io.BytesIO()
        torch.save([torch.zeros(3)], buffer)
        rewrite_zip(model, policy__pth=buffer.getvalue())
    elif damage == "policy_missing_key":
        state = torch.load(io.BytesIO(policy), weights_only=True)
        state.pop(next(iter(state)))
        buffer = io.BytesIO()
        torch.save(state, buffer)
        rewrite_zip(model, policy__pth=buffer.getvalue())
    elif damage == "policy_wrong_dtype":
        state = torch.load(io.BytesIO(policy), weights_only=True)
        buffer = io.BytesIO()
        torch.save({k: v.double() for k, v in state.items()}, buffer)
        rewrite_zip(model, policy__pth=buffer.getvalue())
    elif damage == "policy_not_a_tensor":
        state = torch.load(io.BytesIO(policy), weights_only=True)
        buffer = io.BytesIO()
        torch.save({k: [1.0] for k in state}, buffer)
        rewrite_zip(model, policy__pth=buffer.getvalue())
    elif damage == "foreign_network":
        rewrite_zip(model, policy__pth=policy_bytes(other))
    elif damage == "duplicate_member":
        with zipfile.ZipFile(model, "a") as archive, pytest.warns(UserWarning):
            archive.writestr("policy.pth", policy)
    elif damage == "encrypted_flag":
        with zipfile.ZipFile(model) as archive:
            offset = archive.start_dir  # the first central directory entry (data): encrypted
        blob = bytearray(model.read_bytes())
        assert blob[offset : offset + 4] == b"PK\x01\x02"
        blob[offset + 8] |= 1
        model.write_bytes(bytes(blob))
    else:
        raise AssertionError(damage)


DAMAGES = ["not_a_zip", "truncated", "no_policy", "no_data", "data_not_json", "data_a_list",
           "policy_not_torch", "policy_plain_pickle", "policy_a_list", "policy_missing_key",
           "policy_wrong_dtype", "policy_not_a_tensor", "foreign_network", "duplicate_member",
           "encrypted_flag"]  # fmt: skip


@pytest.mark.parametrize("damage", DAMAGES)
def test_malformed_zips_are_input_errors(runs, copy_run, tmp_path, damage):
    run_dir, marker = copy_run("dqn"), tmp_path / "pwned"
    model = run_dir / "model.zip"
    damaged(model, damage, marker, runs["ppo"][0] / "model.zip")
    with pytest.raises(InputError, match=str(model)):
        load_run(run_dir)
    assert not marker.exists()


def test_sizes_are_capped(copy_run, monkeypatch):
    run_dir = copy_run("dqn")
    model = run_dir / "model.zip"
    load_run(run_dir)  # within the real caps
    size = model.stat().st_size
    monkeypatch.setattr(safe_load, "MAX_ZIP_BYTES", size - 1)
    with pytest.raises(InputError, match="bytes, more than"):
        load_run(run_dir)
    monkeypatch.setattr(safe_load, "MAX_ZIP_BYTES", size)
    monkeypatch.setattr(safe_load, "MAX_MEMBER_BYTES", len(policy_bytes(model)) - 1)
    with pytest.raises(InputError, match="member .* at most"):
        load_run(run_dir)
    monkeypatch.setattr(safe_load, "MAX_MEMBER_BYTES", 2**20)
    monkeypatch.setattr(safe_load, "MAX_MEMBERS", 3)
    with pytest.raises(InputError, match="members, more than"):
        load_run(run_dir)


def test_a_model_that_is_not_a_regular_file_is_refused(copy_run):
    run_dir = copy_run("dqn")
    (run_dir / "model.zip").unlink()
    (run_dir / "model.zip").mkdir()
    with pytest.raises(InputError, match="model.zip: a directory, not a regular file"):
        load_run(run_dir)
    with pytest.raises(InputError, match="not a regular file"):
        safe_load.read_capped(Path("/dev/null"))
