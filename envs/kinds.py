"""The world kinds, each declared once: the `--env` spec's kind (`maze:`, `mazes:`, `compound`,
`swing:`), its Gymnasium id and class, what the spec's argument sets, its options with their
types and ranges (`--hp env.KEY=VALUE`, presets' `env_kwargs`), and how its worlds are scored
and exported. `envs/__init__.py` registers and parses specs from these records,
`envs/options.py` checks options by them, `envs/evaluation.py` finds the evaluator and the
optimum here, `agents/runs/presets.py` takes its kinds from here, and the worlds read their choices
(the swing's modes, observations, rewards and robot options) from here.

This module imports no world (nothing of pymunk or numba): the records name classes and
functions by `"module:name"`, as `gym.register` does, loaded when a world is built or scored.
"""

from __future__ import annotations

from dataclasses import dataclass

from safeio.validate import Rule

MAX_EPISODE_STEPS = 2**31 - 1
FLAG = Rule("bool")
NUMBER = Rule("number")
STEP_CAP = Rule("int", 1, MAX_EPISODE_STEPS, optional=True)  # null: the world's default

GRID_OPTIONS = {
    "random_start": FLAG,
    "goal_reward": NUMBER,
    "max_episode_steps": STEP_CAP,
    "render_mode": Rule("str", choices=("ansi", "rgb_array"), optional=True),
}
# The swing's robot model (envs/swing/robot.py reads these names; its `robot_settings` checks
# the values: ranges, profiles with a "did you mean").
SCALE_OPTIONS = ("mass_scale", "rod_length_scale", "geometry_scale", "damping_scale")
ROBOT_OPTIONS = (
    "robot",
    "action_delay_s",
    "delay_jitter_s",
    "delay_jitter",
    "angle_noise_deg",
    "rate_noise_deg_s",
    *SCALE_OPTIONS,
    "self_start_s",
)


@dataclass(frozen=True)
class WorldKind:
    """One world kind. `family` is the spec's kind and the name its worlds declare (their class
    attribute `family`, what exports write)."""

    family: str
    env_id: str  # registered with Gymnasium by `import envs`
    entry_point: str  # "module:Class", as gym.register takes it
    argument: str  # the option that the spec's `:<argument>` sets
    options: dict[str, Rule]
    # Without `:<argument>`: None, the spec must name one (`missing` says how); "" leaves the
    # option to the world's constructor; a value sets it.
    default_argument: str | None = ""
    missing: str = ""
    # What presets match on (`envs.world_properties`): a finite world's size, starts, goals...,
    # a maze family's rows and cols; none for the swing.
    properties: bool = False
    # "module:name" of `evaluator(world) -> (policy -> metrics)` and `optimum(world) -> dict`.
    evaluator_entry_point: str = "envs.evaluation:FiniteEvaluator"
    optimum_entry_point: str = "envs.evaluation:optimum"
    reports_cost: bool = False  # the optimum and the metrics include action costs
    # "module:name" of `check(options, prefix)`, the kind's checks beyond its options' rules
    # (the swing's damping, grid and robot model), run by `envs.options.check_world_options`.
    options_check_entry_point: str = ""
    # What the tools do with a world of this kind, read here instead of testing its name:
    # `evaluate.py --render/--gif` draw it as "arrows" (one grid, the policy's arrows, a PNG),
    # "test_mosaic" (the first test mazes, a PNG; the GIF walks the first test maze) or
    # "animation" (a GIF of a swing episode, the reference controller as its optimum).
    drawn_as: str = "arrows"
    # `evaluate.py RUN_DIR --env SPEC` plays a run on a world of this kind: "file" (a maze file
    # or name, its starts checked by BFS), "test_set" (the kind's test mazes), "" (it does not).
    played_elsewhere: str = ""
    # A run trained on this kind without `view` sees block-maze images in a fixed frame, so it
    # can play (`--env maze:FILE`) any block maze that fits that frame.
    framed_images: bool = False
    plannable: bool = False  # `--algo planner` plans its worlds (agents/tabular/maze_planner.py)
    argument_is_file: bool = False  # `sweep.py` makes a relative `:FILE` absolute for Ray
    reaches_optimum: bool = True  # runs can reach its optimum (`--objective steps_to_optimal`)

    @property
    def choices(self) -> tuple[str, ...] | None:
        """The argument's values, where the option lists them (the swing's modes)."""
        return self.options[self.argument].choices or None


KINDS: dict[str, WorldKind] = {
    "maze": WorldKind(
        family="maze",
        env_id="Maze-v0",
        entry_point="envs.maze:MazeEnv",
        argument="maze",
        default_argument=None,
        missing="name a maze, e.g. maze:random-10x10",
        properties=True,
        played_elsewhere="file",
        plannable=True,
        argument_is_file=True,
        options={
            "maze": Rule("str"),
            "step_reward": Rule("number", optional=True),  # null: -0.1 / cells (gym-maze's)
            **GRID_OPTIONS,
        },
    ),
    "mazes": WorldKind(
        family="mazes",
        env_id="Mazes-v0",
        entry_point="envs.maze_family:MazesEnv",
        argument="mazes",
        default_argument=None,
        missing="name a family and size, e.g. mazes:perfect-11x11",
        properties=True,
        evaluator_entry_point="envs.family_evaluation:TestSetEvaluator",
        optimum_entry_point="envs.family_evaluation:test_set_optimum",
        drawn_as="test_mosaic",
        played_elsewhere="test_set",
        framed_images=True,
        plannable=True,
        options={
            "mazes": Rule("str"),
            "train_seeds": Rule("any", optional=True),  # N or [lo, hi]: envs/maze_family.py
            "test_seeds": Rule("any", optional=True),
            "placement": Rule("str", choices=("random", "corners")),
            "min_train_size": Rule("int", 2, 255, optional=True),
            "final_min_train_size": Rule("int", 2, 255, optional=True),
            "curriculum_episodes": Rule("int", 0, MAX_EPISODE_STEPS),
            "max_train_size": Rule("int", 2, 255, optional=True),
            "view": Rule("int", 1, 255, optional=True),
            "step_reward": Rule("number", optional=True),
            "goal_reward": NUMBER,
            "max_episode_steps": STEP_CAP,
            "render_mode": Rule("str", choices=("ansi", "rgb_array"), optional=True),
        },
    ),
    # `compound` is the bundled 22x17 layout; `compound:<name-or-path>` another one.
    "compound": WorldKind(
        family="compound",
        env_id="CompoundMaze-v0",
        entry_point="envs.compound:CompoundMazeEnv",
        argument="layout",
        properties=True,
        reports_cost=True,
        options={
            "layout": Rule("str"),
            "wall_following": FLAG,
            **GRID_OPTIONS,
        },
    ),
    "swing": WorldKind(
        family="swing",
        env_id="Swing-v0",
        entry_point="envs.swing:SwingEnv",
        argument="mode",
        default_argument="rotational",
        evaluator_entry_point="envs.swing.control:evaluator",
        optimum_entry_point="envs.swing.control:optimum",
        options_check_entry_point="envs.options:check_swing_options",
        drawn_as="animation",
        reaches_optimum=False,
        options={
            "mode": Rule("str", choices=("rotational", "parametric", "combined")),
            "observation": Rule("str", choices=("box", "discrete", "phase", "harmonics")),
            "phase_bins": Rule("int", 2, 3600),
            "decision_dt": Rule("number", 0.0, 10.0, low_open=True),
            "episode_seconds": Rule("number", 0.0, 86400.0, low_open=True),
            "initial_push_deg": Rule("number", -180.0, 180.0, optional=True),
            "initial_noise_deg": Rule("number", 0.0, 180.0),
            "damping": Rule("any"),  # true, false, a preset's name or a mapping: `check_damping`
            "max_angle_deg": Rule("number", 0.0, 180.0, low_open=True, optional=True),
            "grid": Rule("any"),  # null or [n_angle, n_velocity]: `check_grid`
            "grid_angle_deg": Rule("number", 0.0, 180.0, low_open=True),
            "physics_dt": Rule("number", 0.0, 0.1, low_open=True),
            "reward": Rule("str", choices=("energy", "oscillation", "pendulum")),
            "hold_until_change": FLAG,
            "random_start": FLAG,
            "random_start_deg": Rule("number", 0.0, 180.0),
            "random_start_min_deg": Rule("number", 0.0, 180.0),
            "eval_seconds": Rule("number", 0.0, 86400.0, low_open=True),
            "render_mode": Rule("str", choices=("rgb_array",), optional=True),
            # The robot model: checked by envs/swing/robot.py's robot_settings (ranges, profiles
            # with a "did you mean"), which SwingEnv calls before it builds anything.
            **{name: Rule("any", optional=True) for name in ROBOT_OPTIONS},
            "in_flight": Rule("str", choices=("none", "predicted", "history")),
        },
    ),
}
# The options of each registered id, as envs/options.py checks them.
WORLD_OPTIONS: dict[str, dict[str, Rule]] = {k.env_id: k.options for k in KINDS.values()}
KIND_OF_ID: dict[str, WorldKind] = {k.env_id: k for k in KINDS.values()}
