"""The swing's picture: ``render_rgb(world)``, what ``SwingEnv.render()`` returns (numpy only;
``envs.swing.animation`` makes GIFs of it)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from envs.swing.params import (
    LEG_THICKNESS,
    LOWER_LEG_LENGTH,
    SEAT_WIDTH,
    SWING_LENGTH,
    THIGH_LENGTH,
    THIGH_THICKNESS,
    TORSO_DEPTH,
    TORSO_HEIGHT,
)

if TYPE_CHECKING:
    from envs.swing.world import SwingWorld


def render_rgb(world: SwingWorld, size: int = 400) -> np.ndarray:
    """A drawing of the swing and robot, ``(size, size, 3)`` uint8, with numpy only."""
    image = np.full((size, size, 3), 255, dtype=np.uint8)
    # The view: 4.4 m wide around the pivot, which sits near the top.
    scale = size / 4.4
    origin = (size / 2, size * 0.12)
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)

    def pixel(point) -> tuple[float, float]:
        return origin[0] + point[0] * scale, origin[1] - point[1] * scale

    def segment(a, b, width_m: float, colour: tuple[int, int, int]) -> None:
        (ax, ay), (bx, by) = pixel(a), pixel(b)
        dx, dy = bx - ax, by - ay
        length2 = dx * dx + dy * dy or 1.0
        t = np.clip(((xx - ax) * dx + (yy - ay) * dy) / length2, 0.0, 1.0)
        d2 = (xx - ax - t * dx) ** 2 + (yy - ay - t * dy) ** 2
        image[d2 <= max(1.0, width_m * scale / 2) ** 2] = colour

    def at(name: str, local: tuple[float, float]):
        return tuple(world.bodies[name].local_to_world(local))

    hinge = at("rod", (0.0, -getattr(world, "rod_length", SWING_LENGTH) / 2))
    segment((0.0, 0.0), hinge, 0.03, (90, 90, 90))
    plank = (at("seat", (-SEAT_WIDTH / 2, 0.0)), at("seat", (SEAT_WIDTH / 2, 0.0)))
    segment(*plank, 0.04, (150, 100, 50))
    half = TORSO_HEIGHT / 2
    segment(at("torso", (0.0, -half)), at("torso", (0.0, half)), TORSO_DEPTH, (40, 90, 200))
    segment(
        at("thigh", (-THIGH_LENGTH / 2, 0.0)),
        at("thigh", (THIGH_LENGTH / 2, 0.0)),
        THIGH_THICKNESS,
        (40, 160, 90),
    )
    half = LOWER_LEG_LENGTH / 2
    segment(at("shank", (0.0, half)), at("shank", (0.0, -half)), LEG_THICKNESS, (40, 160, 90))
    segment((0.0, 0.0), (0.0, 0.0), 0.06, (0, 0, 0))
    return image
