"""Videos of a policy walking: one deterministic episode drawn with the env's ``rgb_array``
rendering (MuJoCo headless through EGL, PyBullet's software renderer) and written by imageio.

``.gif`` needs nothing more (imageio's Pillow plugin); ``.mp4`` needs imageio's FFmpeg plugin
(``pip install imageio-ffmpeg``). Frames are taken every ``stride`` control steps so that the
video plays at real speed at no more than ``max_fps`` frames per second (Walker2d's 16.5 ms
step: every 2nd step, 30.3 fps; Atlas' 4 ms step: every 8th, 31.3 fps), and ``shrink``
keeps every n-th pixel (2: 320 × 240, a quarter of the bytes).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

FORMATS = (".gif", ".mp4")


def check_video_path(path: str | Path) -> Path:
    """``path`` if its suffix is a format this module writes; ``ValueError`` otherwise."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"--video {path}: the file must end in {' or '.join(FORMATS)}")
    if path.suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ValueError(
                f"--video {path}: .mp4 needs imageio's FFmpeg plugin (pip install "
                "imageio-ffmpeg); .gif works without it"
            ) from None
    return path


def record_episode(
    env: Any, policy: Any, seed: int, max_steps: int | None = None, max_fps: float = 32.0
) -> tuple[list[np.ndarray], float]:
    """The frames of one episode from ``env.reset(seed=seed)`` (an env made with
    ``render_mode="rgb_array"``) and the seconds between frames."""
    dt = float(env.unwrapped.dt)
    stride = max(1, math.ceil(1.0 / (max_fps * dt)))
    if hasattr(policy, "reset"):
        policy.reset()
    obs, _ = env.reset(seed=seed)
    frames = [env.render()]
    steps, done = 0, False
    while not done and (max_steps is None or steps < max_steps):
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        steps, done = steps + 1, terminated or truncated
        if steps % stride == 0 or done:
            frames.append(env.render())
    if frames[0] is None:
        raise ValueError("the env renders nothing: make it with render_mode='rgb_array'")
    return frames, stride * dt


def write_video(
    frames: list[np.ndarray], path: str | Path, frame_seconds: float, shrink: int = 1
) -> Path:
    """``frames`` (H, W, 3) uint8 as a looping ``.gif`` or an ``.mp4`` at real speed, every
    ``shrink``-th pixel."""
    import imageio.v3 as iio

    path = check_video_path(path)
    if shrink < 1:
        raise ValueError(f"shrink must be ≥ 1, got {shrink}")
    frames = [f[::shrink, ::shrink] for f in frames]
    if path.suffix.lower() == ".gif":
        # GIF delays are whole centiseconds
        iio.imwrite(path, np.stack(frames), duration=round(frame_seconds * 100) * 10, loop=0)
    else:
        iio.imwrite(path, np.stack(frames), fps=1.0 / frame_seconds, codec="libx264")
    return path
