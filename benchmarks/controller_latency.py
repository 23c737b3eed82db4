"""The exported controller's latency: how long `policy.act(observation)` takes, per call, for a
table policy and for ONNX policies, as a robot calls it (issue 35: p99 <= 1 ms for a table,
<= 2 ms for an ONNX network, on a laptop-class CPU).

    .venv/bin/python -m benchmarks.controller_latency            # 20,000 calls per row
    .venv/bin/python -m benchmarks.controller_latency --quick    # 2,000 calls per row

Writes benchmarks/results/controller_latency.md and .json (-quick with --quick), with the
machine named. The policies are exported from tiny runs of `train.py` on `swing:rotational`
(`benchmarks.robot.POLICIES`, their presets' observations and network sizes, which is what the
latency depends on; what they learnt does not matter here): bqsa's Q-table on the phase states
(`kind: table`, numpy), ppo's and dqn's networks on the one-hot phase states and es's linear
policy on them (`kind: onnx`, onnxruntime, one thread), and bqsa, ppo and es trained on the
NAO-like profile (`--hp env.robot=nao`: whatever history of commands in flight their state
keeps, the controller keeps too). Each is loaded by
`swingmaze_controller.load` and called one observation at a time with the raw Box vectors
`[angle, rate, lean, knee]` of one reference-controller episode (a real trajectory: the
table and the networks discretize each one, as on the robot); the table also with state
indices. Every call is timed alone (`time.perf_counter_ns`), after 200 warm-up calls, in this
process only (timing-sensitive: no Ray, no pool), with the garbage collector on as a robot's
loop would have it. A benchmark, not a timed test: the targets are reported, never asserted.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from benchmarks.common import Target, machine_lines, write_results
from benchmarks.engine import FAILED
from benchmarks.robot import POLICIES
from benchmarks.robot_common import RUNS, policy_argv, train_and_export

TARGET_MS = {"table": 1.0, "onnx": 2.0}  # p99, issue 35
MODE = "rotational"
WARMUP = 200


def trajectory(n: int) -> np.ndarray:
    """`n` raw Box observations (float32) of the reference controller's episode from rest,
    cycled if the episode is shorter."""
    from envs.swing import REFERENCE_POLICIES, SwingEnv

    env = SwingEnv(mode=MODE, episode_seconds=max(60.0, n * 0.05))
    obs, _ = env.reset(seed=0)
    rows = [obs]
    while len(rows) < n:
        obs, _, terminated, truncated, _ = env.step(REFERENCE_POLICIES[MODE](obs))
        rows.append(obs)
        if terminated or truncated:
            obs, _ = env.reset(seed=len(rows))
    return np.array(rows, dtype=np.float32)


def time_calls(act, observations) -> tuple[np.ndarray, np.ndarray]:
    """Each call's wall time and this thread's CPU time (ns) of `act(o)` for o in
    `observations`, after WARMUP calls."""
    for o in observations[:WARMUP]:
        act(o)
    clock, cpu = time.perf_counter_ns, time.thread_time_ns
    wall = np.empty(len(observations), dtype=np.int64)
    used = np.empty(len(observations), dtype=np.int64)
    for i, o in enumerate(observations):
        start, start_cpu = clock(), cpu()
        act(o)
        wall[i], used[i] = clock() - start, cpu() - start_cpu
    return wall, used


def summary(wall: np.ndarray, used: np.ndarray) -> dict[str, float]:
    ms = wall / 1e6
    p50, p99, p999 = np.percentile(ms, [50, 99, 99.9])
    return {"calls": len(ms), "mean_ms": float(ms.mean()), "p50_ms": float(p50),
            "p99_ms": float(p99), "p99.9_ms": float(p999), "max_ms": float(ms.max()),
            "cpu_p99_ms": float(np.percentile(used / 1e6, 99))}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2,000 calls per row")
    given = list(sys.argv[1:] if argv is None else argv)  # (train.main below changes sys.argv)
    args = parser.parse_args(argv)
    import swingmaze_controller as controller

    started = time.perf_counter()
    calls = 2000 if args.quick else 20000
    observations = trajectory(calls)
    rows = []
    where = RUNS / ("latency-quick" if args.quick else "latency")
    for i, label in enumerate(POLICIES):
        argv = policy_argv(label, MODE, quick=True, kinds=POLICIES)
        export = train_and_export((argv, str(where / str(i))))
        try:
            policy = controller.load(export)
            policy.reset()
            policy.act(observations[0])
        except controller.ControllerError as exc:  # reported with the failed runs, no row
            FAILED.append(f"{label}: the exported controller refuses it: {exc}"[:300])
            continue
        kind = policy.meta["kind"]
        inputs = [("raw Box vector [angle, rate, lean, knee]", list(observations))]
        if kind == "table":  # also the state index the world's discrete observation gives
            states = policy.states(observations)[0]
            inputs.append(("state index", [int(s) for s in states]))
        for what, obs in inputs:
            stats = summary(*time_calls(policy.act, obs))
            rows.append({"policy": label, "kind": kind, "input": what, **stats})
            print(f"{label:32} {what:42} p50 {stats['p50_ms']:.4f} ms  p99 "
                  f"{stats['p99_ms']:.4f} ms", file=sys.stderr)  # fmt: skip

    targets = []
    for kind, limit in TARGET_MS.items():
        worst = max((r for r in rows if r["kind"] == kind), key=lambda r: r["p99_ms"])
        targets.append(Target(
            f"controller act() p99, {kind} policies (worst row: {worst['policy']}, "
            f"{worst['input']})", f"<= {limit:g} ms", f"{worst['p99_ms']:.3f} ms",
            worst["p99_ms"] <= limit))  # fmt: skip
    seconds = time.perf_counter() - started
    command = " ".join(["python -m benchmarks.controller_latency", *given])
    lines = [
        "# Controller latency",
        "",
        f"Written by `{command}` in {seconds:.0f} s; {calls:,} calls per row, each timed "
        "alone after 200 warm-up calls, one process, nothing else of this benchmark running "
        f"(load average at the end {os.getloadavg()[0]:.2f}, from the machine's other work).",
        "",
        *machine_lines(),
        "",
        "`swingmaze_controller.load(EXPORT).act(observation)`, one observation per call, as a "
        "robot calls it every decision; the observations are one reference-controller "
        f"episode's raw Box vectors on `swing:{MODE}`. Policies exported from tiny runs "
        "(their presets' observations and network sizes: `benchmarks/robot_common.py`).",
        "",
        "| policy | kind | input | p50 (ms) | p99 (ms) | p99.9 (ms) | max (ms) | mean (ms) | "
        "CPU p99 (ms) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['policy']} | {r['kind']} | {r['input']} | {r['p50_ms']:.4f} | "
                     f"{r['p99_ms']:.4f} | {r['p99.9_ms']:.4f} | {r['max_ms']:.3f} | "
                     f"{r['mean_ms']:.4f} | {r['cpu_p99_ms']:.4f} |")  # fmt: skip
    lines += ["", "## Targets", "", "| what | target | measured | met |", "|---|---|---|---|"]
    lines += [f"| {t.what} | {t.target} | {t.measured} | {'yes' if t.met else '**no**'} |"
              for t in targets]  # fmt: skip
    lines += ["", "The times are wall clock (what a robot's loop waits); the targets are judged "
              "on them. CPU p99 is the calling thread's own CPU time per call "
              "(`time.thread_time_ns`): what the controller costs without the time the "
              f"machine's other processes took the core away. The max is one call in {calls:,}: "
              "those processes and the garbage collector show there first."]  # fmt: skip
    path = write_results("controller_latency", args.quick, "\n".join(lines), targets, command,
                         seconds, rows=rows)  # fmt: skip
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
