"""The swing's reference controllers and its Gymnasium surface (spaces, rewards, starts, the
episode's end, arguments, rendering, a short learning run), against values worked out here;
the physics checks are tests/test_swing.py."""

from __future__ import annotations

import math
import warnings

import gymnasium
import numpy as np
import pymunk
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from envs import swing
from envs.swing import (
    ReferenceController,
    SwingEnv,
    SwingWorld,
    evaluate_swing_policy,
    reference_amplitude,
    rollout,
)

G = 9.81


# --- the reference controllers ------------------------------------------------------------


def settled(mode: str, **env_kwargs) -> tuple[float, float]:
    """Reference amplitude over the last 10 s of a 600 s (the evaluator's episode) and of a
    500 s episode."""
    controller = ReferenceController(mode)
    at_600 = rollout(controller, mode, episode_seconds=600.0, **env_kwargs)["amplitude_deg"]
    at_500 = rollout(controller, mode, episode_seconds=500.0, **env_kwargs)["amplitude_deg"]
    return at_600, at_500


def test_parametric_reference_settles_after_a_push_and_stays_at_rest_without_one():
    at_600, at_500 = settled("parametric")  # the default 30 deg push
    assert at_600 > 30.0
    assert at_600 == pytest.approx(at_500, rel=0.05)
    still = rollout(ReferenceController("parametric"), "parametric", initial_push_deg=0.0)
    assert still["max_amplitude_deg"] < 0.5


def test_rotational_reference_starts_from_rest_and_settles_in_the_study_robots_range():
    # Seed 002: seated pumping starts by itself; the robot reached 10-14 deg.
    at_600, at_500 = settled("rotational")  # from rest
    assert 10.0 <= at_600 <= 14.0
    assert at_600 == pytest.approx(at_500, rel=0.05)
    assert at_600 < settled("parametric")[0]


def test_rotational_pumping_cannot_outpump_dry_bushings():
    # The limiting element of dry plain bushings (SWING.md): with NAO's masses and a 33-deg
    # lean, seated pumping gains about 0.1 deg per half swing, less than the 0.32 deg their dry
    # friction takes.
    controller = ReferenceController("rotational")
    env = SwingEnv(mode="rotational", damping=False)
    obs, _ = env.reset(seed=0)
    for _ in range(1200):  # 60 s from rest
        obs, *_ = env.step(controller(obs))
    swings = [a for t, a in env.world.half_swings() if t > 20.0]
    assert math.degrees(swings[-1]) > 2.0  # it starts itself
    gain = (swings[-1] - swings[0]) / (len(swings) - 1)
    rest = SwingWorld(damping=False)
    first_moment = sum((b.position * b.mass for b in rest.bodies.values()), pymunk.Vec2d(0, 0))
    plain = swing.PLAIN_BUSHING_DAMPING["pivot_friction"]
    friction_loss = 2 * plain / (G * first_moment.length)
    assert 0.0 < gain < friction_loss / 2
    damped = rollout(controller, "rotational", damping="plain", episode_seconds=120.0)
    assert damped["amplitude_deg"] < 1.0  # so, on dry bushings, it cannot


def test_combined_reference_outpumps_parametric_alone():
    assert settled("combined")[0] > settled("parametric")[0]


def test_reference_policy_scores_a_ratio_of_one():
    result = evaluate_swing_policy(ReferenceController("parametric"), "parametric")
    assert set(result) >= {"amplitude_deg", "reference_amplitude_deg", "amplitude_ratio"}
    assert "mean_reward" in result
    assert result["amplitude_ratio"] == pytest.approx(1.0)
    reference = reference_amplitude("parametric")
    assert reference["reference_amplitude_deg"] == result["reference_amplitude_deg"]
    assert reference["lift_lead_s"] == pytest.approx(swing.LIFT_STROKE / swing.LIFT_SPEED / 2)


def test_a_tabular_policy_is_scored_on_its_own_observation():
    # Standing pumping as a table of the 8 phase bins (either posture): raised through the
    # bottom (bins 7, 0 around the forward pass at phase 0, 3, 4 around the backward one at
    # 180 deg), crouched at the ends (bins 1, 2 around 90 deg, 5, 6 around 270 deg).
    raised = (1, 0, 0, 1, 1, 0, 0, 1)
    result = evaluate_swing_policy(
        lambda s: raised[s // 2], "parametric", observation="phase", phase_bins=8
    )
    assert 0.9 <= result["amplitude_ratio"] <= 1.2
    # The study's four states cannot: they switch only at the bottom and the ends themselves.
    four = evaluate_swing_policy((0, 1, 1, 0).__getitem__, "parametric", observation="discrete")
    assert four["amplitude_ratio"] < 0.1


# --- the Gymnasium surface -----------------------------------------------------------------


@pytest.mark.parametrize("mode", swing.MODES)
@pytest.mark.parametrize("observation", ["box", "discrete"])
def test_env_checkers_pass(mode, observation):
    env = SwingEnv(mode=mode, observation=observation)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no spec, cannot test other render modes"
        gymnasium_check_env(env)
    sb3_check_env(env, warn=True)


def test_spaces_and_info():
    env = SwingEnv(mode="combined")
    assert env.action_space == gymnasium.spaces.Discrete(4)
    assert env.observation_space.shape == (5,)
    obs, info = env.reset(seed=0)
    assert set(info) >= {"angle_deg", "amplitude_deg", "energy"}
    assert obs[0] == pytest.approx(math.radians(30.0), abs=math.radians(0.05))
    assert SwingEnv(mode="parametric").observation_space.shape == (3,)
    assert SwingEnv(mode="rotational", observation="discrete").observation_space.n == 4
    assert SwingEnv(observation="discrete", grid=(6, 5)).observation_space.n == 30


def test_reward_is_the_change_of_energy():
    env = SwingEnv(mode="parametric")
    _, info = env.reset(seed=1)
    energy, total = info["energy"], 0.0
    for t in range(100):
        _, reward, _, _, info = env.step(t % 2)
        total += reward
    assert total == pytest.approx(info["energy"] - energy, abs=1e-9)


def test_oscillation_reward_is_the_pendulums_energy_above_rest():
    # Released at rest from 20 deg, undamped and unactuated: M g d (1 - cos 20 deg), conserved.
    env = SwingEnv(
        initial_push_deg=20.0, initial_noise_deg=0.0, damping=False, reward="oscillation"
    )
    env.reset(seed=0)
    world = env.world
    first_moment = sum((b.position * b.mass for b in world.bodies.values()), pymunk.Vec2d(0, 0))
    weight_arm = G * first_moment.length  # M g d
    assert env._rewarded == pytest.approx(weight_arm * (1 - math.cos(math.radians(20))), rel=1e-9)
    total = sum(env.step(0)[1] for _ in range(600))  # 30 s
    assert abs(total) < 0.005 * weight_arm * (1 - math.cos(math.radians(20)))


def test_oscillation_reward_leaves_out_the_postures_own_energy():
    # The robot kicks out and leans back on a swing at rest: the total energy rises by the
    # centre of mass's lift, M g (d_seated - d_extended); the oscillation it starts is small.
    lift = swing.resting_energy(swing.LEAN_RANGE, swing.KNEE_RANGE) - swing.resting_energy()
    assert 0.2 < lift < 0.4  # J
    returns = {}
    for reward in ("energy", "oscillation"):
        env = SwingEnv(initial_noise_deg=0.0, damping=False, reward=reward)
        env.reset(seed=0)
        returns[reward] = sum(env.step(1)[1] for _ in range(40))  # 2 s: the moves are done
    assert returns["energy"] == pytest.approx(lift, rel=0.05)
    assert abs(returns["oscillation"]) < 0.1 * lift


def test_hold_until_change_steps_once_per_state_visit():
    env = SwingEnv(observation="discrete", initial_push_deg=10.0, hold_until_change=True)
    state, info = env.reset(seed=0)
    times, states = [info["time"]], [state]
    for _ in range(8):
        state, _, _, _, info = env.step(0)
        times.append(info["time"])
        states.append(state)
    assert all(a != b for a, b in zip(states, states[1:], strict=False))  # a new state each step
    quarter = math.pi / 2 / swing.small_oscillation_omega()
    # A quarter swing per step after the first (released at the end of a quarter).
    assert np.diff(times[1:]) == pytest.approx(quarter, abs=0.06)
    with pytest.raises(ValueError):
        SwingEnv(hold_until_change=True)  # needs the discrete observation


def test_random_start_spreads_the_starting_angle_and_evaluation_ignores_it():
    env = SwingEnv(random_start=True)
    angles = [env.reset(seed=k)[1]["angle_deg"] for k in range(200)]
    assert max(np.abs(angles)) <= swing.RANDOM_START_DEG
    assert min(angles) < -15 and max(angles) > 15  # uniform over +-20 deg, not near 0
    assert env.reset(seed=3)[1]["angle_deg"] == env.reset(seed=3)[1]["angle_deg"]

    # Judged from the default start: the same metrics whether training used exploring starts.
    def policy(obs):
        return 0

    plain = evaluate_swing_policy(policy, "rotational", episode_seconds=5.0)
    explored = evaluate_swing_policy(policy, "rotational", episode_seconds=5.0, random_start=True)
    assert plain == explored


def test_named_damping():
    assert SwingWorld(damping="low").damping["pivot_friction"] == pytest.approx(
        swing.LOW_FRICTION_DAMPING["pivot_friction"]
    )
    assert SwingWorld(damping="default").damping == swing.DEFAULT_DAMPING
    with pytest.raises(ValueError, match="damping=sticky: must be true, false, one of default"):
        SwingEnv(damping="sticky")


def test_discrete_states_follow_the_study():
    assert [swing.discrete_state(a, w) for a, w in ((1, 1), (1, -1), (-1, -1), (-1, 1))] == [
        0,
        1,
        2,
        3,
    ]
    env = SwingEnv(mode="rotational", observation="discrete", initial_push_deg=10.0)
    env.reset(seed=0)
    seen = []
    for _ in range(60):
        state, *_ = env.step(0)
        if not seen or seen[-1] != state:
            seen.append(state)
    # Released in front at rest, the swing passes (+,-), (-,-), (-,+), (+,+) in turn.
    assert seen[:4] == [1, 2, 3, 0]


def test_episode_length_and_going_over_the_top():
    env = SwingEnv(decision_dt=0.1, episode_seconds=2.0)
    env.reset(seed=0)
    outcomes = [env.step(0)[2:4] for _ in range(20)]
    assert outcomes[-1] == (False, True) and all(o == (False, False) for o in outcomes[:-1])
    env = SwingEnv(initial_push_deg=91.0, damping=False)
    env.reset(seed=0)
    _, _, terminated, truncated, info = env.step(0)
    assert terminated and not truncated and info["over_the_top"]


def test_bad_arguments_are_refused():
    for kwargs in (
        {"mode": "standing"},
        {"observation": "pixels"},
        {"decision_dt": 0.0123},
        {"render_mode": "human"},
        {"damping": {"viscosity": 1.0}},
        {"reward": "amplitude"},
    ):
        with pytest.raises(ValueError):
            SwingEnv(**kwargs)


def test_rgb_array_render():
    env = SwingEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    assert (frame != 255).any()
    assert SwingEnv().render() is None


def test_bqsa_learns_seated_pumping_within_100_episodes(tmp_path):
    """Issue 19: `train.py --algo bqsa --env swing:rotational` with its default preset (the phase
    observation, the pendulum reward) under the default bearings reaches 90% of the reference's
    settled amplitude within 100 episodes, seed 0 (benchmarks/results/swing_learning.md has 5)."""
    import json

    from agents.cli import train

    run_dir = tmp_path / "bqsa"
    args = ["--algo", "bqsa", "--env", "swing:rotational", "--episodes", "100", "--seed", "0"]
    args += ["--eval-every", "10000000", "--run-dir", str(run_dir)]
    assert train.main(args) == 0
    result = json.loads((run_dir / "eval.json").read_text())
    assert result["reference_amplitude_deg"] >= 10.0
    assert result["amplitude_ratio"] >= 0.9
