"""How much momentum a push really delivers: the robot's (x, z) momentum one control step after
a pure +x push of J N s on the torso of ``Walker2d-*-v2``, in zero gravity from rest.

An exact integrator gives (J, 0). The simulators' semi-implicit Euler steps do not conserve
linear momentum while the push spins the torso (≈ 0.58 rad/s per N s); the error is first
order in the time step. MuJoCo is also run with its time step divided by 10 and 100 (the
push's force spread over the same duration); PyBullet at the env's own settings only::

    python -m benchmarks.experiments.push_momentum
"""

from __future__ import annotations

from bipedbench.experiments.robustness import mujoco_push_momentum as mujoco_momentum
from bipedbench.experiments.robustness import pybullet_push_momentum as pybullet_momentum

IMPULSES = (5.0, 10.0, 15.0, 30.0, 60.0)
DIVISIONS = (1, 10, 100)


def main() -> None:
    header = "| J (N s) | " + " | ".join(f"MuJoCo dt/{d}" for d in DIVISIONS) + " | PyBullet |"
    print(header)
    print("|---:|" + "---:|" * (len(DIVISIONS) + 1))
    for impulse in IMPULSES:
        cells = [mujoco_momentum(impulse, d) for d in DIVISIONS] + [pybullet_momentum(impulse)]
        print(f"| {impulse:g} | " + " | ".join(f"{x:.2f}, {z:.2f}" for x, z in cells) + " |")


if __name__ == "__main__":
    main()
