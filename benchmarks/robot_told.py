"""Exported swing policies at 200 and 300 ms, told the delay: `benchmarks.robot_delay`'s
measurement (one 600 s episode, seed 0, on the ideal swing with every command applied that
late, through `swingmaze_controller` loaded with ``delay_s``) for many exports at once, without
its report: for sweeps over training seeds and settings (envs/ROBOT-TARGETS.md, "Part C").

    python -m benchmarks.robot_told rotational:EXPORT_DIR [parametric:EXPORT_DIR ...]
    python -m benchmarks.robot_told --bodies 8 rotational:EXPORT_DIR ...

Prints one line per export: its path, and the amplitude (deg) at each delay; with ``--bodies
N``, `robot_delay`'s drawn-bodies table for them instead (told the delay).
"""

from __future__ import annotations

import sys
from pathlib import Path

from benchmarks.robot_delay import RobotSide, amplitude, told
from envs.swing import MODES

TOLD_DELAYS = (0.2, 0.3)


def main(argv: list[str] | None = None) -> int:
    specs = list(sys.argv[1:] if argv is None else argv)
    bodies = 0
    if specs[:1] == ["--bodies"]:
        if len(specs) < 2 or not specs[1].isdigit() or not 1 <= int(specs[1]) <= 1000:
            print("error: --bodies N: N must be a whole number 1..1000", file=sys.stderr)
            return 2
        bodies, specs = int(specs[1]), specs[2:]
    policies = []
    for spec in specs:
        mode, _, path = spec.partition(":")
        if mode not in MODES or not Path(path).is_dir():
            print(f"error: {spec}: expected MODE:EXPORT_DIR, MODE in {MODES}", file=sys.stderr)
            return 2
        policies.append((mode, Path(path)))
    if not policies:
        print("error: give at least one MODE:EXPORT_DIR", file=sys.stderr)
        return 2
    if bodies:
        from benchmarks.robot_delay import body_rows

        print("\n".join(body_rows(policies, bodies, 600.0, {}, True)), flush=True)
        return 0
    for mode, path in policies:
        values = [amplitude(RobotSide(told(path, d)), mode, 600.0, action_delay_s=d)
                  for d in TOLD_DELAYS]  # fmt: skip
        pairs = zip(TOLD_DELAYS, values, strict=True)
        shown = " ".join(f"{d * 1000:.0f}ms={a:.2f}" for d, a in pairs)
        print(f"{path} {shown}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
