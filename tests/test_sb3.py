"""SB3 DQN and PPO through the common protocol: learning on a small maze, the observation
encodings, the count bonus, run directories and evaluate.py."""

from __future__ import annotations

import json

import numpy as np
import pytest

import envs
from agents.cli import train
from envs.observations import CountBonus, encode, observation_space
from tests.conftest import run_cli


@pytest.mark.parametrize("algo", ["dqn", "ppo"])
def test_reaches_the_optimum_on_a_small_maze(tmp_path, algo):
    run_dir = tmp_path / algo
    assert (
        train.main(
            [
                "--algo",
                algo,
                "--env",
                "maze:random-7x7",
                "--timesteps",
                "30000",
                "--run-dir",
                str(run_dir),
            ]
        )
        == 0
    )
    result = json.loads((run_dir / "eval.json").read_text())
    assert result["optimality_ratio"] == 1.0
    assert result["timesteps"] < 30000  # stop_at_optimal ended it early
    assert (run_dir / "model.zip").is_file() and (run_dir / "best_model.zip").is_file()
    scored = run_cli("-X", "importtime", "evaluate.py", str(run_dir), "--json")
    assert scored.returncode == 0, scored.stderr
    assert json.loads(scored.stdout)["optimality_ratio"] == 1.0
    # agents.deep.sb3 spares evaluation torch._dynamo's import (1.4 s of its start)
    assert "| torch._dynamo\n" not in scored.stderr and "| torch\n" in scored.stderr


def test_encodings():
    world = envs.make("maze:regular-5x5").unwrapped
    states = np.arange(world.observation_space.n)
    coords = encode(world, states, "coords")
    assert coords.shape == (len(states), 2) and coords.min() == 0.0 and coords.max() == 1.0
    np.testing.assert_allclose(coords * 4, world.model.cells)
    images = encode(world, states, "image")
    assert images.shape == (len(states), 3, 5, 5)
    assert observation_space(world, "image").contains(images[0])
    assert (images[:, 0] == ~world.grid.free).all()  # walls
    assert images[:, 2].sum(axis=(1, 2)).tolist() == [1.0] * len(states)  # one agent each
    r, c = world.model.cells[7]
    assert images[7, 2, r, c] == 1.0


def test_image_observation_goes_through_the_grid_cnn(tmp_path):
    from stable_baselines3.common.torch_layers import FlattenExtractor

    from agents.deep.networks import GridCNN
    from agents.deep.sb3 import PPOLearner

    env = envs.make("maze:regular-5x5")
    cnn = PPOLearner(env, {"obs": "image"}, 0).model.policy.features_extractor
    assert isinstance(cnn, GridCNN)
    # The map keeps the maze's size (3 x 3 same-padding convolutions): 16 channels x 5 x 5.
    assert cnn.linear[0].in_features == 16 * 5 * 5
    flat = PPOLearner(env, {"obs": "image", "image_net": "mlp"}, 0).model.policy
    assert isinstance(flat.features_extractor, FlattenExtractor)
    proc = run_cli("train.py", "--algo", "ppo", "--env", "maze:regular-3x3", "--hp", "obs=image",
                   "image_net=resnet", "--run-dir", str(tmp_path / "bad"))  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.startswith("error: --hp image_net=resnet")
    # It learns: PPO with the CNN finds the shortest path of a small maze, and a saved run
    # (custom extractor included) loads and scores the same in evaluate.py.
    run_dir = tmp_path / "cnn"
    args = ["--algo", "ppo", "--env", "maze:regular-3x3", "--timesteps", "20000",
            "--hp", "obs=image", "--run-dir", str(run_dir)]  # fmt: skip
    assert train.main(args) == 0
    assert json.loads((run_dir / "eval.json").read_text())["optimality_ratio"] == 1.0
    scored = run_cli("-X", "importtime", "evaluate.py", str(run_dir), "--json")
    assert scored.returncode == 0, scored.stderr
    assert json.loads(scored.stdout)["optimality_ratio"] == 1.0
    # agents.deep.sb3 spares evaluation torch._dynamo's import (1.4 s of its start)
    assert "| torch._dynamo\n" not in scored.stderr and "| torch\n" in scored.stderr


def test_count_bonus_decays_with_visits():
    env = CountBonus(envs.make("maze:regular-3x3", step_reward=-1.0), beta=0.5)
    env.reset(seed=0)
    rewards = [env.step(0)[1] for _ in range(4)]  # bump north: the same state every time
    np.testing.assert_allclose(rewards, [-1 + 0.5 / np.sqrt(k) for k in (1, 2, 3, 4)])


@pytest.mark.parametrize("obs", ["coords", "image"])
def test_other_encodings_train_and_evaluate(tmp_path, obs):
    run_dir = tmp_path / obs
    assert (
        train.main(
            [
                "--algo",
                "ppo",
                "--env",
                "maze:regular-3x3",
                "--timesteps",
                "2048",
                "--hp",
                f"obs={obs}",
                "--hp",
                "count_bonus=0.1",
                "--run-dir",
                str(run_dir),
            ]
        )
        == 0
    )
    scored = run_cli("evaluate.py", str(run_dir), "--json")
    assert scored.returncode == 0 and "optimality_ratio" in json.loads(scored.stdout)


def test_unknown_sb3_hyperparameter_is_an_error():
    proc = run_cli("train.py", "--algo", "dqn", "--hp", "learning_rat=0.1")
    assert proc.returncode == 2 and proc.stderr.startswith("error: --hp learning_rat")


def test_ppo_runs_on_the_swing_box_observation(tmp_path):
    run_dir = tmp_path / "swing"
    # The Box observation (the swing presets' is the phase one), judged over 60 s.
    args = "--algo ppo --env swing:parametric --timesteps 512 --eval-every 512 --hp n_steps=128"
    args += " env.observation=box env.hold_until_change=false env.eval_seconds=60"
    assert train.main([*args.split(), "--run-dir", str(run_dir)]) == 0
    scored = run_cli("evaluate.py", str(run_dir), "--json")
    assert scored.returncode == 0, scored.stderr
    metrics = json.loads(scored.stdout)
    assert metrics["reference_amplitude_deg"] > 0 and 0.0 <= metrics["amplitude_ratio"]


@pytest.mark.parametrize("algo", ["dqn", "ppo"])
def test_device_is_reserved(algo):
    proc = run_cli("train.py", "--algo", algo, "--env", "maze:regular-3x3", "--hp", "device=cuda")
    assert proc.returncode == 2
    assert proc.stderr.startswith("error: --hp device: reserved")
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr


ONE_HOT_CASES = [
    *[(algo, {"net_arch": arch}) for algo in ("dqn", "ppo") for arch in ([], [16])],
    ("ppo", {"net_arch": {"pi": [], "vf": [16]}}),  # a lookup on each path, output and hidden
    ("ppo", {"net_arch": [16], "share_features_extractor": False}),
]


@pytest.mark.parametrize(("algo", "policy_kwargs"), ONE_HOT_CASES)
def test_one_hot_policy_reads_columns_with_the_same_numbers(algo, policy_kwargs):
    """The adapter's policy on the one-hot state (agents/deep/networks.py's lookup) against SB3's
    own MlpPolicy built with the same seed: same parameters under the same names, the same outputs
    bit for bit, the same gradients."""
    import torch
    from stable_baselines3 import DQN, PPO

    from agents.deep.sb3 import DQNLearner, PPOLearner

    learner_class = DQNLearner if algo == "dqn" else PPOLearner
    env = envs.make("maze:random-10x10")
    hp = {"obs": "onehot", "policy_kwargs": policy_kwargs, "n_envs": 1}
    ours = learner_class(env, hp, seed=3).model
    assert type(ours.policy).__name__.startswith("Index")
    sb3 = (DQN if algo == "dqn" else PPO)(
        "MlpPolicy", ours.env, seed=3, device="cpu", policy_kwargs=policy_kwargs
    )
    mine, theirs = ours.policy.state_dict(), sb3.policy.state_dict()
    assert list(mine) == list(theirs)
    assert all(torch.equal(mine[k], theirs[k]) for k in mine)
    states = torch.arange(env.observation_space.n)
    outputs = []
    for model in (ours, sb3):
        model.policy.zero_grad()
        if algo == "dqn":
            out = model.q_net(states.reshape(-1, 1))  # the replay buffer's shape
            (out.square().sum()).backward()
        else:
            values, log_prob, entropy = model.policy.evaluate_actions(states, states % 4)
            probs = model.policy.get_distribution(states).distribution.probs  # SB3's own
            rollout_values = model.policy.predict_values(states)  # super() calls
            parts = (values, log_prob, entropy, probs, rollout_values)
            out = torch.cat([part.flatten() for part in parts])
            (values.square().sum() + log_prob.sum()).backward()
        grads = [p.grad.clone() for p in model.policy.parameters() if p.grad is not None]
        outputs.append((out.detach(), grads))
    (out_a, grads_a), (out_b, grads_b) = outputs
    assert torch.equal(out_a, out_b)
    assert len(grads_a) == len(grads_b) > 0
    for a, b in zip(grads_a, grads_b, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)


def test_dqn_epsilon_follows_an_episode_budget(tmp_path):
    """Under `--episodes N` SB3 has no step total; epsilon still falls from 1 to its final
    value over `exploration_fraction` of the N episodes (agents/deep/sb3.py `BudgetProgress`)."""
    import csv

    run_dir = tmp_path / "run"
    argv = ["--algo", "dqn", "--env", "maze:regular-5x5", "--episodes", "40", "--seed", "0"]
    argv += ["--hp", "exploration_fraction=0.5", "exploration_final_eps=0.02", "n_envs=1"]
    argv += ["--hp", "env.max_episode_steps=30", "--eval-every", "50", "--run-dir", str(run_dir)]
    assert train.main(argv) == 0
    rows = list(csv.DictReader((run_dir / "progress.csv").open()))
    rate = [(int(r["time/episodes"]), float(r["rollout/exploration_rate"]))
            for r in rows if r.get("rollout/exploration_rate")]  # fmt: skip
    # SB3's linear schedule on the share of episodes done: 1 - 0.98 * (done / 40) / 0.5; a row
    # and its episode count are recorded a few steps apart, so within one episode's change.
    for episodes, epsilon in rate:
        expected = max(1 - 0.98 * episodes / 20, 0.02)
        assert abs(epsilon - expected) <= 0.98 / 20 + 1e-9
    assert rate[0][1] > 0.5 and rate[-1][1] == pytest.approx(0.02)


def test_a_run_that_diverges_stops_with_an_error_line(tmp_path):
    """NaN weights (as a diverging update leaves them) make torch refuse PPO's action
    distribution: the run stops with an InputError naming the step, not a traceback."""
    import torch

    from agents.runs.training import TrainingHooks, run_training
    from safeio.errors import InputError

    class Poison(TrainingHooks):
        def on_start(self, learner, config, run_dir, resumed_at) -> None:
            with torch.no_grad():
                learner.model.policy.action_net.weight.fill_(float("nan"))

    argv = ["--algo", "ppo", "--env", "maze:regular-3x3", "--timesteps", "512"]
    config = train.resolve(train.build_parser().parse_args(argv))
    with pytest.raises(InputError, match=r"--algo ppo: training diverged at step \d+ \(NaN"):
        run_training(config, tmp_path, hooks=[Poison()])


def test_dqn_sgd_table_moves_a_sampled_value_its_share_of_the_way():
    """optimizer=sgd with q_init on the one-hot table: every Q(s, a) starts at q_init, and one
    gradient step on a batch of one moves the sampled Q(s, a) by learning_rate x its error (the
    tabular update, hand-computed here), leaving the other values and the biases as they were."""
    import torch

    from agents.deep.sb3 import DQNLearner

    env = envs.make("maze:regular-5x5")
    hp = {"optimizer": "sgd", "q_init": -1.5, "learning_rate": 0.5, "batch_size": 1,
          "gamma": 1.0, "n_envs": 1, "policy_kwargs": {"net_arch": []}}  # fmt: skip
    model = DQNLearner(env, hp, seed=0).model
    assert isinstance(model.policy.optimizer, torch.optim.SGD)
    states = torch.arange(env.observation_space.n).reshape(-1, 1)
    q_before = model.q_net(states).detach()
    assert torch.equal(q_before, torch.full_like(q_before, -1.5))
    # A step from state 3 by action 2 to state 8, reward -0.25, not the end: the target is
    # -0.25 + max Q_target(8) = -1.75, the error -0.25, so Q(3, 2) -> -1.5 + 0.5 * -0.25.
    model.replay_buffer.add(np.array([3]), np.array([8]), np.array([2]), np.array([-0.25]),
                            np.array([False]), [{}])  # fmt: skip
    from stable_baselines3.common.logger import configure

    model.set_logger(configure(None, []))
    model.train(gradient_steps=1, batch_size=1)
    q_after = model.q_net(states).detach()
    expected = q_before.clone()
    expected[3, 2] = -1.5 + 0.5 * (-0.25 + -1.5 - -1.5)
    torch.testing.assert_close(q_after, expected, rtol=0, atol=1e-7)
    assert torch.equal(model.q_net.q_net[0].bias, torch.full((4,), -1.5))


@pytest.mark.parametrize(("hp", "says"), [
    ({"q_init": -1.0, "policy_kwargs": {"net_arch": [16]}}, "--hp q_init=-1.0: sets the one-hot"),
    ({"q_init": -1.0, "policy_kwargs": {"net_arch": []}, "obs": "coords"}, "--hp q_init=-1.0"),
    ({"optimizer": "sgd", "policy_kwargs": {"optimizer_kwargs": {"eps": 1e-5}}},
     "--hp policy_kwargs.optimizer_kwargs: Adam's"),
    ({"optimizer": "rmsprop"}, "--hp optimizer=rmsprop"),
])  # fmt: skip
def test_bad_dqn_optimizer_settings_are_one_line_errors(hp, says):
    from agents.deep.sb3 import DQNLearner
    from safeio.errors import InputError

    with pytest.raises(InputError, match="^" + says.replace("(", r"\(").replace(".", r"\.")):
        DQNLearner(envs.make("maze:regular-5x5"), hp, seed=0)


def test_dqn_large_maze_preset_trains_the_table_and_learns(tmp_path):
    """From 1,000 free cells DQN's preset trains the one-hot table by SGD (agents/deep/DQN.md): the
    preset resolves on a 61x61 maze, and the same settings reach a small maze's optimum."""
    import yaml

    from envs.generators import marked_csv, perfect_maze

    big = tmp_path / "big.csv"
    big.write_text(marked_csv(perfect_maze(61, 61, seed=7, extra_openings=61), starts=[(0, 0)],
                              goals=[(60, 60)], border=False))  # fmt: skip
    run_dir = tmp_path / "big"
    argv = ["--algo", "dqn", "--env", f"maze:{big}", "--timesteps", "16", "--eval-every", "8"]
    assert train.main([*argv, "--run-dir", str(run_dir)]) == 0
    config = yaml.safe_load((run_dir / "config.yml").read_text())
    hp, env_kwargs = config["hyperparams"], config["env_kwargs"]
    free = int(perfect_maze(61, 61, seed=7, extra_openings=61).sum())
    assert (hp["optimizer"], hp["q_init"], hp["learning_rate"]) == ("sgd", -1.5, 128)
    assert env_kwargs["step_reward"] == pytest.approx(-1 / free)
    small = tmp_path / "small"
    # A batch of 8 (lr 8 / 2): of this maze's ~140 (state, action) pairs a batch of 256 would
    # hold each about twice, and a pair k times in a batch moves k times as far.
    hp_args = ["optimizer=sgd", "q_init=-1.5", "learning_rate=4", "batch_size=8",
               "gamma=1.0", "target_update_interval=8", "exploration_final_eps=1.0",
               "exploration_initial_eps=1.0", "env.step_reward=-0.02"]  # fmt: skip
    argv = ["--algo", "dqn", "--env", "maze:random-7x7", "--timesteps", "30000", "--seed", "0"]
    assert train.main([*argv, "--hp", *hp_args, "--run-dir", str(small)]) == 0
    result = json.loads((small / "eval.json").read_text())
    assert result["optimality_ratio"] == 1.0 and result["timesteps"] < 30000
