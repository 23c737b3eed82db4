"""swingmaze worlds. `import envs` registers Maze-v0 (and the other worlds) with Gymnasium.

`envs.make(spec, **kwargs)` builds a world from the `--env` spec string of the CLIs:
`maze:<name-or-path>`, `mazes:<family>-<rows>x<cols>` (a new maze each episode),
`compound[:<layout>]`, `swing:rotational|parametric|combined`.
"""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium as gym
from gymnasium.envs.registration import EnvSpec, load_env_creator

from envs.kinds import KINDS
from envs.options import check_world_options
from safeio.errors import InputError, did_you_mean

DEFAULT_ENV = "maze:random-10x10"

for _kind in KINDS.values():
    gym.register(_kind.env_id, entry_point=_kind.entry_point)


def parse_spec(spec: str) -> tuple[str, dict]:
    """`maze:random-10x10` -> ("Maze-v0", {"maze": "random-10x10"}), by the kind's record
    (envs/kinds.py): its id, the option its argument sets, the argument's default and choices."""
    name, _, arg = spec.partition(":")
    kind = KINDS.get(name)
    if kind is None:
        raise InputError(
            f"--env {spec!r}: unknown world '{name}'{did_you_mean(name, KINDS)} "
            f"(known: {', '.join(KINDS)})"
        )
    if not arg:
        if kind.default_argument is None:
            raise InputError(f"--env {spec!r}: {kind.missing}")
        if not kind.default_argument:  # the world's own default
            return kind.env_id, {}
        arg = kind.default_argument
    choices = kind.choices
    if choices is not None and arg not in choices:
        raise InputError(
            f"--env {spec!r}: {name} {kind.argument} must be one of {', '.join(choices)}"
            f"{did_you_mean(arg, choices)}"
        )
    return kind.env_id, {kind.argument: arg}


def make(spec: str, **kwargs) -> gym.Env:
    """The world for a spec string, with extra constructor arguments (`random_start=True`...).

    It calls the registered class directly rather than `gym.make`, because `gym.make` takes
    `max_episode_steps` for its own TimeLimit wrapper instead of passing it to the world, whose
    evaluator must know the same cap.
    """
    env_id, spec_kwargs = parse_spec(spec)
    entry_point = gym.spec(env_id).entry_point
    env_class = load_env_creator(entry_point)
    clash = sorted(set(kwargs) & set(spec_kwargs))
    if clash:
        raise InputError(f"--hp env.{clash[0]}: set by --env {spec!r}; change it there")
    # The options' types and ranges (envs/options.py), named as the command line sets them.
    check_world_options(env_id, kwargs, prefix="--hp env.")
    try:
        env = env_class(**spec_kwargs, **kwargs)
    except TypeError as exc:
        raise InputError(f"--env {spec!r}: bad environment option ({exc})") from None
    # A spec with the arguments, so `remake` (and `gym.make(env.spec)`) can build copies.
    env.spec = EnvSpec(env_id, entry_point=entry_point, kwargs={**spec_kwargs, **kwargs})
    return env


# World options that shape training only: evaluation scores from the world's own starts with
# its default step cap, whatever exploring starts or truncation a learner trained with.
TRAINING_ONLY_OPTIONS = (
    "random_start",
    "random_start_deg",
    "random_start_min_deg",
    "max_episode_steps",
)
# Reward options: evaluation reports returns in the world's default reward, whatever shaping a
# learner trained with (DQN's -1 per step, the swing's oscillation energy), so the curves of
# every learner on one world share one scale.
REWARD_OPTIONS = ("step_reward", "goal_reward", "reward")


def make_for_evaluation(spec: str, **kwargs) -> gym.Env:
    """The world as the evaluator sees it: `make` without the training-only options, in the
    world's default reward."""
    dropped = TRAINING_ONLY_OPTIONS + REWARD_OPTIONS
    return make(spec, **{k: v for k, v in kwargs.items() if k not in dropped})


def world_properties(spec: str) -> dict[str, int]:
    """What presets match on (`agents.runs.presets`): a finite world's size, starts, goals, longest
    shortest path and loops (`GridWorld.properties`); a maze family's rows and cols; empty for
    the swing."""
    kind = KINDS.get(spec.partition(":")[0])
    if kind is None or not kind.properties:
        return {}
    return make(spec).unwrapped.properties()


def remake(env: gym.Env) -> gym.Env:
    """A fresh copy of a world built by `make` (e.g. for vectorized training)."""
    spec = env.unwrapped.spec
    copy = load_env_creator(spec.entry_point)(**spec.kwargs)
    copy.spec = spec
    return copy


def slug(spec: str) -> str:
    """A directory name for a spec: `maze:random-10x10` -> `maze-random-10x10`."""
    kind, _, arg = spec.partition(":")
    if arg:
        arg = Path(arg).stem if ("/" in arg or "." in arg) else arg
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", f"{kind}-{arg}" if arg else kind).strip("-")
