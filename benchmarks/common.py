"""What every benchmark script shares: where results go, and the targets file beside each
report that `benchmarks/report.py` gathers into RESULTS.md.

A benchmark writes `results/<name>.md` (its full report) and `results/<name>.json`:
`{"name", "command", "seconds", "targets": [{"what", "target", "measured", "met"}], ...}` plus
any data the summary tables of RESULTS.md read (e.g. `"seed001"`). `--quick` runs write
`<name>-quick.*` (git-ignored).
"""

from __future__ import annotations

import json
import os
import platform
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from safeio import atomic

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "benchmarks" / "results"


@dataclass
class Target:
    """One claim a benchmark checks: what, the target, what it measured, and whether it met it
    (None where the benchmark only reports)."""

    what: str
    target: str
    measured: str
    met: bool | None


def results_path(name: str, quick: bool, suffix: str) -> Path:
    return RESULTS / f"{name}{'-quick' if quick else ''}{suffix}"


def run_command(argv: list[str], run_dir: Path | None = None, hooks: Sequence = ()):
    """`python train.py ARGV` as a library call: the configuration train.py resolves for that
    command line, trained by `agents.runs.training.run_training` into `run_dir` (made afresh) or in
    memory (None). Returns its `RunResult`."""
    import shutil

    from agents.cli import train
    from agents.runs.training import run_training

    config = train.resolve(train.build_parser().parse_args(argv))
    if run_dir is not None:
        shutil.rmtree(run_dir, ignore_errors=True)
        run_dir.mkdir(parents=True)
    return run_training(config, run_dir, hooks=hooks)


def write_results(
    name: str,
    quick: bool,
    markdown: str,
    targets: list[Target],
    command: str,
    seconds: float,
    **data,
) -> Path:
    """Write the report and its targets file (atomically); returns the report's path. Runs
    that failed on the way (`engine.FAILED`) are listed in both, with a target not met."""
    from benchmarks.engine import FAILED

    RESULTS.mkdir(parents=True, exist_ok=True)
    if FAILED:
        targets = [*targets, Target("runs that failed (the tables leave them out)", "none",
                                    f"{len(FAILED)} failed", False)]  # fmt: skip
        markdown += "\n\n## Failed runs\n\n" + "\n".join(f"- `{f}`" for f in FAILED)
        data["failed_runs"] = list(FAILED)
    record = {
        "name": name,
        "command": command,
        "seconds": round(seconds, 1),
        "load_average": loadavg(),
        "targets": [asdict(t) for t in targets],
        **data,
    }
    atomic.write_text(results_path(name, quick, ".json"), json.dumps(record, indent=1) + "\n")
    path = results_path(name, quick, ".md")
    atomic.write_text(path, markdown.rstrip("\n") + "\n")
    return path


def read_results(name: str, quick: bool) -> tuple[str | None, dict | None]:
    """(report Markdown, targets record) of a benchmark's last run, None where missing."""
    md, js = results_path(name, quick, ".md"), results_path(name, quick, ".json")
    text = md.read_text() if md.is_file() else None
    try:
        record = json.loads(js.read_text()) if js.is_file() else None
    except ValueError:
        record = None
    return text, record


def loadavg() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "unknown"


def machine_lines() -> list[str]:
    """The machine and library versions, as Markdown bullets."""
    from importlib.metadata import PackageNotFoundError, version

    versions = []
    for package in ("numpy", "gymnasium", "stable-baselines3", "torch", "numba", "pymunk",
                    "onnxruntime"):  # fmt: skip
        try:
            versions.append(f"{package} {version(package)}")
        except PackageNotFoundError:
            versions.append(f"{package} (not installed)")
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return [
        f"- CPU: {cpu}, {os.cpu_count()} cores",
        f"- Python {platform.python_version()} on {platform.system()} {platform.release()}",
        f"- {', '.join(versions)}",
    ]
