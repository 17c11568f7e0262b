"""Reward specs: names, explicit term lists, errors, and the shapers they make."""

from __future__ import annotations

import numpy as np
import pytest

from bipedbench.rewards.gait import GaitRewardShaper
from bipedbench.rewards.shaping import DefaultReward
from bipedbench.rewards.spec import ABLATION, RewardSpec, make_shaper, parse_reward_spec


@pytest.mark.parametrize(
    ("text", "terms", "offset"),
    [
        ("default", (), 0.0),
        ("rd", (), 0.0),
        ("paper", ("rs", "rn", "rlhs", "rcg"), -0.5),
        ("all", ("rs", "rn", "rlhs", "rcg", "rgs"), -0.5),
        ("rd+rs+rn", ("rs", "rn"), -0.5),
        ("rd+offset", (), -0.5),  # r^d − 0.5 alone (Q-value error runs)
        ("rd+offset+rs", ("rs",), -0.5),  # the offset comes with any gait term anyway
        (" RCG + rd+ rlhs ", ("rlhs", "rcg"), -0.5),  # order, case and spaces do not matter
        ("PAPER", ("rs", "rn", "rlhs", "rcg"), -0.5),
    ],
)
def test_parse(text: str, terms: tuple[str, ...], offset: float) -> None:
    assert parse_reward_spec(text) == RewardSpec(terms=terms, offset=offset)


def test_ablation_sequence_parses_by_name_and_round_trips() -> None:
    specs = [parse_reward_spec(name) for name in ABLATION]
    assert [len(s.terms) for s in specs] == [0, 1, 2, 3, 4, 5]
    assert [str(s) for s in specs] == list(ABLATION)
    assert specs[4] == parse_reward_spec("paper") and specs[5] == parse_reward_spec("all")
    assert specs[0].is_default and not specs[1].is_default
    assert str(parse_reward_spec("rd+offset")) == "rd+offset"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty reward spec"),
        ("   ", "empty reward spec"),
        ("rd++rs", "empty term"),
        ("rd+", "empty term"),
        ("rd+rx", r"unknown reward term\(s\) \['rx'\]"),
        ("paper+rgs", "unknown"),  # names are whole specs, not terms
        ("rd+rs+rs", r"repeated reward term\(s\) \['rs'\]"),
        ("rs+rn", "lacks rd"),
    ],
)
def test_parse_errors(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_reward_spec(text)


def test_unknown_term_in_spec_object() -> None:
    with pytest.raises(ValueError, match="unknown gait reward terms"):
        RewardSpec(terms=("rq",))


def test_make_shaper() -> None:
    assert isinstance(make_shaper("default"), DefaultReward)
    paper = make_shaper("paper", debounce=2)
    assert isinstance(paper, GaitRewardShaper)
    assert paper.terms == ("rs", "rn", "rlhs", "rcg") and paper.offset == -0.5
    assert paper.params.debounce == 2
    assert make_shaper(parse_reward_spec("all")).terms[-1] == "rgs"
    with pytest.raises(ValueError, match="debounce"):
        make_shaper("default", debounce=0)  # params are checked even when unused
    with pytest.raises(TypeError):
        make_shaper("paper", no_such_param=1)


def test_offset_only_shaper_never_terminates() -> None:
    shaper = make_shaper("rd+offset")
    info = {"foot_contacts": np.ones(2, bool), "joint_angles": np.zeros(6)}
    steps = [shaper.step(1.0, info) for _ in range(200)]
    assert all(s.reward == 0.5 and not s.terminate for s in steps)
