"""The swing's discretizations and phase features: the rules themselves (`discrete_state`,
`phase_state`, `phase_harmonics`, `grid_bin`: pure functions of the swing's angle and rate), and
the controller's reading of them from `policy.json` (`discretize`, `harmonics`).

The rules are written once, here, in the numpy-only controller: `SwingEnv` computes its
observations with these very functions (envs/swing/observing.py), so the exported policy and
the trained one discretize alike by construction; tests/test_export.py checks that the rule an
export writes (its bins, half-ranges, centres, omega) gives the env's states."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from swingmaze_controller.errors import ControllerError, _is_int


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


def phase_harmonics(offset: float, angular_velocity: float, omega: float) -> list[float]:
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


def grid_bin(value: float, half_range: float, n: int) -> int:
    """Index of ``value`` among ``n`` equal bins over [-half_range, half_range], clipped (before
    int(), which a huge value would overflow; the same bin as clipping after)."""
    return int(min(max((value + half_range) / (2 * half_range) * n, 0.0), n - 1))


def _check_discretization(d: Any, n: int, where: Path) -> None:
    kind = d.get("kind") if isinstance(d, dict) else None
    if kind == "signs":
        expected = 4
    elif kind == "grid":
        try:
            sizes = [d[q]["bins"] for q in ("angle", "angular_velocity")]
            halves = [float(d[q]["half_range"]) for q in ("angle", "angular_velocity")]
        except (KeyError, TypeError, ValueError, OverflowError):
            raise ControllerError(
                f"{where}: grid discretization needs bins and half_range"
            ) from None
        if not all(_is_int(s) for s in sizes):
            raise ControllerError(f"{where}: grid bins must be whole numbers")
        if min(sizes) < 1 or not all(math.isfinite(h) and h > 0 for h in halves):
            raise ControllerError(f"{where}: grid bins must be >= 1 and half_range finite, > 0")
        expected = sizes[0] * sizes[1]
    elif kind == "phase":
        expected = _check_phase(d, where)
    else:
        raise ControllerError(f"{where}: unknown discretization {kind!r} (signs, grid, phase)")
    if expected != n:
        raise ControllerError(f"{where}: the discretization gives {expected} states, table {n}")


def _check_phase(d: dict, where: Path) -> int:
    """A phase discretization's number of states (bins x postures), or ControllerError."""
    bins = d.get("bins")
    if not _is_int(bins) or bins < 1:
        raise ControllerError(f"{where}: phase bins must be a whole number >= 1")
    return int(bins) * _check_phase_rule(d, where, "phase discretization")


def _check_phase_rule(d: Any, where: Path, what: str) -> int:
    """The number of postures of a phase rule (omega, centres, posture entries), or
    ControllerError."""
    try:
        omega = float(d["omega"])
        centres = [float(c) for c in d["centres"]]
        posture = [(p["index"], float(p["threshold"]), p["weight"]) for p in d["posture"]]
    except (KeyError, TypeError, ValueError, OverflowError):
        raise ControllerError(f"{where}: {what} needs omega, centres and posture") from None
    numbers = [omega, *centres, *(t for _, t, _ in posture)]
    if not all(math.isfinite(x) for x in numbers) or omega <= 0:
        raise ControllerError(f"{where}: {what}: omega must be > 0, all numbers finite")
    if not centres or not all(_is_int(i) and i >= 2 and _is_int(w) and w >= 1
                              for i, _, w in posture):  # fmt: skip
        raise ControllerError(f"{where}: {what}: posture entries need an index >= 2 and a weight")
    if sum(w for _, _, w in posture) >= len(centres):
        raise ControllerError(f"{where}: {what}: posture indices past the {len(centres)} centres")
    return len(centres)


def _phase_plane(d: dict, angle: float, values: list[float]) -> tuple[float, int]:
    """The angle from the posture's centre and the posture's index, by a phase rule `d`."""
    posture = sum(
        int(p["weight"]) for p in d["posture"] if values[p["index"]] > float(p["threshold"])
    )
    return angle - float(d["centres"][posture]), posture


def harmonics(d: dict, row: list[float]) -> list[float]:
    """The swing's `harmonics` observation from a raw [angle, angular velocity, *posture]
    vector: `phase_harmonics` [cos p, sin p, cos 2p, sin 2p], p the phase, then the posture."""
    angle = (row[0] + math.pi) % (2 * math.pi) - math.pi
    offset, _ = _phase_plane(d, angle, row)
    return phase_harmonics(offset, row[1], float(d["omega"])) + row[2:]


def discretize(
    d: dict, angle: float, angular_velocity: float, values: list[float] | None = None
) -> int:
    """The swing's discrete state by the rule `d` (`discrete_state`, the `grid` option and
    the `phase` observation, which also reads the posture entries of the raw `values`);
    ControllerError for NaN or infinite values, which have no state."""
    if not (math.isfinite(angle) and math.isfinite(angular_velocity)):
        raise ControllerError(
            f"angle {angle!r}, angular velocity {angular_velocity!r}: NaN or infinite"
        )
    angle = (angle + math.pi) % (2 * math.pi) - math.pi
    if d["kind"] == "phase":
        offset, posture = _phase_plane(d, angle, values or [])
        phase = phase_state(offset, angular_velocity, float(d["omega"]), int(d["bins"]))
        return phase * len(d["centres"]) + posture
    if d["kind"] == "signs":  # 0 (+, +), 1 (+, -), 2 (-, -), 3 (-, +); zero counts as positive
        return discrete_state(angle, angular_velocity)
    bins = []
    for quantity, value in (("angle", angle), ("angular_velocity", angular_velocity)):
        bins.append(grid_bin(value, float(d[quantity]["half_range"]), int(d[quantity]["bins"])))
    return bins[0] * int(d["angular_velocity"]["bins"]) + bins[1]
