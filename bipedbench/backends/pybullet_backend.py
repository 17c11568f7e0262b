"""PyBullet backend: runs the model :mod:`~bipedbench.backends.pybullet_model` writes from the
robot description, with the control laws of :mod:`~bipedbench.backends.pybullet_actuators`.

The root is connected to a fixed world link by a prismatic x, a prismatic z and a
continuous y joint (massless intermediate links), so the planar constraint is exact, as
in MuJoCo. Inertials come from the description (``URDF_USE_INERTIA_FROM_FILE``), never
from PyBullet's own estimate from collision shapes. Every element is looked up by name.

Locked bodies (no joint) are fused into the body they move with before the URDF is
written (:func:`~bipedbench.robots.description.fuse_locked_bodies`, exact mass
properties computed here): PyBullet's cost grows with the number of links, fixed ones
included, and its own ``URDF_MERGE_FIXED_LINKS`` gets the merged centre of mass wrong.
Self-collision then excludes each link's ancestors
(``URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS``), which is the description's rule
(:meth:`~bipedbench.robots.description.RobotDescription.collision_excluded`).

Simulator settings (not robot figures) come in presets (:data:`SETTINGS`, each field
documented in :class:`PyBulletSettings`):

- ``"bipedbench"`` (the v0 envs): 5 solver iterations per physics step (Roboschool's), no
  link damping (PyBullet's default 0.04 is switched off), PyBullet's default contact ERP,
  one ``stepSimulation`` per physics step with the torques set before each, and state
  read after a fresh forward-kinematics and collision pass, so that poses and contacts
  belong to the current state. The floor gets friction 1.0 and the robot the
  description's (PyBullet multiplies the two).
- ``"roboschool"`` (Walker2d v1): PyBullet used as pybullet_envs' ``Walker2DBulletEnv``
  uses it — link damping left at PyBullet's 0.04, contact ERP 0.9, one ``stepSimulation``
  of ``substeps`` internal substeps with the torques set once, and the torso pose, the
  site positions and the contacts read as that call left them (the link poses of the
  last internal substep before its integration, one substep stale). Floor and robot each
  get √friction (pybullet_envs: 0.8 × 0.8). ``"roboschool-mjcf"`` (Walker2d v2): the same,
  the robot built by PyBullet's MJCF importer.
- ``"webots"`` (Atlas v1): ``"bipedbench"`` with 20 solver iterations (the servos);
  ``"webots-soft"`` (Atlas v2): that, exact cylinders and fresh contact manifolds at every
  physics step (its soft contact).

In all, joint damping comes from the description and the default velocity motors are
disabled. Joint armature is not modelled by PyBullet. A description's soft contact
(``RobotDescription.contact``) is Bullet's per-point contact stiffness and damping on every
robot link, with its restitution (the floor's 1 leaves it: Bullet multiplies the two) above
``restitutionVelocityThreshold``: ODE's soft contact, point for point.
"""

from __future__ import annotations

import functools
import tempfile
import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pybullet

from bipedbench.backends.pybullet_actuators import held_laws, laws_for
from bipedbench.backends.pybullet_model import load_model
from bipedbench.backends.pybullet_settings import SETTINGS
from bipedbench.geometry import quat_multiply, quat_to_matrix, quat_to_rpy
from bipedbench.interface import BipedState, BodyFigures, ModelFigures, Snapshot
from bipedbench.robots.description import RobotDescription


@dataclass(frozen=True)
class LinkFigures:
    """What :meth:`PyBulletBackend.link_figures` reads: per PyBullet link (fused bodies).

    Attributes:
        figures: mass properties, joint ranges and anchors per link, at q = 0.
        frames: link name → (frame position (3,), quaternion (w, x, y, z)) at q = 0.
    """

    figures: ModelFigures
    frames: dict[str, tuple[np.ndarray, np.ndarray]]


class _Client:
    """Calls into one PyBullet physics server (``pybullet_utils.BulletClient``'s idea,
    without its per-call ``inspect`` overhead, which costs more than a physics step)."""

    def __init__(self) -> None:
        self.id = pybullet.connect(pybullet.DIRECT)

    def __getattr__(self, name: str):
        fn = functools.partial(getattr(pybullet, name), physicsClientId=self.id)
        setattr(self, name, fn)  # resolved once per function name
        return fn

    def disconnect(self) -> None:
        pybullet.disconnect(physicsClientId=self.id)


class PyBulletBackend:
    """A robot description simulated by PyBullet (its own DIRECT connection)."""

    name: ClassVar[str] = "pybullet"

    def __init__(self, robot: RobotDescription, settings: str = "bipedbench") -> None:
        try:
            self._settings = config = SETTINGS[settings]
        except KeyError:
            known = ", ".join(SETTINGS)
            raise ValueError(f"unknown PyBullet settings {settings!r}; known: {known}") from None
        self.robot = robot
        self.settings = settings
        self._p = p = _Client()
        # Release the physics server when the backend is garbage collected without close():
        # each connection holds tens of MB.
        self._release = weakref.finalize(self, _disconnect, p.id)
        model = load_model(p, robot, config)
        self._floor, self._body, self._fused = model.floor, model.body, model.fused
        self._frame_offset, self._link_index = model.frame_offset, model.link_index
        self._movable, self._joint_index = model.movable, model.joint_index
        joint_index = model.joint_index
        sim_robot = self._fused.robot
        self._joints = [joint_index[j] for j in robot.sagittal_joints]
        self._torso = self._link_index[sim_robot.root.name]
        self._feet = [self._link_index[f] for f in sim_robot.feet]
        self._planar = [joint_index[n] for n in robot.planar_joint_names]
        # Sites: (PyBullet link, position in that link's frame), or a fixed world point.
        self._site_links = sorted(
            {self._link_index[site.body] for site in sim_robot.sites if site.body is not None}
        )
        self._site_rows = [
            (None, np.asarray(site.pos, float))
            if site.body is None
            else (
                self._site_links.index(self._link_index[site.body]),
                self._frame_offset[site.body] + np.asarray(site.pos, float),
            )
            for site in sim_robot.sites
        ]
        self._torso_offset = self._frame_offset[sim_robot.root.name]

        # One control law per actuator kind (pybullet_actuators.LAWS)
        self._laws = laws_for(p, self._body, self._joints, robot)
        self._held = held_laws(p, self._body, joint_index, robot)
        # every unit, the action's and the held servos': what each physics step commands
        self._every_law = (*(law for _, law in self._laws), *self._held)
        if config.internal_substeps and not all(
            law.holds_through_substeps for _, law in self._laws
        ):
            raise ValueError(
                f"{settings!r} settings: internal substeps hold a fixed torque only, not "
                "a law evaluated at every physics step (PD, servo)"
            )
        self._torque = np.zeros(6)
        self._steps = 0
        self._push: np.ndarray | None = None
        self._initial_state = p.saveState()

    # --- stepping ----------------------------------------------------------------

    def reset(self, joint_pos: np.ndarray) -> BipedState:
        p = self._p
        # Restoring the saved initial state: the rigid contacts' results are history-free.
        p.restoreState(self._initial_state)
        for j, q in zip(self._joints, joint_pos, strict=True):
            p.resetJointState(self._body, j, float(q), 0.0)
        self._torque = np.zeros(6)
        self._steps = 0
        self._push = None
        if not self._settings.stale_reads:
            p.performCollisionDetection()
        return self.state()

    def push(self, impulse: np.ndarray) -> None:
        """Applies ``impulse`` (3,) N s to the root body during the next step: as a force
        over its first ``stepSimulation`` call (one physics step, or all of a control step's
        internal substeps with the ``"roboschool"`` settings)."""
        self._push = np.asarray(impulse, float).reshape(3)

    def _apply_push(self) -> None:
        if self._push is None:
            return
        duration = (
            self.robot.control_dt if self._settings.internal_substeps else self.robot.physics_dt
        )
        com = self._p.getLinkState(self._body, self._torso, computeForwardKinematics=1)[0]
        self._p.applyExternalForce(
            self._body, self._torso, (self._push / duration).tolist(), com, pybullet.WORLD_FRAME
        )
        self._push = None

    def step(self, action: np.ndarray) -> BipedState:
        p = self._p
        for rows, law in self._laws:
            law.start(action if rows is None else action[rows])
        # "roboschool": one stepSimulation of the robot's substeps, the command held through
        for _ in range(1 if self._settings.internal_substeps else self.robot.substeps):
            for law in self._every_law:
                law.before_physics_step()
            self._apply_push()
            if self._settings.cold_contacts:
                self._drop_contact_manifolds()
            p.stepSimulation()
        if len(self._laws) == 1:
            self._torque = self._laws[0][1].torque()
        else:
            for rows, law in self._laws:
                self._torque[rows] = law.torque()
        self._steps += 1
        if not self._settings.stale_reads:
            # Contacts of the current configuration (stepSimulation reports those found
            # before its integration).
            p.performCollisionDetection()
        return self.state()

    def _drop_contact_manifolds(self) -> None:
        """Lifts the robot 100 m through a collision pass and puts it back exactly: the
        next ``stepSimulation`` finds its contacts anew (``PyBulletSettings.cold_contacts``)."""
        p, z = self._p, self._planar[1]
        height, speed = p.getJointState(self._body, z)[:2]
        p.resetJointState(self._body, z, height + 100.0, speed)
        p.performCollisionDetection()
        p.resetJointState(self._body, z, height, speed)

    # --- reading -----------------------------------------------------------------

    def _joint_pos_vel(self) -> tuple[np.ndarray, np.ndarray]:
        states = self._p.getJointStates(self._body, self._joints)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def state(self) -> BipedState:
        p = self._p
        q, qd = self._joint_pos_vel()
        fresh = not self._settings.stale_reads
        link = p.getLinkState(
            self._body, self._torso, computeLinkVelocity=1, computeForwardKinematics=fresh
        )
        (cx, cy, cz), frame_pos, frame_quat, (vx, vy, vz), (wx, wy, wz) = (
            link[0],
            link[4],
            link[5],
            link[6],
            link[7],
        )
        x, y, z, w = frame_quat
        if self._torso_offset.any():  # the torso's own frame, away from its link's
            frame_pos = np.asarray(frame_pos) + quat_to_matrix((w, x, y, z)) @ self._torso_offset
        # PyBullet gives the velocity of the link's centre of mass; move it to the frame:
        # v_frame = v_com + ω × (p_frame − p_com), written out (np.cross is slow on 3-vectors).
        rx, ry, rz = frame_pos[0] - cx, frame_pos[1] - cy, frame_pos[2] - cz
        lin_vel = np.array([vx + wy * rz - wz * ry, vy + wz * rx - wx * rz, vz + wx * ry - wy * rx])
        foot_contact = np.zeros(2, dtype=bool)
        for c in p.getContactPoints(bodyA=self._body, bodyB=self._floor):
            if c[3] in self._feet:
                foot_contact[self._feet.index(c[3])] = True
        other = np.zeros(2, dtype=bool)
        if self.robot.self_collision:
            for c in p.getContactPoints(bodyA=self._body, bodyB=self._body):
                for link_a, link_b in ((c[3], c[4]), (c[4], c[3])):
                    if link_a in self._feet and link_b != link_a:
                        other[self._feet.index(link_a)] = True
        return BipedState(
            time=self._steps * self.robot.control_dt,
            torso_pos=np.array(frame_pos),
            torso_rpy=quat_to_rpy(w, x, y, z),
            torso_lin_vel=lin_vel,
            joint_pos=q,
            joint_vel=qd,
            joint_torque=np.array(self._torque, dtype=float),
            foot_contact=foot_contact,
            foot_other_contact=other,
            site_pos=self._site_positions(fresh),
        )

    def _site_positions(self, fresh: bool) -> np.ndarray:
        if not self._site_rows:
            return np.zeros((0, 3))
        frames = []
        for s in self._p.getLinkStates(
            self._body, self._site_links, computeForwardKinematics=fresh
        ):
            x, y, z, w = s[5]
            frames.append((np.asarray(s[4]), quat_to_matrix((w, x, y, z))))
        out = np.empty((len(self._site_rows), 3))
        for i, (link, local) in enumerate(self._site_rows):
            if link is None:
                out[i] = local
            else:
                pos, rot = frames[link]
                out[i] = pos + rot @ local
        return out

    def render(
        self, width: int, height: int, target: np.ndarray, distance: float, elevation: float
    ) -> np.ndarray:
        """An RGB side view (the camera on the −y side, looking at ``target``), drawn by
        PyBullet's software renderer (TinyRenderer: no display or GPU needed)."""
        view = pybullet.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[float(v) for v in target],
            distance=distance,
            yaw=0.0,
            pitch=elevation,
            roll=0.0,
            upAxisIndex=2,
        )
        projection = pybullet.computeProjectionMatrixFOV(
            fov=45.0, aspect=width / height, nearVal=0.05, farVal=50.0
        )
        _, _, rgba, _, _ = self._p.getCameraImage(
            width, height, view, projection, renderer=pybullet.ER_TINY_RENDERER
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3].copy()

    def link_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        links = {}
        for name in {self._fused.group[b.name] for b in self.robot.bodies}:
            s = self._p.getLinkState(self._body, self._link_index[name], computeForwardKinematics=1)
            x, y, z, w = s[5]
            quat = np.array([w, x, y, z])
            links[name] = (np.array(s[4]) + quat_to_matrix(quat) @ self._frame_offset[name], quat)
        out = {}
        for body in self.robot.bodies:
            pos, quat = links[self._fused.group[body.name]]
            offset_pos, offset_quat = self._fused.offset[body.name]
            out[body.name] = (
                pos + quat_to_matrix(quat) @ offset_pos,
                np.array(quat_multiply(quat, offset_quat)),
            )
        return out

    def held_servos(self) -> tuple[np.ndarray, np.ndarray]:
        """(angles, |torques|) of ``robot.held_servos``' joints, rad and N m (the torques
        over the last physics step); empty arrays for a robot without any."""
        if not self._held:
            return np.zeros(0), np.zeros(0)
        (law,) = self._held
        return law.angles(), np.abs(law.torque())

    def momentum(self) -> np.ndarray:
        total = np.zeros(3)
        for link in self._link_index.values():
            state = self._p.getLinkState(
                self._body, link, computeLinkVelocity=1, computeForwardKinematics=1
            )
            total += self._p.getDynamicsInfo(self._body, link)[0] * np.asarray(state[6])
        return total

    def model_figures(self) -> ModelFigures:
        """Figures per description body.

        A body that is a PyBullet link of its own is read from PyBullet. PyBullet holds
        a fused body only as part of its link (:meth:`link_figures` reads those), so for
        a fused body the mass and inertia are the description's share and its centre of
        mass is placed by PyBullet's link frame.
        """
        links = self.link_figures()
        frames = links.frames
        bodies = {}
        for body in self.robot.bodies:
            link = self._fused.group[body.name]
            if self._fused.members[link] == (body.name,):
                bodies[body.name] = links.figures.bodies[link]
                continue
            pos, quat = frames[link]
            offset_pos, offset_quat = self._fused.offset[body.name]
            local_com = offset_pos + quat_to_matrix(offset_quat) @ np.asarray(body.inertial.com)
            bodies[body.name] = BodyFigures(
                mass=body.inertial.mass,
                com=pos + quat_to_matrix(quat) @ local_com,
                principal_inertia=np.sort(np.linalg.eigvalsh(body.inertial.tensor())),
            )
        return ModelFigures(
            bodies=bodies,
            joint_ranges=links.figures.joint_ranges,
            joint_anchors=links.figures.joint_anchors,
        )

    def link_figures(self) -> LinkFigures:
        """Figures of the links PyBullet holds (locked bodies fused), read from PyBullet,
        at q = 0, with each link's frame (position, quaternion (w, x, y, z))."""
        p = self._p
        saved = p.saveState()
        for j in self._movable:
            p.resetJointState(self._body, j, 0.0, 0.0)
        bodies, anchors, ranges, frames = {}, {}, {}, {}
        for body in self._fused.robot.bodies:
            link = self._link_index[body.name]
            dynamics = p.getDynamicsInfo(self._body, link)
            state = p.getLinkState(self._body, link, computeForwardKinematics=1)
            bodies[body.name] = BodyFigures(
                mass=float(dynamics[0]),
                com=np.array(state[0]),
                principal_inertia=np.sort(np.array(dynamics[2])),
            )
            x, y, z, w = state[5]
            quat = np.array([w, x, y, z])
            frame = np.array(state[4]) + quat_to_matrix(quat) @ self._frame_offset[body.name]
            frames[body.name] = (frame, quat)
            if body.joint is not None:
                # The joint sits at the origin of the body's frame (with the importer
                # layout it moves a massless link of its own, not the body's link).
                info = p.getJointInfo(self._body, self._joint_index[body.joint.name])
                lower, upper = float(info[8]), float(info[9])
                # lower > upper: no joint-limit constraint (build_urdf)
                ranges[body.joint.name] = (lower, upper) if lower <= upper else (-np.inf, np.inf)
                anchors[body.joint.name] = frame
        p.restoreState(saved)
        p.removeState(saved)
        figures = ModelFigures(bodies=bodies, joint_ranges=ranges, joint_anchors=anchors)
        return LinkFigures(figures=figures, frames=frames)

    # --- snapshots ---------------------------------------------------------------

    def snapshot(self) -> Snapshot:
        state_id = self._p.saveState()
        snap = Snapshot(
            backend=self.name, data=(self._p.id, state_id, self._steps, self._torque.copy())
        )
        weakref.finalize(snap, _remove_state, weakref.ref(self), state_id)
        return snap

    def restore(self, snapshot: Snapshot) -> None:
        _, state_id, steps, torque = self._own(snapshot)
        self._p.restoreState(state_id)
        self._steps = steps
        self._torque = torque.copy()

    def snapshot_to_array(self, snapshot: Snapshot) -> np.ndarray:
        """``snapshot`` as bytes (a uint8 array): its step count and torques, then the world
        as a ``.bullet`` file (``saveBullet``), which an identical env in another process
        restores exactly (:meth:`snapshot_from_array`)."""
        _, state_id, steps, torque = self._own(snapshot)
        current = self._p.saveState()
        try:
            self._p.restoreState(state_id)
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "state.bullet"
                self._p.saveBullet(str(path))
                world = np.frombuffer(path.read_bytes(), np.uint8)
        finally:
            self._p.restoreState(current)
            self._p.removeState(current)
        head = np.concatenate([np.array([steps], np.int64), np.asarray(torque, np.float64)])
        return np.concatenate([head.view(np.uint8), world])

    def snapshot_from_array(self, data: np.ndarray) -> Snapshot:
        """The snapshot that :meth:`snapshot_to_array` wrote, as a state of this server."""
        data = np.ascontiguousarray(data, np.uint8)
        head = 8 * (1 + len(self._torque))
        if data.size <= head:
            raise ValueError(f"a PyBullet snapshot needs more than {head} bytes, got {data.size}")
        steps = int(data[:8].view(np.int64)[0])
        torque = data[8:head].view(np.float64).copy()
        current = self._p.saveState()
        try:
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "state.bullet"
                path.write_bytes(data[head:].tobytes())
                try:
                    self._p.restoreState(fileName=str(path))
                except pybullet.error as exc:
                    raise ValueError(f"not a PyBullet snapshot of this model: {exc}") from None
            state_id = self._p.saveState()
        finally:
            self._p.restoreState(current)
            self._p.removeState(current)
        snap = Snapshot(backend=self.name, data=(self._p.id, state_id, steps, torque))
        weakref.finalize(snap, _remove_state, weakref.ref(self), state_id)
        return snap

    def _own(self, snapshot: Snapshot) -> tuple:
        if snapshot.backend != self.name:
            raise ValueError(f"cannot restore a {snapshot.backend} snapshot into {self.name}")
        if snapshot.data[0] != self._p.id:
            # saveState lives inside one physics server; it means nothing in another.
            raise ValueError("a PyBullet snapshot can only be restored into the env that took it")
        return snapshot.data

    # --- the simulation, for tests and tools that measure it directly -----------------------
    @property
    def client(self) -> Any:
        """The PyBullet client of this backend's own server (``client.getLinkState(...)``)."""
        return self._p

    @property
    def body_id(self) -> int:
        """The robot's body in :attr:`client`."""
        return self._body

    @property
    def joint_indices(self) -> list[int]:
        """PyBullet joint indices of the robot's sagittal joints, in the description's order."""
        return list(self._joints)

    @property
    def link_indices(self) -> dict[str, int]:
        """Link name → PyBullet link index."""
        return dict(self._link_index)

    @property
    def foot_links(self) -> list[int]:
        """Link indices of the feet, in the description's order."""
        return list(self._feet)

    @property
    def planar_joint_indices(self) -> list[int]:
        """Joint indices of the root's planar joints (x, z, pitch)."""
        return list(self._planar)

    @property
    def floor_id(self) -> int:
        """The floor's body in :attr:`client`."""
        return self._floor

    def close(self) -> None:
        if self._p is not None:
            self._release()  # disconnects, once
            self._p = None

    def __deepcopy__(self, memo: dict) -> PyBulletBackend:
        raise TypeError(
            "a PyBullet env cannot be copied: its simulator lives in a physics server that a "
            "copy would share; make another env (gymnasium.make) instead"
        )

    def __getstate__(self) -> dict:
        raise TypeError(
            "a PyBullet env cannot be pickled: its simulator lives in a physics server of "
            "this process; make another env (gymnasium.make) instead"
        )


def _disconnect(client_id: int) -> None:
    if pybullet.getConnectionInfo(physicsClientId=client_id)["isConnected"]:
        pybullet.disconnect(physicsClientId=client_id)


def _remove_state(backend_ref: weakref.ref, state_id: int) -> None:
    backend = backend_ref()
    if backend is not None and backend._p is not None:
        backend._p.removeState(state_id)
