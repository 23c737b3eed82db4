"""Animated GIFs of swing episodes: `evaluate.py RUN_DIR --render FILE.gif` (any learner),
`evaluate.py --optimum --env swing:MODE --render FILE.gif` (the reference controller) and the
pictures in docs/ (benchmarks/render_swing.py)."""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from PIL import Image, ImageDraw  # Pillow: a dependency of matplotlib

DEFAULT_CLIP_SECONDS = 6.0  # about two and a half swings


def episode_frames(
    env, policy: Callable[[Any], Any], start_s: float, seconds: float, seed: int = 0
) -> list[tuple[np.ndarray, str, float]]:
    """(frame, caption, |angle| rad) for each decision of `policy` in `env` (a SwingEnv with
    `render_mode="rgb_array"`) from `start_s` to `start_s + seconds` of one episode."""
    names = env.unwrapped.action_names
    obs, info = env.reset(seed=seed)
    frames = []
    while info["time"] < start_s + seconds - 1e-9:
        action = int(np.asarray(policy(obs)).reshape(-1)[0])
        obs, _, terminated, truncated, info = env.step(action)
        if info["time"] >= start_s - 1e-9:
            caption = (
                f"t = {info['time']:5.2f} s   angle {info['angle_deg']:+5.1f} deg   "
                f"{names[action]}"
            )
            frames.append((env.render(), caption, abs(math.radians(info["angle_deg"]))))
        if terminated or truncated:
            break
    return frames


def crop_box(frames: list[np.ndarray], margin: int = 16, min_width: int = 300) -> tuple:
    """(left, top, right, bottom): what the clip draws on, with a margin, centred on the pivot
    (the env's view is 4.4 m wide, room for a swing going over the top)."""
    drawn = np.zeros(frames[0].shape[:2], dtype=bool)
    for frame in frames:
        drawn |= (frame != 255).any(axis=2)
    rows, cols = np.nonzero(drawn)
    height, width = drawn.shape
    centre = width // 2  # the pivot's column
    half = max(centre - cols.min(), cols.max() - centre, min_width // 2 - margin) + margin
    top, bottom = max(rows.min() - margin, 0), min(rows.max() + margin, height)
    return (max(centre - half, 0), top, min(centre + half, width), bottom)


def captioned(frame: np.ndarray, caption: str, box: tuple) -> Image.Image:
    """The frame cropped to `box`, with the caption on a strip below it."""
    drawing = Image.fromarray(frame).crop(box)
    image = Image.new("RGB", (drawing.width, drawing.height + 20), (255, 255, 255))
    image.paste(drawing, (0, 0))
    ImageDraw.Draw(image).text((8, drawing.height + 4), caption, fill=(0, 0, 0))
    return image


def gif_bytes(images: list[Image.Image], fps: float) -> bytes:
    # One shared palette (the drawing has a handful of flat colours), no dithering.
    palette = images[0].quantize(colors=32, method=Image.Quantize.MEDIANCUT)
    frames = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    buffer = io.BytesIO()
    frames[0].save(
        buffer,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=round(1000 / fps),
        loop=0,
        optimize=True,
    )
    return buffer.getvalue()


def episode_gif(env, policy: Callable[[Any], Any], seconds: float = DEFAULT_CLIP_SECONDS) -> bytes:
    """The last `seconds` of one episode of `policy` (where the swing has built up), as a GIF
    at the env's decision rate."""
    world = env.unwrapped
    start = max(world.episode_seconds - seconds, 0.0)
    frames = episode_frames(env, policy, start, seconds)
    if not frames:  # the episode ended (over the top) before the clip: show its start instead
        frames = episode_frames(env, policy, 0.0, seconds)
    box = crop_box([f for f, _, _ in frames])
    return gif_bytes([captioned(f, c, box) for f, c, _ in frames], 1.0 / world.decision_dt)
