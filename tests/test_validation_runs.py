"""One validation layer (issue 15), continued from tests/test_validation.py: world options, run
settings and flags, and the small faults (a start on a goal, run directories chosen at once,
maze file tokens, config.yml fields).

Each bad value ends `train.py` (or `evaluate.py`) with exit code 2 and exactly one line
`error: ...` on stderr, and leaves no run directory; good values of the same kinds still train.
"""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml

import envs
from agents.cli import evaluate, train
from agents.cli.common import fail, run_main
from agents.runs.run_config import new_run_dir
from envs.evaluation import FiniteEvaluator
from envs.grid import parse_csv
from safeio.errors import InputError
from safeio.validate import Rule, check
from tests.validating import MAZE, fails, hp, trains

pytestmark = pytest.mark.hostile  # counted by benchmarks/hostile.py


# --- 3. world options ---------------------------------------------------------------------------
WORLD_BAD = [
    (MAZE, "max_episode_steps=2.5"),  # not truncated to 2
    (MAZE, "max_episode_steps=0"),  # not "the default"
    (MAZE, "max_episode_steps=-1"),
    (MAZE, "max_episode_steps=true"),
    (MAZE, "max_episode_steps=abc"),
    (MAZE, "random_start=abc"),  # not true
    (MAZE, "random_start=1"),
    (MAZE, "step_reward=true"),
    (MAZE, "step_reward=abc"),
    (MAZE, "step_reward=.inf"),
    (MAZE, "goal_reward=abc"),
    (MAZE, "goal_reward=null"),
    (MAZE, "render_mode=human"),
    (MAZE, "colour=red"),
    (MAZE, "maze=regular-5x5"),  # the spec's own option
    ("compound", "wall_following=abc"),
    ("compound", "max_episode_steps=1.5"),
    ("compound", "layout=no-such-layout"),
    ("swing:parametric", "observation=grid"),
    ("swing:parametric", "decision_dt=0"),
    ("swing:parametric", "decision_dt=-0.05"),
    ("swing:parametric", "decision_dt=abc"),
    ("swing:parametric", "decision_dt=0.013"),  # not a multiple of physics_dt
    ("swing:parametric", "episode_seconds=0"),
    ("swing:parametric", "episode_seconds=-5"),
    ("swing:parametric", "episode_seconds=true"),
    ("swing:parametric", "initial_push_deg=500"),
    ("swing:parametric", "initial_push_deg=.nan"),
    ("swing:parametric", "initial_noise_deg=-1"),
    ("swing:parametric", "damping=5"),
    ("swing:parametric", "damping=medium"),
    ("swing:parametric", "damping={pivot_friction: -1}"),
    ("swing:parametric", "damping={pivot_friction: abc}"),
    ("swing:parametric", "damping={bogus: 1}"),
    ("swing:parametric", "max_angle_deg=0"),
    ("swing:parametric", "max_angle_deg=200"),
    ("swing:parametric", "grid=[2.5, 3]"),
    ("swing:parametric", "grid=[0, 4]"),
    ("swing:parametric", "grid=[2]"),
    ("swing:parametric", "grid=abc"),
    ("swing:parametric", "grid=[4096, 4096]"),
    ("swing:parametric", "grid_angle_deg=0"),
    ("swing:parametric", "physics_dt=0"),
    ("swing:parametric", "physics_dt=1e-9"),
    ("swing:parametric", "reward=money"),
    ("swing:parametric", "hold_until_change=abc"),
    ("swing:parametric", "random_start=2"),
    ("swing:parametric", "random_start_min_deg=-1"),
    ("swing:parametric", "random_start_min_deg=181"),
    ("swing:parametric", "observation=harmonics"),  # q's preset holds until the state changes
    ("swing:parametric", "mode=combined"),
]


@pytest.mark.parametrize(("spec", "pair"), WORLD_BAD)
def test_bad_world_options(capsys, tmp_path, spec, pair):
    key = pair.partition("=")[0]
    line = fails(capsys, tmp_path, ["--algo", "q", "--env", spec, "--episodes", "2",
                                    *hp(f"env.{pair}")])  # fmt: skip
    assert key in line or "physics_dt" in line, line


def test_world_options_are_checked_in_python_too():
    with pytest.raises(InputError, match="max_episode_steps=2.5"):
        envs.make(MAZE, max_episode_steps=2.5)
    from envs.maze import MazeEnv
    from envs.swing import SwingEnv

    with pytest.raises(InputError, match="random_start=abc"):
        MazeEnv("regular-3x3", random_start="abc")
    with pytest.raises(InputError, match=r"random_start_min_deg \(30\) must not exceed"):
        SwingEnv(random_start=True, random_start_deg=20, random_start_min_deg=30)
    with pytest.raises(InputError, match="grid="):
        SwingEnv(observation="discrete", grid=(2.5, 3))
    assert MazeEnv("regular-3x3", max_episode_steps=np.int64(5)).max_episode_steps == 5


def test_good_swing_options_still_train(tmp_path):
    trains(tmp_path, ["--algo", "q", "--env", "swing:parametric", "--episodes", "1",
                      *hp("env.episode_seconds=1", "env.grid=[3, 3]", "env.max_angle_deg=null",
                          "env.damping={pivot_friction: 0.1}")])  # fmt: skip


# --- run settings and flags ------------------------------------------------------------------
RUN_BAD = [
    (["--hp", "eval_every=0"], "eval_every=0"),  # not "the default"
    (["--hp", "eval_every=2.5"], "eval_every=2.5"),
    (["--hp", "stop_at_optimal=abc"], "stop_at_optimal=abc"),  # not true
    (["--hp", "stop_at_optimal=1"], "stop_at_optimal=1"),
    (["--hp", "max_seconds=0"], "max_seconds=0"),
    (["--hp", "max_seconds=abc"], "max_seconds=abc"),
    (["--hp", "max_seconds=true"], "max_seconds=true"),
    (["--hp", "n_episodes=2.5"], "n_episodes=2.5"),
    (["--hp", "n_timesteps=0"], "n_timesteps=0"),
    (["--hp", "env_kwargs=[1]"], "env_kwargs"),
    (["--seed", "-1"], "--seed -1"),
    (["--episodes", "0"], "--episodes 0"),
    (["--timesteps", "-5"], "--timesteps -5"),
    (["--eval-every", "0"], "--eval-every 0"),
]


HUGE = "9" * 400  # an int no float holds
OUTSIZE = [
    ("q", f"alpha={HUGE}", "alpha="),
    ("q", "alpha=" + "9" * 5000, "alpha="),  # over Python's 4300 digits: read as a string
    ("q", "alpha=&a [*a]", "alpha"),  # a YAML list that holds itself
    ("q", f"eval_every={HUGE}", "eval_every="),
    ("q", f"env.max_episode_steps={HUGE}", "max_episode_steps="),
    ("dqn", f"batch_size={HUGE}", "batch_size="),
    ("dqn", f"n_envs={HUGE}", "n_envs="),
    ("dqn", "policy_kwargs={net_arch: &a [*a]}", "policy_kwargs"),
    ("es", f"tournament_size={HUGE}", "tournament_size="),
    ("es", "tournament_size=1000000", "tournament_size="),
]


@pytest.mark.parametrize(("algo", "pair", "expected"), OUTSIZE, ids=lambda x: str(x)[:30])
def test_outsize_values(capsys, tmp_path, algo, pair, expected):
    budget = ["--episodes", "2"] if algo == "q" else ["--timesteps", "64"]
    fails(capsys, tmp_path, ["--algo", algo, "--env", MAZE, *budget, *hp(pair)], expected)


@pytest.mark.parametrize(("args", "expected"), RUN_BAD)
def test_bad_run_settings(capsys, tmp_path, args, expected):
    fails(capsys, tmp_path, ["--algo", "q", "--env", MAZE, *args], expected)


def test_one_line_whatever_the_message(capsys):
    with pytest.raises(SystemExit):
        fail("first\nsecond\r\nthird")
    assert capsys.readouterr().err == "error: first second third\n"


# --- 4. small faults ------------------------------------------------------------------------
def test_a_start_on_a_goal_is_optimal_and_stops_at_optimal(tmp_path):
    maze = tmp_path / "one.csv"
    maze.write_text("0\n")  # 1x1: the start is the goal
    metrics = FiniteEvaluator(envs.make(f"maze:{maze}"))(lambda s: np.zeros_like(s))
    assert metrics["success_rate"] == 1.0 and metrics["optimality_ratio"] == 1.0
    run_dir = trains(tmp_path, ["--algo", "q", "--env", f"maze:{maze}", "--episodes", "50",
                                *hp("stop_at_optimal=true", "env.random_start=true")])  # fmt: skip
    result = yaml.safe_load((run_dir / "eval.json").read_text())
    assert result["optimality_ratio"] == 1.0 and result["episodes"] == 1


def test_run_directories_chosen_at_once_differ(tmp_path):
    base = tmp_path / "checkpoints" / "maze" / "q-s0"
    barrier = threading.Barrier(8)
    made: list[Path] = []

    def pick():
        barrier.wait()
        made.append(new_run_dir(base))

    threads = [threading.Thread(target=pick) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(made)) == 8 and all(p.is_dir() for p in made)
    assert new_run_dir(base).name == "q-s0-8"


@pytest.mark.parametrize(
    "text",
    ["\u017f,0\n0,G\n", "\u017f0\n0G\n", "0,0\n0,\u0262\n", "S,\uff10\n0,G\n"],
    ids=["long-s-csv", "long-s-chars", "small-capital-g", "fullwidth-zero"],
)
def test_only_ascii_tokens_in_maze_files(tmp_path, capsys, text):
    with pytest.raises(InputError, match="unknown token"):
        parse_csv(text, "m.csv")
    maze = tmp_path / "m.csv"
    maze.write_text(text, encoding="utf-8")
    fails(capsys, tmp_path, ["--algo", "q", "--env", f"maze:{maze}", "--episodes", "2"], "m.csv")


@pytest.fixture(scope="module")
def q_run(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("q") / "run"
    assert train.main(["--algo", "q", "--env", MAZE, "--episodes", "2", "--run-dir",
                       str(run_dir)]) == 0  # fmt: skip
    return run_dir


CONFIG_BAD = {
    "unknown field": {"colour": "red"},
    "seed a string": {"seed": "abc"},
    "seed a bool": {"seed": True},
    "seed negative": {"seed": -1},
    "hyperparams a list": {"hyperparams": [1]},
    "env a number": {"env": 5},
    "env_kwargs a string": {"env_kwargs": "abc"},
    "algo a number": {"algo": 5},
    "algo unknown": {"algo": "telepathy"},
    "budget a string": {"budget": "abc"},
    "budget zero": {"budget": {"episodes": 0, "timesteps": None}},
    "budget unknown": {"budget": {"weeks": 1}},
    "eval_every zero": {"eval_every": 0},
    "stop_at_optimal a string": {"stop_at_optimal": "yes"},
    "max_seconds negative": {"max_seconds": -1},
    "preset a string": {"preset": "abc"},
    "hyperparam of the wrong type": {"hyperparams": {"alpha": True}},
    "seed of 5000 digits": {"seed": "HUGE"},
    "nested 3000 deep": {"env": "DEEP"},
}


@pytest.mark.parametrize("damage", CONFIG_BAD.values(), ids=CONFIG_BAD.keys())
def test_bad_config_fields_are_one_error_naming_the_file(capsys, tmp_path, q_run, damage):
    run_dir = tmp_path / "copy"
    shutil.copytree(q_run, run_dir)
    path = run_dir / "config.yml"
    config = yaml.safe_load(path.read_text())
    for key, value in damage.items():
        if key == "hyperparams" and isinstance(value, dict):
            value = {**config["hyperparams"], **value}
        config[key] = value
    text = yaml.safe_dump(config)
    text = text.replace("HUGE", "9" * 5000).replace("DEEP", "[" * 3000 + "]" * 3000)
    path.write_text(text)
    with pytest.raises(SystemExit) as info:
        run_main(evaluate.main, [str(run_dir), "--json"])
    assert info.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    key = next(iter(damage))
    assert str(path) in lines[0], lines[0]
    assert key in lines[0] or damage[key] in ("HUGE", "DEEP"), lines[0]


def test_a_good_config_still_evaluates(capsys, q_run):
    assert run_main(evaluate.main, [str(q_run), "--json"]) == 0
    assert "optimality_ratio" in capsys.readouterr().out


def test_rule_messages():
    assert Rule("int", 1).describe() == "an integer >= 1"
    assert Rule("number", 0, 1, low_open=True).describe() == "a number in (0, 1]"
    assert Rule("str", choices=("a", "b"), optional=True).describe() == "one of a, b, or null"
    with pytest.raises(InputError, match=r"^x='a\\nb': must be an integer$"):
        check("x", "a\nb", Rule("int"))
