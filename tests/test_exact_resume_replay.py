"""Issue 38 beyond FiniteVecEnv: DQN and PPO on DummyVecEnv (the swing with Box and phase
observations, `mazes:` with a curriculum, a maze with `--hp vec_env=dummy` and a count bonus)
resume bit for bit after a real SIGKILL, as tests/test_exact_resume.py checks on FiniteVecEnv:
each world copy replays its episode in progress (agents/deep/sb3_replay.py). And the replay state is
data: a corrupt one is refused with one line naming the field."""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from agents.cli import train
from agents.deep.sb3_resume import RESUME_MEMBER
from tests.test_exact_resume import edit, evaluation, killed_after, quietly, rows, weights
from tests.test_hostile_kinds import refused

SWING = ["env.eval_seconds=2", "env.episode_seconds=4"]  # episodes of 40 decisions
RUNS = {  # tiny budgets; 2 or 3 copies, several steps a rollout
    "dqn-swing-box": ["--algo", "dqn", "--env", "swing:rotational", "--timesteps", "300",
                      "--eval-every", "60", "--hp", "n_envs=2", "learning_starts=50",
                      "train_freq=4", "env.random_start=true", *SWING],
    "ppo-swing-phase": ["--algo", "ppo", "--env", "swing:parametric", "--timesteps", "300",
                        "--eval-every", "60", "--hp", "n_envs=2", "n_steps=16", "batch_size=16",
                        "env.observation=phase", *SWING],
    "ppo-mazes": ["--algo", "ppo", "--env", "mazes:perfect-7x7", "--timesteps", "400",
                  "--eval-every", "80", "--hp", "n_envs=3", "n_steps=20", "batch_size=20",
                  "env.min_train_size=5", "env.max_train_size=7", "env.final_min_train_size=7",
                  "env.curriculum_episodes=10", "env.test_seeds=4"],
    "dqn-maze-dummy": ["--algo", "dqn", "--env", "maze:regular-5x5", "--timesteps", "900",
                       "--eval-every", "150", "--hp", "vec_env=dummy", "n_envs=3",
                       "train_freq=4", "count_bonus=0.1", "learning_starts=200"],
}  # fmt: skip
# after which checkpoint each killed run dies; on the swing the 6th is at the budget's last step,
# mid-rollout: the resumed run must end that rollout and its update, as SB3 does
KILLS = {"dqn-swing-box": (1, 3, 6), "ppo-swing-phase": (1, 3, 6), "ppo-mazes": (1, 3),
         "dqn-maze-dummy": (1, 3)}  # fmt: skip


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    root = tmp_path_factory.mktemp("whole")
    for name, argv in RUNS.items():
        assert quietly([*argv, "--run-dir", str(root / name)]) == 0
    return root


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    root = tmp_path_factory.mktemp("killed")
    made = {}
    for name, argv in RUNS.items():
        for k in KILLS[name]:
            made[name, k] = root / f"{name}-{k}"
            killed_after(k, [*argv, "--run-dir", str(made[name, k])])
    return made


@pytest.mark.parametrize(("name", "k"), [(n, k) for n in RUNS for k in KILLS[n]])
def test_a_killed_run_replays_to_the_uninterrupted_runs_end(whole, killed, tmp_path, name, k):
    run_dir = Path(shutil.copytree(killed[name, k], tmp_path / "run"))
    with zipfile.ZipFile(run_dir / "model.zip") as archive:
        assert RESUME_MEMBER in archive.namelist()
    assert rows(run_dir) != rows(whole / name)  # it had not finished
    assert quietly(["--resume", str(run_dir)]) == 0
    assert weights(run_dir) == weights(whole / name)
    assert rows(run_dir) == rows(whole / name)
    assert evaluation(run_dir) == evaluation(whole / name)


def replay_put(key, index, value):
    def change(state):
        state["replay"][key][index] = value

    return change


def replay_all(key, value):
    def change(state):
        state["replay"][key] = [value] * len(state["replay"][key])

    return change


def last_action_changed(arrays):
    actions = arrays["env.actions"]
    assert len(actions) > 0  # the case needs an episode in progress
    actions[-1] = 1 - actions[-1]


HOSTILE = {  # id: (run, json change, array change, what the error names)
    "actions-outside": ("dqn-swing-box", None, lambda a: a["env.actions"].fill(5), "env.actions"),
    "counts-past-steps": ("dqn-swing-box", None,
                          lambda a: a["env.action_counts"].fill(10**6), "env.action_counts"),
    "actions-short": ("dqn-swing-box", None,
                      lambda a: a.__setitem__("env.actions", a["env.actions"][:-1]),
                      "env.actions"),
    "replay-elsewhere": ("dqn-swing-box", None, last_action_changed, "last_obs"),
    "reset-rng-corrupt": ("dqn-swing-box", replay_all("reset_rngs", {"bit_generator": "x"}),
                          None, "generator"),
    "reset-rng-missing": ("dqn-swing-box", replay_all("reset_rngs", None), None, "reset_rngs"),
    "reset-seed-added": ("dqn-swing-box", replay_all("reset_seeds", 7), None, "reset_rngs"),
    "reset-seed-negative": ("dqn-swing-box", replay_put("reset_seeds", 1, -4), None,
                            "reset_seeds"),
    "world-rng-elsewhere": ("dqn-swing-box",
                            lambda d: d["world_rngs"].reverse(), None, "world_rngs"),
    "draws-on-the-swing": ("dqn-swing-box", replay_put("reset_draws", 0, 3), None,
                           "reset_draws"),
    "draws-past-steps": ("ppo-mazes", replay_put("reset_draws", 0, 10**9), None, "reset_draws"),
    "monitor-steps-short": ("ppo-mazes", lambda d: d["replay"]["monitor_steps"].pop(), None,
                            "monitor_steps"),
    "bonus-counts-negative": ("dqn-maze-dummy", None, lambda a: a["env.counts"].fill(-1),
                              "env.counts"),
}  # fmt: skip


@pytest.mark.parametrize("case", list(HOSTILE))
def test_a_corrupt_replay_state_is_refused(killed, tmp_path, capfd, case):
    name, json_change, array_change, field = HOSTILE[case]
    run_dir = Path(shutil.copytree(killed[name, KILLS[name][1]], tmp_path / "run"))
    path = edit(run_dir, json_change, array_change)
    refused(capfd, train.main, "--resume", str(run_dir), names=(str(path), field))


def test_the_killed_runs_replay_episodes_in_progress(killed):
    """At the 3rd checkpoint some copy is mid-episode, and on the swing every copy has reset from
    its generator since the seeded first reset, and the 6th checkpoint is exact at the budget
    (else the replay would test less)."""
    for name in RUNS:
        with zipfile.ZipFile(killed[name, KILLS[name][1]] / "model.zip") as archive:
            with np.load(io.BytesIO(archive.read(RESUME_MEMBER))) as data:
                assert data["env.action_counts"].max() > 0, name
            state = json.loads(archive.read("swingmaze_checkpoint.json"))
        if name.endswith(("box", "phase")):
            assert state["learner"]["exact"]["replay"]["reset_seeds"] == [None, None], name
            with zipfile.ZipFile(killed[name, 6] / "model.zip") as archive:
                last = json.loads(archive.read("swingmaze_checkpoint.json"))
            assert last["monitor"]["timesteps"] == 300 and "exact" in last["learner"], name
