"""The optimised updates against a plain reference implementation on the same batch.

The reference is written the straightforward way: ``nn.GRU`` for the recurrent networks,
autograd through everything (the critics' weight gradients are computed in the actor step
and then discarded), unfused Adam, a parameter-by-parameter Polyak update. The optimised
update (unrolled GRU from h0 = 0, frozen critics in the actor step, fused Adam,
``_foreach_lerp_``) must produce the same losses, gradients and parameters.
"""

from __future__ import annotations

import copy
import io
from typing import Any

import pytest
import torch
import torch.nn.functional as F
from torch import nn

from bipedbench.agents import ATD3, ATD3RNN, TD3, ATD3Config, ATD3RNNConfig, TD3Config
from bipedbench.agents.common import Batch, LeanFusedAdam

_MODULES = ("actor", "q1", "q2", "actor_target", "q1_target", "q2_target")


def _actor(agent: Any, net: nn.Module, obs: torch.Tensor) -> torch.Tensor:
    if isinstance(agent, ATD3RNN):
        return net.head(net.gru(obs)[0][:, -1])
    return net(obs[:, -1])


def _critic(agent: Any, net: nn.Module, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
    if isinstance(agent, ATD3RNN):
        features = torch.cat([net.gru(obs)[0][:, -1], net.action(action)], dim=-1)
        return net.head(features).squeeze(-1)
    return net(obs[:, -1], action)


class Reference:
    """A plain TD3/ATD3/ATD3_RNN update on a copy of ``agent``'s networks."""

    def __init__(self, agent: Any) -> None:
        self.agent = agent
        self.nets = {name: copy.deepcopy(getattr(agent, name)) for name in _MODULES}
        cfg = agent.config
        self.actor_opt = torch.optim.Adam(
            self.nets["actor"].parameters(), lr=cfg.actor_lr, foreach=False
        )
        critic_params = [*self.nets["q1"].parameters(), *self.nets["q2"].parameters()]
        self.critic_opt = torch.optim.Adam(critic_params, lr=cfg.critic_lr, foreach=False)
        self.updates = agent.updates

    def update(self, b: Batch) -> dict[str, torch.Tensor]:
        cfg, n, ag = self.agent.config, self.nets, self.agent
        beta = getattr(cfg, "beta", None)
        with torch.no_grad():
            noise = (torch.randn_like(b.action) * cfg.policy_noise).clamp(
                -cfg.noise_clip, cfg.noise_clip
            )
            next_a = (_actor(ag, n["actor_target"], b.next_obs) + noise).clamp(-1.0, 1.0)
            q_next = torch.min(
                _critic(ag, n["q1_target"], b.next_obs, next_a),
                _critic(ag, n["q2_target"], b.next_obs, next_a),
            )
            y = b.reward + cfg.gamma * b.not_done * q_next
        q1 = _critic(ag, n["q1"], b.obs, b.action)
        q2 = _critic(ag, n["q2"], b.obs, b.action)
        critic_loss = F.mse_loss(q1, y) + F.mse_loss(q2, y)
        if beta is not None:
            critic_loss = critic_loss - beta * F.mse_loss(q1, q2)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        critic_grads = [p.grad.clone() for p in self.critic_opt.param_groups[0]["params"]]
        self.critic_opt.step()
        out = {"critic_loss": critic_loss.detach(), "critic_grads": critic_grads}
        self.updates += 1
        if self.updates % cfg.policy_delay == 0:
            pi = _actor(ag, n["actor"], b.obs)
            if beta is None:
                actor_loss = -_critic(ag, n["q1"], b.obs, pi).mean()
            else:
                q1_pi, q2_pi = _critic(ag, n["q1"], b.obs, pi), _critic(ag, n["q2"], b.obs, pi)
                actor_loss = -(0.5 * (q1_pi + q2_pi)).mean()
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()
            with torch.no_grad():
                for name in ("actor", "q1", "q2"):
                    pairs = zip(n[f"{name}_target"].parameters(), n[name].parameters(), strict=True)
                    for target, source in pairs:
                        target.mul_(1.0 - cfg.tau).add_(cfg.tau * source)
            out["actor_loss"] = actor_loss.detach()
            out["actor_grads"] = [p.grad.clone() for p in n["actor"].parameters()]
        return out


def _batch(window: int, n: int = 100) -> Batch:
    g = torch.Generator().manual_seed(1)
    return Batch(
        obs=torch.randn(n, window, 22, generator=g),
        action=torch.rand(n, 6, generator=g) * 2 - 1,
        reward=torch.randn(n, generator=g),
        next_obs=torch.randn(n, window, 22, generator=g),
        not_done=(torch.rand(n, generator=g) > 0.1).float(),
    )


TOL = {"rtol": 1e-5, "atol": 1e-6}
# Gradients, against each tensor's own scale: float32 kernels sum in another order on another
# CPU (on an AMD EPYC TD3's actor gradients came out up to 2e-3 of their largest entry off the
# reference by the third update; on an Intel Xeon within 1e-6). A wrong loss or a missing term
# moves them by the gradient's own size.
GRAD_SCALE_TOL = 1e-2


def assert_grads_close(actual: list[torch.Tensor], expected: list[torch.Tensor]) -> None:
    for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
        off, scale = (a - e).abs().max().item(), e.abs().max().item()
        assert off <= GRAD_SCALE_TOL * scale + 1e-7, (
            f"gradient {i}: {off:.3g} off, scale {scale:.3g}"
        )


# Adam divides by √v: where a gradient is tiny, float-rounding differences (between the GRU
# implementations, or between CPUs) change that parameter's step by up to a few % of one
# lr-sized step (1e-3), and where it is ~0 can even flip its sign. So nearly every entry must
# match closely, and every entry within two lr-sized steps per update: a wrong update moves
# most entries by a step or more.
PARAM_TOL, PARAM_CLOSE_SHARE = 2e-5, 0.99


def assert_params_close(got: list[torch.Tensor], ref: list[torch.Tensor], updates: int) -> None:
    for i, (a, e) in enumerate(zip(got, ref, strict=True)):
        off = (a.detach() - e.detach()).abs()
        close = (off <= PARAM_TOL + 1e-5 * e.detach().abs()).float().mean().item()
        assert close >= PARAM_CLOSE_SHARE, f"parameter {i}: only {close:.1%} of entries match"
        assert off.max().item() <= 2e-3 * updates, f"parameter {i}: {off.max().item():.3g} off"


@pytest.mark.parametrize(
    ("cls", "config"),
    [(TD3, TD3Config()), (ATD3, ATD3Config()), (ATD3RNN, ATD3RNNConfig())],
    ids=["td3", "atd3", "atd3_rnn"],
)
def test_optimised_update_equals_the_plain_reference(cls: type, config: Any) -> None:
    torch.manual_seed(0)
    agent = cls(22, 6, config, torch.device("cpu"))
    agent.updates = 1  # so the first update includes the delayed actor step
    ref = Reference(agent)
    batch = _batch(agent.window)
    for step in range(3):  # actor step, critic only, actor step
        torch.manual_seed(100 + step)
        metrics = agent.update(batch)
        torch.manual_seed(100 + step)
        expected = ref.update(batch)
        torch.testing.assert_close(metrics["critic_loss"], expected["critic_loss"], **TOL)
        grads = [p.grad for p in agent.critic_params]
        assert_grads_close(grads, expected["critic_grads"])
        assert ("actor_loss" in metrics) == ("actor_loss" in expected)
        if "actor_loss" in expected:
            torch.testing.assert_close(metrics["actor_loss"], expected["actor_loss"], **TOL)
            actor_grads = [p.grad for p in agent.actor.parameters()]
            assert_grads_close(actor_grads, expected["actor_grads"])
        for name in _MODULES:
            got = list(getattr(agent, name).parameters())
            assert_params_close(got, list(ref.nets[name].parameters()), step + 1)


def _adam_pair() -> tuple[list[nn.Parameter], list[nn.Parameter]]:
    torch.manual_seed(0)
    net = nn.Sequential(nn.Linear(5, 7), nn.ReLU(), nn.Linear(7, 2))
    twin = copy.deepcopy(net)
    return list(net.parameters()), list(twin.parameters())


def _lean_and_stock() -> tuple[
    LeanFusedAdam, list[nn.Parameter], torch.optim.Adam, list[nn.Parameter]
]:
    """A LeanFusedAdam and a stock fused Adam on two identical copies of one network."""
    lean_params, ref_params = _adam_pair()
    lean = LeanFusedAdam(lean_params, 1e-3)
    return lean, lean_params, torch.optim.Adam(ref_params, 1e-3, fused=True), ref_params


def _assert_equal(params: list[nn.Parameter], others: list[nn.Parameter]) -> None:
    for a, b in zip(params, others, strict=True):
        assert torch.equal(a, b)


def _adam_steps(opt: torch.optim.Optimizer, params: list[nn.Parameter], n: int, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    for _ in range(n):
        opt.zero_grad(set_to_none=True)
        for p in params:
            p.grad = torch.randn(p.shape, generator=g)
        opt.step()


def test_lean_fused_adam_is_bit_identical_to_torch_fused_adam() -> None:
    lean, lean_params, ref, ref_params = _lean_and_stock()
    _adam_steps(lean, lean_params, 5, seed=1)
    _adam_steps(ref, ref_params, 5, seed=1)
    assert lean._cached is not None  # steps 2–5 took the direct kernel call
    _assert_equal(lean_params, ref_params)
    # The state dict is Adam's: it loads into a stock Adam and back, and both go on alike.
    stock = torch.optim.Adam(ref_params, 1e-3, fused=True)
    stock.load_state_dict(lean.state_dict())
    reloaded = LeanFusedAdam(lean_params, 1e-3)
    reloaded.load_state_dict(ref.state_dict())
    _adam_steps(reloaded, lean_params, 3, seed=2)
    _adam_steps(stock, ref_params, 3, seed=2)
    _assert_equal(lean_params, ref_params)
    assert reloaded.state[lean_params[0]]["step"].item() == 8
    twin = copy.deepcopy({"params": lean_params, "opt": reloaded})  # as copy.deepcopy(agent)
    _adam_steps(twin["opt"], twin["params"], 2, seed=3)
    _adam_steps(reloaded, lean_params, 2, seed=3)
    _assert_equal(lean_params, twin["params"])


def test_lean_fused_adam_skips_parameters_without_gradients_like_adam() -> None:
    lean, lean_params, ref, ref_params = _lean_and_stock()
    _adam_steps(lean, lean_params, 2, seed=1)
    _adam_steps(ref, ref_params, 2, seed=1)
    for opt, params in ((lean, lean_params), (ref, ref_params)):
        opt.zero_grad()
        params[0].grad = torch.ones_like(params[0])  # the other parameters have no gradient
        opt.step()
    _assert_equal(lean_params, ref_params)


def test_lean_fused_adam_keeps_step_hooks_and_profiler_ranges() -> None:
    lean, lean_params, ref, ref_params = _lean_and_stock()
    calls: list[str] = []
    pre = lean.register_step_pre_hook(lambda opt, args, kwargs: calls.append("pre"))
    post = lean.register_step_post_hook(lambda opt, args, kwargs: calls.append("post"))
    _adam_steps(lean, lean_params, 3, seed=1)
    assert calls == ["pre", "post"] * 3
    pre.remove()
    post.remove()
    _adam_steps(lean, lean_params, 2, seed=2)  # the fast path again
    assert calls == ["pre", "post"] * 3
    with torch.profiler.profile() as prof:
        _adam_steps(lean, lean_params, 1, seed=3)
    assert "Optimizer.step#LeanFusedAdam.step" in {e.name for e in prof.events()}
    _adam_steps(ref, ref_params, 3, seed=1)
    _adam_steps(ref, ref_params, 2, seed=2)
    _adam_steps(ref, ref_params, 1, seed=3)
    _assert_equal(lean_params, ref_params)


def test_lean_fused_adam_state_survives_torch_save_and_weights_only_load() -> None:
    lean, lean_params, ref, ref_params = _lean_and_stock()
    _adam_steps(lean, lean_params, 4, seed=1)
    _adam_steps(ref, ref_params, 4, seed=1)
    buffer = io.BytesIO()
    torch.save(lean.state_dict(), buffer)
    buffer.seek(0)
    loaded = torch.load(buffer, weights_only=True)
    assert [s["step"].item() for s in loaded["state"].values()] == [4.0] * len(lean_params)
    restored = LeanFusedAdam(lean_params, 1e-3)
    restored.load_state_dict(loaded)
    _adam_steps(restored, lean_params, 3, seed=2)
    _adam_steps(ref, ref_params, 3, seed=2)
    _assert_equal(lean_params, ref_params)
    assert [restored.state[p]["step"].item() for p in lean_params] == [7.0] * len(lean_params)


def test_lean_fused_adam_updates_a_param_group_added_later() -> None:
    lean, lean_params, ref, ref_params = _lean_and_stock()
    _adam_steps(lean, lean_params, 2, seed=1)
    _adam_steps(ref, ref_params, 2, seed=1)
    extra = [nn.Parameter(torch.ones(3)), nn.Parameter(torch.ones(3))]
    lean.add_param_group({"params": [extra[0]]})
    ref.add_param_group({"params": [extra[1]]})
    _adam_steps(lean, [*lean_params, extra[0]], 2, seed=2)
    _adam_steps(ref, [*ref_params, extra[1]], 2, seed=2)
    _assert_equal([*lean_params, extra[0]], [*ref_params, extra[1]])
    assert not torch.equal(extra[0], torch.ones(3))
