"""`make bench-quick`: every benchmark runs on a tiny budget and RESULTS-quick.md is rebuilt
from what they wrote (issue 9: part of the tests)."""

from __future__ import annotations

import json
import re
import subprocess
import time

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
