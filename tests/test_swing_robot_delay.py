"""A delay drawn per episode (domain randomization of ``action_delay_s``) and a delay told to
the exported controller at deployment (issue 35): checked against the fixed-delay world, the
hand computation omega * delay and ceil(delay / 0.05)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import envs
import swingmaze_controller as controller
from envs.swing import SwingEnv, judged_kwargs, small_oscillation_omega
from safeio.errors import InputError

EXPORTS = Path(__file__).resolve().parent.parent / "benchmarks" / "results" / "robot_policies"


def _states(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return out


def test_a_delay_range_draws_each_episodes_delay_and_tells_the_predicted_state():
    """Each episode's delay lies in the range, differs between seeds, and the episode is the
    fixed-delay world at that delay bit for bit (no noise: the draw comes after the start's);
    the predicted state is shifted by omega * d and a held command lands ceil(d / 0.05) late."""
    options = {"observation": "phase", "in_flight": "predicted", "episode_seconds": 5}
    env = SwingEnv(action_delay_s=[0.1, 0.3], **options)
    actions = [int(a) for a in np.random.default_rng(1).integers(0, 2, 60)]
    omega = small_oscillation_omega()
    drawn = []
    for seed in range(4):
        got = _states(env, actions, seed)
        d = env._commands.delay_s
        assert 0.1 <= d <= 0.3
        assert env._in_flight.shift == omega * d
        assert env._in_flight.landing == max(1, math.ceil(d / 0.05 - 1e-9))
        fixed = SwingEnv(action_delay_s=d, **options)
        assert got == _states(fixed, actions, seed)
        drawn.append(d)
    assert len(set(drawn)) == 4
    # the export and the judge take the range's middle; a fixed delay draws nothing
    assert env._in_flight.delay_s == pytest.approx(0.2)
    assert env._in_flight.nominal_shift == pytest.approx(omega * 0.2)
    assert judged_kwargs({"action_delay_s": [0.1, 0.3]})["action_delay_s"] == pytest.approx(0.2)
    assert SwingEnv(action_delay_s=0.2).robot.draw_delay(np.random.default_rng(0)) is None


@pytest.mark.parametrize(
    "value, message",
    [([0.3, 0.1], "reversed"), ([0.1, 1.5], "must be in [0, 1]"), ([-0.1, 0.2], "negative"),
     ([0.1, 0.2, 0.3], "[low, high]")],
)  # fmt: skip
def test_a_bad_delay_range_is_refused_by_name(value, message):
    with pytest.raises(InputError) as info:
        envs.make("swing:rotational", action_delay_s=value)
    assert message in str(info.value) and "action_delay_s" in str(info.value)


def test_the_controller_told_the_robots_delay_computes_that_delays_state():
    """The nao-trained table (trained for 0.2 s), told 0.3 s at load: shift omega * 0.3, the
    trained hold (4 decisions), and from raw observations the state of the world at 0.3 s."""
    path = EXPORTS / "bqsa-rotational-nao-s0"
    trained = controller.load(path)
    assert trained.memory.shift == pytest.approx(small_oscillation_omega() * 0.2)
    policy = controller.load(path, delay_s=0.3)
    omega = json.loads((path / "policy.json").read_text())["observation"]["discretization"]
    assert policy.memory.shift == omega["omega"] * 0.3 and policy.memory.landing == 4
    world = {"mode": "rotational", "action_delay_s": 0.3, "episode_seconds": 20}
    raw_env = SwingEnv(observation="box", initial_push_deg=8.0, **world)
    own_env = SwingEnv(observation="phase", in_flight="predicted", initial_push_deg=8.0,
                       phase_bins=omega["bins"], **world)  # fmt: skip
    raw, _ = raw_env.reset(seed=2)
    own, _ = own_env.reset(seed=2)
    policy.reset()
    rng = np.random.default_rng(0)
    for _ in range(120):
        assert policy.memory.table_state(policy, np.asarray(raw)) == own
        action = int(rng.integers(2))
        policy.memory.remember(action)
        raw, *_ = raw_env.step(action)
        own, *_ = own_env.step(action)
    assert controller.load(path, delay_s=0.0).memory.shift == 0.0


@pytest.mark.parametrize(
    "name, delay, message",
    [("bqsa-rotational-ideal-s0", 0.2, "keeps no commands in flight"),
     ("bqsa-rotational-nao-s0", -0.1, "must be in [0, 1]"),
     ("bqsa-rotational-nao-s0", True, "must be a number"),
     ("es-parametric-nao-history-s0", 0.3, "keeps 4 commands")],
)  # fmt: skip
def test_a_delay_the_policy_cannot_be_told_is_refused(name, delay, message):
    with pytest.raises(controller.ControllerError, match=message.replace("[", r"\[")):
        controller.load(EXPORTS / name, delay_s=delay)


def test_the_self_start_pumps_at_the_fundamental_frequency_then_hands_over():
    """Seed 002's self-start: half a period of the model's small oscillation is
    pi / omega0 / 0.05 s = 24.97 -> 25 decisions extended, 25 seated, ...; the world's reset runs
    them through the delayed commands exactly as a robot sending them would."""
    from envs.swing.robot import self_start_actions

    omega = small_oscillation_omega()
    assert round(math.pi / omega / 0.05) == 25
    assert self_start_actions(2.5, 0.05, omega) == [1] * 25 + [0] * 25
    assert self_start_actions(3.0, 0.05, omega) == [1] * 25 + [0] * 25 + [1] * 10
    world = {"action_delay_s": 0.2, "observation": "phase", "in_flight": "predicted"}
    started = SwingEnv(self_start_s=2.5, **world)
    obs, _ = started.reset(seed=1)
    plain = SwingEnv(**world)
    want = _states(plain, [1] * 25 + [0] * 25, 1)[-1]
    assert obs == want and started._steps == 50 and started.world.time == plain.world.time
    assert started.world.read_state() == plain.world.read_state()
    later = [int(a) for a in np.random.default_rng(0).integers(0, 2, 30)]
    assert _states(started, later, 1)[1:] == _states(plain, [1] * 25 + [0] * 25 + later, 1)[51:]
    # exploring starts are already swinging: no self-start
    explore = SwingEnv(self_start_s=2.5, random_start=True)
    explore.reset(seed=0)
    assert explore._steps == 0
    # nor does a pushed start (standing: 30 deg), nor one that is not at rest
    for pushed in (SwingEnv(mode="parametric", self_start_s=2.5),
                   SwingEnv(self_start_s=2.5, initial_push_deg=0.9, initial_noise_deg=0.2)):
        pushed.reset(seed=0)
        assert pushed._steps == 0  # fmt: skip


def test_from_rest_the_self_start_builds_a_swing_above_the_sensor_noise():
    """Open loop at the fundamental frequency, every period adds to the swing (a resonant
    drive from rest: the peak-to-peak angles grow period by period), where a still robot keeps
    the 0.05 deg start; 10 s take it past the nao profile's 0.5 deg of angle noise."""
    nominal = {"robot": "nao", "mass_scale": 1.0, "rod_length_scale": 1.0,
               "geometry_scale": 1.0, "damping_scale": 1.0}  # fmt: skip
    env = SwingEnv(self_start_s=10.0, **nominal)
    env.reset(seed=0)
    angles = [a for _, a in env.world.extremes]
    swings = [abs(b - a) for a, b in zip(angles, angles[1:], strict=False)]
    every_other = zip(swings[::2], swings[2::2], strict=False)
    assert len(swings) >= 6 and all(b > a for a, b in every_other)
    assert env.amplitude_deg() > 0.5
    still = SwingEnv(**nominal)
    still.reset(seed=0)
    for _ in range(200):
        still.step(0)
    assert still.amplitude_deg() < 0.1


def test_the_controller_replays_the_self_start_before_the_policy_decides(tmp_path):
    from agents.export.export import self_start_description

    env = SwingEnv(self_start_s=5.0)
    start = self_start_description(env, 5.0)
    assert start == {"kind": "resonant", "seconds": 5.0, "decisions": 100, "half_period": 25}
    meta = json.loads((EXPORTS / "bqsa-rotational-nao-s0" / "policy.json").read_text())
    assert meta["observation"]["start"] == start  # the shipped export: --preset nao's 5 s
    import jsonschema

    jsonschema.validate(meta, json.loads(controller.SCHEMA_FILE.read_text()))
    (tmp_path / "policy.json").write_text(json.dumps(meta))
    del meta["observation"]["start"]
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "policy.json").write_text(json.dumps(meta))
    policy, plain = controller.load(tmp_path), controller.load(tmp_path / "plain")
    obs = np.array([0.01, 0.0, 0.0, 0.0])
    for _ in range(2):  # and again after reset()
        policy.reset()
        assert [policy.act(obs) for _ in range(100)] == [1] * 25 + [0] * 25 + [1] * 25 + [0] * 25
        assert policy.memory.last == 0
        plain.reset()
        plain.memory.remember(0)
        assert [policy.act(o) for o in (obs, -obs, 2 * obs)] == [plain.act(o) for o in
                                                                  (obs, -obs, 2 * obs)]
    meta["observation"]["start"] = {**start, "half_period": 0}
    (tmp_path / "policy.json").write_text(json.dumps(meta))
    with pytest.raises(controller.ControllerError, match="start.half_period"):
        controller.load(tmp_path)


def test_the_benchmarks_drawn_bodies_are_seeded_and_within_their_ranges(capsys):
    from benchmarks import robot_delay

    bodies = robot_delay.drawn_bodies(12)
    assert bodies == robot_delay.drawn_bodies(12) and len({tuple(b.values()) for b in bodies}) == 12
    for body in bodies:
        for name, (low, high) in robot_delay.BODY_RANGES.items():
            assert low <= body[name] <= high
    assert robot_delay.main(["--bodies", "-1"]) == 2
    assert capsys.readouterr().err.startswith("error: --bodies -1")


def test_robot_told_refuses_a_bad_spec_with_one_line_and_exit_2(capsys):
    from benchmarks import robot_told

    assert robot_told.main(["sideways:" + str(EXPORTS / "bqsa-rotational-nao-s0")]) == 2
    assert robot_told.main([]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and all(line.startswith("error: ") for line in err)


def test_robot_told_refuses_a_bad_body_count(capsys):
    from benchmarks import robot_told

    assert robot_told.main(["--bodies", "0", "rotational:" + str(EXPORTS)]) == 2
    assert capsys.readouterr().err.startswith("error: --bodies N")


def test_hold_false_decides_at_every_call_and_bad_holds_are_refused():
    """As trained, the nao table holds a changed command for its landing and then while the
    state stays (memory.py); with hold=False every act() after the self-start is the table's
    greedy action in that observation's state. A policy trained without the hold cannot be
    told hold=True."""
    path = EXPORTS / "bqsa-rotational-nao-s0"
    rng = np.random.default_rng(0)
    observations = [np.array([rng.uniform(-0.3, 0.3), rng.uniform(-1.0, 1.0), 0.0, 0.0])
                    for _ in range(300)]  # fmt: skip
    start = json.loads((path / "policy.json").read_text())["observation"]["start"]["decisions"]
    kept = {}
    for hold in (None, False):
        policy = controller.load(path, delay_s=0.2, hold=hold)
        policy.reset()
        pairs = []
        for i, obs in enumerate(observations):
            greedy = int(policy._act(np.int64(policy.memory.table_state(policy, obs))))
            action = policy.act(obs)
            if i >= start:
                pairs.append(action == greedy)
        kept[hold] = pairs
    assert all(kept[False]) and len(kept[False]) == 300 - start
    assert not all(kept[None])  # the trained hold kept some command past its state
    with pytest.raises(controller.ControllerError, match="trained without the hold"):
        controller.load(EXPORTS / "bqsa-rotational-ideal-s0", hold=True)
    assert controller.load(EXPORTS / "bqsa-rotational-ideal-s0", hold=False).memory is None
    with pytest.raises(controller.ControllerError, match="hold must be true or false"):
        controller.load(path, hold="no")
