"""Physics checks of the swing world (issue 6), against formulas written out here."""

from __future__ import annotations

import copy
import math
import pickle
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
    passive,
    reference_amplitude,
    rollout,
    servo,
)
from envs.swing import chipmunk as swing_chipmunk

G = 9.81


def measured_omega(world: SwingWorld, seconds: float) -> float:
    """Angular frequency from the time between the first and last turning points."""
    world.advance(round(seconds / world.dt))
    turns = world.extremes
    periods = (len(turns) - 1) / 2
    return 2 * math.pi * periods / (turns[-1][0] - turns[0][0])


def compound_pendulum_omega(world: SwingWorld) -> float:
    """sqrt(m g d / I) for the bodies as configured, hanging at rest about the origin."""
    moment = sum(b.moment + b.mass * b.position.length_squared for b in world.bodies.values())
    first_moment = sum((b.position * b.mass for b in world.bodies.values()), pymunk.Vec2d(0, 0))
    return math.sqrt(G * first_moment.length / moment)


# --- conservation, frequency, determinism -------------------------------------------------------


def test_energy_is_conserved_without_damping_or_actuation():
    rest = SwingWorld(damping=False).energy()
    world = SwingWorld(angle=math.radians(30), damping=False)
    start = world.energy()
    swing_energy = start - rest  # the energy that swings: 0.5 % of it is the budget
    worst = 0.0
    for _ in range(1200):  # 60 s, sampled at every 0.05 s decision
        world.advance(10)
        worst = max(worst, abs(world.energy() - start))
    assert worst < 0.005 * swing_energy
    assert world.joint_error() < 1e-4  # the passive joints, with error correction off, hold


def test_small_angle_period_is_the_compound_pendulums():
    world = SwingWorld(angle=math.radians(1.0), damping=False)
    expected = compound_pendulum_omega(SwingWorld(damping=False))
    # The amplitude correction of a pendulum's period at 1 deg is (1 + theta^2/16): 2e-5.
    assert measured_omega(world, 30.0) == pytest.approx(expected, rel=0.01)


def test_small_oscillation_frequency_lies_in_the_studys_band():
    omega = measured_omega(SwingWorld(angle=math.radians(1.0), damping=False), 30.0)
    assert 2.48 <= omega <= 2.56


def test_same_seed_same_trajectory_bit_for_bit():
    def trajectory(seed: int):
        env = SwingEnv(mode="combined")
        obs, _ = env.reset(seed=seed)
        actions = np.random.default_rng(7).integers(0, 4, size=200)
        out = [obs]
        for action in actions:
            obs, reward, *_ = env.step(int(action))
            out.append(np.append(obs, reward))
        return out

    first, again, other = trajectory(3), trajectory(3), trajectory(4)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(first, other, strict=True))


def test_direct_chipmunk_calls_give_the_public_apis_numbers(monkeypatch):
    # SwingWorld steps Chipmunk through its C functions (for speed); pymunk's public API must
    # give the very same trajectory, observations, rewards and turning points.
    def episode(mode: str, observation: str):
        env = SwingEnv(mode=mode, observation=observation, episode_seconds=20.0)
        obs, info = env.reset(seed=5)
        actions = np.random.default_rng(11).integers(0, env.action_space.n, size=400)
        out = [(obs, info)]
        for action in actions:
            obs, reward, terminated, truncated, info = env.step(int(action))
            out.append((obs, reward, terminated, truncated, info))
            if terminated or truncated:
                break
        world = env.world
        assert world.energy(world.read_state()) == world.energy()
        out.append((world.half_swings(), world.lean, world.knee, world.lift, world.energy()))
        return out

    for mode, observation in (("combined", "box"), ("parametric", "discrete")):
        direct = episode(mode, observation)
        monkeypatch.setattr(SwingWorld, "direct_chipmunk", False)
        assert SwingWorld()._chipmunk.direct is False
        public = episode(mode, observation)
        monkeypatch.undo()
        assert len(direct) == len(public)
        for a, b in zip(direct, public, strict=True):
            for x, y in zip(a, b, strict=True):
                assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y


def _exact_episode(mode: str, damping, physics_dt: float = swing.PHYSICS_DT):
    """Everything an episode of random actions gives, as exact floats."""
    env = SwingEnv(mode=mode, damping=damping, physics_dt=physics_dt, episode_seconds=15.0)
    obs, info = env.reset(seed=2)
    actions = np.random.default_rng(13).integers(0, env.action_space.n, size=300)
    out = [(obs.tobytes(), info)]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(int(action))
        world = env.world
        out.append((obs.tobytes(), reward, terminated, truncated, info, world.read_state()))
        if terminated or truncated:
            break
    world = env.world
    out.append((world.half_swings(), world.lean, world.knee, world.lift, world.energy()))
    return out


# Default damping, none, and drag on the robot but none on the rod (a zero torque every step).
@pytest.mark.parametrize("damping", [True, False, {"rod_drag_width": 0.0}])
def test_struct_access_gives_the_c_calls_and_public_apis_numbers(monkeypatch, damping):
    # SwingWorld runs its physics loop compiled (envs.swing.loop), reading and writing the bodies'
    # C structs (for speed); the Python loop (with and without the struct views), and on
    # pymunk's public API, must all give the very same episode, bit for bit.
    assert SwingWorld()._loop is not None
    for mode in ("combined", "parametric"):
        compiled = _exact_episode(mode, damping)
        monkeypatch.setattr(SwingWorld, "compiled_loop", False)
        world = SwingWorld()
        assert world._loop is None and world._chipmunk.fields is not None
        structs = _exact_episode(mode, damping)
        monkeypatch.setattr(SwingWorld, "struct_access", False)
        assert SwingWorld()._chipmunk.fields is None
        calls = _exact_episode(mode, damping)
        monkeypatch.setattr(SwingWorld, "direct_chipmunk", False)
        public = _exact_episode(mode, damping)
        monkeypatch.undo()
        assert compiled == structs == calls == public


def test_a_numba_that_will_not_load_leaves_the_python_loop(monkeypatch):
    import sys

    compiled = _exact_episode("combined", True)
    assert "envs.swing.loop" in sys.modules
    monkeypatch.delattr(swing, "loop")
    monkeypatch.setitem(sys.modules, "envs.swing.loop", None)  # importing it raises ImportError
    world = SwingWorld()
    assert world._loop is None and world._chipmunk.fields is not None
    assert _exact_episode("combined", True) == compiled


def test_the_compiled_loop_runs_long_advances_as_the_python_loop(monkeypatch):
    # One advance of many steps (more turning points than the loop's first buffer holds), then
    # single steps: the state, the turning points and the energy match the Python loop's.
    def run() -> tuple:
        world = SwingWorld(angle=0.5)
        world.set_targets(lean=swing.LEAN_RANGE)
        world.advance(20000)  # 100 s, about 80 turning points
        for _ in range(3):
            world.advance(1)
        return world.read_state(), world.extremes, world.half_swings(), world.energy()

    compiled = run()
    # What advance_read gives is what read_state and energy read afterwards.
    world = SwingWorld(angle=0.3)
    for steps in (1, 10, 7):
        state, energy = world.advance_read(steps)
        assert state == world.read_state() and energy == world.energy()
    monkeypatch.setattr(SwingWorld, "compiled_loop", False)
    assert SwingWorld()._loop is None
    python = run()
    assert len(compiled[1]) > 64
    assert compiled == python


def test_struct_access_is_refused_where_the_fields_are_not_where_expected(monkeypatch):
    expected = _exact_episode("combined", True, physics_dt=0.01)
    # As if Chipmunk kept the angular velocity elsewhere: the check fails, the C calls take over.
    monkeypatch.setattr(swing_chipmunk, "_CP_W", swing_chipmunk._CP_ANGLE)
    world = SwingWorld(angle=0.3)
    assert world._chipmunk.fields is None and world._chipmunk.direct and world._loop is None
    assert _exact_episode("combined", True, physics_dt=0.01) == expected


def test_the_struct_check_leaves_the_bodies_as_they_were():
    world = SwingWorld(angle=0.4)
    world.advance(37)
    world.bodies["seat"].force = (0.25, -0.5)
    world.bodies["seat"].torque = 0.125
    before = [(b.velocity, b.angular_velocity, b.force, b.torque) for b in world.bodies.values()]
    world._bind_chipmunk()  # checks every body's fields again
    assert world._chipmunk.fields is not None
    after = [(b.velocity, b.angular_velocity, b.force, b.torque) for b in world.bodies.values()]
    assert after == before


def test_an_env_copies_and_pickles_mid_episode():
    env = SwingEnv(mode="combined")
    env.reset(seed=0)
    for t in range(30):
        env.step(t % 4)
    for clone in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        assert clone.world.read_state() == env.world.read_state()
        assert clone.energy() == env.energy()
        obs, reward, *_ = clone.step(3)
        assert np.isfinite(obs).all() and math.isfinite(reward)


# --- damping ---------------------------------------------------------------------------------


def half_amplitude_time(damping, seconds: float) -> float | None:
    world = SwingWorld(angle=math.radians(30), damping=damping)
    world.advance(round(seconds / world.dt))
    return next((t for t, a in world.half_swings() if a <= math.radians(15)), None)


def test_dry_bushings_halve_a_30_deg_swing_in_20_to_40_s_and_the_default_bearings_later():
    plain = half_amplitude_time("plain", 50.0)
    assert plain is not None and 20.0 <= plain <= 40.0
    default = half_amplitude_time(True, 120.0)  # lubricated, mu 0.03 (SWING.md: 87 s)
    assert default is not None and 60.0 <= default <= 120.0


def test_dry_friction_costs_the_coulomb_amplitude_per_half_swing():
    # A pendulum of stiffness k = m g d under a friction torque T loses 2 T / k of amplitude
    # every half swing, whatever the amplitude (drag off to see it alone).
    damping = {"rod_drag_width": 0.0, "robot_drag_area": 0.0}
    world = SwingWorld(angle=math.radians(10), damping=damping)
    world.advance(round(10 / world.dt))
    swings = [a for _, a in world.half_swings()]
    loss = (swings[0] - swings[-1]) / (len(swings) - 1)
    rest = SwingWorld(damping=False)
    first_moment = sum((b.position * b.mass for b in rest.bodies.values()), pymunk.Vec2d(0, 0))
    expected = 2 * swing.PIVOT_FRICTION_TORQUE / (G * first_moment.length)
    assert loss == pytest.approx(expected, rel=0.05)


# --- parametric pumping, idealized ----------------------------------------------------------


def test_idealized_parametric_pumping_follows_the_cube_law():
    # A point mass on a massless rope whose length a fast servo shortens at the bottom and
    # lengthens at the turning points: 1 - cos(next) = (L_down / L_up)^3 (1 - cos(this)).
    l_down, l_up, dt = 2.0, 1.8, 1.0 / 2000
    space = pymunk.Space()
    space.gravity = (0.0, -G)
    mass = pymunk.Body(1.0, 1e-6)
    start = math.radians(20)
    mass.position = (l_down * math.sin(start), -l_down * math.cos(start))
    space.add(mass)
    rope = servo(pymunk.PinJoint(space.static_body, mass), speed=20.0, time_constant=0.002)
    space.add(rope)

    def angle() -> float:
        return math.atan2(mass.position.x, -mass.position.y)

    turning, last_w = [], 0.0
    while len(turning) < 6:
        before = angle()
        space.step(dt)
        x, y = mass.position
        w = x * mass.velocity.y - y * mass.velocity.x  # angular momentum, sign of the rate
        if (before > 0) != (angle() > 0):
            rope.distance = l_up  # through the bottom: stand up
        if last_w and (w > 0) != (last_w > 0):
            turning.append(angle())
            rope.distance = l_down  # at a turning point: crouch
        last_w = w
    expected = (l_down / l_up) ** 3
    for this, following in zip(turning, turning[1:], strict=False):
        ratio = (1 - math.cos(following)) / (1 - math.cos(this))
        assert ratio == pytest.approx(expected, rel=0.02)


def test_passive_joints_have_no_error_correction():
    world = SwingWorld()
    assert world.pivot.error_bias == 0.0 and world.hinge.error_bias == 0.0
    joint = passive(pymunk.PivotJoint(world.space.static_body, world.bodies["rod"], (0, 0)))
    assert joint.error_bias == 0.0


# --- actuators -------------------------------------------------------------------------------


def test_actuators_move_at_their_top_speed():
    # Within 10 %: a servo starts a step late and the solver's iterations overshoot a little.
    world = SwingWorld(damping=False)
    world.set_targets(lean=swing.LEAN_RANGE, knee=swing.KNEE_RANGE, lift=swing.LIFT_STROKE)
    world.advance(round(0.1 / world.dt))
    assert world.lean == pytest.approx(0.1 * swing.LEAN_SPEED, rel=0.1)
    assert world.knee == pytest.approx(0.1 * swing.KNEE_SPEED, rel=0.1)
    assert world.lift == pytest.approx(0.1 * swing.LIFT_SPEED, rel=0.1)
    world.advance(round(1.0 / world.dt))
    assert world.lean == pytest.approx(swing.LEAN_RANGE, abs=1e-3)
    assert world.knee == pytest.approx(swing.KNEE_RANGE, abs=1e-3)
    assert world.lift == pytest.approx(swing.LIFT_STROKE, abs=1e-4)


def test_a_held_posture_hangs_where_its_centre_of_mass_is_under_the_pivot():
    world = SwingWorld(damping=False)
    world.set_targets(lean=swing.LEAN_RANGE, knee=swing.KNEE_RANGE)
    world.advance(round(1.0 / world.dt))
    bodies = world.bodies.values()
    com = sum((b.position * b.mass for b in bodies), pymunk.Vec2d(0, 0)) / sum(
        b.mass for b in bodies
    )
    # Rotating the swing by the equilibrium angle must bring that centre under the pivot.
    theta = swing.equilibrium_angle(world.lean, world.knee) - world.angle
    assert com.rotated(theta).x == pytest.approx(0.0, abs=1e-4)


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
