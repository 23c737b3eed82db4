"""The robot in the loop (issue 35): the simulator and the exported controller as two processes
in real time give the episode of the same policy run offline with its commands applied late,
where no command is late. A real-time test: 5-second episodes, so it waits about 5 s of wall
clock per case; nothing in it is timed (a late command skips the comparison instead)."""

from __future__ import annotations

import json

import pytest

import swingmaze_controller as controller
from benchmarks import robot
from benchmarks.robot_common import exported_world, policy_argv, train_and_export
from benchmarks.robot_loop import compare, offline_run, run_loop
from envs.swing import SwingEnv, settled_amplitude_deg
from tests.conftest import run_cli

SECONDS = 5.0
DEADLINE_S = 0.045  # generous: a reply within 45 ms of its boundary (it takes about 1 ms)

pytestmark = pytest.mark.realtime


@pytest.fixture(scope="module")
def table_export(tmp_path_factory):
    """A tiny bqsa run on the seated swing, exported as its Q-table (phase states)."""
    root = tmp_path_factory.mktemp("robot-loop")
    return train_and_export((policy_argv("bqsa (table)", "rotational", quick=True), str(root)))


# Model error drawn per episode and sensor noise: the same draws in both runs (the reset seed).
WORLD = {"mass_scale": [0.8, 1.2], "damping_scale": [0.8, 1.2], "angle_noise_deg": 0.5}


def late_by_hand(export_dir: str, n: int, seed: int = 0, world: dict = WORLD) -> list:
    """The half swings of the policy driving the env with the command decided on observation k
    applied at decision k + n, action 0 (the rest posture) before the first: a plain list,
    independent of the loop's bookkeeping and of Swing-v0's own delay."""
    policy = controller.load(export_dir)
    mode, options = exported_world(export_dir)
    env = SwingEnv(mode=mode, **{**options, **world, "episode_seconds": SECONDS})
    obs, _ = env.reset(seed=seed)
    decided = []
    for k in range(env.max_steps):
        decided.append(policy.act(obs))
        obs, _, terminated, truncated, _ = env.step(decided[k - n] if k >= n else 0)
        if terminated or truncated:
            break
    return env.world.half_swings()


def test_a_robot_benchmark_cell_is_the_late_loop(table_export):
    """benchmarks.robot's cell (100 ms, every scale drawn from [0.8, 1.2], the NAO profile's
    noise) scores the by-hand late loop in that world."""
    world = {**{s: [0.8, 1.2] for s in robot.SCALES}, **robot.NOISE}
    half_swings = late_by_hand(table_export, 2, seed=3, world=world)
    by_hand = settled_amplitude_deg(half_swings, SECONDS)
    cell = robot.evaluate_cell(("t", "rotational", table_export, 100, 0.2, True, 3, SECONDS))
    assert cell == by_hand and by_hand > 0


def skip_if_late(loop: dict) -> None:
    if loop["late_commands"]:
        pytest.skip(f"{loop['late_commands']} commands late on a loaded machine: not comparable")


def test_two_processes_give_the_offline_run_without_delay(table_export):
    result = compare(table_export, 0.0, SECONDS, seed=0, deadline_s=DEADLINE_S)
    skip_if_late(result["loop"])
    assert result["loop"]["steps"] == round(SECONDS / 0.05)
    assert result["identical"] and result["amplitude_ratio"] == 1.0
    assert result["loop"]["amplitude_deg"] > 0


def test_a_delayed_loop_applies_each_command_n_decisions_late(table_export):
    """100 ms late on a body 20 % off the model, with a noisy angle: the two-process run is
    Swing-v0's own delayed run (action_delay_s) and the by-hand late loop, bit for bit."""
    loop = run_loop(table_export, 0.1, SECONDS, seed=1, deadline_s=DEADLINE_S, world=WORLD)
    skip_if_late(loop)
    assert loop["half_swings"] == late_by_hand(table_export, 2, seed=1)
    assert loop["half_swings"] == offline_run(table_export, 0.1, SECONDS, 1, WORLD)["half_swings"]
    assert loop["half_swings"] != late_by_hand(table_export, 0, seed=1)  # the delay shows


def test_bad_input_is_one_error_line(table_export, tmp_path):
    for argv, message in (
        ([str(tmp_path)], "no policy.json"),
        ([table_export, "--delay-ms", "70"], "whole number of decisions"),
        ([table_export, "--delay-ms", "-50"], "whole number of decisions"),
        ([table_export, "--hp", "env.mass"], "expected KEY=VALUE"),
        ([table_export, "--hp", "env.robot=nao"], "applies the robot's delay itself"),
        ([table_export, "--hp", "env.mass_scale=[1.2,0.8]"], "reversed"),
    ):
        proc = run_cli("-m", "benchmarks.robot_loop", *argv, "--seconds", "1")
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: "), proc.stderr
        assert message in proc.stderr


def test_the_controller_process_needs_neither_the_sim_nor_torch(table_export):
    """The controller side answers reset and one observation, importing no training stack."""
    script = (
        "import io, json, sys\n"
        "from benchmarks.robot_loop import serve\n"
        "out = io.StringIO()\n"
        "lines = [json.dumps({'reset': True}), json.dumps({'k': 0, 'obs': [0.1, -0.2, 0, 0]}),"
        " json.dumps({'bye': True})]\n"
        f"serve({table_export!r}, io.StringIO('\\n'.join(lines) + '\\n'), out)\n"
        "loaded = [m for m in ('torch', 'gymnasium', 'envs', 'pymunk') if m in sys.modules]\n"
        "print(json.dumps({'replies': out.getvalue().splitlines(), 'loaded': loaded}))\n"
    )
    proc = run_cli("-c", script)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["loaded"] == []
    expected = controller.load(table_export).act([0.1, -0.2, 0, 0])
    assert [json.loads(r) for r in result["replies"]] == [
        {"ready": True},
        {"k": 0, "action": expected},
    ]
