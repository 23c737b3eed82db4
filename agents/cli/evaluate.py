"""Score runs against their world's optimum, print a world's optimum, compare runs.

python evaluate.py RUN_DIR [--json] [--render FILE.png] [--gif FILE.gif] [--env maze:FILE]
python evaluate.py --optimum --env ENV [--json] [--render FILE.png] [--gif FILE.gif]
python evaluate.py --compare RUN_DIR... [--plot FILE.png [--log-steps]]
python evaluate.py RUN_DIR --export DIR [--format json|onnx]

`evaluate.py` at the top is this command's entry point; its parser and logic live here, so
tests and benchmarks call `main(argv)` without importing the script.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

import numpy as np

import envs
from agents.cli.common import Parser, print_metrics
from agents.runs.compare import CI_NOTE, aligned, group_runs, group_table, plot_groups
from agents.runs.resume import MAX_PROGRESS_BYTES
from agents.runs.run_config import EVAL_FILE, read_config
from agents.runs.training import load_run
from envs.evaluation import (
    declared,
    finite_world,
    optimal_costs,
    toward_goal,
    world_evaluator,
    world_optimum,
)
from envs.render import episode_gif, greedy_path, grid_rgb
from safeio import atomic
from safeio.errors import InputError
from safeio.reading import check_regular

CURVE_METRICS = ("eval/optimality_ratio", "eval/mean_reward", "eval/amplitude_deg")
X_KEY = "time/total_timesteps"


def build_parser() -> Parser:
    p = Parser(prog="evaluate.py", description=__doc__.splitlines()[0])
    p.add_argument("run_dir", nargs="?", type=Path, help="a run directory written by train.py")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--optimum", action="store_true", help="print the optimum of --env")
    p.add_argument(
        "--env", help="world spec for --optimum; with a RUN_DIR: play the run on that maze"
    )
    p.add_argument("--compare", nargs="+", type=Path, metavar="RUN_DIR", help="compare runs")
    p.add_argument(
        "--plot",
        type=Path,
        help="with --compare: the groups' mean curves, their 95%% intervals shaded, as a PNG",
    )
    p.add_argument("--log-steps", action="store_true", help="with --plot: a log step axis")
    p.add_argument(
        "--render",
        type=Path,
        help="mazes: a PNG of the maze with the policy's arrows; the swing: a GIF of an episode",
    )
    p.add_argument(
        "--gif",
        type=Path,
        metavar="FILE.gif",
        help="a GIF of one greedy episode: the agent walking its path (the swing: as --render)",
    )
    p.add_argument("--export", type=Path, metavar="DIR", help="write the policy for a controller")
    p.add_argument(
        "--best",
        action="store_true",
        help="score (or --export, --render) the run's best evaluated policy instead of its final",
    )
    p.add_argument(
        "--format",
        choices=("json", "onnx"),
        help="with --export: json (Q-tables, the default for them) or onnx (networks' default)",
    )
    return p


def save_png(path: Path, image: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    plt.imsave(buffer, image, format="png")
    atomic.write_bytes(path, buffer.getvalue())


def policy_arrows(env, actions: np.ndarray) -> dict:
    model = env.unwrapped.model
    return {model.cell(s): int(a) for s, a in enumerate(actions)}


PATH_STARTS = 4  # the greedy paths drawn: from the first starts of the world


def render_policy(path: Path, env, actions: np.ndarray) -> None:
    """The maze with the policy's arrows and its paths from (the first few of) the starts."""
    world = finite_world(env)
    if path.suffix.lower() != ".png":
        raise InputError(f"--render {path}: a maze is drawn as a .png")
    model, cap = env.unwrapped.model, env.unwrapped.max_episode_steps
    paths = [greedy_path(model, actions, s, cap) for s in model.starts[:PATH_STARTS]]
    save_png(path, grid_rgb(world.grid, arrows=policy_arrows(env, actions), paths=paths))


def render_gif(path: Path, config: dict, env, policy) -> None:
    """`--gif`: one greedy episode from the world's first start (a `mazes:` world: its first
    test maze), or the swing's `--render` GIF."""
    if path.suffix.lower() != ".gif":
        raise InputError(f"--gif {path}: name a .gif file")
    drawn = declared(env, "drawn_as")  # envs/kinds.py: "arrows", "test_mosaic" or "animation"
    if drawn == "test_mosaic":
        from envs.family_evaluation import first_test_episode

        grid, cells = first_test_episode(env, policy)
    elif drawn == "animation":
        return render_swing(path, config["env"], config.get("env_kwargs") or {}, policy)
    else:
        model, world = env.unwrapped.model, finite_world(env)
        actions = np.asarray(policy(np.arange(env.observation_space.n)))
        grid = world.grid
        cells = greedy_path(model, actions, model.starts[0], env.unwrapped.max_episode_steps)
    atomic.write_bytes(path, episode_gif(grid, cells))


def render_swing(path: Path, spec: str, env_kwargs: dict, policy) -> None:
    """A GIF of the last seconds of one episode of `policy` on the swing."""
    from envs.swing.animation import episode_gif

    if path.suffix.lower() != ".gif":
        raise InputError(f"--render {path}: the swing is animated as a .gif")
    env = envs.make_for_evaluation(spec, **env_kwargs, render_mode="rgb_array")
    atomic.write_bytes(path, episode_gif(env, policy))


def render_mazes(path: Path, env, policy) -> None:
    """The first 16 test mazes of a `mazes:` world with the policy's arrows (None: optimal)."""
    from envs.family_evaluation import mosaic

    if path.suffix.lower() != ".png":
        raise InputError(f"--render {path}: mazes are drawn as a .png")
    save_png(path, mosaic(env, policy))


def render(path: Path, config: dict, env, policy) -> None:
    drawn = declared(env, "drawn_as")
    if drawn == "test_mosaic":
        render_mazes(path, env, policy)
    elif drawn == "animation":
        render_swing(path, config["env"], config.get("env_kwargs") or {}, policy)
    else:
        n = env.observation_space.n
        render_policy(path, env, np.asarray(policy(np.arange(n))))


def show(result: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(result))
    else:
        print_metrics(result)


def cmd_export(args) -> int:
    from agents.export.export import export_run  # imports torch and onnx: only here

    config, env, learner = load_run(args.run_dir, args.best)
    for path in export_run(config, env, learner, args.export, args.format):
        print(f"wrote {path}")
    return 0


def cmd_score(args) -> int:
    config, env, learner = load_run(args.run_dir, args.best)
    if args.env:  # zero-shot on another maze (agents/runs/play_maze.py), or refused
        from agents.runs.play_maze import play_elsewhere

        metrics, world, policy = play_elsewhere(config, learner, args.env)
        config, env = {**config, "env": args.env, "env_kwargs": {}}, world
    else:
        policy = learner.policy()
        metrics = world_evaluator(env)(policy)
    if args.render and env is not None:
        render(args.render, config, env, policy)
    if args.gif and env is not None:
        render_gif(args.gif, config, env, policy)
    if not args.json:
        on = f" played on {args.env}" if args.env else ""
        print(f"{args.run_dir}: {config['algo']} on {config['env']} (seed {config['seed']}){on}")
    show(metrics, args.json)
    return 0


def optimal_policy(env):
    """An optimal policy of `env` for `render_gif`: None for a `mazes:` world (each test maze's
    BFS), the reference controller for the swing, else a table toward the goal."""
    drawn = declared(env, "drawn_as")
    if drawn == "test_mosaic":
        return None
    if drawn == "animation":
        from envs.swing import ReferenceController

        return ReferenceController(env.unwrapped.mode)
    model = env.unwrapped.model
    table = toward_goal(model, optimal_costs(model))
    return lambda states: table[np.asarray(states)]


def cmd_optimum(args) -> int:
    if not args.env:
        raise InputError("--optimum needs --env ENV")
    env = envs.make(args.env)
    result = world_optimum(env)
    drawn = declared(env, "drawn_as")
    if args.render and drawn == "test_mosaic":
        render_mazes(args.render, env, None)
    elif args.render and drawn == "animation":
        from envs.swing import ReferenceController

        render_swing(args.render, args.env, {}, ReferenceController(env.unwrapped.mode))
    elif args.render:
        model = env.unwrapped.model
        render_policy(args.render, env, toward_goal(model, optimal_costs(model)))
    if args.gif:
        render_gif(args.gif, {"env": args.env}, env, optimal_policy(env))
    if args.json:
        print(json.dumps(result))
    elif "starts" not in result:
        print_metrics(result)
    else:
        for i, start in enumerate(result["starts"]):
            extra = {k: v[i] for k, v in result.items() if k != "starts"}
            print(
                f"start {tuple(start)}: " + ", ".join(f"{k} {shown(v)}" for k, v in extra.items())
            )
    return 0


def shown(value) -> str:
    """A number as `%g`, a cell `[r, c]` as `(r, c)`."""
    return str(tuple(value)) if isinstance(value, list) else f"{value:g}"


def read_curves(run_dir: Path) -> dict[str, list[tuple[float, float]]]:
    """The evaluation curves of a run's progress.csv; InputError if it is not such a file."""
    path = Path(run_dir) / "progress.csv"
    check_regular(path, MAX_PROGRESS_BYTES, missing="missing (not a run directory?)")
    curves: dict[str, list[tuple[float, float]]] = {}
    try:
        with path.open(newline="", encoding="utf-8-sig") as f:
            reader = csv.DictReader(f)
            for row in reader:
                if not row.get(X_KEY):
                    continue
                for key in CURVE_METRICS:
                    if row.get(key):
                        point = _number(row[X_KEY], path, reader), _number(row[key], path, reader)
                        curves.setdefault(key, []).append(point)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(f"{path}: corrupt progress file ({exc.__class__.__name__})") from None
    return curves


def _number(text: str, path: Path, reader) -> float:
    try:
        return float(text)
    except ValueError:
        raise InputError(
            f"{path}:{reader.line_num}: {text[:40]!r} is not a number (corrupt progress file)"
        ) from None


MAX_EVAL_BYTES = 16 * 2**20  # an eval.json holds one evaluation's metrics: kilobytes


def read_eval(run_dir: Path) -> dict:
    """A run's eval.json: a JSON object (of at most MAX_EVAL_BYTES)."""
    path = Path(run_dir) / EVAL_FILE
    check_regular(path, MAX_EVAL_BYTES)
    try:
        result = json.loads(path.read_bytes())
    except (OSError, ValueError, RecursionError):
        raise InputError(f"{path}: missing or corrupt") from None
    if not isinstance(result, dict):
        raise InputError(f"{path}: corrupt (not a JSON object)")
    return result


def cmd_compare(args) -> int:
    rows, curves, configs = [], {}, {}
    for run_dir in args.compare:
        config = read_config(run_dir)
        result = read_eval(run_dir)
        rows.append((str(run_dir), config["algo"], config["env"], config["seed"], result))
        curves[str(run_dir)], configs[str(run_dir)] = read_curves(run_dir), config
        if args.plot and not curves[str(run_dir)]:
            raise InputError(
                f"{Path(run_dir) / 'progress.csv'}: no rows with {X_KEY} and an evaluation "
                "metric to plot"
            )
    keys = [
        k
        for k in (
            "optimality_ratio",
            "cost_ratio",
            "success_rate",
            "mean_return",
            "amplitude_deg",
            "timesteps",
            "best_at_step",
            "wall_seconds",
        )
        if k in with_best_step(rows[0][4])
    ]
    if args.json:
        print(
            json.dumps(
                [{"run": r, "algo": a, "env": e, "seed": s, **res} for r, a, e, s, res in rows]
            )
        )
    shown = [(r, a, e, s, with_best_step(res)) for r, a, e, s, res in rows]
    groups = group_runs([(r, configs[r], res, curves[r]) for r, _, _, _, res in shown])
    if not args.json:  # plain columns as wide as their widest cell: no name is cut
        table = [["run", "algo", "env", "seed", *keys]]
        table += [[r, a, e, str(s), *(_fmt(res.get(k)) for k in keys)] for r, a, e, s, res in shown]
        print("\n".join(["runs:", *aligned(table), "", f"groups ({CI_NOTE}):"]))
        print("\n".join(group_table(groups, keys)))
    if args.plot:
        plot_groups(args.plot, groups, CURVE_METRICS, args.log_steps)
    return 0


def with_best_step(result: dict) -> dict:
    """eval.json's metrics plus `best_at_step`, the step of the best evaluation (the first of
    equals: in a run that ends optimal, its first optimal evaluation)."""
    best = result.get("best")
    step = best.get("timesteps") if isinstance(best, dict) else None
    return result if step is None else {**result, "best_at_step": step}


def _fmt(value) -> str:
    return f"{value:.4f}" if isinstance(value, float) else str(value)


def check_output(flag: str, path: Path | None) -> None:
    """An output file must be writable where it is named: checked before any work is done."""
    if path is None:
        return
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise InputError(f"{flag} {path}: is a directory, name a file")
    if not folder.is_dir():
        raise InputError(f"{flag} {path}: no folder {folder} to write into")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{flag} {path}: folder {folder} is not writable")


# The flags each use of evaluate.py honours; any other given is refused, naming what it goes
# with. (`--env` with a RUN_DIR: agents/runs/play_maze.py refuses a run that cannot play it.)
MODE_FLAGS = {
    "--compare": {"compare", "plot", "json", "log_steps"},
    "--optimum": {"optimum", "env", "json", "render", "gif"},
    "--export": {"run_dir", "export", "format", "best"},
    "RUN_DIR": {"run_dir", "json", "render", "gif", "best", "env"},
}
GOES_WITH = {
    "run_dir": "scoring or --export (a RUN_DIR alone)",
    "json": "a RUN_DIR, --optimum or --compare (--export prints the files it writes)",
    "optimum": "--env ENV alone",
    "env": "--optimum, or a RUN_DIR to score (plays the run on that maze)",
    "compare": "runs alone",
    "plot": "--compare RUN_DIR... (it plots the compared runs' curves)",
    "render": "a RUN_DIR or --optimum --env ENV",
    "export": "a RUN_DIR",
    "gif": "a RUN_DIR or --optimum --env ENV",
    "best": "a RUN_DIR (its best policy)",
    "format": "--export DIR",
    "log_steps": "--compare RUN_DIR... --plot FILE",
}


def refuse_unused(args) -> None:
    """A flag the command cannot honour is an error, not silently ignored."""
    if args.compare:
        mode = "--compare"
    elif args.optimum:
        mode = "--optimum"
    elif args.run_dir is None:
        return  # main says what to give
    else:
        mode = "--export" if args.export else "RUN_DIR"
    used_by = {"RUN_DIR": "scoring a RUN_DIR"}.get(mode, mode)
    for name, value in vars(args).items():
        if value not in (None, False, []) and name not in MODE_FLAGS[mode]:
            flag = "RUN_DIR" if name == "run_dir" else f"--{name}"
            raise InputError(f"{flag} goes with {GOES_WITH[name]}: {used_by} does not use it")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    refuse_unused(args)
    if args.log_steps and not args.plot:
        raise InputError("--log-steps: --compare prints no curve; it goes with --plot FILE")
    check_output("--render", args.render)
    check_output("--plot", args.plot)
    check_output("--gif", args.gif)
    if args.compare:
        return cmd_compare(args)
    if args.optimum:
        return cmd_optimum(args)
    if args.run_dir is None:
        raise InputError("give a RUN_DIR, --optimum --env ENV, or --compare RUN_DIR...")
    if args.export:
        return cmd_export(args)
    if args.format:
        raise InputError("--format goes with --export DIR")
    return cmd_score(args)

