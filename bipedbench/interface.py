"""The backend-agnostic interface: what a simulator backend must provide.

A backend builds a robot from its :class:`~bipedbench.robots.description.RobotDescription`,
steps it, and reports a typed :class:`BipedState` by name. Everything the task derives
(observation, reward, termination) is computed in core from that state, once, for
every backend — so a backend contains simulator code only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from bipedbench.robots.description import RobotDescription


@dataclass(slots=True)
class BipedState:
    """The robot's state after a control step, in world coordinates (z up, x forward).

    Read-only by convention (not ``frozen``: a frozen dataclass is slower to build, and
    one is built every step).

    Per-joint arrays use the canonical order ``rh, rk, ra, lh, lk, la`` and the paper's
    sign convention (flexion / dorsiflexion positive), radians.

    Attributes:
        time: simulated time since reset, s.
        torso_pos: (3,) position of the root body's frame origin, m.
        torso_rpy: (3,) roll, pitch, yaw of the root body's frame, rad (x-y-z
            extrinsic; pitch > 0 leans the torso forward).
        torso_lin_vel: (3,) linear velocity of the root frame's origin, world frame, m/s.
        joint_pos: (6,) joint angles, rad.
        joint_vel: (6,) joint velocities, rad/s.
        joint_torque: (6,) torques the actuators applied over the last physics step, N m.
        foot_contact: (2,) bool, (right, left) foot touches the floor.
        foot_other_contact: (2,) bool, (right, left) foot touches anything but the floor.
        site_pos: (n, 3) world positions of the description's sites, in their order
            (``(0, 3)`` for a robot without sites).
        diverged: the simulator itself flagged the step as unstable (e.g. MuJoCo's
            bad-acceleration warning, after which it resets its data silently).
    """

    time: float
    torso_pos: np.ndarray
    torso_rpy: np.ndarray
    torso_lin_vel: np.ndarray
    joint_pos: np.ndarray
    joint_vel: np.ndarray
    joint_torque: np.ndarray
    foot_contact: np.ndarray
    foot_other_contact: np.ndarray
    site_pos: np.ndarray
    diverged: bool = False


@dataclass(frozen=True)
class Snapshot:
    """An exact copy of a backend's full simulator state (opaque to core).

    Valid for the backend instance that took it (PyBullet keeps it inside its server).

    Attributes:
        backend: the backend's name; restoring into another backend is an error.
        data: the backend's own payload.
    """

    backend: str
    data: Any


@dataclass(frozen=True)
class BodyFigures:
    """Mass properties of one body as the simulator holds them (world frame at reset)."""

    mass: float
    com: np.ndarray  # (3,) centre of mass, world frame at q = 0
    principal_inertia: np.ndarray  # (3,) principal moments about the centre of mass, sorted


@dataclass(frozen=True)
class ModelFigures:
    """What a backend built, read back from the simulator, for cross-backend checks.

    Attributes:
        bodies: body name → mass and world centre of mass at q = 0.
        joint_ranges: joint name → (lower, upper), rad, as the simulator enforces them.
        joint_anchors: joint name → (3,) world position of the joint axis at q = 0.
    """

    bodies: dict[str, BodyFigures]
    joint_ranges: dict[str, tuple[float, float]]
    joint_anchors: dict[str, np.ndarray]

    @property
    def total_mass(self) -> float:
        return float(sum(b.mass for b in self.bodies.values()))


@runtime_checkable
class Backend(Protocol):
    """A simulator that runs one robot on a flat floor.

    The action given to :meth:`step` is already validated and clipped to [-1, 1] by
    core; the backend turns it into torques with the robot's actuators (torque, PD or servo,
    one control-law unit per kind) and holds ``robot.held_servos`` at 0. ``settings`` names
    the simulator settings preset it was built with
    (``bipedbench.robots.description.SIM_SETTINGS``).
    """

    name: ClassVar[str]
    robot: RobotDescription

    settings: str

    def reset(self, joint_pos: np.ndarray) -> BipedState:
        """Puts the root at its reset pose, the sagittal joints at ``joint_pos`` (6,),
        every velocity at zero, simulated time at zero; independent of history."""

    def step(self, action: np.ndarray) -> BipedState:
        """Applies ``action`` (6,) in [-1, 1] for one control step."""

    def state(self) -> BipedState:
        """The current state (without stepping)."""

    def snapshot(self) -> Snapshot:
        """The full simulator state; see :meth:`restore`."""

    def restore(self, snapshot: Snapshot) -> None:
        """Returns to ``snapshot`` exactly: the same actions then give bit-identical states."""

    def snapshot_to_array(self, snapshot: Snapshot) -> np.ndarray:
        """``snapshot`` as a flat uint8 array, e.g. for a checkpoint (optional: a backend
        without it cannot checkpoint ``--q-error``'s stored states)."""

    def snapshot_from_array(self, data: np.ndarray) -> Snapshot:
        """The snapshot :meth:`snapshot_to_array` wrote, in this backend instance: an
        identical backend (same robot and settings) in any process restores it exactly."""

    def link_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Body name → (position (3,), quaternion (w, x, y, z)) of each body's frame."""

    def momentum(self) -> np.ndarray:
        """The robot's total linear momentum (3,), N s, in the current state (what a push
        delivered: ``bipedbench.experiments.robustness.push_momentum``)."""

    def model_figures(self) -> ModelFigures:
        """The model's mass properties and joint limits as read from the simulator."""

    def close(self) -> None:
        """Releases the simulator."""
