"""Every committed run's best policy re-scored with the walking verdict of this release
(the debounce in seconds, falls refused) beside the verdict it was recorded with (the gait
reward's 3-step debounce, falls allowed): which runs' walks change, and why.

    python -m benchmarks.experiments.rescore_walking --write

Each run: 10 deterministic episodes on its own env, reset with its evaluation seeds (the
episodes `bipedbench eval RUN` plays).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np

RUNS = Path(__file__).resolve().parents[1] / "runs"
RESULT = Path(__file__).resolve().parents[1] / "results" / "walking.md"
START, END = "<!-- rescore_walking:start -->", "<!-- rescore_walking:end -->"


def committed_runs() -> list[Path]:
    return sorted(p.parent for p in RUNS.rglob("best_policy.safetensors"))


def rescore(run_dir: Path, episodes: int) -> dict:
    from bipedbench.analysis.walking import criteria_for_env, walk_verdict
    from bipedbench.training.environment import ActionScaler, ObsWindow, episode_seed, make_env
    from bipedbench.training.evaluation import EVAL_STREAM
    from bipedbench.training.runs import read_run_config, restore_agent

    config = read_run_config(run_dir)
    env = make_env(config.env)
    try:
        agent, _ = restore_agent(run_dir, env)
        new = criteria_for_env(env)
        old = dataclasses.replace(new, debounce=3, refuses_falls=False)
        scale, window = ActionScaler(env.action_space), ObsWindow(agent.window, 22)
        rows = []
        for i in range(episodes):
            obs, info = env.reset(seed=int(episode_seed(config.train.seed, EVAL_STREAM, i)))
            x0, right, done, ret = info["x_position"], [bool(info["foot_contacts"][0])], False, 0.0
            window.reset(obs)
            while not done:
                obs, r, terminated, truncated, info = env.step(scale(agent.act(window.value)))
                window.push(obs)
                ret += float(r)
                right.append(bool(info["foot_contacts"][0]))
                done = terminated or truncated
            contacts = np.array(right)
            before = walk_verdict(x0, info["x_position"], contacts, old, fell=bool(terminated))
            after = walk_verdict(x0, info["x_position"], contacts, new, fell=bool(terminated))
            rows.append((ret, before, after))
        env_id = env.spec.id if env.spec else ""
    finally:
        env.close()
    return {
        "run": str(run_dir.relative_to(RUNS)),
        "env": env_id,
        "mean_return": float(np.mean([r for r, _, _ in rows])),
        "walks_before": float(np.mean([b.walks for _, b, _ in rows])),
        "walks_now": float(np.mean([a.walks for _, _, a in rows])),
        "time_limit": float(np.mean([not a.fell for _, _, a in rows])),
        "strikes_before": float(np.mean([b.right_heel_strikes for _, b, _ in rows])),
        "strikes_now": float(np.mean([a.right_heel_strikes for _, _, a in rows])),
        "displacement": float(np.mean([a.displacement for _, _, a in rows])),
        "debounce_now": new.debounce,
    }


def section(results: list[dict], episodes: int) -> str:
    from bipedbench.training.provenance import cpu_line

    lines = [
        START,
        "## The walking verdict of this release on every committed run",
        "",
        f"Command: `python -m benchmarks.experiments.rescore_walking --write` ({episodes} "
        f"deterministic episodes per run, its evaluation seeds); {cpu_line()}. Before: the "
        "verdict the runs were recorded with (right heel strikes debounced over the gait "
        "reward's 3 control steps, an episode that fell could walk). Now: the debounce is "
        "49.5 ms on every robot (3 Walker2d steps, 12 Atlas steps) and an episode that ends "
        "before its time limit does not walk.",
        "",
        "| run | env | mean return | walks before | walks now | reach the time limit "
        "| right strikes before → now | displacement (m) |",
        "|---|---|---:|---:|---:|---:|---|---:|",
    ]
    for r in results:
        lines.append(
            f"| `{r['run']}` | {r['env'].removeprefix('bipedbench/')} | {r['mean_return']:.1f} "
            f"| {r['walks_before']:.0%} | {r['walks_now']:.0%} | {r['time_limit']:.0%} "
            f"| {r['strikes_before']:.1f} → {r['strikes_now']:.1f} | {r['displacement']:.2f} |"
        )
    changed = [r["run"] for r in results if r["walks_before"] != r["walks_now"]]
    lines += ["", f"Changed: {', '.join(f'`{c}`' for c in changed) or 'none'}.", END]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--write", action="store_true", help=f"write the section into {RESULT}")
    args = parser.parse_args()
    import bipedbench  # noqa: F401

    results = []
    for run in committed_runs():
        results.append(rescore(run, args.episodes))
        print(json.dumps(results[-1]), flush=True)
    text = section(results, args.episodes)
    print(text)
    if args.write:
        from benchmarks.lib.results_file import update_results

        update_results(text, START, END, RESULT)


if __name__ == "__main__":
    main()
