"""Speed, as ratios measured in one process (robust to the load of a shared machine): our maze's
`env.step` against Gymnasium's FrozenLake, tabular training throughput (the compiled path of
`agents/tabular/td_kernels.py`) against a plain Python Q-learning loop that learns the same
Q-table, SB3 DQN and PPO through our adapters against SB3 on FrozenLake, and the swing's real-time
factor.

    .venv/bin/python -m benchmarks.speed            # full (about 2 minutes)
    .venv/bin/python -m benchmarks.speed --quick    # small budgets (under 30 s)

Writes benchmarks/results/speed.md (speed-quick.md with --quick). Section 2, the tabular
throughput, is benchmarks/speed_tabular.py.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import importlib.util
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

import envs
from agents.base import Budget
from agents.runs.run_config import RunConfig
from agents.runs.training import TrainingHooks, run_training
from benchmarks.common import ROOT, Target, write_results
from benchmarks.speed_tabular import MAZE, no_score, tabular_section

# FrozenLake's 8x8 board with every hole frozen, and the same board as our maze: one world,
# so a walk takes the same steps in both (FrozenLake's actions are W, S, E, N; ours N, E, S, W).
OPEN8 = ["SFFFFFFF"] + ["FFFFFFFF"] * 6 + ["FFFFFFFG"]
OPEN8_CSV = "S.......\n" + "........\n" * 6 + ".......G\n"
TO_FROZENLAKE = [3, 2, 1, 0]  # our action -> FrozenLake's action in the same direction


@dataclass
class Plan:
    env_steps: int  # steps per env-step sample
    rounds: int  # samples per row, round robin
    episodes: int  # tabular training episodes
    sb3_steps: int
    sb3_rounds: int
    swing_seconds: float
    cold_compile: bool


FULL = Plan(100_000, 5, 3000, 5000, 3, 60.0, True)
QUICK = Plan(5_000, 2, 200, 500, 1, 5.0, False)  # a smoke test: the numbers mean little


def quiet_logger():
    from stable_baselines3.common.logger import Logger

    return Logger(None, [])


# -- machine ---------------------------------------------------------------------------------
def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def loadavg() -> str:
    try:
        return Path("/proc/loadavg").read_text().strip()
    except OSError:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())


def machine() -> list[str]:
    packages = ["numpy", "gymnasium", "stable-baselines3", "torch", "numba", "pymunk"]
    versions = []
    for name in packages:
        try:
            versions.append(f"{name} {importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{name} (not installed)")
    return [
        f"- CPU: {cpu_model()}, {os.cpu_count()} logical cores "
        f"(this process may use {len(os.sched_getaffinity(0))})",
        f"- {platform.system()} {platform.release()}, Python {platform.python_version()}",
        f"- {', '.join(versions)}",
    ]


# -- 1. env.step -------------------------------------------------------------------------------
def time_steps(env, actions: list[int]) -> float:
    """Seconds per step of a fixed walk (resetting where an episode ends, reset time included)."""
    env.reset(seed=0)
    step, reset = env.step, env.reset
    started = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = step(a)
        if terminated or truncated:
            reset()
    return (time.perf_counter() - started) / len(actions)


def env_step_section(plan: Plan, open8: Path) -> tuple[list[str], float]:
    walk = np.random.default_rng(0).integers(0, 4, plan.env_steps).tolist()
    walk_fl = [TO_FROZENLAKE[a] for a in walk]
    cap = 4 * 64
    pairs = [
        (
            "unwrapped, the same 8x8 open world and walk",
            lambda: envs.make(f"maze:{open8}", max_episode_steps=10**9),
            lambda: gym.make("FrozenLake-v1", desc=OPEN8, is_slippery=False).unwrapped,
        ),
        (
            f"`gym.make`, the same stack (TimeLimit {cap}, OrderEnforcing, PassiveEnvChecker)",
            lambda: gym.make("Maze-v0", maze=str(open8), max_episode_steps=cap),
            lambda: gym.make("FrozenLake-v1", desc=OPEN8, is_slippery=False, max_episode_steps=cap),
        ),
        (
            f"the usual way: `envs.make('maze:{MAZE}')` / `gym.make('FrozenLake-v1', "
            "map_name='8x8', is_slippery=False)`",
            lambda: envs.make(f"maze:{MAZE}"),
            lambda: gym.make("FrozenLake-v1", map_name="8x8", is_slippery=False),
        ),
    ]
    built = [(label, ours(), theirs()) for label, ours, theirs in pairs]
    samples = {label: ([], []) for label, _, _ in built}
    for _ in range(plan.rounds):  # round robin: every row sees the same spells of load
        for label, ours, theirs in built:
            samples[label][0].append(time_steps(ours, walk))
            samples[label][1].append(time_steps(theirs, walk_fl))
    lines = [
        "| comparison | ours µs/step | FrozenLake µs/step | ratio ours / FrozenLake |",
        "|---|---|---|---|",
    ]
    ratios = []
    for label, _, _ in built:
        ours, theirs = (statistics.median(x) for x in samples[label])
        ratios.append(ours / theirs)
        lines.append(f"| {label} | {1e6 * ours:.2f} | {1e6 * theirs:.2f} | {ours / theirs:.2f} |")
    text = [
        "## 1. `env.step`: Maze-v0 against FrozenLake-v1 (is_slippery=False)",
        f"Median over {plan.rounds} rounds of {plan.env_steps} random steps (resets included "
        "where an episode ends); target ratio <= 1.0. The first two rows run one world, FrozenLake "
        "with every hole frozen beside an 8x8 all-free maze, on the identical walk; the last row "
        "is each env as one makes it (FrozenLake's holes end episodes, so it resets more).",
        "\n".join(lines),
    ]
    return text, max(ratios[:2])


def compile_times(cold: bool) -> list[str]:
    """numba's import, and the first `learn` (JIT compile into a fresh cache, or a load from
    it) less a second one, each in a fresh interpreter."""
    code = (
        "import sys, time\n"
        "t0 = time.perf_counter(); import numba; t_import = time.perf_counter() - t0\n"
        "from agents.base import Budget\n"
        "from agents.runs.training import RunConfig, run_training\n"
        "def run(algo):\n"
        "    config = RunConfig.defaults(algo, 'maze:regular-5x5', budget=Budget(episodes=1),\n"
        "                                eval_every=10**12)\n"
        "    result = run_training(config, evaluator=lambda policy: {})\n"
        "    assert result.learner.used_fast_path\n"
        "    return result.wall_seconds\n"
        "first = run('q'); second = run('sarsa')\n"
        "print(t_import, first - second)\n"
    )
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        kinds = ["cold: JIT compile into an empty cache", "warm: load from the cache"]
        for kind in kinds if cold else kinds[1:]:
            if not cold:
                env = dict(os.environ)  # the project's own cache (agents/tabular/__pycache__)
            out = subprocess.run(
                [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
            ).stdout.split()
            rows.append(f"| {kind} | {float(out[0]):.2f} | {float(out[1]):.2f} |")
    return [
        "### JIT compile time",
        "The kernels are compiled with `cache=True`: the first run on a machine compiles them "
        "into `agents/tabular/__pycache__` (or `NUMBA_CACHE_DIR`), later runs load them. "
        "Seconds, each in a fresh interpreter: importing numba, and the first `learn()` less a "
        "second one.",
        "\n".join(
            ["| first learn() | import numba (s) | compile or load (s) |", "|---|---|---|"] + rows
        ),
    ]


# -- 4. DQN and PPO ------------------------------------------------------------------------------
def sb3_run(which: str, algo: str, steps: int, open8: Path) -> tuple[float, float]:
    """(wall s, CPU s) of learn() for `steps` steps, SB3 defaults, one torch thread. Our
    adapter lets SB3 end at its step budget by itself, so both do the same updates (PPO: the
    last rollout's included)."""
    import torch
    from stable_baselines3 import DQN, PPO

    torch.set_num_threads(1)
    if which.startswith("ours"):
        vec_env = "dummy" if which == "ours-dummy" else "auto"
        hp = {"torch_threads": 1, "vec_env": vec_env}
        config = RunConfig.defaults(algo, f"maze:{open8}", hp=hp, budget=Budget(timesteps=steps),
                                    eval_every=10**12)  # fmt: skip
        watch = Stopwatch()  # from the start of learning: the model's construction not timed
        run_training(config, hooks=[watch], evaluator=no_score)
        return time.perf_counter() - watch.wall, time.process_time() - watch.cpu
    env = gym.make("FrozenLake-v1", desc=OPEN8, is_slippery=False)
    if which == "sb3-onehot-box":
        env = OneHot(env)
    model = {"dqn": DQN, "ppo": PPO}[algo]("MlpPolicy", env, seed=0, verbose=0, device="cpu")
    model.set_logger(quiet_logger())
    wall, cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    return time.perf_counter() - wall, time.process_time() - cpu


class Stopwatch(TrainingHooks):
    """The wall-clock and CPU times at which learning starts."""

    def on_start(self, learner, config, run_dir, resumed_at) -> None:
        self.wall, self.cpu = time.perf_counter(), time.process_time()


class OneHot(gym.ObservationWrapper):
    """FrozenLake's state index as a one-hot float vector (Box)."""

    def __init__(self, env):
        super().__init__(env)
        self.n = int(env.observation_space.n)
        self.observation_space = gym.spaces.Box(0.0, 1.0, (self.n,), dtype=np.float32)

    def observation(self, observation):
        out = np.zeros(self.n, dtype=np.float32)
        out[int(observation)] = 1.0
        return out


def sb3_section(plan: Plan, open8: Path) -> tuple[list[str], float]:
    n_steps = 2048  # PPO's rollout: whole rollouts, so that SB3 and ours update alike
    budgets = {"dqn": plan.sb3_steps, "ppo": max(1, round(plan.sb3_steps / n_steps)) * n_steps}
    kinds = ["ours", "sb3", "ours-dummy", "sb3-onehot-box"]
    samples = {(algo, kind): [] for algo in ("dqn", "ppo") for kind in kinds}
    for round_ in range(plan.sb3_rounds):
        for algo in ("dqn", "ppo"):
            for kind in kinds if round_ == 0 else kinds[:2]:  # the last two once
                samples[algo, kind].append(sb3_run(kind, algo, budgets[algo], open8))
    lines = [
        "| algo | steps | ours: steps/s (wall, CPU) | SB3 on FrozenLake, Discrete (wall, CPU) | "
        "ratio ours / SB3 (wall, CPU) | ours through DummyVecEnv (wall) "
        "| SB3 on FrozenLake + one-hot Box wrapper (wall) |",
        "|---|---|---|---|---|---|---|",
    ]
    worst = np.inf
    for algo in ("dqn", "ppo"):
        steps = budgets[algo]
        best = {k: min(samples[algo, k]) for k in kinds}  # least disturbed run
        cpu = {k: min(s[1] for s in samples[algo, k]) for k in kinds}
        ours, sb3, dummy, box = (steps / best[k][0] for k in kinds)
        ours_c, sb3_c = steps / cpu["ours"], steps / cpu["sb3"]
        worst = min(worst, ours_c / sb3_c)
        lines.append(
            f"| {algo.upper()} | {steps} | {ours:,.0f}, {ours_c:,.0f} | {sb3:,.0f}, {sb3_c:,.0f} | "
            f"{ours / sb3:.3f}, {ours_c / sb3_c:.3f} | {dummy:,.0f} | {box:,.0f} |"
        )
    text = [
        "## 4. DQN and PPO: our adapters against plain SB3 (target: our wrappers cost <= 5%)",
        "`learn()` for the steps shown (PPO: whole rollouts of 2048), SB3's default "
        f"hyperparameters on both sides, one torch thread, CPU, best of {plan.sb3_rounds}. "
        "Ours: `DQNLearner` / `PPOLearner` "
        "(`agents/deep/sb3.py`: the maze's default `FiniteVecEnv`, which does Monitor's and the "
        "observation encoding's job, the monitor callback at every step, evaluation off) on an "
        "8x8 all-free maze (64 states). SB3: the same model class on FrozenLake-v1 with the "
        "same 8x8 board, holes frozen, is_slippery=False, its Discrete state one-hot encoded by "
        "SB3 as ours is (the ratio's baseline). The last two columns (one run each): ours with "
        "`--hp vec_env=dummy` (SB3's DummyVecEnv over Monitor and the encoding wrapper), and "
        "SB3 fed an explicit one-hot Box observation. The ratio by CPU time is the one other "
        "jobs on the machine disturb least.",
        "\n".join(lines),
    ]
    return text, worst


# -- 5. the swing ----------------------------------------------------------------------------------
def swing_section(plan: Plan) -> tuple[list[str], float]:
    from benchmarks import swing_speed
    from envs.swing import MODES, SwingEnv

    lines = ["| mode | median x real time | by CPU time |", "|---|---|---|"]
    medians = []
    for mode in MODES:

        def make(mode=mode):
            return SwingEnv(mode=mode, episode_seconds=plan.swing_seconds)

        swing_speed.time_episode(make)  # warm-up
        summary = swing_speed.summarize([swing_speed.time_episode(make) for _ in range(3)])
        medians.append(summary["median"])
        lines.append(f"| {mode} | {summary['median']:.0f}x | {summary['cpu_median']:.0f}x |")
    return [
        "## 5. The swing's real-time factor",
        f"Simulated seconds per wall-clock second of a {plan.swing_seconds:g} s `SwingEnv` "
        "episode (Box observation), median of 3, measured by `benchmarks/swing_speed.py`'s "
        f"`time_episode` (its own report has every variant; target {swing_speed.TARGET:g}x).",
        "\n".join(lines),
    ], min(medians)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="small budgets (under 30 s)")
    args = parser.parse_args(argv)
    plan = QUICK if args.quick else FULL
    started = time.perf_counter()
    load_before = loadavg()
    with tempfile.TemporaryDirectory() as tmp:
        open8 = Path(tmp) / "open-8x8.csv"
        open8.write_text(OPEN8_CSV)
        step_text, step_ratio = env_step_section(plan, open8)
        print("env.step done", flush=True)
        tab_text, speedup, same = tabular_section(plan.episodes, plan.rounds)
        print("tabular done", flush=True)
        compile_text = compile_times(plan.cold_compile)
        print("compile times done", flush=True)
        sb3_text, sb3_ratio = sb3_section(plan, open8)
        print("SB3 done", flush=True)
        swing_text, swing_rtf = swing_section(plan)
    elapsed = time.perf_counter() - started
    summary = [
        "| measure | measured | target | met |",
        "|---|---|---|---|",
        f"| Maze-v0 step time / FrozenLake-v1 step time (worse of the like-for-like rows) | "
        f"{step_ratio:.2f} | <= 1.0 | {'yes' if step_ratio <= 1.0 else 'no'} |",
        f"| compiled `q` steps/s / plain Python loop steps/s (same Q-table: "
        f"{'yes' if same else 'NO'}) | {speedup:.0f}x | >= 10x | "
        f"{'yes' if speedup >= 10 and same else 'no'} |",
        f"| our DQN / PPO steps/s / SB3's on FrozenLake (worse of the two, CPU time) | "
        f"{sb3_ratio:.3f} | >= 0.95 | {'yes' if sb3_ratio >= 0.95 else 'no'} |",
        f"| swing real-time factor (slowest mode, median) | {swing_rtf:.0f}x | "
        f">= 2000x (issue 6) | {'yes' if swing_rtf >= 2000 else 'no'} |",
    ]
    command = "python -m benchmarks.speed" + (" --quick" if args.quick else "")
    text = "\n\n".join(
        [
            f"# Speed{' (quick)' if args.quick else ''}",
            f"Written by `{command}` in {elapsed:.0f} s. Every ratio compares runs made in the "
            "same process, round robin, so the machine's load affects both sides alike.",
            "\n".join(summary),
            "## Machine",
            "\n".join(
                machine() + [f"- /proc/loadavg before: `{load_before}`, after: `{loadavg()}`"]
            ),
            *step_text,
            *tab_text,
            *compile_text,
            "## 3. Evaluation",
            "Training's periodic evaluation (`envs.evaluation.FiniteEvaluator`, what "
            "`world_evaluator` returns for finite worlds, and `benchmarks/tabular.py`'s scorer) "
            "asks the policy once for every state's action and follows all starts' paths on "
            "that table; its metrics equal the step-by-step rollout's bit for bit "
            "(tests/test_fast.py). Its cost per evaluation is in the 'scored every 500 steps' "
            "rows above.",
            *sb3_text,
            *swing_text,
        ]
    )
    targets = [
        Target("Maze-v0 step time / FrozenLake-v1's", "<= 1.0", f"{step_ratio:.2f}",
               step_ratio <= 1.0),
        Target("compiled q steps/s / plain Python Q-learning loop's (same Q-table)", ">= 10x",
               f"{speedup:.0f}x", bool(speedup >= 10 and same)),
        Target("our DQN / PPO steps/s / SB3's on FrozenLake (worse of the two)", ">= 0.95",
               f"{sb3_ratio:.3f}", sb3_ratio >= 0.95),
        Target("swing real-time factor (slowest mode)", ">= 2000x", f"{swing_rtf:.0f}x",
               swing_rtf >= 2000),
    ]  # fmt: skip
    out = write_results("speed", args.quick, text, targets, command, elapsed)
    print(text)
    print(f"wrote {out.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
