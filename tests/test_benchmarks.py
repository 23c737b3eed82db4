"""`make bench-quick`: every benchmark runs on a tiny budget and RESULTS-quick.md is rebuilt
from what they wrote (issue 9: part of the tests)."""

from __future__ import annotations

import json
import re
import subprocess
import time

import pytest

from benchmarks.registry import BENCHMARKS, HELPERS, NAMES
from benchmarks.report import demoted
from tests.conftest import HANG_CEILING_S, ROOT

RESULTS = ROOT / "benchmarks" / "results"


def test_bench_quick_runs_every_benchmark_and_gathers_them():
    started = time.time()
    result = subprocess.run(
        ["make", "-s", "bench-quick"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=HANG_CEILING_S,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    report = (ROOT / "benchmarks" / "RESULTS-quick.md").read_text()
    for name, title, _ in BENCHMARKS:
        record_path = RESULTS / f"{name}-quick.json"
        assert record_path.stat().st_mtime >= started - 1, f"{name} did not rerun"
        record = json.loads(record_path.read_text())
        assert record["name"] == name and record["seconds"] > 0
        for target in record["targets"]:
            assert set(target) == {"what", "target", "measured", "met"}
        assert f"## {title}" in report
    assert "Not run yet" not in report
    # Every picture a report links is there.
    for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", report):
        assert (ROOT / "benchmarks" / link).is_file(), link


def has_main(path) -> bool:
    """Whether a module runs as a command: an `if __name__ == "__main__":` at its top level."""
    import ast

    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Compare):
            names = {getattr(x, "id", None) for x in [node.test.left, *node.test.comparators]}
            values = {getattr(x, "value", None) for x in node.test.comparators}
            if "__name__" in names and "__main__" in values:
                return True
    return False


def test_has_main_reads_the_main_guard():
    from pathlib import Path

    assert has_main(Path(__file__).parents[1] / "benchmarks" / "report.py")
    assert not has_main(Path(__file__).parents[1] / "benchmarks" / "common.py")


def test_every_benchmark_command_is_registered_once_or_a_named_helper():
    """benchmarks/registry.py is the one list (issue 39): every module of benchmarks/ with a
    command line is a benchmark there or a helper with its reason, none both, none stale; the
    Makefile's list is the registry's."""
    commands = {p.stem for p in (ROOT / "benchmarks").glob("*.py") if has_main(p)}
    assert len(NAMES) == len(set(NAMES))
    assert not set(NAMES) & set(HELPERS)
    assert commands == set(NAMES) | set(HELPERS), (commands ^ (set(NAMES) | set(HELPERS)))
    for name in NAMES:  # a benchmark has a --quick run for make bench-quick
        assert "--quick" in (ROOT / "benchmarks" / f"{name}.py").read_text(), name
    made = subprocess.run(
        ["make", "-s", "--no-print-directory", "-n", "bench"],
        cwd=ROOT, capture_output=True, text=True, timeout=HANG_CEILING_S,
    )  # fmt: skip
    assert made.returncode == 0, made.stderr
    assert " ".join(NAMES) in made.stdout
    makefile = (ROOT / "Makefile").read_text()
    assert "BENCHMARKS := $(shell $(PYTHON) -m benchmarks.registry)" in makefile


def test_report_points_relative_links_into_results():
    text = "# Title\n![plot](curve.png) [doc](https://x.org/a) [up](../README.md)"
    assert demoted(text, "results/") == (
        "## Title\n![plot](results/curve.png) [doc](https://x.org/a) [up](../README.md)"
    )


def test_swing_bearings_reads_half_swings_by_hand():
    """benchmarks/swing_bearings.py's readings of a list of half swings (time s, amplitude rad),
    against values worked out by hand."""
    import math

    from benchmarks.swing_bearings import amplitude_at, end_amplitude, half_time, settling_time

    deg = math.radians
    growing = [(t, deg(a)) for t, a in [(1, 1.0), (5, 4.0), (12, 9.0), (15, 9.6), (20, 10.0)]]
    # the mean of the half swings ending in the 10 s up to t: at 20 s those at 12, 15 and 20 s
    assert amplitude_at(growing, 20) == pytest.approx((9.0 + 9.6 + 10.0) / 3)
    assert amplitude_at(growing, 5) == pytest.approx((1.0 + 4.0) / 2)
    assert settling_time(growing, 20) == 12  # within 10% of 9.53 from 9.0 on (4.0 is not)
    dipping = [*growing[:3], (16, deg(7.0)), (20, deg(9.0))]  # mean 8.33; 7.0 leaves the band
    assert settling_time(dipping, 20) == 20
    decaying = [(t, deg(a)) for t, a in [(1, 29.0), (40, 16.0), (80, 15.0), (120, 9.0)]]
    assert half_time(decaying) == 80  # the first at or below 15 deg, half the 30-deg release
    assert half_time(decaying[:2]) is None and half_time([]) is None
    assert settling_time([], 20) is None
    over = [(1, deg(60.0)), (2, deg(100.0))]  # then round and round: no turning points
    assert end_amplitude(over, 30) == "loops"
    assert end_amplitude(growing, 20) == "9.5"


def test_generalization_report_reads_final_policies_and_curves():
    """The DVAE table takes each run's final policy and the median over seeds; the curve
    table the last evaluation at or before each mark."""
    from benchmarks.generalization import at_episodes, report

    def run(seed, size, final, curve, name=None, algo="ppo", extra=()):
        return {"name": name or f"ppo-{size}-s{seed}", "algo": algo, "size": size, "seed": seed,
                "episodes": 2000 if size == "11x11" else 3000, "extra": list(extra),
                "command": f"python train.py --algo {algo} --seed {seed}", "seconds": 60.0 * seed,
                "final": {"optimality_ratio": final, "success_rate": final,
                          "percent_of_optimal": 100 * final},
                "curve": curve, "train_pool": None}  # fmt: skip

    runs = [
        run(1, "11x11", 1.0, [(0, 0.0), (900, 0.5), (1900, 1.0)]),
        run(2, "11x11", 0.99, [(0, 0.0), (1100, 0.8)]),
        run(3, "11x11", 0.9, [(0, 0.0), (2000, 0.9)]),
        run(1, "21x21", 0.5, [(0, 0.0), (3000, 0.5)]),
        run(1, "11x11", 0.3, [(0, 0.1)], name="pool-10"),
        run(1, "11x11", 0.2, [(0, 0.1)], name="dqn-preset-11x11-s1", algo="dqn"),
    ]
    assert at_episodes(runs[0], 1000) == 0.5 and at_episodes(runs[0], 1899) == 0.5
    assert at_episodes(runs[1], 2000) == 0.8 and at_episodes(runs[0], -1) is None
    markdown, targets = report(runs, quick=False, seconds=60)
    assert "| 11x11 | 99.35% at 2,453 | 2,000 | 0.990 (1.000, 0.990, 0.900) |" in markdown
    first = targets[0]
    assert first.measured.startswith("99.00%") and first.met is False  # 99.0 < 99.5
    assert targets[1].met is True  # 3 minutes at most
    assert "| 10 | - | 0.300 |" in markdown and "--algo dqn --seed 1" in markdown
