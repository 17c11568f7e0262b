"""Benchmark: what a hand-written backward would gain over autograd in TD3's update.

The probe update does TD3's update with the same kernels, in the same order, but backpropagates
through the MLPs by hand (``addmm``/``mm``, ``threshold_backward``, ``tanh_backward``),
using autograd only for the gradient of the loss with respect to the Q values. It is checked
against TD3's own update (the parameters after six updates must be identical) and then timed
against it in interleaved blocks (ABBA order, median of within-block ratios)::

    python benchmarks/manual_backward_probe.py

Not adopted: it would put hand-derived backward passes into the algorithm files, for the gain
this prints (RESULTS.md, "Why TD3 stops short of 50 % of the peak").
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).parent))
from isolated_update import interleaved_seconds, median_speedup, random_batch

from bipedbench.agents import TD3, TD3Config
from bipedbench.agents.common import Batch, soft_update, target_policy_action
from bipedbench.agents.td3 import td3_actor_loss, td3_critic_loss, td3_target


def _linears(net: nn.Sequential) -> list[nn.Linear]:
    return [m for m in net if isinstance(m, nn.Linear)]


@torch.no_grad()
def forward(net: nn.Sequential, x: torch.Tensor, tanh: bool) -> list[torch.Tensor]:
    """The input and every layer's activation (the last one is the output)."""
    acts, layers = [x], _linears(net)
    for i, lin in enumerate(layers):
        h = torch.addmm(lin.bias, acts[-1], lin.weight.t())
        acts.append(h.relu_() if i < len(layers) - 1 else h.tanh_() if tanh else h)
    return acts


@torch.no_grad()
def backward(
    net: nn.Sequential, acts: list[torch.Tensor], grad: torch.Tensor, tanh: bool, weights: bool
) -> torch.Tensor:
    """Sets the layers' ``.grad`` (if ``weights``) and returns the gradient of the input."""
    layers = _linears(net)
    for i in reversed(range(len(layers))):
        if i < len(layers) - 1:
            grad = torch.ops.aten.threshold_backward(grad, acts[i + 1], 0)
        elif tanh:
            grad = torch.ops.aten.tanh_backward(grad, acts[i + 1])
        if weights:
            layers[i].weight.grad = grad.t().mm(acts[i])
            layers[i].bias.grad = grad.sum(0)
        grad = grad.mm(layers[i].weight)
    return grad


def manual_update(agent: TD3, b: Batch) -> None:
    """TD3's update (``agents/td3.py``) with the MLP backward passes written by hand."""
    cfg = agent.config
    obs, next_obs = b.obs[:, -1], b.next_obs[:, -1]
    with torch.no_grad():
        next_action = target_policy_action(
            agent.actor_target, next_obs, b.action, cfg.policy_noise, cfg.noise_clip
        )
        q1_next = agent.q1_target(next_obs, next_action)
        q2_next = agent.q2_target(next_obs, next_action)
        y = td3_target(b.reward, b.not_done, q1_next, q2_next, cfg.gamma)
    x = torch.cat([obs, b.action], dim=-1)
    acts1, acts2 = forward(agent.q1.net, x, False), forward(agent.q2.net, x, False)
    q = torch.stack([acts1[-1].squeeze(-1), acts2[-1].squeeze(-1)]).requires_grad_()
    (dq,) = torch.autograd.grad(td3_critic_loss(q[0], q[1], y), q)
    backward(agent.q1.net, acts1, dq[0].unsqueeze(-1), False, weights=True)
    backward(agent.q2.net, acts2, dq[1].unsqueeze(-1), False, weights=True)
    agent.critic_opt.step()
    agent.updates += 1
    if agent.updates % cfg.policy_delay == 0:
        acts_pi = forward(agent.actor.net, obs, True)
        acts_q = forward(agent.q1.net, torch.cat([obs, acts_pi[-1]], dim=-1), False)
        q_pi = acts_q[-1].squeeze(-1).requires_grad_()
        (dq_pi,) = torch.autograd.grad(td3_actor_loss(q_pi), q_pi)
        dx = backward(agent.q1.net, acts_q, dq_pi.unsqueeze(-1), False, weights=False)
        backward(agent.actor.net, acts_pi, dx[:, obs.shape[1] :].contiguous(), True, weights=True)
        agent.actor_opt.step()
        soft_update(agent.actor_target, agent.actor, cfg.tau)
        soft_update(agent.q1_target, agent.q1, cfg.tau)
        soft_update(agent.q2_target, agent.q2, cfg.tau)


def make() -> TD3:
    torch.manual_seed(0)
    return TD3(22, 6, TD3Config(), torch.device("cpu"))


def check(batch: Batch) -> None:
    """Six updates each way from the same start: every parameter must be identical."""
    ours, probe = make(), make()
    for k in range(6):
        torch.manual_seed(k)
        ours.update(batch)
        torch.manual_seed(k)
        manual_update(probe, batch)
    for name in ("actor", "q1", "q2", "actor_target", "q1_target", "q2_target"):
        expected, got = getattr(ours, name).parameters(), getattr(probe, name).parameters()
        for a, b in zip(expected, got, strict=True):
            assert torch.equal(a, b), f"{name}: the hand-written backward differs from autograd's"


def speedup(blocks: int, per_block: int, batch: Batch) -> tuple[float, float, float]:
    """(autograd updates/s, manual updates/s, median within-block speed-up)."""
    ours, probe = make(), make()

    def autograd_updates(n: int) -> None:
        for _ in range(n):
            ours.update(batch)

    def manual_updates(n: int) -> None:
        for _ in range(n):
            manual_update(probe, batch)

    auto, manual = interleaved_seconds([autograd_updates, manual_updates], blocks, per_block)
    rate = statistics.median
    return 1 / rate(auto), 1 / rate(manual), median_speedup(auto, manual)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", default="1,2", help="thread counts to time")
    parser.add_argument("--blocks", type=int, default=40)
    parser.add_argument("--updates", type=int, default=20, help="updates per block")
    args = parser.parse_args()
    torch.set_flush_denormal(True)
    batch = random_batch(1)
    check(batch)
    print("hand-written backward: parameters identical to TD3's update after 6 updates")
    for threads in (int(t) for t in args.threads.split(",")):
        torch.set_num_threads(threads)
        auto, manual, ratio = speedup(args.blocks, args.updates, batch)
        print(
            f"{threads} thread(s): autograd {auto:.1f} updates/s, hand-written {manual:.1f}, "
            f"speed-up {ratio:.3f}× (median of {args.blocks} within-block ratios)"
        )


if __name__ == "__main__":
    main()
