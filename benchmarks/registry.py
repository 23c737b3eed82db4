"""The benchmarks, named once (issue 39): `make bench`, `make bench-quick` and
benchmarks/report.py all read `BENCHMARKS`; every other module here with a command line is a
helper, listed in `HELPERS` with what it is for (tests/test_benchmarks.py checks that each
benchmarks/*.py with a `__main__` is in one of the two).

    python3 -m benchmarks.registry      # the names, one line (the Makefile's $(shell ...))

A benchmark writes `results/<name>.md` and `.json` through `benchmarks.common.write_results`
and has a `--quick` run (seconds) that `make bench-quick` runs. Standard library only, so the
Makefile can read it before the project's environment exists.
"""

from __future__ import annotations

# (name, title, what it reproduces), in the order RESULTS.md shows them
BENCHMARKS = [
    ("holdout", "Held-out mazes", "what a user gets on mazes no preset was tuned on"),
    ("stats", "Multi-seed statistics", "median and IQM with bootstrap intervals, profiles"),
    ("tabular", "Tabular learners", "seed 001's mazes (q, bqsa), every learner and rule"),
    ("scale", "Big mazes", "time to the optimum, evaluation's share and memory against size"),
    ("seed000", "Seed 000 under each reading", "seed 000's Fig. 2 and Table 1, each reading"),
    ("deep", "DQN and PPO", "seed 001's DQN table, and each exploration aid's effect"),
    ("generalization", "Mazes never seen", "DeepMaze's held-out table, curve, overfitting"),
    ("planner", "Maze planner", "the shipped planner on foreign mazes 11-101: optimal, seconds"),
    ("swing_learning", "Learning to swing", "seed 002's amplitude curves, e / alpha / gamma"),
    ("swing_bearings", "The swing's bearings", "which bearings let seated pumping self-start"),
    ("evolution", "Evolved networks", "seed 002's evolutionary nets on the swing"),
    ("speed", "Speed", "env.step, tabular throughput, SB3 overhead, swing real-time factor"),
    ("swing_speed", "Swing simulation speed", "simulated seconds per wall-clock second"),
    ("hostile", "Hostile input", "every hostile case ends in success or one clean error"),
    ("faults", "Faults", "kill -9 and Ctrl-C at random moments, then --resume"),
    ("sweeps", "Sweeps on Ray", "a sweep's best.yml against the preset, and Ray's overhead"),
    ("controller_latency", "Controller latency", "p50/p99 of the exported controller's act()"),
    ("robot", "The swing on a robot", "delay x model error x noise, and the robot in the loop"),
    ("robot_delay", "Commands that land late", "references and exports at 0-300 ms, model error"),
    ("robot_bodies", "Bodies unlike the model", "each policy against the best each body allows"),
]  # fmt: skip

# Modules with a command line that are not benchmarks: no results/<name>.md of their own, or
# no --quick run; each says why.
HELPERS = {
    "report": "gathers the benchmarks' results into RESULTS.md",
    "registry": "this list",
    "cadence": "a check: digests that show a change leaves learning bit for bit (docs/CADENCE.md)",
    "swing_fingerprint": "a check: the swing's numbers bit for bit, run on two commits",
    "render_swing": "draws the swing's pictures in docs/ (make docs)",
    "robot_loop": "one robot-in-the-loop run, called by benchmarks/robot.py",
    "tenstarts": "a study (docs/RELIABILITY.md): PPO runs of minutes each, no --quick",
    "robot_hold": "prints a seated table's grid cells as trained and with hold=False, no "
    "report (envs/ROBOT-TARGETS.md, Part D)",
    "robot_told": "prints robot_delay's told-delay amplitudes for given exports, no report "
    "(envs/ROBOT-TARGETS.md, Part C)",
}

NAMES = [name for name, _, _ in BENCHMARKS]


if __name__ == "__main__":
    print(" ".join(NAMES))
