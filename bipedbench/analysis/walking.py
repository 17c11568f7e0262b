"""Does a rollout walk? A verdict per episode, from what every bipedbench env reports.

An episode **walks** when the robot moved at least :attr:`WalkCriteria.min_displacement`
forward over the episode (``info["x_position"]`` at its last step minus at reset) *and*
its right foot made at least :attr:`WalkCriteria.min_right_heel_strikes` heel strikes
(debounced 0→1 changes of ``info["foot_contacts"][0]``, the gait reward's own rule,
:func:`bipedbench.rewards.gait.heel_strikes`).

Why these thresholds (Walker2d, 1000 steps of 16.5 ms = 16.5 s): 5 m is an average of
0.3 m/s over a full episode, a slow walk (trained walkers reach 1–2 m/s), and out of reach
of the two optima that look good on return alone — standing still for the alive bonus
(return ≈ 1000, no displacement) and lunging forward to fall (≈ 100 steps, 1–3 m). Ten
right heel strikes are ten gait cycles: a robot that slides or hops on one planted foot
while pushing with the other moves but does not step. Both must hold; the thresholds are
parameters, recorded with every result, not tuned per run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bipedbench.rewards.gait import GaitRewardParams, heel_strikes


@dataclass(frozen=True)
class WalkCriteria:
    """Thresholds of the ``walks`` verdict (module docstring)."""

    min_displacement: float = 5.0
    """Forward displacement over the episode, m."""
    min_right_heel_strikes: int = 10
    """Debounced right heel strikes in the episode."""
    debounce: int = GaitRewardParams().debounce
    """Contact debounce, steps (the gait reward's)."""


@dataclass(frozen=True)
class WalkVerdict:
    """One episode's verdict and the two numbers it is made from."""

    displacement: float
    right_heel_strikes: int
    walks: bool


def walk_verdict(
    x_start: float,
    x_end: float,
    right_contacts: np.ndarray,
    criteria: WalkCriteria = WalkCriteria(),
) -> WalkVerdict:
    """The verdict of an episode that started at ``x_start``, ended at ``x_end`` (m), with
    right-foot contacts ``right_contacts`` (T,) at each step."""
    strikes = len(heel_strikes(np.asarray(right_contacts, bool), criteria.debounce))
    displacement = float(x_end - x_start)
    walks = displacement >= criteria.min_displacement and (
        strikes >= criteria.min_right_heel_strikes
    )
    return WalkVerdict(displacement, strikes, bool(walks))
