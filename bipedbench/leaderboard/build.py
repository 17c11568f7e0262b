"""``bipedbench leaderboard build --submissions DIR --out site/``: the board from submissions.

Every ``*.zip`` in the directory is verified first (:func:`bipedbench.leaderboard.verify.verify`:
only verified entries are listed). One table per env id — an env id names its backend, so a
table never mixes simulators — with a row per method: seeds, the highest test return per seed
(mean ± SD, the paper's statistic, as claimed and as re-evaluated), its IQM with a 95 %
stratified-bootstrap CI and the median (rliable), the optimality gap (rliable's: mean shortfall
of the per-seed re-evaluated returns below the table's reference, normalised by it), the
fraction of seeds whose best evaluation walks, steps, wall time and date. The paper's reported
numbers appear as a labelled reference row on the paper's env (never as a verified entry), and
the probability that each method beats TD3 (rliable) is given where a TD3 entry exists.
Outputs: ``LEADERBOARD.md``, ``index.html`` (one self-contained page) and
``interval_estimates.png``.
"""

from __future__ import annotations

import html
import math
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bipedbench import paper
from bipedbench.leaderboard.verify import verify
from bipedbench.robustness import suite_of


@dataclass
class Entry:
    """A verified submission, as the board shows it."""

    file: str
    env_id: str
    env_kwargs: dict
    agent: str
    reward: str
    description: str
    steps: int
    claimed: np.ndarray  # highest test return per seed, as submitted
    verified: np.ndarray  # per seed, re-evaluated
    walks: list[float | None]
    robustness: list[float]  # scores of the seeds that claim one: re-run, or as claimed
    robustness_rerun: bool
    robustness_suites: list[str]  # per claiming seed, the suite its grid is (robustness.py)
    wall_time: float | None
    date: str

    @property
    def label(self) -> str:
        name = paper.method_of(self.agent, self.reward)
        base = paper.ALL_METHODS[name].label if name else f"{self.agent} + {self.reward}"
        return f"{base} ({self.description})" if self.description else base

    @property
    def table(self) -> str:
        kwargs = ", ".join(f"{k}={v}" for k, v in sorted(self.env_kwargs.items()))
        return f"{self.env_id}" + (f" ({kwargs})" if kwargs else "")


def load_entries(
    directory: Path, episodes: int = 10, robustness: bool = False
) -> tuple[list[Entry], list[str]]:
    """Verified entries of every submission in ``directory``, and one line per rejection;
    with ``robustness`` the claimed robustness grids are re-run too."""
    entries, rejected = [], []
    for path in sorted(Path(directory).glob("*.zip")):
        try:
            result = verify(path, episodes, robustness=robustness)
        except ValueError as exc:
            rejected.append(f"{path.name}: {exc}")
            continue
        sub = result.submission
        seeds = sub["seeds"]
        entries.append(
            Entry(
                file=path.name,
                env_id=sub["env"]["id"],
                env_kwargs=sub["env"]["kwargs"],
                agent=sub["agent"]["name"],
                reward=sub["reward"],
                description=sub["method"].get("description", ""),
                steps=sub["steps"],
                claimed=np.array([s["best_return"] for s in seeds]),
                verified=np.array([result.reevaluated[s["seed"]] for s in seeds]),
                walks=[s["walks"] for s in seeds],
                robustness=[
                    result.robustness[s["seed"]] if robustness else s["robustness"]["score"]
                    for s in seeds
                    if s.get("robustness")
                ],
                robustness_rerun=robustness,
                robustness_suites=[suite_of(s["robustness"]) for s in seeds if s.get("robustness")],
                wall_time=float(np.mean([s["wall_time"] for s in seeds if s["wall_time"]]))
                if any(s["wall_time"] for s in seeds)
                else None,
                date=time.strftime("%Y-%m-%d", time.gmtime(path.stat().st_mtime)),
            )
        )
    return entries, rejected


def _rliable(scores: dict[str, np.ndarray], reference: float):
    """IQM with 95 % CI, median and optimality gap per method (rliable; scores per seed)."""
    from rliable import library as rly
    from rliable import metrics

    normalised = {k: (v / reference).reshape(-1, 1) for k, v in scores.items()}

    def aggregates(x: np.ndarray) -> np.ndarray:
        return np.array(
            [
                metrics.aggregate_iqm(x),
                metrics.aggregate_median(x),
                metrics.aggregate_optimality_gap(x),
            ]
        )

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        point, ci = rly.get_interval_estimates(
            normalised, aggregates, reps=2000, random_state=np.random.RandomState(0)
        )
    return point, ci


def _probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) over seeds (ties count half): rliable's probability of improvement."""
    from rliable import metrics

    return float(metrics.probability_of_improvement(x.reshape(-1, 1), y.reshape(-1, 1)))


def build(directory: Path, out: Path, episodes: int = 10, robustness: bool = False) -> Path:
    """Writes LEADERBOARD.md, index.html and interval_estimates.png into ``out``; with
    ``robustness`` the claimed robustness grids are re-run (slow) and the column says so."""
    entries, rejected = load_entries(directory, episodes, robustness)
    out.mkdir(parents=True, exist_ok=True)
    tables: dict[str, list[Entry]] = {}
    for e in entries:
        tables.setdefault(e.table, []).append(e)
    md = ["# bipedbench leaderboard", "", _METHOD_NOTE, ""]
    html_parts = [f"<h1>bipedbench leaderboard</h1><p>{html.escape(_METHOD_NOTE)}</p>"]
    figure_rows: list[tuple[str, str, float, float, float]] = []
    for table, rows in sorted(tables.items()):
        rows.sort(key=lambda e: -float(np.mean(e.verified)))
        reference = max(float(np.max(e.verified)) for e in rows) or 1.0
        point, ci = _rliable({e.file: e.verified for e in rows}, reference)
        td3 = next((e for e in rows if e.agent == "td3"), None)
        header = ["method", "seeds", "highest test return (claimed)", "re-evaluated",
                  "IQM [95 % CI]", "median", "optimality gap", "P(> TD3)", "walking seeds",
                  "robustness", "steps", "wall time", "date"]  # fmt: skip
        body = []
        for e in rows:
            p, c = point[e.file] * reference, ci[e.file] * reference
            walks = [w for w in e.walks if w is not None]
            better = (
                "—"
                if td3 is None or td3 is e
                else f"{_probability_of_improvement(e.verified, td3.verified):.2f}"
            )
            wall = "—" if e.wall_time is None else f"{e.wall_time / 60:.0f} min"
            body.append([
                e.label, str(len(e.claimed)), _mean_sd(e.claimed), _mean_sd(e.verified),
                f"{p[0]:.1f} [{c[0, 0]:.1f}, {c[1, 0]:.1f}]", f"{p[1]:.1f}",
                f"{point[e.file][2]:.3f}", better,
                f"{sum(w >= 0.5 for w in walks)}/{len(walks)}" if walks else "—",
                _robustness(e), f"{e.steps:,}", wall, e.date,
            ])  # fmt: skip
            figure_rows.append((table, e.label, p[0], c[0, 0], c[1, 0]))
        ref_row = _paper_row(table, len(header))
        md += [f"## {table}", "", _md_table(header, body + ([ref_row] if ref_row else [])), ""]
        html_parts.append(f"<h2>{html.escape(table)}</h2>" + _html_table(header, body, ref_row))
    if not tables:
        md += ["No verified submission yet.", ""]
        html_parts.append("<p>No verified submission yet.</p>")
    if rejected:
        md += ["## Rejected", "", *(f"- {line}" for line in rejected), ""]
        html_parts.append("<h2>Rejected</h2><ul>" + "".join(
            f"<li>{html.escape(r)}</li>" for r in rejected) + "</ul>")  # fmt: skip
    if figure_rows:
        _interval_figure(figure_rows, out / "interval_estimates.png")
        _profile_figure(tables, out / "performance_profiles.png")
        md += ["![IQM with 95 % CIs](interval_estimates.png)", ""]
        md += ["![Performance profiles](performance_profiles.png)", ""]
        html_parts.append('<img src="interval_estimates.png" alt="IQM with 95 % CIs">')
        html_parts.append('<img src="performance_profiles.png" alt="Performance profiles">')
    (out / "LEADERBOARD.md").write_text("\n".join(md))
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>bipedbench leaderboard</title>"
        f"<style>{_CSS}</style></head><body>{''.join(html_parts)}</body></html>\n"
    )
    (out / "index.html").write_text(page)
    return out / "LEADERBOARD.md"


_METHOD_NOTE = (
    "Verified entries only: each seed's policy was re-run by the verifier. Highest test return: "
    "the best evaluation of each seed (10 deterministic episodes of Σ r^d). IQM, median and "
    "optimality gap with 95 % stratified-bootstrap CIs (rliable) over the re-evaluated seeds, "
    "normalised by the table's best seed. One table per env id: scores from different "
    "simulators are never compared. Robustness: the mean `bipedbench robustness` score "
    "(retained return over a perturbation grid on both simulators, in [0, 1]) of the seeds "
    "that report one, with the suite their grid is (scores on different suites are not "
    "comparable, and a grid of no named suite is 'custom'): 'claimed' as submitted, 're-run' "
    "when the board was built with --robustness, which re-measures every claimed grid and "
    "rejects a claim off by > 0.02."
)
_CSS = (
    "body{font-family:sans-serif;margin:2em;max-width:80em}table{border-collapse:collapse;"
    "margin:1em 0}td,th{border:1px solid #bbb;padding:.3em .6em;text-align:right}"
    "td:first-child,th:first-child{text-align:left}tr.reference{color:#666;font-style:italic}"
)


def _robustness(e: Entry) -> str:
    if not e.robustness:
        return "—"
    suites = sorted(set(e.robustness_suites))
    if len(suites) > 1:  # scores on different grids are not averaged
        return f"— (seeds on different suites: {', '.join(suites)})"
    mean = float(np.mean(e.robustness))
    how = "re-run" if e.robustness_rerun else "claimed"
    return f"{mean:.3f} ({len(e.robustness)}/{len(e.claimed)} seeds, {suites[0]}, {how})"


def _mean_sd(x: np.ndarray) -> str:
    return f"{x.mean():.1f} ± {x.std():.1f}" if len(x) > 1 else f"{x.mean():.1f}"


def _paper_row(table: str, width: int) -> list[str] | None:
    """The paper's figures as a labelled reference row, on Roboschool's Walker2d (PyBullet)."""
    # The paper's env: Roboschool's walker on PyBullet with the paper's joint ranges (no kwargs).
    if not table.startswith("bipedbench/Walker2d-pybullet-") or "(" in table:
        return None
    ref = paper.REWARD_TABLE["walker2d"]["atd3_rnn_gait"]
    row = ["paper: ATD3_RNN + r^d + r̂^g (reported, not verified)", "5",
           f"{ref[0]:.2f} ± {ref[1]:.2f}"]  # fmt: skip
    return row + ["—"] * (width - len(row))


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _html_table(header: list[str], rows: list[list[str]], reference: list[str] | None) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows
    )
    if reference:
        body += "<tr class='reference'>" + "".join(
            f"<td>{html.escape(c)}</td>" for c in reference) + "</tr>"  # fmt: skip
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _interval_figure(rows: list[tuple[str, str, float, float, float]], path: Path) -> None:
    from bipedbench.report import _pyplot, _save

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(11, 1.2 + 0.45 * len(rows)))

    def short(text: str, n: int) -> str:
        return text if len(text) <= n else text[: n - 1] + "…"

    labels = [f"{short(label, 40)} · {short(table.removeprefix('bipedbench/'), 40)}"
              for table, label, *_ in rows]  # fmt: skip
    for i, (_, _, p, lo, hi) in enumerate(rows):
        ax.plot([lo, hi], [i, i], lw=6, alpha=0.4, color="tab:blue")
        ax.plot([p], [i], "o", color="tab:blue")
    ax.set_yticks(range(len(rows)), labels, fontsize=8)
    ax.set_xlabel("IQM of the highest test return (95 % CI)")
    ax.grid(axis="x", alpha=0.3)
    if not all(math.isfinite(p) for _, _, p, _, _ in rows):
        ax.set_title("(some entries have no finite IQM)")
    _save(fig, path)


def _profile_figure(tables: dict[str, list[Entry]], path: Path) -> None:
    """Performance profiles (rliable): the fraction of a method's seeds whose re-evaluated
    return, normalised by the table's best seed, exceeds τ; one panel per table."""
    from rliable import library as rly

    from bipedbench.report import _pyplot, _save

    plt = _pyplot()
    fig, axes = plt.subplots(1, len(tables), figsize=(6 * len(tables), 3.6), squeeze=False)
    taus = np.linspace(0.0, 1.05, 106)
    for ax, (table, rows) in zip(axes[0], sorted(tables.items()), strict=True):
        best = max(float(np.max(e.verified)) for e in rows) or 1.0
        scores = {e.label: (e.verified / best).reshape(-1, 1) for e in rows}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            profiles, _ = rly.create_performance_profile(scores, taus)
        for label, profile in profiles.items():
            ax.plot(taus, profile, label=label if len(label) <= 40 else label[:39] + "…")
        ax.set_title(table.removeprefix("bipedbench/"), fontsize=9)
        ax.set_xlabel("normalised return τ")
        ax.set_ylabel("fraction of seeds > τ")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    _save(fig, path)
