"""Swing policies on a robot whose commands land late (issue 35, part A): the reference
controllers, plain and delay-aware, and exported policies run through `swingmaze_controller`
as a robot runs them (``reset()``, then ``act(observation)`` once per 0.05 s decision), on the
ideal swing with every command applied ``action_delay_s`` late, and on bodies unlike the model.

    python -m benchmarks.robot_delay                       # the references (about a minute)
    python -m benchmarks.robot_delay --policy rotational:EXPORT_DIR [--policy ...]
    python -m benchmarks.robot_delay --fidelity EXPORT_DIR   # + seed 002's "10 vs 13 deg"
    python -m benchmarks.robot_delay --quick               # 60 s episodes
    python -m benchmarks.robot_delay --tell-delay --bodies 12 --policy ...

``--tell-delay``: a policy with a predicted state is told each column's delay at load
(``swingmaze_controller.load(DIR, delay_s=d)``, the robot's measured delay), beside the row of
the delay it was trained for. ``--bodies N``: N bodies drawn at once (mass x U[0.9, 1.1], rod,
geometry and damping x U[0.8, 1.2]; numpy seed 0), commands 200 and 300 ms late, each policy
beside the delay-aware reference in the same body, and beside its own ideal-body amplitude
(``--body-policy MODE:EXPORT_DIR``, repeatable: the policies it runs; default every --policy).

Every episode is the evaluator's: 600 s from the env's default start, seed 0, amplitude as
`envs.swing.control` measures it. Model error: each scale alone at 0.8 and 1.2 (+-20 %), with
commands 200 ms late; the delay-aware reference runs in the same world beside each policy.
Writes `results/robot_delay.md` and its targets (`robot_delay-quick.*` with --quick).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from benchmarks.common import Target, machine_lines, write_results
from envs.swing import MODES, ReferenceController, delay_aware_policy, rollout

DELAYS = (0.0, 0.05, 0.1, 0.2, 0.3)
SCALES = ("mass_scale", "rod_length_scale", "geometry_scale", "damping_scale")
ERROR_DELAY = 0.2


class RobotSide:
    """An exported policy as a robot calls it: ``reset()``, then one ``act()`` a decision."""

    def __init__(self, policy):
        self.policy = policy

    def reset(self) -> None:
        self.policy.reset()

    def __call__(self, obs) -> int:
        return self.policy.act(obs)


def amplitude(policy, mode: str, seconds: float, **world) -> float:
    return rollout(policy, mode, seed=0, episode_seconds=seconds, **world)["amplitude_deg"]


def reference_rows(seconds: float, found: dict) -> list[str]:
    rows = ["| mode | controller | " + " | ".join(f"{d * 1000:.0f} ms" for d in DELAYS) + " |"]
    rows.append("|---|---|" + "---|" * len(DELAYS))
    for mode in MODES:
        plain = [amplitude(ReferenceController(mode), mode, seconds, action_delay_s=d)
                 for d in DELAYS]  # fmt: skip
        aware = [amplitude(delay_aware_policy(mode, d), mode, seconds, action_delay_s=d)
                 for d in DELAYS]  # fmt: skip
        found[mode] = {"reference": plain, "delay_aware": aware}
        rows.append(f"| {mode} | reference | " + " | ".join(f"{a:.2f}" for a in plain) + " |")
        rows.append(f"| {mode} | delay-aware | " + " | ".join(f"{a:.2f}" for a in aware) + " |")
    return rows


def energy_rows() -> list[str]:
    """The solver with a body unlike the model: energy gained in 60 s by the seated swing
    released from 10 deg, damping off, the robot still (0 J is exact physics)."""
    from envs.swing import SwingEnv

    rows = ["| mass_scale | geometry_scale | energy change in 60 s, J |", "|---|---|---|"]
    for mass in (0.9, 1.0, 1.1, 1.2):
        for geometry in (0.8, 1.0, 1.2):
            env = SwingEnv(mass_scale=mass, geometry_scale=geometry, damping=False,
                           initial_push_deg=10.0, initial_noise_deg=0.0)  # fmt: skip
            env.reset(seed=0)
            start = env.energy()
            for _ in range(1200):
                env.step(0)
            rows.append(f"| {mass} | {geometry} | {env.energy() - start:+.4f} |")
    return rows


def told(path: Path, delay_s: float | None):
    """The exported controller, told the robot's delay where it can be (a predicted state)."""
    import swingmaze_controller

    policy = swingmaze_controller.load(path)
    if delay_s is None or getattr(policy.memory, "kind", None) != "predicted":
        return policy
    return swingmaze_controller.load(path, delay_s=delay_s)


def policy_rows(
    policies: list[tuple[str, Path]], seconds: float, found: dict, tell: bool = False
) -> list[str]:
    import swingmaze_controller

    rows = ["| policy | mode | " + " | ".join(f"{d * 1000:.0f} ms" for d in DELAYS) + " |"]
    rows.append("|---|---|" + "---|" * len(DELAYS))
    errors = [f"| policy | mode | world ({ERROR_DELAY * 1000:.0f} ms late) | policy, deg | "
              "delay-aware reference, deg |", "|---|---|---|---|---|"]  # fmt: skip
    for mode, path in policies:
        robot = RobotSide(swingmaze_controller.load(path))
        values = [amplitude(robot, mode, seconds, action_delay_s=d) for d in DELAYS]
        found[str(path)] = {"mode": mode, "delays": values, "model_error": {}}
        rows.append(f"| {path} | {mode} | " + " | ".join(f"{a:.2f}" for a in values) + " |")
        if tell and getattr(robot.policy.memory, "kind", None) == "predicted":
            values = [amplitude(RobotSide(told(path, d)), mode, seconds, action_delay_s=d)
                      for d in DELAYS]  # fmt: skip
            found[f"{path} (told)"] = {"mode": mode, "delays": values}
            rows.append(f"| {path}, told the delay | {mode} | "
                        + " | ".join(f"{a:.2f}" for a in values) + " |")  # fmt: skip
        for name in SCALES:
            for scale in (0.8, 1.2):
                world = {"action_delay_s": ERROR_DELAY, name: scale}
                mine = amplitude(robot, mode, seconds, **world)
                ref = amplitude(delay_aware_policy(mode, ERROR_DELAY), mode, seconds, **world)
                found[str(path)]["model_error"][f"{name}={scale}"] = [mine, ref]
                errors.append(f"| {path} | {mode} | {name}={scale} | {mine:.2f} | {ref:.2f} |")
    return rows + [""] + errors


BODY_RANGES = {"mass_scale": (0.9, 1.1), "rod_length_scale": (0.8, 1.2),
               "geometry_scale": (0.8, 1.2), "damping_scale": (0.8, 1.2)}  # fmt: skip
BODY_DELAYS = (0.2, 0.3)


def drawn_bodies(n: int) -> list[dict[str, float]]:
    """n bodies, every scale drawn at once (mass within +-10 %: the solver gained energy beyond
    before its iterations grew for heavy bodies, and the reports keep the draws; envs/ROBOT.md),
    numpy seed 0, rounded to 0.01."""
    import numpy as np

    rng = np.random.default_rng(0)
    return [{k: round(float(rng.uniform(*r)), 2) for k, r in BODY_RANGES.items()}
            for _ in range(n)]  # fmt: skip


def body_rows(policies, n: int, seconds: float, found: dict, tell: bool) -> list[str]:
    """Each policy in n drawn bodies, commands 200 and 300 ms late (told the delay with
    --tell-delay), beside the delay-aware reference in the same body and its own amplitude
    in the nominal body: issue 35's "loses at most 10 %", read both ways."""
    rows = ["| policy | delay | nominal body, deg | bodies where the reference pumps (> 1 deg) | "
            "bodies within 10 % of the reference in the same body | worst policy / reference "
            "(where it pumps) | bodies within 10 % of its nominal body | range, deg |",
            "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    bodies = drawn_bodies(n)
    found["bodies"] = {"bodies": bodies, "policies": {}}
    for mode, path in policies:
        for delay in BODY_DELAYS:
            robot = RobotSide(told(path, delay if tell else None))
            nominal = amplitude(robot, mode, seconds, action_delay_s=delay)
            pairs = []
            for body in bodies:
                ref = delay_aware_policy(mode, delay)
                pairs.append((amplitude(robot, mode, seconds, action_delay_s=delay, **body),
                              amplitude(ref, mode, seconds, action_delay_s=delay, **body)))
            found["bodies"]["policies"][f"{path}@{delay}"] = {"nominal": nominal, "pairs": pairs}
            vs_ref = sum(mine >= 0.9 * ref for mine, ref in pairs)
            pumps = [mine / ref for mine, ref in pairs if ref > 1.0]
            worst = f"{min(pumps):.2f}" if pumps else "-"
            vs_own = sum(mine >= 0.9 * nominal for mine, _ in pairs)
            low, high = min(m for m, _ in pairs), max(m for m, _ in pairs)
            rows.append(f"| {path} | {delay * 1000:.0f} ms | {nominal:.2f} | {len(pumps)} of "
                        f"{n} | {vs_ref} of {n} | {worst} | {vs_own} of {n} | "
                        f"{low:.2f}-{high:.2f} |")  # fmt: skip
    rows += ["", "Bodies: " + "; ".join(
        ", ".join(f"{k.split('_')[0]} {v}" for k, v in b.items()) for b in bodies)]
    return rows


def fidelity_rows(path: Path, seconds: float, found: dict) -> list[str]:
    """Seed 002's "10 deg where 13 were expected": a table trained on the ideal model beside the
    reference controller (whose 0.25 s lead the study found best on the robot), with commands
    late by 0 to 200 ms, then with model error at 100 ms."""
    import swingmaze_controller

    robot = RobotSide(swingmaze_controller.load(path))
    rows = ["| delay, ms | world | policy, deg | reference, deg | ratio |", "|---|---|---|---|---|"]
    worlds = [(ms, {}) for ms in range(0, 201, 10)]
    worlds += [(100, {name: scale}) for name in SCALES for scale in (0.9, 1.1)]
    found["fidelity"] = []
    for ms, error in worlds:
        world = {"action_delay_s": ms / 1000, **error}
        mine = amplitude(robot, "rotational", seconds, **world)
        ref = amplitude(ReferenceController("rotational"), "rotational", seconds, **world)
        found["fidelity"].append([ms, error, mine, ref])
        shown = ", ".join(f"{k}={v}" for k, v in error.items()) or "ideal"
        ratio = f"{mine / ref:.2f}" if ref > 0.5 else "-"
        rows.append(f"| {ms} | {shown} | {mine:.2f} | {ref:.2f} | {ratio} |")
    return rows


def targets(found: dict) -> list[Target]:
    """Issue 35's: >= 85 % of the ideal reference at 200 and 300 ms (the reference's own value
    with no delay: 13.25 deg rotational, 56.0 parametric)."""
    out = []
    for key, row in found.items():
        if key in ("fidelity", "bodies"):
            continue
        mode = key if key in MODES else row["mode"]
        ideal = found.get(mode, {}).get("reference", [None])[0]
        values = row["delay_aware"] if key in MODES else row["delays"]
        if ideal is None or mode == "combined":
            continue
        for d in (0.2, 0.3):
            got = values[DELAYS.index(d)]
            out.append(Target(f"{key}{' delay-aware' if key in MODES else ''}, {d * 1000:.0f} ms",
                              f">= 85 % of {ideal:.2f}", f"{got:.2f} ({got / ideal:.0%})",
                              got >= 0.85 * ideal))  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policy", action="append", default=[], metavar="MODE:EXPORT_DIR")
    parser.add_argument("--fidelity", metavar="EXPORT_DIR", type=Path,
                        help="a rotational table trained on the ideal model: seed 002's 10 vs 13")
    parser.add_argument("--quick", action="store_true", help="60 s episodes")
    parser.add_argument("--tell-delay", action="store_true",
                        help="tell predicted-state policies each delay at load (delay_s)")
    parser.add_argument("--bodies", type=int, default=0, metavar="N",
                        help="N drawn bodies (model error) at 200 and 300 ms")
    parser.add_argument("--body-policy", action="append", default=[], metavar="MODE:EXPORT_DIR",
                        help="the policies --bodies runs (default: every --policy)")
    args = parser.parse_args(argv)
    policies, in_bodies = [], []
    for flag, specs, out in (("--policy", args.policy, policies),
                             ("--body-policy", args.body_policy, in_bodies)):  # fmt: skip
        for spec in specs:
            mode, _, path = spec.partition(":")
            if mode not in MODES or not Path(path).exists():
                print(f"error: {flag} {spec}: expected MODE:EXPORT_DIR, MODE in {MODES}",
                      file=sys.stderr)  # fmt: skip
                return 2
            out.append((mode, Path(path)))
    if not 0 <= args.bodies <= 1000:
        print(f"error: --bodies {args.bodies}: must be 0..1000", file=sys.stderr)
        return 2
    seconds = 60.0 if args.quick else 600.0
    started = time.time()
    command = "python -m benchmarks.robot_delay" + "".join(f" --policy {p}" for p in args.policy)
    command += f" --fidelity {args.fidelity}" if args.fidelity else ""
    command += " --tell-delay" if args.tell_delay else ""
    command += f" --bodies {args.bodies}" if args.bodies else ""
    command += "".join(f" --body-policy {p}" for p in args.body_policy)
    found: dict = {}
    lines = ["# Swing policies with commands applied late (issue 35)", "", f"`{command}`", "",
             f"Amplitude, deg, of one {seconds:.0f} s episode (seed 0) on the ideal swing with "
             "every command applied that late.", "", *reference_rows(seconds, found), "",
             "Energy held by the physics with a body unlike the model:", "",
             *energy_rows()]  # fmt: skip
    if policies:
        lines += ["", "Exported policies through swingmaze_controller:", ""]
        lines += policy_rows(policies, seconds, found, args.tell_delay)
    if (in_bodies or policies) and args.bodies:
        lines += ["", f"Model error: {args.bodies} drawn bodies (`--bodies`):", ""]
        lines += body_rows(in_bodies or policies, args.bodies, seconds, found, args.tell_delay)
    if args.fidelity:
        lines += ["", f"Seed 002's 10 vs 13 deg: {args.fidelity} beside the reference:", ""]
        lines += fidelity_rows(args.fidelity, seconds, found)
    lines += ["", *machine_lines()]
    text = "\n".join(lines)
    write_results("robot_delay", args.quick, text, targets(found), command,
                  time.time() - started, results=found)  # fmt: skip
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
