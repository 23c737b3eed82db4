"""The swing's learning aids (issue 19): the phase observation against the study's four states
and a free swing's period, and the pendulum reward against a rigid pendulum's energy and the
physics of standing pumping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils import seeding

import envs.swing as swing
from envs.swing import SwingEnv
from envs.swing.control import PARAMETRIC_LEAD_S, ReferenceController


def test_four_phase_bins_are_the_studys_states_about_the_postures_centre():
    rng = np.random.default_rng(0)
    omega = swing.small_oscillation_omega()
    for offset, rate in rng.uniform(-1.0, 1.0, size=(200, 2)):
        assert swing.phase_state(offset, rate, omega, 4) == swing.discrete_state(offset, rate)


def test_a_free_swing_passes_the_phase_bins_in_order_each_for_an_equal_share_of_a_period():
    env = SwingEnv(observation="phase", phase_bins=8, damping=False, initial_push_deg=5.0,
                   initial_noise_deg=0.0, episode_seconds=20.0)  # fmt: skip
    obs, _ = env.reset(seed=0)
    seen, times = [obs], [0.0]
    while True:
        obs, _, terminated, truncated, info = env.step(0)  # seated throughout: posture 0
        if obs != seen[-1]:
            seen.append(obs)
            times.append(info["time"])
        if terminated or truncated:
            break
    bins = [s // 2 for s in seen]
    assert all(s % 2 == 0 for s in seen)
    assert all(b == (a + 1) % 8 for a, b in zip(bins, bins[1:], strict=False))
    period = 2 * math.pi / swing.small_oscillation_omega()
    # Whole bins (the first and last are cut by the episode): an eighth of a period each, to
    # within a decision (0.05 s) and the 5-degree swing's longer period (+0.05%).
    spans = np.diff(times[1:-1])
    assert np.allclose(spans, period / 8, atol=0.051)


def test_the_pendulum_reward_is_zero_on_a_free_swing_held_in_one_posture():
    # M g d ((w / omega)^2 / 2 + 1 - cos(offset)) is the energy of a rigid pendulum: constant
    # when nothing moves and nothing damps it, so an episode's return is ~0. The swing is not
    # quite rigid (the seat hangs on a hinge and swings a little against the rod): 0.4% over
    # these 20 s, 0.2% at most in one step.
    env = SwingEnv(reward="pendulum", damping=False, initial_push_deg=20.0, initial_noise_deg=0.0,
                   episode_seconds=20.0)  # fmt: skip
    env.reset(seed=0)
    start = env._rewarded
    rewards = [env.step(0)[1] for _ in range(400)]
    assert abs(sum(rewards)) < 1e-2 * start
    assert max(abs(r) for r in rewards) < 5e-3 * start


def test_the_pendulum_reward_pays_standing_up_at_the_bottom_and_crouching_at_the_ends():
    def reward_of(action: int, at_bottom: bool) -> float:
        env = SwingEnv(mode="parametric", reward="pendulum", damping=False,
                       initial_push_deg=30.0, initial_noise_deg=0.0)  # fmt: skip
        env.reset(seed=0)
        start = 1 - action  # crouched to stand up, standing to crouch
        for _ in range(40):  # 2 s in the starting posture
            env.step(start)
        # wait for the bottom (angle changes sign) or the end (rate changes sign)
        while True:
            before = (env.angle, env.angular_velocity)
            env.step(start)
            if (env.angle * before[0] < 0) if at_bottom else (env.angular_velocity * before[1] < 0):
                break
        return sum(env.step(action)[1] for _ in range(12))  # the 0.52 s move and its settling

    stand_at_bottom, crouch_at_end = reward_of(1, True), reward_of(0, False)
    crouch_at_bottom, stand_at_end = reward_of(0, True), reward_of(1, False)
    assert stand_at_bottom > 0 and crouch_at_end > 0
    assert crouch_at_bottom < 0
    # A stand-up takes 0.52 s, so one started at an end finishes on the way down: about nothing.
    assert abs(stand_at_end) < 0.1 * min(stand_at_bottom, crouch_at_end)


def test_the_harmonics_are_the_phase_of_the_phase_states():
    rng = np.random.default_rng(1)
    omega = swing.small_oscillation_omega()
    for offset, rate in rng.uniform(-1.0, 1.0, size=(200, 2)):
        cos_p, sin_p, cos_2p, sin_2p = swing.phase_harmonics(offset, rate, omega)
        phase = math.atan2(sin_p, cos_p) % (2 * math.pi)
        assert int(phase * 8 / (2 * math.pi)) == swing.phase_state(offset, rate, omega, 8)
        assert math.hypot(cos_p, sin_p) == pytest.approx(1.0)
        assert (cos_2p, sin_2p) == pytest.approx((math.cos(2 * phase), math.sin(2 * phase)))
    assert swing.phase_harmonics(0.0, 0.0, omega) == [0.0] * 4  # at rest the phase has no value


def test_a_linear_policy_on_the_harmonics_is_the_standing_reference_controller():
    # The reference stands while the swing will be moving away from the bottom lift_lead_s from
    # now: with its phase q = p - pi/2, sin(2 (q + w lead)) < 0, which is sin(2p + 2 w lead) > 0
    # = cos(2 w lead) sin 2p + sin(2 w lead) cos 2p > 0: fixed weights on two harmonics. Played
    # side by side over a minute, it takes the reference's action at every decision (measured:
    # 1,200 of 1,200; a float32 rounding at a switch may flip one).
    reference = ReferenceController("parametric")
    box = SwingEnv(mode="parametric", episode_seconds=60.0)
    harmonic = SwingEnv(mode="parametric", observation="harmonics", episode_seconds=60.0)
    assert harmonic.observation_space.shape == (5,)  # 4 harmonics and the lift
    obs_box, _ = box.reset(seed=0)
    obs, _ = harmonic.reset(seed=0)
    lead = 2 * swing.small_oscillation_omega() * PARAMETRIC_LEAD_S
    same = decisions = 0
    while True:
        action = reference(obs_box)
        linear = int(math.cos(lead) * obs[3] + math.sin(lead) * obs[2] > 0)
        same += linear == action
        decisions += 1
        obs_box, *_, done_box, cut_box, _ = box.step(action)
        obs, *_, done, cut, _ = harmonic.step(action)
        assert np.allclose(obs[4:], obs_box[2:])  # the posture entries as the Box has them
        if done_box or cut_box:
            break
    assert decisions == 1200 and same >= decisions - 2


def test_exploring_starts_keep_to_their_band_and_without_a_minimum_to_the_plain_draw():
    band = SwingEnv(mode="parametric", random_start=True, random_start_deg=60.0,
                    random_start_min_deg=50.0)  # fmt: skip
    starts = []
    for seed in range(100):
        band.reset(seed=seed)
        starts.append(math.degrees(band.angle))
    assert all(50.0 - 1e-6 <= abs(a) <= 60.0 + 1e-6 for a in starts)
    assert min(starts) < -50.0 and max(starts) > 50.0  # either side
    plain = SwingEnv(random_start=True, random_start_deg=20.0)
    for seed in range(20):
        plain.reset(seed=seed)
        u = seeding.np_random(seed)[0].uniform(-1.0, 1.0)  # Gymnasium's generator of the seed
        assert math.degrees(plain.angle) == pytest.approx(u * 20.0, abs=1e-9)
