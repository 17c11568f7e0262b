"""Replay buffer: windows by index, episode boundaries, wrap-around, reward rewrites."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bipedbench.training.buffer import ReplayBuffer


def obs(k: int, dim: int = 2) -> np.ndarray:
    """A recognisable observation: every entry equals k."""
    return np.full(dim, float(k), np.float32)


def fill(buffer: ReplayBuffer, lengths: list[int], truncate_last: bool = True) -> list[list[int]]:
    """Episodes of the given lengths; observation k of the whole stream has value k.

    Returns the transition ids per episode. Episodes end terminated, except a truncated last
    one (when ``truncate_last``).
    """
    ids, k = [], 0
    for e, length in enumerate(lengths):
        buffer.start_episode(obs(k))
        k += 1
        episode = []
        for t in range(length):
            last = t == length - 1
            truncated = last and truncate_last and e == len(lengths) - 1
            episode.append(
                buffer.add(np.full(1, k), float(k), obs(k), last and not truncated, truncated)
            )
            k += 1
        ids.append(episode)
    return ids


def test_windows_start_with_copies_and_never_cross_episodes() -> None:
    buffer = ReplayBuffer(100, 2, 1, window=3)
    episodes = fill(buffer, [4, 3])
    # Episode 1 holds observations 0..4, episode 2 observations 5..8.
    first = buffer.gather(np.array(episodes[0]))
    np.testing.assert_array_equal(
        first["obs"][:, :, 0], [[0, 0, 0], [0, 0, 1], [0, 1, 2], [1, 2, 3]]
    )
    np.testing.assert_array_equal(
        first["next_obs"][:, :, 0], [[0, 0, 1], [0, 1, 2], [1, 2, 3], [2, 3, 4]]
    )
    second = buffer.gather(np.array(episodes[1]))
    np.testing.assert_array_equal(second["obs"][:, :, 0], [[5, 5, 5], [5, 5, 6], [5, 6, 7]])
    np.testing.assert_array_equal(second["next_obs"][:, :, 0], [[5, 5, 6], [5, 6, 7], [6, 7, 8]])


def test_each_observation_is_stored_once() -> None:
    buffer = ReplayBuffer(100, 2, 1, window=2)
    fill(buffer, [4, 3])
    # 7 transitions + 2 episode starts = 9 observations in 9 slots.
    assert buffer.next_id == 9 and len(buffer) == 7
    np.testing.assert_array_equal(buffer.obs[:9, 0], np.arange(9))


def test_terminated_vs_truncated() -> None:
    buffer = ReplayBuffer(100, 2, 1)
    episodes = fill(buffer, [2, 2])  # first ends terminated, last truncated (time limit)
    not_done = buffer.gather(np.array(episodes[0] + episodes[1]))["not_done"]
    np.testing.assert_array_equal(not_done, [1, 0, 1, 1])


def test_rewards_and_actions_by_id() -> None:
    buffer = ReplayBuffer(100, 2, 1)
    (episode,) = fill(buffer, [3])
    batch = buffer.gather(np.array(episode))
    np.testing.assert_array_equal(batch["reward"], [1, 2, 3])
    np.testing.assert_array_equal(batch["action"][:, 0], [1, 2, 3])


def test_add_to_rewards_and_wrap_around() -> None:
    buffer = ReplayBuffer(8, 2, 1, window=2)
    (first,) = fill(buffer, [3], truncate_last=False)  # ids 0, 1, 2; observation 3 ends it
    assert first == [0, 1, 2]
    assert buffer.add_to_rewards(np.array([0, 2, 2]), np.array([10.0, 1.0, 1.0])) == 3
    np.testing.assert_array_equal(buffer.gather(np.array(first))["reward"], [11, 2, 5])
    # Wrap: 8 more slots overwrite ids 0..7; the old ids are dropped silently.
    buffer.start_episode(obs(100))
    new = [buffer.add(np.zeros(1), 0.0, obs(101 + t), False, False) for t in range(7)]
    assert buffer.next_id == 12 and new == [4, 5, 6, 7, 8, 9, 10]
    applied = buffer.add_to_rewards(np.array([0, 1, 2, 4, 10]), np.full(5, 1.0))
    assert applied == 2  # ids 0..2 were overwritten (ids 4..11 are live)
    np.testing.assert_array_equal(buffer.gather(np.array([4, 10]))["reward"], [1, 1])
    with pytest.raises(ValueError, match="out of range"):
        buffer.add_to_rewards(np.array([12]), np.array([1.0]))


def test_windows_after_wrap_use_live_observations_only() -> None:
    buffer = ReplayBuffer(6, 2, 1, window=3)
    buffer.start_episode(obs(0))
    for k in range(1, 10):  # one long episode: observation k has id k
        buffer.add(np.zeros(1), 0.0, obs(k), False, False)
    # Live ids 4..9; samplable transitions need their window (ids − 2 … id) live: 6, 7, 8.
    ids = buffer.sample_ids(500, np.random.default_rng(0))
    assert set(ids.tolist()) == {6, 7, 8}
    batch = buffer.gather(np.array([6, 8]))
    np.testing.assert_array_equal(batch["obs"][:, :, 0], [[4, 5, 6], [6, 7, 8]])
    np.testing.assert_array_equal(batch["next_obs"][:, :, 0], [[5, 6, 7], [7, 8, 9]])


def test_sampling_skips_episode_final_observations() -> None:
    buffer = ReplayBuffer(50, 2, 1, window=2)
    episodes = fill(buffer, [1, 1, 1, 2, 1])
    valid = {i for e in episodes for i in e}
    ids = buffer.sample_ids(2000, np.random.default_rng(1))
    assert set(ids.tolist()) == valid


def test_state_dict_round_trip() -> None:
    buffer = ReplayBuffer(10, 2, 1, window=2)
    fill(buffer, [4, 5], truncate_last=False)
    buffer.start_episode(obs(50))
    buffer.add(np.ones(1), 1.0, obs(51), False, False)  # an open episode
    copy = ReplayBuffer(10, 2, 1, window=2)
    copy.load_state_dict(buffer.state_dict())
    rng_a, rng_b = np.random.default_rng(3), np.random.default_rng(3)
    a, b = buffer.sample(64, rng_a), copy.sample(64, rng_b)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert copy.add(np.ones(1), 2.0, obs(52), False, False) == buffer.add(
        np.ones(1), 2.0, obs(52), False, False
    )
    with pytest.raises(ValueError, match="window"):
        ReplayBuffer(10, 2, 1, window=3).load_state_dict(buffer.state_dict())


def test_add_needs_an_open_episode() -> None:
    buffer = ReplayBuffer(10, 2, 1)
    with pytest.raises(RuntimeError, match="start_episode"):
        buffer.add(np.zeros(1), 0.0, obs(1), False, False)
    with pytest.raises(ValueError, match="empty"):
        buffer.sample_ids(1, np.random.default_rng(0))


@settings(max_examples=60, deadline=None)
@given(
    lengths=st.lists(st.integers(1, 6), min_size=1, max_size=8),
    capacity=st.integers(5, 30),
    window=st.integers(1, 3),
)
def test_matches_a_naive_reference(lengths: list[int], capacity: int, window: int) -> None:
    """Against a list-of-episodes reference: live windows, rewards, dropping after wrap."""
    if capacity < window + 2:
        capacity = window + 2
    buffer = ReplayBuffer(capacity, 1, 1, window)
    reference: dict[int, tuple[list[float], list[float], float]] = {}
    k = 0
    for length in lengths:
        buffer.start_episode(np.array([k], np.float32))
        history = [float(k)]
        k += 1
        for t in range(length):
            tid = buffer.add(
                np.zeros(1), float(k), np.array([k], np.float32), t == length - 1, False
            )
            window_s = [history[max(0, len(history) - window + i)] for i in range(window)]
            history.append(float(k))
            window_s2 = [history[max(0, len(history) - window + i)] for i in range(window)]
            reference[tid] = (window_s, window_s2, float(k))
            k += 1
    ids = np.array(sorted(reference), np.int64)
    buffer.add_to_rewards(ids, np.full(len(ids), 0.5))
    sampled = np.unique(buffer.sample_ids(400, np.random.default_rng(0)))
    batch = buffer.gather(sampled)
    for row, tid in enumerate(sampled):
        window_s, window_s2, reward = reference[int(tid)]
        assert batch["obs"][row, :, 0].tolist() == window_s
        assert batch["next_obs"][row, :, 0].tolist() == window_s2
        assert batch["reward"][row] == reward + 0.5
