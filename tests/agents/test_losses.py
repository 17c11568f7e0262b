"""Losses of TD3, ATD3 and ATD3_RNN against hand-computed values on fixed tiny batches."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

from bipedbench.agents import ATD3, ATD3RNN, TD3, ATD3Config, ATD3RNNConfig, TD3Config
from bipedbench.agents.atd3 import atd3_actor_loss, atd3_critic_loss
from bipedbench.agents.atd3_rnn import gru_last
from bipedbench.agents.common import Batch
from bipedbench.agents.td3 import td3_actor_loss, td3_critic_loss, td3_target
from bipedbench.training.buffer import ReplayBuffer
from bipedbench.training.environment import ObsWindow

t = torch.tensor


def test_td3_target_takes_the_min_and_stops_at_terminal_states() -> None:
    y = td3_target(
        t([1.0, 2.0, 0.0]), t([1.0, 0.0, 1.0]), t([3.0, 5.0, -1.0]), t([4.0, 1.0, 2.0]), 0.5
    )
    # 1 + 0.5·min(3, 4); 2 + 0 (terminal); 0 + 0.5·min(−1, 2)
    torch.testing.assert_close(y, t([2.5, 2.0, -0.5]))


def test_td3_critic_and_actor_losses() -> None:
    q1, q2, y = t([1.0, 2.0]), t([0.0, 4.0]), t([1.0, 1.0])
    # MSE(q1, y) = (0 + 1)/2, MSE(q2, y) = (1 + 9)/2
    torch.testing.assert_close(td3_critic_loss(q1, q2, y), t(5.5))
    torch.testing.assert_close(td3_actor_loss(t([1.0, 3.0])), t(-2.0))  # Q1 only


def test_atd3_adversarial_critic_loss_and_its_gradient() -> None:
    q1 = t([1.0, 2.0], requires_grad=True)
    q2 = t([0.0, 4.0], requires_grad=True)
    y = t([1.0, 1.0])
    loss = atd3_critic_loss(q1, q2, y, beta=0.1)
    # 0.5 + 5 − 0.1 · MSE(q1, q2) = 5.5 − 0.1 · (1 + 4)/2
    torch.testing.assert_close(loss, t(5.25))
    loss.backward()
    # ∂/∂Q_i = (2/N)[(Q_i − y) − β(Q_i − Q_{3−i})]  (paper eq. 9, N = 2)
    torch.testing.assert_close(q1.grad, t([0.0 - 0.1 * 1.0, 1.0 - 0.1 * -2.0]))
    torch.testing.assert_close(q2.grad, t([-1.0 - 0.1 * -1.0, 3.0 - 0.1 * 2.0]))
    assert atd3_critic_loss(q1, q2, y, beta=0.0).item() == pytest.approx(5.5)


def test_atd3_actor_maximises_the_mean_of_both_critics() -> None:
    torch.testing.assert_close(atd3_actor_loss(t([1.0, 3.0]), t([3.0, 5.0])), t(-3.0))


def _batch(window: int, obs_dim: int = 3, act_dim: int = 2, n: int = 5) -> Batch:
    g = torch.Generator().manual_seed(0)
    return Batch(
        obs=torch.randn(n, window, obs_dim, generator=g),
        action=torch.rand(n, act_dim, generator=g) * 2 - 1,
        reward=torch.randn(n, generator=g),
        next_obs=torch.randn(n, window, obs_dim, generator=g),
        not_done=t([1.0, 0.0, 1.0, 1.0, 0.0]),
    )


AGENTS = [
    (TD3, TD3Config(hidden_sizes=(8, 8), policy_noise=0.0, policy_delay=1, gamma=0.9)),
    (ATD3, ATD3Config(hidden_sizes=(8, 8), policy_noise=0.0, policy_delay=1, gamma=0.9, beta=0.2)),
    (
        ATD3RNN,
        ATD3RNNConfig(
            window=2,
            actor_gru=6,
            actor_hidden=5,
            critic_gru=6,
            critic_action=3,
            critic_hidden=5,
            policy_noise=0.0,
            policy_delay=1,
            gamma=0.9,
            beta=0.2,
        ),
    ),
]


@pytest.mark.parametrize(("cls", "config"), AGENTS, ids=["td3", "atd3", "atd3_rnn"])
def test_update_reports_the_hand_computed_losses(cls: type, config: object) -> None:
    """One update's critic and actor losses equal the formulas on the agent's own networks."""
    torch.manual_seed(0)
    agent = cls(3, 2, config, torch.device("cpu"))
    batch = _batch(agent.window)
    inputs = (
        (batch.obs, batch.next_obs) if cls is ATD3RNN else (batch.obs[:, -1], batch.next_obs[:, -1])
    )
    s, s2 = inputs
    before = copy.deepcopy(agent)
    with torch.no_grad():
        a2 = before.actor_target(s2)  # policy_noise = 0: no smoothing noise
        q_next = torch.minimum(before.q1_target(s2, a2), before.q2_target(s2, a2))
        y = batch.reward + 0.9 * batch.not_done * q_next
        q1, q2 = before.q1(s, batch.action), before.q2(s, batch.action)
        expected = ((q1 - y) ** 2).mean() + ((q2 - y) ** 2).mean()
        if cls is not TD3:
            expected = expected - 0.2 * ((q1 - q2) ** 2).mean()

    metrics = agent.update(batch)
    torch.testing.assert_close(metrics["critic_loss"], expected)

    with torch.no_grad():  # the actor loss uses the critics after their step
        pi = before.actor(s)
        if cls is TD3:
            expected_actor = -agent.q1(s, pi).mean()
        else:
            expected_actor = -(0.5 * (agent.q1(s, pi) + agent.q2(s, pi))).mean()
    torch.testing.assert_close(metrics["actor_loss"], expected_actor)

    tau = config.tau  # type: ignore[attr-defined]
    for p_target, p_old, p_new in zip(
        agent.actor_target.parameters(),
        before.actor_target.parameters(),
        agent.actor.parameters(),
        strict=True,
    ):
        torch.testing.assert_close(p_target, (1 - tau) * p_old + tau * p_new)


def test_actor_update_is_delayed() -> None:
    agent = TD3(3, 2, TD3Config(hidden_sizes=(8,)), torch.device("cpu"))
    batch = _batch(1)
    assert "actor_loss" not in agent.update(batch)
    assert "actor_loss" in agent.update(batch)


def test_gru_last_equals_nn_gru_from_a_zero_hidden_state() -> None:
    torch.manual_seed(0)
    gru = torch.nn.GRU(4, 7, batch_first=True)
    params = list(gru.parameters())
    for window in (1, 2, 3):
        x = torch.randn(5, window, 4, requires_grad=True)
        out, ref = gru_last(gru, x), gru(x)[0][:, -1]
        torch.testing.assert_close(out, ref)
        weights = torch.randn_like(ref)  # a loss that weighs every output differently
        # window 1: W_hh meets only h0 = 0, so its gradient is zero (unused in gru_last)
        grads = torch.autograd.grad(
            (out * weights).sum(), [x, *params], allow_unused=True, materialize_grads=True
        )
        ref_grads = torch.autograd.grad((ref * weights).sum(), [x, *params])
        for g, r in zip(grads, ref_grads, strict=True):
            torch.testing.assert_close(g, r)


def test_atd3_rnn_uses_the_whole_window_in_order() -> None:
    torch.manual_seed(0)
    agent = ATD3RNN(3, 2, ATD3RNNConfig(actor_gru=8, critic_gru=8), torch.device("cpu"))
    window = np.array([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]], np.float32)
    a = agent.act(window)
    assert a.shape == (2,) and np.all(np.abs(a) <= 1)
    assert not np.allclose(a, agent.act(window[::-1].copy()))  # order matters
    changed = window.copy()
    changed[0] += 1.0
    assert not np.allclose(a, agent.act(changed))  # the older observation is used


def test_acting_windows_equal_the_training_windows() -> None:
    """ObsWindow (acting) and the replay buffer (training) build the same windows."""
    rng = np.random.default_rng(0)
    buffer = ReplayBuffer(50, 3, 1, window=3)
    window = ObsWindow(3, 3)
    for length in (4, 2):
        first = rng.normal(size=3).astype(np.float32)
        buffer.start_episode(first)
        current = window.reset(first).copy()
        np.testing.assert_array_equal(current, np.stack([first] * 3))
        for step in range(length):
            nxt = rng.normal(size=3).astype(np.float32)
            tid = buffer.add(np.zeros(1), 0.0, nxt, step == length - 1, False)
            after = window.push(nxt).copy()
            stored = buffer.gather(np.array([tid]))
            np.testing.assert_array_equal(stored["obs"][0], current)
            np.testing.assert_array_equal(stored["next_obs"][0], after)
            current = after
