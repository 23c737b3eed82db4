"""The robot benchmark (issue 35): every exported policy kind and the reference controllers,
through the exported controller, on the swing with its commands applied late, a body unlike the
model and noisy sensors.

    .venv/bin/python -m benchmarks.robot            # both standing and seated (Ray, ~30 min)
    .venv/bin/python -m benchmarks.robot --quick    # tiny policies, 5-s episodes (seconds)

Writes benchmarks/results/robot.md, robot.json and robot.png (amplitude against delay, one line
per policy). Three stages:

1. Policies: for each mode, one run per exported policy kind (`POLICIES`: bqsa's Q-table, the
   ONNX networks of ppo, dqn and es; bqsa `--preset nao` seated and `--preset nao-standing`
   standing (exported `--best`); ppo and es with `--hp env.robot=nao`), with its preset's
   budget (`--quick`: tiny runs), trained and exported by `evaluate.py RUN --export DIR`
   (`benchmarks.robot_common.train_and_export`), as Ray tasks (`benchmarks/engine.py`).
2. The grid, as Ray tasks: each policy, loaded by `swingmaze_controller.load` and fed the raw Box
   observation (`benchmarks.robot_common.controller_rollout`; a predicted-state export also
   told each cell's delay, a second row, `TOLD`), and the reference controllers
   (`envs.swing.REFERENCE_POLICIES`; the delay-aware ones too where envs.swing.control has
   them), over delays `DELAYS_MS` (Swing-v0's `action_delay_s`) x model error `ERRORS` (every
   scale, `mass_scale`, `rod_length_scale`, `geometry_scale`, `damping_scale`, drawn per
   episode from [1 - e, 1 + e]) x sensor noise off / on (`NOISE`: the NAO profile's) x
   `--seeds` evaluation seeds (the episode's reset seed: the start and every draw). One
   600-s episode each (the evaluator's), amplitude = the settled amplitude of its last 10 s.
3. Robot in the loop: each exported policy at 200 ms for `--loop-seconds` of wall clock
   through `benchmarks.robot_loop` (two processes, real time; not on Ray: it is timed), beside
   its offline delayed run.
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import sys
import time
from pathlib import Path

from benchmarks.common import RESULTS, Target, machine_lines, write_results
from benchmarks.engine import FAILED, add_engine_flag, run_all, start_engine
from benchmarks.robot_common import (
    POLICY_KINDS,
    RUNS,
    controller_rollout,
    export_amplitude,
    policy_argv,
    train_and_export,
)
from safeio import atomic

# Trained on the NAO-like profile with a state that knows the commands in flight (`in_flight`):
# the phase advanced by the delay ("predicted", phase states) or the last commands ("history",
# es's standing harmonics: a Box). As a user trains them (envs/ROBOT-TARGETS.md, parts C, D):
# bqsa and ppo `--preset nao` seated, bqsa `--preset nao-standing` standing, exported with
# `evaluate.py RUN --best --export DIR` (EXPORT_FLAGS); standing ppo and es by --hp.
NAO = ["--hp", "env.robot=nao", "env.in_flight=predicted"]
NAO_BOX = ["--hp", "env.robot=nao", "env.in_flight=history"]
NAO_PRESET = ["--preset", "nao"]
NAO_BQSA = "bqsa, preset nao (table)"
POLICIES = {
    **POLICY_KINDS,
    NAO_BQSA: (
        "bqsa",
        {"rotational": NAO_PRESET, "parametric": ["--preset", "nao-standing"]},
    ),  # fmt: skip
    "ppo, trained robot=nao (onnx)": ("ppo", {"rotational": NAO_PRESET, "parametric": NAO}),
    "es, trained robot=nao (onnx)": ("es", {"rotational": NAO, "parametric": NAO_BOX}),
}
EXPORT_FLAGS = {(NAO_BQSA, "parametric"): ["--best"]}  # (label, mode) -> evaluate.py's flags
# A predicted-state export runs twice: as loaded (the trained delay) and told each cell's delay
# (`swingmaze_controller.load(DIR, delay_s=d)`, the robot's measured delay): this row's label.
TOLD = ", told the delay"
REFERENCE = "reference"
DELAY_AWARE = "reference, delay-aware"
DELAYS_MS = (0, 50, 100, 200, 300)
ERRORS = (0.0, 0.1, 0.2)
SCALES = ("mass_scale", "rod_length_scale", "geometry_scale", "damping_scale")
NOISE = {"angle_noise_deg": 0.5, "rate_noise_deg_s": 2.0}  # envs.swing.robot.NAO_PROFILE's
MODES = ("rotational", "parametric")
EPISODE_S = 600.0  # the evaluator's episode (envs.swing.EVAL_SECONDS)
QUICK = {"modes": ("rotational",), "delays": (0, 200), "errors": (0.0, 0.2), "episode": 5.0}
LOOP_DELAY_MS = 200


def world_options(delay_ms: float, error: float, noise: bool) -> dict:
    """Swing-v0's robot options for one cell of the grid (none at all for the ideal robot)."""
    options: dict = {}
    if delay_ms:
        options["action_delay_s"] = delay_ms / 1000
    if error:
        options.update({name: [1.0 - error, 1.0 + error] for name in SCALES})
    if noise:
        options.update(NOISE)
    return options


def unusable(export: str) -> str | None:
    """Why the exported controller cannot run `export` (it refuses to load it, or its first
    observation), or None."""
    import swingmaze_controller as controller
    from benchmarks.robot_loop import first_observation

    try:
        policy = controller.load(export)
        policy.reset()
        policy.act(first_observation(export))
    except controller.ControllerError as exc:
        return str(exc)
    return None


def delay_aware(mode: str, delay_s: float):
    """Part A's delay-aware reference controller acting early by `delay_s`, or None where
    envs.swing.control has none."""
    from envs.swing import control

    make = getattr(control, "delay_aware_policy", None)
    return None if make is None else make(mode, delay_s)


def predicted(export: str) -> bool:
    """Whether the export keeps a predicted state (one that can be told the robot's delay)."""
    import swingmaze_controller as controller

    return getattr(controller.load(export).memory, "kind", None) == "predicted"


def evaluate_cell(job: tuple) -> float:
    """One episode's settled amplitude (deg). `job`: (label, mode, export dir or None, delay
    ms, error, noise, seed, episode s); a label ending in TOLD loads the export told the delay."""
    from envs.swing import REFERENCE_POLICIES

    label, mode, export, delay_ms, error, noise, seed, episode = job
    options = world_options(delay_ms, error, noise)
    if export is not None:
        told = delay_ms / 1000 if label.endswith(TOLD) else None
        return export_amplitude(export, mode, options, seed, episode, delay_s=told)
    policy = REFERENCE_POLICIES[mode] if label == REFERENCE else delay_aware(mode, delay_ms / 1000)
    world = {**options, "episode_seconds": episode}
    return controller_rollout(policy, mode, seed=seed, **world)["amplitude_deg"]


def median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def robot_targets(cells: dict, mode: str, errors) -> list[Target]:
    """Issue 35's targets for nao bqsa in `mode` (as loaded and told the delay): >= 85 % of the
    ideal reference at 200 and 300 ms; ppo and es at least as good; under the worst model error
    (noise off) read both ways: loses <= 10 % of its ideal-body amplitude, and within 10 % of
    the delay-aware reference in the same body (per seed: the seed draws the body)."""
    out = []
    base = median(cells.get((REFERENCE, mode, 0, 0.0, False), []))
    worst = max(errors)
    for nao in (NAO_BQSA, NAO_BQSA + TOLD):
        for d in (200, 300):
            got = median(cells.get((nao, mode, d, 0.0, False), []))
            if got is None or base is None:
                continue
            out.append(Target(
                f"swing:{mode}: {nao} at {d} ms (ideal body, no noise), over the ideal "
                f"reference at 0 ms ({base:.2f} deg)", ">= 0.85 (aim 0.95)",
                f"{got / base:.3f} ({got:.2f} deg)", got >= 0.85 * base))  # fmt: skip
            for net in ("ppo, trained robot=nao (onnx)", "es, trained robot=nao (onnx)"):
                net = net + TOLD if nao.endswith(TOLD) and (net + TOLD, mode, d, 0.0, False) \
                    in cells else net  # fmt: skip
                other = median(cells.get((net, mode, d, 0.0, False), []))
                if other is not None:
                    out.append(Target(
                        f"swing:{mode}: {net} at {d} ms against {nao}", ">= bqsa's",
                        f"{other:.2f} vs {got:.2f} deg", other >= got))  # fmt: skip
            ideal_body = median(cells.get((nao, mode, d, 0.0, False), []))
            off = cells.get((nao, mode, d, worst, False), [])
            if ideal_body and off:
                out.append(Target(
                    f"swing:{mode}: {nao} at {d} ms, body +-{worst:.0%} (median over seeds) "
                    "against its ideal body", "loses <= 10 %",
                    f"{1 - median(off) / ideal_body:+.1%} lost ({median(off):.2f} vs "
                    f"{ideal_body:.2f} deg)", median(off) >= 0.9 * ideal_body))  # fmt: skip
            ref = cells.get((DELAY_AWARE, mode, d, worst, False), [])
            # bodies where the reference does not swing at all (0 deg) say nothing of the policy
            pairs = [(a, r) for a, r in zip(off, ref, strict=True) if r > 0] \
                if off and len(ref) == len(off) else []  # fmt: skip
            if pairs:
                ratios = [a / r for a, r in pairs]
                still = len(off) - len(pairs)
                out.append(Target(
                    f"swing:{mode}: {nao} at {d} ms, body +-{worst:.0%}, against the "
                    "delay-aware reference in the same body (each seed"
                    + (f"; {still} where it stays at 0 deg left out" if still else "") + ")",
                    ">= 0.90 each",
                    f"worst {min(ratios):.3f}, {sum(r >= 0.9 for r in ratios)} of {len(ratios)}",
                    min(ratios) >= 0.9))  # fmt: skip
    return out


def plot(cells: dict, labels: list[str], modes, delays, errors, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    worst = max(errors)
    panels = [(0.0, False, "ideal body, no noise"), (worst, True, f"+-{worst:.0%} body, noise on")]
    fig, axes = plt.subplots(2, len(modes), figsize=(6.5 * len(modes), 8), squeeze=False)
    for row, (error, noise, what) in enumerate(panels):
        for ax, mode in zip(axes[row], modes, strict=True):
            for label in labels:
                ys = [median(cells.get((label, mode, d, error, noise), [])) for d in delays]
                if any(y is not None for y in ys):
                    style = "--" if label.startswith(REFERENCE) else "-"
                    ys = [float("nan") if y is None else y for y in ys]
                    ax.plot(delays, ys, marker="o", label=label, ls=style)
            ax.set_title(f"swing:{mode}: {what}")
            ax.set_xlabel("command delay (ms)")
            ax.set_ylabel("settled amplitude, median over seeds (deg)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize="x-small")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    atomic.write_bytes(path, buffer.getvalue())


def replot(quick: bool) -> int:
    """Redraw the plot from the last run's robot.json."""
    from benchmarks.common import read_results

    _, record = read_results("robot", quick)
    if record is None:
        print("error: no robot.json to redraw from", file=sys.stderr)
        return 2
    cells = {(c["policy"], c["mode"], c["delay_ms"], c["model_error"], c["noise"]):
             c["amplitudes_deg"] for c in record["cells"]}  # fmt: skip
    labels = list(dict.fromkeys(key[0] for key in cells))
    modes = list(dict.fromkeys(key[1] for key in cells))
    delays = sorted({key[2] for key in cells})
    errors = sorted({key[3] for key in cells})
    plot(cells, labels, modes, delays, errors, RESULTS / f"robot{'-quick' if quick else ''}.png")
    return 0


def print_targets(path: str) -> None:
    """Print `robot_targets` recomputed from a robot*.json's cells (the rules of this code, on
    the numbers of an earlier run): `python -c "from benchmarks.robot import print_targets;
    print_targets('benchmarks/results/robot-part-preset.json')"`."""
    import json

    record = json.loads(Path(path).read_text())
    cells = {(c["policy"], c["mode"], c["delay_ms"], c["model_error"], c["noise"]):
             c["amplitudes_deg"] for c in record["cells"]}  # fmt: skip
    errors = sorted({key[3] for key in cells})
    for mode in dict.fromkeys(key[1] for key in cells):
        for t in robot_targets(cells, mode, errors):
            print(f"| {t.what} | {t.target} | {t.measured} | {'yes' if t.met else '**no**'} |")


def cell_text(values: list[float]) -> str:
    if not values:
        return "-"
    if len(values) == 1:
        return f"{values[0]:.2f}"
    return f"{median(values):.2f} [{min(values):.2f}, {max(values):.2f}]"


def loop_runs(exports: dict, labels, modes, seconds: float) -> list[dict]:
    """Robot in the loop: each of `labels`' exports at LOOP_DELAY_MS beside its offline run."""
    from benchmarks.robot_loop import compare

    out = []
    for mode in modes:
        for label in labels:
            if (label, mode) in exports:
                result = compare(exports[label, mode], LOOP_DELAY_MS / 1000, seconds, seed=0)
                out.append({"policy": label, "mode": mode, **result})
                print(f"loop {label} {mode}: {result['loop']['amplitude_deg']:.3f} vs "
                      f"{result['offline_amplitude_deg']:.3f}", file=sys.stderr)  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny policies, 5-s episodes")
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--seeds", type=int, default=3, help="evaluation seeds per cell")
    parser.add_argument(
        "--loop-seconds",
        type=float,
        default=60.0,
        help="each robot-in-the-loop run's length, wall-clock s (0: none)",
    )
    parser.add_argument(
        "--plot-only",
        action="store_true",
        help="redraw robot.png from robot.json (robot-quick's with --quick); run nothing",
    )
    parser.add_argument(
        "--reuse-policies",
        action="store_true",
        help="keep the exports of an earlier run of the same commands",
    )
    parser.add_argument(
        "--policies",
        nargs="+",
        metavar="TEXT",
        help="only the policies whose label contains one of TEXT (the references always); "
        "the report is then robot-part-TEXT.{md,json,png}, robot.* untouched",
    )
    add_engine_flag(parser)
    args = parser.parse_args(argv)
    policies = POLICIES
    if args.policies:
        policies = {k: v for k, v in POLICIES.items() if any(t in k for t in args.policies)}
        if not policies:
            print(f"error: --policies {' '.join(args.policies)}: no policy label contains "
                  f"any of them (labels: {', '.join(POLICIES)})", file=sys.stderr)  # fmt: skip
            return 2
    name = "-".join(["robot-part", *args.policies]) if args.policies else "robot"
    if not name.replace("-", "").isalnum():
        print(f"error: --policies {' '.join(args.policies)}: letters and digits only (they "
              "name the report)", file=sys.stderr)  # fmt: skip
        return 2
    if args.plot_only:
        return replot(args.quick)
    start_engine(args, "benchmarks.robot")
    quick = args.quick
    modes = QUICK["modes"] if quick else MODES
    delays = QUICK["delays"] if quick else DELAYS_MS
    errors = QUICK["errors"] if quick else ERRORS
    episode = QUICK["episode"] if quick else EPISODE_S
    seeds = 1 if quick else args.seeds
    loop_seconds = min(args.loop_seconds, 2.0) if quick else args.loop_seconds
    started = time.perf_counter()

    root = RUNS / ("benchmark-quick" if quick else "benchmark")
    train_jobs = [(label, mode, (policy_argv(label, mode, quick, kinds=POLICIES),
                                 str(root / mode / label.split()[0].strip(",") / str(i))))
                  for mode in modes for i, label in enumerate(POLICIES)
                  if label in policies]  # fmt: skip
    trained = run_all(train_and_export, [(*j[2], args.reuse_policies,
                                          EXPORT_FLAGS.get((j[0], j[1]), [])) for j in train_jobs],
                      args.workers, "policies")  # fmt: skip
    exports = {(label, mode): export for (label, mode, _), export
               in zip(train_jobs, trained, strict=True) if export is not None}  # fmt: skip
    for key, export in list(exports.items()):
        why = unusable(export)
        if why is not None:  # reported with the runs that failed; its cells left out
            FAILED.append(f"{key[1]} {key[0]}: the exported controller refuses it: {why}"[:300])
            del exports[key]

    for (label, mode), export in list(exports.items()):
        if predicted(export):
            exports[label + TOLD, mode] = export
    told = {label for label, _ in exports}
    labels = [REFERENCE, *([DELAY_AWARE] if delay_aware(modes[0], 0.0) is not None else [])]
    for label in policies:
        labels += [label, *([label + TOLD] if label + TOLD in told else [])]
    jobs = []
    for mode in modes:
        for label in labels:
            if label not in (REFERENCE, DELAY_AWARE) and (label, mode) not in exports:
                continue
            export = exports.get((label, mode))
            for d in delays:
                for e in errors:
                    for noise in (False, True):
                        jobs += [(label, mode, export, d, e, noise, s, episode)
                                 for s in range(seeds)]  # fmt: skip
    amplitudes = run_all(evaluate_cell, jobs, args.workers, "episodes")
    cells: dict[tuple, list[float]] = {}
    for job, amplitude in zip(jobs, amplitudes, strict=True):
        if amplitude is not None:
            cells.setdefault((job[0], job[1], job[3], job[4], job[5]), []).append(amplitude)
    looped = ("bqsa (table)", "ppo (onnx)", NAO_BQSA)
    loops = loop_runs(exports, looped, modes, loop_seconds) \
        if loop_seconds > 0 else []  # fmt: skip

    # -- targets -------------------------------------------------------------------------------
    from envs.swing import reference_amplitude

    targets = []
    for mode in modes:
        ideal = reference_amplitude(mode, eval_seconds=episode)["reference_amplitude_deg"]
        first = (REFERENCE, mode, None, 0, 0.0, False, 0, episode)  # the default world, seed 0
        seed0 = next((a for j, a in zip(jobs, amplitudes, strict=True) if j == first), None)
        targets.append(Target(
            f"swing:{mode}: reference, delay 0, robot options off, seed 0, through this benchmark",
            f"= reference_amplitude() {ideal:.4f} deg (bit for bit)",
            "-" if seed0 is None else f"{seed0:.4f} deg", seed0 == ideal))  # fmt: skip
        targets += robot_targets(cells, mode, errors)
    for run in loops:
        ratio = run["amplitude_ratio"]
        targets.append(Target(
            f"robot in the loop, swing:{run['mode']} {run['policy']}, {LOOP_DELAY_MS} ms, "
            f"{run['seconds']:g} s wall ({run['loop']['late_commands']} late commands)",
            "within 2 % of the offline delayed run",
            "-" if ratio is None else f"{ratio:.4f} ({run['loop']['amplitude_deg']:.3f} vs "
            f"{run['offline_amplitude_deg']:.3f} deg)",
            ratio is not None and abs(ratio - 1) <= 0.02))  # fmt: skip

    # -- the report ----------------------------------------------------------------------------
    seconds = time.perf_counter() - started
    given = sys.argv[1:] if argv is None else argv
    command = " ".join(["python -m benchmarks.robot", *given])
    png = RESULTS / f"{name}{'-quick' if quick else ''}.png"
    plot(cells, labels, modes, delays, errors, png)
    lines = [
        "# The swing on a robot: delay, model error, noise",
        "",
        f"Written by `{command}` in {seconds:.0f} s, {args.workers} runs at a time; load average "
        f"at the end {os.getloadavg()[0]:.2f}.",
        "",
        *machine_lines(),
        "",
        "Each policy is exported (`evaluate.py RUN --export DIR`) and run by "
        "`swingmaze_controller` on the raw Box observation, one call per 50-ms decision; the "
        "references are the bang-bang controllers of `envs/swing/control.py`. Swing-v0's robot "
        "model (`envs/swing/robot.py`) applies each command `action_delay_s` late; model error "
        "+-e draws each of mass, rod length, geometry and damping scale per episode from "
        "[1 - e, 1 + e]; noise adds the NAO profile's sensor noise (angle 0.5 deg, rate 2 "
        f"deg/s). One {episode:g}-s episode per cell and seed ({seeds} seed"
        f"{'s' * (seeds > 1)}: the reset seed, so the start and every draw), amplitude = the "
        "settled amplitude of its last 10 s; cells give the median [min, max] over seeds. "
        + (
            "Policies from tiny runs (a smoke test: their numbers mean nothing). "
            if quick
            else "Policies trained with their presets' budgets (training seed 0). "
        )
        + "`trained robot=nao`: with `--hp env.robot=nao` (`envs/swing/robot.py`'s NAO-like "
        "profile); `preset nao`: bqsa with `--preset nao` seated, `--preset nao-standing` "
        "standing (exported with `--best`, its best evaluated table); the commands are in "
        f"`robot.json` (`train_commands`). `{TOLD.strip(', ')}`: a predicted-state export "
        "loaded with each cell's delay (`swingmaze_controller.load(DIR, delay_s=d)`, the "
        "robot's measured delay told); the row above it is the same export as loaded (its "
        "trained delay).",
        "",
        f"![amplitude against delay]({name}" + ("-quick" if quick else "") + ".png)",
    ]
    for mode in modes:
        lines += ["", f"## swing:{mode}: ideal body, no noise", "",
                  "| policy | " + " | ".join(f"{d} ms" for d in delays) + " |",
                  "|---|" + "---|" * len(delays)]  # fmt: skip
        for label in labels:
            row = [cell_text(cells.get((label, mode, d, 0.0, False), [])) for d in delays]
            if any(c != "-" for c in row):
                lines.append(f"| {label} | " + " | ".join(row) + " |")
        lines += ["", f"## swing:{mode}: every body and noise (median over seeds, deg)", "",
                  "| policy | model error | noise | " + " | ".join(f"{d} ms" for d in delays)
                  + " |",
                  "|---|---|---|" + "---|" * len(delays)]  # fmt: skip
        for label in labels:
            for e in errors:
                for noise in (False, True):
                    row = [median(cells.get((label, mode, d, e, noise), [])) for d in delays]
                    if all(v is None for v in row):
                        continue
                    shown = " | ".join("-" if v is None else f"{v:.2f}" for v in row)
                    lines.append(f"| {label} | +-{e:.0%} | {'on' if noise else 'off'} | {shown} |")
    if loops:
        lines += ["", f"## Robot in the loop ({LOOP_DELAY_MS} ms)", "",
                  "`python -m benchmarks.robot_loop EXPORT --delay-ms 200 --seconds "
                  f"{loop_seconds:g}`: the simulator and the controller as two processes on a "
                  "pipe, paced to the wall clock.", "",
                  "| mode | policy | two processes (deg) | offline (deg) | ratio | identical | "
                  "late commands | round trip p50 / p99 (ms) |",
                  "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for run in loops:
            loop = run["loop"]
            lines.append(
                f"| {run['mode']} | {run['policy']} | {loop['amplitude_deg']:.3f} | "
                f"{run['offline_amplitude_deg']:.3f} | {run['amplitude_ratio'] or 0:.4f} | "
                f"{'yes' if run['identical'] else 'no'} | {loop['late_commands']} | "
                f"{loop['round_trip_p50_ms']:.2f} / {loop['round_trip_p99_ms']:.2f} |"
            )
    lines += ["", "## Targets", "", "| what | target | measured | met |", "|---|---|---|---|"]
    lines += [f"| {t.what} | {t.target} | {t.measured} | {'yes' if t.met else '**no**'} |"
              for t in targets]  # fmt: skip
    data = [{"policy": k[0], "mode": k[1], "delay_ms": k[2], "model_error": k[3],
             "noise": k[4], "amplitudes_deg": v} for k, v in cells.items()]  # fmt: skip
    path = write_results(name, quick, "\n".join(lines), targets, command, seconds,
                         cells=data, loops=loops,
                         train_commands={f"{m} {label}": " ".join(
                                             ["python train.py", *a, "; python evaluate.py RUN",
                                              *EXPORT_FLAGS.get((label, m), []), "--export DIR"])
                                         for label, m, (a, _) in train_jobs})  # fmt: skip
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
