"""Reference pumping controllers for the swing, and the evaluator that scores a policy by them.

The controllers are the classic bang-bang strategies (seed 002; issue 6):

* rotational (seated): lean back with the legs out for the half swing that goes forward, sit
  upright with the legs down for the one that goes back, switching ``lead_s`` before each turning
  point (the study found 0.25 s before the peak best on the robot);
* parametric (standing): stand up through the bottom of the swing and crouch at its ends,
  each move centred on its moment (the stand-up takes 0.52 s, so it starts 0.26 s early);
* combined: both at once.

For a robot whose commands land late (issue 35), ``ReferenceController(mode, delay_s=d)`` or
``delay_aware_policy(mode, d)`` is the delay-aware variant (acts early by ``d``, measures from
the posture it last asked for; ``reset()`` per episode); ``reference_amplitude`` uses it in any
world with ``action_delay_s`` (or a robot profile's), so ``amplitude_ratio`` is against it there.

They act on the Box observation ``[angle, angular_velocity, *posture]`` only. The phase of the
swing comes from the angle and rate, measured from where the swing would hang at rest in the
current posture (a lean moves that by about a degree, as much as a small swing's amplitude).

**Amplitude**, as every number here reports it: the mean, over the half swings that end in the
last ``window_s`` seconds (default 10 s, about eight half swings) of one episode, of half the
angle between two consecutive turning points of the swing. Turning points are where the swing's
angular velocity changes sign, ignoring reversals smaller than 0.1 deg. Half the peak-to-peak
angle does not move when the robot's posture shifts the swing's centre. An episode that ends
over the top (``max_angle_deg``) scores that angle.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from envs import REWARD_OPTIONS, TRAINING_ONLY_OPTIONS
from envs.kinds import ROBOT_OPTIONS, SCALE_OPTIONS
from envs.swing.env import EVAL_SECONDS, SwingEnv
from envs.swing.geometry import resting_angle, small_oscillation_omega
from envs.swing.params import KNEE_RANGE, LEAN_RANGE, LIFT_SPEED, LIFT_STROKE, MODES, POSTURE_NAMES
from envs.swing.robot import robot_settings

ROTATIONAL_LEAD_S = 0.25  # s, the study's best kick time before the peak
# Half the stand-up time: the move then straddles the bottom (and the crouch the turning point).
PARAMETRIC_LEAD_S = 0.5 * LIFT_STROKE / LIFT_SPEED
# Below this estimated amplitude the phase means nothing; the rotational controller then moves
# to the other posture (a seated robot leans back), which starts the swing from rest.
START_AMPLITUDE = math.radians(0.01)
AMPLITUDE_WINDOW_S = 10.0


class ReferenceController:
    """``policy(obs) -> action`` for ``SwingEnv``'s Box observation in ``mode``.

    ``delay_s`` > 0 is the delay-aware variant for a robot whose commands take effect
    ``delay_s`` late (``action_delay_s``): it acts early by the known delay (each lead grows by
    it), and it measures the swing from the centre of the posture it last asked for, not the
    one the robot is still in (leaning back moves the centre by 1.2 deg, which a controller
    acting late otherwise takes for a swing of its own); it remembers that command, so
    ``reset()`` it at the start of each episode. ``delay_s=0`` is the reference controller as
    it always was, stateless. (``decision_dt`` is kept for reports.)"""

    def __init__(
        self,
        mode: str,
        lead_s: float = ROTATIONAL_LEAD_S,
        lift_lead_s: float = PARAMETRIC_LEAD_S,
        omega: float | None = None,
        delay_s: float = 0.0,
        decision_dt: float = 0.05,
    ):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, not {mode!r}")
        if not 0.0 <= delay_s <= 1.0 or decision_dt <= 0.0:
            raise ValueError(f"need 0 <= delay_s <= 1, decision_dt > 0: {delay_s}, {decision_dt}")
        self.mode = mode
        self.delay_s = float(delay_s)
        self.decision_dt = float(decision_dt)
        self.lead_s = lead_s + self.delay_s
        self.lift_lead_s = lift_lead_s + self.delay_s
        self.omega = small_oscillation_omega() if omega is None else omega
        self._names = POSTURE_NAMES[mode]
        self.reset()

    def reset(self) -> None:
        """A new episode: the robot starts seated and lowered (action 0)."""
        self._last = 0

    def settings(self) -> dict[str, Any]:
        """The controller's settings, for reports."""
        out: dict[str, Any] = {"controller": f"bang-bang {self.mode}", "omega": self.omega}
        if self.delay_s:
            out["controller"] += ", delay-aware"
            out["delay_s"] = self.delay_s
        if self.mode != "parametric":
            out["lead_s"] = self.lead_s
        if self.mode != "rotational":
            out["lift_lead_s"] = self.lift_lead_s
        return out

    def __call__(self, obs) -> int:
        obs = np.asarray(obs, dtype=float)
        if obs.shape != (2 + len(self._names),):
            raise ValueError(f"expected a Box observation of {self.mode!r}, got {obs!r}")
        # Python floats: the same doubles as numpy's, and several times faster to compute with.
        angle, rate, *values = obs.tolist()
        posture = dict(zip(self._names, values, strict=True))
        if self.delay_s:  # the posture last asked for, which the robot is moving to
            extended = self._last % 2 if self.mode == "combined" else self._last
            raised = self._last // 2 if self.mode == "combined" else self._last
            posture = {
                "lean": float(extended if self.mode != "parametric" else 0),
                "knee": float(extended if self.mode != "parametric" else 0),
                "lift": float(raised if self.mode != "rotational" else 0),
            }
        lean = posture.get("lean", 0.0) * LEAN_RANGE
        knee = posture.get("knee", 0.0) * KNEE_RANGE
        lift = posture.get("lift", 0.0) * LIFT_STROKE
        # Phase p with angle - centre = A cos p and rate = -A w sin p.
        offset = angle - resting_angle(lean, knee, lift)
        phase = math.atan2(-rate / self.omega, offset)
        small = math.hypot(offset, rate / self.omega) < START_AMPLITUDE

        extended = 0
        if self.mode != "parametric":
            if small:
                extended = 1 if posture["lean"] < 0.5 else 0
            else:
                # Extended while the swing will be moving forward lead_s from now.
                extended = int(-math.sin(phase + self.omega * self.lead_s) > 0.0)
        raised = 0
        if self.mode != "rotational":
            # Raised while the swing will be moving away from the bottom lift_lead_s from now:
            # angle * rate = -(A^2 w / 2) sin 2p > 0.
            raised = int(math.sin(2.0 * (phase + self.omega * self.lift_lead_s)) < 0.0)
        if self.mode == "rotational":
            action = extended
        elif self.mode == "parametric":
            action = raised
        else:
            action = extended + 2 * raised
        self._last = action
        return action


def rotational_policy(obs) -> int:
    """The rotational reference controller with its default settings."""
    return _DEFAULT["rotational"](obs)


def parametric_policy(obs) -> int:
    """The parametric reference controller with its default settings."""
    return _DEFAULT["parametric"](obs)


def combined_policy(obs) -> int:
    """The combined reference controller with its default settings."""
    return _DEFAULT["combined"](obs)


def delay_aware_policy(mode: str, delay_s: float, decision_dt: float = 0.05) -> ReferenceController:
    """The delay-aware reference controller of ``mode`` for commands applied ``delay_s`` late
    (issue 35's strong baseline; ``reset()`` it at each episode's start)."""
    return ReferenceController(mode, delay_s=delay_s, decision_dt=decision_dt)


def world_delay_s(env_kwargs: dict[str, Any]) -> float:
    """The command delay (s) of the world built from ``env_kwargs``: its ``action_delay_s``,
    or its robot profile's (0 for the ideal robot)."""
    robot = {k: env_kwargs[k] for k in ROBOT_OPTIONS if k in env_kwargs}
    return robot_settings(robot).nominal_delay_s if robot else 0.0


_DEFAULT = {mode: ReferenceController(mode) for mode in MODES}
REFERENCE_POLICIES: dict[str, Callable[[Any], int]] = {
    "rotational": rotational_policy,
    "parametric": parametric_policy,
    "combined": combined_policy,
}


def settled_amplitude_deg(
    half_swings: list[tuple[float, float]], end_time: float, window_s: float = AMPLITUDE_WINDOW_S
) -> float:
    """Mean amplitude (deg) of the half swings (time, amplitude rad) that end in the last
    ``window_s`` seconds before ``end_time``; 0 if none does."""
    recent = [a for t, a in half_swings if t >= end_time - window_s - 1e-9]
    return math.degrees(sum(recent) / len(recent)) if recent else 0.0


def rollout(
    policy: Callable[[Any], Any],
    mode: str,
    seed: int = 0,
    window_s: float = AMPLITUDE_WINDOW_S,
    **env_kwargs: Any,
) -> dict[str, Any]:
    """One deterministic episode of ``policy`` from the env's default start (``reset(seed)``).

    Returns ``amplitude_deg`` (see the module docstring), ``max_amplitude_deg`` (largest half
    swing), ``episode_return`` (J), ``steps``, ``seconds`` (simulated), ``over_the_top`` and
    ``half_swings`` (the episode's (time s, amplitude rad) pairs).
    """
    env = SwingEnv(mode=mode, **env_kwargs)
    obs, _ = env.reset(seed=seed)
    if callable(getattr(policy, "reset", None)):  # a controller that keeps a history
        policy.reset()
    episode_return = 0.0
    steps = 0
    over = False
    while True:
        action = policy(obs)
        obs, reward, terminated, truncated, info = env.step(int(np.asarray(action).item()))
        episode_return += reward
        steps += 1
        if terminated or truncated:
            over = bool(info["over_the_top"])
            break
    world = env.world
    assert world is not None
    swings = world.half_swings()
    if over:
        amplitude = math.degrees(env.max_angle) if env.max_angle is not None else 180.0
    else:
        amplitude = settled_amplitude_deg(swings, world.time, window_s)
    return {
        "amplitude_deg": amplitude,
        "max_amplitude_deg": max((math.degrees(a) for _, a in swings), default=0.0),
        "episode_return": episode_return,
        "steps": steps,
        "seconds": world.time,
        "over_the_top": over,
        "half_swings": swings,
    }


_REFERENCE_CACHE: dict[str, dict[str, Any]] = {}


def judged_kwargs(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The env options a policy is judged with: training-only ones (exploring starts) and reward
    shaping dropped, as `envs.make_for_evaluation` drops them, and the episode as long as
    ``eval_seconds`` (default ``EVAL_SECONDS``), whatever length the training episodes have.
    A model-error range (``mass_scale=[0.9, 1.1]``, or a robot profile's) is domain
    randomization, for training: the judge's body is the range's middle (envs/ROBOT.md)."""
    dropped = TRAINING_ONLY_OPTIONS + REWARD_OPTIONS
    judged = {k: v for k, v in env_kwargs.items() if k not in dropped}
    judged["episode_seconds"] = judged.pop("eval_seconds", EVAL_SECONDS)
    robot = {k: judged[k] for k in ROBOT_OPTIONS if k in judged}
    if robot:
        settings = robot_settings(robot)
        for name in SCALE_OPTIONS:
            value = getattr(settings, name)
            if isinstance(value, tuple):
                judged[name] = (value[0] + value[1]) / 2
        if isinstance(settings.action_delay_s, tuple):  # a drawn delay: judged on the middle
            judged["action_delay_s"] = settings.nominal_delay_s
    return judged


def reference_amplitude(
    mode: str,
    lead_s: float = ROTATIONAL_LEAD_S,
    lift_lead_s: float = PARAMETRIC_LEAD_S,
    seed: int = 0,
    window_s: float = AMPLITUDE_WINDOW_S,
    delay_aware: bool = True,
    **env_kwargs: Any,
) -> dict[str, Any]:
    """The settled amplitude of the reference controller of ``mode`` in the env built from
    ``env_kwargs`` (its observation is always the Box one; a discrete learner's env kwargs can be
    passed as they are). In a world whose commands are applied late (``action_delay_s``, or
    ``robot="nao"``'s), the delay-aware controller for that delay unless ``delay_aware=False``.

    Returns ``reference_amplitude_deg`` with the controller's settings (``controller``,
    ``omega``, ``lead_s`` and/or ``lift_lead_s``), ``mode``, ``seed``, ``window_s``,
    ``episode_return``, ``over_the_top`` and the ``env`` kwargs it ran with.
    """
    # The controller reads the Box observation and decides every decision_dt.
    discrete_only = ("observation", "grid", "phase_bins", "hold_until_change", "in_flight")
    env_kwargs = {k: v for k, v in judged_kwargs(env_kwargs).items() if k not in discrete_only}
    env_kwargs.pop("render_mode", None)
    delay_s = world_delay_s(env_kwargs) if delay_aware else 0.0
    key = repr((mode, lead_s, lift_lead_s, seed, window_s, delay_s, sorted(env_kwargs.items())))
    if key not in _REFERENCE_CACHE:
        controller = ReferenceController(
            mode,
            lead_s=lead_s,
            lift_lead_s=lift_lead_s,
            delay_s=delay_s,
            decision_dt=env_kwargs.get("decision_dt", 0.05),
        )
        result = rollout(controller, mode, seed=seed, window_s=window_s, **env_kwargs)
        _REFERENCE_CACHE[key] = {
            "reference_amplitude_deg": result["amplitude_deg"],
            "mode": mode,
            **controller.settings(),
            "seed": seed,
            "window_s": window_s,
            "episode_return": result["episode_return"],
            "over_the_top": result["over_the_top"],
            "env": dict(env_kwargs),
        }
    return dict(_REFERENCE_CACHE[key])


def evaluate_swing_policy(
    policy: Callable[[Any], Any],
    mode: str,
    seed: int = 0,
    window_s: float = AMPLITUDE_WINDOW_S,
    **env_kwargs: Any,
) -> dict[str, Any]:
    """Score ``policy(obs) -> action`` on the swing against the reference controller.

    One deterministic episode from the env's default start (``reset(seed=seed)``) in the env
    built from ``mode`` and ``env_kwargs`` (``observation="discrete"`` for a tabular policy).
    Returns ``amplitude_deg``, ``reference_amplitude_deg``, ``amplitude_ratio`` (the first over
    the second; 0 if the reference does not swing), ``mean_reward`` (the mean episode return, J:
    here the one episode's), ``max_amplitude_deg``, ``over_the_top`` and ``seconds``.
    """
    env_kwargs = judged_kwargs(env_kwargs)
    result = rollout(policy, mode, seed=seed, window_s=window_s, **env_kwargs)
    reference = reference_amplitude(mode, seed=seed, window_s=window_s, **env_kwargs)
    ref = reference["reference_amplitude_deg"]
    return {
        "amplitude_deg": result["amplitude_deg"],
        "reference_amplitude_deg": ref,
        "amplitude_ratio": result["amplitude_deg"] / ref if ref > 0 else 0.0,
        "mean_reward": result["episode_return"],
        "max_amplitude_deg": result["max_amplitude_deg"],
        "over_the_top": result["over_the_top"],
        "seconds": result["seconds"],
    }


def evaluator(world) -> Callable[[Any], dict]:
    """The swing's: the amplitude of one deterministic episode against its reference pumping
    controller, `mean_reward` reported as `mean_return` (the entry point `SwingEnv` declares)."""
    kwargs = dict(world.spec.kwargs)

    def evaluate_swing(policy) -> dict:
        metrics = evaluate_swing_policy(policy, **kwargs)
        metrics["mean_return"] = metrics.pop("mean_reward")
        return metrics

    return evaluate_swing


def optimum(world) -> dict:
    """The swing's optimum: the reference controller's amplitude (`evaluate.py --optimum`)."""
    return reference_amplitude(**world.spec.kwargs)
