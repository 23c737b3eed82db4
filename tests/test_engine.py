"""benchmarks.engine: a benchmark's runs as Ray tasks or worker processes; a run that fails is
reported and the benchmark goes on (issue 17)."""

from __future__ import annotations

import argparse
import json

import pytest

from benchmarks import common, engine
from tests.conftest import needs_loopback_namespace, run_on_loopback
from tests.engine_jobs import job


@pytest.fixture
def failures(monkeypatch):
    monkeypatch.setattr(engine, "FAILED", [])
    monkeypatch.setattr(engine, "ENGINE", "processes")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    return engine.FAILED


def test_processes_report_a_raising_run_and_give_the_others(failures, tmp_path):
    jobs = [("ok", 1, str(tmp_path)), ("raise", 2, str(tmp_path)), ("ok", 3, str(tmp_path))]
    assert engine.run_all(job, jobs, 2, "check") == [2, None, 6]
    assert len(failures) == 1 and "('raise', 2" in failures[0] and "job 2 is bad" in failures[0]
    assert engine.done([2, None, 6]) == [2, 6]


def test_failed_runs_go_into_the_report_with_a_target_not_met(failures, tmp_path, monkeypatch):
    monkeypatch.setattr(common, "RESULTS", tmp_path)
    failures.append("check: ('die', 3): WorkerCrashedError: the worker died")
    common.write_results("x", True, "# X", [], "python -m benchmarks.x", 1.0)
    record = json.loads((tmp_path / "x-quick.json").read_text())
    assert record["failed_runs"] == failures
    assert [t["met"] for t in record["targets"]] == [False]
    assert "## Failed runs" in (tmp_path / "x-quick.md").read_text()


@pytest.mark.parametrize(
    ("engine_flag", "quick", "chosen"),
    [(None, False, "ray"), (None, True, "processes"), ("processes", False, "processes"),
     ("ray", True, "ray")],
)  # fmt: skip
def test_full_runs_default_to_ray_and_quick_ones_to_processes(
    failures, monkeypatch, engine_flag, quick, chosen
):
    monkeypatch.setattr(engine, "reexec_on_loopback", lambda module: None)
    args = argparse.Namespace(engine=engine_flag, quick=quick)
    assert engine.start_engine(args, "benchmarks.x") == chosen == engine.ENGINE


@pytest.mark.ray
@needs_loopback_namespace
def test_on_ray_a_dead_worker_is_retried_and_a_failed_run_reported(tmp_path):
    """tests/ray_engine_check.py runs the jobs on a local Ray with only loopback up."""
    seen = run_on_loopback("ray_engine_check.py", tmp_path)
    assert seen["results"] == [2, 4, None, None, 10]  # job 2's worker died once: rerun
    assert [f.split(": ")[1][:10] for f in seen["failed"]] == ["('die', 3,", "('raise', "]
    assert seen["sockets"] and seen["off_loopback"] == []  # every Ray socket on 127.0.0.1
