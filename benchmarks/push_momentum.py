"""How much momentum a push really delivers: the robot's (x, z) momentum one control step after
a pure +x push of J N s on the torso of ``Walker2d-*-v2``, in zero gravity from rest.

An exact integrator gives (J, 0). The simulators' semi-implicit Euler steps do not conserve
linear momentum while the push spins the torso (≈ 0.58 rad/s per N s); the error is first
order in the time step. MuJoCo is also run with its time step divided by 10 and 100 (the
push's force spread over the same duration); PyBullet at the env's own settings only::

    python benchmarks/push_momentum.py
"""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np

import bipedbench

IMPULSES = (5.0, 10.0, 15.0, 30.0, 60.0)
DIVISIONS = (1, 10, 100)


def mujoco_momentum(impulse: float, divisions: int) -> np.ndarray:
    env = gym.make(bipedbench.env_id("walker2d", "mujoco", "v2")).unwrapped
    env.reset(seed=0)
    b = env.backend
    model, data = b._model, b._data
    model.opt.gravity[:] = 0.0
    data.qvel[:] = 0.0
    model.opt.timestep = env.robot.physics_dt / divisions
    mujoco.mj_forward(model, data)
    for k in range(env.robot.substeps * divisions):
        data.xfrc_applied[b._torso, 0] = impulse / env.robot.physics_dt if k < divisions else 0.0
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    out = data.subtree_linvel[b._torso][[0, 2]] * model.body_subtreemass[b._torso]
    env.close()
    return out


def pybullet_momentum(impulse: float) -> np.ndarray:
    env = gym.make(
        bipedbench.env_id("walker2d", "pybullet", "v2"),
        perturbation={"push_impulse": impulse, "push_steps": (1,)},
    ).unwrapped
    env.reset(seed=0)
    b = env.backend
    b._p.setGravity(0, 0, 0)
    for joint in range(b._p.getNumJoints(b._body)):
        b._p.resetJointState(b._body, joint, b._p.getJointState(b._body, joint)[0], 0.0)
    env.step(np.zeros(6))
    total = np.zeros(3)
    for link in b._link_index.values():
        state = b._p.getLinkState(b._body, link, computeLinkVelocity=1, computeForwardKinematics=1)
        total += b._p.getDynamicsInfo(b._body, link)[0] * np.array(state[6])
    env.close()
    return total[[0, 2]]


def main() -> None:
    header = "| J (N s) | " + " | ".join(f"MuJoCo dt/{d}" for d in DIVISIONS) + " | PyBullet |"
    print(header)
    print("|---:|" + "---:|" * (len(DIVISIONS) + 1))
    for impulse in IMPULSES:
        cells = [mujoco_momentum(impulse, d) for d in DIVISIONS] + [pybullet_momentum(impulse)]
        print(f"| {impulse:g} | " + " | ".join(f"{x:.2f}, {z:.2f}" for x, z in cells) + " |")


if __name__ == "__main__":
    main()
