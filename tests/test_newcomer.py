"""Issue 37, a newcomer's first hour: "did you mean" on unknown names, flags a command cannot
honour refused, the resume command on Ctrl-C."""

from __future__ import annotations

import csv
import json
import shlex
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from agents.cli import evaluate, sweep, train
from agents.cli.common import run_main
from safeio.errors import did_you_mean
from tests.conftest import ROOT

TYPOS = {  # argv of train.py -> the name the error must suggest
    "algo": (["--algo", "qq"], "'q'"),
    "flag": (["--algo", "q", "--episdes", "4"], "'--episodes'"),
    "world": (["--algo", "q", "--env", "maz:random-10x10"], "'maze'"),
    "maze": (["--algo", "q", "--env", "maze:random-10x11"], "'random-10x10'"),
    "family": (["--algo", "q", "--env", "mazes:perfec-11x11"], "'perfect'"),
    "swing": (["--algo", "q", "--env", "swing:rotationl"], "'rotational'"),
    "layout": (["--algo", "q", "--env", "compound:compund-22x17"], "'compound-22x17'"),
    "hp": (["--algo", "q", "--hp", "alpah=0.5"], "'alpha'"),
    "sb3 hp": (["--algo", "dqn", "--hp", "learning_rat=0.1"], "'learning_rate'"),
    "world option": (["--algo", "q", "--hp", "env.random_strat=true"], "'random_start'"),
    "preset": (["--algo", "q", "--preset", "first-wav"], "'first-wave'"),
}


def one_error_line(capsys, main, argv) -> str:
    with pytest.raises(SystemExit) as stop:
        run_main(main, argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert stop.value.code == 2 and len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


@pytest.mark.parametrize("case", sorted(TYPOS))
def test_unknown_names_suggest_the_closest(tmp_path, monkeypatch, capsys, case):
    monkeypatch.chdir(tmp_path)
    argv, expected = TYPOS[case]
    line = one_error_line(capsys, train.main, argv)
    assert f"(did you mean {expected}?)" in line, line
    assert not (tmp_path / "checkpoints").exists()


def test_no_suggestion_when_nothing_is_close():
    assert did_you_mean("zzzz", ["alpha", "gamma"]) == ""
    assert did_you_mean("gama", ["alpha", "gamma"]) == " (did you mean 'gamma'?)"


UNUSABLE = {  # (main, argv) -> the flag the error must name first
    "vi episodes": (train.main, ["--algo", "vi", "--episodes", "5"], "--episodes"),
    "pi timesteps": (train.main, ["--algo", "pi", "--timesteps", "5"], "--timesteps"),
    "vi eval": (train.main, ["--algo", "vi", "--eval-every", "5"], "--eval-every"),
    "vi hp budget": (train.main, ["--algo", "vi", "--hp", "n_episodes=5"], "--hp n_episodes"),
    "plot without compare": (evaluate.main, ["RUN", "--plot", "c.png"], "--plot"),
    "plot with optimum": (
        evaluate.main,
        ["--optimum", "--env", "maze:regular-3x3", "--plot", "c.png"],
        "--plot",
    ),
    "render with compare": (evaluate.main, ["--compare", "a", "--render", "r.png"], "--render"),
    "env with compare": (evaluate.main, ["--compare", "a", "--env", "maze:regular-3x3"], "--env"),
    "run with optimum": (evaluate.main, ["RUN", "--optimum", "--env", "compound"], "RUN_DIR"),
    "json with export": (evaluate.main, ["RUN", "--export", "out", "--json"], "--json"),
    "render with export": (
        evaluate.main,
        ["RUN", "--export", "o", "--render", "r.png"],
        "--render",
    ),
    "best with compare": (evaluate.main, ["--compare", "a", "--best"], "--best"),
    "format without export": (evaluate.main, ["RUN", "--format", "onnx"], "--format"),
    "gif with compare": (evaluate.main, ["--compare", "a", "--gif", "e.gif"], "--gif"),
    "log steps without plot": (evaluate.main, ["--compare", "a", "--log-steps"], "--log-steps"),
    "sweep resume trials": (sweep.main, ["--resume", "s", "--trials", "5"], "--resume"),
    "sweep resume objective": (sweep.main, ["--resume", "s", "--objective", "best"], "--resume"),
    "sweep cpus of a cluster": (
        sweep.main,
        ["--algo", "q", "--address", "auto", "--cpus", "2"],
        "--cpus",
    ),  # fmt: skip
}


@pytest.mark.parametrize("case", sorted(UNUSABLE))
def test_flags_a_command_cannot_honour_are_refused(tmp_path, monkeypatch, capsys, case):
    """Checked before anything is read or written: RUN and the runs need not exist."""
    monkeypatch.chdir(tmp_path)
    main, argv, flag = UNUSABLE[case]
    line = one_error_line(capsys, main, argv)
    assert line.startswith(f"error: {flag}"), line
    assert any(why in line for why in ("does not use it", "drop", "goes with", "its own")), line
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_prints_the_command_that_resumes_the_run(tmp_path, monkeypatch, capsys):
    """Ctrl-C after the first checkpoint: the printed command names this interpreter, train.py
    and the run, and running it continues the run to its budget."""
    from agents.monitor import TrainingMonitor

    original = TrainingMonitor._log_and_save

    def ctrl_c(self, metrics):
        original(self, metrics)
        raise KeyboardInterrupt

    monkeypatch.chdir(tmp_path)
    argv = ["--algo", "q", "--env", "maze:regular-5x5", "--episodes", "30", "--eval-every", "50"]
    with monkeypatch.context() as m:
        m.setattr(TrainingMonitor, "_log_and_save", ctrl_c)
        assert train.main([*argv, "--run-dir", "my run"]) == 130
    out = capsys.readouterr().out.splitlines()
    (line,) = [x for x in out if x.startswith("to continue it: ")]
    python, script, *rest = shlex.split(line.removeprefix("to continue it: "))
    assert Path(python).absolute() == Path(sys.executable).absolute()
    assert Path(script).resolve() == ROOT / "train.py"  # the script, not agents/cli/train.py
    assert rest == ["--resume", "my run"]
    assert train.main(rest) == 0
    assert "resuming q on maze:regular-5x5 from its last checkpoint" in capsys.readouterr().out
    assert json.loads((tmp_path / "my run" / "eval.json").read_text())["episodes"] == 30


def test_the_controller_installs_alone_and_needs_onnxruntime_only_for_networks(
    tmp_path, monkeypatch, capsys
):
    """Its own pyproject.toml asks for numpy alone (onnxruntime is the `onnx` extra); with
    onnxruntime missing a table still loads and acts, and an ONNX policy fails in one line."""
    import swingmaze_controller

    tomllib = pytest.importorskip("tomllib")  # (Python 3.11+)

    folder = Path(swingmaze_controller.__file__).parent
    project = tomllib.loads((folder / "pyproject.toml").read_text())["project"]
    assert [d.split(">")[0] for d in project["dependencies"]] == ["numpy"]
    assert project["optional-dependencies"]["onnx"][0].startswith("onnxruntime")

    run = tmp_path / "run"
    assert train.main(["--algo", "q", "--env", "maze:regular-3x3", "--run-dir", str(run)]) == 0
    for fmt in ("json", "onnx"):
        assert evaluate.main([str(run), "--export", str(tmp_path / fmt), "--format", fmt]) == 0
    capsys.readouterr()
    monkeypatch.setitem(sys.modules, "onnxruntime", None)  # `import onnxruntime` fails
    table = swingmaze_controller.load(tmp_path / "json")
    # regular-3x3: from the start (0, 0) the one way is east, along the top row
    assert table.action_name(table.act(0)) == "EAST"
    with pytest.raises(swingmaze_controller.ControllerError) as refused:
        swingmaze_controller.load(tmp_path / "onnx")
    message = str(refused.value)
    assert "needs onnxruntime" in message and "[onnx]" in message and "\n" not in message


def eval_steps(run_dir: Path) -> list[int]:
    with open(run_dir / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    return [int(r["time/total_timesteps"]) for r in rows if r.get("eval/optimality_ratio")]


def test_eval_freq_is_eval_every_and_sets_the_cadence_in_steps(tmp_path, capsys):
    """--eval-freq (RL Zoo's name) and --eval-every are one flag; after the first episode's
    evaluation, every evaluation is the first episode end at or after a multiple of N (a
    regular-9x9 episode is at most 4 x 49 free cells = 196 steps), the last at the end of the
    budget."""
    argv = ["--algo", "q", "--env", "maze:regular-9x9", "--episodes", "40", "--seed", "2"]
    steps = {}
    for flag in ("--eval-freq", "--eval-every"):
        run = tmp_path / flag
        assert train.main([*argv, flag, "300", "--run-dir", str(run)]) == 0
        steps[flag] = eval_steps(run)
        config = yaml.safe_load((run / "config.yml").read_text())
        assert config["eval_every"] == 300
    capsys.readouterr()
    assert steps["--eval-freq"] == steps["--eval-every"]
    evals = steps["--eval-freq"][1:-1]  # (the first episode's; the last: the budget's end)
    assert len(evals) >= 3 and [e // 300 for e in evals] == list(range(1, len(evals) + 1)), steps
    assert all(e % 300 < 196 for e in evals), steps


def fake_run(algo: str, seed: int, alpha: float, ratio, curve) -> tuple:
    config = {"algo": algo, "env": "maze:regular-5x5", "seed": seed, "env_kwargs": {},
              "hyperparams": {"alpha": alpha, "gamma": 0.99}, "budget": {"episodes": 10},
              "eval_every": 100, "preset": {"name": None, "sources": {}}}  # fmt: skip
    return f"runs/{algo}-a{alpha}-s{seed}", config, {"optimality_ratio": ratio}, curve


def test_compare_groups_by_setting_with_a_bootstrap_interval_of_the_mean():
    """Groups: the seeds of one setting; label: what tells it apart; the interval: rliable's
    percentile bootstrap of the mean, checked against an independent numpy bootstrap."""
    from agents.runs.compare import group_runs, group_table, mean_intervals

    values = [0.2, 0.4, 0.9, 1.0, 0.6]
    rows = [fake_run("q", s, 0.5, v, {}) for s, v in enumerate(values)]
    rows += [fake_run("q", s, 1.0, 1.0, {}) for s in range(2)]
    rows += [fake_run("q", 9, 1.0, "abc", {})]  # a damaged eval.json: shown, not counted
    groups = group_runs(rows)
    assert [g.label for g in groups] == ["q on maze:regular-5x5 alpha=0.5",
                                         "q on maze:regular-5x5 alpha=1.0"]  # fmt: skip
    assert [len(g.runs) for g in groups] == [5, 3]
    lines = group_table(groups, ["optimality_ratio"])
    assert lines[1].split()[-4:-2] == ["5", "0.62"] and lines[2].endswith("3      1 [1, 1] n=2")
    (mean, ci) = mean_intervals({"a": np.array(values)[:, None]})["a"]
    # the same runs give the same interval (rliable draws from numpy's global generator)
    np.random.seed(12345)
    before = np.random.get_state()[1].copy()
    assert mean_intervals({"a": np.array(values)[:, None]})["a"][1].tolist() == ci.tolist()
    assert (
        np.random.get_state()[1] == before
    ).all()  # and the caller's generator is left as it was
    rng = np.random.default_rng(1)
    means = np.array(values)[rng.integers(0, 5, (20000, 5))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    assert mean[0] == pytest.approx(0.62) and ci[0][0] < 0.62 < ci[1][0]
    assert ci[0][0] == pytest.approx(low, abs=0.03) and ci[1][0] == pytest.approx(high, abs=0.03)


def test_compare_curves_are_step_functions_on_the_union_of_steps():
    from agents.runs.compare import group_curve

    steps, values = group_curve([[(100, 0.0), (300, 1.0)], [(150, 0.5), (200, 1.0)]])
    assert steps.tolist() == [150, 200, 300]  # from the first step both seeds have a value
    assert values.tolist() == [[0.0, 0.0, 1.0], [0.5, 1.0, 1.0]]
    assert group_curve([[(100, 0.5)], [(100, float("nan"))]]) is None


def test_renders_draw_the_path_taken_and_gifs_walk_it(tmp_path, monkeypatch, capsys):
    """The greedy path of an optimal policy is a shortest path (BFS), drawn through each of its
    cells' centres; `--gif` animates it, the agent at the start first and at the goal last."""
    from PIL import Image

    import envs
    from envs.evaluation import optimal_costs, toward_goal
    from envs.render import AGENT_RGB, PATH_RGB, greedy_path, grid_rgb
    from tests.conftest import bfs_block

    env = envs.make("maze:perfect-11x11")
    world = env.unwrapped
    actions = toward_goal(world.model, optimal_costs(world.model))
    path = greedy_path(world.model, actions, world.model.starts[0], world.max_episode_steps)
    assert path[0] == world.starts[0] and path[-1] == world.goals[0]
    assert len(path) - 1 == bfs_block(world.grid.free, path[0], path[-1]) == 44
    moves = zip(path, path[1:], strict=False)
    assert all(abs(r0 - r1) + abs(c0 - c1) == 1 for (r0, c0), (r1, c1) in moves)
    img = grid_rgb(world.grid, paths=[path], cell_px=16)
    centres = [tuple(img[r * 16 + 8, c * 16 + 8]) for r, c in path]
    assert centres == [PATH_RGB] * len(path)
    off_path = [(r, c) for r, c in map(tuple, np.argwhere(world.grid.free)) if (r, c) not in path]
    assert all(tuple(img[r * 16 + 8, c * 16 + 8]) != PATH_RGB for r, c in off_path)

    monkeypatch.chdir(tmp_path)
    argv = ["--optimum", "--env", "maze:perfect-11x11", "--gif", "walk.gif"]
    assert evaluate.main(argv) == 0
    capsys.readouterr()
    gif = Image.open(tmp_path / "walk.gif")
    assert gif.n_frames >= len(path)  # a frame per step (repeats of the last may be merged)
    px = gif.size[0] // 11
    agent_at = []
    for frame in (0, gif.n_frames - 1):
        gif.seek(frame)
        rgb = np.asarray(gif.convert("RGB"))
        agent_at.append(
            tuple(int(v) for v in np.argwhere(np.all(rgb == AGENT_RGB, axis=2))[0] // px)
        )
    assert agent_at == [path[0], path[-1]]


def test_a_long_curve_is_thinned_to_its_cap_keeping_both_ends():
    from agents.runs.compare import CURVE_POINTS, group_curve

    steps, values = group_curve([[(x, x % 7) for x in range(1, 5001)]])
    assert len(steps) == CURVE_POINTS and (steps[0], steps[-1]) == (1, 5000)
    assert values[0].tolist() == [x % 7 for x in steps]
