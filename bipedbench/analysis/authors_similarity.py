"""The paper's gait similarity as its authors' code computes it, and the choices in between.

The suite's measure (:mod:`bipedbench.analysis.gait_similarity`) reads the paper's text. The
authors' analysis code (hzm2016/SAC-AWMP at e7fb68f: ``read_joint_angle_gait`` and
``plot_gait_angle`` in ``results/result_analysis.py``, ``calc_cos_similarity`` in
``code/utils/utils.py``; read for facts, nothing copied) makes five choices differently.
Each is a field of :class:`Choices`; :data:`AUTHORS` sets them as that code does, :data:`SUITE`
as the suite's measure does, and :func:`similarity` computes the cosine under any mix:

1. **Angles** (``normalised``). Authors: the joint positions as the observation holds them,
   normalised to [−1, 1] over the joint ranges (``obs[8:20:2]``); the human curves are then
   normalised over the same ranges (the env's: Walker2d's paper ranges hip −25°…115°, knee
   0°…150°, ankle ±45°; the paper's figure caption prints hip −45°…115°). Suite: degrees.
   With the initial angle subtracted this is a per-joint scale and leaves the cosine as it
   is; without the subtraction the range's mid-point enters the cosine.
2. **Initial-angle subtraction** (``subtract_initial``). Both subtract the mean curve's
   first value before the cosine: the authors' ``plot_gait_angle`` (the function of the
   paper's four methods, Walker2d and Atlas) subtracts it from the robots' and the human's
   mean curves and then prints the similarity; their older ``plot_gait`` (three methods)
   prints it before subtracting. Both are offered; :data:`AUTHORS` follows
   ``plot_gait_angle``.
3. **Gait boundaries** (``boundaries``). Authors (``"median11"``): each foot's contact after
   an 11-sample median filter (``scipy.signal.medfilt``); every 0→1 edge starts a gait, a gait
   is the samples from one edge up to, not including, the next, kept when it has more than
   25 samples — and, as their counter does, the samples before the first edge count as a
   gait too, while the last gait (from the second-to-last edge on, merged with what follows
   the last edge) does not. Suite (``"debounce"``): the gait
   reward's 3-step debounced heel strikes, a gait from one strike to the next, both ends
   included, kept when longer than 25 steps.
4. **Resampling** (``resample``). Authors (``"fourier"``): ``scipy.signal.resample`` of each
   gait to 100 points (periodic, Fourier). Suite (``"linear"``): linear interpolation at 100
   points over the gait's phase.
5. **Legs** (``pool_legs``). Authors: the right and the left leg's gaits averaged together
   as one curve per joint, per episode, and the episodes' curves averaged. Suite: each leg's
   gaits of all episodes averaged, a cosine per leg, and the two cosines averaged.

The human reference is the suite's (Schwartz 2008, ``load_human_gait``), resampled linearly
to 100 points in both measures: the authors' own curves (``data/joint_angle.xls``) are not in
their repository, so their numbers cannot be reproduced, only their choices.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, replace
from typing import Literal

import numpy as np

from bipedbench.analysis.gait_similarity import (
    JOINTS,
    POINTS,
    HumanGait,
    cosine_similarity,
    gait_cycles,
    load_human_gait,
)
from bipedbench.analysis.gait_similarity import resample as linear_resample

#: The authors' median filter length, samples, and shortest gait, samples (> 25).
MEDIAN_SAMPLES = 11
MIN_GAIT_SAMPLES = 25
_LEGS = {"right": ((0, 1, 2), 0), "left": ((3, 4, 5), 1)}


@dataclass(frozen=True)
class Choices:
    """The five open choices of the similarity (module docstring)."""

    normalised: bool
    subtract_initial: bool
    boundaries: Literal["median11", "debounce"]
    resample: Literal["fourier", "linear"]
    pool_legs: bool

    def to_dict(self) -> dict:
        return asdict(self)


AUTHORS = Choices(normalised=True, subtract_initial=True, boundaries="median11",
                  resample="fourier", pool_legs=True)  # fmt: skip
SUITE = Choices(normalised=False, subtract_initial=True, boundaries="debounce",
                resample="linear", pool_legs=False)  # fmt: skip
MEASURES = {"suite": SUITE, "authors": AUTHORS}
#: Each choice flipped on its own, from the suite's measure (the ablation's rows).
FLIPS = {
    "normalised": lambda c: replace(c, normalised=not c.normalised),
    "subtract_initial": lambda c: replace(c, subtract_initial=not c.subtract_initial),
    "boundaries": lambda c: replace(
        c, boundaries="debounce" if c.boundaries == "median11" else "median11"
    ),
    "resample": lambda c: replace(c, resample="linear" if c.resample == "fourier" else "fourier"),
    "pool_legs": lambda c: replace(c, pool_legs=not c.pool_legs),
}


def authors_gaits(contact: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) sample ranges [start, stop) of one foot's gaits as the authors' code cuts
    them (choice 3): median filter, 0→1 edges, the samples before the first edge included,
    those from the second-to-last edge on not, more than 25 samples each."""
    from scipy.signal import medfilt

    filtered = medfilt(np.asarray(contact, float), MEDIAN_SAMPLES)
    edges = [i for i in range(1, len(filtered)) if filtered[i] - filtered[i - 1] == 1]
    bounds = [0, *edges[:-1]]  # their counter closes a gait one edge late
    return [(a, b) for a, b in itertools.pairwise(bounds) if b - a > MIN_GAIT_SAMPLES]


def _segments(contact: np.ndarray, boundaries: str) -> list[np.ndarray]:
    """Index arrays of one foot's gaits under choice 3."""
    if boundaries == "median11":
        return [np.arange(a, b) for a, b in authors_gaits(contact)]
    return [np.arange(a, b + 1) for a, b in gait_cycles(np.asarray(contact, bool))]


def _resampled(curve: np.ndarray, how: str, points: int) -> np.ndarray:
    if how == "fourier":
        from scipy.signal import resample

        return resample(curve, points, axis=0)
    return linear_resample(curve, points)


@dataclass(frozen=True)
class ChoiceSimilarity:
    """The cosine per joint and their mean (the paper's number) under ``choices``."""

    choices: Choices
    joints: dict[str, float]
    score: float
    gaits: int

    def to_dict(self) -> dict:
        return {"choices": self.choices.to_dict(), "score": self.score,
                "joints": dict(self.joints), "gaits": self.gaits}  # fmt: skip


def similarity(
    joint_pos: list[np.ndarray],
    contacts: list[np.ndarray],
    joint_ranges: np.ndarray,
    choices: Choices = AUTHORS,
    human: HumanGait | None = None,
    points: int = POINTS,
) -> ChoiceSimilarity:
    """The similarity of episodes (``joint_pos`` (T, 6) rad in the canonical order,
    ``contacts`` (T, 2) right/left) to ``human`` under ``choices``; ``joint_ranges`` (6, 2)
    rad are the env's, over which choice 1 normalises. A joint without gaits scores NaN."""
    human = human or load_human_gait()
    ranges = np.asarray(joint_ranges, float)[:3]  # right leg: the same ranges as the left
    mid, half = ranges.mean(axis=1), (ranges[:, 1] - ranges[:, 0]) / 2
    target = linear_resample(human.mean, points)
    if choices.normalised:
        target = (np.radians(target) - mid) / half

    def angles(q: np.ndarray, cols: tuple[int, ...]) -> np.ndarray:
        a = np.asarray(q, float)[:, cols]
        return (a - mid) / half if choices.normalised else np.degrees(a)

    gaits = 0
    if choices.pool_legs:  # per episode, both legs' gaits averaged; then over episodes
        episode_curves = []
        for q, c in zip(joint_pos, contacts, strict=True):
            curves = [
                _resampled(angles(q, cols)[idx], choices.resample, points)
                for cols, foot in _LEGS.values()
                for idx in _segments(np.asarray(c)[:, foot], choices.boundaries)
            ]
            gaits += len(curves)
            if curves:
                episode_curves.append(np.mean(curves, axis=0))
        means = [np.mean(episode_curves, axis=0)] if episode_curves else []
    else:  # per leg, all episodes' gaits averaged
        means = []
        for cols, foot in _LEGS.values():
            curves = [
                _resampled(angles(q, cols)[idx], choices.resample, points)
                for q, c in zip(joint_pos, contacts, strict=True)
                for idx in _segments(np.asarray(c)[:, foot], choices.boundaries)
            ]
            gaits += len(curves)
            if curves:
                means.append(np.mean(curves, axis=0))
    if choices.subtract_initial:
        target = target - target[0]
        means = [m - m[0] for m in means]
    joints = {}
    for k, name in enumerate(JOINTS):
        values = [cosine_similarity(m[:, k], target[:, k]) for m in means]
        joints[name] = float(np.mean(values)) if values else math.nan
    return ChoiceSimilarity(choices, joints, float(np.mean(list(joints.values()))), gaits)
