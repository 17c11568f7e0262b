"""Does a rollout walk? A verdict per episode, from what every bipedbench env reports.

An episode **walks** when it reached the time limit (it did not end in a fall), the robot
moved at least :attr:`WalkCriteria.min_displacement` forward over the episode
(``info["x_position"]`` at its last step minus at reset) *and* its right foot made at least
:attr:`WalkCriteria.min_right_heel_strikes` heel strikes (debounced 0→1 changes of
``info["foot_contacts"][0]``, the gait reward's rule, :func:`bipedbench.rewards.gait.heel_strikes`,
with a debounce of :data:`DEBOUNCE_SECONDS`, the same duration for every robot).

A fall is never a walk: an episode that the env terminated (the alive rule, or a simulator
instability) before its time limit fails, however far it got. Without that rule a policy
that runs forward and falls after 2.5 of Atlas' 4 s passed (the v0 pilot, RESULTS): a run
is not a walk that cannot go on.

The contact debounce is a duration: Walker2d's gait reward debounces over 3 control steps,
49.5 ms. At Atlas' 4 ms step the same 3 steps are 12 ms, short enough that a foot skimming
the floor during a run counts 9–16 strikes per 2.5 s; 49.5 ms is 12 Atlas steps
(:func:`debounce_steps`).

The anchor, Walker2d (legs of 1.01 m, episodes of 1000 steps of 16.5 ms = 16.5 s): 5 m is an
average of 0.3 m/s over a full episode, a slow walk (trained walkers reach 1–2 m/s), and out
of reach of the two optima that look good on return alone — standing still for the alive
bonus (return ≈ 1000, no displacement) and lunging forward to fall (≈ 100 steps, 1–3 m).
Ten right heel strikes are ten gait cycles: a robot that slides or hops on one planted foot
while pushing with the other moves but does not step. Both must hold.

Every other robot gets the anchor's thresholds scaled (:func:`criteria_for`) from its leg
length L and episode duration T, each by what its rationale depends on:

- ``min_displacement`` = 5 m · L / 1.01 m: the distance that keeps a lunge-and-fall out
  scales with the legs (a fall covers one to three leg lengths, however long the episode);
- ``min_right_heel_strikes`` = ⌈10 · √(1.01 m / L) · T / 16.5 s⌉: walks of the same Froude
  number step at a cadence ∝ √(g / L), over the episode's duration.

Atlas (L = 0.870 m, 1000 steps of 4 ms = 4 s): 4.31 m, 3 right heel strikes and a debounce of
12 steps, without a fall — a walk of
≥ 1.08 m/s on average (Froude number ≈ 0.14, a human's normal walk; the paper's Atlas runs at
≈ 2.85 m/s) with a gait cycle under 1.3 s. Standing (no displacement, no strike) fails it, and
so does falling: a TD3 pilot policy that shuffled 3.1 m forward in 1.7 s before falling
(benchmarks/results/atlas.md, "Atlas pilot") does not walk. The thresholds are recorded with
every result (a run's ``config.json``, ``walk_criteria``) and are never tuned per run.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from bipedbench.rewards.gait import GaitRewardParams, heel_strikes

#: The verdict's version, recorded with cached verdicts: 1, distance and strikes with the
#: gait reward's 3-step debounce; 2, the debounce in seconds and falls refused.
VERDICT_VERSION = 2

#: The anchor robot's figures (module docstring): Walker2d's legs, episode duration and
#: control step.
ANCHOR_LEG_LENGTH = 1.01
ANCHOR_EPISODE_SECONDS = 16.5
ANCHOR_CONTROL_DT = 0.0165
#: The verdict's contact debounce, s: the gait reward's 3 steps at Walker2d's 16.5 ms.
DEBOUNCE_SECONDS = GaitRewardParams().debounce * ANCHOR_CONTROL_DT


def debounce_steps(control_dt: float) -> int:
    """:data:`DEBOUNCE_SECONDS` in control steps of ``control_dt`` s (at least 1)."""
    return max(1, round(DEBOUNCE_SECONDS / control_dt))


@dataclass(frozen=True)
class WalkCriteria:
    """Thresholds of the ``walks`` verdict (module docstring)."""

    min_displacement: float = 5.0
    """Forward displacement over the episode, m."""
    min_right_heel_strikes: int = 10
    """Debounced right heel strikes in the episode."""
    debounce: int = GaitRewardParams().debounce
    """Contact debounce, control steps (:data:`DEBOUNCE_SECONDS` at the robot's step)."""
    debounce_seconds: float = DEBOUNCE_SECONDS
    """The same debounce, s."""
    refuses_falls: bool = True
    """An episode that ended before its time limit does not walk."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def criteria_for(
    leg_length: float, episode_seconds: float, control_dt: float = ANCHOR_CONTROL_DT
) -> WalkCriteria:
    """The anchor's thresholds scaled to a robot of legs ``leg_length`` (m) whose episodes
    last ``episode_seconds`` at control steps of ``control_dt`` (s) (module docstring);
    Walker2d's own give exactly 5 m, 10 strikes and a 3-step debounce."""
    if not (leg_length > 0 and episode_seconds > 0 and control_dt > 0):
        raise ValueError(f"leg length, episode duration and control step must be > 0, got "
                         f"{leg_length}, {episode_seconds}, {control_dt}")  # fmt: skip
    time = episode_seconds / ANCHOR_EPISODE_SECONDS
    ratio = leg_length / ANCHOR_LEG_LENGTH
    anchor = WalkCriteria()
    displacement = round(anchor.min_displacement * ratio, 2)
    strikes = math.ceil(round(anchor.min_right_heel_strikes * time / math.sqrt(ratio), 6))
    return WalkCriteria(
        min_displacement=displacement,
        min_right_heel_strikes=max(strikes, 1),
        debounce=debounce_steps(control_dt),
    )


def criteria_for_env(env: Any) -> WalkCriteria:
    """The criteria of a bipedbench env's robot (any wrapper around it); the anchor's for an
    env that is not a bipedbench robot env."""
    inner = getattr(env, "unwrapped", env)
    task, dt = getattr(inner, "task", None), getattr(inner, "dt", None)
    config = getattr(task, "config", None)
    if config is None or not isinstance(dt, float) or not hasattr(config, "leg_length"):
        return WalkCriteria()
    return criteria_for(config.leg_length, config.max_episode_steps * dt, dt)


@dataclass(frozen=True)
class WalkVerdict:
    """One episode's verdict and the numbers it is made from."""

    displacement: float
    right_heel_strikes: int
    walks: bool
    fell: bool = False
    """The episode ended before its time limit (terminated: fallen, or unstable)."""


def walk_verdict(
    x_start: float,
    x_end: float,
    right_contacts: np.ndarray,
    criteria: WalkCriteria = WalkCriteria(),
    fell: bool = False,
) -> WalkVerdict:
    """The verdict of an episode that started at ``x_start``, ended at ``x_end`` (m), with
    right-foot contacts ``right_contacts`` (T,) at each step, and that ended in a fall
    (``fell``: terminated before its time limit) or not."""
    strikes = len(heel_strikes(np.asarray(right_contacts, bool), criteria.debounce))
    displacement = float(x_end - x_start)
    walks = (
        displacement >= criteria.min_displacement
        and strikes >= criteria.min_right_heel_strikes
        and not (fell and criteria.refuses_falls)
    )
    return WalkVerdict(displacement, strikes, bool(walks), bool(fell))
