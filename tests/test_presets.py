"""Presets chosen by what the world is (agents/runs/presets.py), formulas, named presets, and the
record of which entry chose what in config.yml."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import ROOT, bfs_block

import envs
from agents.cli import train
from agents.runs.presets import evaluate_formula, named_presets, parse_rule, resolve_preset
from agents.runs.run_config import load_preset
from envs.generators import marked_csv, perfect_maze, room_maze
from safeio.errors import InputError

HYPERPARAMS = ROOT / "hyperparams"


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_no_bundled_preset_names_a_maze():
    for path in HYPERPARAMS.glob("*.yml"):
        for key in yaml.safe_load(path.read_text()):
            assert not str(key).startswith("maze:"), f"{path.name}: entry {key!r} names a maze"


def test_world_properties_against_an_independent_bfs(tmp_path):
    free = perfect_maze(9, 13, seed=3)
    path = write(tmp_path, "m.csv", marked_csv(free, [(0, 0)], [(8, 12)]))
    props = envs.world_properties(f"maze:{path}")
    inner = np.pad(free, 1)  # the border the file adds
    assert props["free_cells"] == int(free.sum())
    assert props["optimal_steps"] == bfs_block(inner, (1, 1), (9, 13))
    assert (props["starts"], props["goals"], props["loops"]) == (1, 1, 0)
    assert (props["rows"], props["cols"]) == (11, 15)
    with_loops = perfect_maze(9, 13, seed=3, extra_openings=3)
    loops = write(tmp_path, "l.csv", marked_csv(with_loops, [(0, 0)], [(8, 12)]))
    assert envs.world_properties(f"maze:{loops}")["loops"] == 1
    room = write(tmp_path, "r.csv", marked_csv(room_maze(4, 5, seed=1), None, [(3, 4)]))
    props = envs.world_properties(f"maze:{room}")
    assert props["starts"] == props["free_cells"] - 1  # no S: every free cell is a start
    assert envs.world_properties("swing:rotational") == {}


def test_rules_match_on_properties_and_merge_in_order(tmp_path):
    write(tmp_path, "x.yml", """
default: {a: 1, b: 1, c: 1}
maze: {b: 2, env_kwargs: {random_start: true}}
"maze where free_cells >= 100": {c: 3}
"maze where starts > 1 and loops == 1": {c: 4, env_kwargs: {max_episode_steps: 9}}
"compound where free_cells >= 1": {c: 5}
maze:my.csv: {a: 6}
""")
    small = {"free_cells": 50, "starts": 1, "loops": 0}
    merged, sources = resolve_preset("x", "maze:other.csv", small, directory=tmp_path)
    assert merged == {"a": 1, "b": 2, "c": 1, "env_kwargs": {"random_start": True}}
    assert sources == {"a": "default", "b": "maze", "c": "default", "env.random_start": "maze"}
    room = {"free_cells": 120, "starts": 90, "loops": 1}
    merged, sources = resolve_preset("x", "maze:my.csv", room, directory=tmp_path)
    assert merged["c"] == 4 and merged["a"] == 6
    assert merged["env_kwargs"] == {"random_start": True, "max_episode_steps": 9}
    assert sources["c"] == "maze where starts > 1 and loops == 1"
    assert sources["a"] == "maze:my.csv"


@pytest.mark.parametrize(
    "key",
    ["maze where size > 3", "maze where free_cells ~ 3", "planet where free_cells > 3",
     "maze where free_cells > x"],
)  # fmt: skip
def test_malformed_rules_are_input_errors(key):
    with pytest.raises(InputError, match="entry"):
        parse_rule(key, "x.yml")


def test_formulas_are_computed_not_evaluated():
    names = {"starts": 91, "free_cells": 92, "n_episodes": 500}
    assert evaluate_formula("=max(500, 50 * starts)", names, "w") == 4550
    assert evaluate_formula("=0.8 * n_episodes", names, "w") == 400
    assert isinstance(evaluate_formula("=0.8 * n_episodes", names, "w"), int)
    assert evaluate_formula("=free_cells / 8", names, "w") == 11.5
    for bad in ("=__import__('os').system('true')", "=starts.real", "=open('x')",
                "=[1, 2]", "=2 ** 1000", "=1 / 0", "=nope + 1", "=lambda: 1"):  # fmt: skip
        with pytest.raises(InputError):
            evaluate_formula(bad, names, "w")


def test_the_user_budget_feeds_the_formulas(tmp_path):
    args = train.build_parser().parse_args(
        ["--algo", "q", "--env", "maze:regular-5x5", "--episodes", "40",
         "--hp", "epsilon_schedule=linear", "epsilon_decay==0.5 * n_episodes"]
    )  # fmt: skip
    config = train.resolve(args).as_dict()
    assert config["budget"]["episodes"] == 40
    assert config["hyperparams"]["epsilon_decay"] == 20
    assert config["preset"]["sources"]["epsilon_decay"] == "--hp"


def test_budget_scales_with_the_starts_and_config_records_the_rule(tmp_path):
    room = write(tmp_path, "room.csv", marked_csv(room_maze(8, 8, seed=0), None, [(7, 7)]))
    starts = envs.world_properties(f"maze:{room}")["starts"]
    assert starts > 10
    out = tmp_path / "run"
    assert train.main(["--algo", "q", "--env", f"maze:{room}", "--run-dir", str(out),
                       "--episodes", "5"]) == 0  # fmt: skip
    config = yaml.safe_load((out / "config.yml").read_text())
    assert config["preset"]["world"]["starts"] == starts
    assert config["preset"]["sources"]["q_init"] == "maze"
    assert load_preset("q", f"maze:{room}")["n_episodes"] == max(500, 50 * starts)


def test_named_preset_brings_back_the_first_wave_settings():
    for algo in ("q", "sarsa", "bqsa", "immune"):
        assert "first-wave" in named_presets(algo)
    preset = load_preset("q", "maze:regular-5x5", name="first-wave")
    assert (preset["alpha"], preset["q_init"], preset["epsilon"]) == (0.5, 0.0, 0.1)
    assert preset["explore"] == "egreedy" and preset["epsilon_schedule"] == "constant"


def test_unknown_named_preset_is_one_error_line(capsys):
    with pytest.raises(SystemExit) as exc:
        train.build_parser()  # the parser exists; the error comes from resolving
        from agents.cli.common import run_main

        run_main(train.main, ["--algo", "q", "--env", "maze:regular-3x3", "--preset", "nope"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.match(r"error: --preset nope: .*first-wave", err[0])


@pytest.mark.parametrize(
    "formula",
    ["=(((9**64)**64)**64)**64", "=round(1, -10**8)", "=(-8)**(1/3)", "=(-8)**0.5",
     "=" + "1+" * 30000 + "1", "=1e308 * 10", "=2**62 * 4", "=1\udcff"],
)  # fmt: skip
def test_formulas_that_would_hang_or_crash_are_one_error(formula):
    with pytest.raises(InputError):
        evaluate_formula(formula, {}, "w")


def test_a_misspelt_rule_is_an_error_not_a_silent_name(tmp_path):
    write(tmp_path, "x.yml", "default: {a: 1}\n'maze when starts > 1': {a: 2}\n")
    with pytest.raises(InputError, match="a rule reads"):
        resolve_preset("x", "maze:m.csv", {"starts": 2}, directory=tmp_path)


def test_hp_env_kwargs_mapping_merges_with_env_keys(tmp_path):
    args = train.build_parser().parse_args(
        ["--algo", "q", "--env", "maze:regular-5x5", "--episodes", "3",
         "--hp", "env_kwargs={random_start: true, max_episode_steps: 7}",
         "env.max_episode_steps=9"]
    )  # fmt: skip
    config = train.resolve(args).as_dict()
    assert config["env_kwargs"] == {"random_start": True, "max_episode_steps": 9}
    assert config["preset"]["sources"]["n_episodes"] == "--episodes"
    assert config["preset"]["sources"].get("n_timesteps") != "--timesteps"  # not given
    bad = train.build_parser().parse_args(["--algo", "q", "--hp", "env_kwargs=abc"])
    with pytest.raises(InputError, match="env_kwargs"):
        train.resolve(bad)
