"""Evolutionary neural networks (`--algo es`): the GA improves fitness, runs are reproducible
whatever the number of workers, it solves a small maze through train.py, evaluate.py scores its
runs, the torch module acts as the numpy policy, and bad input is one error line."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch

import envs
from agents.base import Budget
from agents.cli import train
from agents.evolution.es import Evolution, rollout_seeds
from agents.evolution.genome import GENOME_FILE, read_genome
from agents.monitor import TrainingMonitor
from safeio.errors import InputError
from tests.conftest import ROOT, run_cli

TINY_SWING = ["--hp", "population=6", "--hp", "rollout_steps=40", "--hp", "elite=1",
              "--hp", "parents=3"]  # fmt: skip


class NullLogger:
    def record(self, key, value):
        pass

    def dump(self, step=0):
        pass

    def close(self):
        pass


def evolve(run_dir: Path, env, hp: dict, generations: int) -> list[float]:
    """Run `generations` generations; the best fitness of each."""
    learner = Evolution(env, hp, 0)
    best: list[float] = []
    original = learner._select

    def select(fitness):
        original(fitness)
        best.append(learner.best_fitness)

    learner._select = select
    args = learner.args
    per_generation = args.population * args.rollouts * args.rollout_steps
    budget = Budget(timesteps=generations * per_generation)
    monitor = TrainingMonitor(run_dir, learner, lambda policy: {}, budget, 10**12,
                              logger=NullLogger())  # fmt: skip
    learner.learn(budget, monitor)
    return best


def read_progress(run_dir: Path) -> list[dict]:
    with (run_dir / "progress.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_fitness_improves_on_the_swing(tmp_path):
    # Without the start's random offset every rollout of a genome is the same, so the elite's
    # fitness carries over exactly and the best fitness can only rise.
    env = envs.make("swing:combined", initial_noise_deg=0.0)
    hp = {"population": 16, "rollout_steps": 100, "sigma": 0.3}
    best = evolve(tmp_path, env, hp, generations=6)
    assert len(best) == 6
    assert all(b >= a for a, b in zip(best, best[1:], strict=False))
    assert best[-1] > best[0]


def test_same_seed_same_genome_whatever_the_workers(tmp_path):
    genomes, fitness = {}, {}
    for name, workers, seed in (("w1", 1, 0), ("w1-again", 1, 0), ("w2", 2, 0), ("s1", 1, 1)):
        run_dir = tmp_path / name
        args = ["--algo", "es", "--env", "swing:parametric", "--timesteps", "700",
                "--seed", str(seed), "--run-dir", str(run_dir), *TINY_SWING,
                "--hp", f"workers={workers}"]  # fmt: skip
        assert train.main(args) == 0
        _, genomes[name], _ = read_genome(run_dir / GENOME_FILE)
        fitness[name] = [r["evolution/best_fitness"] for r in read_progress(run_dir)]
    assert len(fitness["w1"]) == 3  # 700 steps: three generations of 6 x 40
    assert genomes["w1"].tobytes() == genomes["w1-again"].tobytes()
    assert genomes["w1"].tobytes() == genomes["w2"].tobytes()
    assert fitness["w1"] == fitness["w2"]
    assert genomes["s1"].tobytes() != genomes["w1"].tobytes()


def test_rollout_seeds_depend_on_seed_and_generation():
    assert rollout_seeds(0, 3, 4) == rollout_seeds(0, 3, 4)
    assert rollout_seeds(0, 3, 4) != rollout_seeds(0, 4, 4)
    assert rollout_seeds(0, 3, 4) != rollout_seeds(1, 3, 4)
    assert len(set(rollout_seeds(0, 0, 8))) == 8


def test_stats_are_logged_every_generation(tmp_path):
    run_dir = tmp_path / "run"
    args = ["--algo", "es", "--env", "swing:parametric", "--timesteps", "900",
            "--eval-every", "100000", "--run-dir", str(run_dir), *TINY_SWING]  # fmt: skip
    assert train.main(args) == 0
    rows = read_progress(run_dir)
    generations = [float(r["evolution/generation"]) for r in rows if r["evolution/generation"]]
    assert generations == [1.0, 2.0, 3.0, 4.0]
    for row in rows:
        assert row["evolution/sigma"] and row["evolution/mean_fitness"]
        assert float(row["evolution/best_fitness"]) >= float(row["evolution/mean_fitness"])
    assert [int(r["time/total_timesteps"]) for r in rows] == [240, 480, 720, 960]


def test_solves_a_small_maze_and_evaluate_scores_the_run(tmp_path):
    run_dir = tmp_path / "maze"
    args = ["--algo", "es", "--env", "maze:regular-3x3", "--run-dir", str(run_dir)]
    assert train.main(args) == 0
    result = json.loads((run_dir / "eval.json").read_text())
    assert result["optimality_ratio"] == 1.0
    assert result["timesteps"] < 5_000_000  # stop_at_optimal ended it early
    scored = run_cli("evaluate.py", str(run_dir), "--json")
    assert scored.returncode == 0, scored.stderr
    assert json.loads(scored.stdout)["optimality_ratio"] == 1.0
    arch, genome, _ = read_genome(run_dir / GENOME_FILE)
    assert arch.sizes == (7, 4) and genome.size == 28  # one-hot first layer: no bias


def test_evaluate_scores_a_swing_run(tmp_path):
    run_dir = tmp_path / "swing"
    args = ["--algo", "es", "--env", "swing:parametric", "--timesteps", "200",
            "--run-dir", str(run_dir), *TINY_SWING]  # fmt: skip
    assert train.main(args) == 0
    scored = run_cli("evaluate.py", str(run_dir), "--json")
    assert scored.returncode == 0, scored.stderr
    metrics = json.loads(scored.stdout)
    expected = json.loads((run_dir / "eval.json").read_text())
    assert metrics["amplitude_deg"] == expected["amplitude_deg"]
    assert metrics["reference_amplitude_deg"] > 0


@pytest.mark.parametrize("damage", ["garbage", "missing", "other-network", "nan"])
def test_corrupt_genome_is_one_error_line(tmp_path, damage):
    run_dir = tmp_path / "run"
    args = ["--algo", "es", "--env", "maze:regular-3x3", "--timesteps", "100",
            "--run-dir", str(run_dir)]  # fmt: skip
    assert train.main(args) == 0
    path = run_dir / GENOME_FILE
    if damage == "garbage":
        path.write_bytes(b"not a zip")
    elif damage == "missing":
        path.unlink()
    else:
        with np.load(path) as data:
            arrays = dict(data)
        if damage == "other-network":
            arrays["sizes"] = np.array([7, 3, 4])
            arrays["genome"] = np.zeros(3 * 7 + 4 * 3 + 4)
        else:
            arrays["genome"] = np.full_like(arrays["genome"], np.nan)
        np.savez(path, **arrays)
    if damage == "other-network":
        with pytest.raises(InputError, match=r"network \[7, 3, 4\].*this run's is \[7, 4\]"):
            Evolution(envs.make("maze:regular-3x3"), {"hidden": []}, 0).load(run_dir)
        return
    proc = run_cli("evaluate.py", str(run_dir), "--json")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(path) in lines[0], lines
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("spec", ["swing:combined", "swing:parametric", "maze:regular-5x5"])
def test_torch_policy_acts_as_the_numpy_policy(spec):
    env = envs.make(spec)
    hp = {"hidden": [16, 8], "obs_scale": [2.0, 0.8]} if spec.startswith("swing") else {}
    if spec == "swing:parametric":
        hp["activation"] = "tanh"
    elif spec.startswith("maze"):
        hp["hidden"] = [5]
    learner = Evolution(env, hp, 3)
    rng = np.random.default_rng(0)
    if spec.startswith("swing"):
        low, high = env.observation_space.low, env.observation_space.high
        obs = rng.uniform(np.maximum(low, -3.0), np.minimum(high, 3.0), (20000, low.size))
        obs = obs.astype(np.float32)
        k, single = 7, obs[7]
    else:
        obs = np.arange(env.observation_space.n)
        k, single = 3, 3
    for genome in learner.genomes:  # the first that is not a constant policy
        learner.best = genome * 4.0  # large weights: saturated units, many switches
        if len(set(learner.policy()(obs).tolist())) > 1:
            break
    module = learner.torch_policy()
    policy = learner.policy()
    expected = policy(obs)
    with torch.no_grad():
        column = obs.reshape(len(obs), -1).astype(np.float32)
        actions = module(torch.from_numpy(column))
    assert actions.dtype == torch.int64
    np.testing.assert_array_equal(actions.numpy(), expected)
    assert len(set(expected.tolist())) > 1  # not a constant policy
    assert np.ndim(policy(single)) == 0 and policy(single) == expected[k]


BAD_HP = {
    "unknown": (["populaton=3"], "--hp populaton"),
    "population": (["population=1"], "population=1"),
    "elite": (["elite=40"], "elite=40"),
    "sigma": (["sigma=-1"], "sigma=-1"),
    "schedule": (["sigma_schedule=cosine"], "sigma_schedule=cosine"),
    "crossover": (["crossover=2"], "crossover=2"),
    "hidden": (["hidden=[0]"], "hidden=[0]"),
    "activation": (["activation=gelu"], "activation=gelu"),
    "fitness": (["fitness=style"], "fitness=style"),
    "amplitude on a maze": (["fitness=amplitude"], "only for the swing"),
    "workers": (["workers=0"], "workers=0"),
    "obs_scale on a maze": (["obs_scale=2"], "obs_scale"),
    "mutation_rate": (["mutation_rate=0"], "mutation_rate=0"),
}


@pytest.mark.parametrize("case", sorted(BAD_HP))
def test_bad_hyperparameters_are_input_errors(tmp_path, case):
    pairs, expected = BAD_HP[case]
    args = ["--algo", "es", "--env", "maze:regular-3x3", "--run-dir", str(tmp_path / "r")]
    for pair in pairs:
        args += ["--hp", pair]
    with pytest.raises(InputError) as info:
        train.main(args)
    assert expected in str(info.value) and "\n" not in str(info.value)
    assert not (tmp_path / "r").exists()


def test_bad_obs_scale_on_the_swing():
    with pytest.raises(InputError, match="at most 3"):
        Evolution(envs.make("swing:parametric"), {"obs_scale": [1, 2, 3, 4]}, 0)


def test_bad_hp_on_the_command_line_is_one_error_line(tmp_path):
    proc = run_cli(str(ROOT / "train.py"), "--algo", "es", "--hp", "sigma=0", cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip() == "error: --hp sigma=0: must be a number > 0"
