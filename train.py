"""Train a learner on a world: `python train.py --algo q --env maze:random-10x10`.

Writes a run directory (config.yml, the model, progress.csv, TensorBoard events, eval.json),
prints the evaluation, and as its last stdout line `run: <run directory>`.
"""

from __future__ import annotations

import signal
import sys

if __name__ == "__main__":  # Ctrl-C while the libraries load: exit 130, no traceback
    signal.signal(signal.SIGINT, lambda signum, frame: sys.exit(130))

import shutil
import time
from pathlib import Path

import envs
from agents import ALGOS, Budget
from agents.cli import (
    CONFIG_FILE,
    EVAL_FILE,
    RUN_KEYS,
    Parser,
    new_run_dir,
    parse_hp,
    read_config,
    resolve_settings,
    run_script,
)
from agents.monitor import TrainingMonitor
from agents.resume import resumed_logger
from envs.evaluation import world_evaluator
from safeio.atomic import write_json, write_yaml
from safeio.errors import InputError

DEFAULT_EVAL_EVERY = 1000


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
        "--eval-every",
        type=int,
        help=f"env steps between evaluations (default: the preset's, else {DEFAULT_EVAL_EVERY})",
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
# must hold every field `resolve` writes.
RESUME_FLAGS = ("resume", "episodes", "timesteps", "progress")
RESUME_FIELDS = ("algo", "env", "env_kwargs", "seed", "budget", "eval_every", "stop_at_optimal",
                 "max_seconds", "hyperparams")  # fmt: skip


def check_positive(pairs) -> None:
    """Each (flag, value) given (not None) must be a positive integer."""
    for name, value in pairs:
        if value is not None and (not isinstance(value, int) or value < 1):
            raise InputError(f"{name} {value}: must be a positive integer")


def resolve(args) -> dict:
    """Preset + overrides -> the fully resolved configuration (validated, nothing written)."""
    if args.algo is None:
        raise InputError("--algo is required (or --resume RUN_DIR)")
    args.seed = 0 if args.seed is None else args.seed
    args.env = envs.DEFAULT_ENV if args.env is None else args.env
    if not 0 <= args.seed < 2**32:
        raise InputError(f"--seed {args.seed}: must be an integer from 0 to 2**32 - 1")
    hp_over, env_over = parse_hp(args.hp)
    if "env_kwargs" in hp_over:  # --hp env_kwargs={...}: merged, env.KEY=VALUE winning
        given = hp_over.pop("env_kwargs")
        if not isinstance(given, dict):
            raise InputError(f"--hp env_kwargs={given}: expected a mapping, or use env.KEY=VALUE")
        env_over = {**given, **env_over}
    settings, sources, properties = resolve_settings(
        args.algo, args.env, {**hp_over, "env_kwargs": env_over}, args.episodes, args.preset
    )
    env_kwargs = settings.get("env_kwargs", {})
    hyperparams = {k: v for k, v in settings.items() if k not in RUN_KEYS}
    episodes, timesteps = args.episodes, args.timesteps
    if episodes is None and timesteps is None:
        episodes, timesteps = settings.get("n_episodes"), settings.get("n_timesteps")
    check_positive(
        (("--episodes", episodes), ("--timesteps", timesteps), ("--eval-every", args.eval_every))
    )
    if args.episodes is not None:
        sources["n_episodes"] = "--episodes"
    if args.timesteps is not None:
        sources["n_timesteps"] = "--timesteps"
    if args.eval_every is not None:
        sources["eval_every"] = "--eval-every"
    eval_every = args.eval_every or settings.get("eval_every") or DEFAULT_EVAL_EVERY
    if not isinstance(eval_every, int) or eval_every < 1:
        raise InputError(f"eval_every {eval_every}: must be a positive integer")
    max_seconds = settings.get("max_seconds")
    if max_seconds is not None and (not isinstance(max_seconds, int | float) or max_seconds <= 0):
        raise InputError(f"--hp max_seconds={max_seconds}: must be a positive number of seconds")
    ALGOS[args.algo].check_hyperparams(hyperparams)
    return {
        "algo": args.algo,
        "env": args.env,
        "env_kwargs": env_kwargs,
        "seed": args.seed,
        "budget": {"episodes": episodes, "timesteps": timesteps},
        "eval_every": int(eval_every),
        "stop_at_optimal": bool(settings.get("stop_at_optimal", False)),
        "max_seconds": max_seconds,
        "hyperparams": {**ALGOS[args.algo].default_hyperparams, **hyperparams},
        # Which preset entry (or --hp) chose each setting, and the world's properties the
        # entries matched on (agents/presets.py).
        "preset": {"name": args.preset, "sources": sources, "world": properties},
    }


def build_learner(config: dict, env):
    """The learner of a resolved config; a hyperparameter of the wrong type is an InputError."""
    try:
        return ALGOS[config["algo"]](env, config["hyperparams"], config["seed"])
    except InputError:
        raise
    except (TypeError, ValueError) as exc:
        raise InputError(f"--algo {config['algo']}: bad hyperparameter value ({exc})") from None


def print_metrics(metrics: dict, file=None) -> None:
    file = file or sys.stdout  # looked up now, so redirect_stdout works
    width = max(len(k) for k in metrics)
    for key, value in metrics.items():
        shown = f"{value:.4f}" if isinstance(value, float) else str(value)
        if isinstance(value, dict):
            shown = ", ".join(f"{k}={v}" for k, v in value.items()) or "{}"
        print(f"  {key:<{width}}  {shown}", file=file)


def resumed(args) -> tuple[dict, Path]:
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
    return config, run_dir


def make_run_dir(args, config: dict) -> Path:
    if args.run_dir is None:
        return new_run_dir(
            Path("checkpoints") / envs.slug(config["env"]) / f"{config['algo']}-s{config['seed']}"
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


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    config, run_dir = resumed(args) if args.resume is not None else (resolve(args), None)
    env = envs.make(config["env"], **config["env_kwargs"])
    learner = build_learner(config, env)
    evaluate = world_evaluator(envs.make_for_evaluation(config["env"], **config["env_kwargs"]))
    budget = Budget(**config["budget"])
    state, logger = None, None
    if run_dir is not None:  # --resume: the checkpoint, or a fresh start if the run made none
        if (run_dir / learner.checkpoint_file).exists():
            state = learner.resume(run_dir)
        logger = resumed_logger(run_dir, state["monitor"]["timesteps"] if state else 0)
        write_yaml(run_dir / CONFIG_FILE, config)  # (a new budget)
        where = "its last checkpoint" if state else "the start (it made no checkpoint)"
        print(f"resuming {config['algo']} on {config['env']} from {where} -> {run_dir}")
    else:
        run_dir = make_run_dir(args, config)
    try:
        if args.resume is None:
            write_yaml(run_dir / CONFIG_FILE, config)
            print(
                f"training {config['algo']} on {config['env']} (seed {config['seed']}) -> {run_dir}"
            )
        monitor = TrainingMonitor(
            run_dir,
            learner,
            evaluate,
            budget,
            config["eval_every"],
            stop_at_optimal=config["stop_at_optimal"],
            max_seconds=config["max_seconds"],
            progress=args.progress,
            logger=logger,
        )
    except KeyboardInterrupt:
        if args.resume is None:  # nothing learned yet: leave no run directory
            shutil.rmtree(run_dir, ignore_errors=True)
        raise
    if state is not None:
        monitor.restore(state["monitor"], run_dir)
    default_dir = args.run_dir is None and args.resume is None
    logdir = run_dir.parent.parent if default_dir else run_dir  # all the world's runs
    return train(learner, monitor, evaluate, run_dir, args.resume is None, logdir)


def train(
    learner, monitor: TrainingMonitor, evaluate, run_dir: Path, new_run: bool, logdir: Path
) -> int:
    """Learn within the monitor's budget, write eval.json, print the evaluation: exit code 0,
    or 130 when Ctrl-C / SIGTERM stopped it (the last checkpoint is kept; a new run stopped
    before its first checkpoint leaves no run directory)."""
    started = time.perf_counter()
    interrupted = False
    try:
        if not (monitor.stop or monitor.budget.exhausted(monitor.episodes, monitor.timesteps)):
            learner.learn(monitor.budget, monitor)
        monitor.close()
    except KeyboardInterrupt:
        # Ctrl-C or SIGTERM. Keep the last checkpoint (written atomically at the last
        # evaluation): the learner's in-memory state may be mid-update.
        interrupted = True
        monitor.abort()
        if monitor.last_eval_step is None:  # before the first checkpoint: nothing learned
            if new_run:
                shutil.rmtree(run_dir, ignore_errors=True)
            print("\ninterrupted before the first checkpoint: nothing kept")
            return 130
        learner.load(run_dir)
        print(f"\ninterrupted: kept the checkpoint of step {monitor.last_eval_step}")
    metrics = evaluate(learner.policy())
    result = {
        **metrics,
        "timesteps": monitor.last_eval_step if interrupted else monitor.timesteps,
        "episodes": monitor.last_eval_episodes if interrupted else monitor.episodes,
        "wall_seconds": round(time.perf_counter() - started, 3),
        "interrupted": interrupted,
        # The best evaluated policy (best_qtable.npz, best_model.zip, best_genome.npz), at
        # the step and episode of its evaluation: `evaluate.py RUN --best` scores it.
        "best": monitor.best_metrics,
    }
    write_json(run_dir / EVAL_FILE, result)
    print("evaluation of the greedy policy:")
    print_metrics(metrics)
    print(f"tensorboard --logdir {logdir}")
    print(f"run: {run_dir}")
    return 130 if interrupted else 0


if __name__ == "__main__":
    run_script(main)
