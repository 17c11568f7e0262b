"""How PyBullet is stepped and read: the simulator settings presets a robot version names
(``RobotModel.sim_settings``), each field documented in :class:`PyBulletSettings`."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

SOLVER_ITERATIONS = 5


@dataclass(frozen=True)
class PyBulletSettings:
    """How PyBullet is stepped and read (see the module docstring).

    Attributes:
        link_damping: PyBullet's linear and angular link damping (its default is 0.04).
        contact_erp: the default contact ERP, or ``None`` for PyBullet's own.
        internal_substeps: one ``stepSimulation`` call takes the robot's ``substeps``
            internal steps with torques set once (pybullet_envs); else one call per step.
        stale_reads: read poses and contacts as ``stepSimulation`` left them, without a
            forward-kinematics or collision pass of the current state.
        split_friction: floor and robot each get √friction (else floor 1, robot friction).
        importer_layout: build the multibody with PyBullet's MJCF importer from a model in
            global coordinates (:func:`build_mjcf_importer_layout`), as pybullet_envs builds
            Roboschool's walker, else from a URDF with one link per body and its frame at
            its joint (:func:`build_urdf`).
        importer_density: the density the importer computes masses from (importer layout).
        solver_iterations: the constraint solver's iterations per physics step.
        implicit_cylinders: cylinders are Bullet's exact shape
            (``URDF_USE_IMPLICIT_CYLINDER``), not PyBullet's default convex hull of a
            tessellated cylinder, which its 1 mm collision margin makes 1 mm fatter (measured:
            Atlas-v2's heel and toe rods reached 1 mm below its sole).
        cold_contacts: every physics step starts from fresh contact manifolds (the robot is
            lifted clear of the floor through a collision pass, then put back). PyBullet keeps
            its manifolds through ``restoreState``, and with soft contacts (a contact
            stiffness and damping) what they carry changes the next steps: on Atlas-v2 the
            third step after a reset differed by 8e-5 m with the last episode, and the steps
            after a snapshot's restore by 8e-4 m; its own ``warmStartingFactor`` = 0 did not
            remove it. Costs ≈ 14 % of a servo step.
    """

    link_damping: float | None = 0.0
    contact_erp: float | None = None
    internal_substeps: bool = False
    stale_reads: bool = False
    split_friction: bool = False
    importer_layout: bool = False
    importer_density: float = 1000.0
    solver_iterations: int = SOLVER_ITERATIONS
    implicit_cylinders: bool = False
    cold_contacts: bool = False


_ROBOSCHOOL = PyBulletSettings(
    link_damping=None,
    contact_erp=0.9,
    internal_substeps=True,
    stale_reads=True,
    split_friction=True,
)
#: The settings presets (``RobotModel.sim_settings`` names one).
SETTINGS: dict[str, PyBulletSettings] = {
    "bipedbench": PyBulletSettings(),
    "roboschool": _ROBOSCHOOL,
    # Walker2d v2: as "roboschool", and the robot built by PyBullet's MJCF importer, as
    # pybullet_envs builds it (bit-identical simulations).
    "roboschool-mjcf": dataclasses.replace(_ROBOSCHOOL, importer_layout=True),
    # Atlas v1 (servos): each servo is a velocity constraint of the solver, and with 5
    # iterations the held standing pose creeps (the ankles drift under half their torque
    # limit) and falls at step 906; with 20 it stands the whole episode
    # (benchmarks/results/atlas.md, "Atlas v1").
    "webots": PyBulletSettings(solver_iterations=20),
    # Atlas v2 (servos, soft contacts): as "webots", with fresh contact manifolds every
    # physics step, so that resets and restores are history-free
    "webots-soft": PyBulletSettings(
        solver_iterations=20, implicit_cylinders=True, cold_contacts=True
    ),
}
