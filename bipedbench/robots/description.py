"""Simulator-independent robot descriptions.

A robot is described once, here in core, and every backend builds its simulator's model
from that description. The description carries everything the dynamics depend on
(bodies, inertias, collision primitives, joints with ranges, actuators, feet), in SI
units and in one convention:

- the world is z-up, x is forward, the robot walks along +x in the x–z plane;
- every body has a frame (``pos``/``quat`` relative to its parent's frame) and an
  explicit inertial (mass, centre of mass, inertia tensor about the centre of mass in
  the body frame); no simulator derives inertia from geometry;
- the root body is connected to the world by three *planar* joints (slide x, slide z,
  hinge y about ``planar_anchor``, the root frame's origin unless a robot says otherwise)
  — the Walker2d's planar constraint and the Atlas' boom are the same thing;
- the six sagittal joints use the paper's sign convention: positive angles are hip and
  knee flexion and ankle dorsiflexion. Joint axes are chosen so that this holds, so no
  backend ever flips a sign;
- a body without a joint is rigidly attached to its parent (locked joints).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from bipedbench.geometry import quat_multiply, quat_to_matrix

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]  # (w, x, y, z)

IDENTITY_QUAT: Quat = (1.0, 0.0, 0.0, 0.0)

#: The simulator settings presets every backend knows (``RobotModel.sim_settings`` names one;
#: each backend's docstring says what each means to it; a test checks each backend's own
#: table has exactly these).
SIM_SETTINGS: tuple[str, ...] = (
    "bipedbench",
    "roboschool",
    "roboschool-mjcf",
    "webots",
    "webots-soft",
)

#: Short names of the six sagittal joints, in the canonical order used by the
#: observation, the action and every per-joint array of the state.
SAGITTAL_JOINTS: tuple[str, ...] = ("rh", "rk", "ra", "lh", "lk", "la")


@dataclass(frozen=True)
class Capsule:
    """A capsule between two points of its body's frame."""

    radius: float
    start: Vec3
    end: Vec3


@dataclass(frozen=True)
class Box:
    """A box with half-extents ``half_size``, centred at ``pos``, rotated by ``quat``."""

    half_size: Vec3
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: Quat = IDENTITY_QUAT


@dataclass(frozen=True)
class Sphere:
    """A sphere centred at ``pos``."""

    radius: float
    pos: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Cylinder:
    """A cylinder along the local z axis of (``pos``, ``quat``), ``length`` long."""

    radius: float
    length: float
    pos: Vec3 = (0.0, 0.0, 0.0)
    quat: Quat = IDENTITY_QUAT


Geom = Capsule | Box | Sphere | Cylinder


@dataclass(frozen=True)
class Site:
    """A named point whose world position every backend reports (``BipedState.site_pos``).

    Attributes:
        name: unique site name.
        body: the body it is fixed to, or ``None`` for a point fixed in the world.
        pos: position in that body's frame (or in the world), m.
    """

    name: str
    body: str | None
    pos: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Inertial:
    """Mass properties of a body.

    Attributes:
        mass: kg.
        com: centre of mass in the body frame, m.
        inertia: (ixx, iyy, izz, ixy, ixz, iyz) about the centre of mass, body axes, kg m².
    """

    mass: float
    com: Vec3
    inertia: tuple[float, float, float, float, float, float]

    def tensor(self) -> np.ndarray:
        """The 3×3 inertia tensor."""
        ixx, iyy, izz, ixy, ixz, iyz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


@dataclass(frozen=True)
class Joint:
    """A hinge joint at the origin of its child body's frame.

    Attributes:
        name: joint name, unique in the robot.
        axis: unit axis in the child body frame (chosen so positive = flexion).
        range: (lower, upper) limit, rad.
        damping: viscous damping, N m s / rad.
        armature: rotor inertia added to the joint, kg m² (not every simulator models it).
        limited: whether ``range`` is a hard stop of the simulation; without one (Atlas-v2,
            as its Webots world) the range only sets where actions map and how the
            observation normalises.
    """

    name: str
    axis: Vec3
    range: tuple[float, float]
    damping: float = 0.0
    armature: float = 0.0
    limited: bool = True


@dataclass(frozen=True)
class SoftContact:
    """A compliant robot–floor contact, per contact point (Webots' ODE soft contact).

    Attributes:
        stiffness: spring per contact point, N/m (ODE: softERP / (softCFM · dt)).
        damping: damper per contact point, N s/m (ODE: (1 − softERP) / softCFM).
        restitution: bounce coefficient of impacts faster than ``bounce_velocity``.
        bounce_velocity: the impact speed below which nothing bounces, m/s.
    """

    stiffness: float
    damping: float
    restitution: float = 0.0
    bounce_velocity: float = 0.0


@dataclass(frozen=True)
class Body:
    """A rigid body.

    Attributes:
        name: unique body name.
        parent: name of the parent body, or ``None`` for the root.
        pos: origin of this body's frame in the parent's frame (root: in the world at
            reset, before the planar joints move it).
        quat: orientation of this body's frame in the parent's frame.
        inertial: mass properties.
        geoms: collision primitives, in this body's frame.
        joint: the hinge to the parent; ``None`` means rigidly attached (locked).
    """

    name: str
    parent: str | None
    pos: Vec3
    inertial: Inertial
    geoms: tuple[Geom, ...] = ()
    joint: Joint | None = None
    quat: Quat = IDENTITY_QUAT


@dataclass(frozen=True)
class TorqueActuator:
    """Torque control: ``torque = clip(action, -1, 1) * max_torque``."""

    joint: str
    max_torque: float
    kind: Literal["torque"] = "torque"


@dataclass(frozen=True)
class PDActuator:
    """Position control by a PD law evaluated at every physics step.

    ``torque = clip(kp * (target - q) - kd * qdot, -effort, effort)``; the action in
    [-1, 1] maps linearly onto the joint's range to give ``target``.
    """

    joint: str
    kp: float
    kd: float
    effort: float
    kind: Literal["pd"] = "pd"


@dataclass(frozen=True)
class ServoActuator:
    """A Webots position motor (the paper's Atlas): a speed-limited velocity servo.

    At every physics step the joint motor is commanded the velocity
    ``v = clip(gain · (target − q), ±max_velocity)`` (Webots' ``Motor`` position control
    with ``controlPID`` P = ``gain``, I = D = 0), and the simulator's joint motor reaches
    that velocity with at most ``max_torque`` (a velocity constraint of the solver, as in
    Webots' ODE; MuJoCo: a stiff velocity actuator under its implicit integrator). A step
    of the target is therefore followed as a first-order lag of ``1 / gain`` seconds,
    capped at ``max_velocity``, and a load above ``max_torque`` saturates the motor. The
    action in [-1, 1] maps linearly onto the joint's range to give ``target``.
    """

    joint: str
    max_torque: float
    gain: float = 10.0
    max_velocity: float = 12.0
    kind: Literal["servo"] = "servo"


Actuator = TorqueActuator | PDActuator | ServoActuator


def torque_limit(actuator: Actuator) -> float:
    """The most torque ``actuator`` applies, N m (the denominator of τ/τ_max)."""
    if isinstance(actuator, PDActuator):
        return actuator.effort
    return actuator.max_torque


def with_torque_limit(actuator: Actuator, limit: float) -> Actuator:
    """``actuator`` with its torque limit set to ``limit`` N m (motor-strength changes)."""
    if isinstance(actuator, PDActuator):
        return dataclasses.replace(actuator, effort=limit)
    return dataclasses.replace(actuator, max_torque=limit)


@dataclass(frozen=True)
class RobotDescription:
    """Everything a backend needs to build the robot and its world.

    Attributes:
        name: robot name (e.g. ``"walker2d"``).
        bodies: all bodies, parents before children; ``bodies[0]`` is the root.
        actuators: one per sagittal joint, in the canonical order.
        sagittal_joints: names of the six actuated joints, in the canonical order
            ``rh, rk, ra, lh, lk, la``.
        feet: names of the (right, left) foot bodies.
        control_dt: duration of one control step, s.
        substeps: physics steps per control step.
        friction: sliding friction coefficient of robot–floor contacts (the combined
            coefficient; each backend sets its own per-geom values to produce it).
        self_collision: whether robot bodies collide with each other (a body never
            collides with the bodies of :meth:`collision_excluded`: its ancestors and
            whatever is rigidly attached to them).
        planar_joint_names: names for the root's (slide x, slide z, hinge y) joints.
        planar_anchor: where the hinge y of the planar joints sits, in the root frame
            (Roboschool's walker pivots about a point on the floor, not about its torso).
        gravity: magnitude of gravity, m/s².
        slope: the floor's slope along +x, rad (> 0 uphill), simulated by tilting gravity
            in the x–z plane: g = (−g sin slope, 0, −g cos slope).
        sites: named points whose world positions the backends report.
        contact: the robot–floor contact model, or ``None`` for each simulator's default.
        held_servos: servos on joints outside the six (no action drives them) that hold their
            joint at 0 with at most their torque (Atlas-v2's back pitch and neck: the authors'
            world sets them to 0 at reset and never commands them again).
        source: where the figures come from.
    """

    name: str
    bodies: tuple[Body, ...]
    actuators: tuple[Actuator, ...]
    sagittal_joints: tuple[str, ...]
    feet: tuple[str, str]
    control_dt: float
    substeps: int
    friction: float
    self_collision: bool = False
    planar_joint_names: tuple[str, str, str] = ("root_x", "root_z", "root_pitch")
    planar_anchor: Vec3 = (0.0, 0.0, 0.0)
    gravity: float = 9.81
    slope: float = 0.0
    sites: tuple[Site, ...] = ()
    contact: SoftContact | None = None
    held_servos: tuple[ServoActuator, ...] = ()
    source: str = ""
    _by_name: dict[str, Body] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        by_name: dict[str, Body] = {}
        for i, body in enumerate(self.bodies):
            if body.name in by_name:
                raise ValueError(f"{self.name}: duplicate body {body.name!r}")
            if i == 0 and body.parent is not None:
                raise ValueError(f"{self.name}: the first body must be the root")
            if i > 0 and body.parent not in by_name:
                raise ValueError(f"{self.name}: body {body.name!r} listed before its parent")
            by_name[body.name] = body
        object.__setattr__(self, "_by_name", by_name)
        joints = {b.joint.name for b in self.bodies if b.joint is not None}
        if len(self.sagittal_joints) != 6 or not set(self.sagittal_joints) <= joints:
            raise ValueError(f"{self.name}: sagittal_joints must name six hinge joints")
        if tuple(a.joint for a in self.actuators) != self.sagittal_joints:
            raise ValueError(f"{self.name}: one actuator per sagittal joint, in order")
        for foot in self.feet:
            self.body(foot)
        held = [s.joint for s in self.held_servos]
        if not set(held) <= joints - set(self.sagittal_joints) or len(set(held)) != len(held):
            raise ValueError(f"{self.name}: held servos need distinct joints outside the six")
        site_names = [s.name for s in self.sites]
        if len(set(site_names)) != len(site_names):
            raise ValueError(f"{self.name}: duplicate site names in {site_names}")
        for site in self.sites:
            if site.body is not None:
                self.body(site.body)

    @property
    def root(self) -> Body:
        return self.bodies[0]

    @property
    def physics_dt(self) -> float:
        return self.control_dt / self.substeps

    def body(self, name: str) -> Body:
        try:
            return self._by_name[name]
        except KeyError:
            raise ValueError(f"{self.name}: no body {name!r}") from None

    def joint(self, name: str) -> Joint:
        for body in self.bodies:
            if body.joint is not None and body.joint.name == name:
                return body.joint
        raise ValueError(f"{self.name}: no joint {name!r}")

    def joint_body(self, joint_name: str) -> Body:
        """The body whose joint is ``joint_name``."""
        for body in self.bodies:
            if body.joint is not None and body.joint.name == joint_name:
                return body
        raise ValueError(f"{self.name}: no joint {joint_name!r}")

    def ancestors(self, name: str) -> list[str]:
        """Names of the ancestors of body ``name``, nearest first."""
        out = []
        parent = self.body(name).parent
        while parent is not None:
            out.append(parent)
            parent = self.body(parent).parent
        return out

    def rigid_link(self, name: str) -> str:
        """The body that ``name`` moves with: itself if it is the root or has a joint,
        else the rigid link of its parent (locked joints make one rigid link)."""
        body = self.body(name)
        while body.parent is not None and body.joint is None:
            body = self.body(body.parent)
        return body.name

    def collision_excluded(self, name: str) -> list[str]:
        """Bodies that ``name`` never collides with: the other bodies of its own rigid
        link and every body of the rigid links of its ancestors."""
        links = {self.rigid_link(name)} | {self.rigid_link(a) for a in self.ancestors(name)}
        return [b.name for b in self.bodies if b.name != name and self.rigid_link(b.name) in links]

    def joint_ranges(self) -> np.ndarray:
        """(6, 2) ranges of the sagittal joints, canonical order, rad."""
        return np.array([self.joint(j).range for j in self.sagittal_joints])

    def joint_range_scale(self) -> tuple[np.ndarray, np.ndarray]:
        """(mid, half-width) of each sagittal joint's range: ``q = mid + u · half`` maps
        u ∈ [−1, 1] onto the range (PD targets from actions; normalised angles back)."""
        return range_mid_half(self.joint_ranges())

    def total_mass(self) -> float:
        return float(sum(b.inertial.mass for b in self.bodies))

    def gravity_vector(self) -> tuple[float, float, float]:
        """Gravity in the world frame, m/s² (tilted by :attr:`slope`)."""
        if self.slope == 0.0:
            return (0.0, 0.0, -self.gravity)
        return (-self.gravity * math.sin(self.slope), 0.0, -self.gravity * math.cos(self.slope))

    def site_index(self, names: tuple[str, ...]) -> np.ndarray:
        """Indices of the sites ``names`` in :attr:`sites` (rows of ``BipedState.site_pos``)."""
        order = {s.name: i for i, s in enumerate(self.sites)}
        missing = [n for n in names if n not in order]
        if missing:
            raise ValueError(f"{self.name}: no site(s) {missing}; sites: {sorted(order)}")
        return np.array([order[n] for n in names], dtype=np.intp)


def range_mid_half(ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mid, half-width) of (n, 2) ranges."""
    return ranges.mean(axis=1), (ranges[:, 1] - ranges[:, 0]) / 2


# --- inertia of primitives (solid, uniform density) --------------------------------


def capsule_inertial(
    radius: float,
    start: Vec3,
    end: Vec3,
    density: float = 1000.0,
    *,
    box_margin: float | None = None,
) -> Inertial:
    """Exact mass properties of a solid capsule (cylinder + two hemispheres).

    Used to turn density-based models (Roboschool's ``inertiafromgeom``) into explicit
    inertials, so both simulators get identical numbers.

    With ``box_margin``, the mass and centre of mass stay exact but the inertia is that of
    the capsule's bounding box grown by ``box_margin`` on every side, m/12 · (b² + c²):
    what PyBullet's MJCF importer gives a capsule (0.04 m; measured on Roboschool's walker).
    """
    p0, p1 = np.asarray(start, float), np.asarray(end, float)
    length = float(np.linalg.norm(p1 - p0))
    r = radius
    m_cyl = density * math.pi * r**2 * length
    m_hemi = density * (2.0 / 3.0) * math.pi * r**3
    mass = m_cyl + 2 * m_hemi
    # About the capsule's own axes (z along the axis), through its centre.
    i_axial = m_cyl * r**2 / 2 + 2 * m_hemi * 2 * r**2 / 5
    # Hemisphere's centre of mass sits 3r/8 from its flat face.
    d = length / 2 + 3 * r / 8
    i_hemi_own = m_hemi * (2 * r**2 / 5 - (3 * r / 8) ** 2)
    i_trans = m_cyl * (r**2 / 4 + length**2 / 12) + 2 * (i_hemi_own + m_hemi * d**2)
    if box_margin is not None:
        across, along = 2 * r + 2 * box_margin, length + 2 * r + 2 * box_margin
        i_trans = mass / 12 * (across**2 + along**2)
        i_axial = mass / 12 * (2 * across**2)
    local = np.diag([i_trans, i_trans, i_axial])
    axis = (p1 - p0) / length if length > 0 else np.array([0.0, 0.0, 1.0])
    rot = _rotation_from_z(axis)
    tensor = rot @ local @ rot.T
    com = (p0 + p1) / 2
    return Inertial(
        mass=mass,
        com=(float(com[0]), float(com[1]), float(com[2])),
        inertia=(
            float(tensor[0, 0]),
            float(tensor[1, 1]),
            float(tensor[2, 2]),
            float(tensor[0, 1]),
            float(tensor[0, 2]),
            float(tensor[1, 2]),
        ),
    )


def _rotation_from_z(axis: np.ndarray) -> np.ndarray:
    """A rotation matrix whose third column is ``axis``."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def quat_from_z_to(direction: np.ndarray) -> Quat:
    """The quaternion (w, x, y, z) rotating +z onto ``direction`` (shortest arc)."""
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -1 + 1e-12:
        return (0.0, 1.0, 0.0, 0.0)
    axis = np.cross(z, d)
    w = 1.0 + c
    q = np.array([w, *axis])
    q /= np.linalg.norm(q)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


# --- fusing locked bodies ----------------------------------------------------------


def _vec(v: np.ndarray) -> Vec3:
    return (float(v[0]), float(v[1]), float(v[2]))


def _move_geom(geom: Geom, pos: np.ndarray, quat: Quat) -> Geom:
    """``geom`` expressed in a frame where its body's frame sits at (``pos``, ``quat``)."""
    rot = quat_to_matrix(quat)
    if isinstance(geom, Capsule):
        return Capsule(
            geom.radius,
            _vec(pos + rot @ np.asarray(geom.start)),
            _vec(pos + rot @ np.asarray(geom.end)),
        )
    moved = _vec(pos + rot @ np.asarray(geom.pos))
    if isinstance(geom, Sphere):
        return Sphere(geom.radius, moved)
    if isinstance(geom, Box):
        return Box(geom.half_size, moved, quat_multiply(quat, geom.quat))
    if isinstance(geom, Cylinder):
        return Cylinder(geom.radius, geom.length, moved, quat_multiply(quat, geom.quat))
    raise TypeError(f"unsupported geom {geom!r}")


def combine_inertials(parts: list[tuple[Inertial, np.ndarray, Quat]]) -> Inertial:
    """The exact mass properties of rigidly joined parts.

    Args:
        parts: (inertial, frame position, frame orientation) of each part, the frames
            given in the frame of the result.
    """
    mass = sum(p[0].mass for p in parts)
    coms = [pos + quat_to_matrix(q) @ np.asarray(i.com) for i, pos, q in parts]
    com = sum(i.mass * c for (i, _, _), c in zip(parts, coms, strict=True)) / mass
    tensor = np.zeros((3, 3))
    for (inertial, _, q), c in zip(parts, coms, strict=True):
        rot = quat_to_matrix(q)
        d = c - com
        # Rotate into the common frame, then the parallel-axis theorem.
        tensor += rot @ inertial.tensor() @ rot.T
        tensor += inertial.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return Inertial(
        mass=float(mass),
        com=_vec(com),
        inertia=(
            float(tensor[0, 0]),
            float(tensor[1, 1]),
            float(tensor[2, 2]),
            float(tensor[0, 1]),
            float(tensor[0, 2]),
            float(tensor[1, 2]),
        ),
    )


@dataclass(frozen=True)
class FusedRobot:
    """A robot whose locked bodies are merged into their moving ancestors.

    Attributes:
        robot: the fused description (same joints, actuators and feet names mapped to
            the fused bodies that hold them).
        group: original body name → name of the fused body that holds it.
        offset: original body name → (position, quaternion) of its frame in that
            fused body's frame.
        members: fused body name → the original bodies it holds (itself first).
    """

    robot: RobotDescription
    group: dict[str, str]
    offset: dict[str, tuple[np.ndarray, Quat]]
    members: dict[str, tuple[str, ...]]


def fuse_locked_bodies(robot: RobotDescription) -> FusedRobot:
    """Merges every body without a joint into its parent, exactly (rigid attachment).

    The dynamics are unchanged (same total inertia of each rigid group, same collision
    primitives, same joints); a simulator then carries fewer links. Fused bodies take the
    name of the group's moving body (the root, or a body with a joint).
    """
    group: dict[str, str] = {}
    offset: dict[str, tuple[np.ndarray, Quat]] = {}
    members: dict[str, list[str]] = {}
    for body in robot.bodies:
        if body.parent is None or body.joint is not None:
            group[body.name] = body.name
            offset[body.name] = (np.zeros(3), IDENTITY_QUAT)
            members[body.name] = [body.name]
        else:
            head = group[body.parent]
            ppos, pquat = offset[body.parent]
            group[body.name] = head
            offset[body.name] = (
                ppos + quat_to_matrix(pquat) @ np.asarray(body.pos),
                quat_multiply(pquat, body.quat),
            )
            members[head].append(body.name)
    fused = []
    for body in robot.bodies:
        if group[body.name] != body.name:
            continue
        names = members[body.name]
        parts = [(robot.body(n).inertial, *offset[n]) for n in names]
        geoms = tuple(
            _move_geom(g, *offset[n]) if n != body.name else g
            for n in names
            for g in robot.body(n).geoms
        )
        if body.parent is None:
            pos, quat = body.pos, body.quat
        else:
            # The frame relative to the fused parent, which may sit further up.
            ppos, pquat = offset[body.parent]
            pos = _vec(ppos + quat_to_matrix(pquat) @ np.asarray(body.pos))
            quat = quat_multiply(pquat, body.quat)
        fused.append(
            Body(
                name=body.name,
                parent=None if body.parent is None else group[body.parent],
                pos=pos,
                quat=quat,
                inertial=combine_inertials(parts) if len(names) > 1 else body.inertial,
                geoms=geoms,
                joint=body.joint,
            )
        )
    fused_robot = RobotDescription(
        name=robot.name,
        bodies=tuple(fused),
        actuators=robot.actuators,
        sagittal_joints=robot.sagittal_joints,
        feet=(group[robot.feet[0]], group[robot.feet[1]]),
        control_dt=robot.control_dt,
        substeps=robot.substeps,
        friction=robot.friction,
        self_collision=robot.self_collision,
        planar_joint_names=robot.planar_joint_names,
        planar_anchor=robot.planar_anchor,
        gravity=robot.gravity,
        slope=robot.slope,
        sites=tuple(
            site
            if site.body is None
            else Site(
                site.name,
                group[site.body],
                _vec(
                    offset[site.body][0]
                    + quat_to_matrix(offset[site.body][1]) @ np.asarray(site.pos)
                ),
            )
            for site in robot.sites
        ),
        contact=robot.contact,
        held_servos=robot.held_servos,
        source=robot.source,
    )
    return FusedRobot(
        robot=fused_robot,
        group=group,
        offset=offset,
        members={name: tuple(names) for name, names in members.items()},
    )
