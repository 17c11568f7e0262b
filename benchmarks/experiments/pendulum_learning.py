"""Does each agent learn Pendulum-v1? A learning-quality check (it was a test; learning is a
benchmark's question: minutes of CPU, and a result that depends on the seed).

    python -m benchmarks.experiments.pendulum_learning --write

Networks smaller than the paper's, so that the three runs take minutes on two CPU cores:
TD3/ATD3 MLPs 64-64; ATD3_RNN GRU 64 (actor and critics), dense 64, action embedding 32,
window T = 2. Everything else is the paper's protocol except the budget: 1,000 random steps
(not 10,000), 10,000 steps, evaluation (10 deterministic episodes) every 1,000 steps. A
random policy scores about −1,200 to −1,500; the check is the paper's metric, the highest
evaluation, > −400, with the first evaluation still poor (< −700). Exit status 1 when an
agent fails it.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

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
RESULT = Path(__file__).resolve().parents[1] / "results" / "learning.md"
START, END = "<!-- pendulum_learning:start -->", "<!-- pendulum_learning:end -->"


def learn(agent: str, out: Path, seed: int = 0) -> list[float]:
    """The evaluation curve of a 10,000-step run of ``agent`` on Pendulum-v1."""
    from bipedbench.training import EnvConfig, RunConfig, TrainConfig, Trainer

    config = RunConfig(
        agent=agent,
        agent_config=SMALL[agent],
        train=TrainConfig(steps=10_000, start_steps=1_000, eval_every=1_000, seed=seed),
        env=EnvConfig(None, None, "Pendulum-v1"),
    )
    trainer = Trainer(config)
    trainer.start(out / agent)
    return [float(row["mean_return"]) for row in trainer.run(progress=False)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--agents", default="td3,atd3,atd3_rnn")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--write", action="store_true", help=f"write the section into {RESULT}")
    args = parser.parse_args()
    import torch

    from bipedbench.training.provenance import cpu_line

    torch.set_num_threads(1)
    rows, failed = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for agent in args.agents.split(","):
            started = time.monotonic()
            returns = learn(agent, Path(tmp), args.seed)
            ok = len(returns) == 10 and returns[0] < -700 and max(returns) > -400
            failed += [] if ok else [agent]
            took = time.monotonic() - started
            rows.append(f"| {agent} | {returns[0]:.1f} | {max(returns):.1f} | "
                        f"{'yes' if ok else 'no'} | {took:.0f} s |")  # fmt: skip
            print(rows[-1], flush=True)
    text = "\n".join([
        START, "## Each agent learns Pendulum-v1 (10,000 steps, seed " f"{args.seed})", "",
        "Command: `python -m benchmarks.experiments.pendulum_learning --write`; "
        f"{cpu_line()}, one thread. Learns: the first evaluation < −700 and the best > −400.",
        "", "| agent | first evaluation | best evaluation | learns | wall time |",
        "|---|---:|---:|:---:|---:|", *rows, END,
    ])  # fmt: skip
    print(text)
    if args.write:
        from benchmarks.lib.results_file import update_results

        update_results(text, START, END, RESULT)
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
