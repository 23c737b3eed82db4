"""The swing's robot model (issue 35, envs/swing/robot.py): commands applied late, sensor
noise, a body unlike the model, the profiles and their checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

import envs
from envs.swing import SwingEnv, small_oscillation_omega
from envs.swing.geometry import BodyScales
from envs.swing.robot import NAO_PROFILE, robot_settings
from safeio.errors import InputError
from tests.conftest import run_here


def _episode(env, actions, seed=0):
    obs, _ = env.reset(seed=seed)
    out = [np.asarray(obs).copy()]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(np.asarray(obs).copy())
    return out


def test_options_left_at_their_defaults_are_the_ideal_world():
    env = SwingEnv(robot="ideal", action_delay_s=0.0, mass_scale=1.0, damping_scale=[1.0, 1.0])
    assert env.robot is None  # today's code path: no queue, no draw, no noise
    # and with the model's scales passed explicitly to a world, every body is the model's
    from envs.swing.geometry import BODY_INERTIA, body_inertia

    assert body_inertia(BodyScales(1.0, 1.0, 1.0)) == BODY_INERTIA


@pytest.mark.parametrize("k", [1, 4, 6])
def test_a_delayed_command_takes_effect_exactly_k_decisions_later(k):
    """A delay of k decisions is the ideal world driven by the same commands k decisions later
    (the first k decisions hold the starting posture, action 0), bit for bit."""
    rng = np.random.default_rng(k)
    actions = [int(a) for a in rng.integers(0, 2, 80)]
    delayed = SwingEnv(action_delay_s=k * 0.05, episode_seconds=10)
    ideal = SwingEnv(episode_seconds=10)
    got = _episode(delayed, actions)
    want = _episode(ideal, [0] * k + actions[:-k])
    assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
    # and during decision j the world's targets are those of the command sent at j - k
    delayed.reset(seed=0)
    lean = delayed._action_targets[1][0]
    for j, a in enumerate(actions[:20]):
        delayed.step(a)
        applied = actions[j - k] if j >= k else 0
        assert delayed.world.targets["lean"] == (lean if applied else 0.0)
        assert len(delayed._commands.pending()) == min(j + 1, k)


def test_a_delay_between_decisions_lands_at_its_physics_step():
    env = SwingEnv(action_delay_s=0.12)  # 24 physics steps: within the third decision
    env.reset(seed=0)
    env.step(1)
    env.step(1)
    assert env.world.targets["lean"] == 0.0 and env.world.steps == 20
    env.step(1)  # steps 21-30: the first command lands at step 24
    assert env.world.targets["lean"] > 0.0


def test_jittered_commands_keep_their_order_and_spread_as_asked():
    env = SwingEnv(action_delay_s=0.2, delay_jitter_s=0.03)
    env.reset(seed=5)
    queue = env._commands
    dues, last = [], 0
    for n in range(400):
        queue.send((0.0, 0.0, 0.0), n * 10)
        due = queue._queue[-1][0] if queue._queue else n * 10
        dues.append(due - n * 10)
        assert due >= last
        last = due
    # Uniform +-0.03 s around 0.2 s: 34 to 46 physics steps once no earlier one holds it back.
    free = dues[:1] + [d for d, prev in zip(dues[1:], dues, strict=False) if d >= prev - 10]
    assert 34 <= min(free) and max(dues) <= 46
    assert len(set(dues)) > 5


def test_the_sensor_noise_is_seeded_and_has_the_asked_spread():
    kwargs = dict(angle_noise_deg=0.5, rate_noise_deg_s=2.0, episode_seconds=30)
    a = _episode(SwingEnv(**kwargs), [0] * 300, seed=1)
    b = _episode(SwingEnv(**kwargs), [0] * 300, seed=1)
    c = _episode(SwingEnv(**kwargs), [0] * 300, seed=2)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))
    # The true swing (a seated robot, from rest plus 0.05 deg) stays within 0.05 deg of zero, so
    # what is observed is the noise: standard deviations 0.5 deg and 2 deg/s.
    obs = np.array(a[1:])
    assert np.degrees(obs[:, 0].std()) == pytest.approx(0.5, rel=0.15)
    assert np.degrees(obs[:, 1].std()) == pytest.approx(2.0, rel=0.15)


def _period(scales: dict, seconds: float = 20.0) -> float:
    env = SwingEnv(damping=False, initial_push_deg=1.0, initial_noise_deg=0.0, **scales)
    env.reset(seed=0)
    for _ in range(round(seconds / env.decision_dt)):
        env.step(0)
    ex = env.world.extremes
    return 2 * (ex[-1][0] - ex[1][0]) / (len(ex) - 2)


def test_a_fixed_scale_moves_the_small_oscillation_period_as_computed_by_hand():
    """Every length times s (rod and geometry): the pendulum's distance d to the centre of mass
    grows by s and its moment of inertia by s^2, so w = sqrt(m g d / I) falls by sqrt(s) and the
    period grows by sqrt(1.21) = 1.1."""
    omega0 = small_oscillation_omega()
    scaled = BodyScales(1.0, 1.21, 1.21)
    assert small_oscillation_omega(scales=scaled) == pytest.approx(omega0 / 1.1, rel=1e-12)
    nominal = _period({})
    longer = _period({"rod_length_scale": 1.21, "geometry_scale": 1.21})
    assert nominal == pytest.approx(2 * math.pi / omega0, rel=5e-3)
    assert longer / nominal == pytest.approx(1.1, rel=5e-3)


@pytest.mark.parametrize("mode", ["rotational", "parametric"])
@pytest.mark.parametrize("mass", [0.8, 1.2, 2.0, 5.0])
@pytest.mark.parametrize(("geometry", "rod"), [(0.8, 1.2), (1.2, 0.8)])
def test_a_body_unlike_the_model_keeps_its_energy_without_damping(mode, mass, geometry, rod):
    """Energy is conserved with the friction off and the robot still (the independent truth):
    60 s of a swing released from 10 deg end within 0.001 J of where they began, for bodies
    +-20 % and far heavier (the solver's iterations grow above mass x1.1; with the default 10,
    mass x1.2, geometry 0.8 and rod 1.2 lost 9 J, x5 gained thousands)."""
    env = SwingEnv(mode, mass_scale=mass, geometry_scale=geometry, rod_length_scale=rod,
                   damping=False, initial_push_deg=10.0, initial_noise_deg=0.0)  # fmt: skip
    env.reset(seed=0)
    start = env.energy()
    for _ in range(1200):
        env.step(0)
    assert abs(env.energy() - start) < 1e-3


def test_the_damping_scale_scales_every_coefficient_and_ranges_are_drawn_per_episode():
    base = SwingEnv()
    base.reset(seed=0)
    env = SwingEnv(damping_scale=1.5, mass_scale=[0.8, 1.2])
    env.reset(seed=0)
    for key, value in base.world.damping.items():
        assert env.world.damping[key] == pytest.approx(1.5 * value)
    first = env.world.scales.mass
    env.reset(seed=1)
    assert 0.8 <= first <= 1.2 and 0.8 <= env.world.scales.mass <= 1.2
    assert env.world.scales.mass != first
    env.reset(seed=0)
    assert env.world.scales.mass == first
    robot_mass = sum(env.world.bodies[n].mass for n in ("torso", "thigh", "shank"))
    nominal = sum(base.world.bodies[n].mass for n in ("torso", "thigh", "shank"))
    assert robot_mass == pytest.approx(first * nominal)


def test_the_nao_profile_and_explicit_options_over_it():
    settings = robot_settings({"robot": "nao", "action_delay_s": 0.3, "mass_scale": 1.0})
    assert settings.action_delay_s == 0.3 and settings.mass_scale == 1.0
    assert settings.delay_jitter_s == NAO_PROFILE["delay_jitter_s"]
    assert settings.geometry_scale == tuple(NAO_PROFILE["geometry_scale"])
    env = envs.make("swing:rotational", robot="nao")
    assert env.unwrapped.robot.action_delay_s == NAO_PROFILE["action_delay_s"]


@pytest.mark.parametrize(
    "options, message",
    [
        ({"robot": "nau"}, "did you mean 'nao'?"),
        ({"action_delay_s": -0.05}, "cannot be negative"),
        ({"action_delay_s": 1.5}, "must be in [0, 1]"),
        ({"mass_scale": [1.2, 0.8]}, "reversed"),
        ({"delay_jitter": "gauss"}, "uniform, normal"),
        ({"delay_jitter_s": -1}, "must be in"),
        ({"rod_length_scale": 0}, "must be positive"),
        ({"geometry_scale": "big"}, "must be a number"),
    ],
)
def test_bad_robot_options_are_refused_by_name(options, message):
    with pytest.raises(InputError) as info:
        envs.make("swing:rotational", **options)
    assert message in str(info.value) and str(next(iter(options))) in str(info.value)


def test_train_refuses_an_unknown_profile_with_one_line_and_exit_2(capsys, tmp_path):
    from agents.cli import train

    run = tmp_path / "run"
    out = run_here(
        train.main, capsys, "--algo", "bqsa", "--env", "swing:rotational", "--episodes", "1",
        "--run-dir", str(run), "--hp", "env.robot=NAO",
    )
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "error: --hp env.robot='NAO': unknown robot profile (known: ideal, nao); "
        "did you mean 'nao'?"
    ]
    assert not run.exists()


def test_the_delay_aware_reference_pumps_through_a_delay_that_stops_the_plain_one():
    """Commands 300 ms late: the plain rotational reference is stuck below 1 deg, the
    delay-aware one (acting 300 ms early, starting open loop) settles within 2 % of what the
    plain one reaches with no delay."""
    from envs.swing import ReferenceController, delay_aware_policy, reference_amplitude, rollout

    ideal = rollout(ReferenceController("rotational"), "rotational", episode_seconds=600)
    plain = rollout(
        ReferenceController("rotational"), "rotational", episode_seconds=600, action_delay_s=0.3
    )
    aware = rollout(
        delay_aware_policy("rotational", 0.3), "rotational", episode_seconds=600,
        action_delay_s=0.3,
    )
    assert plain["amplitude_deg"] < 1.0
    assert aware["amplitude_deg"] == pytest.approx(ideal["amplitude_deg"], rel=0.02)
    # the evaluator's reference in a delayed world is the delay-aware one
    ref = reference_amplitude("rotational", action_delay_s=0.3)
    assert ref["reference_amplitude_deg"] == aware["amplitude_deg"] and ref["delay_s"] == 0.3


def test_the_in_flight_states_hold_the_commands_not_yet_applied():
    """history: the last k = ceil(0.12 / 0.05) = 3 commands, oldest first; predicted: the
    phase 0.2 s on (omega0 * 0.2 rad) about the centre of the posture last asked for, and that
    posture."""
    from swingmaze_controller.swing import phase_state

    actions = [1, 1, 0, 1, 0, 0, 1]
    box = SwingEnv(action_delay_s=0.12, in_flight="history")
    assert box.observation_space.shape == (7,)
    box.reset(seed=0)
    table = SwingEnv(action_delay_s=0.12, in_flight="history", observation="phase")
    assert table.observation_space.n == 16 * 8
    table.reset(seed=0)
    plain = SwingEnv(action_delay_s=0.12, observation="phase")
    plain.reset(seed=0)
    sent = [0, 0, 0]
    for a in actions:
        sent = sent[1:] + [a]
        obs, *_ = box.step(a)
        assert obs[4:].tolist() == sent
        state, *_ = table.step(a)
        base, *_ = plain.step(a)
        assert state == base * 8 + sent[0] + 2 * sent[1] + 4 * sent[2]
    predicted = SwingEnv(action_delay_s=0.2, in_flight="predicted", observation="phase")
    predicted.reset(seed=0)
    omega = small_oscillation_omega()
    for a in [1] * 30 + [0] * 7:
        state, *_ = predicted.step(a)
        world = predicted.world
        offset = world.angle - predicted.phase_centres[a]  # about the posture asked for
        want = phase_state(offset, world.angular_velocity, omega, 8, omega * 0.2)
        assert state == want * 2 + a
    with pytest.raises(InputError, match="phase only"):
        SwingEnv(in_flight="predicted")


def test_a_held_step_that_changes_the_command_lasts_past_its_landing():
    """hold_until_change with commands 0.2 s late: a step that sends a new command holds it
    until it lands (4 decisions), then until the state differs from the one at its landing."""
    env = SwingEnv(
        action_delay_s=0.2, in_flight="predicted", observation="phase", hold_until_change=True,
        initial_push_deg=10.0,
    )
    env.reset(seed=0)
    for a in [1, 0, 1, 1, 0]:
        before, last = env._steps, env._in_flight.last
        env.step(a)
        held = env._steps - before
        assert held >= (5 if a != last else 1)
        assert env.world.targets["lean"] == (env._action_targets[a][0])  # it has landed


def test_the_judge_takes_the_middle_of_a_model_error_range():
    """Ranges are domain randomization, for training: [0.9, 1.1] is judged at 1.0, [0.7, 0.9] at
    0.8; the delay and the noise stay."""
    from envs.swing import judged_kwargs

    judged = judged_kwargs({"robot": "nao", "mass_scale": [0.7, 0.9], "random_start": True})
    assert judged["mass_scale"] == pytest.approx(0.8)
    assert judged["geometry_scale"] == pytest.approx(1.0)
    assert judged["rod_length_scale"] == pytest.approx(1.0)
    assert "action_delay_s" not in judged and judged["robot"] == "nao"
    assert "random_start" not in judged
    assert "mass_scale" not in judged_kwargs({"action_delay_s": 0.2})
