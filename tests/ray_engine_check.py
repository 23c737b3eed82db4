"""benchmarks.engine on a local Ray, run by tests/test_engine.py inside a private network
namespace (only loopback up): a task whose worker dies once is retried, one whose worker always
dies and one that raises are reported as failed, and the others give their results. Prints one
JSON object of what it saw.

    python tests/ray_engine_check.py MARKER_DIR
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks import engine  # noqa: E402
from tests.engine_jobs import job  # noqa: E402
from tests.ray_sweep_check import on_loopback  # noqa: E402


def main(marker_dir: str) -> int:
    engine.start_engine(argparse.Namespace(engine="ray", quick=False), "tests.ray_engine_check")
    kinds = ["ok", "die-once", "die", "raise", "ok", "sockets"]
    jobs = [(kind, n, marker_dir) for n, kind in enumerate(kinds, start=1)]
    *results, sockets = engine.run_all(job, jobs, 2, "check")
    print(json.dumps({"results": results, "failed": engine.FAILED, "sockets": sockets,
                      "off_loopback": [a for a in sockets if not on_loopback(a)]}))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
