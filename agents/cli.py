"""What both CLIs share: one-line errors (exit 2, no traceback), `--hp` parsing, presets, and
run directories (config.yml, eval.json)."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import yaml

import envs
from agents.base import Budget
from agents.presets import Loader as YamlLoader
from agents.presets import evaluate_formulas, resolve_preset
from envs.validate import Rule, check, shown
from safeio.errors import InputError

ROOT = Path(__file__).resolve().parent.parent
CONFIG_FILE = "config.yml"
EVAL_FILE = "eval.json"
MAX_RUN_DIRS = 100_000  # base, base-1, ... base-99999
MAX_CONFIG_BYTES = 1 << 20
# Preset keys that configure the run rather than the learner.
RUN_KEYS = (
    "n_episodes", "n_timesteps", "eval_every", "stop_at_optimal", "max_seconds", "env_kwargs",
)  # fmt: skip


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one `error:` line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        fail(message)


def fail(message: str) -> NoReturn:
    # One line whatever the message holds (a value or a library's text with newlines in it).
    print(f"error: {' '.join(str(message).splitlines())}", file=sys.stderr)
    sys.exit(2)


def run_main(main: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    """Run a CLI main, turning InputError into the one-line error contract."""
    try:
        return main(argv)
    except InputError as exc:
        fail(str(exc))
    except KeyboardInterrupt:  # Ctrl-C (or SIGTERM) outside training: no traceback
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # `evaluate.py ... | head`: the reader left; exit quietly as Unix tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


def run_script(main: Callable[[list[str] | None], int]) -> NoReturn:
    """A CLI's `__main__`: `run_main` with Ctrl-C and SIGTERM (as schedulers send) raising
    KeyboardInterrupt, which the CLIs turn into a clean stop (exit 130). Once `main` is done both
    are ignored: Python's shutdown would give them back their default action, and a late Ctrl-C
    would then kill the finished process with -SIGINT instead of its exit code."""

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, interrupt)
    try:
        code = run_main(main)
    finally:
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)
    sys.exit(code)


def print_metrics(metrics: dict, file=None) -> None:
    """`metrics` as an aligned two-column list (the CLIs' output)."""
    file = file or sys.stdout  # looked up now, so redirect_stdout works
    width = max(len(k) for k in metrics)
    for key, value in metrics.items():
        shown = f"{value:.4f}" if isinstance(value, float) else str(value)
        if isinstance(value, dict):
            shown = ", ".join(f"{k}={v}" for k, v in value.items()) or "{}"
        print(f"  {key:<{width}}  {shown}", file=file)


def parse_hp(pairs: list[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    """`--hp key=value` (values read as YAML: 0.5, true, [64, 64]); `env.key=value` goes to the
    world's constructor. Returns (hyperparams, env_kwargs)."""
    hp: dict[str, Any] = {}
    env_kwargs: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key:
            raise InputError(f"--hp {pair!r}: expected key=value")
        try:  # Loader: safe_load's, but 1e-3 is a number (agents/presets.py)
            value = yaml.load(text, Loader=YamlLoader) if text else ""  # noqa: S506 (safe)
        except (yaml.YAMLError, ValueError, RecursionError):
            # not YAML, an integer of over 4300 digits (int() refuses it), nested too deeply:
            # the text as it is (a string, which the checks then refuse where it is no good)
            value = text
        if key.startswith("env."):
            env_kwargs[key[4:]] = value
        else:
            hp[key] = value
    return hp, env_kwargs


def load_preset(
    algo: str, env_spec: str, episodes: int | None = None, name: str | None = None
) -> dict[str, Any]:
    """The preset of `hyperparams/<algo>.yml` for a world, formulas computed (`agents.presets`:
    `default`, the world's kind, the rules its properties match, the exact spec, the named
    preset). `episodes` stands for `n_episodes` in the formulas (the preset's own if None)."""
    settings, _, _ = resolve_settings(algo, env_spec, {}, episodes, name)
    return settings


def resolve_settings(
    algo: str,
    env_spec: str,
    overrides: dict[str, Any],
    episodes: int | None = None,
    name: str | None = None,
) -> tuple[dict[str, Any], dict[str, str], dict[str, int]]:
    """Preset + `overrides` (`--hp`, world options under `env_kwargs`), formulas computed:
    (settings, {setting: the preset entry or `--hp` that set it}, the world's properties)."""
    properties = envs.world_properties(env_spec)
    preset, sources = resolve_preset(algo, env_spec, properties, name)
    settings = {**preset, **{k: v for k, v in overrides.items() if k != "env_kwargs"}}
    sources.update({k: "--hp" for k in overrides if k != "env_kwargs"})
    env_over = overrides.get("env_kwargs") or {}
    if env_over or "env_kwargs" in preset:
        settings["env_kwargs"] = {**preset.get("env_kwargs", {}), **env_over}
    sources.update({f"env.{k}": "--hp" for k in env_over})
    if episodes is not None:
        settings["n_episodes"] = episodes
    settings = evaluate_formulas(settings, properties, sources)
    given = ("n_episodes",) if episodes is not None else ()  # --episodes: train.py checks it
    check_run_settings(algo, settings, sources, skip=given)
    return settings, sources, properties


# The run settings of a preset or `--hp` (RUN_KEYS), and what each may hold: 0 is not "the
# default" (null is), a string is not true.
RUN_RULES = {
    "n_episodes": Rule("int", 1, optional=True),
    "n_timesteps": Rule("int", 1, optional=True),
    "eval_every": Rule("int", 1, optional=True),
    "stop_at_optimal": Rule("bool"),
    "max_seconds": Rule("number", 0.0, low_open=True, optional=True),
    "env_kwargs": Rule("mapping"),
}


def check_run_settings(
    algo: str, settings: dict[str, Any], sources: dict[str, str], skip: tuple = ()
) -> None:
    """Each run setting by its rule (`RUN_RULES`), named by where it came from."""
    for key, rule in RUN_RULES.items():
        if key in settings and key not in skip:
            source = sources.get(key, "preset")
            where = "--hp " if source == "--hp" else f"hyperparams/{algo}.yml entry {source!r}: "
            check(f"{where}{key}", settings[key], rule)


def new_run_dir(base: Path) -> Path:
    """`base`, or `base-1`, `base-2`... the first that does not exist yet, made here. The
    making is the test (`mkdir` fails if another process made it first, even in the same
    microsecond), so two runs choosing at once get different directories."""
    try:
        base.parent.mkdir(parents=True, exist_ok=True)
        for n in range(MAX_RUN_DIRS):
            candidate = base if n == 0 else base.with_name(f"{base.name}-{n}")
            try:
                candidate.mkdir(exist_ok=False)
            except FileExistsError:
                continue
            return candidate
    except OSError as exc:
        raise InputError(f"{base.parent}: cannot make a run directory ({exc.strerror})") from None
    raise InputError(f"{base}: {MAX_RUN_DIRS} run directories of this name already; pass --run-dir")


def read_config(run_dir: Path) -> dict[str, Any]:
    path = Path(run_dir) / CONFIG_FILE
    if not Path(run_dir).is_dir():
        raise InputError(f"{run_dir}: no such run directory")
    if not path.is_file():
        raise InputError(f"{path}: missing (not a run directory?)")
    try:
        if path.stat().st_size > MAX_CONFIG_BYTES:
            raise InputError(f"{path}: corrupt config (over {MAX_CONFIG_BYTES} bytes)")
        config = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        # ValueError: an integer of over 4300 digits; RecursionError: nesting thousands deep
        raise InputError(f"{path}: corrupt config ({exc.__class__.__name__})") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror})") from None
    if not isinstance(config, dict) or not {"algo", "env", "seed"} <= set(config):
        raise InputError(f"{path}: corrupt config (needs algo, env, seed)")
    check_config(config, path)
    return config


# The fields `train.resolve` writes into config.yml, and what each may hold.
CONFIG_RULES = {
    "algo": Rule("str"),
    "env": Rule("str"),
    "env_kwargs": Rule("mapping"),
    "seed": Rule("int", 0, 2**32 - 1),
    "budget": Rule("mapping"),
    "eval_every": Rule("int", 1),
    "stop_at_optimal": Rule("bool"),
    "max_seconds": Rule("number", 0.0, low_open=True, optional=True),
    "hyperparams": Rule("mapping"),
    "preset": Rule("mapping"),
}
BUDGET_RULE = Rule("int", 1, optional=True)


def check_config(config: dict, path: Path) -> None:
    """config.yml's fields: only those `train.resolve` writes, each of its type; a wrong one
    is an InputError naming the file and the field."""
    from agents import ALGOS

    unknown = sorted(str(k) for k in set(config) - set(CONFIG_RULES))
    if unknown:
        raise InputError(
            f"{path}: unknown field {shown(unknown[0])} (known: {', '.join(CONFIG_RULES)})"
        )
    for key, value in config.items():
        check(f"{path}: {key}", value, CONFIG_RULES[key])
    if config["algo"] not in ALGOS:
        raise InputError(
            f"{path}: unknown algo {shown(config['algo'])} (known: {', '.join(ALGOS)})"
        )
    for key in ("env_kwargs", "hyperparams"):
        for name in config.get(key) or {}:
            if not isinstance(name, str):
                raise InputError(f"{path}: {key}: the key {shown(name)} is not a string")
    budget = config.get("budget") or {}
    extra = sorted(str(k) for k in set(budget) - set(Budget.KEYS))
    if extra:
        raise InputError(
            f"{path}: budget: unknown field {shown(extra[0])} (known: {', '.join(Budget.KEYS)})"
        )
    for key, value in budget.items():
        check(f"{path}: budget.{key}", value, BUDGET_RULE)
    if "hyperparams" in config:  # by the learner's own check, named by the file
        try:
            ALGOS[config["algo"]].check_hyperparams(config["hyperparams"])
        except InputError as exc:
            raise InputError(f"{path}: hyperparams: {str(exc).removeprefix('--hp ')}") from None
