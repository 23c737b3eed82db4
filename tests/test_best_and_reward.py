"""Every run keeps its best evaluated policy beside the final one, and evaluation reports
returns in the world's own reward whatever shaping training used."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

import envs
from agents.cli import evaluate, train
from agents.runs.training import load_run

BEST_FILE = {"q": "best_qtable.npz", "vi": "best_qtable.npz", "es": "best_genome.npz",
             "dqn": "best_model.zip", "ppo": "best_model.zip"}  # fmt: skip
BUDGET = {"q": ["--episodes", "20"], "vi": [], "es": ["--timesteps", "20000"],
          "dqn": ["--timesteps", "3000"], "ppo": ["--timesteps", "3000"]}  # fmt: skip


def train_run(tmp_path: Path, algo: str, spec: str, *extra: str) -> Path:
    out = tmp_path / f"{algo}-run"
    assert train.main(["--algo", algo, "--env", spec, "--run-dir", str(out), *BUDGET[algo],
                       *extra]) == 0  # fmt: skip
    return out


def world_return(spec: str, policy, start) -> tuple[float, int]:
    """The undiscounted return of following `policy` from `start` in the world built with no
    options (its default reward), stepping the env itself; and the number of steps."""
    env = envs.make(spec)
    s, _ = env.reset(seed=0, options={"start": start})
    total, steps = 0.0, 0
    for _ in range(env.unwrapped.max_episode_steps):
        action = int(np.asarray(policy(np.array([s]))).reshape(-1)[0])
        s, r, terminated, truncated, _ = env.step(action)
        total, steps = total + r, steps + 1
        if terminated or truncated:
            break
    return total, steps


@pytest.mark.parametrize("algo", ["q", "vi", "es", "dqn"])
def test_the_best_policy_is_kept_and_scored(tmp_path, capsys, algo):
    cadence = [] if algo == "vi" else ["--eval-every", "200"]  # (a planner takes none)
    run = train_run(tmp_path, algo, "maze:regular-5x5", *cadence)
    assert (run / BEST_FILE[algo]).is_file()
    result = json.loads((run / "eval.json").read_text())
    best = result["best"]
    assert best["timesteps"] <= result["timesteps"] and best["episodes"] <= result["episodes"]
    # The best is the best of the evaluations, the final one among them.
    assert best["optimality_ratio"] >= result["optimality_ratio"]
    capsys.readouterr()
    assert evaluate.main([str(run), "--best", "--json"]) == 0
    scored = json.loads(capsys.readouterr().out)
    assert scored == {k: v for k, v in best.items() if k not in ("timesteps", "episodes")}
    assert evaluate.main([str(run), "--json"]) == 0
    final = json.loads(capsys.readouterr().out)
    assert final["optimality_ratio"] == result["optimality_ratio"]
    export = tmp_path / "export"
    assert evaluate.main([str(run), "--best", "--export", str(export)]) == 0
    assert (export / "policy.json").is_file()


def test_the_best_is_the_best_of_the_logged_evaluations(tmp_path):
    # SARSA with e = 0.1 held constant (the first wave's default) on a loop maze: its greedy
    # policy flips between evaluations; the kept best is the highest point of the curve.
    run = tmp_path / "sarsa"
    args = ["--algo", "sarsa", "--env", "maze:random-15x15", "--preset", "first-wave",
            "--seed", "3", "--eval-every", "300", "--run-dir", str(run)]  # fmt: skip
    assert train.main(args) == 0
    result = json.loads((run / "eval.json").read_text())
    curve = [float(row["eval/optimality_ratio"]) for row in
             csv.DictReader((run / "progress.csv").open())]  # fmt: skip
    assert result["best"]["optimality_ratio"] == max(curve)


def test_a_best_file_is_refused_when_missing(tmp_path):
    run = train_run(tmp_path, "q", "maze:regular-3x3")
    (run / "best_qtable.npz").unlink()
    done = run_cli("evaluate.py", str(run), "--best", "--json")
    assert done.returncode == 2
    assert done.stderr.strip().startswith("error:") and len(done.stderr.splitlines()) == 1


@pytest.mark.parametrize("algo", ["q", "dqn", "ppo"])
def test_eval_reward_is_the_worlds_whatever_training_used(tmp_path, algo):
    """DQN and PPO train on the study's -1 per step (their presets), q on the world's reward;
    eval/mean_reward and mean_return are the world's default reward for all three."""
    spec = "maze:regular-3x3"
    run = train_run(tmp_path, algo, spec)
    config, env, learner = load_run(run)
    if algo != "q":
        assert config["env_kwargs"]["step_reward"] == -1  # trained on the shaped reward
    start = env.unwrapped.starts[0]
    expected, steps = world_return(spec, learner.policy(), start)
    result = json.loads((run / "eval.json").read_text())
    assert result["mean_steps"] == steps
    assert result["mean_return"] == pytest.approx(expected, abs=1e-12)
    rows = list(csv.DictReader((run / "progress.csv").open()))
    last = float(rows[-1]["eval/mean_reward"])
    assert last == pytest.approx(expected, abs=1e-9)
    # The world's scale: +1 at the goal, -0.1 / 9 per other step; never the -1 per step.
    assert -0.1 / 9 * env.unwrapped.max_episode_steps - 1e-9 <= last <= 1.0
