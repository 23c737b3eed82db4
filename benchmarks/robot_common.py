"""What the robot benchmarks share (controller_latency, robot_loop, robot): exported policies
made from runs of `train.py`, the world an exported swing policy is judged in, and one episode
of the exported controller (`swingmaze_controller`, not the training env) driving Swing-v0.

The controller always gets the swing's raw Box observation ``[angle, rate, *posture]``, as a
robot's sensors give it; a table or network trained on the phase states or harmonics
discretizes it with the rule stored in its `policy.json`. The world is the one the policy was
trained in, judged as the evaluator judges it (`envs.swing.judged_kwargs`: training-only options
and reward shaping dropped, the episode `eval_seconds` long), less the robot options (delay,
noise, model error: part A's, issue 35), which each benchmark sets itself.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
from pathlib import Path
from typing import Any

from benchmarks.common import RESULTS
from envs.kinds import ROBOT_OPTIONS  # the benchmarks set these

# The observation's options: the controller discretizes the Box observation itself and keeps the
# commands in flight (`in_flight`) itself.
OBSERVATION_OPTIONS = ("observation", "grid", "phase_bins", "hold_until_change", "in_flight")
RUNS = RESULTS / "runs" / "robot"  # git-ignored (benchmarks/results/runs/)

# Label -> (algo, train.py flags): one run per exported policy kind. `--quick` budgets below.
POLICY_KINDS: dict[str, tuple[str, list[str]]] = {
    "bqsa (table)": ("bqsa", []),
    "ppo (onnx)": ("ppo", []),
    "dqn (onnx)": ("dqn", []),
    "es (onnx)": ("es", []),
}
# Tiny runs: the presets' observations and network sizes (what a controller's latency depends
# on), 5-second episodes, nothing learnt to speak of.
# algo -> (budget flags, --hp overrides)
QUICK_BUDGET: dict[str, tuple[list[str], list[str]]] = {
    "bqsa": (["--episodes", "3"], []),
    "ppo": (["--timesteps", "256"], []),
    "dqn": (["--timesteps", "256"], []),
    "es": (["--timesteps", "800"], ["population=4", "parents=2", "rollout_steps=50"]),
}
QUICK_WORLD = ["env.episode_seconds=5", "env.eval_seconds=5"]


def policy_argv(label: str, mode: str, quick: bool, seed: int = 0, kinds=POLICY_KINDS) -> list[str]:
    """`train.py` arguments of the run behind policy `label` (of `kinds`: algo and flags, or
    algo and {mode: flags}) on `swing:MODE` (the preset's budget, or a tiny one with `quick`)."""
    algo, flags = kinds[label]
    if isinstance(flags, dict):
        flags = flags[mode]
    argv = ["--algo", algo, "--env", f"swing:{mode}", "--seed", str(seed), *flags]
    if quick:
        budget, hp = QUICK_BUDGET[algo]
        argv += [*budget, "--eval-every", "100000", "--hp", *hp, *QUICK_WORLD]
    return argv


def train_and_export(job: tuple) -> str:
    """Train `train.py ARGV` into `DIR/run` and export its policy (the learner's default format)
    into `DIR/export`; returns the export directory. `job`: (argv, DIR), (argv, DIR, reuse) or
    (argv, DIR, reuse, export flags: evaluate.py's, e.g. ["--best"]): with reuse, an export that
    DIR holds already from the same ARGV, flags and preset settings (`DIR/argv.json`; an edit of
    hyperparams/ALGO.yml that changes the run's settings retrains it) is kept.
    Quiet: their output goes nowhere (a module-level function, for `benchmarks.engine.run_all`)."""
    from agents.cli import evaluate, train

    argv, where, *rest = job
    export_flags = list(rest[1]) if len(rest) > 1 else []  # e.g. ["--best"]
    record = {"argv": argv, "export": export_flags, "preset": preset_settings(argv)}
    root = Path(where)
    run_dir, export_dir, recorded = root / "run", root / "export", root / "argv.json"
    if rest and rest[0] and recorded.is_file() and (export_dir / "policy.json").is_file():
        if json.loads(recorded.read_text()) == record:
            return str(export_dir)
    shutil.rmtree(root, ignore_errors=True)
    root.mkdir(parents=True)
    with contextlib.redirect_stdout(io.StringIO()):
        if train.main([*argv, "--run-dir", str(run_dir)]) != 0:
            raise RuntimeError(f"python train.py {' '.join(argv)} failed")
        if evaluate.main([str(run_dir), *export_flags, "--export", str(export_dir)]) != 0:
            raise RuntimeError(f"python evaluate.py {run_dir} --export failed")
    recorded.write_text(json.dumps(record))
    return str(export_dir)


def preset_settings(argv: list[str]) -> dict[str, Any]:
    """The settings `train.py ARGV`'s preset gives its run (`--algo`, `--env`, `--preset`),
    before `--hp`: what a reused export must have been trained with besides ARGV itself."""
    from agents.runs.presets import resolve_preset

    def flag(name: str) -> str | None:
        return argv[argv.index(name) + 1] if name in argv else None

    return resolve_preset(flag("--algo"), flag("--env"), name=flag("--preset"))[0]


def exported_world(export_dir: str | Path) -> tuple[str, dict[str, Any]]:
    """(mode, Swing-v0 options) an exported swing policy is judged in: its world as the
    evaluator sees it, with the Box observation and without the robot options."""
    from envs.swing import judged_kwargs

    meta = json.loads((Path(export_dir) / "policy.json").read_text())
    world = meta["world"]
    family, _, mode = world["env"].partition(":")
    if family != "swing":
        raise ValueError(f"{export_dir}: a policy for {world['env']!r}, not the swing")
    kwargs = judged_kwargs(world.get("env_kwargs") or {})
    dropped = (*OBSERVATION_OPTIONS, *ROBOT_OPTIONS, "render_mode")
    return mode, {k: v for k, v in kwargs.items() if k not in dropped}


def controller_rollout(policy, mode: str, seed: int = 0, **env_kwargs: Any) -> dict[str, Any]:
    """One episode of `policy` (a `swingmaze_controller` policy, or any `act`-er; `reset()` is
    called first where it has one) driving Swing-v0's Box observation: `envs.swing.rollout`'s
    result (amplitude_deg, half_swings...)."""
    from envs.swing import rollout

    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset()
    act = policy.act if hasattr(policy, "act") else policy
    return rollout(act, mode, seed=seed, observation="box", **env_kwargs)


def export_amplitude(export: str, mode: str, options: dict, seed: int, episode: float,
                     delay_s: float | None = None, hold: bool | None = None) -> float:
    """One episode's settled amplitude (deg) of the exported controller in `export`, loaded
    with `delay_s` / `hold` (`swingmaze_controller.load`), in its judged world plus the robot
    `options`: one cell of `benchmarks.robot`'s grid."""
    import swingmaze_controller as controller

    exported_mode, world = exported_world(export)
    assert exported_mode == mode
    policy = controller.load(export, delay_s=delay_s, hold=hold)
    world = {**world, **options, "episode_seconds": episode}
    return controller_rollout(policy, mode, seed=seed, **world)["amplitude_deg"]


def reference_policy(mode: str):
    """The reference controller of `mode` as an `act`-er (it keeps no history)."""
    from envs.swing import REFERENCE_POLICIES

    return REFERENCE_POLICIES[mode]
