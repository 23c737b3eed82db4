"""``SwingEnv``'s observations (``observation=``): the spaces and what the env reads from the
swing's state for each, with the robot's sensor noise (``envs/swing/robot.py``) and the commands
in flight. ``SwingObservations`` holds the env's observing methods; the states and features
themselves are the pure functions of ``swingmaze_controller/swing.py``, the one copy of the
rules, which the exported controller applies too."""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from envs.kinds import KINDS
from envs.swing.chipmunk import _W
from envs.swing.params import LEAN_RANGE, LIFT_STROKE
from envs.swing.robot import sensed, with_history
from envs.swing.world import SwingWorld
from swingmaze_controller.swing import discrete_state, grid_bin, phase_harmonics, phase_state

# The study's four states (seed 002, section 2.4.1), in its order, which is also the order in
# which a swing passes through them.
DISCRETE_STATES = (
    "positive angle, positive velocity",
    "positive angle, negative velocity",
    "negative angle, negative velocity",
    "negative angle, positive velocity",
)
MAX_ANGULAR_VELOCITY = 20.0  # rad/s, the Box bound (over the top from 90 deg needs ~4 rad/s)
OBSERVATIONS = KINDS["swing"].options["observation"].choices  # box, discrete, phase, harmonics
# The phase observation's posture: the sum of the weights of the actuators past half their range
# (lean: extended, lift: raised), which is the index of the action with that posture.
PHASE_POSTURE_WEIGHTS = {
    "rotational": {"lean": 1},
    "parametric": {"lift": 1},
    "combined": {"lean": 1, "lift": 2},
}


def observation_space(
    observation: str, n_postures: int, phase_bins: int, n_actions: int, grid: tuple | None
) -> spaces.Space:
    """The space of ``observation`` (before the commands in flight widen it, robot.py)."""
    n = n_postures
    if observation == "box":
        low = np.array([-math.pi, -MAX_ANGULAR_VELOCITY] + [0.0] * n, dtype=np.float32)
        high = np.array([math.pi, MAX_ANGULAR_VELOCITY] + [1.0] * n, dtype=np.float32)
        return spaces.Box(low, high, dtype=np.float32)
    if observation == "harmonics":
        low = np.array([-1.0] * 4 + [0.0] * n, dtype=np.float32)
        high = np.array([1.0] * 4 + [1.0] * n, dtype=np.float32)
        return spaces.Box(low, high, dtype=np.float32)
    if observation == "phase":
        return spaces.Discrete(phase_bins * n_actions)
    return spaces.Discrete(4) if grid is None else spaces.Discrete(grid[0] * grid[1])

class SwingObservations:
    """The observing half of ``SwingEnv`` (a mixin: it reads the env's settings and world): the
    swing's state for tests and controllers, and each decision's observation."""

    # --- state, for tests and controllers -------------------------------------------------------
    @property
    def angle(self) -> float:
        """Swing angle, rad."""
        return self._world.angle

    @property
    def angular_velocity(self) -> float:
        """Swing angular velocity, rad/s."""
        return self._world.angular_velocity

    def energy(self) -> float:
        """Total mechanical energy, J."""
        return self._world.energy()

    def posture(self) -> dict[str, float]:
        """Actuator positions: lean and knee in rad, lift in m."""
        w = self._world
        return {"lean": w.lean, "knee": w.knee, "lift": w.lift}

    def amplitude_deg(self) -> float:
        """The latest half swing's amplitude, deg (0 before two turning points)."""
        ex = self._world.extremes
        return math.degrees(abs(ex[-1][1] - ex[-2][1]) / 2) if len(ex) > 1 else 0.0

    @property
    def _world(self) -> SwingWorld:
        if self.world is None:
            raise RuntimeError("call reset() first")
        return self.world

    # --- observations ---------------------------------------------------------------------------
    def _observe_with_history(self, state: list[float] | None = None):
        return with_history(self._observe_now(state), self._in_flight)

    def _observe(self, state: list[float] | None = None):
        world = self._world
        if state is None:
            state = world.read_state()
        rod = self._rod_angle
        # Keep the angle in [-pi, pi) when the swing may loop over the top.
        angle = (state[rod] + math.pi) % (2 * math.pi) - math.pi
        w = state[rod + _W]
        if self.robot is not None and self.robot.noisy:  # what the robot's sensors read
            angle, w = sensed(self.robot, self.np_random, angle, w)
        seat = self._seat_angle
        if self.observation == "phase":
            posture = self._posture_index(state[seat] - state[rod], world.lift)
            offset = angle - self.phase_centres[posture]
            flight = self._in_flight
            if flight is not None and flight.kind == "predicted":  # when a command sent lands
                offset = angle - self.phase_centres[flight.last]  # about the posture asked for
                bin_ = phase_state(offset, w, self._omega0, self.phase_bins, flight.shift)
                return bin_ * self._n_actions + flight.last
            return phase_state(offset, w, self._omega0, self.phase_bins) * self._n_actions + posture
        if self.observation == "harmonics":
            posture = self._posture_index(state[seat] - state[rod], world.lift)
            features = phase_harmonics(angle - self.phase_centres[posture], w, self._omega0)
            return np.array(features + self._posture_values(state), dtype=np.float32)
        if self.observation == "discrete":
            if self.grid is None:
                return discrete_state(angle, w)
            n_angle, n_velocity = self.grid
            i = grid_bin(angle, self.grid_angle, n_angle)
            j = grid_bin(w, self.grid_angle * self._omega0, n_velocity)
            return i * n_velocity + j
        # Clipped by comparisons: the same floats as min/max, faster (envs/SWING.md).
        top = MAX_ANGULAR_VELOCITY
        values = [angle, top if w > top else (-top if w < -top else w)]
        return np.array(values + self._posture_values(state), dtype=np.float32)

    def _posture_values(self, state: list[float]) -> list[float]:
        """The actuator positions, each from 0 (seated, lowered) to 1 (extended, raised)."""
        seat, shank, rod = self._seat_angle, self._shank_angle, self._rod_angle
        values = []
        for name, scale in self._posture_scales:
            if name == "lean":  # as SwingWorld.lean and .knee, from the state just read
                value = (state[seat] - state[rod]) / scale
            elif name == "knee":
                value = (state[shank] - state[seat]) / scale
            else:
                value = self._world.lift / scale
            values.append(0.0 if value < 0.0 else (1.0 if value > 1.0 else value))
        return values

    def _posture_index(self, lean: float, lift: float) -> int:
        """The action whose posture is nearest the robot's (`PHASE_POSTURE_WEIGHTS`): extended
        if leaning back more than half the range, raised if lifted more than half the stroke."""
        weights = PHASE_POSTURE_WEIGHTS[self.mode]
        extended = weights.get("lean", 0) if lean > LEAN_RANGE / 2 else 0
        return extended + (weights.get("lift", 0) if lift > LIFT_STROKE / 2 else 0)
