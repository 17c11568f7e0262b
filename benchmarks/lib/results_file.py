"""The measurement record: one file per topic under ``benchmarks/results/`` (each benchmark
owns one marked section of its topic's file and replaces only it), and
``benchmarks/RESULTS.md``, the page a reader takes in, which links to them.

:func:`update_results` routes a section to its topic's file by its title (:data:`TOPICS`)
and rewrites that file's index.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "RESULTS.md"
RECORD = ROOT / "results"
INDEX_START, INDEX_END = "<!-- index:start -->", "<!-- index:end -->"
#: Topic → (its file in ``results/``, what a section title starts with or contains; the
#: first match wins).
TOPICS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("Atlas", "atlas.md", ("Atlas",)),
    ("The walking verdict", "walking.md", ("walking verdict",)),
    ("Gait similarity", "similarity.md", ("Gait similarity",)),
    ("Leaderboard", "leaderboard.md", ("Leaderboard", "The board")),
    ("The paper's claims (Walker2d)", "paper-walker2d.md",
     ("The paper's table", "The authors' r^s", "Learning (paper", "Gait terms during training",
      "Reproducibility")),
    ("Learning checks", "learning.md", ("learns Pendulum",)),
    ("Q-value error", "q-error.md", ("`--q-error`",)),
    ("Robustness and pushes", "robustness.md",
     ("Robustness", "Push recovery", "What a push delivers")),
    ("Parity and anchors", "parity-and-anchors.md",
     ("Roboschool parity", "Learning anchor", "in another library",
      "Gait terms and cross-simulator")),
    ("Batched seeds", "batched-seeds.md", ("Batched seeds", "5 seeds stacked")),
    ("Speed: envs, updates, training", "speed.md",
     ("Env throughput", "Training throughput", "Update speed", "Where an update", "bf16",
      "Rerun logging", "Trainer speed")),
)  # fmt: skip
OTHER = ("Other", "other.md")
INTRO = (
    "The full record of this topic: one section per measurement, each with the command that "
    "produced it, written by the benchmark itself (catalogue: [`../README.md`](../README.md); "
    "the summary: [`../RESULTS.md`](../RESULTS.md)). Paths such as `runs/…` are the run "
    "directories the commands wrote (relative to where they ran); the committed copies of the "
    "recorded runs are under `benchmarks/runs/`. Newest first:"
)


def topic_of(title: str) -> tuple[str, str]:
    """(topic, file name) of a section titled ``title``."""
    return next(((t, f) for t, f, keys in TOPICS if any(k in title for k in keys)), OTHER)


def update_results(section: str, start: str, end: str, path: Path | None = None) -> Path:
    """Puts ``section`` (which begins with ``start`` and ends with ``end``) into its topic's
    file (or ``path``), replacing the old section between the same markers, or, for a new
    section, inserting it first under the index (newest first). Returns the file."""
    if path is None:
        title = re.search(r"^## (.+)$", section, flags=re.M)
        topic, name = topic_of(title.group(1) if title else "")
        path = RECORD / name
    else:
        topic = topic_of(path.stem)[0]
    path.parent.mkdir(parents=True, exist_ok=True)
    text = path.read_text() if path.exists() else f"# {topic}\n"
    if start in text:
        head, rest = text.split(start, 1)
        text = head + section + rest.split(end, 1)[1]
    else:
        head, marker, body = text.partition(INDEX_END)
        if not marker:
            head, marker, body = text.partition("\n")
        text = head + marker + "\n\n" + section + "\n" + body.lstrip("\n")
    path.write_text(text)
    return write_index(path)


def _slug(title: str) -> str:
    return re.sub(r"[^\w\- ]", "", title.lower()).replace(" ", "-")


def write_index(path: Path) -> Path:
    """Rewrites the index under a topic file's title: a link to each ``## `` section."""
    text = path.read_text()
    if INDEX_START in text:
        head, rest = text.split(INDEX_START, 1)
        text = head.rstrip("\n") + rest.split(INDEX_END, 1)[1]
    titles = re.findall(r"^## (.+)$", text, flags=re.M)
    lines = [INDEX_START, "", INTRO, "", *(f"- [{t}](#{_slug(t)})" for t in titles), "", INDEX_END]
    title, _, body = text.partition("\n")
    path.write_text(title + "\n\n" + "\n".join(lines) + "\n\n" + body.lstrip("\n"))
    return path
