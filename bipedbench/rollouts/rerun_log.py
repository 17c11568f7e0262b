"""Rollouts as rerun recordings (``.rrd``), for any robot on any backend.

Each episode is one rerun recording (application id ``bipedbench``, recording name
``<env id> · <policy> · episode <i>``); a file with several episodes holds several
recordings, which the viewer lists side by side, each with the same entity tree and its
own ``step`` timeline starting at 0. Whole episodes are sent as columns
(``rr.send_columns``), once the episode has ended.

Timelines: ``step`` (sequence; 0 = the state after reset, t = after the t-th env step) and
``sim_time`` (duration, simulated seconds).

Entity tree (``<body>``, ``<joint>``, ``<foot>`` are the robot description's names)::

    world                          view coordinates, z up (static)
    world/floor                    Boxes3D (static)
    world/robot/<body>             Transform3D per step: the body frame's world pose
    world/robot/<body>/collision   the body's collision geometry in its frame (static):
                                   Capsules3D / Boxes3D / Ellipsoids3D / Cylinders3D
    joints/<joint>/angle           Scalars, rad            steps 0..T
    joints/<joint>/velocity        Scalars, rad/s          steps 0..T
    joints/<joint>/torque          Scalars, N m            steps 0..T
    actions/<joint>                Scalars, [-1, 1]        steps 1..T
    contacts/<foot>                Scalars, 0/1            steps 0..T
    reward/default/<term>          Scalars, r^d terms      steps 1..T
    reward/gait/<term>             Scalars, gait terms     steps 1..T (if the gait module exists)
    reward/total                   Scalars, r^d per step   steps 1..T
    return                         Scalars, return so far  steps 1..T
    obs/<i>                        Scalars, i = 0..21      steps 0..T
    gait/heel_strike/<foot>        Scalars (points), 1 at each heel strike
    gait/boundary                  Scalars (points), 1 at each gait boundary (right heel strike)
    events                         TextLog: episode start/end, heel strikes, gait boundaries,
                                   double-support termination, notes

Geometry comes from the robot description (core owns the shapes); a backend only gives
link poses, so every backend produces the same tree.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import uuid
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from bipedbench.robots.description import (
    Box,
    Capsule,
    Cylinder,
    RobotDescription,
    Sphere,
    quat_from_z_to,
)
from bipedbench.rollouts.rollout import (
    OBS_LABELS,
    Episode,
    GaitAnalysis,
    Policy,
    gait_analysis,
    run_rollout,
)

APPLICATION_ID = "bipedbench"
FLOOR_HALF_SIZE = (50.0, 2.0, 0.01)
_RIGHT, _LEFT, _CENTRE = (214, 96, 77), (67, 147, 195), (170, 170, 170)


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    """(…, 4) quaternions (w, x, y, z) → rerun's (x, y, z, w)."""
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def body_colors(robot: RobotDescription) -> dict[str, tuple[int, int, int]]:
    """Right-leg bodies red, left-leg bodies blue, the rest grey (from the feet's chains)."""
    right = {robot.feet[0], *robot.ancestors(robot.feet[0])}
    left = {robot.feet[1], *robot.ancestors(robot.feet[1])}
    out = {}
    for body in robot.bodies:
        # A body hanging off a leg body (e.g. a toe) takes that leg's colour.
        chain = {body.name, *robot.ancestors(body.name)}
        r, lf = bool(chain & (right - left)), bool(chain & (left - right))
        out[body.name] = _RIGHT if r and not lf else _LEFT if lf and not r else _CENTRE
    return out


def log_robot_geometry(rec: rr.RecordingStream, robot: RobotDescription) -> None:
    """Static collision geometry of every body, in its body frame, and the floor."""
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(
        "world/floor",
        rr.Boxes3D(
            half_sizes=[FLOOR_HALF_SIZE],
            centers=[(FLOOR_HALF_SIZE[0] - 5.0, 0.0, -FLOOR_HALF_SIZE[2])],
            colors=[(90, 90, 90)],
            fill_mode="solid",
        ),
        static=True,
    )
    colors = body_colors(robot)
    for body in robot.bodies:
        path, color = f"world/robot/{body.name}/collision", colors[body.name]
        capsules = [g for g in body.geoms if isinstance(g, Capsule)]
        boxes = [g for g in body.geoms if isinstance(g, Box)]
        spheres = [g for g in body.geoms if isinstance(g, Sphere)]
        cylinders = [g for g in body.geoms if isinstance(g, Cylinder)]
        parts: list[rr.AsComponents] = []
        if capsules:
            axes = [np.subtract(c.end, c.start) for c in capsules]
            lengths = [float(np.linalg.norm(a)) for a in axes]
            # rerun's capsule runs from its origin along +z.
            quats = [
                _xyzw(np.array(quat_from_z_to(a))) if n > 0 else [0.0, 0.0, 0.0, 1.0]
                for a, n in zip(axes, lengths, strict=True)
            ]
            parts.append(
                rr.Capsules3D(
                    lengths=lengths,
                    radii=[c.radius for c in capsules],
                    translations=[c.start for c in capsules],
                    quaternions=quats,
                    colors=[color] * len(capsules),
                    fill_mode="solid",
                )
            )
        if boxes:
            parts.append(
                rr.Boxes3D(
                    half_sizes=[b.half_size for b in boxes],
                    centers=[b.pos for b in boxes],
                    quaternions=[_xyzw(np.array(b.quat)) for b in boxes],
                    colors=[color] * len(boxes),
                    fill_mode="solid",
                )
            )
        if spheres:
            parts.append(
                rr.Ellipsoids3D(
                    half_sizes=[(s.radius,) * 3 for s in spheres],
                    centers=[s.pos for s in spheres],
                    colors=[color] * len(spheres),
                    fill_mode="solid",
                )
            )
        if cylinders:
            parts.append(
                rr.Cylinders3D(
                    lengths=[c.length for c in cylinders],
                    radii=[c.radius for c in cylinders],
                    centers=[c.pos for c in cylinders],
                    quaternions=[_xyzw(np.array(c.quat)) for c in cylinders],
                    colors=[color] * len(cylinders),
                    fill_mode="solid",
                )
            )
        for part in parts:
            rec.log(path, part, static=True)


def _scalars(rec: rr.RecordingStream, path: str, index: list[rr.TimeColumn], v: np.ndarray) -> None:
    rec.send_columns(path, indexes=index, columns=rr.Scalars.columns(scalars=v))


def _series_style(rec: rr.RecordingStream, path: str, name: str) -> None:
    rec.log(path, rr.SeriesLines(names=name), static=True)


def log_episode(
    rec: rr.RecordingStream,
    episode: Episode,
    robot: RobotDescription,
    gait: GaitAnalysis | None = None,
    *,
    gait_note: str | None = None,
) -> None:
    """Sends one whole episode to ``rec`` (geometry, poses, series, events)."""
    n = episode.n_steps
    steps = np.arange(n + 1)
    frames = [
        rr.TimeColumn("step", sequence=steps),
        rr.TimeColumn("sim_time", duration=episode.sim_time),
    ]
    transitions = [
        rr.TimeColumn("step", sequence=steps[1:]),
        rr.TimeColumn("sim_time", duration=episode.sim_time[1:]),
    ]
    log_robot_geometry(rec, robot)
    quat = _xyzw(episode.link_quat)
    for i, body in enumerate(episode.bodies):
        rec.send_columns(
            f"world/robot/{body}",
            indexes=frames,
            columns=rr.Transform3D.columns(
                translation=episode.link_pos[:, i], quaternion=quat[:, i]
            ),
        )
    for j, joint in enumerate(episode.joints):
        _scalars(rec, f"joints/{joint}/angle", frames, episode.joint_pos[:, j])
        _scalars(rec, f"joints/{joint}/velocity", frames, episode.joint_vel[:, j])
        _scalars(rec, f"joints/{joint}/torque", frames, episode.joint_torque[:, j])
        if n:
            _scalars(rec, f"actions/{joint}", transitions, episode.actions[:, j])
    for k, foot in enumerate(episode.feet):
        _scalars(rec, f"contacts/{foot}", frames, episode.foot_contacts[:, k].astype(np.float64))
    for k in range(episode.obs.shape[1]):
        _series_style(rec, f"obs/{k}", f"{k}: {OBS_LABELS[k]}" if k < len(OBS_LABELS) else str(k))
        _scalars(rec, f"obs/{k}", frames, episode.obs[:, k].astype(np.float64))
    if n:
        for term, values in episode.rewards.items():
            _scalars(rec, f"reward/default/{term}", transitions, values)
        _scalars(rec, "reward/total", transitions, episode.reward)
        _scalars(rec, "return", transitions, episode.returns)

    events: list[tuple[int, str, str]] = [
        (
            0,
            f"episode {episode.index} start: {episode.env_id}, {episode.policy}, "
            f"seed {episode.seed}",
            "INFO",
        ),
    ]
    end = (
        "sim unstable"
        if episode.sim_unstable
        else ("terminated" if episode.terminated else "truncated")
    )
    events.append(
        (n, f"episode end ({end}) after {n} steps, return {episode.total_return:.2f}", "INFO")
    )
    if gait is None:
        events.append((0, gait_note or "gait terms and events not logged", "WARN"))
    else:
        events += _log_gait(rec, episode, gait, transitions)
    events.sort(key=lambda e: e[0])
    ev_steps = np.array([e[0] for e in events])
    rec.send_columns(
        "events",
        indexes=[
            rr.TimeColumn("step", sequence=ev_steps),
            rr.TimeColumn("sim_time", duration=episode.sim_time[ev_steps]),
        ],
        columns=rr.TextLog.columns(text=[e[1] for e in events], level=[e[2] for e in events]),
    )


def _log_gait(
    rec: rr.RecordingStream, episode: Episode, gait: GaitAnalysis, transitions: list[rr.TimeColumn]
) -> list[tuple[int, str, str]]:
    """Logs the gait terms and markers; returns the gait events as (step, text, level)."""
    if episode.n_steps:
        for term, values in gait.terms.items():
            _scalars(rec, f"reward/gait/{term}", transitions, values)
    events = []
    markers = {
        f"gait/heel_strike/{episode.feet[0]}": gait.right_strikes,
        f"gait/heel_strike/{episode.feet[1]}": gait.left_strikes,
        "gait/boundary": gait.right_strikes,
    }
    for path, at in markers.items():
        if len(at):
            rec.log(path, rr.SeriesPoints(markers="circle", marker_sizes=4.0), static=True)
            idx = [
                rr.TimeColumn("step", sequence=at),
                rr.TimeColumn("sim_time", duration=episode.sim_time[at]),
            ]
            _scalars(rec, path, idx, np.ones(len(at)))
    for side, at in (("right", gait.right_strikes), ("left", gait.left_strikes)):
        events += [(int(s), f"{side} heel strike", "DEBUG") for s in at]
    for k, (a, b) in enumerate(zip(gait.right_strikes[:-1], gait.right_strikes[1:], strict=True)):
        events.append(
            (int(b), f"gait boundary: gait {k} = steps {a}..{b - 1} ({b - a} steps)", "INFO")
        )
    if gait.double_support_end is not None:
        events.append(
            (
                gait.double_support_end,
                "double support too long: the gait reward (r^s) ends the episode here",
                "WARN",
            )
        )
    return events


def default_blueprint(episode: Episode) -> rrb.Blueprint:
    """3-D view beside joint curves, contacts and reward terms."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(name="robot", origin="/world"),
            rrb.Vertical(
                rrb.TimeSeriesView(
                    name="joint angles", origin="/joints", contents=["/joints/*/angle"]
                ),
                rrb.TimeSeriesView(name="contacts", origin="/contacts"),
                rrb.TimeSeriesView(name="reward", origin="/reward"),
                rrb.TimeSeriesView(name="return", origin="/return"),
            ),
            rrb.Tabs(
                rrb.TextLogView(name="events", origin="/events"),
                rrb.TimeSeriesView(name="actions", origin="/actions"),
                rrb.TimeSeriesView(name="observation", origin="/obs"),
                rrb.TimeSeriesView(
                    name="joint velocities", origin="/joints", contents=["/joints/*/velocity"]
                ),
            ),
            column_shares=[3, 3, 2],
        ),
        rrb.TimePanel(timeline="sim_time"),
        collapse_panels=True,
    )


def _write_one(episode: Episode, robot: RobotDescription, path: Path, recording_id: str) -> None:
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    rec.save(path, default_blueprint=default_blueprint(episode))
    rec.send_recording_name(f"{episode.env_id} · {episode.policy} · episode {episode.index}")
    gait = gait_analysis(episode)
    note = (
        None
        if gait is not None
        else ("gait terms and events skipped: bipedbench.rewards.gait is not available")
    )
    log_episode(rec, episode, robot, gait, gait_note=note)
    rec.disconnect()  # flushes and writes the footer; the file is complete after this


def check_writable(path: str | Path) -> Path:
    """``path`` as a Path whose directory exists and is writable, else ``OSError``."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise IsADirectoryError(f"output path {p} is a directory")
    if not parent.is_dir():
        raise FileNotFoundError(f"cannot write {p}: directory {parent} does not exist")
    try:
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".bipedbench-"):
            pass
    except OSError as e:
        raise PermissionError(f"cannot write {p}: {e}") from None
    return p


def write_rrd(
    episodes: Sequence[Episode],
    robot: RobotDescription,
    path: str | Path,
    run_id: str | None = None,
) -> Path:
    """Writes ``episodes`` to ``path``, one recording each; returns the path.

    Recording ids are ``<run_id>-<random>-ep<i>`` (``run_id`` defaults to the file's stem):
    the viewer merges recordings that share an id, so two files never do.
    """
    if not episodes:
        raise ValueError("no episodes to write")
    p = check_writable(path)
    run_id = f"{run_id or p.stem}-{uuid.uuid4().hex[:8]}"
    if len(episodes) == 1:
        _write_one(episodes[0], robot, p, f"{run_id}-ep0")
        return p
    with tempfile.TemporaryDirectory(prefix="bipedbench-rrd-") as tmp:
        parts = []
        for ep in episodes:
            part = Path(tmp) / f"ep{ep.index}.rrd"
            _write_one(ep, robot, part, f"{run_id}-ep{ep.index}")
            parts.append(str(part))
        merged = Path(tmp) / "merged.rrd"
        # rerun's own merge keeps each episode a separate recording in one valid file;
        # concatenating the bytes breaks the files' footers.
        cmd = [sys.executable, "-m", "rerun_cli", "rrd", "merge", *parts, "-o", str(merged)]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"rerun rrd merge failed: {done.stderr.strip()[-2000:]}")
        shutil.move(merged, p)
    return p


def log_rollout(
    env: gym.Env,
    policy: Policy,
    path: str | Path,
    *,
    seed: int = 0,
    episodes: int = 1,
    max_steps: int | None = None,
    policy_name: str = "policy",
    run_id: str | None = None,
) -> Path:
    """Runs ``episodes`` deterministic episodes of ``policy`` on ``env`` and writes ``path``.

    For a training loop's evaluation: one call per evaluation (or best policy). Returns the
    path of the ``.rrd`` file.
    """
    p = check_writable(path)
    eps = run_rollout(
        env, policy, episodes=episodes, seed=seed, max_steps=max_steps, policy_name=policy_name
    )
    return write_rrd(eps, env.unwrapped.robot, p, run_id=run_id)


def spawn_viewer(path: str | Path) -> str:
    """Opens ``path`` in the rerun viewer, detached; returns a message for the user.

    Raises ``RuntimeError`` with a clear message when no viewer can be shown.
    """
    import os

    try:
        import rerun_cli
    except ImportError:
        raise RuntimeError(
            f"the rerun viewer is not installed (pip install rerun-sdk); open {path} elsewhere"
        ) from None
    exe = Path(rerun_cli.__file__).with_name("rerun")
    if not exe.exists() and not exe.with_suffix(".exe").exists():
        raise RuntimeError(f"the rerun viewer binary is missing ({exe}); open {path} elsewhere")
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise RuntimeError(
            f"no display to open the rerun viewer on; copy {path} and run `rerun {path}`"
        )
    subprocess.Popen(
        [sys.executable, "-m", "rerun_cli", str(path)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    return f"opened {path} in the rerun viewer"
