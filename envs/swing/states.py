"""The swing's discrete and phase states and its harmonic features: pure functions of the
swing's angle and rate, for ``SwingEnv``'s observations (``envs.swing.observing``)."""

from __future__ import annotations

import math

# The study's four states (seed 002, section 2.4.1), in its order, which is also the order in
# which a swing passes through them.
DISCRETE_STATES = (
    "positive angle, positive velocity",
    "positive angle, negative velocity",
    "negative angle, negative velocity",
    "negative angle, positive velocity",
)


def phase_state(
    offset: float, angular_velocity: float, omega: float, bins: int, shift: float = 0.0
) -> int:
    """The bin, of ``bins`` equal ones, of the swing's phase ``atan2(offset, rate / omega)``
    taken in [0, 2 pi): ``offset`` is the angle from where the swing hangs at rest in the current
    posture. Bin 0 starts where the swing passes its centre going forward, and the bins follow
    in the order the swing passes through them; with 4 bins they are the study's states.
    ``shift``: the phase that much later (rad; the swing's phase grows at omega)."""
    phase = (math.atan2(offset, angular_velocity / omega) + shift) % (2 * math.pi)
    return min(int(phase * bins / (2 * math.pi)), bins - 1)


def harmonics(offset: float, angular_velocity: float, omega: float) -> list[float]:
    """The swing's phase p = ``atan2(offset, rate / omega)`` (as `phase_state`) as its first two
    harmonics, ``[cos p, sin p, cos 2p, sin 2p]``; all 0 at rest. Switching a fixed time before
    each turning point (or each pass of the bottom) is the sign of a weighted sum of these (``a
    cos kp + b sin kp = R sin(kp + c)``), so a linear policy holds the reference controllers'
    families; like the phase states, it does not depend on the amplitude."""
    x, y = angular_velocity / omega, offset  # p = atan2(y, x)
    r = math.hypot(x, y)
    if r == 0.0:
        return [0.0] * 4
    c, s = x / r, y / r
    return [c, s, c * c - s * s, 2.0 * c * s]


def discrete_state(angle: float, angular_velocity: float) -> int:
    """The study's state: 0 (+angle, +velocity), 1 (+, -), 2 (-, -), 3 (-, +).

    The study does not say where zero belongs; here zero counts as positive for both.
    """
    if angle >= 0.0:
        return 0 if angular_velocity >= 0.0 else 1
    return 2 if angular_velocity < 0.0 else 3


def _bin(value: float, half_range: float, n: int) -> int:
    """Index of ``value`` among ``n`` equal bins over [-half_range, half_range], clipped."""
    i = int((value + half_range) / (2 * half_range) * n)
    return min(max(i, 0), n - 1)
