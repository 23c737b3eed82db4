"""The swing's discretizations and phase features, as the controller reads them from
`policy.json` (the same rules as envs/swing/env.py; tests check they agree)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from swingmaze_controller.errors import ControllerError, _is_int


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
    """The swing's `harmonics` observation (envs/swing/env.py) from a raw [angle, angular
    velocity, *posture] vector: [cos p, sin p, cos 2p, sin 2p, *posture], p the phase."""
    angle = (row[0] + math.pi) % (2 * math.pi) - math.pi
    offset, _ = _phase_plane(d, angle, row)
    x, y = row[1] / float(d["omega"]), offset
    r = math.hypot(x, y)
    if r == 0.0:
        return [0.0] * 4 + row[2:]
    c, s = x / r, y / r
    return [c, s, c * c - s * s, 2.0 * c * s, *row[2:]]


def discretize(
    d: dict, angle: float, angular_velocity: float, values: list[float] | None = None
) -> int:
    """The swing's discrete state (envs/swing/env.py: `discrete_state`, the `grid` option and
    the `phase` observation, which also reads the posture entries of the raw `values`);
    ControllerError for NaN or infinite values, which have no state."""
    if not (math.isfinite(angle) and math.isfinite(angular_velocity)):
        raise ControllerError(
            f"angle {angle!r}, angular velocity {angular_velocity!r}: NaN or infinite"
        )
    angle = (angle + math.pi) % (2 * math.pi) - math.pi
    if d["kind"] == "phase":
        offset, posture = _phase_plane(d, angle, values or [])
        phase = math.atan2(offset, angular_velocity / float(d["omega"])) % (2 * math.pi)
        bins = int(d["bins"])
        return min(int(phase * bins / (2 * math.pi)), bins - 1) * len(d["centres"]) + posture
    if d["kind"] == "signs":  # 0 (+, +), 1 (+, -), 2 (-, -), 3 (-, +); zero counts as positive
        if angle >= 0.0:
            return 0 if angular_velocity >= 0.0 else 1
        return 2 if angular_velocity < 0.0 else 3
    bins = []
    for quantity, value in (("angle", angle), ("angular_velocity", angular_velocity)):
        half, n = float(d[quantity]["half_range"]), int(d[quantity]["bins"])
        # Clipped before int(), which a huge value would overflow; the same bin as clipping after.
        bins.append(int(min(max((value + half) / (2 * half) * n, 0.0), n - 1)))
    return bins[0] * int(d["angular_velocity"]["bins"]) + bins[1]
