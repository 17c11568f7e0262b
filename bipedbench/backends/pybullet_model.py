"""The PyBullet models of a robot description: a URDF with one link per body (the frames at the
joints), or the layout PyBullet's MJCF importer builds (global coordinates, Roboschool's
walker), and :func:`load_model`, which builds the world from one in a client (floor, robot,
dynamics). Model building only; :mod:`bipedbench.backends.pybullet_backend` runs it.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.sax.saxutils import quoteattr

import numpy as np
import pybullet

from bipedbench.geometry import quat_multiply, quat_to_matrix, quat_to_rpy
from bipedbench.robots.description import (
    Box,
    Capsule,
    Cylinder,
    FusedRobot,
    Geom,
    RobotDescription,
    Sphere,
    capsule_inertial,
    fuse_locked_bodies,
    quat_from_z_to,
    torque_limit,
)

if TYPE_CHECKING:
    from bipedbench.backends.pybullet_settings import PyBulletSettings

WORLD = "world"


def build_urdf(robot: RobotDescription) -> str:
    """The URDF text of ``robot``, rooted at a fixed world link through planar joints."""
    x_name, z_name, pitch_name = robot.planar_joint_names
    lines = [f'<robot name="{robot.name}">', f'  <link name="{WORLD}"/>']
    # Massless links between the planar joints; the subtree below carries the mass.
    for link in (f"{x_name}_link", f"{z_name}_link"):
        lines.append(
            f'  <link name="{link}"><inertial><mass value="0"/>'
            '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        )
    unlimited = '<limit lower="1" upper="-1" effort="0" velocity="1000"/>'  # lower > upper: free
    lines += [
        f'  <joint name="{x_name}" type="prismatic"><parent link="{WORLD}"/>'
        f'<child link="{x_name}_link"/><axis xyz="1 0 0"/>{unlimited}</joint>',
        f'  <joint name="{z_name}" type="prismatic"><parent link="{x_name}_link"/>'
        f'<child link="{z_name}_link"/><axis xyz="0 0 1"/>{unlimited}</joint>',
    ]
    pitch_parent = f"{z_name}_link"
    root = robot.root
    if any(robot.planar_anchor):
        # The hinge sits away from the root frame: a massless pitch link at the anchor,
        # the root fixed to it (as PyBullet's MJCF importer builds Roboschool's walker).
        anchor = np.asarray(root.pos) + quat_to_matrix(root.quat) @ np.asarray(robot.planar_anchor)
        pitch_parent = f"{pitch_name}_link"
        rpy = " ".join(repr(float(v)) for v in quat_to_rpy(*root.quat))
        offset = " ".join(repr(-float(v)) for v in robot.planar_anchor)
        lines += [
            f'  <link name="{pitch_parent}"><inertial><mass value="0"/>'
            '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>',
            f'  <joint name="{pitch_name}" type="continuous"><parent link="{z_name}_link"/>'
            f'<child link="{pitch_parent}"/>'
            f'<origin xyz="{" ".join(repr(float(v)) for v in anchor)}" rpy="{rpy}"/>'
            '<axis xyz="0.0 1.0 0.0"/><dynamics damping="0.0" friction="0"/></joint>',
            f'  <joint name="{pitch_parent}_fixed" type="fixed"><parent link="{pitch_parent}"/>'
            f'<child link={quoteattr(root.name)}/><origin xyz="{offset}" rpy="0 0 0"/></joint>',
        ]
    for body in robot.bodies:
        lines.append(_link_xml(body.name, body.inertial, body.geoms))
        if body.parent is None and pitch_parent != f"{z_name}_link":
            continue  # attached to the pitch link above
        if body.parent is None:
            parent, jtype, name, axis, limit, damping = (
                pitch_parent,
                "continuous",
                pitch_name,
                (0.0, 1.0, 0.0),
                "",
                0.0,
            )
        elif body.joint is None:
            parent, jtype, name, axis, limit, damping = (
                body.parent,
                "fixed",
                f"{body.name}_fixed",
                None,
                "",
                0.0,
            )
        else:
            j = body.joint
            effort = _max_effort(robot, j.name)
            parent, jtype, name, axis, damping = body.parent, "revolute", j.name, j.axis, j.damping
            # lower > upper: PyBullet builds no joint-limit constraint (no hard stop)
            lower, upper = j.range if j.limited else (1.0, -1.0)
            limit = (
                f'<limit lower="{lower!r}" upper="{upper!r}" effort="{effort!r}" velocity="1000"/>'
            )
        rpy = " ".join(repr(float(v)) for v in quat_to_rpy(*body.quat))
        xyz = " ".join(repr(float(v)) for v in body.pos)
        axis_xml = "" if axis is None else f'<axis xyz="{axis[0]!r} {axis[1]!r} {axis[2]!r}"/>'
        lines.append(
            f'  <joint name={quoteattr(name)} type="{jtype}"><parent link={quoteattr(parent)}/>'
            f'<child link={quoteattr(body.name)}/><origin xyz="{xyz}" rpy="{rpy}"/>'
            f'{axis_xml}{limit}<dynamics damping="{damping!r}" friction="0"/></joint>'
        )
    lines.append("</robot>")
    return "\n".join(lines)


def body_world_frames(robot: RobotDescription) -> dict[str, tuple[np.ndarray, tuple]]:
    """Each body's frame in the world at reset (q = 0): (position, quaternion)."""
    frames: dict[str, tuple[np.ndarray, tuple]] = {}
    for body in robot.bodies:
        if body.parent is None:
            frames[body.name] = (np.asarray(body.pos, float), body.quat)
        else:
            pos, quat = frames[body.parent]
            frames[body.name] = (
                pos + quat_to_matrix(quat) @ np.asarray(body.pos, float),
                quat_multiply(quat, body.quat),
            )
    return frames


def _num(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def build_mjcf_importer_layout(robot: RobotDescription, density: float) -> str:
    """MJCF text of ``robot`` in the form of Roboschool's ``walker2d.xml`` (global
    coordinates, capsules by ``fromto``, inertia from the geoms at ``density``), so that
    PyBullet's MJCF importer builds the multibody exactly as it builds pybullet_envs'
    walker: its massless hinge links, float32 numbers, inertia rule, friction and margins.
    Needs bodies without rotations and one capsule each."""
    frames = body_world_frames(robot)
    if any(tuple(q) != (1.0, 0.0, 0.0, 0.0) for _, q in frames.values()):
        raise ValueError("the importer layout needs bodies without rotations")
    x_name, z_name, pitch_name = robot.planar_joint_names
    root = robot.root
    hinge = frames[root.name][0] + np.asarray(robot.planar_anchor, float)
    children: dict[str | None, list] = {}
    for body in robot.bodies:
        children.setdefault(body.parent, []).append(body)
    friction = float(np.sqrt(robot.friction))  # the floor gets the other √ (split friction)

    def geom(body) -> str:
        (g,) = body.geoms
        if not isinstance(g, Capsule):
            raise ValueError("the importer layout needs one capsule per body")
        pos = frames[body.name][0]
        ends = [*(pos + np.asarray(g.start, float)), *(pos + np.asarray(g.end, float))]
        return (
            f'<geom fromto="{_num(ends)}" name={quoteattr(body.name + "_geom")} '
            f'size="{g.radius:.9g}" type="capsule"/>'
        )

    def emit(body, indent: str) -> list[str]:
        lines = [f"{indent}<body name={quoteattr(body.name)}>"]
        if body.parent is None:
            slide = 'armature="0" damping="0" limited="false" stiffness="0"'
            lines += [
                f'{indent}  <joint {slide} axis="1 0 0" name={quoteattr(x_name)} '
                f'pos="{_num(hinge)}" type="slide"/>',
                f'{indent}  <joint {slide} axis="0 0 1" name={quoteattr(z_name)} '
                f'pos="{_num(hinge)}" ref="{float(root.pos[2]):.9g}" type="slide"/>',
                f'{indent}  <joint {slide} axis="0 1 0" name={quoteattr(pitch_name)} '
                f'pos="{_num(hinge)}" type="hinge"/>',
            ]
        else:
            j = body.joint
            if j is None:
                raise ValueError("the importer layout needs a hinge on every body but the root")
            lo, hi = (round(float(np.degrees(v)), 6) for v in j.range)
            lines.append(
                f'{indent}  <joint axis="{_num(j.axis)}" name={quoteattr(j.name)} '
                f'pos="{_num(frames[body.name][0])}" range="{lo:.9g} {hi:.9g}" type="hinge"/>'
            )
        lines.append(f"{indent}  {geom(body)}")
        for child in children.get(body.name, []):
            lines += emit(child, indent + "  ")
        lines.append(f"{indent}</body>")
        return lines

    return "\n".join(
        [
            f'<mujoco model="{robot.name}">',
            '  <compiler angle="degree" coordinate="global" inertiafromgeom="true"/>',
            "  <default>",
            '    <joint armature="0" damping="0" limited="true"/>',
            f'    <geom conaffinity="0" condim="3" contype="1" density="{density:.9g}" '
            f'friction="{friction:.9g} .1 .1"/>',
            "  </default>",
            "  <worldbody>",
            *emit(root, "    "),
            "  </worldbody>",
            "</mujoco>",
        ]
    )


def _max_effort(robot: RobotDescription, joint: str) -> float:
    for act in robot.actuators:
        if act.joint == joint:
            return torque_limit(act)
    return 0.0


def _link_xml(name: str, inertial, geoms: tuple[Geom, ...]) -> str:
    ixx, iyy, izz, ixy, ixz, iyz = inertial.inertia
    com = " ".join(repr(float(v)) for v in inertial.com)
    parts = [
        f'  <link name={quoteattr(name)}><inertial><origin xyz="{com}" rpy="0 0 0"/>'
        f'<mass value="{inertial.mass!r}"/><inertia ixx="{ixx!r}" iyy="{iyy!r}" izz="{izz!r}" '
        f'ixy="{ixy!r}" ixz="{ixz!r}" iyz="{iyz!r}"/></inertial>'
    ]
    for geom in geoms:
        xyz, quat, shape = _geom_xml(geom)
        rpy = " ".join(repr(float(v)) for v in quat_to_rpy(*quat))
        parts.append(
            f'<collision><origin xyz="{" ".join(repr(float(v)) for v in xyz)}" rpy="{rpy}"/>'
            f"<geometry>{shape}</geometry></collision>"
        )
    parts.append("</link>")
    # One element per line: PyBullet's URDF parser fails on some long lines (Atlas' pelvis with
    # its masses scaled by a perturbation: XML_ERROR_PARSING_ATTRIBUTE on valid XML).
    return "\n    ".join(parts)


def _geom_xml(geom: Geom) -> tuple[np.ndarray, tuple[float, ...], str]:
    """(origin position, origin quaternion, URDF geometry element)."""
    if isinstance(geom, Capsule):
        p0, p1 = np.asarray(geom.start, float), np.asarray(geom.end, float)
        length = float(np.linalg.norm(p1 - p0))
        quat = quat_from_z_to(p1 - p0) if length > 0 else (1.0, 0.0, 0.0, 0.0)
        return (p0 + p1) / 2, quat, f'<capsule radius="{geom.radius!r}" length="{length!r}"/>'
    if isinstance(geom, Box):
        size = " ".join(repr(2 * float(v)) for v in geom.half_size)
        return np.asarray(geom.pos), geom.quat, f'<box size="{size}"/>'
    if isinstance(geom, Sphere):
        return np.asarray(geom.pos), (1.0, 0.0, 0.0, 0.0), f'<sphere radius="{geom.radius!r}"/>'
    if isinstance(geom, Cylinder):
        shape = f'<cylinder radius="{geom.radius!r}" length="{geom.length!r}"/>'
        return np.asarray(geom.pos), geom.quat, shape
    raise TypeError(f"unsupported geom {geom!r}")


@dataclass
class LoadedModel:
    """What :func:`load_model` built: PyBullet's ids and the name → index maps.

    Attributes:
        floor: the floor's body id.
        body: the robot's body id.
        fused: the description with its locked bodies fused (PyBullet's links).
        frame_offset: body name → its frame in its PyBullet link's frame.
        joint_index, link_index: joint / link name → PyBullet joint index.
        movable: the indices of the non-fixed joints.
    """

    floor: int
    body: int
    fused: FusedRobot
    frame_offset: dict[str, np.ndarray]
    joint_index: dict[str, int]
    link_index: dict[str, int]
    movable: list[int]


def load_model(p: Any, robot: RobotDescription, config: PyBulletSettings) -> LoadedModel:
    """Builds the world of ``robot`` in client ``p``: gravity and the solver's settings, the
    floor, the robot from its URDF (or the importer layout), friction, contact and damping;
    PyBullet's default velocity motors switched off."""
    p.setGravity(*robot.gravity_vector())
    if config.internal_substeps:
        step_params = {"fixedTimeStep": robot.control_dt, "numSubSteps": robot.substeps}
    else:
        step_params = {"fixedTimeStep": robot.physics_dt, "numSubSteps": 0}
    p.setPhysicsEngineParameter(
        **step_params,
        numSolverIterations=config.solver_iterations,
        deterministicOverlappingPairs=1,
    )
    if config.contact_erp is not None:
        p.setDefaultContactERP(config.contact_erp)
    if config.split_friction:
        floor_friction = robot_friction = float(np.sqrt(robot.friction))
    else:
        floor_friction, robot_friction = 1.0, robot.friction
    plane = p.createCollisionShape(pybullet.GEOM_PLANE)
    floor = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=plane)
    soft = robot.contact
    # Bullet multiplies the two restitutions: the floor's 1 leaves the robot's
    floor_restitution = 0.0 if soft is None else 1.0
    p.changeDynamics(floor, -1, lateralFriction=floor_friction, restitution=floor_restitution)
    if soft is not None:
        p.setPhysicsEngineParameter(restitutionVelocityThreshold=soft.bounce_velocity)

    flags = pybullet.URDF_USE_INERTIA_FROM_FILE
    if config.implicit_cylinders:
        flags |= pybullet.URDF_USE_IMPLICIT_CYLINDER
    if robot.self_collision:
        flags |= (
            pybullet.URDF_USE_SELF_COLLISION | pybullet.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
        )
    fused = fuse_locked_bodies(robot)
    sim_robot = fused.robot
    # Each body's frame in its PyBullet link's frame (the importer layout puts every
    # link frame at the world origin at reset).
    frame_offset = {b.name: np.zeros(3) for b in sim_robot.bodies}
    with tempfile.TemporaryDirectory() as tmp:
        if config.importer_layout:
            if len(sim_robot.bodies) != len(robot.bodies) or robot.self_collision:
                raise ValueError(
                    "the importer layout needs a model without locked bodies or self collision"
                )
            path = Path(tmp) / f"{robot.name}.xml"
            path.write_text(build_mjcf_importer_layout(sim_robot, config.importer_density))
            # pybullet_envs' flags (self collision stays off without URDF_USE_SELF_COLLISION)
            (body,) = p.loadMJCF(
                str(path), flags=pybullet.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
            )
            frames = body_world_frames(sim_robot)
            frame_offset = {name: frame[0] for name, frame in frames.items()}
        else:
            path = Path(tmp) / f"{robot.name}.urdf"
            path.write_text(build_urdf(sim_robot))
            body = p.loadURDF(str(path), useFixedBase=True, flags=flags)

    joint_index: dict[str, int] = {}
    link_index: dict[str, int] = {}
    movable = []
    for i in range(p.getNumJoints(body)):
        info = p.getJointInfo(body, i)
        joint_index[info[1].decode()] = i
        link_index[info[12].decode()] = i
        if info[2] != pybullet.JOINT_FIXED:
            movable.append(i)
    # Disable PyBullet's default velocity motors, so joints move freely under torque.
    p.setJointMotorControlArray(
        body, movable, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(movable)
    )
    damping = (
        {}
        if config.link_damping is None
        else {"linearDamping": config.link_damping, "angularDamping": config.link_damping}
    )
    for link in link_index.values():
        # The importer layout has its friction from the MJCF (a float32, as the importer
        # reads it); its massless hinge links keep PyBullet's defaults, as there.
        friction = {} if config.importer_layout else {"lateralFriction": robot_friction}
        # A soft contact: Bullet's per-point spring and damper, as ODE's
        contact = (
            {"restitution": 0.0}
            if soft is None
            else {
                "restitution": soft.restitution,
                "contactStiffness": soft.stiffness,
                "contactDamping": soft.damping,
            }
        )
        p.changeDynamics(body, link, **contact, **friction, **damping)
    if config.importer_layout:
        _importer_fixups(p, body, sim_robot, config.importer_density, joint_index, link_index)
    return LoadedModel(floor, body, fused, frame_offset, joint_index, link_index, movable)


def _importer_fixups(
    p: Any,
    body_id: int,
    robot: RobotDescription,
    density: float,
    joint_index: dict[str, int],
    link_index: dict[str, int],
) -> None:
    """What the importer does not take from the MJCF: joint damping (v1 has none), and
    masses other than the solid capsule's at ``density`` (a mass perturbation: the
    importer's mass and inertia are scaled by the description's factor)."""
    for body in robot.bodies:
        if body.joint is not None and body.joint.damping:
            joint = joint_index[body.joint.name]
            p.changeDynamics(body_id, joint, jointDamping=body.joint.damping)
        (g,) = body.geoms
        scale = body.inertial.mass / capsule_inertial(g.radius, g.start, g.end, density).mass
        if scale != 1.0:
            link = link_index[body.name]
            mass, _, inertia = p.getDynamicsInfo(body_id, link)[:3]
            p.changeDynamics(
                body_id,
                link,
                mass=mass * scale,
                localInertiaDiagonal=[v * scale for v in inertia],
            )
