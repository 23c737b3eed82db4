"""One validation layer (issue 15): every hyperparameter, SB3 argument, world option, run
setting and run file is checked by type and range before anything is built or written.

Each bad value ends `train.py` (or `evaluate.py`) with exit code 2 and exactly one line
`error: ...` on stderr, and leaves no run directory; good values of the same kinds still train.
Bad values fail before any SB3 model is built, so the file runs in seconds.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import envs
from agents import ALGOS
from agents.cli.common import parse_hp
from agents.deep.sb3 import SB3Learner
from agents.deep.sb3_args import ARGS, RESERVED
from agents.runs.presets import named_presets
from agents.runs.run_config import RUN_KEYS, resolve_settings
from safeio.errors import InputError
from safeio.validate import check, rule_of_default
from tests.validating import MAZE, fails, hp, trains

pytestmark = pytest.mark.hostile  # counted by benchmarks/hostile.py

# --- 1. strict types from the declared defaults ------------------------------------------------
TABULAR_BAD = [
    # (algo, --hp pairs, text the error names)
    ("q", ["alpha=true"], "alpha=true"),  # a bool is not 1.0
    ("q", ["alpha=abc"], "alpha=abc"),
    ("q", ["alpha='0.5'"], "alpha=0.5"),  # a quoted string is not a number
    ("q", ["alpha=null"], "alpha=null"),
    ("q", ["alpha=[0.5]"], "alpha=[0.5]"),
    ("q", ["alpha={a: 1}"], "alpha="),
    ("q", ["gamma=false"], "gamma=false"),
    ("q", ["q_init=yes"], "q_init=true"),
    ("q", ["epsilon=true"], "epsilon=true"),
    ("q", ["epsilon=abc"], "epsilon=abc"),
    ("q", ["explore=3"], "explore=3"),
    ("q", ["explore=true"], "explore=true"),
    ("q", ["epsilon_schedule=1"], "epsilon_schedule=1"),
    ("q", ["epsilon_decay=false"], "epsilon_decay=false"),
    ("q", ["explore=boltzmann", "temperature=abc"], "temperature=abc"),
    ("q", ["explore=boltzmann", "temperature_decay=true"], "temperature_decay=true"),
    ("sarsa", ["alpha=on"], "alpha=true"),
    ("sarsa", ["epsilon_end='0'"], "epsilon_end=0"),
    ("bqsa", ["backward_base=1"], "backward_base=1"),
    ("bqsa", ["alpha_b=true"], "alpha_b=true"),
    ("bqsa", ["gamma_b=abc"], "gamma_b=abc"),
    ("immune", ["clone_n=2.5"], "clone_n=2.5"),  # an int is not truncated
    ("immune", ["clone_n=true"], "clone_n=true"),
    ("immune", ["clone_n='1'"], "clone_n=1"),
    ("immune", ["clone_beta=true"], "clone_beta=true"),
    ("vi", ["gamma=true"], "gamma=true"),
    ("pi", ["gamma=abc"], "gamma=abc"),
    # ranges the learners check
    ("q", ["alpha=0"], "alpha=0"),
    ("q", ["alpha=3"], "alpha=3"),
    ("q", ["gamma=1.5"], "gamma=1.5"),
    ("q", ["epsilon=2"], "epsilon=2"),
    ("bqsa", ["alpha_b=0"], "alpha_b=0"),
    ("immune", ["clone_n=0"], "clone_n=0"),
    ("vi", ["gamma=1"], "gamma=1"),
    ("q", ["q_init=.nan"], "q_init"),
    ("q", ["alph=0.5"], "--hp alph"),  # unknown
]


@pytest.mark.parametrize(("algo", "pairs", "expected"), TABULAR_BAD)
def test_tabular_and_planner_bad_values(capsys, tmp_path, algo, pairs, expected):
    budget = [] if algo in ("vi", "pi") else ["--episodes", "2"]  # a planner takes no budget
    fails(capsys, tmp_path, ["--algo", algo, "--env", MAZE, *budget, *hp(*pairs)], expected)


ES_BAD = [
    ["population=4.0"],
    ["population=true"],
    ["population=1"],
    ["elite=0.5"],
    ["elite=-1"],
    ["parents=abc"],
    ["crossover=true"],
    ["crossover=2"],
    ["sigma=0"],
    ["sigma='x'"],
    ["mutation_rate=0"],
    ["rollouts=0"],
    ["rollouts=1000000"],
    ["workers=0"],
    ["workers=100000"],
    ["rollout_steps=2.5"],
    ["hidden=[0]"],
    ["hidden=abc"],
    ["activation=sigmoid"],
    ["selection=1"],
    ["fitness=amplitude"],
    ["init_scale=-1"],
    ["population=100000", "hidden=[4096]"],  # ~ 10**9 weights: refused, not a MemoryError
    ["tournament_size=0"],
    ["sigma_schedule=cubic"],
    ["sigma_decay=true"],
]


@pytest.mark.parametrize("pairs", ES_BAD, ids=lambda p: " ".join(p))
def test_es_bad_values(capsys, tmp_path, pairs):
    key = pairs[0].partition("=")[0]
    fails(capsys, tmp_path, ["--algo", "es", "--env", MAZE, "--timesteps", "64", *hp(*pairs)], key)


GOOD = [
    # an int for a float default, 1e-1 read as a number, YAML's yes as true
    ["--algo", "q", "--episodes", "2", *hp("alpha=1", "gamma=1", "epsilon=1e-1")],
    ["--algo", "q", "--episodes", "2",
     *hp("epsilon_schedule=linear", "epsilon_decay=20", "env.random_start=yes")],
    ["--algo", "q", "--episodes", "2", *hp("explore=boltzmann", "temperature=1")],
    ["--algo", "immune", "--episodes", "2", *hp("clone_n=2")],
    ["--algo", "bqsa", "--episodes", "2", *hp("backward_base=q", "alpha_b=1")],
    ["--algo", "vi", *hp("gamma=0.9")],
    ["--algo", "es", "--timesteps", "64",
     *hp("population=4", "elite=1", "parents=2", "hidden=8", "rollout_steps=8")],
    ["--algo", "q", "--episodes", "2",
     *hp("env.max_episode_steps=7", "env.step_reward=-1", "env.goal_reward=0")],
    ["--algo", "q", "--episodes", "2", *hp("env.max_episode_steps=null", "max_seconds=30")],
]  # fmt: skip


@pytest.mark.parametrize("argv", GOOD, ids=lambda a: " ".join(a[1:]))
def test_good_values_still_train(tmp_path, argv):
    trains(tmp_path, [*argv, "--env", MAZE])


@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_every_learners_defaults_and_bundled_presets_pass_the_check(algo):
    learner = ALGOS[algo]
    learner.check_hyperparams(dict(learner.default_hyperparams))
    specs = [MAZE, "maze:perfect-11x11", "compound"]  # loops and no loops: the rule entries
    specs += ["swing:parametric"] if algo not in ("vi", "pi") else []
    for spec in specs:
        for name in [None, *named_presets(algo)]:
            settings, _, _ = resolve_settings(algo, spec, {}, name=name)
            hyperparams = {k: v for k, v in settings.items() if k not in RUN_KEYS}
            learner.check_hyperparams(hyperparams)
            envs.make(spec, **settings.get("env_kwargs", {}))


@pytest.mark.parametrize(
    ("default", "good", "bad"),
    [
        (0.5, [1, 0.25, -3], [True, "0.5", None, [1], float("nan")]),
        (3, [0, 7, np.int64(2)], [2.5, True, "3", 3.0]),
        (False, [True, False], [1, 0, "yes", "abc", None]),
        ("egreedy", ["", "x"], [1, True, None]),
    ],
)
def test_rule_of_default(default, good, bad):
    rule = rule_of_default(default)
    for value in good:
        check("--hp k", value, rule)
    for value in bad:
        with pytest.raises(InputError, match=r"^--hp k="):
            check("--hp k", value, rule)
    assert rule_of_default(None) is None and rule_of_default([16]) is None


def test_exponent_floats_are_numbers():
    hyperparams, env_kwargs = parse_hp(["learning_rate=1e-3", "x=1E5", "env.goal_reward=-2e0"])
    assert hyperparams == {"learning_rate": 0.001, "x": 100000.0}
    assert env_kwargs == {"goal_reward": -2.0}


# --- 2. SB3 constructor arguments, up front ---------------------------------------------------
DQN_BAD = [
    "batch_size=0", "batch_size=2.5", "batch_size=true", "gamma=2", "gamma=-1", "gamma=true",
    "buffer_size=-1", "buffer_size=0", "learning_rate=0", "learning_rate=-1",
    "learning_rate=abc", "learning_rate=true", "learning_rate=.inf", "learning_starts=-1",
    "learning_starts=1.5", "tau=0", "tau=1.5", "train_freq=0", "train_freq=2.5",
    "train_freq=[1,month]", "train_freq=[0,step]", "train_freq=[1,episode]", "train_freq=abc",
    "gradient_steps=0", "gradient_steps=-2", "gradient_steps=1.5",
    "target_update_interval=0", "exploration_fraction=0", "exploration_fraction=1.5",
    "exploration_initial_eps=2", "exploration_final_eps=-0.1", "max_grad_norm=0",
    "max_grad_norm=-1", "n_steps=0", "stats_window_size=0", "optimize_memory_usage=abc",
    "optimize_memory_usage=true", "replay_buffer_class=ReplayBuffer",
    "replay_buffer_kwargs=abc", "replay_buffer_kwargs={foo: 1}",
    "replay_buffer_kwargs={handle_timeout_termination: abc}", "policy_kwargs=abc",
    "policy_kwargs={net_arch: [0]}", "policy_kwargs={net_arch: [64.5]}",
    "policy_kwargs={net_arch: {pi: [8]}}", "policy_kwargs={activation_fn: tanh}",
    "policy_kwargs={foo: 1}", "policy_kwargs={net_arch: [100000]}",
    "policy_kwargs={optimizer_kwargs: {eps: 0}}", "policy_kwargs={optimizer_kwargs: {lr: 0.1}}",
    "policy_kwargs={optimizer_kwargs: {betas: [0.9]}}", "policy_kwargs={normalize_images: abc}",
    "policy_kwargs={features_extractor_kwargs: {features_dim: 8}}",
    # the adapter's own keys
    "n_envs=0", "n_envs=2.5", "n_envs=true", "n_envs=100000", "torch_threads=0",
    "torch_threads=1.5", "count_bonus=-1", "count_bonus=true", "count_bonus=abc", "obs=abc",
    "obs=1", "vec_env=foo", "image_net=resnet", "policy=FooPolicy", "policy=1", "device=cuda",
]  # fmt: skip

PPO_BAD = [
    "n_steps=0", "n_steps=1.5", "n_epochs=0", "gae_lambda=1.5", "gae_lambda=-0.1",
    "clip_range=0", "clip_range=-0.2", "clip_range_vf=0", "ent_coef=-0.01", "vf_coef=-1",
    "max_grad_norm=0", "batch_size=1", "batch_size=0", "normalize_advantage=abc",
    "use_sde=true", "sde_sample_freq=-2", "target_kl=0", "rollout_buffer_kwargs={gamma: 0.5}",
    "rollout_buffer_class=x", "policy_kwargs={net_arch: {pi: [8], qf: [8]}}",
    "policy_kwargs={ortho_init: abc}", "stats_window_size=-1", "gamma=.nan", "learning_rate=0",
]  # fmt: skip


@pytest.fixture
def no_model(monkeypatch):
    """Bad SB3 arguments must fail in the check, before any learner or SB3 model is built."""

    def built(*args, **kwargs):
        pytest.fail("an SB3 learner was built for a bad value")

    monkeypatch.setattr(SB3Learner, "__init__", built)


@pytest.mark.usefixtures("no_model")
@pytest.mark.parametrize("pair", DQN_BAD)
def test_dqn_bad_arguments(capsys, tmp_path, pair):
    key = pair.partition("=")[0]
    fails(capsys, tmp_path, ["--algo", "dqn", "--env", MAZE, "--timesteps", "64", *hp(pair)], key)


@pytest.mark.usefixtures("no_model")
@pytest.mark.parametrize("pair", PPO_BAD)
def test_ppo_bad_arguments(capsys, tmp_path, pair):
    key = pair.partition("=")[0]
    fails(capsys, tmp_path, ["--algo", "ppo", "--env", MAZE, "--timesteps", "64", *hp(pair)], key)


@pytest.mark.usefixtures("no_model")
def test_ppo_needs_two_samples_to_normalize(capsys, tmp_path):
    argv = ["--algo", "ppo", "--env", MAZE, "--timesteps", "64"]
    fails(capsys, tmp_path, [*argv, *hp("n_steps=1", "n_envs=1", "batch_size=2")], "n_steps")


@pytest.mark.usefixtures("no_model")
def test_image_cnn_kwargs_are_checked(capsys, tmp_path):
    argv = ["--algo", "dqn", "--env", MAZE, "--timesteps", "64"]
    pair = "policy_kwargs={features_extractor_kwargs: {features_dim: 0}}"
    fails(capsys, tmp_path, [*argv, *hp("obs=image", pair)], "features_dim")


@pytest.mark.parametrize("algo", ["dqn", "ppo"])
def test_every_sb3_argument_has_a_rule(algo):
    sb3_class = ALGOS[algo].args_class.sb3_class  # SB3's own class
    signature = set(inspect.signature(sb3_class.__init__).parameters) - RESERVED
    assert signature == set(ARGS[sb3_class.__name__])


SB3_GOOD = [
    ["--algo", "dqn", "--timesteps", "64",
     *hp("n_envs=1", "learning_rate=1e-3", "learning_starts=0", "batch_size=8",
         "train_freq=[2,step]", "gradient_steps=-1", "policy_kwargs={net_arch: [8]}",
         "exploration_fraction=1")],
    ["--algo", "dqn", "--timesteps", "64",
     *hp("n_envs=1", "train_freq=[1,episode]", "learning_starts=0", "batch_size=4",
         "optimize_memory_usage=true",
         "replay_buffer_kwargs={handle_timeout_termination: false}")],
    ["--algo", "ppo", "--timesteps", "64",
     *hp("n_steps=16", "n_envs=2", "batch_size=8", "clip_range_vf=0.5", "target_kl=0.1",
         "policy_kwargs={net_arch: {pi: [8], vf: [8]}, optimizer_kwargs: {eps: 1e-5}}")],
]  # fmt: skip


@pytest.mark.parametrize("argv", SB3_GOOD, ids=["dqn", "dqn-episodes", "ppo"])
def test_good_sb3_arguments_still_train(tmp_path, argv):
    trains(tmp_path, [*argv, "--env", MAZE])
