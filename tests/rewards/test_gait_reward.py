"""The gait reward: hand-computed expectations, then streaming/offline/replay-buffer properties."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bipedbench.rewards.gait import (
    TERMS,
    GaitRewardParams,
    GaitRewardShaper,
    GaitRewardStream,
    gait_rewards,
    heel_strikes,
)

PROPERTY = settings(max_examples=100, deadline=None, derandomize=True)

# --- Synthetic walks --------------------------------------------------------------------------

PERIOD, FIRST_RIGHT = 60, 10  # right heel strikes at 10, 70, 130, ...


def walk_contacts(
    n_steps: int, period: int = PERIOD, left_at: int = 30, stance: int = 36
) -> np.ndarray:
    """(T, 2) contacts of a periodic walk: each foot down for ``stance`` steps after its strike;
    the left strike comes ``left_at`` steps after the right one."""
    t = np.arange(n_steps)
    right = (t - FIRST_RIGHT) % period < stance
    left = (t - FIRST_RIGHT - left_at) % period < stance
    return np.stack([right, left], axis=1)


def leg_angles(phase: np.ndarray) -> np.ndarray:
    """(T, 3) smooth hip/knee/ankle curves of the gait phase (in cycles)."""
    w = 2 * np.pi * phase
    return np.stack([0.4 * np.cos(w) + 0.1, 0.5 - 0.4 * np.cos(w + 1.0), 0.2 * np.sin(2 * w)], 1)


def walk_angles(n_steps: int, left_shift: float, period: int = PERIOD) -> np.ndarray:
    """(T, 6) angles; the left leg repeats the right leg's curves ``left_shift`` steps later."""
    t = np.arange(n_steps)
    right = leg_angles((t - FIRST_RIGHT) / period)
    left = leg_angles((t - FIRST_RIGHT - left_shift) / period)
    return np.concatenate([right, left], axis=1)


def contacts_from_strikes(n_steps: int, strikes: list[int], down: int = 10) -> np.ndarray:
    """(T,) contact that goes down at each strike for ``down`` steps."""
    x = np.zeros(n_steps, bool)
    for s in strikes:
        x[s : s + down] = True
    return x


# A walk of 800 steps: right strikes 10, 70, ..., 790 (the last known at 792). The first two
# complete gaits close at 70 and 130, so stage 2 scores the gaits [130, 190), ..., [730, 790).
N_WALK, STAGE2, LAST_RIGHT = 800, 130, 790


# --- Heel strikes -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("contact", "debounce", "expected"),
    [
        ([0, 0, 1, 1, 1, 0, 0, 0, 1, 0, 1, 1, 1], 3, [2, 10]),  # the 1-step touch at 8 is chatter
        ([0, 0, 1, 1, 1, 0, 0, 0, 1, 0, 1, 1, 1], 1, [2, 8, 10]),
        ([1, 1, 1, 0, 0, 0, 1, 1, 1], 3, [6]),  # down at reset: no strike at step 0
        ([1, 0, 0, 0, 1, 1, 1], 3, [4]),  # a short first run still sets the initial state
        ([0, 0, 0, 1, 1], 3, []),  # not held long enough before the end
        ([0, 0, 1, 1, 0, 1, 1, 1], 3, [5]),  # dated at the first step of the state that held
        ([0, 0, 1, 1, 1, 0, 0, 1, 1, 1], 3, [2]),  # a 2-step lift-off is chatter too
        ([], 3, []),
    ],
)
def test_heel_strikes_debounce(contact: list[int], debounce: int, expected: list[int]) -> None:
    np.testing.assert_array_equal(heel_strikes(np.array(contact, bool), debounce), expected)


# --- Hand-computed terms ----------------------------------------------------------------------


def test_left_strike_at_half_cycle_gives_full_rlhs() -> None:
    result = gait_rewards(walk_contacts(N_WALK, left_at=30), walk_angles(N_WALK, 30))
    np.testing.assert_array_equal(result.right_strikes, np.arange(10, 800, 60))
    rlhs = result.terms["rlhs"]
    assert rlhs[STAGE2:LAST_RIGHT] == pytest.approx(0.2, abs=1e-15)
    assert not rlhs[:STAGE2].any()  # the first two gaits are stage 1
    assert not rlhs[LAST_RIGHT:].any()  # the last gait never closes


def test_left_strike_at_quarter_cycle() -> None:
    result = gait_rewards(walk_contacts(N_WALK, left_at=15), walk_angles(N_WALK, 15))
    expected = 0.2 * (1 - math.tanh(1 / 16))
    assert result.terms["rlhs"][STAGE2:LAST_RIGHT] == pytest.approx(expected, abs=1e-15)
    assert expected < 0.2 - 1e-3


def test_gait_symmetry_of_half_cycle_shift() -> None:
    result = gait_rewards(walk_contacts(N_WALK), walk_angles(N_WALK, left_shift=30))
    rgs = result.terms["rgs"]
    assert rgs[STAGE2:LAST_RIGHT] == pytest.approx(0.2, abs=1e-12)
    assert not rgs[:STAGE2].any() and not rgs[LAST_RIGHT:].any()


def test_gait_symmetry_drops_for_asymmetric_curves() -> None:
    contacts = walk_contacts(N_WALK)
    shifted = gait_rewards(contacts, walk_angles(N_WALK, left_shift=15)).terms["rgs"]
    mirrored_angles = walk_angles(N_WALK, left_shift=30)
    mirrored_angles[:, 3:] *= -1
    mirrored = gait_rewards(contacts, mirrored_angles).terms["rgs"]
    assert np.all(shifted[STAGE2:LAST_RIGHT] < 0.19)
    assert np.all(mirrored[STAGE2:LAST_RIGHT] < 0)


def test_crossover_gait_by_hand() -> None:
    contacts = walk_contacts(N_WALK)
    angles = np.zeros((N_WALK, 6))
    # rh, rk, ra, lh, lk, la at each right strike (right leg ahead) and left strike (left ahead)
    angles[np.arange(10, 800, 60)] = [0.5, 0.1, 0.0, -0.2, 0.6, 0.0]
    angles[np.arange(40, 800, 60)] = [-0.3, 0.4, 0.0, 0.4, 0.05, 0.0]
    expected = 0.05 * (
        math.tanh(0.5 - 0.1)  # q_rh - q_rk at rhs
        + math.tanh(0.3 + 0.4)  # -q_rh + q_rk at lhs
        + math.tanh(0.2 + 0.6)  # -q_lh + q_lk at rhs
        + math.tanh(0.4 - 0.05)  # q_lh - q_lk at lhs
    )
    rcg = gait_rewards(contacts, angles).terms["rcg"]
    assert rcg[STAGE2:LAST_RIGHT] == pytest.approx(expected, abs=1e-15)
    assert not rcg[:STAGE2].any()
    # Legs the wrong way round at both strikes: the same value, negated.
    swapped = angles[:, [3, 4, 5, 0, 1, 2]]
    assert gait_rewards(contacts, swapped).terms["rcg"][STAGE2:LAST_RIGHT] == pytest.approx(
        -expected, abs=1e-15
    )


def test_double_support_ends_episode_at_step_101() -> None:
    contacts = np.ones((150, 2), bool)
    result = gait_rewards(contacts, np.zeros((150, 6)))
    rs = result.terms["rs"]
    assert result.terminated_at == 100  # index 100 = the 101st step, t^s = 101 > 100
    assert rs[100] == -2.0 and rs.sum() == -2.0
    assert all(not values.any() for name, values in result.terms.items() if name != "rs")

    stream = GaitRewardStream()
    ends = [stream.step(c, np.zeros(6)).terminate for c in contacts[:101]]
    assert ends == [False] * 100 + [True]
    with pytest.raises(RuntimeError):
        stream.step(contacts[101], np.zeros(6))


def test_double_support_of_exactly_100_steps_is_fine() -> None:
    contacts = np.ones((150, 2), bool)
    contacts[100:, 1] = False  # left foot lifts after 100 steps of double support
    result = gait_rewards(contacts, np.zeros((150, 6)))
    assert result.terminated_at is None and not result.terms["rs"].any()


def test_double_support_variants() -> None:
    contacts, angles = np.ones((150, 2), bool), np.zeros((150, 6))
    whole = gait_rewards(contacts, angles, double_support_whole_run=True)
    assert whole.terminated_at == 100
    np.testing.assert_array_equal(whole.terms["rs"][:101], -2.0)
    assert not whole.terms["rs"][101:].any()
    without_rs = gait_rewards(contacts, angles, terms=("rn", "rlhs"))
    assert without_rs.terminated_at is None and set(without_rs.terms) == {"rn", "rlhs"}


def test_gait_number_counts_gaits_in_next_500_steps() -> None:
    n_steps = 1510
    result = gait_rewards(walk_contacts(n_steps), walk_angles(n_steps, 30))
    rn = result.terms["rn"]
    closes = list(range(70, n_steps, 60))  # every gait closes at a right strike
    assert result.right_strikes[-1] == closes[-1] == 1450
    assert rn[250] == pytest.approx(0.05 * 8)  # gaits closing at 310, ..., 730
    assert rn[249] == pytest.approx(0.05 * 9)  # ... and at 250
    for t in range(STAGE2, n_steps - 500 - 2):
        assert rn[t] == pytest.approx(0.05 * sum(t < e <= t + 500 for e in closes)), t
    assert not rn[:STAGE2].any()
    assert rn[1449] == pytest.approx(0.05) and rn[1450:].sum() == 0  # nothing after the end


def test_gaits_of_25_steps_are_not_counted() -> None:
    # Gaits 10-36 (26 steps, complete), 36-61 (25, not), 61-100, 100-160, 160-220: stage 2
    # starts at 100, not at 61.
    n_steps = 260
    right = contacts_from_strikes(n_steps, [10, 36, 61, 100, 160, 220])
    left = contacts_from_strikes(n_steps, [23, 48, 80, 130, 190])
    contacts, angles = np.stack([right, left], 1), walk_angles(n_steps, 30)
    result = gait_rewards(contacts, angles)
    rn, rlhs = result.terms["rn"], result.terms["rlhs"]
    assert not rn[:100].any() and not rlhs[:100].any()
    np.testing.assert_allclose(rn[100:160], 0.10)  # gaits closing at 160 and 220
    np.testing.assert_allclose(rn[160:220], 0.05)
    assert rlhs[100:220].min() > 0.19 and not rlhs[220:].any()

    lenient = gait_rewards(contacts, angles, min_gait_steps=24)
    assert lenient.terms["rlhs"][61:100].min() > 0.15
    np.testing.assert_allclose(lenient.terms["rn"][61:100], 0.15)


def test_gait_without_left_strike_scores_nothing_but_counts() -> None:
    contacts = walk_contacts(N_WALK)
    contacts[:, 1] = False  # a hopping robot
    result = gait_rewards(contacts, walk_angles(N_WALK, 30))
    for name in ("rlhs", "rcg", "rgs"):
        assert not result.terms[name].any(), name
    assert result.terms["rn"][STAGE2:LAST_RIGHT].min() > 0


def test_contact_chatter_shorter_than_debounce_is_ignored() -> None:
    contacts, angles = walk_contacts(N_WALK), walk_angles(N_WALK, 30)
    noisy = contacts.copy()
    for k in range(12):
        r = FIRST_RIGHT + 60 * k
        noisy[r + 12 : r + 14, 0] = False  # 2-step lift-off during right stance
        noisy[r + 45, 0] = True  # 1-step touch during right swing
        noisy[r + 52 : r + 54, 1] = True  # 2-step touch during left swing
    clean, chattering = gait_rewards(contacts, angles), gait_rewards(noisy, angles)
    np.testing.assert_array_equal(chattering.right_strikes, clean.right_strikes)
    for name in TERMS:
        np.testing.assert_array_equal(chattering.terms[name], clean.terms[name])
    undebounced = gait_rewards(noisy, angles, debounce=1)
    assert len(undebounced.right_strikes) > len(clean.right_strikes)


@pytest.mark.parametrize(
    ("after", "first_scored", "stage2"), [(0, 10, 0), (1, 70, 70), (2, 130, 130), (3, 190, 190)]
)
def test_stage2_starts_after_n_complete_gaits(after: int, first_scored: int, stage2: int) -> None:
    result = gait_rewards(walk_contacts(N_WALK), walk_angles(N_WALK, 30), stage2_after_gaits=after)
    rlhs, rn = result.terms["rlhs"], result.terms["rn"]
    assert not rlhs[:first_scored].any() and rlhs[first_scored:LAST_RIGHT].min() > 0.19
    assert not rn[:stage2].any() and rn[stage2] > 0  # with 0, r^n is paid from the start


def test_params_are_validated() -> None:
    with pytest.raises(ValueError, match="debounce"):
        GaitRewardParams(debounce=0)
    with pytest.raises(TypeError):
        gait_rewards(np.zeros((3, 2)), np.zeros((3, 6)), nonsense=1)
    with pytest.raises(ValueError, match="unknown"):
        gait_rewards(np.zeros((3, 2)), np.zeros((3, 6)), terms=("rx",))
    with pytest.raises(ValueError, match="need contacts"):
        gait_rewards(np.zeros((3, 2)), np.zeros((3, 5)))


# --- Streaming --------------------------------------------------------------------------------


def stream_episode(
    contacts: np.ndarray,
    angles: np.ndarray,
    terms: tuple[str, ...] = TERMS,
    params: GaitRewardParams | None = None,
    check_final: dict[str, np.ndarray] | None = None,
) -> tuple[dict[str, np.ndarray], int | None]:
    """Feeds an episode to a stream and applies its updates; returns (per-term rewards,
    terminated_at). With ``check_final`` (the expected rewards), also checks after every step
    that the steps the stream calls final already hold their final rewards."""
    stream = GaitRewardStream(params, terms)
    rewards = {name: np.zeros(len(contacts)) for name in terms}
    terminated_at = None
    for t in range(len(contacts)):
        update = stream.step(contacts[t], angles[t])
        assert set(update.now) == set(terms)
        assert all(v == 0 for name, v in update.now.items() if name != "rs")
        for name, value in update.now.items():
            rewards[name][t] += value
        for name, (idx, deltas) in update.corrections.items():
            assert idx.size and idx.min() >= 0 and idx.max() < t  # earlier, stored steps only
            np.add.at(rewards[name], idx, deltas)
        if check_final is not None:
            final = stream.final_before
            for name in terms:
                np.testing.assert_allclose(rewards[name][:final], check_final[name][:final])
        if update.terminate:
            terminated_at = t
            break
    assert not stream.end_episode().corrections
    return rewards, terminated_at


@st.composite
def episodes(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """Random contacts (runs with chatter, or a noisy periodic walk) and random angles."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    n_steps = draw(st.integers(0, 400))
    if draw(st.booleans()):
        feet = []
        for _ in range(2):
            lengths = np.where(
                rng.random(200) < 0.3, rng.integers(1, 5, 200), rng.integers(5, 45, 200)
            )
            values = (np.arange(200) + rng.integers(2)) % 2 == 0
            feet.append(np.repeat(values, lengths)[:n_steps])
        contacts = np.stack(feet, axis=1)
    else:
        period = int(rng.integers(20, 80))
        t = np.arange(n_steps)
        right = (t - rng.integers(period)) % period < 0.6 * period
        left = (t - rng.integers(period)) % period < 0.6 * period
        contacts = np.stack([right, left], axis=1) ^ (rng.random((n_steps, 2)) < 0.03)
    return contacts, rng.uniform(-1.5, 1.5, (n_steps, 6))


@st.composite
def small_params(draw: st.DrawFn) -> GaitRewardParams:
    """Thresholds scaled down so that short episodes reach every rule."""
    return GaitRewardParams(
        debounce=draw(st.integers(1, 4)),
        min_gait_steps=draw(st.integers(0, 30)),
        double_support_steps=draw(st.integers(0, 60)),
        double_support_whole_run=draw(st.booleans()),
        gait_count_horizon=draw(st.integers(0, 120)),
        stage2_after_gaits=draw(st.integers(0, 3)),
        gs_points=draw(st.integers(2, 60)),
    )


term_subsets = st.sets(st.sampled_from(TERMS)).map(lambda s: tuple(n for n in TERMS if n in s))


@PROPERTY
@given(episodes(), small_params(), term_subsets)
def test_streaming_equals_offline(
    episode: tuple[np.ndarray, np.ndarray], params: GaitRewardParams, terms: tuple[str, ...]
) -> None:
    contacts, angles = episode
    offline = gait_rewards(contacts, angles, terms=terms, **vars(params))
    streamed, terminated_at = stream_episode(contacts, angles, terms, params)
    assert terminated_at == offline.terminated_at
    assert set(streamed) == set(offline.terms) == set(terms)
    for name in terms:
        np.testing.assert_allclose(streamed[name], offline.terms[name], rtol=0, atol=1e-12)


@PROPERTY
@given(episodes(), small_params(), term_subsets)
def test_final_rewards_never_change(
    episode: tuple[np.ndarray, np.ndarray], params: GaitRewardParams, terms: tuple[str, ...]
) -> None:
    contacts, angles = episode
    offline = gait_rewards(contacts, angles, terms=terms, **vars(params))
    stream_episode(contacts, angles, terms, params, check_final=offline.terms)


def test_double_support_whole_run_is_final_only_when_the_run_ends() -> None:
    params = GaitRewardParams(double_support_whole_run=True)
    contacts = np.ones((150, 2), bool)
    contacts[:20, 0] = False  # double support from step 20, so it ends the episode at 120
    offline = gait_rewards(contacts, np.zeros((150, 6)), terms=("rs",), **vars(params))
    rs, terminated_at = stream_episode(
        contacts, np.zeros((150, 6)), ("rs",), params, check_final=offline.terms
    )
    assert terminated_at == offline.terminated_at == 120
    np.testing.assert_array_equal(rs["rs"][:121], np.r_[np.zeros(20), np.full(101, -2.0)])


def test_streaming_equals_offline_on_long_walk_with_default_params() -> None:
    contacts, angles = walk_contacts(1000, left_at=27), walk_angles(1000, 27)
    contacts[850:] = True  # walks, then stands until r^s ends the episode
    offline = gait_rewards(contacts, angles)
    streamed, terminated_at = stream_episode(contacts, angles, check_final=offline.terms)
    assert terminated_at == offline.terminated_at == 950
    for name in TERMS:
        assert offline.terms[name].any(), name  # every term fires on this walk
        np.testing.assert_allclose(streamed[name], offline.terms[name], rtol=0, atol=1e-12)


# --- The shaper and a replay buffer that wraps ------------------------------------------------


class RingBuffer:
    """Rewards of a replay ring buffer addressed by global transition ids (slot = id % capacity).

    Same id scheme and ``add_to_rewards(ids, deltas)`` as the project's replay buffer; to test
    that one instead, adapt :func:`make_buffer`.
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.rewards = np.zeros(capacity)
        self.next_id = 0

    def add(self, reward: float) -> int:
        self.rewards[self.next_id % self.capacity] = reward
        self.next_id += 1
        return self.next_id - 1

    def add_to_rewards(self, ids: np.ndarray, deltas: np.ndarray) -> None:
        live = ids >= self.next_id - self.capacity  # corrections to overwritten ids are dropped
        np.add.at(self.rewards, ids[live] % self.capacity, deltas[live])

    def reward_of(self, ids: np.ndarray) -> np.ndarray:
        return self.rewards[ids % self.capacity]


def make_buffer(capacity: int) -> RingBuffer:
    return RingBuffer(capacity)


def info_of(contacts: np.ndarray, angles: np.ndarray) -> dict[str, Any]:
    return {"foot_contacts": contacts, "joint_angles": angles}


def run_episode(
    shaper: GaitRewardShaper,
    buffer: RingBuffer,
    contacts: np.ndarray,
    angles: np.ndarray,
    env_rewards: np.ndarray,
) -> np.ndarray:
    """The training loop's side of the contract; returns the ids of the stored transitions."""
    shaper.reset()
    first_id = buffer.next_id
    for t in range(len(contacts)):
        shaped = shaper.step(env_rewards[t], info_of(contacts[t], angles[t]))
        buffer.add(shaped.reward)
        idx, deltas = shaped.corrections
        assert np.all(np.diff(idx) > 0)  # unique: safe for buffers that use fancy-index +=
        buffer.add_to_rewards(first_id + idx, deltas)
        if shaped.terminate:
            break
    idx, deltas = shaper.end_episode()
    buffer.add_to_rewards(first_id + idx, deltas)
    return np.arange(first_id, buffer.next_id)


@PROPERTY
@given(
    st.lists(episodes(), min_size=1, max_size=3),
    small_params(),
    st.integers(10, 900),
    st.integers(0, 899),
    st.integers(0, 2**32 - 1),
)
def test_rewards_independent_of_where_buffer_wraps(
    eps: list[tuple[np.ndarray, np.ndarray]],
    params: GaitRewardParams,
    capacity: int,
    prefill: int,
    seed: int,
) -> None:
    rng = np.random.default_rng(seed)
    shaper = GaitRewardShaper(TERMS, params, offset=-0.5)
    buffer = make_buffer(capacity)
    for _ in range(prefill % capacity):  # moves the wrap point
        buffer.add(0.0)
    for contacts, angles in eps:
        env_rewards = rng.normal(size=len(contacts))
        ids = run_episode(shaper, buffer, contacts, angles, env_rewards)
        offline = gait_rewards(contacts, angles, **vars(params))
        expected = env_rewards[: len(ids)] - 0.5 + offline.total()[: len(ids)]
        assert len(ids) == (
            offline.terminated_at + 1 if offline.terminated_at is not None else len(contacts)
        )
        # Transitions of this episode still in the buffer hold exactly their offline reward.
        live = ids >= buffer.next_id - capacity
        np.testing.assert_allclose(buffer.reward_of(ids[live]), expected[live], atol=1e-12)


def test_shaper_rewards_and_logged_totals() -> None:
    contacts, angles = walk_contacts(1000, left_at=27), walk_angles(1000, 27)
    env_rewards = np.linspace(-1, 2, 1000)
    shaper = GaitRewardShaper(("rs", "rn", "rlhs", "rcg"))
    buffer = make_buffer(2000)
    logged = dict.fromkeys(("offset", "rs", "rn", "rlhs", "rcg"), 0.0)
    shaper.reset()
    for t in range(1000):
        shaped = shaper.step(env_rewards[t], info_of(contacts[t], angles[t]))
        assert shaped.reward == pytest.approx(env_rewards[t] - 0.5)  # gait terms come later
        assert not shaped.terminate
        buffer.add(shaped.reward)
        buffer.add_to_rewards(*shaped.corrections)
        for name, value in shaped.terms.items():
            logged[name] += value
    buffer.add_to_rewards(*shaper.end_episode())

    offline = gait_rewards(contacts, angles, terms=("rs", "rn", "rlhs", "rcg"))
    np.testing.assert_allclose(
        buffer.reward_of(np.arange(1000)), env_rewards - 0.5 + offline.total(), atol=1e-12
    )
    expected = {"offset": -500.0, **{k: v.sum() for k, v in offline.terms.items()}}
    assert shaper.episode_totals == pytest.approx(expected)
    assert logged == pytest.approx(expected)
    assert expected["rn"] > 0 and expected["rlhs"] > 0 and expected["rcg"] > 0


def test_shaper_terminates_on_double_support_and_needs_info() -> None:
    shaper = GaitRewardShaper(("rs",))
    steps = [shaper.step(1.0, info_of(np.ones(2, bool), np.zeros(6))) for _ in range(101)]
    assert [s.terminate for s in steps] == [False] * 100 + [True]
    assert steps[-1].reward == pytest.approx(1.0 - 0.5 - 2.0)
    assert shaper.episode_totals == pytest.approx({"offset": -50.5, "rs": -2.0})
    shaper.reset()  # a new episode starts clean
    assert not shaper.step(1.0, info_of(np.ones(2, bool), np.zeros(6))).terminate
    with pytest.raises(KeyError):
        shaper.step(1.0, {"joint_angles": np.zeros(6)})


@PROPERTY
@given(
    st.lists(episodes(), min_size=1, max_size=3),
    small_params(),
    st.integers(10, 900),
    st.integers(0, 899),
    st.integers(0, 2**32 - 1),
)
def test_the_real_replay_buffer_holds_the_offline_rewards_wherever_it_wraps(
    eps: list[tuple[np.ndarray, np.ndarray]],
    params: GaitRewardParams,
    capacity: int,
    prefill: int,
    seed: int,
) -> None:
    """The same property with bipedbench's ReplayBuffer, fed as the Trainer feeds it
    (one observation slot per step plus one per episode end; corrections via the ids
    that ``add`` returned)."""
    from bipedbench.training.buffer import ReplayBuffer

    rng = np.random.default_rng(seed)
    shaper = GaitRewardShaper(TERMS, params, offset=-0.5)
    buffer = ReplayBuffer(capacity + 2, obs_dim=1, act_dim=1)
    zero = np.zeros(1)
    buffer.start_episode(zero)
    for k in range(prefill % capacity):  # moves the wrap point
        buffer.add(zero, 0.0, zero, terminated=False, truncated=k % 50 == 49)
        if k % 50 == 49:
            buffer.start_episode(zero)
    if buffer._current >= 0:
        buffer.add(zero, 0.0, zero, terminated=False, truncated=True)
    for contacts, angles in eps:
        if len(contacts) == 0:
            continue
        env_rewards = rng.normal(size=len(contacts))
        shaper.reset()
        buffer.start_episode(zero)
        ids: list[int] = []
        for t in range(len(contacts)):
            shaped = shaper.step(env_rewards[t], info_of(contacts[t], angles[t]))
            last = t == len(contacts) - 1 or shaped.terminate
            ids.append(buffer.add(zero, shaped.reward, zero, bool(shaped.terminate), last))
            steps, deltas = shaped.corrections
            if len(steps):
                buffer.add_to_rewards(np.asarray(ids)[steps], deltas)
            if shaped.terminate:
                break
        steps, deltas = shaper.end_episode()
        if len(steps):
            buffer.add_to_rewards(np.asarray(ids)[steps], deltas)
        offline = gait_rewards(contacts, angles, **vars(params))
        expected = env_rewards[: len(ids)] - 0.5 + offline.total()[: len(ids)]
        ids_arr = np.asarray(ids)
        live = ids_arr >= buffer.next_id - buffer.capacity
        got = buffer.reward[ids_arr[live] % buffer.capacity]
        np.testing.assert_allclose(got, expected[live], rtol=1e-5, atol=1e-5)  # float32 storage
