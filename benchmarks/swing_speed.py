"""Benchmark the swing's simulation speed: simulated seconds per wall-clock second (issue 6's
target is at least 2000x real time).

    .venv/bin/python -m benchmarks.swing_speed            # full: 9 repeats of 60 s episodes
    .venv/bin/python -m benchmarks.swing_speed --quick    # 5 repeats of 20 s episodes (seconds)

Prints a Markdown table and writes it to benchmarks/results/swing_speed.md (swing_speed-quick.md
with --quick).

Every row runs whole episodes (reset included) of one env with a fixed policy, at the default
physics step (1/200 s) and at 1/100 s (``physics_dt=0.01``), and reports for each the median,
best and worst of the repeats (taken round robin over the rows and steps, so that all share the
machine's spells of load), and the rate by the process's CPU time (which other jobs on the
machine slow less than the wall clock). The fixed policy steps through the actions in turn,
holding each for 0.6 s, so the actuators keep moving and the policy itself costs nothing. The
rows:

* ``SwingEnv`` for each mode, with the Box and the discrete observation;
* ``gym.make("Swing-v0")``, Box observation: the same through Gymnasium's default wrappers;
* the reference controller of each mode (what ``evaluate.py --optimum`` runs), Box;
* ``SwingWorld.advance`` alone: the physics with its damping, no decisions (the compiled loop
  of ``envs/swing/loop.py``);
* Chipmunk's ``cpSpaceStep`` alone: the solver for these 5 bodies and 11 joints with no Python
  around it but the loop, the ceiling for a physics loop in Python.

Other scripts can import ``real_time_factor(mode, physics_dt, seconds)``: the same measurement
for one ``SwingEnv`` row.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable

import gymnasium as gym  # noqa: E402
import pymunk  # noqa: E402

import envs  # noqa: E402, F401  (registers Swing-v0)
from benchmarks.common import ROOT, Target, write_results  # noqa: E402
from envs.swing import MODES, PHYSICS_DT, ReferenceController, SwingEnv, SwingWorld  # noqa: E402

TARGET = 2000.0  # x real time, issue 6
HOLD_DECISIONS = 12  # the fixed policy holds each action for 12 decisions (0.6 s)
# The physics steps measured: the default, and the coarser one issue 6's target may need.
PHYSICS_DTS = (PHYSICS_DT, 1.0 / 100.0)


def fixed_policy(n_actions: int) -> Callable[[int], int]:
    """Decision k -> action: each action in turn, held for HOLD_DECISIONS decisions."""
    return lambda k: (k // HOLD_DECISIONS) % n_actions


def time_episode(make_env: Callable[[], gym.Env], controller=None) -> tuple[float, float, float]:
    """One episode from reset(seed=0) to its end: (simulated s, wall s, CPU s)."""
    env = make_env()
    wall, cpu = time.perf_counter(), time.process_time()
    obs, _ = env.reset(seed=0)
    policy = fixed_policy(int(env.action_space.n))
    k, done = 0, False
    while not done:
        action = policy(k) if controller is None else controller(obs)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        k += 1
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return info["time"], wall, cpu


def real_time_factor(
    mode: str = "combined",
    physics_dt: float = PHYSICS_DT,
    seconds: float = 60.0,
    *,
    repeats: int = 3,
    observation: str = "box",
    cpu: bool = False,
) -> float:
    """Simulated seconds per wall-clock second (per CPU second with ``cpu=True``) of
    ``SwingEnv(mode=mode, observation=observation, physics_dt=physics_dt,
    episode_seconds=seconds)`` under the fixed policy: the median of ``repeats`` whole episodes
    (reset included), after one warm-up episode."""

    def make() -> SwingEnv:
        return SwingEnv(
            mode=mode, observation=observation, physics_dt=physics_dt, episode_seconds=seconds
        )

    time_episode(make)  # warm-up
    summary = summarize([time_episode(make) for _ in range(max(1, repeats))])
    return summary["cpu_median" if cpu else "median"]


def time_world(seconds: float, physics_dt: float = PHYSICS_DT) -> tuple[float, float, float]:
    """SwingWorld.advance alone, default damping, from a 30-deg release."""
    world = SwingWorld(angle=0.5236, physics_dt=physics_dt)
    steps = round(seconds / world.dt)
    wall, cpu = time.perf_counter(), time.process_time()
    world.advance(steps)
    return world.time, time.perf_counter() - wall, time.process_time() - cpu


def time_chipmunk(seconds: float, physics_dt: float = PHYSICS_DT) -> tuple[float, float, float]:
    """cpSpaceStep alone on a SwingWorld's space (no drag, no turning points, no energy)."""
    world = SwingWorld(angle=0.5236, physics_dt=physics_dt)
    step, space, dt = pymunk.cp.cpSpaceStep, world.space._space, world.dt
    steps = round(seconds / dt)
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(steps):
        step(space, dt)
    return steps * dt, time.perf_counter() - wall, time.process_time() - cpu


def summarize(samples: list[tuple[float, float, float]]) -> dict[str, float]:
    walls = [simulated / wall for simulated, wall, _ in samples]
    cpus = [simulated / cpu if cpu > 0 else float("inf") for simulated, _, cpu in samples]
    return {
        "median": statistics.median(walls),
        "best": max(walls),
        "worst": min(walls),
        "cpu_median": statistics.median(cpus),
    }


Run = Callable[[], tuple[float, float, float]]


def rows(seconds: float, physics_dt: float = PHYSICS_DT) -> list[tuple[str, str, Run]]:
    out = []
    for mode in MODES:
        for observation in ("box", "discrete"):

            def make(mode=mode, observation=observation):
                return SwingEnv(
                    mode=mode,
                    observation=observation,
                    episode_seconds=seconds,
                    physics_dt=physics_dt,
                )

            out.append((f"`SwingEnv` {mode}", observation, lambda make=make: time_episode(make)))
    for mode in MODES:

        def make(mode=mode):
            return gym.make("Swing-v0", mode=mode, episode_seconds=seconds, physics_dt=physics_dt)

        out.append((f'`gym.make("Swing-v0")` {mode}', "box", lambda make=make: time_episode(make)))
    for mode in MODES:

        def make(mode=mode):
            return SwingEnv(mode=mode, episode_seconds=seconds, physics_dt=physics_dt)

        controller = ReferenceController(mode)
        out.append(
            (
                f"reference controller, {mode}",
                "box",
                lambda make=make, c=controller: time_episode(make, c),
            )
        )
    out.append(("`SwingWorld.advance` alone", "-", lambda: time_world(seconds, physics_dt)))
    out.append(("Chipmunk's `cpSpaceStep` alone", "-", lambda: time_chipmunk(seconds, physics_dt)))
    return out


def step_label(physics_dt: float) -> str:
    """1/200 s for 0.005."""
    return f"1/{1.0 / physics_dt:g} s"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="5 repeats of 20 s episodes")
    parser.add_argument("--repeats", type=int, help="repeats per row (default 9, quick 5)")
    parser.add_argument("--seconds", type=float, help="simulated seconds per episode")
    args = parser.parse_args(argv)
    repeats = args.repeats or (5 if args.quick else 9)
    seconds = args.seconds or (20.0 if args.quick else 60.0)

    load_before = os.getloadavg()
    started = time.perf_counter()
    tables = [rows(seconds, physics_dt) for physics_dt in PHYSICS_DTS]
    runs = [run for table in tables for _, _, run in table]
    samples: list[list[tuple[float, float, float]]] = [[] for _ in runs]
    for run in runs:
        run()  # warm-up: imports, caches, the first reset
    # Round robin, so that every row and step sees the same spells of load from other jobs.
    for _ in range(repeats):
        for row, run in zip(samples, runs, strict=True):
            row.append(run())
    summaries = [summarize(row) for row in samples]
    n = len(tables[0])
    per_dt = [summaries[k * n : (k + 1) * n] for k in range(len(PHYSICS_DTS))]
    elapsed = time.perf_counter() - started
    load_after = os.getloadavg()

    steps = [step_label(physics_dt) for physics_dt in PHYSICS_DTS]
    header = "| what | observation |"
    rule = "|---|---|"
    for label in steps:
        header += f" {label}: median | best | worst | by CPU time |"
        rule += "---|---|---|---|"
    lines = [
        f"# Swing simulation speed{' (quick)' if args.quick else ''}",
        "",
        f"Simulated seconds per wall-clock second, {repeats} repeats of a {seconds:g} s episode "
        f"per row (reset included), physics step {steps[0]} (the default) and {steps[1]} "
        f"(`physics_dt={PHYSICS_DTS[1]:g}`), decisions every 0.05 s, default damping. Fixed "
        "policy: the actions in turn, each held 0.6 s. Medians, best and worst by the wall "
        "clock; the CPU-time column is the median by the process's CPU time. Target: "
        f"{TARGET:g}x (issue 6).",
        "",
        header + " target met (median) |",
        rule + "---|",
    ]
    for k, (label, observation, _) in enumerate(tables[0]):
        line = f"| {label} | {observation} |"
        met = []
        for step, results in zip(steps, per_dt, strict=True):
            r = results[k]
            line += (
                f" {r['median']:.0f}x | {r['best']:.0f}x | {r['worst']:.0f}x | "
                f"{r['cpu_median']:.0f}x |"
            )
            if r["median"] >= TARGET:
                met.append(step)
        lines.append(line + f" {', '.join(met) if met else 'no'} |")
    lines += [
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} CPUs, {platform.system()} "
        f"{platform.release()}; Python {platform.python_version()}, pymunk {pymunk.version}. "
        f"Load average (1 min) {load_before[0]:.2f} before, {load_after[0]:.2f} after; the run "
        f"took {elapsed:.1f} s.",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    targets = []
    for step, results in zip(steps, per_dt, strict=True):  # the slowest SwingEnv row per step
        env_rows = [r for (label, _, _), r in zip(tables[0], results, strict=True)
                    if "SwingEnv" in label]  # fmt: skip
        slowest = min(r["median"] for r in env_rows)
        default = " (the default)" if step == steps[0] else ""
        targets.append(Target(f"SwingEnv real-time factor, slowest mode, physics step {step}"
                              f"{default}", f">= {TARGET:g}x", f"{slowest:.0f}x",
                              slowest >= TARGET))  # fmt: skip
    command = "python -m benchmarks.swing_speed" + (" --quick" if args.quick else "")
    out = write_results("swing_speed", args.quick, text, targets, command, elapsed)
    print(f"wrote {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
