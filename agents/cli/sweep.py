"""Search hyperparameters: `python sweep.py --algo q --env maze:random-10x10 --trials 20`.

Optuna's TPE sampler proposes settings; Ray Tune runs the trials on a local Ray (or a cluster:
`--address`), each trial the world's preset plus its settings over `--seeds` seeds, each seed a
normal run directory; a pruner stops trials whose evaluation curve falls behind. Writes
`sweeps/<name>/`: the trials, `best.yml` (a preset entry), `summary.md`, plots; its last stdout
line is `sweep: <directory>`. `--resume sweeps/<name>` continues an interrupted sweep.

`sweep.py` at the top is this command's entry point; its parser and logic live here, so
tests and benchmarks call `main(argv)` without importing the script.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import envs
from agents import ALGOS
from agents.cli.common import Parser, parse_hp
from agents.runs.run_config import check_positive, new_run_dir
from agents.sweeps.search_space import parse_dimension, read_space
from agents.sweeps.sweep import OBJECTIVES, PRUNERS, SWEEP_FILE, SweepConfig, check_sweep, run_sweep
from agents.sweeps.sweep_report import write_report
from envs.kinds import KINDS
from safeio.atomic import write_yaml
from safeio.errors import InputError
from safeio.reading import read_yaml

MAX_SWEEP_BYTES = 1 << 20
TUNING_SEED = 500  # the first seed sweeps train with; reports use others (benchmarks/holdout.py)


def build_parser() -> Parser:
    p = Parser(prog="sweep.py", description=__doc__.splitlines()[0])
    p.add_argument("--algo", choices=sorted(ALGOS), help="the learner (required unless --resume)")
    p.add_argument("--env", help=f"world spec (default {envs.DEFAULT_ENV})")
    p.add_argument("--trials", type=int, help="trials to run (default 20)")
    p.add_argument("--seeds", type=int, help="seeds per trial (default 3)")
    p.add_argument("--seed", type=int,
                   help=f"the first of the seeds (default {TUNING_SEED}, the tuning seeds)")
    p.add_argument("--space", type=Path,
                   help="search space YAML (default hyperparams/spaces/ALGO.yml)")
    p.add_argument("--objective", choices=list(OBJECTIVES),
                   help="what a trial is judged by (default final)")
    budget = p.add_mutually_exclusive_group()
    budget.add_argument("--episodes", type=int, help="episode budget of each run")
    budget.add_argument("--timesteps", type=int, help="environment-step budget of each run")
    p.add_argument("--hp", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="fixed settings on top of the preset (env.KEY=VALUE: world options)")
    p.add_argument("--address", help="a Ray cluster (auto, or HOST:PORT); default: a local Ray")
    p.add_argument("--cpus", type=int, help="CPUs of the local Ray (default: all)")
    p.add_argument("--concurrent", type=int, help="trials at once (default: Ray's CPUs)")
    p.add_argument("--pruner", choices=PRUNERS, help="default asha")
    p.add_argument("--name", help="sweeps/NAME (default ALGO-ENV, numbered when taken)")
    p.add_argument("--resume", type=Path, metavar="SWEEP_DIR", help="continue a stopped sweep")
    return p  # fmt: skip


# A new sweep's defaults. (None in the parser, so that --resume, which continues the sweep's
# own settings, can refuse any of them given.)
NEW_SWEEP_DEFAULTS = {"trials": 20, "seeds": 3, "seed": TUNING_SEED, "objective": "final",
                      "concurrent": 0, "pruner": "asha"}  # fmt: skip


def new_sweep(args) -> SweepConfig:
    if args.algo is None:
        raise InputError("--algo is required (or --resume SWEEP_DIR)")
    for key, value in NEW_SWEEP_DEFAULTS.items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    check_positive((("--trials", args.trials), ("--seeds", args.seeds)))
    if not 0 <= args.seed < 2**32 - args.seeds:
        raise InputError(f"--seed {args.seed}: must be an integer from 0 to 2**32 - --seeds")
    env = envs.DEFAULT_ENV if args.env is None else absolute_spec(args.env)
    hp, env_kwargs = parse_hp(args.hp)
    space = read_space(args.algo, args.space)
    if args.name is not None and (not args.name or "/" in args.name or args.name.startswith(".")):
        raise InputError(f"--name {args.name!r}: a plain directory name")
    base = Path("sweeps") / (args.name or f"{args.algo}-{envs.slug(env)}")
    sweep = SweepConfig(
        algo=args.algo, env=env, trials=args.trials,
        seeds=tuple(range(args.seed, args.seed + args.seeds)), objective=args.objective,
        space=space, directory=base, hp=hp, env_kwargs=env_kwargs, episodes=args.episodes,
        timesteps=args.timesteps, concurrent=args.concurrent, pruner=args.pruner,
    )  # fmt: skip
    check_sweep(sweep)
    directory = new_run_dir(base)  # made only once everything is checked
    return SweepConfig(**{**sweep.__dict__, "directory": directory})


def absolute_spec(spec: str) -> str:
    """`maze:FILE` with FILE relative to here made absolute: Ray's workers start elsewhere."""
    kind, sep, rest = spec.partition(":")
    if sep and kind in KINDS and KINDS[kind].argument_is_file and Path(rest).exists():
        return f"{kind}:{Path(rest).resolve()}"
    return spec


def resumed(args) -> SweepConfig:
    given = [k for k in ("algo", "env", "space", "episodes", "timesteps", "name",
                         *NEW_SWEEP_DEFAULTS) if getattr(args, k) is not None]
    given += ["hp"] if args.hp else []  # fmt: skip
    if given:
        raise InputError(f"--resume continues the sweep as it was: drop --{given[0]}")
    path = args.resume / SWEEP_FILE
    if not path.is_file():
        raise InputError(f"{path}: missing (not a sweep's directory?)")
    doc = read_yaml(path, MAX_SWEEP_BYTES, "not a sweep's settings")
    try:
        doc["space"] = {k: parse_dimension(f"{path}: space: {k}", v)
                        for k, v in doc["space"].items()}  # fmt: skip
        sweep = SweepConfig(**{**doc, "seeds": tuple(doc["seeds"]), "directory": args.resume})
    except (TypeError, KeyError, AttributeError) as exc:
        raise InputError(f"{path}: not a sweep's settings ({exc.__class__.__name__})") from None
    check_sweep(sweep)
    return sweep


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.address and args.cpus is not None:
        raise InputError("--cpus: sizes the local Ray; a cluster (--address) has its own CPUs")
    sweep = resumed(args) if args.resume is not None else new_sweep(args)
    if args.resume is None:
        write_yaml(sweep.directory / SWEEP_FILE, sweep.as_dict())
    import ray

    os.environ.setdefault("TUNE_DISABLE_AUTO_CALLBACK_LOGGERS", "1")  # (agents/sweeps/sweep.py's)
    if args.address:
        ray.init(address=args.address, log_to_driver=False)
    else:
        ray.init(num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
    try:
        what = "continuing" if args.resume else "sweeping"
        print(f"{what} {sweep.algo} on {sweep.env}: {sweep.trials} trials x {len(sweep.seeds)} "
              f"seeds, objective {sweep.objective} -> {sweep.directory}")  # fmt: skip
        trials, interrupted = run_sweep(sweep)
    finally:
        ray.shutdown()
    command = "python sweep.py " + " ".join(sys.argv[1:] if argv is None else argv)
    best = write_report(sweep, trials, command)
    print(f"summary: {sweep.directory / 'summary.md'}")
    print(f"best: {best}" if best else "best: none (no trial completed)")
    print(f"sweep: {sweep.directory}")
    done = sum(t.status == "completed" for t in trials)
    if interrupted:  # Ctrl-C stopped it: Tune ends the running trials and returns
        print(f"stopped with {done} of {sweep.trials} trials completed: "
              f"python sweep.py --resume {sweep.directory}")  # fmt: skip
        return 130
    return 0

