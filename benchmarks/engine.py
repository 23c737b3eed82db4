"""Where a benchmark's independent runs execute: Ray tasks (a local Ray, or the cluster of
`RAY_ADDRESS`) or plain worker processes, with a progress bar; the same results either way
(every run is seeded), only the wall clock changes.

    --engine ray         every full benchmark's default: a local Ray with `--workers` CPUs, or
                         the cluster `RAY_ADDRESS` names (`ray start --head` / `--address`)
    --engine processes   a ProcessPoolExecutor of `--workers` (`--quick`'s default: a Ray
                         start costs more than a smoke test's runs)

Timing-sensitive measurements (benchmarks/speed.py, swing_speed.py) never come here: they run
one at a time in their own process and say so.

A run that fails does not stop the benchmark: `run_all` gives None in its place and `FAILED`
names it; `common.write_results` puts the list in the report and its JSON, with a target that
is then not met. On Ray a task whose worker dies is run again (twice at most) and fails only
after that or when it raises; with plain processes a dead worker breaks the pool, and it and
the runs still waiting are reported failed.

Ray on these machines binds to the external interface even when told 127.0.0.1; inside a
private network namespace with only loopback up (`unshare -n`, as root) it binds to 127.0.0.1.
So a benchmark that starts a local Ray runs itself again in one (`reexec_on_loopback`) where
it can; elsewhere (a laptop) Ray runs on the machine's own network as it would for the user.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ENGINES = ("ray", "processes")
INNER = "SWINGMAZE_ON_LOOPBACK"  # set in the re-run inside the private network namespace
ENGINE = "processes"  # run_all's engine in this process; set by start_engine
FAILED: list[str] = []  # the runs that failed, as "<what>: <job>: <why>"


def add_engine_flag(parser) -> None:
    parser.add_argument(
        "--engine", choices=ENGINES,
        help="where the runs execute: ray (a local Ray, or RAY_ADDRESS's cluster; the default) "
             "or processes (the default with --quick)",
    )  # fmt: skip


def start_engine(args, module: str) -> str:
    """Choose `run_all`'s engine from `args.engine` / `args.quick` and, for a local Ray, run
    `python -m MODULE ARGV` again on loopback first (see the module docstring)."""
    global ENGINE
    chosen = getattr(args, "engine", None)
    if chosen is None:
        quick = getattr(args, "quick", False) and not os.environ.get("RAY_ADDRESS")
        chosen = "processes" if quick else "ray"
    ENGINE = chosen
    if chosen == "ray" and not os.environ.get("RAY_ADDRESS"):
        reexec_on_loopback(module)
    return chosen


def in_private_network() -> bool:
    """True inside a network namespace whose only interface is loopback (/proc/net/dev lists
    the current namespace's interfaces; /sys/class/net would show the host's)."""
    try:
        lines = Path("/proc/net/dev").read_text().splitlines()[2:]
    except OSError:
        return False
    return [line.split(":")[0].strip() for line in lines] == ["lo"]


def reexec_on_loopback(module: str) -> None:
    """Run `python -m MODULE` with this process's arguments again inside `unshare -n` (loopback
    only), unless it is there already, a cluster is named, or `unshare` cannot make one."""
    if os.environ.get("RAY_ADDRESS") or os.environ.get(INNER) or in_private_network():
        return
    if shutil.which("unshare") is None or subprocess.run(["unshare", "-n", "true"],
                                                         capture_output=True).returncode:
        return
    inner = shlex.join([sys.executable, "-m", module, *sys.argv[1:]])  # arguments kept whole
    env = {**os.environ, INNER: "1"}  # never again, whatever the checks above say
    code = subprocess.call(["unshare", "-n", "sh", "-c", f"ip link set lo up; exec {inner}"],
                           env=env)  # fmt: skip
    sys.exit(code)


def run_all(fn: Callable[[Any], Any], jobs: Sequence, workers: int, desc: str) -> list:
    """`[fn(job) for job in jobs]` on this process's engine, in order, with a progress bar;
    None (and an entry in FAILED) for a run that failed. `fn` must be a module-level function,
    so that worker processes can import it. With `RAY_ADDRESS` set each job is a Ray task on
    that cluster whatever the engine."""
    from tqdm import tqdm

    bar = {"total": len(jobs), "desc": desc, "unit": "run", "dynamic_ncols": True}
    if ENGINE == "ray" or os.environ.get("RAY_ADDRESS"):
        return run_on_ray(fn, jobs, workers, bar)
    if workers <= 1:
        return [fn(job) for job in tqdm(jobs, **bar)]
    with ProcessPoolExecutor(workers) as pool:
        futures = [pool.submit(fn, job) for job in jobs]
        results = []
        for job, future in tqdm(list(zip(jobs, futures, strict=True)), **bar):
            try:
                results.append(future.result())
            except Exception as exc:  # noqa: BLE001 - reported, the benchmark goes on
                FAILED.append(f"{desc}: {job!r}: {type(exc).__name__}: {exc}"[:300])
                results.append(None)
        return results


def done(results: Iterable) -> list:
    """The results of the runs that did not fail: `run_all`'s list without its Nones."""
    return [r for r in results if r is not None]


def run_on_ray(fn: Callable[[Any], Any], jobs: Sequence, workers: int, bar: dict) -> list:
    """`run_all` as Ray tasks: on `RAY_ADDRESS`'s cluster, else on a local Ray of `workers`
    CPUs started for these runs (unless this process has a Ray already). A task whose worker
    dies is run again, twice at most."""
    import ray
    from tqdm import tqdm

    started_here = not ray.is_initialized()
    if started_here and os.environ.get("RAY_ADDRESS"):
        ray.init(address=os.environ["RAY_ADDRESS"], log_to_driver=False)
    elif started_here:
        ray.init(num_cpus=max(workers, 1), include_dashboard=False, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1, max_retries=2)(fn)
        refs = [task.remote(job) for job in jobs]
        results = []
        for job, ref in tqdm(list(zip(jobs, refs, strict=True)), **bar):
            try:
                results.append(ray.get(ref))
            except ray.exceptions.RayError as exc:
                why = (str(exc).strip().splitlines() or [""])[-1]
                FAILED.append(f"{bar['desc']}: {job!r}: {type(exc).__name__}: {why}"[:300])
                results.append(None)
        return results
    finally:
        if started_here:
            ray.shutdown()
