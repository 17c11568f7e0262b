"""A run's gait analysis and the report of a set of runs, as library calls (``bipedbench
analyze``, ``report``, ``reproduce paper`` and ``sweep`` are thin wrappers around them).

:func:`analyze_run` rolls a run's policy out deterministically, measures its gait against the
human reference (:mod:`bipedbench.analysis.gait_similarity`) and writes
``gait_similarity.json`` and ``gait_curves.png``; :func:`similarities` reuses an analysis
already on disk when it was made with the same settings (rollouts are deterministic, so it
would come out the same); :func:`report_runs` writes a report with them.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from bipedbench.training.config import ConfigError

ANALYSIS_FILE = "gait_similarity.json"


def analysis_settings(
    run_dir: Path, policy: str, episodes: int, seed: int, reference: Path | None, speed: str
) -> dict[str, Any]:
    """What an analysis depends on, as ``gait_similarity.json`` records it."""
    from bipedbench.training.runs import policy_step

    return {
        "policy": policy,
        "policy_step": policy_step(run_dir, policy),
        "episodes": episodes,
        "seed": seed,
        "reference": str(reference) if reference else "packaged",
        "speed": speed,
        # 2: the authors' measure beside the suite's (analysis.authors_similarity)
        "measures": 2,
    }


def analyze_run(
    run_dir: Path,
    episodes: int = 10,
    policy: str = "best",
    reference: Path | None = None,
    speed: str = "Free",
    seed: int = 0,
    out: Path | None = None,
) -> tuple[dict[str, Any], Any, Path]:
    """Gait similarity of ``run_dir``'s ``policy`` over ``episodes`` episodes (episode i reset
    with ``seed + i``): the JSON written to ``out`` (default ``RUN/analysis``), the
    :class:`~bipedbench.analysis.gait_similarity.GaitSimilarity` and the curves' PNG."""
    from bipedbench.analysis.authors_similarity import AUTHORS, similarity
    from bipedbench.analysis.gait_similarity import gait_similarity, load_human_gait
    from bipedbench.envs.biped_env import BipedEnv
    from bipedbench.experiments.report import plot_gait_curves
    from bipedbench.rollouts.rollout import run_rollout
    from bipedbench.training.environment import make_env
    from bipedbench.training.evaluation import load_run_policy
    from bipedbench.training.runs import trained_env

    run_dir = Path(run_dir)
    trained = trained_env(run_dir)  # the run's own env, a --env id included
    human = load_human_gait(reference, speed)
    env = make_env(trained)
    if not isinstance(env.unwrapped, BipedEnv):
        env.close()
        raise ConfigError(
            f"{run_dir} trained on --env {trained.env}, not a bipedbench robot env: no gait to cut"
        )
    try:
        act = load_run_policy(run_dir, env, policy)
        eps = run_rollout(env, act, episodes=episodes, seed=seed, policy_name=str(run_dir))
        result = gait_similarity(
            [e.joint_pos for e in eps],
            [e.foot_contacts for e in eps],
            [e.link_pos[:, 0, 0] for e in eps],
            env.unwrapped.dt,
            human,
        )
        authors = similarity([e.joint_pos for e in eps], [e.foot_contacts for e in eps],
                             env.unwrapped.robot.joint_ranges(), AUTHORS, human)  # fmt: skip
        env_id = env.spec.id if env.spec else ""
    finally:
        env.close()
    target = out or run_dir / "analysis"
    target.mkdir(parents=True, exist_ok=True)
    data = {
        "run_dir": str(run_dir),
        "env": env_id,
        **analysis_settings(run_dir, policy, episodes, seed, reference, speed),
        "mean_length": float(np.mean([e.n_steps for e in eps])),
        **result.to_dict(),
        # the paper's similarity as its authors' code computes it
        "authors": authors.to_dict(),
    }
    (target / ANALYSIS_FILE).write_text(json.dumps(data, indent=2) + "\n")
    png = plot_gait_curves(result, target / "gait_curves.png", f"{env_id} · {run_dir.name}")
    return data, result, png


def similarities(run_dirs: list[Path], episodes: int) -> dict[str, dict]:
    """The analysis of each run's best policy, keyed by run directory; one already in
    ``RUN/analysis`` of the same best policy, episodes and reference is reused."""
    out = {}
    for run_dir in map(Path, run_dirs):
        analysis = run_dir / "analysis" / ANALYSIS_FILE
        if analysis.is_file():
            done = json.loads(analysis.read_text())
            wanted = analysis_settings(run_dir, "best", episodes, 0, None, "Free")
            if all(done.get(k) == v for k, v in wanted.items()):
                out[str(run_dir)] = done
                continue
        out[str(run_dir)] = analyze_run(run_dir, episodes)[0]
    return out


def report_runs(
    run_dirs: list[Path],
    out: Path,
    similarity: bool = False,
    episodes: int = 10,
    board_episodes: int = 0,
) -> Path:
    """``report.md`` and the figures of ``run_dirs`` in ``out``; with ``similarity`` each
    run's gait analysis (:func:`similarities`), with ``board_episodes`` each best policy on
    the board's episodes (:func:`bipedbench.training.evaluation.board_return`)."""
    from bipedbench.experiments.report import write_report
    from bipedbench.training.evaluation import board_return

    sims = similarities(run_dirs, episodes) if similarity else None
    board = (
        {str(Path(r)): board_return(r, board_episodes) for r in run_dirs}
        if board_episodes
        else None
    )
    return write_report(run_dirs, out, sims, board=board)
