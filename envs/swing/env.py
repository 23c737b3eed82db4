"""``Swing-v0``: the Gymnasium env of a NAO-sized robot pumping a hinged swing (seed 002).

The physics is ``envs.swing.world``'s ``SwingWorld``, one per episode; this module adds the
actions, the reward and the episode's end (see ``SwingEnv``), ``envs.swing.observing`` the
observations.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
from gymnasium import spaces

from envs.kinds import KINDS, ROBOT_OPTIONS
from envs.options import check_substeps, check_world_options
from envs.swing.chipmunk import _ANGLE, _W
from envs.swing.geometry import (
    posture_omega,
    resting_angle,
    resting_energy,
    small_oscillation_omega,
)
from envs.swing.observing import OBSERVATIONS, SwingObservations, observation_space
from envs.swing.params import (
    ACTION_NAMES,
    KNEE_RANGE,
    LEAN_RANGE,
    LIFT_STROKE,
    MODES,
    PHYSICS_DT,
    POSTURE_NAMES,
    POSTURE_RANGES,
    damping_coefficients,
)
from envs.swing.render import render_rgb
from envs.swing.robot import (
    IN_FLIGHT,
    InFlight,
    episode_commands,
    robot_settings,
    self_start,
    widen_space,
)
from envs.swing.world import STATE_OFFSETS, SwingWorld
from safeio.errors import InputError

# Default starting angles. Standing pumping does not start from rest: under the default bearings
# it needs a swing of about 2 deg to outpump their friction (dry bushings, ``damping="plain"``:
# about 20 deg; SWING.md). The push is to 30 deg, as one gives a child. Seated pumping is asked
# to start from rest, as the study did.
DEFAULT_PUSH_DEG = {"rotational": 0.0, "parametric": 30.0, "combined": 30.0}
# The reward's energy (``reward=``): "energy" is the seed's total mechanical energy; "oscillation"
# leaves out the gravitational energy of the posture itself, "pendulum" also the robot's own
# motion (see SwingEnv's Rewards section).
REWARDS = KINDS["swing"].options["reward"].choices  # ("energy", "oscillation", "pendulum")
HOLD_LIMIT_S = 1.0  # s, the longest an action holds with ``hold_until_change``
RANDOM_START_DEG = 20.0  # deg, the widest exploring start (``random_start``)
# The evaluation episode's length (``eval_seconds``): long enough for the reference controllers
# to settle under the default bearings (seated pumping from rest is within 10% of its final
# amplitude from 323 s on; benchmarks/results/swing_bearings.md), so a score is the settled
# amplitude, not a snapshot of the build-up.
EVAL_SECONDS = 600.0


class SwingEnv(SwingObservations, gym.Env):
    """
    ## Description

    A NAO-sized robot (5.13 kg) sits on a hinged swing (5.28 kg, a 1.80 m rod from the pivot to a
    hinge at the seat) and pumps it, as in the 2019 Birmingham NAO study (seed 002). Physics by
    pymunk in SI units, at a fixed step of 1/200 s, several steps per decision; dry friction in
    the two bearings and quadratic air drag damp it, as forces. See ``envs/swing/params.py`` for
    every mass, length, speed and coefficient, and ``envs/SWING.md`` for the measured behaviour.

    Three ways to pump (``mode``):

    * ``rotational`` (seated): holding the rod, the robot leans back (it and the seat turn 33 deg
      about the hinge, at 110 deg/s) and kicks its lower legs out (90 deg at 230 deg/s), or sits
      upright with its legs down;
    * ``parametric`` (standing): the robot stands up, raising its hip 0.10 m (centre of mass
      0.079 m) in 0.52 s, or crouches;
    * ``combined``: both.

    The actuators move at finite speed, so a posture is reached some time after it is asked for.

    ## Action Space

    ``Discrete(2)`` for ``rotational`` (0 seated: upright, legs down; 1 extended: leaning back,
    legs out) and ``parametric`` (0 lowered: crouched; 1 raised: standing); ``Discrete(4)`` for
    ``combined``: ``action = rotational + 2 * parametric`` (0 seated+lowered, 1 extended+lowered,
    2 seated+raised, 3 extended+raised). The action holds until the next decision.

    ## Observation Space

    ``observation="box"``: ``Box(float32)`` of ``[angle, angular_velocity, *posture]``:

    * 0: the swing angle, the rod from the downward vertical, positive in front of the robot,
      rad, in [-pi, pi];
    * 1: its rate, rad/s, in [-20, 20];
    * 2 on: the actuator positions, from 0 (seated, lowered) to 1 (extended, raised): lean and
      knee for ``rotational``, lift for ``parametric``, lean, knee and lift for ``combined``.

    ``observation="discrete"``: the study's four states, ``Discrete(4)``: 0 positive angle and
    positive velocity, 1 positive and negative, 2 negative and negative, 3 negative and positive
    (seed 002, section 2.4.1: "sign of angle x sign of angular velocity"; it does not say
    where zero goes, here zero counts as positive). ``grid=(n_angle, n_velocity)`` gives a finer
    grid instead, ``Discrete(n_angle * n_velocity)``, state ``i_angle * n_velocity +
    i_velocity``, with equal bins over +-``grid_angle_deg`` and +-``grid_angle_deg`` times the
    small-oscillation frequency (values beyond fall in the outer bins).

    ``observation="phase"``: the swing's phase in ``phase_bins`` equal bins (default 8) times
    the robot's posture, ``Discrete(phase_bins * n_actions)``, state ``phase_bin * n_actions +
    posture``. The posture is the action whose posture is nearest the robot's (extended if
    leaning back more than half the lean's range, raised if lifted more than half the stroke),
    so a state knows which way the robot can still move. The phase is ``atan2(offset, rate /
    omega0)`` in [0, 2 pi), where ``offset`` is the angle from where the swing would hang at
    rest in that action's posture (``phase_centres``) and ``omega0`` the small-oscillation
    frequency; bin 0 starts as the swing passes its centre going forward, and the bins follow
    in the order the swing passes through them. It does not depend on the amplitude: a table
    learned on small swings holds on large ones. With 4 bins the phase is the study's four
    states measured from the posture's centre; 8 put a switch within 45 degrees of phase
    (0.31 s) of any moment (``envs/SWING.md`` has the best table of each size).

    ``observation="harmonics"``: the same phase p (and posture centre) as the first two
    harmonics, with the actuator positions as the Box has them: ``Box(float32)`` of ``[cos p,
    sin p, cos 2p, sin 2p, *posture]`` (all four 0 at rest). A switch a fixed time before each
    turning point is the sign of a weighted sum of them, so a linear policy holds the reference
    controllers' families, and like the phase states it does not depend on the amplitude.

    ## Rewards

    The change of the total mechanical energy (kinetic + gravitational, of swing and robot) over
    the decision step, in joules (seed 002, section 2.4.1). The return of an episode is thus the
    energy gained over it.

    ``reward="oscillation"`` rewards the change of the oscillation's energy instead: the total
    less the gravitational energy the swing would have hanging at rest in the current posture,
    ``M g d(posture)``. The seed's total counts the robot's own posture: kicking the legs out and
    leaning back raises its centre of mass by 0.27 J (standing up by 4.0 J), about what seated
    pumping puts into a swing in a minute (a 4-degree swing holds 0.33 J). So a learner is paid
    for holding a raised posture and, with discounting, prefers it to pumping: the kick's reward
    comes now, the sit-down's cost later. For a swing held in one posture the oscillation's
    energy is ``M g d (1 - cos(amplitude))``, so its return measures the amplitude gained.

    ``reward="pendulum"`` rewards the change of the energy the swing would have as a rigid
    pendulum frozen in the robot's current posture: ``M g d(posture) ((rate / omega(posture))^2
    / 2 + 1 - cos(offset))``, from the rod's angle and rate alone. It leaves out what the
    robot's own moving limbs carry, which the two energies above count: a move's kinetic energy
    appears as it starts and goes as it stops, so they pay a learner for starting a move at any
    phase. Under it each step's reward is what that step's move did to the swing: standing up
    at the bottom and crouching at the ends are paid at once (envs/SWING.md, "Learning to pump").

    ## Starting State

    At rest, every actuator seated and lowered, the swing turned by ``initial_push_deg`` plus a
    uniform random ``+-initial_noise_deg`` (from the reset seed). Held still, the swing hangs
    straight, so 0 is rest. ``random_start=True`` (exploring starts, for training) turns it by a
    uniform random angle within ``+-random_start_deg`` (default 20) instead, so a learner meets
    swings of every size from the first episode (``random_start_min_deg`` > 0: no smaller than
    that either side); the evaluator always starts from the default.

    ## Episode End

    Truncated after ``episode_seconds`` of simulated time. Terminated if the swing passes
    ``max_angle_deg`` (default 90: beyond the horizontal a rope swing goes slack and the lab
    rig's rod would hit its frame, so going over the top ends the episode; ``info["over_the_top"]``
    says so). ``max_angle_deg=None`` lets the swing loop over the top.

    ## Arguments

    ``gymnasium.make("Swing-v0", mode="rotational", observation="box", decision_dt=0.05,
    episode_seconds=60.0, initial_push_deg=None, initial_noise_deg=0.05, damping=True,
    max_angle_deg=90.0, grid=None, grid_angle_deg=30.0, physics_dt=1/200, reward="energy",
    hold_until_change=False, random_start=False, random_start_deg=20.0,
    random_start_min_deg=0.0, phase_bins=8, eval_seconds=600.0, render_mode=None)``

    * ``mode``: ``"rotational"``, ``"parametric"`` or ``"combined"``.
    * ``observation``: ``"box"``, ``"discrete"``, ``"phase"`` (``phase_bins`` bins) or
      ``"harmonics"``.
    * ``decision_dt``: seconds between decisions, a multiple of ``physics_dt``.
    * ``episode_seconds``: simulated length of an episode (of training: see ``eval_seconds``).
    * ``eval_seconds``: the length of the evaluator's episode (``envs.swing.control``), long
      enough for pumping to settle: a policy is judged by its settled amplitude.
    * ``initial_push_deg``: starting angle; ``None`` is 0 for ``rotational`` (it should start
      itself) and 30 for ``parametric`` and ``combined`` (standing pumping does not).
    * ``initial_noise_deg``: half-width of the random start offset (a swing is never quite still).
    * ``damping``: ``True`` (lubricated plain bearings, mu 0.03, and air drag as in
      ``DEFAULT_DAMPING``), ``False`` (none: energy is conserved), ``"plain"``
      (``PLAIN_BUSHING_DAMPING``: dry bushings, mu 0.3, under which seated pumping cannot start
      the swing), ``"low"`` (``LOW_FRICTION_DAMPING``: ball bearings), or a dict overriding some
      of ``DEFAULT_DAMPING``'s keys.
    * ``max_angle_deg``: angle that ends the episode, or ``None``.
    * ``grid``, ``grid_angle_deg``: a finer discrete observation (above).
    * ``reward``: ``"energy"`` (the seed's), ``"oscillation"`` or ``"pendulum"`` (above).
    * ``hold_until_change``: with a discrete or phase observation, an action holds until the state
      changes (at most ``HOLD_LIMIT_S``), so one step is one visit of a state (an SMDP step)
      and its reward the energy change over it. Per-``decision_dt`` steps let e-greedy
      flip the posture a dozen times within one quarter swing of the study's four states,
      which hides what each state's action does.
    * ``random_start``, ``random_start_deg``, ``random_start_min_deg``: exploring starts (above,
      Starting State).
    * ``render_mode``: ``None`` or ``"rgb_array"`` (a drawing of swing and robot, numpy only).
    * ``robot`` (``"ideal"``, ``"nao"``), ``action_delay_s``, ``delay_jitter_s``, ``delay_jitter``,
      ``angle_noise_deg``, ``rate_noise_deg_s``, ``*_scale``, ``self_start_s``, ``in_flight``: the
      robot model and a state knowing what is in flight, all off by default (``robot.py``).

    ## Info

    ``angle_deg``, ``amplitude_deg`` (the latest half swing: half the angle between the last two
    turning points), ``energy`` (J), ``time`` (s) and ``over_the_top``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    # Its record in envs/kinds.py: options, evaluator and optimum (envs/evaluation.py, export).
    family = "swing"

    def __init__(
        self,
        mode: str = "rotational",
        observation: str = "box",
        phase_bins: int = 8,
        decision_dt: float = 0.05,
        episode_seconds: float = 60.0,
        initial_push_deg: float | None = None,
        initial_noise_deg: float = 0.05,
        damping: bool | str | dict[str, float] = True,
        max_angle_deg: float | None = 90.0,
        grid: tuple[int, int] | None = None,
        grid_angle_deg: float = 30.0,
        physics_dt: float = PHYSICS_DT,
        reward: str = "energy",
        hold_until_change: bool = False,
        random_start: bool = False,
        random_start_deg: float = RANDOM_START_DEG,
        random_start_min_deg: float = 0.0,
        eval_seconds: float = EVAL_SECONDS,
        render_mode: str | None = None,
        robot: str = "ideal",
        action_delay_s: float | None = None,
        delay_jitter_s: float | None = None,
        delay_jitter: str | None = None,
        angle_noise_deg: float | None = None,
        rate_noise_deg_s: float | None = None,
        mass_scale: float | list[float] | None = None,
        rod_length_scale: float | list[float] | None = None,
        geometry_scale: float | list[float] | None = None,
        damping_scale: float | list[float] | None = None,
        self_start_s: float | None = None,
        in_flight: str = "none",
    ):
        # Types and ranges of every option first (envs/options.py): InputError, never a
        # TypeError or a silently truncated value from below.
        options = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        check_world_options("Swing-v0", options)
        check_substeps(decision_dt, physics_dt)
        if mode not in MODES:
            raise InputError(f"mode must be one of {MODES}, not {mode!r}")
        if observation not in OBSERVATIONS:
            raise InputError(f"observation must be one of {OBSERVATIONS}, not {observation!r}")
        if hold_until_change and observation in ("box", "harmonics"):
            raise InputError("hold_until_change needs observation='discrete' or 'phase'")
        if reward not in REWARDS:
            raise InputError(f"reward must be one of {', '.join(REWARDS)}, not {reward!r}")
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        substeps = round(decision_dt / physics_dt)
        if substeps < 1 or abs(substeps * physics_dt - decision_dt) > 1e-9 * decision_dt:
            raise InputError(
                f"decision_dt ({decision_dt}) must be a positive multiple of physics_dt "
                f"({physics_dt})"
            )
        if episode_seconds <= 0:
            raise InputError(f"episode_seconds must be positive, not {episode_seconds}")
        if grid is not None and (len(grid) != 2 or min(grid) < 1):
            raise InputError(f"grid must be (n_angle, n_velocity) >= 1, not {grid!r}")
        if random_start_min_deg > random_start_deg:
            raise InputError(
                f"random_start_min_deg ({random_start_min_deg}) must not exceed random_start_deg "
                f"({random_start_deg})"
            )
        damping_coefficients(damping)  # checks it now, not at the first reset
        # The robot model (envs/swing/robot.py): None when every option is off (today's world).
        robot_options = {k: options[k] for k in ROBOT_OPTIONS}
        settings = robot_settings(robot_options)
        self.robot = None if settings.ideal else settings
        self._commands = None  # robot.py's DelayedCommands when commands land late
        if in_flight not in IN_FLIGHT or in_flight == "predicted" and observation != "phase":
            raise InputError(f"in_flight must be one of {IN_FLIGHT} ('predicted': phase only)")
        self.mode = mode
        self.reward = reward
        self.hold_until_change = hold_until_change
        self.random_start = bool(random_start)
        self.random_start_deg = float(random_start_deg)
        self.random_start_min_deg = float(random_start_min_deg)
        # Decisions one held action may last: a quarter swing is 0.62 s; a swing stuck at rest
        # by dry friction never changes state.
        self._max_hold = max(1, round(HOLD_LIMIT_S / decision_dt)) if hold_until_change else 1
        self.observation = observation
        self.decision_dt = decision_dt
        self.physics_dt = physics_dt
        self.substeps = substeps
        self.episode_seconds = episode_seconds
        self.eval_seconds = float(eval_seconds)
        self.phase_bins = int(phase_bins)
        self.max_steps = max(1, round(episode_seconds / decision_dt))
        self.initial_push_deg = (
            DEFAULT_PUSH_DEG[mode] if initial_push_deg is None else float(initial_push_deg)
        )
        self.initial_noise_deg = initial_noise_deg
        self.damping = damping
        self.max_angle = None if max_angle_deg is None else math.radians(max_angle_deg)
        self.grid = None if grid is None else (int(grid[0]), int(grid[1]))
        self.grid_angle = math.radians(grid_angle_deg)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / decision_dt))}

        self.action_space = spaces.Discrete(4 if mode == "combined" else 2)
        self._n_actions = int(self.action_space.n)
        self.action_names = ACTION_NAMES[mode]
        self.posture_names = POSTURE_NAMES[mode]
        self.observation_space = observation_space(
            observation, len(self.posture_names), self.phase_bins, self._n_actions, self.grid
        )
        self._omega0 = small_oscillation_omega()
        self._in_flight = None  # what the state knows of the commands in flight (robot.py)
        if in_flight != "none":
            delay, longest = settings.nominal_delay_s, settings.max_delay_s
            flight = InFlight(in_flight, delay, decision_dt, self._n_actions, self._omega0, longest)
            self._in_flight = flight
            self.observation_space = widen_space(self.observation_space, flight)
            if flight.kind == "history":  # the plain one stays as fast as it was
                self._observe_now, self._observe = self._observe, self._observe_with_history
        # Per action: the actuator targets (lean, knee, lift).
        self._action_targets = []
        for action in range(self._n_actions):
            if mode == "rotational":
                extended, raised = action, 0
            elif mode == "parametric":
                extended, raised = 0, action
            else:
                extended, raised = action % 2, action // 2
            self._action_targets.append(
                (LEAN_RANGE * extended, KNEE_RANGE * extended, LIFT_STROKE * raised)
            )
        self._posture_scales = [(name, POSTURE_RANGES[name]) for name in self.posture_names]
        # The phase observation's centre in each action's posture: where the swing hangs at rest.
        self.phase_centres = [resting_angle(*targets) for targets in self._action_targets]
        # Where the rod's, seat's and lower legs' angles lie in SwingWorld.read_state().
        self._rod_angle = STATE_OFFSETS["rod"] + _ANGLE
        self._seat_angle = STATE_OFFSETS["seat"] + _ANGLE
        self._shank_angle = STATE_OFFSETS["shank"] + _ANGLE
        self.world: SwingWorld | None = None
        self._steps = self._landing = 0
        self._energy = 0.0

    # --- Gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if self.random_start:
            # |angle| uniform in [min, max], either side (with min 0: u * max, bit for bit).
            u = self.np_random.uniform(-1.0, 1.0)
            low = self.random_start_min_deg
            start_deg = math.copysign(low + abs(u) * (self.random_start_deg - low), u)
        else:
            start_deg = (
                self.initial_push_deg + self.np_random.uniform(-1.0, 1.0) * self.initial_noise_deg
            )
        # A fresh space each episode: nothing (solver warm starts included) carries over, so a
        # seed gives the same trajectory bit for bit.
        robot, body = self.robot, {}
        if robot is not None and robot.model_error:  # the episode's body, after the start
            body["scales"], body["damping_scale"] = robot.draw_scales(self.np_random)
        self.world = SwingWorld(
            angle=math.radians(start_deg),
            damping=self.damping,
            physics_dt=self.physics_dt,
            **body,
        )
        if robot is not None and robot.delayed:
            self._commands = episode_commands(self, robot)
        self._steps = 0
        if self._in_flight is not None:
            self._in_flight.reset()
        if robot is not None and robot.self_start_s:  # seed 002's self-start script (robot.py)
            self._steps = self_start(self, robot)
        state = self.world.read_state()
        self._energy = self.world.energy(state)
        self._rewarded = self._rewarded_energy(state)
        self._obs = self._observe(state)
        return self._obs, self._info(False, state)

    def step(self, action):
        world = self._world
        self._sent = index = self._action_index(action)
        targets, flight = self._action_targets[index], self._in_flight
        # Held (hold_until_change), a step that changes the command lasts until it lands, and
        # then until the state changes from the one at its landing.
        changed = flight is not None and self._max_hold > 1 and index != flight.last
        self._landing = flight.landing if changed else 0
        if self._commands is None:
            world.set_targets(*targets)
        else:  # applied action_delay_s later
            self._commands.send(targets, world.steps)
        state, energy, obs, over, truncated = self._hold(world)
        self._obs = obs
        self._energy = energy
        rewarded = self._rewarded_energy(state)
        reward = rewarded - self._rewarded
        self._rewarded = rewarded
        return obs, reward, over, truncated, self._info(over, state)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return render_rgb(self._world)

    # --- helpers --------------------------------------------------------------------------------
    def _action_index(self, action) -> int:
        try:
            index = int(action)
        except (TypeError, ValueError):
            raise ValueError(f"invalid action {action!r} for {self.action_space}") from None
        if not 0 <= index < self._n_actions:
            raise ValueError(f"invalid action {index!r} for {self.action_space}")
        return index

    def _hold(self, world: SwingWorld) -> tuple[list[float], float, Any, bool, bool]:
        """Run the decision steps of one action: one, or with ``hold_until_change`` until the
        discrete state changes. Returns ``(state, energy, obs, terminated, truncated)``."""
        held, reference, landing = 0, self._obs, self._landing
        advance_read, substeps, max_angle = world.advance_read, self.substeps, self.max_angle
        if self._commands is not None:
            advance_read = self._commands.advance_read
        while True:
            # One read of every body serves the energy, the observation and the info.
            state, energy = advance_read(substeps)
            if self._in_flight is not None:  # one command a decision, as a robot sends them
                self._in_flight.push(self._sent)
            self._steps += 1
            held += 1
            over = max_angle is not None and abs(state[self._rod_angle]) > max_angle
            truncated = not over and self._steps >= self.max_steps
            obs = self._observe(state)
            if held <= landing and not (over or truncated):
                reference = obs
            elif over or truncated or held >= self._max_hold or obs != reference:
                return state, energy, obs, over, truncated

    def _rewarded_energy(self, state: list[float]) -> float:
        """The energy whose change is the reward: the total (seed 002), the oscillation's (the
        total less what the swing would have hanging at rest in the current posture), or the
        rigid pendulum's in the current posture (``pendulum``)."""
        if self.reward == "energy":
            return self._energy
        rod, seat, shank = self._rod_angle, self._seat_angle, self._shank_angle
        lean, knee = state[seat] - state[rod], state[shank] - state[seat]
        if self.reward == "pendulum":
            lift = self._world.lift
            offset = state[rod] - resting_angle(lean, knee, lift)
            rate = state[rod + _W] / posture_omega(lean, knee, lift)
            return -resting_energy(lean, knee, lift) * (0.5 * rate * rate + 1.0 - math.cos(offset))
        return self._energy - resting_energy(lean, knee, self._world.lift)

    def _info(self, over: bool, state: list[float]) -> dict[str, Any]:
        world = self._world
        ex = world.extremes  # as amplitude_deg(), inline: this runs once per decision
        return {
            "angle_deg": math.degrees(state[self._rod_angle]),
            "amplitude_deg": math.degrees(abs(ex[-1][1] - ex[-2][1]) / 2) if len(ex) > 1 else 0.0,
            "energy": self._energy,
            "time": world.time,
            "over_the_top": over,
        }
