"""The learners' settings as frozen dataclasses (agents/args.py, issue 16): built from a mapping
in one order of checks, the same checks when built directly, defaults derived from the fields,
float settings held as floats; SB3's arguments passed through; the compiled loop's update rule
read from the settings."""

from __future__ import annotations

import dataclasses
import math

import pytest

import envs
from agents import ALGOS
from agents.args import Args, setting
from agents.base import Learner
from agents.evolution.es import ESArgs
from agents.tabular import td_kernels
from agents.tabular.exploration import ExplorationArgs
from agents.tabular.learners import BQSA, BQSAArgs, ImmuneArgs, QLearning, TabularLearner, TDArgs
from agents.tabular.planners import PlannerArgs
from safeio.errors import InputError


@pytest.mark.parametrize("algo", sorted(ALGOS))
def test_defaults_are_the_dataclasss(algo):
    learner = ALGOS[algo]
    args = learner.args_class.from_mapping({}, algo)
    assert learner.default_hyperparams == learner.args_class.defaults()
    for key, value in learner.default_hyperparams.items():
        assert getattr(args, key) == value
    assert set(learner.default_hyperparams) <= learner.known_hyperparams()


def test_the_settings_are_frozen():
    args = TDArgs()
    with pytest.raises(dataclasses.FrozenInstanceError):
        args.alpha = 1.0  # type: ignore[misc]


def test_float_settings_hold_floats_and_ints_stay_ints():
    args = ImmuneArgs.from_mapping(
        {"alpha": 1, "gamma": 1, "clone_beta": 2, "clone_n": 3}, "immune"
    )
    assert (args.alpha, args.gamma, args.clone_beta) == (1.0, 1.0, 2.0)
    assert all(type(v) is float for v in (args.alpha, args.gamma, args.clone_beta, args.q_init))
    assert type(args.clone_n) is int and args.explore == "hypermutation"
    assert type(ESArgs(population=4, elite=1, parents=2).population) is int


@pytest.mark.parametrize(
    ("hyperparams", "message"),
    [
        # 1. finite numbers first, even in an unknown key
        ({"alph": math.nan}, "--hp alph=nan: must be a finite number"),
        # 2. then unknown keys
        ({"alpha": "x", "alph": 1}, "--hp alph: unknown hyperparameter for --algo q"),
        # 3. then every type, before any range (alpha comes after epsilon among the fields)
        ({"epsilon": 2, "alpha": "x"}, "--hp alpha=x: must be a finite number"),
        ({"clone_n": 2.5}, "--hp clone_n=2.5: must be an integer"),
        # 4. then the ranges, in the fields' order; `says` shows the value as a float
        ({"epsilon": 2, "alpha": 3}, "--hp epsilon=2: must be a number in [0, 1]"),
        ({"alpha": 3}, "--hp alpha=3.0: must be in (0, 1]"),
        ({"explore": "psychic"}, "--hp explore=psychic: expected one of greedy, egreedy"),
        # 5. then the checks across settings
        (
            {"epsilon_schedule": "linear", "epsilon_decay": -2},
            "--hp epsilon_decay=-2.0: linear schedule needs decay > 0 episodes, got -2.0",
        ),
    ],
)
def test_from_mapping_checks_in_order(hyperparams, message):
    with pytest.raises(InputError) as info:
        TDArgs.from_mapping(hyperparams, "q")
    assert str(info.value).startswith(message)


def test_building_directly_checks_as_well():
    with pytest.raises(InputError, match=r"^--hp alpha=0.0: must be in \(0, 1\]$"):
        TDArgs(alpha=0)
    with pytest.raises(InputError, match=r"^--hp backward_base=sa: expected one of sarsa, q$"):
        BQSAArgs(backward_base="sa")
    with pytest.raises(InputError, match=r"^--hp gamma=1.0: planners need 0 < gamma < 1$"):
        PlannerArgs(gamma=1)
    with pytest.raises(InputError, match=r"^--hp elite=4: must be less than population=4$"):
        ESArgs(population=4, elite=4, parents=2)
    with pytest.raises(InputError, match=r"^--hp parents=5: must be at most population=4$"):
        ESArgs(population=4, elite=1, parents=5)
    with pytest.raises(InputError, match=r"^--hp hidden=\[4, 0\]: expected a list of positive"):
        ESArgs(hidden=[4, 0])
    assert ESArgs(hidden=8).hidden == 8 and ESArgs(rollout_steps=None).rollout_steps is None


def test_a_list_default_is_each_instances_own():
    a, b = ESArgs(), ESArgs()
    assert a.hidden == b.hidden == [16] and a.hidden is not b.hidden


def test_a_test_of_the_value_needs_its_words():
    with pytest.raises(TypeError, match="says"):
        setting(1, lambda v: v > 0)


def test_sb3_arguments_pass_through_as_one_field():
    from agents.deep.sb3 import DQNArgs, PPOArgs

    args = DQNArgs.from_mapping({"learning_rate": 1e-3, "n_envs": 2, "count_bonus": 1}, "dqn")
    assert (args.n_envs, args.count_bonus) == (2, 1.0)
    assert args.sb3_kwargs == {"learning_rate": 1e-3}
    assert "sb3_kwargs" not in DQNArgs.known() and "sb3_kwargs" not in DQNArgs.defaults()
    assert "learning_rate" in DQNArgs.known() and "n_epochs" in PPOArgs.known()
    with pytest.raises(InputError, match="^--hp sb3_kwargs: unknown hyperparameter"):
        DQNArgs.from_mapping({"sb3_kwargs": {}}, "dqn")
    with pytest.raises(InputError, match="^--hp n_epochs: unknown hyperparameter"):
        DQNArgs.from_mapping({"n_epochs": 3}, "dqn")
    with pytest.raises(InputError, match="^--hp device: reserved"):
        PPOArgs.from_mapping({"device": "cuda", "x": math.inf}, "ppo")
    with pytest.raises(InputError, match="^--hp policy=CnnPolicyy: expected one of"):
        PPOArgs(policy="CnnPolicyy")


def test_learners_read_their_settings():
    env = envs.make("maze:regular-3x3")
    learner = ALGOS["bqsa"](env, {"alpha": 1, "backward_base": "q"}, 0)
    assert isinstance(learner.args, BQSAArgs) and learner.args.alpha == 1.0
    assert learner.forward is BQSA.FORWARD["q"]
    assert isinstance(ALGOS["immune"](env, {}, 0).args, ImmuneArgs)


class Bare(Learner):
    """The smallest learner: the base's hooks only."""

    algo = "bare"

    def learn(self, budget, monitor) -> None: ...

    def policy(self):
        return lambda obs: 0

    def save(self, run_dir, monitor_state=None) -> None: ...

    def load(self, run_dir) -> None: ...


def test_the_base_learner_has_the_hooks_and_no_settings():
    learner = Bare(envs.make("maze:regular-3x3"), {}, 0)
    assert learner.stats() == {} and learner.save_best(".") is None
    assert isinstance(learner.args, Args) and Bare.default_hyperparams == {}
    with pytest.raises(
        InputError, match=r"--hp x: unknown hyperparameter for --algo bare \(known: none\)"
    ):
        Bare.check_hyperparams({"x": 1})


# -- the compiled loop's update rule -------------------------------------------------------------
@pytest.mark.parametrize(
    ("algo", "hyperparams", "want"),
    [
        ("q", {"alpha": 0.25, "gamma": 0.5}, (td_kernels.Q_LEARNING, 0.25, 0.5, False, 0.0, 0.0)),
        ("sarsa", {}, (td_kernels.SARSA, 0.5, 0.99, False, 0.0, 0.0)),
        ("bqsa", {"alpha_b": 0.75}, (td_kernels.SARSA, 0.5, 0.99, True, 0.75, 0.99)),
        ("bqsa", {"backward_base": "q", "gamma_b": 0.5},
         (td_kernels.Q_LEARNING, 0.5, 0.99, True, 0.5, 0.5)),
    ],
)  # fmt: skip
def test_each_learner_gives_the_kernel_its_rule(algo, hyperparams, want):
    learner = ALGOS[algo](envs.make("maze:regular-3x3"), hyperparams, 0)
    rule = td_kernels.rule_parameters(type(learner).kernel, learner.args)
    names = ("forward", "alpha", "gamma", "backward", "alpha_b", "gamma_b")
    assert tuple(rule[k] for k in names) == want and set(rule) == set(names)


def test_a_learner_that_changes_its_rule_gets_no_kernel():
    class Halved(QLearning):
        def step_update(self, s, a, r, s_next, terminated):
            return super().step_update(s, a, r / 2, s_next, terminated)

    assert QLearning.kernel == "q" and Halved.kernel is None
    learner = Halved(envs.make("maze:regular-3x3"), {}, 0)
    assert not td_kernels.supported(learner)
    assert all(
        ALGOS[a].kernel in (*td_kernels.KERNELS, None)
        for a in ALGOS
        if issubclass(ALGOS[a], TabularLearner)
    )


def test_exploration_settings_are_shared_by_every_td_learner():
    names = {f.name for f in dataclasses.fields(ExplorationArgs)}
    for algo in ("q", "sarsa", "bqsa", "immune"):
        assert names <= ALGOS[algo].known_hyperparams()
