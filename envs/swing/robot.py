"""The robot model of ``Swing-v0`` (issue 35): a robot is not the simulator it was trained in.

Every option is off by default, and then the world is today's, bit for bit (no random number is
drawn, no command is queued). The options, as ``--hp env.NAME=value``, ``envs.make("swing:
rotational", NAME=value)`` or ``gym.make("Swing-v0", NAME=value)``:

* ``robot``: a named profile, ``"ideal"`` (today's world, every option off) or ``"nao"``
  (`NAO_PROFILE`, a NAO-like set; each number's source is beside it). Options given
  explicitly override the profile's.
* ``action_delay_s`` (0 to 1 s): a command takes effect that long after it was decided, at the
  nearest physics step (1/200 s): with 0.05 s decisions, a delay of k * 0.05 s applies a command
  exactly k decisions late, at the start of that decision. A ``[low, high]`` range draws each
  episode's delay uniformly from the env's RNG at reset (after the body's scales): domain
  randomization of a delay the robot measures and is told at deployment; the state that knows
  what is in flight (``in_flight``) is told the episode's delay, and the evaluator judges on the
  range's middle. ``delay_jitter_s`` (>= 0) spreads
  each command's delay, ``delay_jitter="uniform"`` (within +-jitter) or ``"normal"`` (standard
  deviation jitter), clipped to 0..1 s. Commands take effect in the order they were sent (a
  robot's motion API queues them), so a command never overtakes an earlier one.
* ``angle_noise_deg``, ``rate_noise_deg_s``: Gaussian noise (standard deviation, deg and deg/s)
  on the swing angle and rate the policy observes, every observation, from the env's RNG (the
  reset seed). The discrete and phase states are computed from the noisy values; the info and
  the amplitude are the true swing's.
* model error, each a number (fixed) or ``[low, high]`` (drawn uniformly per episode from the
  env's RNG, at reset, after the start angle): ``mass_scale`` (the robot's three segments and
  the seat they sit on),
  ``rod_length_scale`` (pivot to hinge; the rod's mass stays), ``geometry_scale`` (the seat's
  and the robot's lengths: seat width, hip height and offset, torso, thigh, lower leg) and
  ``damping_scale`` (every bearing friction and drag coefficient). The policy's phase estimate
  (the phase observation's centres and frequency) stays the model's: the robot believes the
  model, the swing is the body.
* ``self_start_s`` (seconds, 0: none): seed 002's self-start script, the study's "most
  promising" start: from a default start at rest (`self_starts`: the seated one; not exploring
  starts, nor a standing swing's 30 deg push), the robot pumps open loop at
  the swing's fundamental frequency, extended then seated for half a period each
  (`self_start_actions`), for that long, before the policy's first decision; the exported
  controller replays the same commands (`swingmaze_controller.memory.SelfStart`). From rest,
  0.5 deg of sensor noise is ten times the 0.05 deg start and a phase state is noise until the
  swing is bigger (envs/ROBOT.md).

The delay-aware reference controllers (item 2's strong baseline) are
``envs.swing.control.ReferenceController(mode, delay_s=...)``, which act early by the known
delay; ``envs.swing.control.delay_aware_policy(mode, delay_s)`` builds one, and
``reference_amplitude(mode, delay_aware=True, **env_kwargs)`` scores it with the world's own
``action_delay_s``.
"""

from __future__ import annotations

import difflib
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from envs.kinds import KINDS, SCALE_OPTIONS
from envs.swing.geometry import BodyScales
from safeio.errors import InputError

MAX_DELAY_S = 1.0
JITTERS = ("uniform", "normal")
MAX_SELF_START_S = 60.0  # a start longer than a minute is a policy of its own
SELF_START_BELOW_DEG = 1.0  # a start this close to hanging still is "at rest"
MAX_SCALE = 10.0  # a body ten times the model's is no longer the model's robot

# The NAO-like profile (``robot="nao"``). Sources:
# * action_delay_s 0.2: an explicit assumption. Seed 002 (section 2.5.2) blames "a delayed
#   response time from the robot" for reaching 10 deg where 13 were expected, but gives no figure;
#   issue 35 puts a robot motion API's latency "of that order" (200 ms), and this is the delay
#   at which the seated reference controller loses its pumping (envs/ROBOT.md).
# * delay_jitter_s 0.02, uniform: an assumption of two cycles of NAOqi's motion loop (ALMotion
#   and the DCM run on a 10-20 ms cycle, NAOqi documentation, "DCM" and "ALMotion"): a command
#   waits for the next cycle, and a second one when the robot's CPU is busy.
# * angle_noise_deg 0.5: the angle comes from the torso's inertial unit, whose accelerometer is
#   given to 1 % precision (NAO H25 datasheet, "Inertial unit"): asin(0.01) = 0.57 deg of tilt.
# * rate_noise_deg_s 2.0: the gyrometer's 5 % precision (same datasheet) at the peak rate of a
#   13 deg swing (13 deg x 2.52 rad/s = 33 deg/s): 1.6 deg/s, rounded up.
# * mass_scale +-10 %: NAO H25 is given as 5.3-5.5 kg across versions (Aldebaran datasheets), and
#   this model's robot is 5.13 kg; an assumption of +-10 %.
# * rod_length_scale +-5 %: an assumption; seed 002 gives "a 1.80 m rod", a tape measure's
#   figure, but where the seat's hinge sits on it is not stated.
# * geometry_scale +-20 %: seed 002, section 2.6: "the centre of masses used did not reflect
#   their exact positions in the swinging system in the laboratory".
# * damping_scale +-20 %: seed 002, section 2.6: "the damping coefficient used was in the
#   incorrect form"; this model's bearings are an assumption already (envs/SWING.md).
NAO_PROFILE: dict[str, Any] = {
    "action_delay_s": 0.2,
    "delay_jitter_s": 0.02,
    "delay_jitter": "uniform",
    "angle_noise_deg": 0.5,
    "rate_noise_deg_s": 2.0,
    "mass_scale": [0.9, 1.1],
    "rod_length_scale": [0.95, 1.05],
    "geometry_scale": [0.8, 1.2],
    "damping_scale": [0.8, 1.2],
}
ROBOT_PROFILES: dict[str, dict[str, Any]] = {"ideal": {}, "nao": NAO_PROFILE}


@dataclass(frozen=True)
class RobotSettings:
    """The robot model's settings (the module docstring); the defaults are the ideal robot.
    A scale is a number or a ``(low, high)`` pair."""

    action_delay_s: float | tuple[float, float] = 0.0
    delay_jitter_s: float = 0.0
    delay_jitter: str = "uniform"
    angle_noise_deg: float = 0.0
    rate_noise_deg_s: float = 0.0
    mass_scale: float | tuple[float, float] = 1.0
    rod_length_scale: float | tuple[float, float] = 1.0
    geometry_scale: float | tuple[float, float] = 1.0
    damping_scale: float | tuple[float, float] = 1.0
    self_start_s: float = 0.0

    @property
    def ideal(self) -> bool:
        """True when every option is off: the world is today's, bit for bit."""
        return self == RobotSettings(delay_jitter=self.delay_jitter)

    @property
    def delayed(self) -> bool:
        return self.max_delay_s > 0.0 or self.delay_jitter_s > 0.0

    @property
    def nominal_delay_s(self) -> float:
        """The delay, or a range's middle (what the evaluator judges on and exports keep)."""
        d = self.action_delay_s
        return (d[0] + d[1]) / 2 if isinstance(d, tuple) else d

    @property
    def max_delay_s(self) -> float:
        d = self.action_delay_s
        return d[1] if isinstance(d, tuple) else d

    def draw_delay(self, rng) -> float | None:
        """The episode's delay drawn uniformly from a range (one draw from ``rng``), or None
        for a fixed delay (no draw)."""
        d = self.action_delay_s
        if not isinstance(d, tuple):
            return None
        return d[0] + (d[1] - d[0]) * float(rng.random())

    @property
    def noisy(self) -> bool:
        return self.angle_noise_deg > 0.0 or self.rate_noise_deg_s > 0.0

    @property
    def model_error(self) -> bool:
        return any(getattr(self, name) != 1.0 for name in SCALE_OPTIONS)

    def draw_scales(self, rng) -> tuple[BodyScales, float]:
        """The episode's body (`BodyScales`) and damping factor: fixed ones as they are, ranges
        drawn uniformly from ``rng`` in the order of `SCALE_OPTIONS`."""
        values = []
        for name in SCALE_OPTIONS:
            value = getattr(self, name)
            if isinstance(value, tuple):
                low, high = value
                value = low + (high - low) * float(rng.random())
            values.append(float(value))
        mass, rod, geometry, damping = values
        return BodyScales(mass, rod, geometry), damping


def _suggest(name: str, known) -> str:
    """ "; did you mean 'x'?" for the nearest of ``known`` (difflib, ignoring case), or ""."""
    lowered = {k.lower(): k for k in known}
    close = difflib.get_close_matches(name.lower(), list(lowered), n=1, cutoff=0.4)
    return f"; did you mean {lowered[close[0]]!r}?" if close else ""


def _number(where: str, value: Any, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{where}={value!r}: must be a number")
    if not low <= value <= high:
        raise InputError(f"{where}={value!r}: must be in [{low:g}, {high:g}]")
    return float(value)


def _delay(where: str, value: Any) -> float | tuple[float, float]:
    """A delay in [0, MAX_DELAY_S] s, or a [low, high] range of them (low <= high)."""
    if isinstance(value, list | tuple):
        if len(value) != 2:
            raise InputError(f"{where}={list(value)!r}: a range must be [low, high]")
        low, high = (_delay(f"{where}[{i}]", v) for i, v in enumerate(value))
        if low > high:
            raise InputError(f"{where}=[{low:g}, {high:g}]: the range is reversed (low > high)")
        return low if low == high else (low, high)
    if isinstance(value, int | float) and not isinstance(value, bool) and value < 0:
        raise InputError(f"{where}={value!r}: a delay cannot be negative")
    return _number(where, value, 0.0, MAX_DELAY_S)


def _scale(where: str, value: Any) -> float | tuple[float, float]:
    """A positive factor, or a [low, high] range of them (low <= high)."""
    if isinstance(value, list | tuple):
        if len(value) != 2:
            raise InputError(f"{where}={list(value)!r}: a range must be [low, high]")
        low = _scale_number(f"{where}[0]", value[0])
        high = _scale_number(f"{where}[1]", value[1])
        if low > high:
            raise InputError(f"{where}=[{low:g}, {high:g}]: the range is reversed (low > high)")
        return low if low == high else (low, high)
    return _scale_number(where, value)


def _scale_number(where: str, value: Any) -> float:
    value = _number(where, value, 0.0, MAX_SCALE)
    if value <= 0.0:
        raise InputError(f"{where}={value!r}: must be positive")
    return value


def robot_settings(options: Mapping[str, Any], prefix: str = "") -> RobotSettings:
    """The settings for ``options`` (``robot`` and the options the module docstring lists;
    ``None`` values are left out): the profile's values, then the explicit ones. Bad values
    raise `InputError` with one line naming the option (``prefix`` goes before its name)."""
    options = {k: v for k, v in options.items() if v is not None}
    profile = options.pop("robot", "ideal")
    if not isinstance(profile, str) or profile not in ROBOT_PROFILES:
        raise InputError(
            f"{prefix}robot={profile!r}: unknown robot profile (known: "
            f"{', '.join(ROBOT_PROFILES)}){_suggest(str(profile), ROBOT_PROFILES)}"
        )
    merged = {**ROBOT_PROFILES[profile], **options}
    known = {f.name for f in fields(RobotSettings)}
    values: dict[str, Any] = {}
    for key, value in merged.items():
        where = f"{prefix}{key}"
        if key not in known:
            raise InputError(f"{where}: not a robot option{_suggest(key, known)}")
        if key == "action_delay_s":
            values[key] = _delay(where, value)
        elif key == "delay_jitter":
            if value not in JITTERS:
                raise InputError(
                    f"{where}={value!r}: must be one of {', '.join(JITTERS)}"
                    f"{_suggest(str(value), JITTERS)}"
                )
            values[key] = value
        elif key in SCALE_OPTIONS:
            values[key] = _scale(where, value)
        elif key == "self_start_s":
            values[key] = _number(where, value, 0.0, MAX_SELF_START_S)
        else:  # the jitter and the noises: >= 0
            values[key] = _number(where, value, 0.0, MAX_DELAY_S if "jitter" in key else 1e4)
    return RobotSettings(**values)


class DelayedCommands:
    """The commands sent but not yet applied, for one episode of one world.

    ``send(targets, now)`` queues the actuator targets decided at physics step ``now``, to take
    effect ``delay`` later (rounded to a physics step; jittered per command); ``advance_read(n)``
    runs ``n`` physics steps, applying each command at its step, and reads the state as
    ``SwingWorld.advance_read`` does. ``pending()`` is what is in flight."""

    def __init__(self, world, settings: RobotSettings, rng, physics_dt: float, delay_s=None):
        self.world = world
        self.settings = settings
        self.delay_s = settings.action_delay_s if delay_s is None else delay_s  # the episode's
        self.rng = rng
        self.dt = physics_dt
        self._queue: deque[tuple[int, tuple[float, float, float]]] = deque()
        self._last_due = 0

    def delay_steps(self) -> int:
        """The physics steps the next command waits (a jitter draw from the RNG if jittered)."""
        s = self.settings
        delay = self.delay_s
        if s.delay_jitter_s > 0.0:
            if s.delay_jitter == "normal":
                delay += s.delay_jitter_s * float(self.rng.standard_normal())
            else:
                delay += s.delay_jitter_s * float(self.rng.uniform(-1.0, 1.0))
            delay = min(max(delay, 0.0), MAX_DELAY_S)
        return round(delay / self.dt)

    def send(self, targets: tuple[float, float, float], now: int) -> None:
        due = max(now + self.delay_steps(), self._last_due)  # in order, never overtaking
        self._last_due = due
        if due <= now and not self._queue:
            self.world.set_targets(*targets)
        else:
            self._queue.append((due, targets))

    def pending(self) -> list[tuple[float, float, float]]:
        return [targets for _, targets in self._queue]

    def advance_read(self, steps: int):
        world, queue = self.world, self._queue
        end = world.steps + steps
        while queue and queue[0][0] < end:  # one due at the end waits for the next decision
            due, targets = queue[0]
            if due > world.steps:
                world.advance(due - world.steps)
            world.set_targets(*targets)
            queue.popleft()
        return world.advance_read(end - world.steps)


def episode_commands(env, settings: RobotSettings) -> DelayedCommands:
    """The command queue of ``env``'s new episode: a delay range draws the episode's delay
    (from the env's RNG), and the state that knows what is in flight is told it."""
    delay = settings.draw_delay(env.np_random)
    if delay is not None and env._in_flight is not None:
        env._in_flight.tell(delay)
    return DelayedCommands(env.world, settings, env.np_random, env.physics_dt, delay)


def sensed(settings: RobotSettings, rng, angle: float, w: float) -> tuple[float, float]:
    """The angle and rate with the robot's sensor noise (Gaussian, from the env's RNG)."""
    noise = rng.standard_normal(2)
    angle += math.radians(settings.angle_noise_deg) * float(noise[0])
    return angle, w + math.radians(settings.rate_noise_deg_s) * float(noise[1])


def self_start_actions(seconds: float, decision_dt: float, omega: float) -> list[int]:
    """The self-start's commands, one a decision: extended (1) for half a period of the
    model's small oscillation (pi / omega, in whole decisions), seated (0) for the next half,
    and so on for ``seconds``. Open loop: a lean moves the swing's centre by 1.2 deg, and
    each switch at a turning point adds about that to the amplitude, whatever the noise."""
    half = max(1, round(math.pi / omega / decision_dt))
    return [1 - (i // half) % 2 for i in range(round(seconds / decision_dt))]


def starts_at_rest(env) -> bool:
    """Whether ``env``'s default start is at rest, within `SELF_START_BELOW_DEG` (the seated
    default; a standing swing's 30 deg push needs no self-start)."""
    return abs(env.initial_push_deg) + env.initial_noise_deg < SELF_START_BELOW_DEG


def self_starts(env) -> bool:
    """Whether ``env``'s episodes run the self-start: from a default start at rest, not from
    exploring starts (already swinging)."""
    return starts_at_rest(env) and not env.random_start


def self_start(env, settings: RobotSettings) -> int:
    """Run ``env``'s self-start (`self_start_actions`) through its command queue, one command
    a decision, as the robot sends them, where `self_starts`; returns the decisions it took."""
    if not self_starts(env):
        return 0
    actions = self_start_actions(settings.self_start_s, env.decision_dt, env._omega0)
    world, commands, flight = env.world, env._commands, env._in_flight
    for action in actions:
        targets = env._action_targets[action]
        if commands is None:
            world.set_targets(*targets)
            world.advance_read(env.substeps)
        else:
            commands.send(targets, world.steps)
            commands.advance_read(env.substeps)
        if flight is not None:
            flight.push(action)
    return len(actions)


# --- a state that knows what is in flight ------------------------------------------------------
# ``SwingEnv(in_flight=...)`` (envs/ROBOT.md says which works how well):
# * "none": the observation as it always was;
# * "predicted" (phase observation): the phase advanced by omega * action_delay_s, where the
#   swing will be when a command sent now lands, measured from the centre of the posture the
#   robot's last command asks for, and that posture rather than the one it is in (seed 002's
#   states "right before the movement is supposed to change"); the table keeps its size;
# * "history": the last k = ceil(action_delay_s / decision_dt) commands, oldest first, appended
#   to a Box observation (each action / (n_actions - 1), 0 to 1) or folded into a discrete or
#   phase state (state * n_actions^k + sum(a_i * n_actions^i)).
# With hold_until_change, a step that changes the command lasts until that command lands (at
# least ceil(delay / decision_dt) decisions), so its reward holds what the command did.
# The exported controller keeps the same history itself (swingmaze_controller: ``reset()`` at an
# episode's start, then ``act(observation)`` once per decision).
IN_FLIGHT = KINDS["swing"].options["in_flight"].choices  # ("none", "predicted", "history")


def in_flight_commands(delay_s: float, decision_dt: float) -> int:
    """k = ceil(delay / decision step): the commands a delay keeps in flight."""
    return max(0, math.ceil(delay_s / decision_dt - 1e-9))


class InFlight:
    """The commands the policy has sent, as far back as its state needs them (the module's
    ``in_flight`` notes): ``push(action)`` once per decision, ``reset()`` per episode."""

    def __init__(
        self,
        kind: str,
        delay_s: float,
        decision_dt: float,
        n_actions: int,
        omega,
        max_delay_s: float | None = None,
    ):
        self.kind = kind
        self.n = n_actions
        self.decision_dt, self.omega = decision_dt, omega
        longest = delay_s if max_delay_s is None else max_delay_s  # a drawn delay's range top
        self.k = in_flight_commands(longest, decision_dt) if kind == "history" else 1
        self.n_codes = n_actions**self.k if kind == "history" else 1
        self.tell(delay_s)
        self.delay_s, self.nominal_landing, self.nominal_shift = delay_s, self.landing, self.shift
        self.reset()

    def tell(self, delay_s: float) -> None:
        """The delay of this episode's commands: the decisions a command takes to land and
        the predicted state's phase shift (omega * delay)."""
        self.landing = max(1, in_flight_commands(delay_s, self.decision_dt))  # decisions to land
        self.shift = self.omega * delay_s if self.kind == "predicted" else 0.0

    def reset(self) -> None:
        self.sent: deque[int] = deque([0] * self.k, maxlen=self.k)  # the start: action 0

    def push(self, action: int) -> None:
        if self.k:
            self.sent.append(action)

    @property
    def last(self) -> int:
        return self.sent[-1] if self.k else 0

    def code(self) -> int:
        """The history as one number, oldest command first: sum(a_i * n^i)."""
        return sum(a * self.n**i for i, a in enumerate(self.sent))

    def values(self) -> list[float]:
        """The history as Box entries, oldest first, each 0 to 1."""
        return [a / (self.n - 1) for a in self.sent]


def widen_space(space, flight: InFlight):
    """The observation space with room for the commands in flight: k more Box entries (0 to
    1), or n_actions^k times the states."""
    from gymnasium import spaces

    if flight.kind != "history":
        return space
    if isinstance(space, spaces.Box):
        low = np.concatenate([space.low, np.zeros(flight.k, dtype=np.float32)])
        high = np.concatenate([space.high, np.ones(flight.k, dtype=np.float32)])
        return spaces.Box(low, high, dtype=np.float32)
    return spaces.Discrete(int(space.n) * flight.n_codes)


def with_history(obs, flight: InFlight):
    """An observation with the commands in flight: appended to a Box, folded into a state."""
    if isinstance(obs, np.ndarray):
        return np.concatenate([obs, np.array(flight.values(), dtype=np.float32)])
    return obs * flight.n_codes + flight.code()
