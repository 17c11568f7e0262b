"""The PyBullet models of a robot description: a URDF with one link per body (the frames at the
joints), or the layout PyBullet's MJCF importer builds (global coordinates, Roboschool's
walker). Model writing only; :mod:`bipedbench.backends.pybullet_backend` runs them.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np

from bipedbench.geometry import quat_multiply, quat_to_matrix, quat_to_rpy
from bipedbench.robots.description import (
    Box,
    Capsule,
    Cylinder,
    Geom,
    RobotDescription,
    Sphere,
    quat_from_z_to,
    torque_limit,
)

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
