"""Train a learner on a world: `python train.py --algo q --env maze:random-10x10`.

Writes a run directory (config.yml, the model, progress.csv, TensorBoard events, eval.json),
prints the evaluation, and as its last stdout line `run: <run directory>`.
"""

from __future__ import annotations

import signal
import sys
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
    resolve_settings,
    run_main,
    write_json,
    write_yaml,
)
from agents.monitor import TrainingMonitor
from envs.errors import InputError
from envs.evaluation import world_evaluator

DEFAULT_EVAL_EVERY = 1000


def build_parser() -> Parser:
    p = Parser(prog="train.py", description=__doc__.splitlines()[0])
    p.add_argument("--algo", required=True, choices=sorted(ALGOS), help="the learner")
    p.add_argument("--env", default=envs.DEFAULT_ENV, help="world spec, e.g. maze:random-10x10")
    budget = p.add_mutually_exclusive_group()
    budget.add_argument("--episodes", type=int, help="episode budget")
    budget.add_argument("--timesteps", type=int, help="environment-step budget")
    p.add_argument("--seed", type=int, default=0, help="0 to 2**32 - 1")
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
    return p


def resolve(args) -> dict:
    """Preset + overrides -> the fully resolved configuration (validated, nothing written)."""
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
    for name, value in (
        ("--episodes", episodes),
        ("--timesteps", timesteps),
        ("--eval-every", args.eval_every),
    ):
        if value is not None and (not isinstance(value, int) or value < 1):
            raise InputError(f"{name} {value}: must be a positive integer")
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


def stop_on_sigterm() -> None:
    """`kill` (SIGTERM, as schedulers send) stops a run as cleanly as Ctrl-C does."""

    def handler(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, handler)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    config = resolve(args)
    env = envs.make(config["env"], **config["env_kwargs"])
    learner = build_learner(config, env)
    evaluate = world_evaluator(envs.make_for_evaluation(config["env"], **config["env_kwargs"]))

    if args.run_dir is not None:
        if args.run_dir.exists() and not args.run_dir.is_dir():
            raise InputError(f"--run-dir {args.run_dir}: exists and is not a directory")
        if args.run_dir.exists() and any(args.run_dir.iterdir()):
            raise InputError(f"--run-dir {args.run_dir}: exists and is not empty")
        args.run_dir.mkdir(parents=True, exist_ok=True)
        run_dir = args.run_dir
    else:
        run_dir = new_run_dir(
            Path("checkpoints") / envs.slug(config["env"]) / f"{config['algo']}-s{config['seed']}"
        )
    write_yaml(run_dir / CONFIG_FILE, config)
    print(f"training {config['algo']} on {config['env']} (seed {config['seed']}) -> {run_dir}")

    budget = Budget(**config["budget"])
    monitor = TrainingMonitor(
        run_dir,
        learner,
        evaluate,
        budget,
        config["eval_every"],
        stop_at_optimal=config["stop_at_optimal"],
        max_seconds=config["max_seconds"],
        progress=args.progress,
    )
    started = time.perf_counter()
    interrupted = False
    try:
        learner.learn(budget, monitor)
        monitor.close()
    except KeyboardInterrupt:
        # Ctrl-C or SIGTERM. Keep the last checkpoint (written atomically at the last
        # evaluation): the learner's in-memory state may be mid-update.
        interrupted = True
        monitor.bar.close()
        monitor.logger.close()
        if monitor.last_eval_step is None:
            learner.save(run_dir)
            monitor.last_eval_step, monitor.last_eval_episodes = monitor.timesteps, monitor.episodes
        learner.load(run_dir)
        print(f"\ninterrupted: kept the checkpoint of step {monitor.last_eval_step or 0}")
    metrics = evaluate(learner.policy())
    if monitor.best_metrics is None:  # stopped before its first evaluation
        monitor.keep_if_best(metrics)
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
    print(f"tensorboard --logdir {run_dir.parent.parent if args.run_dir is None else run_dir}")
    print(f"run: {run_dir}")
    return 130 if interrupted else 0


if __name__ == "__main__":
    stop_on_sigterm()
    sys.exit(run_main(main))
