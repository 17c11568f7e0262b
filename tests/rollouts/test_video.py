"""``bipedbench rollout --video``: one episode filmed from the env's rgb_array rendering."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest
from typer.testing import CliRunner

from bipedbench.cli import app
from bipedbench.rollouts.video import check_video_path

runner = CliRunner()


@pytest.mark.parametrize("backend", ["mujoco", "pybullet"])
def test_rollout_films_the_first_episode_at_real_speed(tmp_path: Path, backend: str):
    gif = tmp_path / "hold.gif"
    args = ["rollout", "--policy", "hold", "--robot", "atlas", "--backend", backend,
            "--max-steps", "40", "--rrd", str(tmp_path / "x.rrd"), "--video", str(gif),
            "--video-shrink", "2"]  # fmt: skip
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    frames = iio.imread(gif)
    # Atlas' 4 ms step, every 8th step filmed: the reset frame + 5, 320 × 240
    assert frames.shape == (6, 240, 320, 3)
    assert iio.immeta(gif)["duration"] == 30  # 32 ms a frame, in whole centiseconds
    assert np.ptp(frames[0]) > 50, "a picture, not a blank frame"


def test_bad_video_paths_are_clear_errors(tmp_path: Path):
    with pytest.raises(ValueError, match=r"must end in \.gif or \.mp4"):
        check_video_path(tmp_path / "x.avi")
    result = runner.invoke(app, ["rollout", "--policy", "zero", "--rrd", str(tmp_path / "x.rrd"),
                                 "--video", str(tmp_path / "x.webm")])  # fmt: skip
    assert result.exit_code == 2 and "must end in .gif or .mp4" in result.output
