"""True-Q error: how far a critic's estimate is from the discounted return it estimates.

The paper's measurement (its Q-value error, trained and tested on r^d − 0.5): every 1,000
steps the estimated Q — the mean critic value over 10,000 buffer (s, a) pairs (TD3: Q1;
ATD3, ATD3_RNN: (Q1 + Q2)/2, each agent's ``q_estimate``) — and every 10,000 steps the
true Q of 1,000 buffer states, each restored into the simulator, its stored action taken
and the current policy followed, the discounted training reward summed. Decided here:

- **Which states.** A uniform sample of every training transition so far, kept as a
  reservoir (Algorithm R, :class:`StateReservoir`) of ``capacity`` states: each holds the
  env snapshot taken just before the transition's action (exact on both backends: MuJoCo's
  full integration state, PyBullet's in-server ``saveState``), the action and the agent's
  observation window. Its memory is the reservoir's, not the buffer's: it does not grow
  with the run (``benchmarks/RESULTS.md`` has the measured bytes). Checkpoints keep the
  reservoir (:func:`pack_states`: MuJoCo's state array, PyBullet's world as a ``.bullet``
  file) and the generators of the measurement, so a resumed run measures what the
  uninterrupted run would have.
- **How far.** Each rollout runs until the episode terminates or for ``horizon`` steps
  (default 500: γ^500 < 0.7 %); the time limit is not applied, as the critic bootstraps
  through it.
- **Error.** normalised error = (mean estimate − mean true Q) / |mean true Q| over the same
  restored (s, a) pairs; the 10,000-pair estimate is logged beside it. The run's figure is the
  mean |normalised error| over the measurements in its last 50,000 steps.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import torch


class Restorable(Protocol):
    """An env whose exact state can be taken and given back (``bipedbench.BipedEnv``)."""

    def snapshot(self) -> Any: ...

    def restore(self, snapshot: Any) -> None: ...

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]: ...


@dataclass
class StoredState:
    """A training transition's start, exactly restorable: the env snapshot before the
    action, the action (agent scale, [-1, 1]) and the agent's observation window."""

    snapshot: Any
    action: np.ndarray
    window: np.ndarray


def pack_states(env: Any, states: list[StoredState]) -> list[dict[str, torch.Tensor]]:
    """``states`` as plain tensors for a checkpoint (``env.snapshot_to_arrays``: a bipedbench
    env); :func:`unpack_states` turns them back, in another process too."""
    return [
        {
            **{k: torch.from_numpy(v) for k, v in env.snapshot_to_arrays(s.snapshot).items()},
            "action": torch.from_numpy(np.array(s.action)),
            "window": torch.from_numpy(np.array(s.window)),
        }
        for s in states
    ]


def unpack_states(env: Any, packed: list[dict[str, torch.Tensor]]) -> list[StoredState]:
    """The states :func:`pack_states` wrote, restorable into ``env``."""
    states = []
    for item in packed:
        arrays = {k: v.numpy() for k, v in item.items() if k not in ("action", "window")}
        action, window = item["action"].numpy().copy(), item["window"].numpy().copy()
        states.append(StoredState(env.snapshot_from_arrays(arrays), action, window))
    return states


class StateReservoir:
    """A uniform random sample of ``capacity`` of the transitions offered so far.

    Call :meth:`offer` once per transition, before the env steps: it says where to store the
    transition (a slot index) or ``None``; then :meth:`put` the state there.
    """

    def __init__(self, capacity: int, rng: np.random.Generator) -> None:
        if capacity < 1:
            raise ValueError(f"reservoir capacity must be ≥ 1, got {capacity}")
        self.capacity = capacity
        self.rng = rng
        self.seen = 0
        self.items: list[StoredState | None] = []

    def offer(self) -> int | None:
        self.seen += 1
        if len(self.items) < self.capacity:
            self.items.append(None)
            return len(self.items) - 1
        j = int(self.rng.integers(self.seen))
        return j if j < self.capacity else None

    def put(self, slot: int, state: StoredState) -> None:
        self.items[slot] = state

    def states(self) -> list[StoredState]:
        return [s for s in self.items if s is not None]


def discounted_return(rewards: np.ndarray, gamma: float) -> float:
    """Σ_k γ^k r_k."""
    rewards = np.asarray(rewards, float)
    return float(np.sum(rewards * gamma ** np.arange(len(rewards))))


def true_q(
    env: Restorable,
    state: StoredState,
    policy,
    gamma: float,
    horizon: int,
    reward_offset: float = 0.0,
    scale=lambda a: a,
) -> float:
    """The discounted return from ``state``: restore, take its action, then follow
    ``policy`` (observation window → action in [-1, 1]) for up to ``horizon`` steps in all,
    stopping at termination; ``reward_offset`` is added to every reward (e.g. −0.5)."""
    one_by_one = lambda windows: np.stack([policy(w) for w in windows])  # noqa: E731
    return true_q_lockstep([env], env, [state], one_by_one, gamma, horizon, reward_offset, scale)[0]


def true_q_lockstep(
    envs: Sequence[Any],
    owner: Any,
    states: Sequence[StoredState],
    policy_batch: Callable[[np.ndarray], np.ndarray],
    gamma: float,
    horizon: int,
    reward_offset: float = 0.0,
    scale=lambda a: a,
) -> list[float]:
    """:func:`true_q` of every state, ``len(envs)`` rollouts at a time stepped side by side
    and ``policy_batch`` (windows ``(B, T, obs_dim)`` → actions ``(B, act_dim)``) called
    once per step for all of them: one batched forward pass instead of B, which is most of
    a step's cost for a GRU policy. The states were taken in ``owner`` (``envs[0]``, or an
    env of the same model); any other env gets them through ``snapshot_to_arrays`` (exact).
    With one env the rollouts are one at a time (:func:`true_q`); side by side they are the
    same up to the float rounding of a batched forward pass."""
    trues: list[float] = []
    for start in range(0, len(states), len(envs)):
        chunk = states[start : start + len(envs)]
        for env, s in zip(envs, chunk, strict=False):
            if env is owner:
                env.restore(s.snapshot)
            else:
                env.restore(env.snapshot_from_arrays(owner.snapshot_to_arrays(s.snapshot)))
        windows = np.stack([np.array(s.window, copy=True) for s in chunk])
        actions = [s.action for s in chunk]
        rewards: list[list[float]] = [[] for _ in chunk]
        running = list(range(len(chunk)))
        for _ in range(horizon):
            still = []
            for i in running:
                obs, reward, terminated, _truncated, _ = envs[i].step(scale(actions[i]))
                rewards[i].append(float(reward) + reward_offset)
                if not terminated:
                    windows[i, :-1] = windows[i, 1:]
                    windows[i, -1] = obs
                    still.append(i)
            running = still
            if not running:
                break
            for i, action in zip(running, policy_batch(windows[running]), strict=True):
                actions[i] = action
        trues += [discounted_return(np.array(r), gamma) for r in rewards]
    return trues


#: The paper's protocol's fixed numbers (the run's settings are TrainConfig's q_error_*):
#: buffer (s, a) pairs per estimate of the critic's Q,
ESTIMATE_PAIRS = 10_000
#: and the window of steps the run's figure averages its last measurements over.
WINDOW_STEPS = 50_000


def normalised_error(estimate: float, true: float) -> float:
    """(estimate − true) / |true| (NaN when the true Q is 0)."""
    return (estimate - true) / abs(true) if true != 0 else float("nan")


def last_window_mean_abs(
    steps: np.ndarray, errors: np.ndarray, last_step: int, window: int
) -> float:
    """Mean |error| of the measurements taken after ``last_step − window``."""
    steps, errors = np.asarray(steps), np.asarray(errors, float)
    keep = steps > last_step - window
    return float(np.mean(np.abs(errors[keep]))) if keep.any() else float("nan")
