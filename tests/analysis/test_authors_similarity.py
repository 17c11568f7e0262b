"""The authors' similarity: each open choice on a synthetic gait whose answer is known by
hand, the suite's choices reproducing the suite's measure, and the authors' measure against
a plain computation on a recorded episode."""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from scipy.signal import medfilt
from scipy.signal import resample as fourier
from typer.testing import CliRunner

import bipedbench  # noqa: F401
from bipedbench.analysis.authors_similarity import (
    AUTHORS,
    FLIPS,
    SUITE,
    Choices,
    authors_gaits,
    similarity,
)
from bipedbench.analysis.gait_similarity import HumanGait, gait_cycles, gait_similarity

RUNS = Path(__file__).resolve().parents[2] / "benchmarks" / "runs"
PERIOD = 50  # steps per synthetic gait
RANGES = np.radians([[-25, 115], [0, 150], [-45, 45]] * 2)


def _human(curves_deg: np.ndarray) -> HumanGait:
    """A reference of 100 points (3 joints, degrees) over one cycle."""
    phase = np.linspace(0, 1, len(curves_deg))
    return HumanGait("test", phase, curves_deg, np.ones_like(curves_deg), "synthetic")


def _walk(right_deg, left_deg, gaits: int = 6, lead: int = 0):
    """An episode: ``lead`` steps standing, then ``gaits`` gaits of PERIOD steps; each leg's
    joints follow ``*_deg(phase)`` (3 joints, degrees) over its own gait; the left foot's
    strikes half a gait after the right's. With no lead the authors' segment before the
    right foot's first edge is a whole gait, and the left's (25 samples) is dropped."""
    t = np.arange(lead + gaits * PERIOD + PERIOD // 2)
    right_phase = ((t - lead) % PERIOD) / PERIOD
    left_phase = ((t - lead - PERIOD // 2) % PERIOD) / PERIOD
    q = np.radians(np.concatenate([right_deg(right_phase), left_deg(left_phase)], axis=1))
    contacts = np.stack([right_phase < 0.5, left_phase < 0.5], axis=1)
    contacts[:lead] = True
    return q, contacts


def _sines(phase: np.ndarray, scale: float = 1.0, offset: float = 0.0) -> np.ndarray:
    return np.stack([scale * 20 * np.sin(2 * np.pi * phase) + offset] * 3, axis=1)


HUMAN = _human(_sines(np.arange(100) / 100))  # the phase grid of a [start, stop) gait


def test_the_suite_s_choices_are_the_suite_s_measure():
    q, c = _walk(lambda p: _sines(p, 1.0, 5.0), lambda p: _sines(p, 0.7))
    suite = gait_similarity([q], [c], [np.zeros(len(q))], 0.0165, HUMAN)
    mine = similarity([q], [c], RANGES, SUITE, HUMAN)
    assert mine.joints == pytest.approx({k: v.cosine for k, v in suite.joints.items()}, abs=1e-12)


def test_choice_1_normalising_matters_only_without_the_subtraction():
    q, c = _walk(lambda p: _sines(p, 1.0, 30.0), lambda p: _sines(p, 1.0, 30.0))
    base = Choices(False, True, "median11", "fourier", True)  # exact: whole periods
    deg, norm = (similarity([q], [c], RANGES, b, HUMAN).score
                 for b in (base, FLIPS["normalised"](base)))  # fmt: skip
    assert deg == pytest.approx(norm, abs=1e-9)  # a scale per joint: the same cosine
    raw = FLIPS["subtract_initial"](base)
    in_degrees = similarity([q], [c], RANGES, raw, HUMAN).joints["knee"]
    normalised = similarity([q], [c], RANGES, FLIPS["normalised"](raw), HUMAN).joints["knee"]
    # by hand: robot 20 sin + 30 against human 20 sin; normalised, both shifted by −75°/75°
    h = 20 * np.sin(2 * np.pi * np.arange(100) / 100)
    cos = lambda a, b: a @ b / np.linalg.norm(a) / np.linalg.norm(b)  # noqa: E731
    assert in_degrees == pytest.approx(cos(h + 30, h), abs=0.01)
    assert normalised == pytest.approx(cos((h + 30 - 75) / 75, (h - 75) / 75), abs=0.01)
    assert abs(in_degrees - normalised) > 0.3


def test_choice_2_the_subtraction_removes_a_constant_offset():
    q, c = _walk(lambda p: _sines(p, 1.0, 40.0), lambda p: _sines(p, 1.0, 40.0))
    with_it = similarity([q], [c], RANGES, SUITE, HUMAN)
    assert with_it.score == pytest.approx(1.0, abs=1e-3)
    without = similarity([q], [c], RANGES, FLIPS["subtract_initial"](SUITE), HUMAN)
    h = 20 * np.sin(2 * np.pi * np.arange(100) / 100)
    assert without.score == pytest.approx((h + 40) @ h / np.linalg.norm(h + 40) / np.linalg.norm(h),
                                          abs=0.01)  # fmt: skip


def test_choice_3_the_authors_gaits_median_filter_and_the_segment_before_the_first_edge():
    contact = np.array([0] * 30 + ([1] * 25 + [0] * 25) * 4)  # edges at 30, 80, 130, 180
    # the 30 samples before the first edge are a gait; (130, 180) is not (their counter)
    assert authors_gaits(contact) == [(0, 30), (30, 80), (80, 130)]
    assert gait_cycles(contact) == [(30, 80), (80, 130), (130, 180)]
    # a 4-sample touch in a swing: a strike after the 3-step debounce, not after the filter
    blip = contact.copy()
    blip[115:119] = 1
    assert authors_gaits(blip) == authors_gaits(contact)
    assert gait_cycles(blip) == [(30, 80), (80, 115), (130, 180)]  # (115, 130): too short
    assert authors_gaits(np.array([0] * 20 + [1] * 60 + [0] * 30 + [1] * 9)) == []  # 20 ≤ 25


def test_choice_4_fourier_resampling_is_exact_on_a_periodic_gait():
    q, c = _walk(lambda p: _sines(p), lambda p: _sines(p))
    fourier_choice = Choices(False, False, "median11", "fourier", True)
    linear_choice = FLIPS["resample"](fourier_choice)
    assert similarity([q], [c], RANGES, fourier_choice, HUMAN).score == pytest.approx(1.0, abs=1e-9)
    segment = 20 * np.sin(2 * np.pi * np.arange(PERIOD) / PERIOD)
    np.testing.assert_allclose(fourier(segment, 100), 20 * np.sin(2 * np.pi * np.arange(100) / 100),
                               atol=1e-9)  # fmt: skip
    assert similarity([q], [c], RANGES, linear_choice, HUMAN).score < 1.0 - 1e-6


def test_choice_5_pooling_the_legs_averages_curves_not_cosines():
    """Right leg = the human curve h, left leg orthogonal to it (g, a cosine): per leg 1 and
    0, mean 0.5; pooled, the mean of the gaits — the right foot's 5 and the left's 4 (its
    25 samples before the first edge are too short) — so cos(5h + 4g, h) = 5/√41."""
    q, c = _walk(lambda p: _sines(p), lambda p: np.stack([20 * np.cos(2 * np.pi * p)] * 3, 1))
    suite = Choices(False, False, "median11", "fourier", False)
    assert similarity([q], [c], RANGES, suite, HUMAN).score == pytest.approx(0.5, abs=0.02)
    pooled = similarity([q], [c], RANGES, FLIPS["pool_legs"](suite), HUMAN).score
    assert pooled == pytest.approx(5 / math.sqrt(41), abs=1e-6)


def test_the_authors_measure_by_hand_on_a_recorded_episode():
    """One episode of the committed main job (ATD3_RNN + gait reward), computed here step by
    step as the authors' code does, against :func:`similarity`."""
    from bipedbench.analysis.gait_similarity import load_human_gait
    from bipedbench.analysis.gait_similarity import resample as linear
    from bipedbench.rollouts.rollout import run_rollout
    from bipedbench.training.evaluation import load_run_policy

    env = gym.make("bipedbench/Walker2d-pybullet-v1")
    try:
        act = load_run_policy(RUNS / "paper-v1" / "atd3_rnn_gait" / "s0", env)
        (ep,) = run_rollout(env, act, episodes=1, seed=0, policy_name="main job")
        ranges = env.unwrapped.robot.joint_ranges()
    finally:
        env.close()
    mid, half = ranges.mean(1), (ranges[:, 1] - ranges[:, 0]) / 2
    obs_angles = (ep.joint_pos - mid) / half  # what obs[8:20:2] holds
    curves = []
    for cols, foot in (([0, 1, 2], 0), ([3, 4, 5], 1)):
        contact = medfilt(ep.foot_contacts[:, foot].astype(float), 11)
        edges = [i for i in range(1, len(contact)) if contact[i] - contact[i - 1] == 1]
        gait_of = np.zeros(len(contact))
        start = 0
        for i in edges:  # the authors' counter
            gait_of[start:] += 1
            start = i
        for g in range(1, int(gait_of.max())):
            if (gait_of == g).sum() > 25:
                curves.append(fourier(obs_angles[gait_of == g][:, cols], 100, axis=0))
    assert len(curves) > 10
    robot = np.mean(curves, axis=0)
    human = load_human_gait()
    target = (np.radians(linear(human.mean, 100)) - mid[:3]) / half[:3]
    robot, target = robot - robot[0], target - target[0]
    by_hand = np.mean([robot[:, k] @ target[:, k] / np.linalg.norm(robot[:, k])
                       / np.linalg.norm(target[:, k]) for k in range(3)])  # fmt: skip
    measured = similarity([ep.joint_pos], [ep.foot_contacts], ranges, AUTHORS, human)
    assert measured.gaits == len(curves)
    assert measured.score == pytest.approx(by_hand, abs=1e-9)


def test_analyze_shows_either_measure_and_writes_both(tmp_path):
    from bipedbench.cli import app

    run = RUNS / "paper-v1" / "td3_gait" / "s0"
    args = ["analyze", str(run), "--episodes", "1", "--out", str(tmp_path), "--measure", "authors"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "authors' measure" in result.output and "(the authors')" in result.output
    import json

    data = json.loads((tmp_path / "gait_similarity.json").read_text())
    assert set(data["authors"]) == {"choices", "score", "joints", "gaits"}
    assert data["authors"]["choices"]["boundaries"] == "median11"
    bad = CliRunner().invoke(app, [*args[:-1], "paper"])
    assert bad.exit_code != 0 and "--measure must be suite or authors" in bad.output
