"""What the CLIs (train.py, evaluate.py) share: one-line errors (exit 2, no traceback), Ctrl-C
and SIGTERM as a clean stop, `--hp` parsing, and the metrics' printout. What a run is and how
it is configured lives in the library: `agents.runs.run_config`, `agents.runs.training`."""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
from collections.abc import Callable
from typing import Any, NoReturn

import yaml

from agents.runs.presets import Loader as YamlLoader
from safeio.errors import InputError, did_you_mean


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one `error:` line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        fail(message + self.suggestion(message))

    def suggestion(self, message: str) -> str:
        """argparse's own errors with a "did you mean": an unknown choice (`--algo qq`) or flag."""
        choice = re.search(r"invalid choice: '(.*?)' \(choose from (.*)\)$", message)
        if choice:
            return did_you_mean(choice[1], re.findall(r"'(.*?)'", choice[2]))
        flags = re.match(r"unrecognized arguments: (-\S+)", message)
        if flags:
            return did_you_mean(flags[1].partition("=")[0], self._option_string_actions)
        return ""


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
        try:  # Loader: safe_load's, but 1e-3 is a number (agents/runs/presets.py)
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
