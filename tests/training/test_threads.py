"""``--threads auto``: the tuner keeps the thread count whose real updates ran fastest."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
import torch

from bipedbench.training.config import ConfigError
from bipedbench.training.threads import ThreadTuner, candidate_counts, parse_threads


@pytest.fixture(autouse=True)
def _restore_threads() -> Iterator[None]:
    before = torch.get_num_threads()
    yield
    torch.set_num_threads(before)


def slow_at(slow: int, seconds: float = 0.004) -> tuple[list[int], object]:
    """An update that takes ``seconds`` at ``slow`` threads and ~0 otherwise; records counts."""
    seen: list[int] = []

    def update(i: int) -> None:
        seen.append(torch.get_num_threads())
        if torch.get_num_threads() == slow:
            time.sleep(seconds)

    return seen, update


@pytest.mark.parametrize(("slow", "expected"), [(2, 1), (1, 2)])
def test_tuner_keeps_the_faster_count(slow: int, expected: int) -> None:
    tuner = ThreadTuner([1, 2], probe=5, period=100)
    seen, update = slow_at(slow)
    tuner.run(50, update)
    assert tuner.current == expected
    assert set(tuner.timings) == {1, 2}
    assert seen[-1] == expected and torch.get_num_threads() == expected
    probe_updates = sum(1 for _ in seen) - seen[::-1].index(3 - expected)
    assert probe_updates <= 2 * (5 + 1)  # one probe, then only the chosen count


def test_a_much_slower_count_is_cut_short() -> None:
    tuner = ThreadTuner([1, 2], probe=10, period=1000)
    seen, update = slow_at(2, seconds=0.01)
    tuner.run(40, update)
    assert tuner.current == 1
    assert 2 <= seen.count(2) < 10  # warm-up + a couple, not the whole probe


def test_a_probe_spans_episode_ends_and_repeats_every_period() -> None:
    tuner = ThreadTuner([1, 2], probe=3, period=20)
    seen, update = slow_at(2)
    for _ in range(8):  # short episodes: 4 updates each
        tuner.run(4, update)
    # warm-up + 3 timed at 1 thread; at 2 threads warm-up + 1 (already 2× slower: cut short);
    # then 20 updates at the faster count, and the next probe.
    probe = [1] * 4 + [2] * 2
    assert seen == probe + [1] * 20 + probe
    assert tuner.current == 1


def test_candidate_counts_and_parsing() -> None:
    assert candidate_counts(1) == [1]
    assert candidate_counts(2) == [1, 2]
    assert candidate_counts(6) == [1, 2, 4]
    assert candidate_counts(64) == [1, 2, 4, 8]
    assert (
        parse_threads("auto") == "auto" and parse_threads("3") == 3 and parse_threads(None) is None
    )
    for bad in ("0", "-2", "many", "1.5"):
        with pytest.raises(ConfigError, match="--threads must be"):
            parse_threads(bad)


def test_updates_turning_slow_start_a_new_probe_before_the_period() -> None:
    tuner = ThreadTuner([1, 2], probe=3, period=10_000, slow_updates=5)
    slow = {"count": 2}
    seen: list[int] = []

    def update(i: int) -> None:
        seen.append(torch.get_num_threads())
        if torch.get_num_threads() == slow["count"]:
            time.sleep(0.004)

    tuner.run(30, update)
    assert tuner.current == 1 and tuner.probes == 1
    slow["count"] = 1  # now the chosen count is the slow one (a core was taken)
    tuner.run(30, update)
    assert tuner.current == 2 and tuner.probes == 2
    assert seen[30:35] == [1] * 5  # five slow updates, then the probe
