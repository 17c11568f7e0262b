"""MuJoCo backend, built with dm_control's MJCF library from a robot description.

The model is assembled with ``dm_control.mjcf`` and run through
``dm_control.mujoco.Physics``; every model element is looked up by name once, at
construction. The step itself calls ``mujoco.mj_step2`` / ``mj_step`` / ``mj_step1``
on the raw model and data (the same sequence as dm_control's ``Physics.step``, without
its per-call warning checks, which cost more than the physics of a small biped), so
that positions, velocities, contacts and body poses read after a step all belong to
the current state.

Simulator settings (not robot figures): implicit-in-velocity integration
(``implicitfast``), MuJoCo's default soft contacts and joint limits, condim 3. The
``"roboschool"`` and ``"roboschool-mjcf"`` settings presets are the same model: what they
change on PyBullet (link damping, contact ERP, internal substeps, stale reads, the robot
built by PyBullet's MJCF importer) has no MuJoCo counterpart, so a Roboschool-parity env on
MuJoCo differs from Roboschool by the simulator alone. ``"webots"`` (Atlas v1) and
``"webots-soft"`` (Atlas v2) are the ``"bipedbench"`` model too (the servos need nothing more
here). A description's soft contact (``RobotDescription.contact``) becomes ``solref`` /
``solimp`` on the floor and the robot (:func:`soft_contact_attributes`). The control laws,
one per actuator kind, are in :mod:`~bipedbench.backends.mujoco_actuators`.
"""

from __future__ import annotations

import ctypes.util
import math
import os
from typing import ClassVar

import numpy as np

if not os.environ.get("DISPLAY") and "MUJOCO_GL" not in os.environ:
    # No display and no choice made by the user: headless EGL where the library exists
    # (rendering works, for bipedbench's envs and Gymnasium's alike), else no GL at all
    # (dm_control probes for a context at import). A MUJOCO_GL the user set is never touched.
    os.environ["MUJOCO_GL"] = "egl" if ctypes.util.find_library("EGL") else "disable"

import mujoco
from dm_control import mjcf

from bipedbench.backends.mujoco_actuators import ServoLaw, held_laws, law_of, laws_for
from bipedbench.geometry import quat_to_rpy
from bipedbench.interface import BipedState, BodyFigures, ModelFigures, Snapshot
from bipedbench.robots.description import (
    SIM_SETTINGS,
    Box,
    Capsule,
    Cylinder,
    Geom,
    RobotDescription,
    Sphere,
)

FLOOR = "floor"
#: Settings presets this backend accepts (both build the same model, see above).
#: Every preset builds the same MuJoCo model (the module docstring).
SETTINGS = SIM_SETTINGS
_STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
#: ODE's contact points under a robot standing on two flat feet: a box on a plane, 4 a foot
#: (:func:`soft_contact_attributes`).
SOFT_CONTACT_POINTS = 8


def build_mjcf(robot: RobotDescription) -> mjcf.RootElement:
    """The MJCF model of ``robot`` on a flat floor."""
    root = mjcf.RootElement(model=robot.name)
    root.compiler.angle = "radian"
    root.compiler.inertiafromgeom = "false"
    root.option.timestep = robot.physics_dt
    root.option.integrator = "implicitfast"
    root.option.gravity = list(robot.gravity_vector())
    # MuJoCo combines the friction of two geoms by their maximum: give both the value.
    friction = [robot.friction, 0.005, 0.0001]
    # and mixes their solref: with a soft contact, floor and robot get the same
    contact = {} if robot.contact is None else soft_contact_attributes(robot)
    # Looks only (render_mode="rgb_array"): a light and a checkered floor; no effect on physics.
    root.worldbody.add("light", pos=[0, 0, 6], dir=[0, 0.3, -1], directional=True)
    checker = root.asset.add(
        "texture", name="grid", type="2d", builtin="checker", width=256, height=256,
        rgb1=[0.82, 0.85, 0.9], rgb2=[0.62, 0.7, 0.85],
    )  # fmt: skip
    grid = root.asset.add("material", name="grid", texture=checker, texrepeat=[8, 8])
    root.worldbody.add(
        "geom",
        name=FLOOR,
        type="plane",
        material=grid,
        size=[0, 0, 1],
        friction=friction,
        condim=3,
        contype=0,
        conaffinity=1,
        **contact,
    )
    robot_affinity = 1 if robot.self_collision else 0
    elements: dict[str, mjcf.Element] = {}
    for body in robot.bodies:
        parent = root.worldbody if body.parent is None else elements[body.parent]
        el = parent.add("body", name=body.name, pos=body.pos, quat=body.quat)
        elements[body.name] = el
        if body.parent is None:
            x, z, pitch = robot.planar_joint_names
            anchor = list(robot.planar_anchor)
            el.add("joint", name=x, type="slide", axis=[1, 0, 0], limited=False, pos=anchor)
            el.add("joint", name=z, type="slide", axis=[0, 0, 1], limited=False, pos=anchor)
            el.add("joint", name=pitch, type="hinge", axis=[0, 1, 0], limited=False, pos=anchor)
        elif body.joint is not None:
            j = body.joint
            el.add(
                "joint",
                name=j.name,
                type="hinge",
                axis=j.axis,
                range=j.range,
                limited=j.limited,
                damping=j.damping,
                armature=j.armature,
            )
        inertial = body.inertial
        el.add("inertial", pos=inertial.com, mass=inertial.mass, fullinertia=inertial.inertia)
        for i, geom in enumerate(body.geoms):
            el.add(
                "geom",
                name=f"{body.name}_geom{i}",
                friction=friction,
                condim=3,
                contype=1,
                conaffinity=robot_affinity,
                **contact,
                **_geom_attributes(geom),
            )
    for site in robot.sites:
        parent = root.worldbody if site.body is None else elements[site.body]
        parent.add("site", name=site.name, pos=list(site.pos))
    if robot.self_collision:
        excluded = {
            tuple(sorted((body.name, other)))
            for body in robot.bodies
            for other in robot.collision_excluded(body.name)
        }
        for name1, name2 in sorted(excluded):
            root.contact.add("exclude", body1=elements[name1], body2=elements[name2])
    for act in robot.actuators:
        law_of(act).add_to_model(root, robot, act)
    for held in robot.held_servos:
        ServoLaw.add_to_model(root, robot, held)
    return root


def soft_contact_attributes(robot: RobotDescription) -> dict:
    """MuJoCo's nearest equivalent of ``robot.contact`` (a spring and damper per contact
    point): ``solref`` in its direct form (−stiffness, −damping) per unit of constraint mass.

    MuJoCo drives every contact of a body towards the same reference acceleration, so a robot
    standing on its contacts moves like one spring–damper whatever their number; ODE sums a
    spring per contact point. The robot standing on two flat feet with
    :data:`SOFT_CONTACT_POINTS` ODE contact points under it gets ODE's total stiffness and
    damping over its mass: the same sag (≈ 1.6 mm for Atlas-v2), natural frequency and damping
    ratio. ``solimp`` ≈ 1 keeps the spring undiluted by MuJoCo's impedance. MuJoCo has no
    restitution: ``contact.restitution`` and ``bounce_velocity`` have no counterpart here.
    """
    c = robot.contact
    per_kg = SOFT_CONTACT_POINTS / robot.total_mass()
    return {
        "solref": [-c.stiffness * per_kg, -c.damping * per_kg],
        "solimp": [0.99, 0.99, 0.001, 0.5, 2.0],
    }


def _geom_attributes(geom: Geom) -> dict:
    if isinstance(geom, Capsule):
        return {"type": "capsule", "size": [geom.radius], "fromto": [*geom.start, *geom.end]}
    if isinstance(geom, Box):
        return {"type": "box", "size": geom.half_size, "pos": geom.pos, "quat": geom.quat}
    if isinstance(geom, Sphere):
        return {"type": "sphere", "size": [geom.radius], "pos": geom.pos}
    if isinstance(geom, Cylinder):
        return {
            "type": "cylinder",
            "size": [geom.radius, geom.length / 2],
            "pos": geom.pos,
            "quat": geom.quat,
        }
    raise TypeError(f"unsupported geom {geom!r}")


class MujocoBackend:
    """A robot description simulated by MuJoCo (through dm_control)."""

    name: ClassVar[str] = "mujoco"

    def __init__(self, robot: RobotDescription, settings: str = "bipedbench") -> None:
        if settings not in SETTINGS:
            raise ValueError(f"unknown MuJoCo settings {settings!r}; known: {', '.join(SETTINGS)}")
        self.robot = robot
        self.settings = settings
        self.physics = mjcf.Physics.from_mjcf_model(build_mjcf(robot))
        self._model = self.physics.model.ptr
        self._data = self.physics.data.ptr
        m = self.physics.model
        self._torso = m.name2id(robot.root.name, "body")
        joints = [m.name2id(j, "joint") for j in robot.sagittal_joints]
        self._qpos_idx = np.array([self._model.jnt_qposadr[j] for j in joints])
        self._qvel_idx = np.array([self._model.jnt_dofadr[j] for j in joints])
        # One control law per actuator kind (mujoco_actuators.LAWS)
        self._laws = laws_for(self.physics, robot)
        self._held = held_laws(self.physics, robot)
        # every unit, the action's and the held servos': what each physics step runs
        self._every_law = (*(law for _, law in self._laws), *self._held)
        self._per_physics_step = bool(self._held) or any(
            law.per_physics_step for _, law in self._laws
        )
        # geom id → 0 (right foot), 1 (left foot), -1 (elsewhere); floor id.
        self._floor = m.name2id(FLOOR, "geom")
        feet = [m.name2id(f, "body") for f in robot.feet]
        body_of_geom = np.asarray(self._model.geom_bodyid)
        self._foot_of_geom = [feet.index(b) if b in feet else -1 for b in body_of_geom.tolist()]
        self._body_ids = {b.name: m.name2id(b.name, "body") for b in robot.bodies}
        self._site_ids = np.array([m.name2id(site.name, "site") for site in robot.sites], int)
        self._velocity = np.zeros(6)
        self._diverged = False
        self._state_buffer_size = mujoco.mj_stateSize(self._model, _STATE_SPEC)
        self._renderer: mujoco.Renderer | None = None
        self._push: np.ndarray | None = None
        self._renderer_size = (0, 0)

    # --- stepping ----------------------------------------------------------------

    def push(self, impulse: np.ndarray) -> None:
        """Applies ``impulse`` (3,) N s to the root body during the next step's first
        physics step."""
        self._push = np.asarray(impulse, float).reshape(3)

    def reset(self, joint_pos: np.ndarray) -> BipedState:
        self._push = None
        for law in self._every_law:
            law.restore(np.zeros(len(law.actuators)))
        mujoco.mj_resetData(self._model, self._data)
        self._diverged = False
        self._data.qpos[self._qpos_idx] = joint_pos
        mujoco.mj_forward(self._model, self._data)
        return self.state()

    def step(self, action: np.ndarray) -> BipedState:
        for rows, law in self._laws:
            law.start(action if rows is None else action[rows])
        if self._per_physics_step:
            return self._step_each_physics_step()
        time_before = self._data.time
        push = self._push
        if push is not None:
            # An impulse J delivered over the first physics step: F = J / dt at the root's
            # centre of mass (xfrc_applied acts there).
            self._data.xfrc_applied[self._torso, :3] = push / self.robot.physics_dt
            self._push = None
        # dm_control's Physics.step sequence: finish the step prepared by the last
        # mj_step1, take the remaining substeps, then bring derived fields up to date.
        mujoco.mj_step2(self._model, self._data)
        if push is not None:
            self._data.xfrc_applied[self._torso, :3] = 0.0
        if self.robot.substeps > 1:
            mujoco.mj_step(self._model, self._data, self.robot.substeps - 1)
        mujoco.mj_step1(self._model, self._data)
        # When MuJoCo meets a bad qpos/qvel/qacc it warns and calls mj_resetData, which
        # sets the time back to 0: the state then looks finite, but the step blew up.
        # (Cheaper than reading the warning counters every step.)
        if self._data.time < time_before + self.robot.control_dt - 0.5 * self.robot.physics_dt:
            self._diverged = True
        return self.state()

    def _step_each_physics_step(self) -> BipedState:
        """A control step of laws commanded from the state at every physics step (the
        servos: the rotors turn at the velocity commanded from the current q, and the solver
        holds the joints to them; ``mujoco_actuators.ServoLaw``)."""
        m, d = self._model, self._data
        time_before = d.time
        push = self._push
        self._push = None
        for k in range(self.robot.substeps):
            for law in self._every_law:
                law.before_physics_step()
            if k == 0 and push is not None:
                d.xfrc_applied[self._torso, :3] = push / self.robot.physics_dt
            mujoco.mj_step1(m, d)  # the velocity-dependent terms of the new rotor speeds
            mujoco.mj_step2(m, d)
            if k == 0 and push is not None:
                d.xfrc_applied[self._torso, :3] = 0.0
        for law in self._every_law:
            law.after_control_step()  # what the solver applied over the last physics step
        mujoco.mj_step1(m, d)
        if d.time < time_before + self.robot.control_dt - 0.5 * self.robot.physics_dt:
            self._diverged = True
        return self.state()

    # --- reading -----------------------------------------------------------------

    def state(self) -> BipedState:
        d = self._data
        mujoco.mj_objectVelocity(
            self._model, d, mujoco.mjtObj.mjOBJ_XBODY, self._torso, self._velocity, 0
        )
        return BipedState(
            time=float(d.time),
            torso_pos=d.xpos[self._torso].copy(),
            torso_rpy=quat_to_rpy(*d.xquat[self._torso]),
            torso_lin_vel=self._velocity[3:].copy(),
            joint_pos=d.qpos[self._qpos_idx],
            joint_vel=d.qvel[self._qvel_idx],
            # the actuators' generalised force at each joint (gear included), N m; a
            # servo's is its constraint row's force
            joint_torque=self._joint_torque(),
            site_pos=d.site_xpos[self._site_ids],
            diverged=self._diverged,
            **self._contacts(),
        )

    def _joint_torque(self) -> np.ndarray:
        if len(self._laws) == 1:
            return self._laws[0][1].torque()
        torque = np.zeros(len(self.robot.actuators))
        for rows, law in self._laws:
            torque[rows] = law.torque()
        return torque

    def _saved(self) -> np.ndarray:
        """The laws' own state (per joint), kept in snapshots after the simulator's."""
        saved = np.zeros(len(self.robot.actuators))
        for rows, law in self._laws:
            saved[slice(None) if rows is None else rows] = law.saved()
        return saved

    def _contacts(self) -> dict[str, np.ndarray]:
        floor = np.zeros(2, dtype=bool)
        other = np.zeros(2, dtype=bool)
        ncon = self._data.ncon
        if ncon:
            # A handful of contacts: a Python loop beats numpy's per-call overhead here.
            foot_of = self._foot_of_geom
            for g1, g2 in self._data.contact.geom[:ncon].tolist():
                for foot, geom in ((foot_of[g1], g2), (foot_of[g2], g1)):
                    if foot >= 0:
                        if geom == self._floor:
                            floor[foot] = True
                        elif foot_of[geom] != foot:
                            other[foot] = True
        return {"foot_contact": floor, "foot_other_contact": other}

    def render(
        self, width: int, height: int, target: np.ndarray, distance: float, elevation: float
    ) -> np.ndarray:
        """An RGB side view (the camera on the −y side, looking at ``target``)."""
        if self._renderer is None or self._renderer_size != (width, height):
            if self._renderer is not None:
                self._renderer.close()
            try:
                self._renderer = mujoco.Renderer(self._model, height, width)
            except (mujoco.FatalError, RuntimeError, AttributeError) as exc:
                raise RuntimeError(
                    f"MuJoCo cannot render here ({exc}; MUJOCO_GL={os.environ.get('MUJOCO_GL')}): "
                    "without a display set MUJOCO_GL=egl before mujoco is first imported (by "
                    "bipedbench or by gymnasium's own MuJoCo envs)"
                ) from None
            self._renderer_size = (width, height)
        camera = mujoco.MjvCamera()
        camera.lookat[:] = target
        camera.distance, camera.azimuth, camera.elevation = distance, 90.0, elevation
        self._renderer.update_scene(self._data, camera)
        return self._renderer.render().copy()

    def link_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        d = self._data
        return {n: (d.xpos[i].copy(), d.xquat[i].copy()) for n, i in self._body_ids.items()}

    def held_servos(self) -> tuple[np.ndarray, np.ndarray]:
        """(angles, |torques|) of ``robot.held_servos``' joints, rad and N m (the torques
        over the last physics step); empty arrays for a robot without any."""
        if not self._held:
            return np.zeros(0), np.zeros(0)
        (law,) = self._held
        return law.angles(), np.abs(law.torque())

    def momentum(self) -> np.ndarray:
        # subtree_linvel from the velocities mj_step1 left (a derived field; the dynamics
        # never read it)
        mujoco.mj_subtreeVel(self._model, self._data)
        return self._data.subtree_linvel[self._torso] * self._model.body_subtreemass[self._torso]

    def model_figures(self) -> ModelFigures:
        data = mujoco.MjData(self._model)
        mujoco.mj_forward(self._model, data)
        m = self.physics.model
        bodies = {
            n: BodyFigures(
                mass=float(self._model.body_mass[i]),
                com=data.xipos[i].copy(),
                principal_inertia=np.sort(self._model.body_inertia[i]),
            )
            for n, i in self._body_ids.items()
        }
        joint_names = [b.joint.name for b in self.robot.bodies if b.joint is not None]
        ranges, anchors = {}, {}
        for name in joint_names:
            j = m.name2id(name, "joint")
            if self._model.jnt_limited[j]:
                ranges[name] = (
                    float(self._model.jnt_range[j, 0]),
                    float(self._model.jnt_range[j, 1]),
                )
            else:
                ranges[name] = (-math.inf, math.inf)  # no hard stop
            anchors[name] = data.xanchor[j].copy()
        return ModelFigures(bodies=bodies, joint_ranges=ranges, joint_anchors=anchors)

    # --- snapshots ---------------------------------------------------------------

    def snapshot(self) -> Snapshot:
        # the simulator's state, then the laws' own (the servos' last torques)
        n = self._state_buffer_size
        buf = np.empty(n + 6)
        mujoco.mj_getState(self._model, self._data, buf[:n], _STATE_SPEC)
        buf[n:] = self._saved()
        return Snapshot(backend=self.name, data=buf)

    def restore(self, snapshot: Snapshot) -> None:
        if snapshot.backend != self.name:
            raise ValueError(f"cannot restore a {snapshot.backend} snapshot into {self.name}")
        n = self._state_buffer_size
        mujoco.mj_setState(self._model, self._data, snapshot.data[:n], _STATE_SPEC)
        for rows, law in self._laws:
            law.restore(snapshot.data[n:] if rows is None else snapshot.data[n:][rows])
        self._diverged = False
        # Recompute the derived fields exactly as the last step left them.
        mujoco.mj_step1(self._model, self._data)

    def snapshot_to_array(self, snapshot: Snapshot) -> np.ndarray:
        """``snapshot`` as bytes (a uint8 array) for :meth:`snapshot_from_array`."""
        if snapshot.backend != self.name:
            raise ValueError(f"cannot convert a {snapshot.backend} snapshot in {self.name}")
        return np.asarray(snapshot.data, np.float64).view(np.uint8).copy()

    def snapshot_from_array(self, data: np.ndarray) -> Snapshot:
        """The snapshot that :meth:`snapshot_to_array` wrote (any process, same model)."""
        data = np.ascontiguousarray(data, np.uint8)
        if data.size != 8 * (self._state_buffer_size + 6):
            raise ValueError(
                f"a MuJoCo snapshot of this model has {8 * (self._state_buffer_size + 6)} "
                f"bytes, got {data.size}"
            )
        return Snapshot(backend=self.name, data=data.view(np.float64).copy())

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.physics.free()
