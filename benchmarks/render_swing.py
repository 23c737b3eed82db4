"""Pictures of the swing for the README: an animation of the parametric reference controller, a
still frame, and the amplitude of every reference controller against time.

    .venv/bin/python -m benchmarks.render_swing               # all three pictures (seconds)
    .venv/bin/python -m benchmarks.render_swing --gif-seconds 4

Writes, from runs made here (seed 0, the env's default start):

* ``docs/swing-parametric.gif``: the parametric (standing) reference controller, ``--gif-seconds``
  of simulated time from ``--gif-start`` s into its episode, one frame per 0.05 s decision,
  drawn by ``SwingEnv(render_mode="rgb_array")`` and captioned with time, angle and posture;
* ``docs/swing.png``: the frame of that clip where the swing is furthest out;
* ``docs/swing-amplitude.png``: the amplitude of each half swing against time, for the three
  reference controllers with the default bearings and for the rotational one on dry plain
  bushings (``damping="plain"``), over ``--amplitude-seconds`` s: seated pumping builds up over
  minutes into the study robot's band, and cannot outpump dry bushings (envs/SWING.md).
"""

from __future__ import annotations

import argparse
import io
import math

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402  (Pillow: a dependency of matplotlib)

from benchmarks.common import ROOT  # noqa: E402
from envs.swing import ReferenceController, SwingEnv  # noqa: E402
from envs.swing.animation import captioned, crop_box, episode_frames, gif_bytes  # noqa: E402
from safeio.atomic import write_bytes  # noqa: E402

DOCS = ROOT / "docs"
GIF_LIMIT = 1.5e6  # bytes
# The study's NAO robot on the real swing reached 10-14 deg by seated pumping (seed 002).
ROBOT_BAND_DEG = (10.0, 14.0)


def parametric_frames(start_s: float, seconds: float) -> list[tuple[np.ndarray, str, float]]:
    """(frame, caption, |angle| rad) for each decision of the parametric reference controller
    from ``start_s`` to ``start_s + seconds`` of its episode."""
    env = SwingEnv(
        mode="parametric", episode_seconds=start_s + seconds + 1.0, render_mode="rgb_array"
    )
    return episode_frames(env, ReferenceController("parametric"), start_s, seconds)


def png_bytes(image: Image.Image) -> bytes:
    buffer = io.BytesIO()
    image.save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def amplitude_runs(seconds: float) -> list[tuple[str, list[tuple[float, float]]]]:
    """(label, [(time s, amplitude deg) per half swing]) of each reference run."""
    runs = [
        ("rotational (seated), default bearings", "rotational", True),
        ("parametric (standing), default bearings", "parametric", True),
        ("combined, default bearings", "combined", True),
        ("rotational, dry plain bushings (damping=plain)", "rotational", "plain"),
    ]
    out = []
    for label, mode, damping in runs:
        env = SwingEnv(mode=mode, damping=damping, episode_seconds=seconds)
        controller = ReferenceController(mode)
        obs, _ = env.reset(seed=0)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(controller(obs))
            done = terminated or truncated
        swings = [(t, math.degrees(a)) for t, a in env.world.half_swings()]
        if terminated:
            label += " (over the top)"
        out.append((label, swings))
    return out


def amplitude_png(runs: list[tuple[str, list[tuple[float, float]]]], seconds: float) -> bytes:
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    ax.axhspan(*ROBOT_BAND_DEG, color="0.88", zorder=0, label="NAO robot in the study, 10-14 deg")
    styles = ["-", "-", "-", "--"]
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:blue"]
    for (label, swings), style, colour in zip(runs, styles, colours, strict=True):
        if swings:
            ax.plot(*zip(*swings, strict=True), style, color=colour, lw=1.4, label=label)
        else:  # no turning points (reversals of 0.1 deg or more) at all: amplitude 0
            label += ": no half swing"
            ax.plot([0.0, seconds], [0.0, 0.0], style, color=colour, lw=2.5, label=label)
    ax.set_xlim(0, seconds)
    ax.set_ylim(bottom=-1.0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("amplitude of each half swing (deg)")
    ax.set_title(
        "Swing reference controllers, seed 0 (rotational from rest, others pushed to 30 deg)"
    )
    ax.title.set_fontsize(10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center right")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    return buffer.getvalue()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--gif-start", type=float, default=300.0, help="s into the episode")
    parser.add_argument("--gif-seconds", type=float, default=6.0, help="simulated s of animation")
    parser.add_argument("--amplitude-seconds", type=float, default=600.0)
    args = parser.parse_args(argv)
    DOCS.mkdir(exist_ok=True)

    frames = parametric_frames(args.gif_start, args.gif_seconds)
    box = crop_box([frame for frame, _, _ in frames])
    images = [captioned(frame, caption, box) for frame, caption, _ in frames]
    fps = SwingEnv().metadata["render_fps"]
    data = gif_bytes(images, fps)
    if len(data) > GIF_LIMIT:
        raise SystemExit(f"the GIF is {len(data) / 1e6:.2f} MB, over {GIF_LIMIT / 1e6:.1f} MB")
    write_bytes(DOCS / "swing-parametric.gif", data)
    print(f"docs/swing-parametric.gif: {len(images)} frames at {fps} fps, {len(data) / 1e3:.0f} kB")

    widest = max(range(len(frames)), key=lambda i: frames[i][2])
    still = png_bytes(images[widest])
    write_bytes(DOCS / "swing.png", still)
    print(f"docs/swing.png: {frames[widest][1].strip()}, {len(still) / 1e3:.0f} kB")

    runs = amplitude_runs(args.amplitude_seconds)
    plot = amplitude_png(runs, args.amplitude_seconds)
    write_bytes(DOCS / "swing-amplitude.png", plot)
    print(f"docs/swing-amplitude.png: {len(plot) / 1e3:.0f} kB")
    for label, swings in runs:
        last = [a for t, a in swings if t >= args.amplitude_seconds - 10.0]
        mean = sum(last) / len(last) if last else 0.0
        print(f"  {label}: mean of the half swings in the last 10 s {mean:.1f} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
