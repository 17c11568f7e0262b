"""Figures and tables drawn from runs and analyses (matplotlib, PNG next to the data)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bipedbench.analysis.gait_similarity import JOINTS, POINTS, GaitSimilarity, resample


def plot_gait_curves(result: GaitSimilarity, path: str | Path, title: str = "") -> Path:
    """The robot's mean right-leg joint curves (± SD over gaits) against the human mean ± SD
    band, one panel per joint, both offset-removed (the curves the similarity compares)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    phase = np.linspace(0.0, 100.0, POINTS)
    human = resample(result.human.mean, POINTS)
    human -= human[0]
    sd = resample(result.human.sd, POINTS)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharex=True)
    for k, (ax, name) in enumerate(zip(axes, JOINTS, strict=True)):
        ax.fill_between(
            phase,
            human[:, k] - sd[:, k],
            human[:, k] + sd[:, k],
            alpha=0.25,
            color="tab:gray",
            label=f"human ({result.human.speed}) ± SD",
        )
        ax.plot(phase, human[:, k], color="tab:gray")
        if result.robot_curve is not None:
            robot = result.robot_curve[:, k]
            ax.plot(phase, robot, color="tab:blue", label="robot (right leg) ± SD")
            if result.robot_sd is not None:
                spread = result.robot_sd[:, k]
                ax.fill_between(phase, robot - spread, robot + spread, alpha=0.2, color="tab:blue")
        j = result.joints[name]
        ax.set_title(f"{name}: cos {j.cosine:.2f}, DTW {j.dtw_deg:.1f}°")
        ax.set_xlabel("gait cycle (%)")
        ax.set_ylabel("angle − initial (deg)")
    axes[0].legend(fontsize=8, loc="best")
    fig.suptitle(title or f"gait similarity {result.score:.2f}")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
