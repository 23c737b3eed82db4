"""Benchmark the swing's simulation speed: simulated seconds per wall-clock second (issue 6's
target is at least 2000x real time).

    .venv/bin/python benchmarks/swing_speed.py            # full: 9 repeats of 60 s episodes
    .venv/bin/python benchmarks/swing_speed.py --quick    # 5 repeats of 20 s episodes (seconds)

Prints a Markdown table and writes it to benchmarks/results/swing_speed.md (swing_speed-quick.md
with --quick).

Every row runs whole episodes (reset included) of one env with a fixed policy, and reports the
median, best and worst of the repeats (taken round robin over the rows, so that all rows share the
machine's spells of load), and the rate by the process's CPU time (which other jobs on the
machine slow less than the wall clock). The fixed policy steps through the actions in turn,
holding each for 0.6 s, so the actuators keep moving and the policy itself costs nothing. The
rows:

* ``SwingEnv`` for each mode, with the Box and the discrete observation;
* ``gym.make("Swing-v0")``, Box observation: the same through Gymnasium's default wrappers;
* the reference controller of each mode (what ``evaluate.py --optimum`` runs), Box;
* ``SwingWorld.advance`` alone: the physics with its damping, no decisions;
* Chipmunk's ``cpSpaceStep`` alone: the solver for these 5 bodies and 11 joints with no Python
  around it but the loop, the ceiling for anything that steps this world from Python.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import gymnasium as gym  # noqa: E402
import pymunk  # noqa: E402

import envs  # noqa: E402, F401  (registers Swing-v0)
from envs.atomic import write_text  # noqa: E402
from envs.swing import MODES, SwingEnv, SwingWorld  # noqa: E402
from envs.swing_control import ReferenceController  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results"
TARGET = 2000.0  # x real time, issue 6
HOLD_DECISIONS = 12  # the fixed policy holds each action for 12 decisions (0.6 s)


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


def time_world(seconds: float) -> tuple[float, float, float]:
    """SwingWorld.advance alone, default damping, from a 30-deg release."""
    world = SwingWorld(angle=0.5236)
    steps = round(seconds / world.dt)
    wall, cpu = time.perf_counter(), time.process_time()
    world.advance(steps)
    return world.time, time.perf_counter() - wall, time.process_time() - cpu


def time_chipmunk(seconds: float) -> tuple[float, float, float]:
    """cpSpaceStep alone on a SwingWorld's space (no drag, no turning points, no energy)."""
    world = SwingWorld(angle=0.5236)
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


def rows(seconds: float) -> list[tuple[str, str, Callable[[], tuple[float, float, float]]]]:
    out = []
    for mode in MODES:
        for observation in ("box", "discrete"):

            def make(mode=mode, observation=observation):
                return SwingEnv(mode=mode, observation=observation, episode_seconds=seconds)

            out.append((f"`SwingEnv` {mode}", observation, lambda make=make: time_episode(make)))
    for mode in MODES:

        def make(mode=mode):
            return gym.make("Swing-v0", mode=mode, episode_seconds=seconds)

        out.append((f'`gym.make("Swing-v0")` {mode}', "box", lambda make=make: time_episode(make)))
    for mode in MODES:

        def make(mode=mode):
            return SwingEnv(mode=mode, episode_seconds=seconds)

        controller = ReferenceController(mode)
        out.append(
            (
                f"reference controller, {mode}",
                "box",
                lambda make=make, c=controller: time_episode(make, c),
            )
        )
    out.append(("`SwingWorld.advance` alone", "-", lambda: time_world(seconds)))
    out.append(("Chipmunk's `cpSpaceStep` alone", "-", lambda: time_chipmunk(seconds)))
    return out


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
    table = rows(seconds)
    samples: list[list[tuple[float, float, float]]] = [[] for _ in table]
    for _, _, run in table:
        run()  # warm-up: imports, caches, the first reset
    # Round robin, so that every row sees the same spells of load from other jobs.
    for _ in range(repeats):
        for row, (_, _, run) in zip(samples, table, strict=True):
            row.append(run())
    results = [
        (label, observation, summarize(row))
        for (label, observation, _), row in zip(table, samples, strict=True)
    ]
    elapsed = time.perf_counter() - started
    load_after = os.getloadavg()

    lines = [
        f"# Swing simulation speed{' (quick)' if args.quick else ''}",
        "",
        f"Simulated seconds per wall-clock second, {repeats} repeats of a {seconds:g} s episode "
        "per row (reset included), physics step 1/200 s, decisions every 0.05 s, default "
        "damping. Fixed policy: the actions in turn, each held 0.6 s. Target: "
        f"{TARGET:g}x (issue 6).",
        "",
        "| what | observation | median | best | worst | by CPU time (median) | target met |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, observation, r in results:
        met = "yes" if r["median"] >= TARGET else "no"
        lines.append(
            f"| {label} | {observation} | {r['median']:.0f}x | {r['best']:.0f}x | "
            f"{r['worst']:.0f}x | {r['cpu_median']:.0f}x | {met} |"
        )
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
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = RESULTS / ("swing_speed-quick.md" if args.quick else "swing_speed.md")
    write_text(out, text)
    print(f"wrote {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
