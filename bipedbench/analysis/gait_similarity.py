"""How human is a robot's gait? The paper's cosine similarity, and trajectory distances.

The paper's measure (its "gait similarity"): cut the joint-angle trajectories at foot
strikes, resample each gait to 100 points, average the gaits, subtract the initial angle,
and take the cosine similarity with the human curve (treated the same way), per joint
(hip, knee, ankle); the score is the mean over the three joints. Decided here, where the
paper is silent:

- **Gaits.** Each leg is cut at its own debounced heel strikes (the gait reward's rule,
  :func:`bipedbench.rewards.gait.heel_strikes`); a gait runs from one strike to the next,
  both ends included, and counts when longer than the gait reward's 25 steps. The right
  leg's gaits give the right hip / knee / ankle curves, the left leg's the left ones, and a
  joint's similarity is the mean over the two legs (over the legs that have gaits).
- **Resampling**: linear interpolation at 100 points evenly spaced in gait phase [0, 1].
- **Human curve**: one speed band of the reference CSV (default ``Free``), resampled the
  same way from its 51 points over 0–100 % of the cycle (0 % = ipsilateral foot strike).

Beside the cosine, what trajectory benchmarks such as LocoMuJoCo compare curves with:
**dynamic time warping** (DTW, sum of |Δ| along the best monotone alignment, divided by the
curve length so it reads in degrees) and the **discrete Fréchet distance** (the largest
|Δ| along the best alignment, degrees) between the offset-removed mean robot curve and the
human mean curve, and the fraction of the robot's curve inside the human mean ± 1 SD band
(both offset-removed). And the gait's numbers: cadence (steps per minute: two steps per
gait), step length (forward distance per step, m) and forward speed (m/s) over the gaits.
"""

from __future__ import annotations

import csv
import itertools
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from bipedbench.rewards.gait import GaitRewardParams, heel_strikes

JOINTS = ("hip", "knee", "ankle")
POINTS = 100
SPEEDS = ("VerySlow", "Slow", "Free", "Fast", "VeryFast")
_COLUMNS = {
    "hip": ("hip_flexion_deg_mean", "hip_flexion_deg_sd"),
    "knee": ("knee_flexion_deg_mean", "knee_flexion_deg_sd"),
    "ankle": ("ankle_dorsiflexion_deg_mean", "ankle_dorsiflexion_deg_sd"),
}


@dataclass(frozen=True)
class HumanGait:
    """A human reference cycle: ``mean`` and ``sd`` (points, 3) in degrees, hip/knee/ankle,
    sampled at ``phase`` (points,) in [0, 1]."""

    speed: str
    phase: np.ndarray
    mean: np.ndarray
    sd: np.ndarray
    source: str


def reference_path() -> Path:
    """The packaged Schwartz (2008) reference CSV (CC-BY-SA; ``bipedbench/data/README.md``)."""
    return Path(str(resources.files("bipedbench") / "data" / "human_gait_schwartz2008.csv"))


def load_human_gait(path: str | Path | None = None, speed: str = "Free") -> HumanGait:
    """One speed band of a reference CSV (default: the packaged one); a missing file,
    column or speed raises ``ValueError`` naming it."""
    path = Path(path) if path is not None else reference_path()
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as exc:
        raise ValueError(f"cannot read the human gait reference {path}: {exc}") from None
    needed = {"speed", "gait_cycle_pct", *(c for pair in _COLUMNS.values() for c in pair)}
    missing = sorted(needed - set(rows[0] if rows else ()))
    if missing:
        raise ValueError(f"{path}: missing column(s) {missing}")
    rows = [r for r in rows if r["speed"] == speed]
    if len(rows) < 2:
        raise ValueError(f"{path}: no rows for speed {speed!r}")
    try:
        pct = np.array([float(r["gait_cycle_pct"]) for r in rows])
        mean = np.array([[float(r[_COLUMNS[j][0]]) for j in JOINTS] for r in rows])
        sd = np.array([[float(r[_COLUMNS[j][1]]) for j in JOINTS] for r in rows])
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    order = np.argsort(pct)
    return HumanGait(speed, pct[order] / 100.0, mean[order], sd[order], str(path))


# --- gait cycles and curves ----------------------------------------------------------------


def gait_cycles(
    contacts: np.ndarray, min_steps: int | None = None, debounce: int | None = None
) -> list[tuple[int, int]]:
    """(start, end) steps of the complete gaits of one foot: consecutive heel strikes more
    than ``min_steps`` apart (defaults: the gait reward's 25 and debounce 3)."""
    p = GaitRewardParams()
    min_steps = p.min_gait_steps if min_steps is None else min_steps
    strikes = heel_strikes(np.asarray(contacts, bool), p.debounce if debounce is None else debounce)
    return [(int(a), int(b)) for a, b in itertools.pairwise(strikes) if b - a > min_steps]


def resample(curve: np.ndarray, points: int = POINTS) -> np.ndarray:
    """``curve`` (n, …) linearly resampled to ``points`` samples evenly spaced in phase."""
    curve = np.asarray(curve, float)
    old = np.linspace(0.0, 1.0, len(curve))
    new = np.linspace(0.0, 1.0, points)
    flat = curve.reshape(len(curve), -1)
    out = np.stack([np.interp(new, old, flat[:, k]) for k in range(flat.shape[1])], axis=1)
    return out.reshape((points, *curve.shape[1:]))


def mean_gait(
    angles: np.ndarray, cycles: list[tuple[int, int]], points: int = POINTS
) -> np.ndarray:
    """The mean over ``cycles`` of ``angles[start:end + 1]`` resampled to ``points``."""
    if not cycles:
        raise ValueError("no complete gait to average")
    return np.mean([resample(angles[a : b + 1], points) for a, b in cycles], axis=0)


def cosine_similarity(a: np.ndarray, b: np.ndarray) -> float:
    """cos∠(a, b) of two curves; 0 when either is all zeros."""
    a, b = np.ravel(a), np.ravel(b)
    norm = float(np.linalg.norm(a) * np.linalg.norm(b))
    return float(a @ b) / norm if norm > 0 else 0.0


def dtw_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Dynamic time warping of two 1-D curves: the least sum of |a_i − b_j| over monotone
    alignments, divided by len(a) + len(b) (a per-sample distance, in the curves' unit)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    cost = np.abs(a[:, None] - b[None, :])
    acc = np.full((len(a) + 1, len(b) + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, len(a) + 1):
        for j in range(1, len(b) + 1):
            acc[i, j] = cost[i - 1, j - 1] + min(acc[i - 1, j], acc[i, j - 1], acc[i - 1, j - 1])
    return float(acc[-1, -1] / (len(a) + len(b)))


def frechet_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Discrete Fréchet distance of two 1-D curves (Eiter & Mannila): the least, over
    monotone couplings, of the largest |a_i − b_j|."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    cost = np.abs(a[:, None] - b[None, :])
    acc = np.empty_like(cost)
    for i in range(len(a)):
        for j in range(len(b)):
            if i == 0 and j == 0:
                prev = -np.inf
            elif i == 0:
                prev = acc[0, j - 1]
            elif j == 0:
                prev = acc[i - 1, 0]
            else:
                prev = min(acc[i - 1, j], acc[i - 1, j - 1], acc[i, j - 1])
            acc[i, j] = max(prev, cost[i, j])
    return float(acc[-1, -1])


# --- the whole analysis ----------------------------------------------------------------------


@dataclass
class JointSimilarity:
    """One joint's measures (degrees; curves offset-removed)."""

    cosine: float
    dtw_deg: float
    frechet_deg: float
    in_band: float


@dataclass
class GaitSimilarity:
    """The gait-similarity report of a set of episodes (module docstring).

    Attributes:
        joints: hip / knee / ankle → measures (mean over the legs with gaits).
        score: the paper's number, the mean of the three cosines.
        gaits: complete gaits found (right, left).
        cadence: steps per minute; step_length: m; speed: m/s (over the right leg's gaits).
        robot_curve: (points, 3) mean offset-removed right-leg curve, degrees.
        human: the reference used.
    """

    joints: dict[str, JointSimilarity]
    score: float
    gaits: tuple[int, int]
    cadence: float
    step_length: float
    speed: float
    robot_curve: np.ndarray | None
    robot_sd: np.ndarray | None
    human: HumanGait = field(repr=False)

    def to_dict(self) -> dict:
        return {
            "score": self.score,
            "joints": {k: vars(v) for k, v in self.joints.items()},
            "gaits": {"right": self.gaits[0], "left": self.gaits[1]},
            "cadence_steps_per_min": self.cadence,
            "step_length_m": self.step_length,
            "speed_m_per_s": self.speed,
            "human_reference": {"speed": self.human.speed, "source": self.human.source},
        }


def gait_similarity(
    joint_pos: list[np.ndarray],
    contacts: list[np.ndarray],
    x_position: list[np.ndarray],
    dt: float,
    human: HumanGait | None = None,
    points: int = POINTS,
) -> GaitSimilarity:
    """The report for episodes given as per-episode arrays: ``joint_pos`` (T, 6) rad in the
    canonical order (rh, rk, ra, lh, lk, la), ``contacts`` (T, 2) bool (right, left),
    ``x_position`` (T,) m of the root; ``dt`` the control step, s."""
    human = human or load_human_gait()
    target = resample(human.mean, points)
    target = target - target[0]
    band_lo = target - resample(human.sd, points)
    band_hi = target + resample(human.sd, points)
    per_leg: dict[str, list[np.ndarray]] = {}
    counts = []
    speed_cycles: list[tuple[float, float]] = []  # (duration s, distance m) per right gait
    for leg, (cols, foot) in {"right": ((0, 1, 2), 0), "left": ((3, 4, 5), 1)}.items():
        curves, n = [], 0
        for q, c, x in zip(joint_pos, contacts, x_position, strict=True):
            cycles = gait_cycles(np.asarray(c)[:, foot])
            n += len(cycles)
            curves += [resample(np.degrees(q[a : b + 1][:, cols]), points) for a, b in cycles]
            if leg == "right":
                speed_cycles += [((b - a) * dt, float(x[b] - x[a])) for a, b in cycles]
        counts.append(n)
        if curves:
            per_leg[leg] = curves
    joints: dict[str, JointSimilarity] = {}
    for k, name in enumerate(JOINTS):
        measures = []
        for curves in per_leg.values():
            mean = np.mean(curves, axis=0)[:, k]
            mean = mean - mean[0]
            measures.append(
                (
                    cosine_similarity(mean, target[:, k]),
                    dtw_distance(mean, target[:, k]),
                    frechet_distance(mean, target[:, k]),
                    float(np.mean((mean >= band_lo[:, k]) & (mean <= band_hi[:, k]))),
                )
            )
        values = np.mean(measures, axis=0) if measures else [math.nan] * 4
        joints[name] = JointSimilarity(*(float(v) for v in values))
    duration = sum(d for d, _ in speed_cycles)
    distance = sum(x for _, x in speed_cycles)
    steps = 2 * len(speed_cycles)
    right = per_leg.get("right")
    return GaitSimilarity(
        joints=joints,
        score=float(np.mean([j.cosine for j in joints.values()])),
        gaits=(counts[0], counts[1]),
        cadence=60.0 * steps / duration if duration > 0 else math.nan,
        step_length=distance / steps if steps else math.nan,
        speed=distance / duration if duration > 0 else math.nan,
        robot_curve=None if right is None else _offset_removed(np.mean(right, axis=0)),
        robot_sd=None if right is None else np.std(right, axis=0),
        human=human,
    )


def _offset_removed(curve: np.ndarray) -> np.ndarray:
    return curve - curve[0]
