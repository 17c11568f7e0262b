"""``--q-error`` as a probe the training loop calls at its hooks: the paper's measurement of
how far the critic's Q is from the policy's true discounted return.

The loop calls :meth:`QErrorProbe.offer` before each training step (a reservoir keeps a
uniform sample of the visited states, each exactly restorable), :meth:`QErrorProbe.after_step`
after each (every ``q_error_every / 10`` steps the critic's estimate over buffer pairs, every
``q_error_every`` steps also the true Q of the reservoir's states, by restored rollouts), and
:meth:`QErrorProbe.state` / :meth:`QErrorProbe.load` at checkpoints. It draws from its own
generators, so measuring never changes the run's random streams; its settings are
:class:`~bipedbench.training.config.TrainConfig`'s ``q_error_*`` fields, the one Q-error config.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from bipedbench.agents.common import policy_batch
from bipedbench.analysis.q_error import (
    ESTIMATE_PAIRS,
    WINDOW_STEPS,
    StateReservoir,
    StoredState,
    last_window_mean_abs,
    normalised_error,
    pack_states,
    true_q_lockstep,
    unpack_states,
)
from bipedbench.training.checkpoint import CsvLog
from bipedbench.training.config import TrainConfig

Q_ERROR_COLUMNS = [
    "step",
    "estimated_q",
    "true_q",
    "estimated_q_states",
    "normalised_error",
    "states",
    "seconds",
]


def q_error_problems(env: gym.Env, agent: Any, env_name: str, agent_name: str,
                     reward: str, has_gait_terms: bool) -> list[str]:  # fmt: skip
    """Why ``--q-error`` cannot measure this run (empty: it can)."""
    problems = []
    if not hasattr(env.unwrapped, "snapshot"):
        problems.append(f"{env_name} cannot restore states (bipedbench envs can)")
    if not hasattr(agent, "q_estimate"):
        problems.append(f"agent {agent_name} has no q_estimate")
    if has_gait_terms:
        problems.append(
            f"--reward {reward} has gait terms, which a restored state cannot replay (the "
            "paper measures on paper_rd: r^d − 0.5)"
        )
    return problems


class QErrorProbe:
    """The Q-error measurement of one run (``q_error.csv``).

    Args:
        train: the run's protocol (its ``q_error_*`` settings and seed).
        env: the training env, whose states are sampled and restored.
        make_env: builds one more env of the run's kind (for side-by-side rollouts).
        gamma: the agent's discount.
        offset: the reward spec's constant offset (r^d − 0.5: −0.5), part of the true Q.
        scale: maps actions in [-1, 1] to the env's action space.
        device: where the critic lives.
    """

    def __init__(
        self,
        train: TrainConfig,
        env: gym.Env,
        make_env: Callable[[], gym.Env],
        gamma: float,
        offset: float,
        scale: Callable[[np.ndarray], np.ndarray],
        device: torch.device,
    ) -> None:
        self.train, self.env, self._make_env = train, env, make_env
        self.gamma, self.offset, self.scale, self.device = gamma, offset, scale, device
        self.reservoir = StateReservoir(
            train.q_error_states, np.random.default_rng([train.seed, 2])
        )
        self.rng = np.random.default_rng([train.seed, 3])
        self._pool: list[gym.Env] = []
        self.log: CsvLog | None = None

    # --- files and checkpoints ------------------------------------------------------------
    def open_log(self, run_dir: Path) -> None:
        self.log = CsvLog(run_dir / "q_error.csv", Q_ERROR_COLUMNS)

    def state(self) -> tuple[dict[str, Any], list[dict[str, Any]]] | None:
        """(tensors, generator states) for a checkpoint; ``None`` where the env cannot pack
        its states."""
        env = self.env.unwrapped
        if not hasattr(env, "snapshot_to_arrays"):
            return None
        tensors = {"seen": self.reservoir.seen, "states": pack_states(env, self.reservoir.items)}
        return tensors, [self.reservoir.rng.bit_generator.state, self.rng.bit_generator.state]

    def load(self, saved: dict[str, Any], rngs: list[dict[str, Any]]) -> None:
        """Restores :meth:`state` (the reservoir's states into this run's env)."""
        self.reservoir.items = unpack_states(self.env.unwrapped, saved["states"])
        self.reservoir.seen = int(saved["seen"])
        self.reservoir.rng.bit_generator.state = rngs[0]
        self.rng.bit_generator.state = rngs[1]

    def summary(self, step: int) -> float:
        """The run's figure: mean |normalised error| over the last :data:`WINDOW_STEPS`."""
        assert self.log is not None
        rows = [r for r in self.log.rows() if r.get("normalised_error")]
        return last_window_mean_abs(
            np.array([int(r["step"]) for r in rows]),
            np.array([float(r["normalised_error"]) for r in rows]),
            step,
            WINDOW_STEPS,
        )

    def close(self) -> None:
        for env in self._pool:
            env.close()
        self._pool = []

    # --- the loop's hooks -----------------------------------------------------------------
    def offer(self, action: np.ndarray, window: np.ndarray) -> None:
        """Before a training step: the state about to be acted on, maybe kept."""
        if (slot := self.reservoir.offer()) is not None:
            snapshot = self.env.unwrapped.snapshot()
            self.reservoir.put(slot, StoredState(snapshot, action.copy(), window.copy()))

    def after_step(self, step: int, buffer: Any, batch_size: int, agent: Any) -> None:
        """After a training step: a q_error.csv row when the schedule says so."""
        every = self.train.q_error_every
        if step % (every // 10 or 1) == 0:
            self.measure(step, buffer, batch_size, agent, true=step % every == 0)

    def measure(self, step: int, buffer: Any, batch_size: int, agent: Any, true: bool) -> None:
        """One row of q_error.csv: the estimate over buffer pairs, and with ``true`` the
        true Q of the reservoir's states (the training env is put back as it was)."""
        if len(buffer) < batch_size:
            return
        assert self.log is not None
        t0 = time.perf_counter()
        arrays = buffer.sample(min(ESTIMATE_PAIRS, len(buffer)), self.rng)
        estimate = self._estimate(agent, arrays["obs"], arrays["action"])
        row: dict[str, Any] = {"step": step, "estimated_q": estimate}
        states = self.reservoir.states() if true else []
        if states:
            env = self.env.unwrapped
            current = env.snapshot()
            horizon = self.train.q_error_horizon
            trues = true_q_lockstep(self._envs(), env, states, policy_batch(agent), self.gamma,
                                    horizon, self.offset, self.scale)  # fmt: skip
            env.restore(current)
            on_states = self._estimate(
                agent, np.stack([s.window for s in states]), np.stack([s.action for s in states])
            )
            mean_true = float(np.mean(trues))
            row |= {
                "true_q": mean_true,
                "estimated_q_states": on_states,
                "normalised_error": normalised_error(on_states, mean_true),
                "states": len(states),
            }
        row["seconds"] = time.perf_counter() - t0
        self.log.append(row)

    def _envs(self) -> list[Any]:
        """The training env and ``q_error_envs − 1`` more of its kind, made on first use."""
        extra = self.train.q_error_envs - 1 - len(self._pool)
        self._pool += [self._make_env() for _ in range(max(extra, 0))]
        return [self.env.unwrapped] + [e.unwrapped for e in self._pool]

    def _estimate(self, agent: Any, obs: np.ndarray, action: np.ndarray) -> float:
        def to(a: np.ndarray) -> torch.Tensor:
            return torch.from_numpy(np.ascontiguousarray(a, np.float32)).to(self.device)

        return float(agent.q_estimate(to(obs), to(action)).mean().item())
