"""The SB3 learners' settings (`SB3Args`: the adapter's own, and the SB3 DQN and PPO
constructor arguments a preset or `--hp` may set, each with its type and range), checked before
anything is built or written (`SB3Learner.check_hyperparams`).

SB3 itself checks few of them, and some only mid-training: DQN took `batch_size=0`, `gamma=2`
and `buffer_size=-1`, PPO `n_epochs=0`, and crashed (or trained on nonsense) after the run
directory was made. The rules follow SB3 2.9's own code (`stable_baselines3/dqn/dqn.py`,
`ppo/ppo.py`, `common/off_policy_algorithm.py`, `common/on_policy_algorithm.py`,
`common/buffers.py`, `common/policies.py`):

- `learning_rate`: a number > 0 (SB3 also takes a callable schedule, which a YAML value cannot
  be; this project has no schedule strings for SB3).
- `gradient_steps`: -1 (as many gradient steps as env steps of the rollout, SB3's documented
  special value) or >= 1 (0 would never train).
- `train_freq`: an integer >= 1 (steps), or SB3's `(n, "step" | "episode")` pair, written as a
  YAML list `[n, episode]`; episodes need `n_envs=1` (SB3 asserts it mid-training).
- PPO: `batch_size` > 1 and `n_steps * n_envs` > 1 while `normalize_advantage` (SB3 asserts
  both); a `batch_size` above `n_steps * n_envs` is allowed (SB3 takes the whole rollout).
- `replay_buffer_class`, `rollout_buffer_class`: only null (a YAML value cannot name a class).
- `policy_kwargs`: a mapping of the policy's own keyword arguments that a YAML value can give:
  `net_arch` (a list of layer sizes, for PPO also `{pi: [...], vf: [...]}`),
  `normalize_images`, `optimizer_kwargs` (Adam's `betas`, `eps`, `weight_decay`, `amsgrad`),
  `features_extractor_kwargs` (the GridCNN's `features_dim`, `channels` with `obs=image`);
  PPO also `ortho_init`, `share_features_extractor`. Class-valued ones (`activation_fn`,
  `optimizer_class`, `features_extractor_class`) cannot be given in YAML and are refused.
- `use_sde`: only false (gSDE is for continuous actions; every world here has discrete ones).

Every argument of the installed class's signature has a rule here (tests/test_validation.py
checks it), so an SB3 upgrade that adds one fails a test instead of slipping through.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from agents.args import NON_NEGATIVE, POSITIVE, PROBABILITY, Args, pass_through, setting
from agents.memory import DEFAULT_MAX_MB
from agents.schedules import KINDS, checked_decay
from envs.observations import ENCODINGS
from safeio.errors import InputError, did_you_mean
from safeio.validate import Rule, check, is_int, shown

MAX_LAYER = 16384  # units in one hidden layer (a 16384 x 16384 layer is already 1 GiB)
MAX_LAYERS = 64
MAX_COPIES = 1024  # n_envs and torch_threads


def positive_int(high: float = math.inf) -> Rule:
    return Rule("int", 1, high)


FLAG = Rule("bool")
NOTHING = Rule("any", choices=(None,))  # only null
TRAIN_FREQ_UNITS = ("step", "episode")
IMAGE_NETS = ("cnn", "vprop", "mlp")
VEC_ENVS = ("auto", "finite", "dummy")
# Arguments the adapter itself passes to SB3; a preset or --hp cannot set them. Those a user
# might try get a reason instead of "unknown hyperparameter".
RESERVED = {"self", "policy", "env", "seed", "verbose", "tensorboard_log", "_init_setup_model",
            "device"}  # fmt: skip
RESERVED_WHY = {
    "device": "the adapter always trains on the CPU",
    "seed": "use --seed",
    "env": "use --env, and --hp env.KEY=VALUE for world options",
    "verbose": "set by the adapter",
    "tensorboard_log": "train.py logs into the run directory",
}


@dataclass(frozen=True)
class SB3Args(Args):
    """An SB3 learner's settings: the adapter's own, then `sb3_kwargs`, the SB3 constructor
    arguments given (any of `sb3_class`'s but RESERVED, each by its rule in ARGS below)."""

    sb3_class: ClassVar[type]  # DQN or PPO (agents/deep/sb3.py)

    policy: str = "MlpPolicy"  # SB3's policy, one of the class's aliases (`check`)
    # grid worlds only; the swing's Box observation is used as it is
    obs: str = setting("onehot", Rule("str", choices=tuple(ENCODINGS)))
    n_envs: int = setting(1, positive_int(MAX_COPIES))  # copies of the world stepped together
    # the cap on each part's memory (replay or rollout buffer, network), MiB (agents/memory.py)
    max_memory_mb: int = setting(DEFAULT_MAX_MB, positive_int(2**40))
    count_bonus: float = setting(0.0, NON_NEGATIVE)  # beta of the bonus beta / sqrt(N(s')); 0 off
    # about 10% faster than the default for small MLPs on these CPUs
    torch_threads: int = setting(1, positive_int(MAX_COPIES))
    # obs=image: `cnn` (GridCNN, agents/deep/networks.py), `vprop` (ValuePropagation, a planner with
    # learned parts) or `mlp` (flattened)
    image_net: str = setting("cnn", Rule("str", choices=IMAGE_NETS))
    # `finite`: FiniteVecEnv (agents/deep/finite_vec_env.py) steps all copies of a grid world at
    # once; `dummy`: SB3's DummyVecEnv over the wrappers (the same transitions, slower);
    # `auto`: `finite` for grid worlds, `dummy` for the rest (the swing)
    vec_env: str = setting("auto", Rule("str", choices=VEC_ENVS))
    sb3_kwargs: Mapping[str, Any] = pass_through()

    @classmethod
    def known(cls) -> set[str]:
        sb3 = set(inspect.signature(cls.sb3_class.__init__).parameters) - RESERVED
        return super().known() | sb3

    @classmethod
    def field_values(cls, hyperparams: Mapping[str, Any]) -> dict[str, Any]:
        own = {f.name for f in cls.settings()}
        values = {k: v for k, v in hyperparams.items() if k in own}
        return {**values, "sb3_kwargs": {k: v for k, v in hyperparams.items() if k not in own}}

    @classmethod
    def from_mapping(cls, hyperparams: Mapping[str, Any], algo: str):
        reserved = sorted(set(hyperparams) & set(RESERVED_WHY))
        if reserved:
            key = reserved[0]
            raise InputError(f"--hp {key}: reserved, not a hyperparameter ({RESERVED_WHY[key]})")
        return super().from_mapping(hyperparams, algo)

    def check(self) -> None:
        super().check()
        check("--hp policy", self.policy, Rule("str", choices=tuple(self.sb3_class.policy_aliases)))
        adapter = {f.name: getattr(self, f.name) for f in self.settings()}
        check_sb3_args(self.sb3_class, self.sb3_kwargs, adapter)


@dataclass(frozen=True)
class EntropyArgs(SB3Args):
    """PPO's: a schedule of SB3's `ent_coef` (the entropy bonus's weight) over env steps, from
    `ent_coef` to `ent_coef_end` by `ent_coef_schedule` and `ent_coef_decay`
    (agents/schedules.py), set before each update; `constant`, the default, leaves SB3's fixed
    coefficient alone (the same run, bit for bit)."""

    ent_coef_schedule: str = setting("constant", Rule("str", choices=KINDS))  # over env steps
    ent_coef_end: float = setting(0.0, NON_NEGATIVE)  # where the schedule ends
    ent_coef_decay: float = 1.0  # linear: env steps to the end; exponential: factor per step

    @property
    def ent_coef(self) -> float:
        """The schedule's start: SB3's `ent_coef` as given, else SB3's default."""
        return self.sb3_kwargs.get("ent_coef", sb3_defaults(self.sb3_class)["ent_coef"])

    def check(self) -> None:
        super().check()
        checked_decay(self, "ent_coef")


COMMON: dict[str, Rule] = {
    "learning_rate": POSITIVE,
    "gamma": PROBABILITY,
    "batch_size": positive_int(),
    "max_grad_norm": POSITIVE,
    "stats_window_size": positive_int(),
    "policy_kwargs": Rule("mapping", optional=True),
}

DQN_ARGS: dict[str, Rule] = {
    **COMMON,
    "buffer_size": positive_int(),
    "learning_starts": Rule("int", 0),
    "tau": Rule("number", 0.0, 1.0, low_open=True),
    "train_freq": Rule("any"),  # an int >= 1 or [n, unit]: `check_train_freq`
    "gradient_steps": Rule("int"),  # -1 or >= 1: `check_gradient_steps`
    "replay_buffer_class": NOTHING,
    "replay_buffer_kwargs": Rule("mapping", optional=True),
    "optimize_memory_usage": FLAG,
    "n_steps": positive_int(),  # n-step returns
    "target_update_interval": positive_int(),
    "exploration_fraction": Rule("number", 0.0, 1.0, low_open=True),  # 0: a division by 0
    "exploration_initial_eps": PROBABILITY,
    "exploration_final_eps": PROBABILITY,
}

PPO_ARGS: dict[str, Rule] = {
    **COMMON,
    "n_steps": positive_int(),
    "n_epochs": positive_int(),
    "gae_lambda": PROBABILITY,
    "clip_range": POSITIVE,
    "clip_range_vf": Rule("number", 0.0, low_open=True, optional=True),
    "normalize_advantage": FLAG,
    "ent_coef": NON_NEGATIVE,
    "vf_coef": NON_NEGATIVE,
    "use_sde": Rule("bool"),  # only false: `check_sb3_args`
    "sde_sample_freq": Rule("int", -1),
    "rollout_buffer_class": NOTHING,
    "rollout_buffer_kwargs": Rule("mapping", optional=True),
    "target_kl": Rule("number", 0.0, low_open=True, optional=True),
}

ARGS: dict[str, dict[str, Rule]] = {"DQN": DQN_ARGS, "PPO": PPO_ARGS}

# policy_kwargs keys a YAML value can give (per algorithm), and their rules; `net_arch` and the
# nested mappings are checked by their own functions.
POLICY_KWARGS: dict[str, dict[str, Rule]] = {
    "DQN": {"net_arch": Rule("any"), "normalize_images": FLAG,
            "optimizer_kwargs": Rule("mapping", optional=True),
            "features_extractor_kwargs": Rule("mapping", optional=True)},
    "PPO": {"net_arch": Rule("any"), "normalize_images": FLAG,
            "optimizer_kwargs": Rule("mapping", optional=True),
            "features_extractor_kwargs": Rule("mapping", optional=True),
            "ortho_init": FLAG, "share_features_extractor": FLAG},
}  # fmt: skip
CLASS_VALUED = ("activation_fn", "optimizer_class", "features_extractor_class")
OPTIMIZER_KWARGS = {  # Adam's (SB3's default optimizer), less `lr`, which SB3 sets
    "eps": POSITIVE,
    "weight_decay": NON_NEGATIVE,
    "amsgrad": FLAG,
    "betas": Rule("list"),  # two numbers in [0, 1): `check_policy_kwargs`
}
GRID_CNN_KWARGS = {"features_dim": positive_int(MAX_LAYER), "channels": positive_int(MAX_LAYER)}
VPROP_KWARGS = {
    "iterations": Rule("int", 0, 1 << 16),
    "map_sees_agent": FLAG,
}
REPLAY_BUFFER_KWARGS = {"handle_timeout_termination": FLAG}


def sb3_defaults(sb3_class: type) -> dict[str, Any]:
    """The defaults of the SB3 class's constructor arguments."""
    return {
        name: p.default
        for name, p in inspect.signature(sb3_class.__init__).parameters.items()
        if p.default is not inspect.Parameter.empty
    }


def check_sb3_args(
    sb3_class: type, sb3_kwargs: Mapping[str, Any], adapter: Mapping[str, Any]
) -> None:
    """Every SB3 argument of `sb3_kwargs` by its rule, then the rules that tie several together,
    on the values the model would be built with (SB3's defaults, then the `adapter`'s settings,
    then `sb3_kwargs`). Known keys only: `SB3Args.from_mapping` refuses unknown ones first."""
    name = sb3_class.__name__
    rules = ARGS[name]
    for key, value in sb3_kwargs.items():
        if key not in rules:
            raise InputError(
                f"--hp {key}: no rule for this {name} argument (agents/deep/sb3_args.py)"
            )
        check(f"--hp {key}", value, rules[key])
    hp = {**sb3_defaults(sb3_class), **adapter, **sb3_kwargs}
    check_policy_kwargs(name, hp)
    if name == "DQN":
        check_train_freq(hp["train_freq"], hp["n_envs"])
        check_gradient_steps(hp["gradient_steps"])
        check_mapping("--hp replay_buffer_kwargs", hp["replay_buffer_kwargs"], REPLAY_BUFFER_KWARGS)
        timeouts = (hp["replay_buffer_kwargs"] or {}).get("handle_timeout_termination", True)
        if hp["optimize_memory_usage"] and timeouts:
            raise InputError(
                "--hp optimize_memory_usage=true: SB3's replay buffer needs "
                "replay_buffer_kwargs={handle_timeout_termination: false} with it"
            )
    else:
        if hp["use_sde"]:
            raise InputError(
                "--hp use_sde=true: gSDE is for continuous actions; every world here has "
                "discrete ones"
            )
        check_mapping("--hp rollout_buffer_kwargs", hp["rollout_buffer_kwargs"], {})
        if hp["normalize_advantage"]:
            if hp["batch_size"] < 2:
                raise InputError(
                    f"--hp batch_size={shown(hp['batch_size'])}: must be at least 2 while "
                    "normalize_advantage is true (SB3 normalizes within each minibatch)"
                )
            if hp["n_steps"] * hp["n_envs"] < 2:
                raise InputError(
                    f"--hp n_steps={shown(hp['n_steps'])}: n_steps * n_envs must be at least 2 "
                    "while normalize_advantage is true"
                )


def check_mapping(where: str, value: Any, rules: Mapping[str, Rule]) -> None:
    """A mapping (or null) whose keys are among `rules` and whose values follow them."""
    if value is None:
        return
    for key, item in value.items():
        if key not in rules:
            known = ", ".join(rules) or "none"
            raise InputError(
                f"{where}: unknown key {shown(key)}{did_you_mean(key, rules)} (known: {known})"
            )
        check(f"{where}.{key}", item, rules[key])


def check_train_freq(value: Any, n_envs: int) -> None:
    where = "--hp train_freq"
    if is_int(value):
        check(where, value, positive_int())
        return
    if (
        isinstance(value, list | tuple)
        and len(value) == 2
        and is_int(value[0])
        and value[0] >= 1
        and value[1] in TRAIN_FREQ_UNITS
    ):
        if value[1] == "episode" and n_envs != 1:
            raise InputError(
                f"{where}={shown(list(value))}: training every n episodes needs n_envs=1 "
                f"(got {n_envs})"
            )
        return
    raise InputError(
        f"{where}={shown(value)}: must be an integer >= 1 (env steps) or [n, step] or "
        "[n, episode] with n >= 1"
    )


def check_gradient_steps(value: int) -> None:
    if value != -1 and value < 1:
        raise InputError(
            f"--hp gradient_steps={value}: must be -1 (one per env step of the rollout) or an "
            "integer >= 1"
        )


def check_policy_kwargs(name: str, hp: Mapping[str, Any]) -> None:
    kwargs = hp["policy_kwargs"]
    if kwargs is None:
        return
    allowed = POLICY_KWARGS[name]
    for key, value in kwargs.items():
        where = f"--hp policy_kwargs.{key}"
        if key in CLASS_VALUED:
            raise InputError(f"{where}: names a Python class, which a YAML value cannot give")
        if key not in allowed:
            raise InputError(
                f"--hp policy_kwargs: unknown key {shown(key)} for {name} "
                f"(known: {', '.join(allowed)})"
            )
        check(where, value, allowed[key])
    if "net_arch" in kwargs:
        check_net_arch(name, kwargs["net_arch"])
    optimizer = kwargs.get("optimizer_kwargs")
    check_mapping("--hp policy_kwargs.optimizer_kwargs", optimizer, OPTIMIZER_KWARGS)
    betas = (optimizer or {}).get("betas")
    if betas is not None and not (len(betas) == 2 and all(check_beta(b) for b in betas)):
        raise InputError(
            f"--hp policy_kwargs.optimizer_kwargs.betas={shown(betas)}: must be two numbers "
            "in [0, 1)"
        )
    image_net = hp["image_net"] if hp["obs"] == "image" else None
    check_mapping(
        "--hp policy_kwargs.features_extractor_kwargs",
        kwargs.get("features_extractor_kwargs"),
        {"cnn": GRID_CNN_KWARGS, "vprop": VPROP_KWARGS}.get(image_net, {}),
    )


def check_beta(b: Any) -> bool:
    return isinstance(b, int | float) and not isinstance(b, bool) and 0.0 <= b < 1.0


def check_net_arch(name: str, net_arch: Any) -> None:
    """A list of layer sizes (each 1..MAX_LAYER, at most MAX_LAYERS of them), null for SB3's
    default, or for PPO `{pi: [...], vf: [...]}` (separate actor and critic layers)."""
    if net_arch is None or _layers(net_arch):
        return
    if (
        name == "PPO"
        and isinstance(net_arch, Mapping)
        and set(net_arch) <= {"pi", "vf"}
        and all(_layers(v) for v in net_arch.values())
    ):
        return
    form = "a list of layer sizes" + (" or {pi: [...], vf: [...]}" if name == "PPO" else "")
    raise InputError(
        f"--hp policy_kwargs.net_arch={shown(net_arch)}: must be {form}, each size an integer "
        f"from 1 to {MAX_LAYER}"
    )


def _layers(value: Any) -> bool:
    return (
        isinstance(value, list | tuple)
        and len(value) <= MAX_LAYERS
        and all(is_int(n) and 1 <= n <= MAX_LAYER for n in value)
    )
