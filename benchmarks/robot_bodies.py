"""Bodies unlike the model (issue 35's model error): each exported policy against the best
that body allows, so that what the physics takes and what the policy loses are told apart.

    python -m benchmarks.robot_bodies                  # the shipped nao exports, 24 bodies
    python -m benchmarks.robot_bodies --quick          # 4 bodies, 60 s episodes
    python -m benchmarks.robot_bodies [--drawn N] MODE:EXPORT_DIR [MODE:EXPORT_DIR ...]

Each body is one world: every scale alone at 0.8, 0.9, 1.1 and 1.2 (16), and ``--drawn`` (8)
bodies with all four scales drawn at once from [0.8, 1.2] (numpy seed 0, rounded to 0.01),
besides the model itself. In each, with commands 200 and 300 ms late (each policy told the
delay where it can be, `benchmarks.robot_delay.told`), the swing starts at the amplitude the
ideal reference holds on the model (13.25 deg seated, 56.04 standing) and runs 300 s: does
the controller hold it? Beside the policies, in the same world:

- the delay-aware reference (`delay_aware_policy`), tuned on the model;
- the reference retuned for the body: the best of its leads 0 to 0.5 s (step 0.05), each with
  the model's small-oscillation frequency and with the body's own (`small_oscillation_omega`).

"Best known" in a body is the highest amplitude any of these reached there, the policies
included. Three readings of issue 35's "loses at most 10 % of its ideal-model amplitude":
against the policy's own amplitude on the model (what the words say; the physics moves it,
the best known changes with the body as well); the same, asked only in the bodies where the
best known keeps 90 % of its own; and against the best known in the same body. The amplitude
is `envs.swing.control`'s (the settled swing).
Writes results/robot_bodies.md, .json and .png (robot_bodies-quick.* with --quick).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from benchmarks.common import RESULTS, Target, machine_lines, write_results
from benchmarks.engine import add_engine_flag, done, run_all, start_engine
from envs.swing import MODES

POLICY_DIR = RESULTS / "robot_policies"
DEFAULT_POLICIES = [  # part C's nao exports: bqsa --preset nao / nao-standing --best, es
    *(("rotational", POLICY_DIR / f"bqsa-rotational-nao-s{seed}") for seed in range(4)),
    ("rotational", POLICY_DIR / "es-rotational-nao-s0"),
    *(("parametric", POLICY_DIR / f"bqsa-parametric-nao-standing-s{seed}") for seed in range(4)),
    ("parametric", POLICY_DIR / "es-parametric-nao-history-s0"),
]
SCALES = ("mass_scale", "rod_length_scale", "geometry_scale", "damping_scale")
ALONE = (0.8, 0.9, 1.1, 1.2)
DELAYS = (0.2, 0.3)
HOLD_FROM_DEG = {"rotational": 13.25, "parametric": 56.04}  # the ideal reference on the model
LEADS = tuple(round(0.05 * i, 2) for i in range(11))
WITHIN = 0.9  # "loses at most 10 %"


def bodies(drawn: int, quick: bool) -> list[dict[str, float]]:
    """The model ({}), each scale alone, then ``drawn`` bodies with every scale drawn."""
    import numpy as np

    if quick:
        return [{}, {"rod_length_scale": 0.8}, {"geometry_scale": 0.8}, {"damping_scale": 1.2}]
    out: list[dict[str, float]] = [{}]
    out += [{name: scale} for name in SCALES for scale in ALONE]
    rng = np.random.default_rng(0)
    out += [{name: round(float(rng.uniform(0.8, 1.2)), 2) for name in SCALES}
            for _ in range(drawn)]  # fmt: skip
    return out


def body_label(body: dict[str, float]) -> str:
    return ", ".join(f"{k.split('_')[0]} {v}" for k, v in body.items()) or "the model"


def one_body(job) -> dict:
    """One (mode, delay, body): every controller's amplitude there (a Ray task / worker)."""
    from benchmarks.robot_delay import RobotSide, amplitude, told
    from envs.swing.control import ReferenceController, delay_aware_policy
    from envs.swing.geometry import small_oscillation_omega
    from envs.swing.robot import robot_settings

    mode, delay, body, paths, seconds, leads = job
    world = {"action_delay_s": delay, "initial_push_deg": HOLD_FROM_DEG[mode], **body}
    scales, _ = robot_settings(body).draw_scales(None)  # fixed scales: nothing is drawn
    omegas = {"model": None, "body": small_oscillation_omega(scales=scales)}
    retuned = []
    for lead in leads:
        for which, omega in omegas.items():
            ref = ReferenceController(mode, lead_s=lead, lift_lead_s=lead, omega=omega,
                                      delay_s=delay)  # fmt: skip
            retuned.append((amplitude(ref, mode, seconds, **world), lead, which))
    best = max(retuned)
    policies = {path: amplitude(RobotSide(told(Path(path), delay)), mode, seconds, **world)
                for path in paths}  # fmt: skip
    return {"mode": mode, "delay": delay, "body": body, "policies": policies,
            "omega_body": omegas["body"],
            "reference": amplitude(delay_aware_policy(mode, delay), mode, seconds, **world),
            "retuned": {"amplitude": best[0], "lead_s": best[1], "omega": best[2]}}  # fmt: skip


def best_known(cell: dict) -> float:
    return max(cell["reference"], cell["retuned"]["amplitude"], *cell["policies"].values())


def summary(cells: list[dict], policies) -> tuple[list[str], list[Target]]:
    """Per policy and delay: the issue's words (within 10 % of its amplitude on the model), the
    same asked only where the body lets the best known keep 90 % of its own, and the policy
    against the best known in each body."""
    rows = ["| policy | delay | on the model, deg | bodies within 10 % of its amplitude on the "
            "model | bodies where the best known keeps 90 % of its amplitude on the model | "
            "bodies where the policy loses more than 10 % and the best known does not | bodies "
            "within 10 % of the best known in the body | worst policy / best known (body) |",
            "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    targets = []
    for mode, path in policies:
        for delay in DELAYS:
            mine = [c for c in cells if c["mode"] == mode and c["delay"] == delay]
            model = next(c for c in mine if not c["body"])
            own, known = model["policies"][str(path)], best_known(model)
            others = [c for c in mine if c["body"]]
            n = len(others)
            kept = [c["policies"][str(path)] >= WITHIN * own for c in others]
            allowed = [best_known(c) >= WITHIN * known for c in others]
            own_loss = [c for c, k, a in zip(others, kept, allowed, strict=True) if a and not k]
            ratios = [(c["policies"][str(path)] / best_known(c), c) for c in others
                      if best_known(c) > 1.0]  # fmt: skip
            vs_best = sum(r >= WITHIN for r, _ in ratios)
            worst, where = min(ratios, key=lambda rc: rc[0]) if ratios else (1.0, model)
            lost = "; ".join(body_label(c["body"]) for c in own_loss) or "none"
            rows.append(f"| {path.name} | {delay * 1000:.0f} ms | {own:.2f} | {sum(kept)} of {n} "
                        f"| {sum(allowed)} of {n} | {len(own_loss)} ({lost}) | {vs_best} of "
                        f"{len(ratios)} | {worst:.3f} ({body_label(where['body'])}) |")  # fmt: skip
            what = f"{path.name}, {delay * 1000:.0f} ms"
            targets += [
                Target(f"{what}: loses <= 10 % of its amplitude on the model (the issue's words)",
                       f"{n} of {n} bodies", f"{sum(kept)} of {n} (the best known: "
                       f"{sum(allowed)} of {n})", all(kept)),
                Target(f"{what}: loses > 10 % only where the best known in the body does too",
                       "0 bodies", f"{len(own_loss)} ({lost})", not own_loss),
                Target(f"{what}: within 10 % of the best known in the same body",
                       f"{len(ratios)} of {len(ratios)} bodies", f"{vs_best}, worst {worst:.3f}",
                       vs_best == len(ratios)),
            ]  # fmt: skip
    return rows, targets


def cell_rows(cells: list[dict], policies) -> list[str]:
    names = [path.name for _, path in policies]
    rows = ["| mode | delay | body | " + " | ".join(names) + " | delay-aware reference | "
            "reference retuned for the body (lead, omega) |",
            "|---|---|---|" + "---|" * len(names) + "---|---|"]  # fmt: skip
    for c in cells:
        shown = [f"{c['policies'][str(p)]:.2f}" if str(p) in c["policies"] else ""
                 for _, p in policies]  # fmt: skip
        r = c["retuned"]
        rows.append(f"| {c['mode']} | {c['delay'] * 1000:.0f} ms | {body_label(c['body'])} | "
                    + " | ".join(shown) + f" | {c['reference']:.2f} | {r['amplitude']:.2f} "
                    f"({r['lead_s']:.2f} s, {r['omega']}) |")  # fmt: skip
    return rows


def plot(cells: list[dict], policies, path: Path) -> None:
    """Per mode at 200 ms: each body's amplitude, sorted by the best known there."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    modes = [m for m in MODES if any(c["mode"] == m for c in cells)]
    fig, axes = plt.subplots(1, len(modes), figsize=(6 * len(modes), 4), squeeze=False)
    for ax, mode in zip(axes[0], modes, strict=True):
        mine = sorted((c for c in cells if c["mode"] == mode and c["delay"] == DELAYS[0]),
                      key=best_known)  # fmt: skip
        x = range(len(mine))
        ax.plot(x, [best_known(c) for c in mine], "k-", lw=2, label="best known in the body")
        ax.plot(x, [c["reference"] for c in mine], "k:", label="delay-aware reference")
        for _, p in policies:
            if str(p) in mine[0]["policies"]:
                ax.plot(x, [c["policies"][str(p)] for c in mine], "o-", ms=3, label=p.name)
        model = next(i for i, c in enumerate(mine) if not c["body"])
        ax.axvline(model, color="grey", lw=0.8)
        ax.set(title=f"{mode}, commands {DELAYS[0] * 1000:.0f} ms late",
               xlabel="body (sorted by the best known; grey: the model)", ylabel="amplitude, deg")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("policies", nargs="*", metavar="MODE:EXPORT_DIR")
    parser.add_argument("--drawn", type=int, default=8, help="bodies with every scale drawn")
    parser.add_argument("--quick", action="store_true", help="4 bodies, 60 s, 3 leads")
    parser.add_argument("--workers", type=int, default=2)
    add_engine_flag(parser)
    args = parser.parse_args(argv)
    policies = []
    for spec in args.policies:
        mode, _, path = spec.partition(":")
        if mode not in ("rotational", "parametric") or not (Path(path) / "policy.json").is_file():
            print(f"error: {spec}: expected MODE:EXPORT_DIR, MODE rotational or parametric, "
                  "a folder with policy.json", file=sys.stderr)  # fmt: skip
            return 2
        policies.append((mode, Path(path)))
    if not 0 <= args.drawn <= 200:
        print(f"error: --drawn {args.drawn}: must be 0..200", file=sys.stderr)
        return 2
    policies = policies or DEFAULT_POLICIES
    start_engine(args, "benchmarks.robot_bodies")
    started = time.time()
    seconds, leads = (60.0, LEADS[::5]) if args.quick else (300.0, LEADS)
    worlds = bodies(args.drawn, args.quick)
    jobs = [(mode, delay, body, [str(p) for m, p in policies if m == mode], seconds, leads)
            for mode in ("rotational", "parametric") if any(m == mode for m, _ in policies)
            for delay in DELAYS for body in worlds]  # fmt: skip
    cells = done(run_all(one_body, jobs, args.workers, "bodies"))
    command = "python -m benchmarks.robot_bodies" + (" --quick" if args.quick else "")
    command += f" --drawn {args.drawn}" if args.drawn != 8 and not args.quick else ""
    command += "".join(f" {m}:{p}" for m, p in policies) if args.policies else ""
    rows, targets = summary(cells, policies)
    suffix = "-quick" if args.quick else ""
    plot(cells, policies, RESULTS / f"robot_bodies{suffix}.png")
    text = "\n".join([
        "# Bodies unlike the model: each policy against the best the body allows (issue 35)",
        "", f"`{command}`", "",
        f"{len(worlds) - 1} bodies besides the model; the swing started at the ideal "
        f"reference's amplitude (13.25 deg seated, 56.04 standing), {seconds:.0f} s, seed 0, "
        "commands 200 and 300 ms late, every policy told the delay where it can be.", "",
        *rows, "", f"![amplitude per body](robot_bodies{suffix}.png)", "",
        "Every world, deg:", "", *cell_rows(cells, policies), "", *machine_lines()])
    write_results("robot_bodies", args.quick, text, targets, command, time.time() - started,
                  cells=cells)  # fmt: skip
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
