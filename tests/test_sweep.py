"""`sweep.py`: search spaces checked before Ray starts, bad flags as one error line, and a sweep
on a local Ray (in a private network namespace: loopback only) that survives a killed worker
and Ctrl-C, and resumes."""

from __future__ import annotations

import pytest
import yaml

from agents.cli import sweep
from agents.cli.common import run_main
from agents.sweeps.search_space import read_space
from safeio.errors import InputError
from tests.conftest import needs_loopback_namespace, run_on_loopback


@pytest.mark.parametrize(
    "text, message",
    [
        ("alpha: {type: float, low: 0.5, high: 0.1}", "alpha: low 0.5 must be below high 0.1"),
        ("alpha: {type: real, low: 0, high: 1}", "alpha: expected {type: float|int|categorical"),
        ("alpha: {type: float, low: 0, high: 1, log: true}", "a log range above 0"),
        ("alpha: {type: float, low: 0, high: 1, step: 2}", "unknown field 'step'"),
        ("explore: {type: categorical, choices: []}", "choices must be a non-empty list"),
        ("clone_n: {type: int, low: 1.5, high: 4}", "low must be an integer"),
        ("alphax: {type: float, low: 0.1, high: 1}", "alphax: unknown hyperparameter"),
        ("explore: {type: categorical, choices: [greedy, sideways]}", "explore"),
        ("- alpha", "expected a mapping"),
    ],
)
def test_a_bad_space_is_refused_naming_the_file_and_key(tmp_path, text, message):
    path = tmp_path / "space.yml"
    path.write_text(text)
    with pytest.raises(InputError, match=message.replace("{", r"\{").replace("|", r"\|")):
        read_space("q", path)
    assert str(path) in str(pytest.raises(InputError, read_space, "q", path).value)


def test_every_learner_with_settings_has_a_default_space_its_check_accepts():
    for algo in ("q", "sarsa", "bqsa", "immune", "dqn", "ppo", "es"):
        assert read_space(algo)  # parses, and every end of every range passes the learner


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--algo", "vi"], "no search space"),
        (["--algo", "q", "--trials", "0"], "--trials 0: must be a positive integer"),
        (["--algo", "q", "--env", "swing:rotational", "--objective", "steps_to_optimal"],
         "the swing has no optimum"),
        (["--algo", "q", "--env", "maze:no-such-maze"], "no-such-maze"),
        (["--algo", "q", "--hp", "clone_n=fast"], "clone_n"),
        (["--algo", "q", "--hp", "alpha=0.5"], "--hp alpha: also in the search space"),
        (["--algo", "q", "--space", "missing.yml"], "--space missing.yml: no such file"),
        (["--algo", "q", "--name", "../up"], "a plain directory name"),
        (["--resume", "sweeps/none"], "missing (not a sweep's directory?)"),
        (["--resume", "sweeps/none", "--algo", "q"], "drop --algo"),
    ],
)  # fmt: skip
def test_bad_sweep_flags_are_one_error_line_before_ray_starts(tmp_path, monkeypatch, capsys,
                                                              argv, message):  # fmt: skip
    import ray

    monkeypatch.setattr(ray, "init", lambda *a, **k: pytest.fail("Ray started (off loopback)"))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        run_main(sweep.main, argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.startswith("error: ") and err.count("\n") == 1
    assert message in err
    assert not (tmp_path / "sweeps").exists() or argv[0] == "--resume"


@pytest.mark.ray
@needs_loopback_namespace
def test_a_sweep_on_ray_survives_a_killed_worker_and_ctrl_c_and_resumes(tmp_path):
    """tests/ray_sweep_check.py drives sweep.py in a network namespace with only loopback up."""
    seen = run_on_loopback("ray_sweep_check.py", tmp_path)
    assert seen["sockets"] and seen["off_loopback"] == []  # every Ray socket on 127.0.0.1
    assert seen["killed"], "no Ray trial worker was found to kill"
    assert seen["first_exit"] == 130 and "--resume sweeps/faults" in seen["first_out"]
    assert seen["resume_exit"] == 0, seen["resume_out"]
    root = tmp_path / "sweeps" / "faults"
    summary = (root / "summary.md").read_text()
    assert "4 completed" in summary and "Trials whose worker died" in summary, summary
    best = yaml.safe_load((root / "best.yml").read_text())
    space = read_space("q")
    (entry,) = best.values()
    assert list(best) == ["maze:regular-5x5"] and set(entry) == set(space)
    for name, value in entry.items():
        dim = space[name]
        assert value in dim.choices if dim.type == "categorical" else dim.low <= value <= dim.high
    # Each seed of each completed trial is a normal run directory.
    from agents.runs.run_config import read_config

    runs = sorted(root.glob("trials/trial-*/seed-*/eval.json"))
    assert len(runs) >= 12  # 4 trials x 3 seeds
    config = read_config(runs[0].parent)
    assert config["algo"] == "q" and config["seed"] in (500, 501, 502)
