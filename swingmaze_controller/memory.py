"""The commands an exported swing policy has sent and the robot has not yet carried out.

A policy trained with ``in_flight`` (envs/swing/robot.py, issue 35) decides from a state that
knows what is in flight; on the robot only the controller knows, so it keeps that history
itself. `policy.json`'s ``observation.in_flight`` says what it keeps:

- ``{"kind": "predicted", "delay_s": d, "shift": omega * d}`` (a phase table): the state is the
  swing's phase, measured from the centre of the posture of the controller's own last command
  (not the posture the robot reports) and advanced by ``shift`` rad, times that posture;
- ``{"kind": "history", "commands": k, "delay_s": d}``: the controller's last k commands, oldest
  first, appended to a Box observation (each action / (n_actions - 1)) or folded into a table's
  state (state * n_actions^k + sum(a_i * n_actions^i)).

``"hold": true`` (a table trained with ``hold_until_change``) with ``"landing": L``: a new
command is held until it lands (L decisions), then until the state differs from the one at its
landing, as the training world held it; the greedy action is asked only where it was asked.

A robot whose delay differs from the one the policy was trained for (a measured, known
quantity, as a Smith predictor assumes) tells it at load: ``load(DIR, delay_s=0.3)``
(`CommandMemory.tell`); by default the controller keeps the trained one (``delay_s``).

The robot calls ``reset()`` at the start of an episode (the robot seated and lowered, action 0)
and ``act(observation)`` once per decision, with the observation as the world gives it
(a raw ``[angle, angular_velocity, *posture]`` vector); such a policy acts on one observation at
a time. An observation that already holds the history (the training world's own, with the
commands appended, or its state index) is taken as it is.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

import numpy as np

from swingmaze_controller.swing import discretize, harmonics, phase_state

KINDS = ("predicted", "history")
MAX_COMMANDS = 20  # 1 s of 0.05 s decisions: the robot model's longest delay
MAX_DELAY_S = 1.0  # the robot model's longest delay (envs/swing/robot.py)
DECISION_DT = 0.05  # Swing-v0's decision step, s, where the export does not name another


class CommandMemory:
    """The last commands of one controller, as ``observation.in_flight`` asks."""

    def __init__(self, spec: Any, n_actions: int, where, error: type[Exception]):
        if not isinstance(spec, dict) or spec.get("kind") not in KINDS:
            raise error(f"{where}: observation.in_flight: kind must be one of {', '.join(KINDS)}")
        self.kind = spec["kind"]
        self.n = n_actions
        if self.kind == "history":
            k = spec.get("commands")
            if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k <= MAX_COMMANDS:
                raise error(f"{where}: observation.in_flight.commands must be 0..{MAX_COMMANDS}")
            self.k, self.shift = k, 0.0
        else:
            shift = spec.get("shift")
            if isinstance(shift, bool) or not isinstance(shift, int | float):
                raise error(f"{where}: observation.in_flight.shift must be a number (rad)")
            if not math.isfinite(shift):
                raise error(f"{where}: observation.in_flight.shift must be finite")
            self.k, self.shift = 1, float(shift)
        self.n_codes = n_actions**self.k if self.kind == "history" else 1
        # A table trained holding each action until its state changed (hold_until_change):
        # a new command is held until it lands (`landing` decisions), then until the state
        # differs from the one at its landing, as the training world held it.
        self.hold = self.trained_hold = spec.get("hold", False) is True
        landing = spec.get("landing", 1)
        if isinstance(landing, bool) or not isinstance(landing, int) or not 1 <= landing <= 20:
            raise error(f"{where}: observation.in_flight.landing must be 1..20 decisions")
        self.landing = landing
        self.delay_s = spec.get("delay_s")
        self.error = error
        self.reset()

    def tell(self, delay_s: Any, meta: dict, where) -> None:
        """The robot's own delay, measured and told at deployment (``load(..., delay_s=d)``),
        in place of the one the policy was trained for: a predicted state shifts the phase by
        omega * d; a held command keeps the hold it was trained with (``landing``: holding
        ceil(d / decision_dt) instead cost standing tables up to half their swing at 300 ms,
        envs/ROBOT.md); a history of commands must keep its length (the policy's input or
        table is sized by it)."""
        if isinstance(delay_s, bool) or not isinstance(delay_s, int | float):
            raise self.error(f"{where}: delay_s={delay_s!r}: must be a number (s)")
        if not 0.0 <= delay_s <= MAX_DELAY_S:
            raise self.error(f"{where}: delay_s={delay_s!r}: must be in [0, {MAX_DELAY_S:g}] s")
        world = meta.get("world")
        options = world.get("env_kwargs") if isinstance(world, dict) else None
        decision_dt = (options or {}).get("decision_dt", DECISION_DT)
        if isinstance(decision_dt, bool) or not isinstance(decision_dt, int | float):
            raise self.error(f"{where}: world.env_kwargs.decision_dt must be a number")
        if not decision_dt > 0:
            raise self.error(f"{where}: world.env_kwargs.decision_dt must be positive")
        omega = (meta["observation"].get("discretization") or {}).get("omega")
        number = isinstance(omega, int | float) and not isinstance(omega, bool)
        if self.kind == "predicted" and not (number and math.isfinite(omega)):
            raise self.error(f"{where}: observation.discretization.omega must be a number")
        if self.kind == "history":
            if math.ceil(delay_s / decision_dt - 1e-9) != self.k:
                raise self.error(
                    f"{where}: delay_s={delay_s!r}: this policy keeps {self.k} commands, sized "
                    f"for delays up to {self.k * decision_dt:g} s; it cannot be told another"
                )
        else:
            self.shift = float(omega) * float(delay_s)
        self.delay_s = float(delay_s)
        self.reset()

    def reset(self) -> None:
        self.sent: deque[int] = deque([0] * self.k, maxlen=self.k)
        self._last = 0
        self._wait, self._reference = 0, None

    def held(self, state: int) -> bool:
        """Whether the training world would still hold the last command in ``state``."""
        if not self.hold:
            return False
        if self._wait:
            self._wait -= 1
            if not self._wait:
                self._reference = state
            return True
        if self._reference is not None and state == self._reference:
            return True
        self._reference = None
        return False

    def table_act(self, policy, obs: np.ndarray) -> int:
        state = self.table_state(policy, obs)
        if self.held(state):
            return self.remember(self._last)
        action = int(policy._act(np.int64(state)))  # the table's greedy action, or the net's
        if self.hold and action != self._last:
            self._wait = self.landing
        return self.remember(action)

    def remember(self, action: int) -> int:
        self._last = int(action)
        if self.k:
            self.sent.append(int(action))
        return int(action)

    @property
    def last(self) -> int:
        return self._last

    def code(self) -> int:
        return sum(a * self.n**i for i, a in enumerate(self.sent))

    def values(self) -> list[float]:
        return [a / (self.n - 1) for a in self.sent]

    # --- what act() does with it ----------------------------------------------------------------
    def table_state(self, policy, obs: np.ndarray) -> int:
        """The table's state for one observation: a state index as it is, or a raw vector's
        state with the history."""
        from swingmaze_controller import state_indices

        if obs.ndim == 0:
            return int(state_indices(obs.reshape(1), int(policy.observation["n"]))[0])
        d = policy.discretization
        if d is None or obs.ndim != 1 or obs.shape[0] < 2:
            raise self.error(
                f"observation of shape {list(obs.shape)}: a policy that keeps its commands acts on "
                "one state index or one raw [angle, angular_velocity, *posture] vector at a time"
            )
        row = obs.astype(np.float64).tolist()
        needs = 1 + max((p["index"] for p in d.get("posture", ())), default=1)
        if len(row) < needs or not all(math.isfinite(x) for x in row):
            raise self.error(f"observation {row!r}: needs {needs} finite values")
        if self.kind == "predicted":  # the phase when a command sent now lands
            angle = (row[0] + math.pi) % (2 * math.pi) - math.pi
            offset = angle - float(d["centres"][self.last])  # about the posture asked for
            phase = phase_state(offset, row[1], float(d["omega"]), int(d["bins"]), self.shift)
            return phase * len(d["centres"]) + self.last
        return discretize(d, row[0], row[1], row) * self.n_codes + self.code()

    def box(self, policy, obs: np.ndarray) -> np.ndarray:
        """A network's input for one observation: the world's own (history included) as it is,
        else the observation (raw, or its harmonics) with the history appended."""
        size = policy.obs_size
        if obs.ndim != 1:
            raise self.error(
                f"observation of shape {list(obs.shape)}: a policy that keeps its commands acts "
                "on one observation at a time"
            )
        if obs.shape[0] == size:
            return obs
        row = obs.astype(np.float64).tolist()
        if policy.features is not None and len(row) == size - self.k - 2:
            if not all(math.isfinite(x) for x in row):
                raise self.error(f"observation {row!r}: NaN or infinite")
            row = harmonics(policy.features, row)
        if len(row) != size - self.k:
            raise self.error(
                f"observation of {len(row)} values: expected {size - self.k} (the world's, "
                f"without the {self.k} commands this controller appends) or {size}"
            )
        return np.array(row + self.values(), dtype=np.float64)


class SelfStart:
    """Seed 002's self-start script, replayed by the controller (``observation.start``, from a
    policy trained with the world's ``self_start_s``, envs/swing/robot.py): for the first
    ``decisions`` decisions after ``reset()``, extended (1) for ``half_period`` decisions, then
    seated (0) for as many, and so on, whatever the observation; then the policy decides."""

    def __init__(self, spec: Any, where, error: type[Exception]):
        values = []
        for key, top in (("decisions", 1200), ("half_period", 1200)):
            value = spec.get(key) if isinstance(spec, dict) else None
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= top:
                raise error(f"{where}: observation.start.{key} must be a whole number 1..{top}")
            values.append(value)
        self.decisions, self.half_period = values
        self.reset()

    def reset(self) -> None:
        self.done = 0

    @property
    def running(self) -> bool:
        return self.done < self.decisions

    def next(self) -> int:
        action = 1 - (self.done // self.half_period) % 2
        self.done += 1
        return action
