"""Each agent learns Pendulum-v1: a real learning check (slow, but it stays in CI).

Networks are smaller than the paper's so that the three runs fit in about two minutes on
two CPU cores: TD3/ATD3 MLPs 64-64; ATD3_RNN GRU 64 (actor and critics), dense 64, action
embedding 32, window T = 2. Everything else is the paper's protocol except the budget:
1,000 random steps (not 10,000), 10,000 steps, evaluation (10 deterministic episodes)
every 1,000 steps. A random policy scores about −1,200 to −1,500; the check is the paper's
metric, the highest evaluation, > −400 (these configurations reach about −180).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bipedbench.training import EnvConfig, RunConfig, TrainConfig, Trainer

SMALL = {
    "td3": {"hidden_sizes": [64, 64]},
    "atd3": {"hidden_sizes": [64, 64]},
    "atd3_rnn": {
        "actor_gru": 64,
        "actor_hidden": 64,
        "critic_gru": 64,
        "critic_action": 32,
        "critic_hidden": 64,
    },
}


@pytest.mark.slow
@pytest.mark.parametrize("agent", ["td3", "atd3", "atd3_rnn"])
def test_agent_learns_pendulum(agent: str, tmp_path: Path) -> None:
    config = RunConfig(
        agent=agent,
        agent_config=SMALL[agent],
        train=TrainConfig(steps=10_000, start_steps=1_000, eval_every=1_000, seed=0),
        env=EnvConfig(None, None, "Pendulum-v1"),
    )
    trainer = Trainer(config)
    trainer.start(tmp_path / agent)
    returns = [float(row["mean_return"]) for row in trainer.run(progress=False)]
    assert len(returns) == 10
    assert returns[0] < -700, f"the first evaluation should be poor: {returns}"
    assert max(returns) > -400, f"{agent} did not learn Pendulum-v1: {returns}"
