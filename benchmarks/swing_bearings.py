"""The swing's bearings: how the reference controllers' amplitude builds up and settles under
bearings from dry plain bushings to ball bearings, over a 10-minute episode.

    python -m benchmarks.swing_bearings            # 600 s episodes, six bearings (15-20 s)
    python -m benchmarks.swing_bearings --quick    # 60 s episodes, two bearings (seconds)

Seed 002 says seated (rotational) pumping self-starts (the study's deterministic controller
reached 13 deg, its Q-table 10 deg on the robot) and standing (parametric) pumping needs a push.
For each bearing this measures, from the env's default start (rest, plus 0.05 deg of noise):
- the rotational reference controller's amplitude at 30, 60, 120, 300 and 600 s (mean of the
  half swings ending in the 10 s before; `envs.swing.control.settled_amplitude_deg`) and the
  time from which every half swing stays within 10% of its 600-s value;
- the parametric reference from rest (no push) and from its default 30-deg push;
- the half-amplitude time of a 30-deg release with the robot seated and still (the first half
  swing of 15 deg or less: how fast the bearings and the air drain the swing).
Bearings: dry friction torque = mu r W in both bearings (`envs.swing.params.bearing_friction`),
mu 0.03 (lubricated plain bearings, the default, `damping=True`), 0.3 (dry plain bushings,
`damping=plain`, the first wave's default), 0.05 and 0.02, 0.002 (ball bearings,
`damping=low`), 0.002 with half the air drag, and no damping at all. Every episode
runs with `max_angle_deg=None` so that a swing over the top is measured, not cut off. Writes
`results/swing_bearings.md` and a plot of the rotational amplitudes over time.
"""

from __future__ import annotations

import argparse
import math
import time

from benchmarks.common import RESULTS, Target, machine_lines, write_results
from envs.swing import ReferenceController
from envs.swing.control import rollout, settled_amplitude_deg
from envs.swing.params import DEFAULT_DAMPING, LOW_FRICTION_DAMPING, bearing_friction

TIMES = (30, 60, 120, 300, 600)
RELEASE_DEG = 30.0  # the release of the half-amplitude time
STUDY_DEG = 10.0  # issue 19: the rotational reference under the default bearings, at least


def bearings(quick: bool) -> dict[str, bool | str | dict[str, float]]:
    half_drag = {
        **LOW_FRICTION_DAMPING,
        "rod_drag_width": DEFAULT_DAMPING["rod_drag_width"] / 2,
        "robot_drag_area": DEFAULT_DAMPING["robot_drag_area"] / 2,
    }
    every = {
        "lubricated, mu 0.03 (default)": True,
        "dry bushings, mu 0.3 (damping=plain)": "plain",
        "lubricated, mu 0.05": bearing_friction(0.05),
        "lubricated, mu 0.02": bearing_friction(0.02),
        "ball bearings, mu 0.002 (damping=low)": dict(LOW_FRICTION_DAMPING),
        "ball bearings, half the drag": half_drag,
        "no damping": False,
    }
    if quick:
        keys = ("lubricated, mu 0.03 (default)", "dry bushings, mu 0.3 (damping=plain)")
        return {k: every[k] for k in keys}
    return every


def episode(mode: str, damping, seconds: float, push: float | None, pump: bool):
    """Half swings (time s, amplitude rad) of one episode: the reference controller of `mode`,
    or (pump False) the robot seated and still."""
    policy = ReferenceController(mode) if pump else (lambda obs: 0)
    return rollout(policy, mode, seed=0, damping=damping, episode_seconds=seconds,
                   max_angle_deg=None, initial_push_deg=push)["half_swings"]  # fmt: skip


def amplitude_at(swings, t: float) -> float:
    return settled_amplitude_deg([s for s in swings if s[0] <= t + 1e-9], t)


def end_amplitude(swings, t: float) -> str:
    """The amplitude at `t`, or "loops" for a swing that went over the top and kept going
    round (no turning points any more)."""
    amplitude = amplitude_at(swings, t)
    if amplitude == 0.0 and any(a > math.pi / 2 for _, a in swings):
        return "loops"
    return f"{amplitude:.1f}"


def settling_time(swings, end: float) -> float | None:
    """From when on every half swing is within 10% of the amplitude at `end` (None if that is
    0): the time of the first half swing of that last stretch."""
    final = amplitude_at(swings, end)
    if final <= 0:
        return None
    settled = None
    for t, a in swings:
        inside = abs(math.degrees(a) - final) <= 0.1 * final
        settled = (settled if settled is not None else t) if inside else None
    return settled


def half_time(swings, released_deg: float = RELEASE_DEG) -> float | None:
    """When a release from `released_deg` first swings to half that (envs/SWING.md's
    half-amplitude time); None if it never does."""
    half = math.radians(released_deg) / 2
    return next((t for t, a in swings if a <= half), None)


def measure(quick: bool) -> list[dict]:
    seconds = 60.0 if quick else 600.0  # episode length
    rows = []
    for name, damping in bearings(quick).items():
        rotational = episode("rotational", damping, seconds, None, pump=True)
        rows.append({
            "bearing": name,
            "rotational": {t: amplitude_at(rotational, t) for t in TIMES if t <= seconds},
            "rotational_settles_s": settling_time(rotational, seconds),
            "parametric_from_rest": end_amplitude(episode("parametric", damping, seconds, 0.0,
                                                          pump=True), seconds),
            "parametric_pushed": end_amplitude(episode("parametric", damping, seconds, None,
                                                       pump=True), seconds),
            "release_half_s": half_time(episode("rotational", damping, seconds, RELEASE_DEG,
                                                pump=False)),
            "curve": [(t, math.degrees(a)) for t, a in rotational],
        })  # fmt: skip
    return rows


def plot(rows: list[dict], seconds: float, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for r in rows:  # a swing that never starts has no half swings: drawn flat at 0
        t, a = zip(*r["curve"], strict=True) if r["curve"] else ((0, seconds), (0, 0))
        ax.plot(t, a, label=r["bearing"])
    ax.axhspan(10, 14, color="0.9", label="the study robot, 10-14 deg")
    ax.set(xlabel="time (s)", ylabel="half-swing amplitude (deg)",
           title="Rotational reference controller from rest")  # fmt: skip
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def report(rows: list[dict], quick: bool, seconds: float) -> tuple[str, list[Target]]:
    times = [t for t in TIMES if t <= (60 if quick else 600)]
    head = " | ".join(f"rotational at {t} s" for t in times)
    lines = [
        "# The swing's bearings", "",
        "`python -m benchmarks.swing_bearings" + " --quick" * quick + "`: reference controllers "
        "from the env's default start, episodes without the over-the-top cut; amplitudes in deg "
        "(mean half swing over the last 10 s).", "",
        f"| bearing | {head} | rotational within 10% of its end value from | "
        "parametric from rest | parametric, 30-deg push | 30-deg release halves after |",
        "|---|" + "---|" * (len(times) + 4),
    ]  # fmt: skip

    def s(x):
        return "never" if x is None else f"{x:.0f} s"

    for r in rows:
        amps = " | ".join(f"{r['rotational'][t]:.1f}" for t in times)
        lines.append(f"| {r['bearing']} | {amps} | {s(r['rotational_settles_s'])} | "
                     f"{r['parametric_from_rest']} | {r['parametric_pushed']} | "
                     f"{s(r['release_half_s'])} |")  # fmt: skip
    lines += ["", "![rotational amplitude over time](swing_bearings.png)", "", "## Machine", "",
              *machine_lines(), "", f"Took {seconds:.0f} s."]  # fmt: skip
    default = rows[0]
    end = max(default["rotational"])
    targets = [
        Target("rotational reference self-starts under the default bearings",
               f">= {STUDY_DEG:g} deg", f"{default['rotational'][end]:.1f} deg at {end} s",
               default["rotational"][end] >= STUDY_DEG),
        Target("parametric reference needs its push under the default bearings",
               "0 deg from rest", f"{default['parametric_from_rest']} deg from rest, "
               f"{default['parametric_pushed']} deg pushed",
               default["parametric_from_rest"] == "0.0"),
    ]  # fmt: skip
    return "\n".join(lines) + "\n", targets


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="60 s episodes, two bearings")
    args = p.parse_args(argv)
    started = time.perf_counter()
    rows = measure(args.quick)
    seconds = 60.0 if args.quick else 600.0
    plot(rows, seconds, RESULTS / f"swing_bearings{'-quick' * args.quick}.png")
    markdown, targets = report(rows, args.quick, time.perf_counter() - started)
    if args.quick:
        markdown = markdown.replace("(swing_bearings.png)", "(swing_bearings-quick.png)")
    for r in rows:
        r.pop("curve")
    command = "python -m benchmarks.swing_bearings" + " --quick" * args.quick
    write_results("swing_bearings", args.quick, markdown, targets, command,
                  time.perf_counter() - started, rows=rows)  # fmt: skip
    print(markdown)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
