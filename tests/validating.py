"""The checks tests/test_validation.py and tests/test_validation_runs.py share: a command line
that must fail with exactly one `error:` line and no run directory, and one that must train."""

from __future__ import annotations

from pathlib import Path

import pytest

from agents.cli import train
from agents.cli.common import run_main

MAZE = "maze:regular-3x3"


def fails(capsys, tmp_path: Path, argv: list[str], expected: str = "") -> str:
    """Run train.py's main on `argv`: exit 2, one `error:` line (containing `expected`), no
    run directory. Returns the line."""
    run_dir = tmp_path / "run"
    with pytest.raises(SystemExit) as info:
        run_main(train.main, [*argv, "--run-dir", str(run_dir)])
    assert info.value.code == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    assert expected in lines[0], lines[0]
    assert not run_dir.exists()
    return lines[0]


def trains(tmp_path: Path, argv: list[str]) -> Path:
    run_dir = tmp_path / "run"
    assert run_main(train.main, [*argv, "--run-dir", str(run_dir)]) == 0
    assert (run_dir / "eval.json").is_file()
    return run_dir


def hp(*pairs: str) -> list[str]:
    return ["--hp", *pairs]
