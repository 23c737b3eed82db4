"""`make bench-quick`: every benchmark runs on a tiny budget and RESULTS-quick.md is rebuilt
from what they wrote (issue 9: part of the tests)."""

from __future__ import annotations

import json
import re
import subprocess
import time

import pytest

from benchmarks.report import BENCHMARKS, demoted
from tests.conftest import ROOT

RESULTS = ROOT / "benchmarks" / "results"


def test_bench_quick_runs_every_benchmark_and_gathers_them():
    started = time.time()
    result = subprocess.run(
        ["make", "-s", "bench-quick"], cwd=ROOT, capture_output=True, text=True, timeout=600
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
