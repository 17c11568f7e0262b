"""A static picture of a rollout: stick-figure snapshots of the link poses and joint curves.

Drawn from the same :class:`~bipedbench.rollouts.rollout.Episode` that goes into the ``.rrd``, for
READMEs and reports (headless: matplotlib's Agg backend). Every collision primitive of the
robot description is projected onto the sagittal (x–z) plane, so it works for any robot.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bipedbench.robots.description import Box, Capsule, Cylinder, RobotDescription, Sphere
from bipedbench.rollouts.rollout import Episode


def _rotate(quat_wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotates points ``v`` (n, 3) by the unit quaternion (w, x, y, z)."""
    w, u = quat_wxyz[0], np.asarray(quat_wxyz[1:])
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def _geom_outline(geom: object) -> tuple[np.ndarray, float]:
    """Points (n, 3) in the body frame whose polyline stands for ``geom``, and a radius (m)."""
    if isinstance(geom, Capsule):
        return np.array([geom.start, geom.end], float), geom.radius
    if isinstance(geom, Cylinder):
        ends = np.array([[0, 0, -geom.length / 2], [0, 0, geom.length / 2]])
        return np.asarray(geom.pos) + _rotate(np.asarray(geom.quat), ends), geom.radius
    if isinstance(geom, Box):
        hx, _, hz = geom.half_size
        corners = np.array([[-hx, 0, -hz], [hx, 0, -hz], [hx, 0, hz], [-hx, 0, hz], [-hx, 0, -hz]])
        return np.asarray(geom.pos) + _rotate(np.asarray(geom.quat), corners), 0.0
    if isinstance(geom, Sphere):
        return np.array([geom.pos], float), geom.radius
    raise TypeError(f"unknown geometry {geom!r}")


def plot_rollout(
    episode: Episode,
    robot: RobotDescription,
    path: str | Path,
    *,
    snapshots: int = 8,
    title: str | None = None,
) -> Path:
    """Writes a PNG: ``snapshots`` poses evenly spread over the episode, and joint angles."""
    from bipedbench.figures import pyplot, save
    from bipedbench.rollouts.rerun_log import body_colors

    plt = pyplot()

    colors = {k: np.array(v) / 255 for k, v in body_colors(robot).items()}
    n = episode.n_steps
    picks = np.unique(np.linspace(0, n, min(snapshots, n + 1)).round().astype(int))
    fig, (ax_pose, ax_q, ax_c) = plt.subplots(
        3, 1, figsize=(11, 7.5), gridspec_kw={"height_ratios": [3, 2.2, 0.6]}
    )
    height = float(episode.link_pos[0, :, 2].max()) + 0.3
    spacing = max(1.0, 0.8 * height)
    for k, t in enumerate(picks):
        # Each snapshot is centred on its own root x, so a robot that falls in place still
        # reads as a film strip; the true x is in the label.
        shift = np.array([k * spacing - episode.link_pos[t, 0, 0], 0.0, 0.0])
        for i, body in enumerate(episode.bodies):
            pos, quat = episode.link_pos[t, i], episode.link_quat[t, i]
            for geom in robot.body(body).geoms:
                pts, radius = _geom_outline(geom)
                world = pos + _rotate(quat, pts) + shift
                lw = max(1.5, radius * 140)
                ax_pose.plot(
                    world[:, 0],
                    world[:, 2],
                    "-o" if len(world) == 1 else "-",
                    color=colors[body],
                    lw=lw,
                    ms=lw,
                    solid_capstyle="round",
                )
        ax_pose.text(
            k * spacing,
            -0.12,
            f"step {t}\nx={episode.link_pos[t, 0, 0]:.2f} m",
            ha="center",
            va="top",
            fontsize=8,
        )
    ax_pose.axhline(0.0, color="0.4", lw=1)
    ax_pose.set_aspect("equal")
    ax_pose.set_ylim(-0.35, height)
    ax_pose.set_xlim(-spacing / 2, (len(picks) - 0.5) * spacing)
    ax_pose.set_xticks([])
    ax_pose.set_ylabel("z (m)")
    ax_pose.set_title(
        title
        or (
            f"{episode.env_id} · {episode.policy} · seed {episode.seed}: {n} steps, "
            f"return {episode.total_return:.1f}"
        )
    )

    t_s = episode.sim_time
    for j, joint in enumerate(episode.joints):
        ls = "-" if j < 3 else "--"
        ax_q.plot(t_s, np.degrees(episode.joint_pos[:, j]), ls, lw=1.3, label=joint)
    for t in picks:
        ax_q.axvline(t_s[t], color="0.85", lw=0.8, zorder=0)
    ax_q.set_ylabel("joint angle (deg)")
    ax_q.legend(ncol=6, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, 1.18))
    ax_q.set_xlim(t_s[0], t_s[-1] if n else 1.0)
    ax_q.tick_params(labelbottom=False)

    for k, foot in enumerate(episode.feet):
        on = episode.foot_contacts[:, k]
        ax_c.fill_between(t_s, k, k + 0.8 * on, step="post", color=colors[foot], lw=0)
    ax_c.set_yticks([0.4, 1.4], list(episode.feet), fontsize=8)
    ax_c.set_ylim(0, 2)
    ax_c.set_xlim(ax_q.get_xlim())
    ax_c.set_xlabel("simulated time (s)")
    ax_c.set_title("foot contact", fontsize=9, loc="left")
    return save(fig, path)
