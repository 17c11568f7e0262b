"""Probe: does ``torch.compile`` make the CPU update faster? Eager vs two compiled forms.

- ``modules``: ``nn.Module.compile`` of all six networks (update loop, backward, Adam eager);
- ``losses``: the whole critic loss (target + both critics) and the actor loss compiled as
  functions, so AOTAutograd also compiles their backward graphs; Adam stays the fused kernel.

Same maths as the agents' ``update`` (ATD3 losses for ATD3_RNN, TD3's for TD3); isolated
updates on a fixed batch of 100, rounds alternating::

    python benchmarks/compile_probe.py --threads 1
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from bipedbench.agents import get_agent
from bipedbench.agents.atd3 import atd3_actor_loss, atd3_critic_loss
from bipedbench.agents.common import frozen, soft_update
from bipedbench.agents.td3 import td3_actor_loss, td3_critic_loss, td3_target

sys.path.insert(0, str(Path(__file__).parent))
from isolated_update import calls_per_second, random_batch

NETWORKS = ("actor", "q1", "q2", "actor_target", "q1_target", "q2_target")


def make_update(agent_name: str, mode: str) -> tuple[Callable[[], None], float]:
    """An update closure on a fresh agent, and the seconds its compile + first updates took."""
    cls = get_agent(agent_name)
    torch.manual_seed(0)
    m: Any = cls(22, 6, cls.config_class(), torch.device("cpu"))
    w, cfg = m.window, m.config
    b = random_batch(w)
    obs, next_obs = (b.obs, b.next_obs) if w > 1 else (b.obs[:, -1], b.next_obs[:, -1])
    adversarial = agent_name != "td3"

    def critic_loss(noise: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            next_action = (m.actor_target(next_obs) + noise).clamp(-1.0, 1.0)
            q1_next, q2_next = (
                m.q1_target(next_obs, next_action),
                m.q2_target(next_obs, next_action),
            )
            y = td3_target(b.reward, b.not_done, q1_next, q2_next, cfg.gamma)
        q1, q2 = m.q1(obs, b.action), m.q2(obs, b.action)
        return atd3_critic_loss(q1, q2, y, cfg.beta) if adversarial else td3_critic_loss(q1, q2, y)

    def actor_loss() -> torch.Tensor:
        pi = m.actor(obs)
        return (
            atd3_actor_loss(m.q1(obs, pi), m.q2(obs, pi))
            if adversarial
            else td3_actor_loss(m.q1(obs, pi))
        )

    if mode == "modules":
        for name in NETWORKS:
            getattr(m, name).compile(dynamic=False)
    elif mode == "losses":
        critic_loss = torch.compile(critic_loss, dynamic=False)  # type: ignore[assignment]
        actor_loss = torch.compile(actor_loss, dynamic=False)  # type: ignore[assignment]

    def update() -> None:
        noise = (torch.randn_like(b.action) * cfg.policy_noise).clamp(
            -cfg.noise_clip, cfg.noise_clip
        )
        loss = critic_loss(noise)
        m.critic_opt.zero_grad(set_to_none=True)
        loss.backward()
        m.critic_opt.step()
        m.updates += 1
        if m.updates % cfg.policy_delay == 0:
            with frozen(m.critic_params):
                loss = actor_loss()
                m.actor_opt.zero_grad(set_to_none=True)
                loss.backward()
            m.actor_opt.step()
            for name in ("actor", "q1", "q2"):
                soft_update(getattr(m, f"{name}_target"), getattr(m, name), cfg.tau)

    t0 = time.perf_counter()
    for _ in range(4):
        update()
    return update, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--agents", default="td3,atd3_rnn")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.set_flush_denormal(True)
    modes = ("eager", "modules", "losses")
    print(f"{torch.get_num_threads()} threads, torch {torch.__version__}")
    print("| agent | eager | compiled modules | compiled losses (fwd + bwd graphs) |")
    print("|---|---|---|---|")
    for agent in args.agents.split(","):
        rates: dict[str, list[float]] = {mode: [] for mode in modes}
        startup: dict[str, float] = {}
        updates = {mode: make_update(agent, mode) for mode in modes}
        for mode, (_, seconds) in updates.items():
            startup[mode] = seconds
        for _ in range(args.rounds):
            for mode in modes:
                rates[mode].append(calls_per_second(updates[mode][0], args.seconds, warmup=5))
        cells = [
            f"{statistics.median(rates[mode]):.1f}/s (first 4 updates {startup[mode]:.1f} s)"
            for mode in modes
        ]
        print(f"| {agent} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
