"""What both CLIs share: one-line errors (exit 2, no traceback), `--hp` parsing, presets, and
run directories (config.yml, eval.json)."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, NoReturn

import yaml

import envs
from agents.presets import evaluate_formulas, resolve_preset
from envs import atomic
from envs.errors import InputError

ROOT = Path(__file__).resolve().parent.parent
CONFIG_FILE = "config.yml"
EVAL_FILE = "eval.json"
# Preset keys that configure the run rather than the learner.
RUN_KEYS = (
    "n_episodes", "n_timesteps", "eval_every", "stop_at_optimal", "max_seconds", "env_kwargs",
)  # fmt: skip


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one `error:` line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        fail(message)


def fail(message: str) -> NoReturn:
    print(f"error: {message}", file=sys.stderr)
    sys.exit(2)


def run_main(main: Callable[[list[str] | None], int], argv: list[str] | None = None) -> int:
    """Run a CLI main, turning InputError into the one-line error contract."""
    try:
        return main(argv)
    except InputError as exc:
        fail(str(exc))
    except BrokenPipeError:
        # `evaluate.py ... | head`: the reader left; exit quietly as Unix tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


def parse_hp(pairs: list[str]) -> tuple[dict[str, Any], dict[str, Any]]:
    """`--hp key=value` (values read as YAML: 0.5, true, [64, 64]); `env.key=value` goes to the
    world's constructor. Returns (hyperparams, env_kwargs)."""
    hp: dict[str, Any] = {}
    env_kwargs: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key:
            raise InputError(f"--hp {pair!r}: expected key=value")
        try:
            value = yaml.safe_load(text) if text else ""
        except yaml.YAMLError:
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
    return evaluate_formulas(settings, properties, sources), sources, properties


def new_run_dir(base: Path) -> Path:
    """`base`, or `base-1`, `base-2`... the first that does not exist yet."""
    candidate, n = base, 0
    while candidate.exists():
        n += 1
        candidate = base.with_name(f"{base.name}-{n}")
    candidate.mkdir(parents=True)
    return candidate


def write_yaml(path: Path, data: dict) -> None:
    atomic.write_text(path, yaml.safe_dump(data, sort_keys=False))


def write_json(path: Path, data: dict) -> None:
    atomic.write_text(path, json.dumps(data, indent=2) + "\n")


def read_config(run_dir: Path) -> dict[str, Any]:
    path = Path(run_dir) / CONFIG_FILE
    if not Path(run_dir).is_dir():
        raise InputError(f"{run_dir}: no such run directory")
    if not path.is_file():
        raise InputError(f"{path}: missing (not a run directory?)")
    try:
        config = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: corrupt config ({exc.__class__.__name__})") from None
    if not isinstance(config, dict) or not {"algo", "env", "seed"} <= set(config):
        raise InputError(f"{path}: corrupt config (needs algo, env, seed)")
    return config
