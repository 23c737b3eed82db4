"""Train a learner on a world: `python train.py --algo q --env maze:random-10x10`.

Writes a run directory (config.yml, the model, progress.csv, TensorBoard events, eval.json),
prints the evaluation, and as its last stdout line `run: <run directory>`.

`train.py` at the top is this command's entry point; its parser and logic live here, so
tests and benchmarks call `main(argv)` without importing the script.
"""

from __future__ import annotations

import os
import shlex
import sys
from pathlib import Path

import envs
from agents import ALGOS, Budget
from agents.cli.common import Parser, parse_hp, print_metrics
from agents.runs.run_config import (
    CONFIG_FILE,
    DEFAULT_EVAL_EVERY,
    RunConfig,
    check_positive,
    new_run_dir,
    read_config,
    resolve_config,
)
from agents.runs.training import RunResult, TrainingHooks, run_training
from safeio.errors import InputError


def build_parser() -> Parser:
    p = Parser(prog="train.py", description=__doc__.splitlines()[0])
    p.add_argument("--algo", choices=sorted(ALGOS), help="the learner (required unless --resume)")
    p.add_argument("--env", help=f"world spec (default {envs.DEFAULT_ENV})")
    budget = p.add_mutually_exclusive_group()
    budget.add_argument("--episodes", type=int, help="episode budget")
    budget.add_argument("--timesteps", type=int, help="environment-step budget")
    p.add_argument("--seed", type=int, help="0 (the default) to 2**32 - 1")
    p.add_argument(
        "--hp",
        action="extend",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="hyperparameter overrides (repeatable); env.KEY=VALUE sets a world option",
    )
    p.add_argument(
        "--preset",
        metavar="NAME",
        help="a named preset of hyperparams/<algo>.yml on top of the world's (e.g. first-wave)",
    )
    p.add_argument("--run-dir", type=Path, help="default: checkpoints/<env>/<algo>-s<seed>[-N]")
    p.add_argument(
        "--eval-freq",
        "--eval-every",  # the older name, kept: the same flag
        dest="eval_every",
        type=int,
        metavar="N",
        help="environment steps between evaluations, for every learner (RL Zoo's name; "
        "--eval-every is the same flag; default: the world's, hyperparams/cadence.yml, the "
        f"same for every learner, {DEFAULT_EVAL_EVERY} on a small maze)",
    )
    p.add_argument("--progress", action="store_true", help="show a progress bar")
    p.add_argument(
        "--resume",
        type=Path,
        metavar="RUN_DIR",
        help="continue a stopped, interrupted or killed run from its last checkpoint "
        "(with the run's own settings; --episodes/--timesteps set a new budget)",
    )
    return p


# What --resume takes from the command line; the rest comes from the run's config.yml, which
# must hold every field `RunConfig` has.
RESUME_FLAGS = ("resume", "episodes", "timesteps", "progress")
RESUME_FIELDS = ("algo", "env", "env_kwargs", "seed", "budget", "eval_every", "stop_at_optimal",
                 "max_seconds", "hyperparams")  # fmt: skip


# What a planner (vi, pi: it solves the world's model once) cannot honour: a budget, a cadence.
STEP_FLAGS = ("episodes", "timesteps", "eval_every")
STEP_HPS = ("n_episodes", "n_timesteps", "eval_every", "stop_at_optimal", "max_seconds")


def refuse_unusable(args, hp_over: dict) -> None:
    """Flags the learner cannot honour are errors, not silently ignored."""
    if args.algo not in ALGOS or ALGOS[args.algo].takes_steps:
        return
    flags = [f"--{k.replace('_', '-')}" for k in STEP_FLAGS if getattr(args, k) is not None]
    flags += [f"--hp {k}" for k in STEP_HPS if k in hp_over]
    if flags:
        raise InputError(
            f"{flags[0]}: --algo {args.algo} is a planner, it solves the world's model once "
            "(no episodes, steps or evaluations to set): drop it"
        )


def resolve(args) -> RunConfig:
    """The command line -> the fully resolved configuration (validated, nothing written)."""
    hp_over, env_over = parse_hp(args.hp)
    refuse_unusable(args, hp_over)
    if "env_kwargs" in hp_over:  # --hp env_kwargs={...}: merged, env.KEY=VALUE winning
        given = hp_over.pop("env_kwargs")
        if not isinstance(given, dict):
            raise InputError(f"--hp env_kwargs={given}: expected a mapping, or use env.KEY=VALUE")
        env_over = {**given, **env_over}
    return resolve_config(
        args.algo,
        args.env,
        seed=args.seed,
        hp=hp_over,
        env_kwargs=env_over,
        preset=args.preset,
        episodes=args.episodes,
        timesteps=args.timesteps,
        eval_every=args.eval_every,
    )


def resumed(args) -> tuple[RunConfig, Path]:
    """The config of the run `--resume` names, with a new budget if one is given."""
    given = [f"--{k.replace('_', '-')}" for k, v in vars(args).items()
             if k not in RESUME_FLAGS and v not in (None, [])]  # fmt: skip
    if given:
        raise InputError(f"--resume takes the run's own settings: drop {given[0]}")
    run_dir = args.resume
    config = read_config(run_dir)
    where = run_dir / CONFIG_FILE
    missing = [key for key in RESUME_FIELDS if key not in config]
    if missing:
        raise InputError(f"{where}: no {missing[0]} (not written by train.py?)")
    if args.episodes is not None or args.timesteps is not None:
        check_positive((("--episodes", args.episodes), ("--timesteps", args.timesteps)))
        config["budget"] = {"episodes": args.episodes, "timesteps": args.timesteps}
    budget = config["budget"]  # (read_config has checked its fields and the hyperparameters)
    if not isinstance(budget, dict) or all(budget.get(k) is None for k in Budget.KEYS):
        raise InputError(f"{where}: budget names neither episodes nor timesteps")
    return RunConfig.from_dict(config), run_dir


def make_run_dir(args, config: RunConfig) -> Path:
    if args.run_dir is None:
        return new_run_dir(
            Path("checkpoints") / envs.slug(config.env) / f"{config.algo}-s{config.seed}"
        )
    if args.run_dir.exists() and not args.run_dir.is_dir():
        raise InputError(f"--run-dir {args.run_dir}: exists and is not a directory")
    if args.run_dir.exists() and any(args.run_dir.iterdir()):
        raise InputError(f"--run-dir {args.run_dir}: exists and is not empty")
    try:
        args.run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--run-dir {args.run_dir}: cannot create ({exc.strerror})") from None
    return args.run_dir


class Announce(TrainingHooks):
    """Says on the terminal what is about to train, once everything is checked."""

    def on_start(self, learner, config: RunConfig, run_dir: Path | None, resumed_at) -> None:
        if resumed_at is None:
            print(f"training {config.algo} on {config.env} (seed {config.seed}) -> {run_dir}")
        else:
            where = "its last checkpoint" if resumed_at else "the start (it made no checkpoint)"
            print(f"resuming {config.algo} on {config.env} from {where} -> {run_dir}")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.resume is not None:
        config, run_dir = resumed(args)
    else:
        config = resolve(args)
        run_dir = lambda: make_run_dir(args, config)  # noqa: E731 (made once the run can start)
    result = run_training(
        config, run_dir, resume=args.resume is not None, hooks=[Announce()], progress=args.progress
    )
    default_dir = args.run_dir is None and args.resume is None
    return report(result, result.run_dir.parent.parent if default_dir else result.run_dir)


SCRIPT = Path(__file__).resolve().parents[2] / "train.py"  # the command line this module serves


def resume_command(run_dir: Path) -> str:
    """The command line that continues `run_dir`, with this interpreter and this script as the
    shell in the current directory reaches them (relative paths where they are below it)."""

    def shown(path: str | Path) -> str:
        path = os.path.abspath(path)
        relative = os.path.relpath(path)
        return shlex.quote(path if relative.startswith("..") else relative)

    return f"{shown(sys.executable)} {shown(SCRIPT)} --resume {shown(run_dir)}"


def report(result: RunResult, logdir: Path) -> int:
    """Print how the run ended: exit code 0, or 130 when Ctrl-C / SIGTERM stopped it (the last
    checkpoint is kept; a new run stopped before its first checkpoint leaves no run directory)."""
    if result.metrics is None:
        print("\ninterrupted before the first checkpoint: nothing kept")
        return 130
    if result.interrupted:
        print(f"\ninterrupted: kept the checkpoint of step {result.timesteps}")
        print(f"to continue it: {resume_command(result.run_dir)}")
    print("evaluation of the greedy policy:")
    print_metrics(result.metrics)
    print(f"tensorboard --logdir {logdir}")
    print(f"run: {result.run_dir}")
    return 130 if result.interrupted else 0

