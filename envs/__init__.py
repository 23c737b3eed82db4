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

from envs.options import check_world_options
from safeio.errors import InputError, did_you_mean

ENV_IDS = {
    "maze": "Maze-v0",
    "mazes": "Mazes-v0",
    "compound": "CompoundMaze-v0",
    "swing": "Swing-v0",
}
SWING_MODES = ("rotational", "parametric", "combined")
DEFAULT_ENV = "maze:random-10x10"

gym.register("Maze-v0", entry_point="envs.maze:MazeEnv")
gym.register("Mazes-v0", entry_point="envs.maze_family:MazesEnv")
gym.register("CompoundMaze-v0", entry_point="envs.compound:CompoundMazeEnv")
gym.register("Swing-v0", entry_point="envs.swing:SwingEnv")


def parse_spec(spec: str) -> tuple[str, dict]:
    """`maze:random-10x10` -> ("Maze-v0", {"maze": "random-10x10"})."""
    kind, _, arg = spec.partition(":")
    if kind not in ENV_IDS:
        raise InputError(
            f"--env {spec!r}: unknown world '{kind}'{did_you_mean(kind, ENV_IDS)} "
            f"(known: {', '.join(ENV_IDS)})"
        )
    if kind == "maze":
        if not arg:
            raise InputError(f"--env {spec!r}: name a maze, e.g. maze:random-10x10")
        return ENV_IDS[kind], {"maze": arg}
    if kind == "mazes":
        if not arg:
            raise InputError(f"--env {spec!r}: name a family and size, e.g. mazes:perfect-11x11")
        return ENV_IDS[kind], {"mazes": arg}
    if kind == "compound":
        # `compound` is the bundled 22x17 layout; `compound:<name-or-path>` another one.
        return ENV_IDS[kind], {"layout": arg} if arg else {}
    mode = arg or "rotational"
    if mode not in SWING_MODES:
        raise InputError(
            f"--env {spec!r}: swing mode must be one of {', '.join(SWING_MODES)}"
            f"{did_you_mean(mode, SWING_MODES)}"
        )
    return ENV_IDS[kind], {"mode": mode}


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
FINITE_KINDS = ("maze", "compound")


def make_for_evaluation(spec: str, **kwargs) -> gym.Env:
    """The world as the evaluator sees it: `make` without the training-only options, in the
    world's default reward."""
    dropped = TRAINING_ONLY_OPTIONS + REWARD_OPTIONS
    return make(spec, **{k: v for k, v in kwargs.items() if k not in dropped})


def world_properties(spec: str) -> dict[str, int]:
    """What presets match on (`agents.runs.presets`): a finite world's size, starts, goals, longest
    shortest path and loops (`GridWorld.properties`); a maze family's rows and cols; empty for
    the swing."""
    if spec.partition(":")[0] not in (*FINITE_KINDS, "mazes"):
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
