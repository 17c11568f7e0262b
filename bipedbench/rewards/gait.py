"""The paper's gait reward r^g (paper Table I), from foot contacts and joint angles.

Inputs are backend-agnostic: per environment step t (= transition t of the episode, 0-based)
the foot contacts ``[right, left]`` and the six joint angles in radians, canonical order
``rh, rk, ra, lh, lk, la``, flexion/dorsiflexion positive, both read from that step's ``info``
(the state *after* the action). Terms: ``rs`` (double support), ``rn`` (gait number), ``rlhs``
(left heel strike), ``rcg`` (crossover gait), ``rgs`` (gait symmetry). The offset −0.5 and the
default reward r^d are added by :class:`GaitRewardShaper`, not here.

Two forms: :func:`gait_rewards` scores a whole episode at once (vectorised) and
:class:`GaitRewardStream` is fed step by step by the training loop and returns corrections
for transitions already stored. Both score every gait with the same functions
(:func:`left_strikes_of_gaits`, :func:`score_gaits`) and share the stage rule; event detection
is vectorised offline (:func:`heel_strikes`) and incremental when streaming (``_Debouncer``), and
the test suite checks on random episodes that the two forms agree.

Details the paper leaves open, as decided here:

- **Heel strike.** A foot's debounced contact state starts as its first sample (so standing at
  reset is no strike). A raw run of the other value changes the state once it has lasted
  ``debounce`` steps; the change is *dated* at the run's first step and *known* ``debounce − 1``
  steps later. A 0→1 change is a heel strike. Shorter runs (chatter) are ignored, and so is a
  run still shorter than ``debounce`` when the episode ends. The debounce counts control
  steps, as the paper's reward does, on every robot: 3 steps are 49.5 ms on Walker2d
  (16.5 ms steps) but 12 ms on Atlas (4 ms steps), where a foot skimming the floor can
  count as several strikes. The gait reward keeps the paper's definition on Atlas v0 and
  v1 alike; the walking verdict (``bipedbench.analysis.walking``) instead debounces over
  the same 49.5 ms on every robot.
- **Gait.** Right heel strikes R_0 < R_1 < … cut the episode into gaits: gait k is the steps
  [R_k, R_{k+1}), T^g = R_{k+1} − R_k, complete iff T^g > ``min_gait_steps``. Steps before R_0
  or in the gait still open at the episode end belong to no gait. Incomplete gaits are neither
  scored nor counted, but still end the gait before them.
- **Stage 2** starts at the right heel strike that closes the ``stage2_after_gaits``-th complete
  gait (step S2). r^lhs, r^cg, r^gs score the complete gaits that start at or after S2; r^n is
  paid on steps t ≥ S2. Stage-1 terms (r^s, offset) apply throughout.
- **Sparse terms.** A gait's r^lhs, r^cg, r^gs value is added to every step of the gait, as a
  correction issued when the closing heel strike becomes known; after that they never change.
- **r^lhs.** t^lhs is the first left heel strike in [R_k, R_{k+1}), relative to R_k. A gait
  without a left heel strike gets r^lhs = r^cg = r^gs = 0 (r^lhs > 0.15 for any strike).
- **r^cg** uses the angles at the gait's opening right strike R_k and at its t^lhs.
- **r^gs.** Each curve runs from one ipsilateral heel strike to the next, both ends included:
  the right curve over [R_k, R_{k+1}], the left curve over the left cycle that ends at the gait's
  left strike, [previous left strike, t^lhs] — the left cycle already finished when the gait
  closes, so r^gs is final then too. Both are resampled to ``gs_points`` samples evenly spaced in
  gait phase (linear interpolation), then r^gs = w · Σ_joint cos(right, left) on the raw angles
  (a zero-norm curve has similarity 0). No previous left strike → r^gs = 0.
- **r^n.** n_t = the number of complete gaits whose closing strike is dated ≤ t, and
  r^n_t = w · (n_{min(t+H, T−1)} − n_t): the complete gaits closing in (t, t+H]. Gaits after
  the episode's last step count as none, also when a time limit cut the episode, so nothing is
  left to flush at the episode end. r^n_t is final once step t + H + debounce − 1 has been seen.
  With ``stage2_after_gaits=0`` stage 2, and so r^n, starts at step 0.
- **r^s.** t^s is the number of consecutive steps up to and including t with both *raw*
  contacts set (a duration, so not debounced). At the first step with t^s > ``double_support_steps``
  r^s = −2.0 on that step only (the paper; ``double_support_whole_run`` gives the original code's
  −2.0 on each step of the run) and the episode ends there, that step being its last transition.
  Both feet down from step 0: t^s = 101 at index 100, i.e. the episode ends at its 101st step.
  Termination is part of r^s: it only happens when ``rs`` is selected.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bipedbench.rewards.shaping import ShapedStep

TERMS: tuple[str, ...] = ("rs", "rn", "rlhs", "rcg", "rgs")
"""All gait-reward term names, in the paper's order."""
GAIT_SCORED_TERMS: tuple[str, ...] = ("rlhs", "rcg", "rgs")
"""Terms with one value per gait, spread over the gait's steps."""

RH, RK, RA, LH, LK, LA = range(6)  # canonical joint order


@dataclass(frozen=True)
class GaitRewardParams:
    """Thresholds and weights of the gait reward (defaults: the paper's)."""

    debounce: int = 3
    """A contact change counts once the new state has held this many steps (authors' code: 3)."""
    min_gait_steps: int = 25
    """A gait is complete iff it is longer than this many steps."""
    double_support_steps: int = 100
    """The episode ends when both feet have been down for more than this many steps."""
    double_support_reward: float = -2.0
    """r^s at the step that ends the episode."""
    double_support_whole_run: bool = False
    """Original code: add r^s to every step of the double-support run, not only the last."""
    gait_count_horizon: int = 500
    """H in r^n = w_n · (n_{t+H} − n_t)."""
    stage2_after_gaits: int = 2
    """Stage 2 starts once this many complete gaits have finished."""
    w_n: float = 0.05
    """Weight of r^n (per complete gait within the horizon)."""
    w_lhs: float = 0.2
    """Weight of r^lhs."""
    w_cg: float = 0.05
    """Weight of r^cg."""
    w_gs: float = 0.2 / 3
    """Weight of r^gs (per joint's cosine similarity)."""
    gs_points: int = 100
    """Samples per curve after resampling for r^gs."""

    def __post_init__(self) -> None:
        for name, low in [
            ("debounce", 1),
            ("min_gait_steps", 0),
            ("double_support_steps", 0),
            ("gait_count_horizon", 0),
            ("stage2_after_gaits", 0),
            ("gs_points", 2),
        ]:
            if getattr(self, name) < low:
                raise ValueError(f"{name} must be >= {low}, got {getattr(self, name)}")


def check_terms(terms: Collection[str]) -> tuple[str, ...]:
    """Returns ``terms`` in canonical order; unknown or repeated names raise ``ValueError``."""
    terms = list(terms)
    unknown = sorted(set(terms) - set(TERMS))
    if unknown:
        raise ValueError(f"unknown gait reward terms {unknown}; known: {', '.join(TERMS)}")
    if len(set(terms)) != len(terms):
        raise ValueError(f"repeated gait reward terms in {terms}")
    return tuple(name for name in TERMS if name in terms)


# --- Rules -----------------------------------------------------------------------------------


def heel_strikes(contact: np.ndarray, debounce: int = 3) -> np.ndarray:
    """Dated steps of one foot's debounced 0→1 contact changes (see the module docstring)."""
    x = np.asarray(contact, dtype=bool)
    if x.size == 0:
        return np.zeros(0, np.int64)
    starts = np.flatnonzero(np.r_[True, x[1:] != x[:-1]])
    lengths = np.diff(np.r_[starts, x.size])
    kept = lengths >= debounce
    kept[0] = True  # the first run is the initial state, whatever its length
    starts = starts[kept]
    values = x[starts]
    changed = np.r_[False, values[1:] != values[:-1]]
    return starts[changed & values]


def left_strikes_of_gaits(
    left_strikes: np.ndarray, starts: np.ndarray, ends: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Per gait [start, end): its first left heel strike and the left strike before it (−1: none).

    ``left_strikes`` must be sorted. The previous strike is only reported where the gait has one.
    """
    padded = np.r_[-1, np.asarray(left_strikes, np.int64), np.iinfo(np.int64).max]
    i = np.searchsorted(padded, starts, side="left")  # first padded entry >= start
    has = padded[i] < ends
    return np.where(has, padded[i], -1), np.where(has, padded[i - 1], -1)


def _curve_similarity(right: np.ndarray, left: np.ndarray, points: int) -> float:
    """Σ over joints of the cosine similarity of two (n, 3) curves resampled over phase [0, 1]."""
    from scipy.interpolate import make_interp_spline  # imported when a gait is scored

    grid = np.linspace(0.0, 1.0, points)
    r = make_interp_spline(np.linspace(0.0, 1.0, len(right)), right, k=1)(grid)
    lf = make_interp_spline(np.linspace(0.0, 1.0, len(left)), left, k=1)(grid)
    dot = np.sum(r * lf, axis=0)
    norms = np.linalg.norm(r, axis=0) * np.linalg.norm(lf, axis=0)
    return float(np.sum(np.divide(dot, norms, out=np.zeros_like(dot), where=norms > 0)))


def score_gaits(
    joint_angles: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    lhs: np.ndarray,
    lhs_prev: np.ndarray,
    params: GaitRewardParams,
) -> dict[str, np.ndarray]:
    """r^lhs, r^cg, r^gs of the gaits [starts[i], ends[i]), one value per gait.

    ``lhs``/``lhs_prev``: each gait's first left heel strike and the one before it, −1 for none
    (from :func:`left_strikes_of_gaits`). ``joint_angles`` must reach step ``ends.max()``.
    """
    p, q = params, joint_angles
    starts, ends = np.asarray(starts, np.int64), np.asarray(ends, np.int64)
    has_left = lhs >= 0
    at_left = np.where(has_left, lhs, starts)  # any valid step; masked out below
    phase = (at_left - starts) / (ends - starts)
    rlhs = np.where(has_left, p.w_lhs * (1.0 - np.tanh((phase - 0.5) ** 2)), 0.0)
    qr, ql = q[starts], q[at_left]
    crossover = (
        np.tanh(qr[:, RH] - qr[:, RK])
        + np.tanh(-ql[:, RH] + ql[:, RK])
        + np.tanh(-qr[:, LH] + qr[:, LK])
        + np.tanh(ql[:, LH] - ql[:, LK])
    )
    rcg = np.where(has_left, p.w_cg * crossover, 0.0)
    rgs = np.array(
        [
            p.w_gs * _curve_similarity(q[s : e + 1, RH : RA + 1], q[lp : lf + 1, LH:], p.gs_points)
            if lp >= 0
            else 0.0
            for s, e, lf, lp in zip(starts, ends, lhs, lhs_prev, strict=True)
        ],
        dtype=np.float64,
    )
    return {"rlhs": rlhs, "rcg": rcg, "rgs": rgs}


def _stage2_start(closes: np.ndarray, params: GaitRewardParams) -> int | None:
    """S2 from the closing strikes of the complete gaits (in order); None if not reached."""
    k = params.stage2_after_gaits
    if k == 0:
        return 0
    return int(closes[k - 1]) if len(closes) >= k else None


# --- Offline form -----------------------------------------------------------------------------


@dataclass
class GaitRewards:
    """Gait reward of one episode.

    Attributes:
        terms: term name → per-step value, shape (T,); 0 after ``terminated_at``.
        terminated_at: the step at which r^s ended the episode (its last transition), or None.
        right_strikes, left_strikes: dated heel strikes within the episode.
    """

    terms: dict[str, np.ndarray]
    terminated_at: int | None
    right_strikes: np.ndarray
    left_strikes: np.ndarray

    def total(self) -> np.ndarray:
        """Per-step sum of the selected terms."""
        return np.sum(list(self.terms.values()), axis=0) if self.terms else np.zeros(0)


def _double_support_end(contacts: np.ndarray, max_steps: int) -> int | None:
    """First step at which both feet have been down for more than ``max_steps`` steps."""
    both = contacts[:, 0] & contacts[:, 1]
    steps = np.arange(len(both))
    last_not_both = np.maximum.accumulate(np.where(both, -1, steps))
    over = np.flatnonzero(steps - last_not_both > max_steps)
    return int(over[0]) if over.size else None


def _check_episode(contacts: Any, joint_angles: Any) -> tuple[np.ndarray, np.ndarray]:
    c = np.asarray(contacts).astype(bool)
    q = np.asarray(joint_angles, dtype=np.float64)
    if c.ndim != 2 or c.shape[1] != 2 or q.shape != (len(c), 6):
        raise ValueError(f"need contacts (T, 2) and joint_angles (T, 6), got {c.shape}, {q.shape}")
    return c, q


def gait_rewards(
    contacts: np.ndarray,
    joint_angles: np.ndarray,
    terms: Collection[str] = TERMS,
    **params: Any,
) -> GaitRewards:
    """Scores a whole episode.

    Args:
        contacts: (T, 2) foot contacts [right, left] per step.
        joint_angles: (T, 6) radians, order ``rh, rk, ra, lh, lk, la``, flexion positive.
        terms: the terms to compute (``TERMS``); ``rs`` also enables the termination.
        **params: fields of :class:`GaitRewardParams`.
    """
    p = GaitRewardParams(**params)
    terms = check_terms(terms)
    c, q = _check_episode(contacts, joint_angles)
    values = {name: np.zeros(len(c)) for name in TERMS}

    terminated_at = _double_support_end(c, p.double_support_steps) if "rs" in terms else None
    if terminated_at is not None:
        run = p.double_support_steps + 1 if p.double_support_whole_run else 1
        values["rs"][terminated_at + 1 - run : terminated_at + 1] = p.double_support_reward
        c, q = c[: terminated_at + 1], q[: terminated_at + 1]  # the episode ends there
    n_steps = len(c)

    right = heel_strikes(c[:, 0], p.debounce)
    left = heel_strikes(c[:, 1], p.debounce)
    starts, ends = right[:-1], right[1:]
    complete = ends - starts > p.min_gait_steps
    closes = ends[complete]
    stage2 = _stage2_start(closes, p)

    if stage2 is not None:
        scored = complete & (starts >= stage2)
        lhs, lhs_prev = left_strikes_of_gaits(left, starts[scored], ends[scored])
        per_gait = score_gaits(q, starts[scored], ends[scored], lhs, lhs_prev, p)
        # Steps outside any closed gait point at an extra zero after the last gait.
        gait_of_step = np.searchsorted(right, np.arange(n_steps), side="right") - 1
        in_gait = (gait_of_step >= 0) & (gait_of_step < len(starts))
        gait_of_step = np.where(in_gait, gait_of_step, len(starts))
        for name, gait_values in per_gait.items():
            per_gait_or_zero = np.zeros(len(starts) + 1)
            per_gait_or_zero[np.flatnonzero(scored)] = gait_values
            values[name][:n_steps] = per_gait_or_zero[gait_of_step]

        t = np.arange(n_steps)
        n_now = np.searchsorted(closes, t, side="right")
        horizon_end = np.minimum(t + p.gait_count_horizon, n_steps - 1)
        n_later = np.searchsorted(closes, horizon_end, side="right")
        values["rn"][:n_steps] = np.where(t >= stage2, p.w_n * (n_later - n_now), 0.0)

    return GaitRewards(
        terms={name: values[name] for name in terms},
        terminated_at=terminated_at,
        right_strikes=right,
        left_strikes=left,
    )


# --- Streaming form ---------------------------------------------------------------------------


def _no_correction() -> tuple[np.ndarray, np.ndarray]:
    return np.zeros(0, np.int64), np.zeros(0, np.float64)


@dataclass
class GaitUpdate:
    """What one streamed step contributes, per selected term.

    Attributes:
        now: term → value for the step just fed (may still be corrected later).
        corrections: term → ``(episode_step_indices, deltas)`` for earlier steps.
        terminate: r^s ends the episode at this step.
    """

    now: dict[str, float]
    corrections: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    terminate: bool = False

    def reward(self) -> float:
        """Sum of the selected terms' values for the step just fed."""
        return float(sum(self.now.values()))

    def credited(self) -> dict[str, float]:
        """Term → everything this update adds (now + corrections), for logging."""
        credited = dict(self.now)
        for name, (_, deltas) in self.corrections.items():
            credited[name] = credited.get(name, 0.0) + float(deltas.sum())
        return credited

    def merged_corrections(self) -> tuple[np.ndarray, np.ndarray]:
        """All terms' corrections as unique, sorted indices with summed deltas."""
        if not self.corrections:
            return _no_correction()
        idx = np.concatenate([i for i, _ in self.corrections.values()])
        deltas = np.concatenate([d for _, d in self.corrections.values()])
        unique, inverse = np.unique(idx, return_inverse=True)
        return unique, np.bincount(inverse, weights=deltas, minlength=len(unique))


class _Debouncer:
    """Streaming version of :func:`heel_strikes` for one foot."""

    def __init__(self, debounce: int) -> None:
        self.debounce = debounce
        self.state: bool | None = None  # debounced contact
        self.run_value = False
        self.run_start = 0

    def update(self, t: int, contact: bool) -> int | None:
        """Feeds step t; returns the date of a heel strike that became known at t."""
        if self.state is None:
            self.state = self.run_value = contact
            return None
        if contact != self.run_value:
            self.run_value, self.run_start = contact, t
        if self.run_value != self.state and t - self.run_start + 1 >= self.debounce:
            self.state = self.run_value
            return self.run_start if self.state else None
        return None


class GaitRewardStream:
    """The gait reward of one episode, fed step by step.

    ``step`` returns the current step's values (only r^s is ever non-zero there) and
    corrections for earlier steps of the episode; ``end_episode`` returns the last corrections.
    Accumulating everything gives :func:`gait_rewards` of the same episode (r^n up to float
    rounding: it arrives as one ``w_n`` per gait instead of ``w_n`` times a count).
    """

    def __init__(self, params: GaitRewardParams | None = None, terms: Collection[str] = TERMS):
        self.params = params or GaitRewardParams()
        self.terms = check_terms(terms)
        self.t = 0  # steps fed so far
        self.done = False
        self._q = np.zeros((1024, 6))
        self._right = _Debouncer(self.params.debounce)
        self._left = _Debouncer(self.params.debounce)
        self._last_right: int | None = None  # date of the last known right heel strike
        self._left_strikes: list[int] = []
        self._complete = 0
        self._stage2 = _stage2_start(np.zeros(0, np.int64), self.params)
        self._both_down = 0  # t^s

    def step(self, contacts: Any, joint_angles: Any) -> GaitUpdate:
        """Feeds one step: ``contacts`` (2,) [right, left], ``joint_angles`` (6,) radians."""
        if self.done:
            raise RuntimeError("episode already ended; start a new GaitRewardStream")
        p, t = self.params, self.t
        right, left = (bool(x) for x in np.asarray(contacts).reshape(2))
        if t == len(self._q):
            self._q = np.concatenate([self._q, np.zeros_like(self._q)])
        self._q[t] = np.asarray(joint_angles, dtype=np.float64).reshape(6)
        update = GaitUpdate(now=dict.fromkeys(self.terms, 0.0))
        self.t += 1

        date = self._left.update(t, left)
        if date is not None:
            self._left_strikes.append(date)
        date = self._right.update(t, right)
        if date is not None:
            self._close_gait(date, update)

        self._both_down = self._both_down + 1 if right and left else 0
        if "rs" in self.terms and self._both_down > p.double_support_steps:
            update.now["rs"] = p.double_support_reward
            if p.double_support_whole_run:
                self._correct(update, "rs", t - p.double_support_steps, t, p.double_support_reward)
            update.terminate = self.done = True
        return update

    def end_episode(self) -> GaitUpdate:
        """Closes the episode. Nothing is pending by the rules, so this only marks the end."""
        self.done = True
        return GaitUpdate(now={})

    @property
    def final_before(self) -> int:
        """Rewards of steps before this index are final (a guarantee, not always tight)."""
        if self.done:
            return self.t
        p = self.params
        gait_known = self._last_right if self._last_right is not None else 0
        bounds = [self.t]
        if set(GAIT_SCORED_TERMS) & set(self.terms):
            bounds.append(gait_known)
        if "rn" in self.terms:
            # Before S2 is known, r^n is 0 up to the last right strike (S2 can only come later).
            waited = self.t - p.gait_count_horizon - p.debounce + 1
            bounds.append(waited if self._stage2 is not None else gait_known)
        if "rs" in self.terms and p.double_support_whole_run:
            bounds.append(self.t - self._both_down)
        return max(0, min(bounds))

    def _close_gait(self, end: int, update: GaitUpdate) -> None:
        """A right heel strike dated ``end`` became known: score the gait it closes."""
        p = self.params
        start, self._last_right = self._last_right, end
        if start is None or end - start <= p.min_gait_steps:
            return
        if self._stage2 is not None:  # then S2 <= start: a stage-2 gait
            starts, ends = np.array([start]), np.array([end])
            lhs, lhs_prev = left_strikes_of_gaits(np.array(self._left_strikes), starts, ends)
            per_gait = score_gaits(self._q[: end + 1], starts, ends, lhs, lhs_prev, p)
            for name, value in per_gait.items():
                self._correct(update, name, start, end, float(value[0]))
            first = max(end - p.gait_count_horizon, self._stage2)
            self._correct(update, "rn", first, end, p.w_n)
        self._complete += 1
        if self._stage2 is None and self._complete == p.stage2_after_gaits:
            self._stage2 = end

    def _correct(self, update: GaitUpdate, name: str, first: int, stop: int, value: float) -> None:
        """Adds ``value`` to steps [first, stop) of term ``name`` (if selected)."""
        if name not in self.terms or stop <= first or value == 0.0:
            return
        idx = np.arange(first, stop, dtype=np.int64)
        old_idx, old_d = update.corrections.get(name, _no_correction())
        update.corrections[name] = (np.r_[old_idx, idx], np.r_[old_d, np.full(len(idx), value)])


# --- Training-reward shaper -------------------------------------------------------------------


class GaitRewardShaper:
    """``RewardShaper``: training reward = r^d + offset + the selected gait terms.

    Reads ``info["foot_contacts"]`` ((2,) bool, [right, left]) and ``info["joint_angles"]``
    ((6,) rad, canonical order) of every step. ``ShapedStep.terms`` holds what each term
    credits at that call (to the step itself and as corrections), so its sum over an episode is
    the term's episode total; :attr:`episode_totals` keeps that sum.
    """

    def __init__(
        self,
        terms: Collection[str] = TERMS,
        params: GaitRewardParams | None = None,
        offset: float = -0.5,
    ) -> None:
        self.terms = check_terms(terms)
        self.params = params or GaitRewardParams()
        self.offset = offset
        self.reset()

    def reset(self) -> None:
        self._stream = GaitRewardStream(self.params, self.terms)
        self.episode_totals: dict[str, float] = dict.fromkeys(("offset", *self.terms), 0.0)

    def step(self, env_reward: float, info: Mapping[str, Any]) -> ShapedStep:
        update = self._stream.step(info["foot_contacts"], info["joint_angles"])
        terms = {"offset": self.offset, **update.credited()}
        self._add_to_totals(terms)
        return ShapedStep(
            reward=float(env_reward) + self.offset + update.reward(),
            corrections=update.merged_corrections(),
            terminate=update.terminate,
            terms=terms,
        )

    def end_episode(self) -> tuple[np.ndarray, np.ndarray]:
        update = self._stream.end_episode()
        self._add_to_totals(update.credited())
        return update.merged_corrections()

    def _add_to_totals(self, terms: Mapping[str, float]) -> None:
        for name, value in terms.items():
            self.episode_totals[name] += value
