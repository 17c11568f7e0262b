"""Perturbations for robustness checks: typed, backend-agnostic, recorded with every result.

Two kinds, both applied by core so that every backend gets them the same way:

- **model perturbations** change the robot description before a backend builds it (so each
  simulator gets exactly the same change): ``mass_scale`` (every body's mass and inertia),
  ``torso_mass_scale`` (the root body's, on top), ``friction_scale`` (the robot–floor
  friction coefficient), ``motor_scale`` (torque limits: Walker2d's maximum torques, Atlas'
  PD effort limits), ``damping_scale`` (joint damping) and ``slope_deg`` (a floor sloping up
  along +x by that angle, simulated by tilting gravity in the x–z plane);
- **run-time perturbations** act in the env's step: ``push_impulse`` N s along +x (negative:
  backward) on the root body at each of ``push_steps`` (control steps after reset, 1-based:
  the push acts during that step), ``obs_noise`` (Gaussian std added to every observation
  entry, before the ±5 clip), ``action_noise`` (Gaussian std added to the action before it is
  clipped) and ``action_latency`` (an action takes effect that many control steps later; the
  robot gets zero actions until then). The noise is drawn from the env's own generator, so a
  seeded reset makes a perturbed episode reproducible. The reset observation gets no
  observation noise: an episode starts from a known pose, and the noise starts with the
  first step's observation (as the recorded robustness suites were measured).

Every value is validated once, by :class:`Perturbation` itself, whether it comes from env
kwargs, a TOML suite or a leaderboard claim: numbers only, finite, within range, whole
steps for the latency and the push steps, a push needs its steps; a perturbation that
cannot act on the model (``damping_scale`` on joints without damping) is an error.

Gymnasium users pass them as an env kwarg: ``gym.make(id, perturbation={"mass_scale": 1.2})``
(or a :class:`Perturbation`); ``bipedbench run --env-kwargs`` records them in config.json.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from bipedbench.robots.description import Body, Inertial, torque_limit, with_torque_limit
from bipedbench.robots.model import RobotModel

MAX_SCALE = 100.0
MAX_NOISE = 10.0
MAX_PUSH = 1000.0


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"perturbation {name} must be a number, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"perturbation {name} must be finite, got {value!r}")
    return float(value)


def _whole(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"perturbation {name} must be a whole number of steps, got {value!r}")
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise ValueError(f"perturbation {name} must be a whole number of steps, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class Perturbation:
    """What to perturb (module docstring); the defaults change nothing."""

    mass_scale: float = 1.0
    """Every body's mass and inertia × this."""
    torso_mass_scale: float = 1.0
    """The root body's mass and inertia × this (on top of ``mass_scale``)."""
    friction_scale: float = 1.0
    """The robot–floor friction coefficient × this."""
    motor_scale: float = 1.0
    """Torque limits × this (Walker2d: the maximum torques; Atlas: the PD effort limits)."""
    damping_scale: float = 1.0
    """Joint damping × this."""
    slope_deg: float = 0.0
    """Floor slope along +x, degrees (> 0 uphill)."""
    push_impulse: float = 0.0
    """Impulse on the root body along +x at each push step, N s (< 0 backward)."""
    push_steps: tuple[int, ...] = field(default_factory=tuple)
    """Control steps after reset (1-based) during which the push acts."""
    obs_noise: float = 0.0
    """Std of Gaussian noise added to every observation entry."""
    action_noise: float = 0.0
    """Std of Gaussian noise added to every action entry, before clipping."""
    action_latency: int = 0
    """Control steps between an action and its effect (zero actions until then)."""

    def __post_init__(self) -> None:
        """The one validator of every perturbation, from env kwargs, a TOML suite or a
        leaderboard claim: types, finite values, ranges, whole-step latency and push steps,
        and no push without its steps (each error names the field)."""
        for f in dataclasses.fields(self):
            if f.name not in ("push_steps", "action_latency"):
                object.__setattr__(self, f.name, _number(f.name, getattr(self, f.name)))
        object.__setattr__(self, "action_latency", _whole("action_latency", self.action_latency))
        steps = self.push_steps
        if isinstance(steps, int | float | str | bool) or not hasattr(steps, "__iter__"):
            raise ValueError(f"perturbation push_steps must be a list of control steps, got "
                             f"{steps!r}")  # fmt: skip
        object.__setattr__(self, "push_steps", tuple(_whole("push_steps", s) for s in steps))
        for name in ("mass_scale", "torso_mass_scale", "friction_scale", "motor_scale"):
            if not 0 < getattr(self, name) <= MAX_SCALE:
                raise ValueError(f"perturbation {name} must be in (0, {MAX_SCALE}], got "
                                 f"{getattr(self, name)}")  # fmt: skip
        if not 0 <= self.damping_scale <= MAX_SCALE:
            raise ValueError(f"perturbation damping_scale must be in [0, {MAX_SCALE}], got "
                             f"{self.damping_scale}")  # fmt: skip
        for name in ("obs_noise", "action_noise"):
            if not 0 <= getattr(self, name) <= MAX_NOISE:
                raise ValueError(f"perturbation {name} must be in [0, {MAX_NOISE}], got "
                                 f"{getattr(self, name)}")  # fmt: skip
        if not 0 <= self.action_latency <= 10:
            raise ValueError(f"action_latency must be 0…10 steps, got {self.action_latency}")
        if not abs(self.slope_deg) < 45:
            raise ValueError(f"slope_deg must be within ±45°, got {self.slope_deg}")
        if not abs(self.push_impulse) <= MAX_PUSH:
            raise ValueError(f"push_impulse must be within ±{MAX_PUSH} N s, got "
                             f"{self.push_impulse}")  # fmt: skip
        if any(s < 1 for s in self.push_steps):
            raise ValueError(f"push_steps are 1-based control steps, got {self.push_steps}")
        if self.push_impulse and not self.push_steps:
            raise ValueError("push_impulse needs push_steps (the control steps it acts at)")

    @classmethod
    def from_value(cls, value: Perturbation | dict[str, Any] | None) -> Perturbation:
        """A :class:`Perturbation` from itself, a dict of its fields (unknown ones are an
        error) or ``None`` (no perturbation)."""
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if not isinstance(value, dict):
            raise ValueError(
                f"perturbation must be a dict of fields or a Perturbation, got {value!r}"
            )
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(value) - known)
        if unknown:
            raise ValueError(f"unknown perturbation field(s) {unknown}; known: {sorted(known)}")
        return cls(**value)

    @property
    def is_identity(self) -> bool:
        return self == Perturbation()

    def to_dict(self) -> dict[str, Any]:
        """The fields that differ from no perturbation."""
        default = Perturbation()
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if getattr(self, f.name) != getattr(default, f.name)
        }

    def apply_to_model(self, model: RobotModel) -> RobotModel:
        """``model`` with the model perturbations applied (the run-time ones stay for the env)."""
        d = model.description
        if self.is_identity:
            return model
        root = d.root.name

        def scaled(body: Body) -> Body:
            k = self.mass_scale * (self.torso_mass_scale if body.name == root else 1.0)
            if k == 1.0:
                return body
            i = body.inertial
            inertial = Inertial(i.mass * k, i.com, tuple(v * k for v in i.inertia))
            return dataclasses.replace(body, inertial=inertial)

        if self.damping_scale != 1.0 and not any(
            b.joint is not None and b.joint.damping > 0 for b in d.bodies
        ):
            raise ValueError(
                f"perturbation damping_scale does nothing on {d.name}: its joints have no "
                "damping (Walker2d v1/v2, as Roboschool's)"
            )

        def damped(body: Body) -> Body:
            if body.joint is None or self.damping_scale == 1.0:
                return body
            joint = dataclasses.replace(body.joint, damping=body.joint.damping * self.damping_scale)
            return dataclasses.replace(body, joint=joint)

        def strong(act):
            return with_torque_limit(act, torque_limit(act) * self.motor_scale)

        description = dataclasses.replace(
            d,
            bodies=tuple(damped(scaled(b)) for b in d.bodies),
            actuators=tuple(strong(a) for a in d.actuators),
            friction=d.friction * self.friction_scale,
            slope=d.slope + math.radians(self.slope_deg),
        )
        return dataclasses.replace(model, description=description)
