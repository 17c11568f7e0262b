"""Figures and tables drawn from runs and analyses (matplotlib, PNG next to the data)."""

from __future__ import annotations

import csv
import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bipedbench.analysis.gait_similarity import JOINTS, POINTS, GaitSimilarity, resample
from bipedbench.experiments import paper
from bipedbench.figures import pyplot as _pyplot
from bipedbench.figures import save as _save


def plot_gait_curves(result: GaitSimilarity, path: str | Path, title: str = "") -> Path:
    """The robot's mean right-leg joint curves (± SD over gaits) against the human mean ± SD
    band, one panel per joint, both offset-removed (the curves the similarity compares)."""
    plt = _pyplot()

    phase = np.linspace(0.0, 100.0, POINTS)
    human = resample(result.human.mean, POINTS)
    human -= human[0]
    sd = resample(result.human.sd, POINTS)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharex=True)
    for k, (ax, name) in enumerate(zip(axes, JOINTS, strict=True)):
        ax.fill_between(
            phase,
            human[:, k] - sd[:, k],
            human[:, k] + sd[:, k],
            alpha=0.25,
            color="tab:gray",
            label=f"human ({result.human.speed}) ± SD",
        )
        ax.plot(phase, human[:, k], color="tab:gray")
        if result.robot_curve is not None:
            robot = result.robot_curve[:, k]
            ax.plot(phase, robot, color="tab:blue", label="robot (right leg) ± SD")
            if result.robot_sd is not None:
                spread = result.robot_sd[:, k]
                ax.fill_between(phase, robot - spread, robot + spread, alpha=0.2, color="tab:blue")
        j = result.joints[name]
        ax.set_title(f"{name}: cos {j.cosine:.2f}, DTW {j.dtw_deg:.1f}°")
        ax.set_xlabel("gait cycle (%)")
        ax.set_ylabel("angle − initial (deg)")
    axes[0].legend(fontsize=8, loc="best")
    fig.suptitle(title or f"gait similarity {result.score:.2f}")
    return _save(fig, path)


# --- runs: learning curves and the reward table ------------------------------------------


@dataclass
class RunRecord:
    """What a report needs of one run directory (``config.json``, ``evaluations.csv``,
    ``summary.json``)."""

    path: Path
    agent: str
    reward: str
    env_id: str
    backend: str
    """The simulator the run trained on (``?`` for a bare ``--env`` id)."""
    robot: str | None
    seed: int
    steps_planned: int
    steps: np.ndarray
    returns: np.ndarray
    walks: np.ndarray
    finished: bool
    falls_refused: bool = True
    """Whether ``walks`` was recorded with a verdict that refuses falls (its csv has
    ``time_limit``); older runs' were not, and ``rescore_walking`` re-scores them."""

    @property
    def best(self) -> int:
        """Index of the best evaluation (the paper's statistic is its return)."""
        return int(np.argmax(self.returns))

    @property
    def walks_at_best(self) -> float:
        return float(self.walks[self.best]) if len(self.walks) else math.nan


def read_run(path: str | Path) -> RunRecord:
    """A run directory's record; a directory without evaluations raises ``ValueError``."""
    path = Path(path)
    try:
        saved = json.loads((path / "config.json").read_text())
        with (path / "evaluations.csv").open(newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a readable run directory ({exc})") from None
    if not rows:
        raise ValueError(f"{path}: no evaluation yet")
    run = saved["run"]
    summary = path / "summary.json"
    planned = int(run["train"]["steps"])
    done = summary.is_file() and json.loads(summary.read_text()).get("steps", 0) >= planned
    walks = [float(r["walks"]) if r.get("walks") not in (None, "") else math.nan for r in rows]
    kwargs = run["env"].get("env_kwargs") or {}
    env_id = saved.get("gym_id", "?")
    if kwargs:
        env_id += " (" + ", ".join(f"{k}={v}" for k, v in sorted(kwargs.items())) + ")"
    return RunRecord(
        path=path,
        agent=run["agent"],
        reward=run.get("reward") or "default",
        env_id=env_id,
        backend=run["env"].get("backend") or "?",
        robot=None if run["env"].get("env") else run["env"].get("robot"),
        seed=int(run["train"]["seed"]),
        steps_planned=planned,
        steps=np.array([float(r["step"]) for r in rows]),
        returns=np.array([float(r["mean_return"]) for r in rows]),
        walks=np.array(walks),
        finished=done,
        falls_refused="time_limit" in rows[0],
    )


def group_runs(runs: list[RunRecord]) -> dict[tuple[str, str, str], list[RunRecord]]:
    """Runs grouped by (env id, agent, reward): one method on one env, its seeds."""
    groups: dict[tuple[str, str, str], list[RunRecord]] = {}
    for run in runs:
        groups.setdefault((run.env_id, run.agent, run.reward), []).append(run)
    return {k: sorted(v, key=lambda r: r.seed) for k, v in sorted(groups.items())}


def ema(values: np.ndarray, weight: float = 0.8) -> np.ndarray:
    """Exponential moving average, s_t = weight · s_{t−1} + (1 − weight) · x_t, s_0 = x_0
    (TensorBoard's smoothing; the paper plots its curves with weight 0.8)."""
    out = np.empty(len(values))
    for i, x in enumerate(values):
        out[i] = x if i == 0 else weight * out[i - 1] + (1 - weight) * x
    return out


def method_label(agent: str, reward: str) -> str:
    name = paper.method_of(agent, reward)
    return paper.ALL_METHODS[name].label if name else f"{agent} + {reward}"


def plot_learning_curves(
    groups: dict[tuple[str, str, str], list[RunRecord]], path: str | Path
) -> Path:
    """EMA-0.8 test reward of each run, mean ± SD over a method's seeds, one panel per env."""
    plt = _pyplot()

    envs = sorted({env for env, _, _ in groups})
    fig, axes = plt.subplots(1, len(envs), figsize=(7 * len(envs), 4.2), squeeze=False)
    for ax, env in zip(axes[0], envs, strict=True):
        for (env_id, agent, reward), runs in groups.items():
            if env_id != env:
                continue
            n = min(len(r.steps) for r in runs)  # runs cut at the shortest one
            steps = runs[0].steps[:n]
            curves = np.array([ema(r.returns[:n]) for r in runs])
            mean, sd = curves.mean(axis=0), curves.std(axis=0)
            line = ax.plot(steps, mean, label=f"{method_label(agent, reward)} ({len(runs)})")
            ax.fill_between(steps, mean - sd, mean + sd, alpha=0.2, color=line[0].get_color())
        ax.set_title(env)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("test reward Σ r^d (EMA 0.8)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return _save(fig, path)


@dataclass
class MethodRow:
    """One method on one env: the paper's statistic and robust ones over its seeds."""

    env_id: str
    backend: str
    agent: str
    reward: str
    seeds: list[int]
    best: np.ndarray  # highest test reward of each seed
    iqm: float
    iqm_ci: tuple[float, float]
    walking_seeds: int | None  # None: the runs predate the walks verdict
    steps: int
    finished: int
    falls_refused: bool = True  # False: some seed's verdict was recorded before falls were refused

    @property
    def label(self) -> str:
        return method_label(self.agent, self.reward)

    @property
    def walking_marked(self) -> bool:
        """Whether the walking count needs the † of :data:`FALLS_NOT_REFUSED`."""
        return self.walking_seeds is not None and not self.falls_refused


def iqm_with_ci(values: np.ndarray, reps: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """Interquartile mean of ``values`` (one per seed) and its 95 % stratified-bootstrap CI
    (rliable)."""
    from rliable import library as rly
    from rliable import metrics

    scores = {"m": np.asarray(values, float).reshape(-1, 1)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # arch's RandomState deprecation
        point, ci = rly.get_interval_estimates(
            scores,
            lambda x: np.array([metrics.aggregate_iqm(x)]),
            reps=reps,
            random_state=np.random.RandomState(seed),
        )
    return float(point["m"][0]), float(ci["m"][0, 0]), float(ci["m"][1, 0])


def method_rows(groups: dict[tuple[str, str, str], list[RunRecord]]) -> list[MethodRow]:
    """The reward table: a seed walks when most episodes of its best evaluation walk."""
    rows = []
    for (env_id, agent, reward), runs in groups.items():
        best = np.array([r.returns[r.best] for r in runs])
        iqm, lo, hi = iqm_with_ci(best)
        rows.append(
            MethodRow(
                env_id=env_id,
                backend=runs[0].backend,
                agent=agent,
                reward=reward,
                seeds=[r.seed for r in runs],
                best=best,
                iqm=iqm,
                iqm_ci=(lo, hi),
                walking_seeds=(
                    None
                    if any(math.isnan(r.walks_at_best) for r in runs)
                    else sum(r.walks_at_best >= 0.5 for r in runs)
                ),
                steps=int(min(r.steps[-1] for r in runs)),
                finished=sum(r.finished for r in runs),
                falls_refused=all(r.falls_refused for r in runs),
            )
        )
    return rows


def reward_table_md(rows: list[MethodRow], robot: str | None = None) -> str:
    """Markdown: measured beside the paper's numbers (when ``robot`` is one of the paper's)."""
    reference = paper.REWARD_TABLE.get(robot or "", {})
    lines = [
        "| env | method | seeds (finished) | steps | highest test reward, mean ± SD "
        "| IQM [95 % CI] | median | walking seeds | paper (5 seeds) |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        name = paper.method_of(r.agent, r.reward)
        ref = reference.get(name or "")
        note = paper.reference_note(robot, r.backend)
        ref_text = f"{ref[0]:.2f} ± {ref[1]:.2f}{note}" if ref else "—"
        budget = paper.BUDGET.get(robot or "")
        if ref and budget and r.steps != budget:  # another protocol: say the paper's budget
            ref_text += f" at {budget / 1e6:g}M steps" if budget >= 1e6 else f" at {budget:,} steps"
        spread = f" ± {float(r.best.std()):.1f}" if len(r.best) > 1 else " (one seed)"
        walking = "—" if r.walking_seeds is None else f"{r.walking_seeds}/{len(r.seeds)}"
        if r.walking_marked:
            walking += " †"
        lines.append(
            f"| {r.env_id} | {r.label} | {len(r.seeds)} ({r.finished}) | {r.steps:,} "
            f"| {r.best.mean():.1f}{spread} "
            f"| {r.iqm:.1f} [{r.iqm_ci[0]:.1f}, {r.iqm_ci[1]:.1f}] "
            f"| {np.median(r.best):.1f} | {walking} | {ref_text} |"
        )
    if any(r.walking_marked for r in rows):
        lines += ["", FALLS_NOT_REFUSED]
    return "\n".join(lines)


FALLS_NOT_REFUSED = (
    "† recorded in training with an earlier release's verdict, which let an episode that "
    "ends in a fall walk; `python -m benchmarks.experiments.rescore_walking` re-scores "
    "committed runs with this release's, and `bipedbench eval RUN` re-scores any run."
)


def board_table_md(groups: dict[tuple[str, str, str], list[RunRecord]],
                   board: dict[str, dict]) -> str:  # fmt: skip
    """Markdown: the board return (each seed's best policy on the board's fixed episodes,
    ``bipedbench.training.evaluation.board_return``) per method, beside the paper's statistic."""
    lines = [
        "| env | method | seeds | board return, mean ± SD | IQM [95 % CI] | walking episodes "
        "| highest test reward (paper's statistic) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for (env_id, agent, reward), runs in groups.items():
        measured = [board[str(r.path)] for r in runs if str(r.path) in board]
        if not measured:
            continue
        values = np.array([m["mean_return"] for m in measured])
        iqm, lo, hi = iqm_with_ci(values)
        walks = [
            m["walks"] for m in measured if m["walks"] is not None and m["walks"] == m["walks"]
        ]
        best = np.array([r.returns[r.best] for r in runs if str(r.path) in board])
        spread = f" ± {values.std():.1f}" if len(values) > 1 else " (one seed)"
        lines.append(
            f"| {env_id} | {method_label(agent, reward)} | {len(values)} | {values.mean():.1f}"
            f"{spread} | {iqm:.1f} [{lo:.1f}, {hi:.1f}] | "
            f"{f'{np.mean(walks):.0%}' if walks else '—'} | {best.mean():.1f} |"
        )
    episodes = {m["episodes"] for m in board.values()}
    note = (
        f"Board return: each seed's best policy on the board's {'/'.join(map(str, episodes))} "
        "deterministic episodes (reset seeds 1,000,000 + i, the same for every run, as the "
        "leaderboard measures it); IQM with a 95 % stratified-bootstrap CI over seeds. Unlike "
        "the highest test reward (the best of many 10-episode evaluations, biased upward), it "
        "does not move with the last bit of an action."
    )
    return note + "\n\n" + "\n".join(lines)


def write_report(
    run_dirs: list[str | Path],
    out: str | Path,
    similarity: dict[str, dict] | None = None,
    title: str = "bipedbench report",
    board: dict[str, dict] | None = None,
) -> Path:
    """``report.md`` and ``learning_curves.png`` in ``out`` for ``run_dirs``; with
    ``similarity`` (run dir → ``bipedbench analyze`` JSON) also the similarity table, with
    ``board`` (run dir → ``board_return`` JSON) the board-return table."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = [read_run(p) for p in run_dirs]
    groups = group_runs(runs)
    rows = method_rows(groups)
    plot_learning_curves(groups, out / "learning_curves.png")
    robots = {r.robot for r in runs}
    robot = robots.pop() if len(robots) == 1 else None
    parts = [
        f"# {title}",
        "",
        "Highest test reward: the best evaluation of each seed (10 deterministic episodes of "
        "Σ r^d), the paper's statistic; IQM with a 95 % stratified-bootstrap CI over the seeds "
        "(rliable); a seed walks when most episodes of its best evaluation walk (its robot's "
        "thresholds, `bipedbench.analysis.walking`: Walker2d ≥ 5 m and ≥ 10 right heel "
        "strikes, Atlas ≥ 4.31 m and ≥ 3). Scores from different "
        "backends are not comparable.",
        "",
        reward_table_md(rows, robot),
        "",
        "![learning curves](learning_curves.png)",
        "",
        "Learning curves: EMA 0.8 of the test reward, mean ± SD over seeds.",
    ]
    if board:
        parts += ["", "## Board return (a robust statistic)", "", board_table_md(groups, board)]
    q_runs = [r for r in runs if (r.path / "q_error.csv").is_file()]
    if q_runs:
        plot_q_values(q_runs, out / "q_values.png")
        parts += ["", "## Q-value error", "", _q_error_md(q_runs), "", "![Q values](q_values.png)"]
    if similarity:
        parts += ["", "## Gait similarity to humans", "", _similarity_md(runs, similarity, robot)]
    robust = [r for r in runs if (r.path / "robustness" / "robustness.json").is_file()]
    if robust:
        parts += ["", "## Robustness", "", robustness_md(robust)]
    parts += ["", "## Runs", ""]
    parts += [
        f"- `{r.path}`: {r.agent}, `--reward {r.reward}`, seed {r.seed}, "
        f"{int(r.steps[-1]):,} / {r.steps_planned:,} steps{'' if r.finished else ' (unfinished)'}"
        for r in runs
    ]
    path = out / "report.md"
    path.write_text("\n".join(parts) + "\n")
    return path


def _similarity_md(runs: list[RunRecord], similarity: dict[str, dict], robot: str | None) -> str:
    reference = paper.SIMILARITY.get(robot or "", {})
    # Runs on several simulators: a column says which (seeds alone would repeat).
    mixed = len({r.backend for r in runs}) > 1
    lines = [
        f"| method | seed |{' trained on |' if mixed else ''} similarity (mean cosine) "
        "| similarity, the authors' measure | hip / knee / ankle cosine "
        "| DTW hip / knee / ankle (deg) | cadence (steps/min) | speed (m/s) | paper |",
        f"|---|---:|{'---|' if mixed else ''}---:|---:|---|---|---:|---:|---:|",
    ]
    for run in runs:
        data = similarity.get(str(run.path))
        if not data:
            continue
        j = data["joints"]
        name = paper.method_of(run.agent, run.reward)
        ref = reference.get(name or "")
        cosines = " / ".join(f"{j[k]['cosine']:.2f}" for k in JOINTS)
        dtw = " / ".join(f"{j[k]['dtw_deg']:.1f}" for k in JOINTS)
        ref_text = "—" if ref is None else f"{ref:.2f}"
        authors = data.get("authors", {}).get("score")
        authors_text = "—" if authors is None else f"{authors:.3f}"
        lines.append(
            f"| {method_label(run.agent, run.reward)} | {run.seed} "
            f"|{f' {run.backend} |' if mixed else ''} {data['score']:.3f} | {authors_text} "
            f"| {cosines} | {dtw} | {data['cadence_steps_per_min']:.1f} "
            f"| {data['speed_m_per_s']:.2f} | {ref_text} |"
        )
    return "\n".join(lines)


def _q_rows(run: RunRecord) -> list[dict[str, str]]:
    with (run.path / "q_error.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def plot_q_values(runs: list[RunRecord], path: str | Path) -> Path:
    """Estimated Q (buffer pairs, line) and true Q (restored states, dots) of each run."""
    plt = _pyplot()

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for run in runs:
        rows = _q_rows(run)
        label = f"{method_label(run.agent, run.reward)} s{run.seed}"
        line = ax.plot(
            [int(r["step"]) for r in rows],
            [float(r["estimated_q"]) for r in rows],
            label=f"{label}: estimated",
        )
        true = [r for r in rows if r.get("true_q")]
        ax.plot(
            [int(r["step"]) for r in true],
            [float(r["true_q"]) for r in true],
            "o",
            color=line[0].get_color(),
            label=f"{label}: true",
        )
    ax.set_xlabel("environment steps")
    ax.set_ylabel("Q (training reward)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def _q_error_md(runs: list[RunRecord]) -> str:
    from bipedbench.analysis.q_error import WINDOW_STEPS, last_window_mean_abs

    lines = [
        "| method | seed | measurements | states per true Q "
        "| mean \\|normalised error\\|, last 50k steps | paper (1000 states) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for run in runs:
        rows = [r for r in _q_rows(run) if r.get("normalised_error")]
        err = last_window_mean_abs(
            np.array([int(r["step"]) for r in rows]),
            np.array([float(r["normalised_error"]) for r in rows]),
            int(run.steps[-1]),
            WINDOW_STEPS,
        )
        paper_run = run.reward == "paper_rd" and run.robot == "walker2d"
        ref = paper.Q_ERROR_PERCENT.get(run.agent) if paper_run else None
        note = paper.reference_note(run.robot, run.backend)
        states = "/".join(dict.fromkeys(r["states"] for r in rows)) or "—"
        lines.append(
            f"| {method_label(run.agent, run.reward)} | {run.seed} | {len(rows)} | {states} "
            f"| {100 * err:.2f} % | {'—' if ref is None else f'{ref:.2f} %{note}'} |"
        )
    return "\n".join(lines)


def robustness_md(runs: list[RunRecord]) -> str:
    """One row per run that has a ``bipedbench robustness`` result (``RUN/robustness``): the
    simulator it trained on, its suite and score, its unperturbed return on each simulator,
    and per perturbation the mean retained return over the levels (vs the same simulator's
    unperturbed return)."""
    from bipedbench.experiments.robustness import suite_of

    results = []
    for run in runs:
        meta = json.loads((run.path / "robustness" / "robustness.json").read_text())
        with (run.path / "robustness" / "robustness.csv").open(newline="") as f:
            results.append((run, meta, list(csv.DictReader(f))))
    cells = [c for _, _, cs in results for c in cs]
    backends = list(dict.fromkeys(c["backend"] for c in cells))
    names = [n for n in dict.fromkeys(c["perturbation"] for c in cells) if n != "none"]

    def mean_of(rows: list[dict[str, str]], backend: str, name: str, key: str) -> str:
        values = [
            float(c[key]) for c in rows if c["backend"] == backend and c["perturbation"] == name
        ]
        return f"{np.mean(values):.{0 if key == 'mean_return' else 2}f}" if values else "—"

    lines = [
        "| method | seed | trained on | suite | score | unperturbed return | "
        + " | ".join(names)
        + " |",
        "|---|---:|---|---|---:|---|" + "---|" * len(names),
    ]
    for run, meta, rows in results:
        per = [" / ".join(mean_of(rows, b, n, "retained") for b in backends) for n in names]
        base = " / ".join(mean_of(rows, b, "none", "mean_return") for b in backends)
        lines.append(
            f"| {method_label(run.agent, run.reward)} | {run.seed} | {run.backend} "
            f"| {suite_of(meta)} "
            f"| {meta['score']:.3f} | {base} | " + " | ".join(per) + " |"
        )
    return "\n".join(lines) + (
        f"\n\nEach cell: {' / '.join(backends)}. Per perturbation, the mean retained return "
        "over its levels, against the same simulator's unperturbed return; the score is "
        "`bipedbench robustness`'s (bipedbench/experiments/robustness.py): retained return "
        "against the "
        "unperturbed return on the simulator the run trained on, so the other simulator's "
        "loss counts. Scores on different suites are not comparable."
    )
