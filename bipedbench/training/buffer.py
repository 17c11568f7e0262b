"""Replay buffer that stores each observation once and builds observation windows by index.

Layout: one ring of ``capacity`` slots, addressed by a global, monotonically increasing id
(slot = id % capacity). A slot holds one observation; if an action was taken from that
observation it also holds the transition (action, reward, terminated). An episode of L
transitions therefore uses L + 1 consecutive ids: the transition with id i goes from
observation i to observation i + 1, and the episode's last observation has no transition.
Windows of T observations are gathered by index (ids i − T + 1 … i, clipped at the episode's
first id, which repeats the first observation), so they never cross an episode boundary and
nothing is stored twice. Time-limit truncation ends an episode but is not ``terminated``.

Rewards of stored transitions can be rewritten by id (:meth:`ReplayBuffer.add_to_rewards`);
ids whose slot has since been overwritten are ignored, so this stays correct after wrapping.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch


class ReplayBuffer:
    """Ring buffer of transitions with episode-aware observation windows.

    Args:
        capacity: number of slots (observations). It holds ``capacity`` minus the number of
            stored episodes transitions, e.g. 999,000 transitions of 1,000-step episodes in
            1,000,000 slots.
        obs_dim: observation size.
        act_dim: action size.
        window: length T of the observation windows that :meth:`gather` returns.
    """

    def __init__(self, capacity: int, obs_dim: int, act_dim: int, window: int = 1) -> None:
        if window < 1:
            raise ValueError(f"window must be ≥ 1, got {window}")
        if capacity < window + 2:
            raise ValueError(f"capacity must be ≥ window + 2 = {window + 2}, got {capacity}")
        self.capacity, self.obs_dim, self.act_dim, self.window = capacity, obs_dim, act_dim, window
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.action = np.zeros((capacity, act_dim), np.float32)
        self.reward = np.zeros(capacity, np.float32)
        self.terminated = np.zeros(capacity, bool)
        self.has_transition = np.zeros(capacity, bool)
        self.episode_start = np.zeros(capacity, np.int64)  # id of the episode's first observation
        self.next_id = 0  # id of the next slot to write
        self.size = 0  # transitions in live slots
        self._current = -1  # id of the open episode's latest observation; -1: no open episode
        self._episode_start = 0
        self._offsets = np.arange(-(window - 1), 1, dtype=np.int64)

    def __len__(self) -> int:
        return self.size

    def _write_observation(self, obs: np.ndarray) -> int:
        new_id = self.next_id
        slot = new_id % self.capacity
        if self.has_transition[slot]:
            self.size -= 1  # overwrites transition new_id − capacity
        self.obs[slot] = obs
        self.has_transition[slot] = False
        self.terminated[slot] = False
        self.episode_start[slot] = self._episode_start
        self.next_id += 1
        self._current = new_id
        return new_id

    def start_episode(self, obs: np.ndarray) -> int:
        """Stores the first observation of a new episode; returns its id."""
        self._episode_start = self.next_id
        return self._write_observation(obs)

    def add(
        self,
        action: np.ndarray,
        reward: float,
        next_obs: np.ndarray,
        terminated: bool,
        truncated: bool,
    ) -> int:
        """Stores the transition from the episode's latest observation; returns its id.

        ``terminated`` (a true end: no bootstrapping) and ``truncated`` (a time limit) both end
        the episode; the next call must then be :meth:`start_episode`.
        """
        if self._current < 0:
            raise RuntimeError("add() needs an open episode: call start_episode(obs) first")
        tid = self._current
        slot = tid % self.capacity
        self.action[slot] = action
        self.reward[slot] = reward
        self.terminated[slot] = terminated
        self.has_transition[slot] = True
        self.size += 1
        self._write_observation(next_obs)
        if terminated or truncated:
            self._current = -1
        return tid

    def add_to_rewards(self, ids: np.ndarray, deltas: np.ndarray) -> int:
        """Adds ``deltas`` to the rewards of transitions ``ids``; returns how many were applied.

        Ids whose slot was overwritten since are silently dropped; ids that were never
        returned by :meth:`add` raise ``ValueError``. Repeated ids accumulate.
        """
        ids = np.asarray(ids, np.int64).reshape(-1)
        deltas = np.asarray(deltas, np.float64).reshape(-1)
        if ids.shape != deltas.shape:
            raise ValueError(f"ids and deltas differ in length: {ids.shape} vs {deltas.shape}")
        if ids.size == 0:
            return 0
        if ids.min() < 0 or ids.max() >= self.next_id:
            raise ValueError(f"transition ids out of range [0, {self.next_id}): {ids}")
        live = ids >= self.next_id - self.capacity
        slots = ids[live] % self.capacity
        if not self.has_transition[slots].all():
            raise ValueError("some ids are observations without a transition (episode ends)")
        np.add.at(self.reward, slots, deltas[live])
        return int(slots.size)

    def sample_ids(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` transition ids drawn uniformly (with replacement) from the samplable ones.

        Samplable: live transitions whose whole window is still stored (this excludes at most
        the T − 1 oldest ones).
        """
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        lo = max(0, self.next_id - self.capacity + self.window - 1)
        hi = self.next_id - 1  # the newest slot is an observation without a transition
        ids = rng.integers(lo, hi, size=n)
        # Episode-final observations have no transition; redraw them (vectorised rejection).
        for _ in range(1000):
            bad = ~self.has_transition[ids % self.capacity]
            if not bad.any():
                return ids
            ids[bad] = rng.integers(lo, hi, size=int(bad.sum()))
        raise RuntimeError("replay buffer holds (almost) no samplable transitions")

    def windows(self, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Observation-id windows ``(n, T)`` ending at s (ids) and at s′ (ids + 1)."""
        start = self.episode_start[ids % self.capacity][:, None]
        w = ids[:, None] + self._offsets
        return np.maximum(w, start), np.maximum(w + 1, start)

    def gather(self, ids: np.ndarray) -> dict[str, np.ndarray]:
        """Arrays for transitions ``ids``: obs/next_obs ``(n, T, obs_dim)``, action, reward,
        not_done (float32)."""
        obs_w, next_w = self.windows(ids)
        slots = ids % self.capacity
        return {
            "obs": self.obs[obs_w % self.capacity],
            "action": self.action[slots],
            "reward": self.reward[slots],
            "next_obs": self.obs[next_w % self.capacity],
            "not_done": 1.0 - self.terminated[slots].astype(np.float32),
        }

    def sample(self, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """:meth:`gather` of :meth:`sample_ids`."""
        return self.gather(self.sample_ids(n, rng))

    # --- checkpointing: plain tensors and ints only -----------------------------------
    _ARRAYS = ("obs", "action", "reward", "terminated", "has_transition", "episode_start")

    def state_dict(self) -> dict[str, Any]:
        """The filled part of the buffer as tensors, plus counters."""
        used = min(self.next_id, self.capacity)
        state: dict[str, Any] = {
            name: torch.from_numpy(getattr(self, name)[:used].copy()) for name in self._ARRAYS
        }
        state.update(
            capacity=self.capacity,
            obs_dim=self.obs_dim,
            act_dim=self.act_dim,
            window=self.window,
            next_id=self.next_id,
            size=self.size,
            current=self._current,
            current_episode_start=self._episode_start,
        )
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restores :meth:`state_dict`; the buffer's shape must match."""
        for key in ("capacity", "obs_dim", "act_dim", "window"):
            if int(state[key]) != getattr(self, key):
                raise ValueError(f"replay buffer {key} {state[key]} != {getattr(self, key)}")
        used = min(int(state["next_id"]), self.capacity)
        for name in self._ARRAYS:
            array = state[name].numpy()
            if len(array) != used:
                raise ValueError(f"replay buffer {name} has {len(array)} rows, expected {used}")
            getattr(self, name)[:used] = array
        self.next_id = int(state["next_id"])
        self.size = int(state["size"])
        self._current = int(state["current"])
        self._episode_start = int(state["current_episode_start"])
