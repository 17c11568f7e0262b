"""``benchmarks/RESULTS.md``: each benchmark owns one marked section and replaces only it;
the index at the top groups the sections by topic (:func:`write_index`)."""

from __future__ import annotations

import re
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "RESULTS.md"


def update_results(section: str, start: str, end: str, path: Path = RESULTS) -> Path:
    """Puts ``section`` (which begins with ``start`` and ends with ``end``) into ``path``,
    replacing the old section between the same markers, or, for a new section, inserting
    it first under the title (the file lists the newest results first)."""
    text = path.read_text() if path.exists() else "# Benchmark results\n"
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


INDEX_START, INDEX_END = "<!-- index:start -->", "<!-- index:end -->"
#: Topic → what a section title starts with or contains (first match wins).
TOPICS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("Atlas", ("Atlas",)),
    ("Leaderboard", ("Leaderboard", "The board")),
    ("The paper's claims (Walker2d)", ("The paper's table", "The authors' r^s", "Learning (paper",
                                       "Gait terms during training", "Reproducibility")),
    ("Q-value error", ("`--q-error`",)),
    ("Robustness and pushes", ("Robustness", "Push recovery", "What a push delivers")),
    ("Parity and anchors", ("Roboschool parity", "Learning anchor", "in another library",
                            "Gait terms and cross-simulator")),
    ("Batched seeds", ("Batched seeds", "5 seeds stacked")),
    ("Speed: envs, updates, training", ("Env throughput", "Training throughput", "Update speed",
                                        "Where an update", "bf16", "Rerun logging",
                                        "Trainer speed")),
)  # fmt: skip
INTRO = (
    "Tables with the commands that produced them, one section per measurement; the "
    "benchmarks themselves are catalogued in [`README.md`](README.md). Paths such as `runs/…` "
    "are the run directories the commands wrote (relative to where they ran); the committed "
    "copies of the recorded runs are under `benchmarks/runs/`. By topic:"
)


def _slug(title: str) -> str:
    return re.sub(r"[^\w\- ]", "", title.lower()).replace(" ", "-")


def write_index(path: Path = RESULTS) -> Path:
    """Rewrites the index under the title: every ``## `` section, grouped by :data:`TOPICS`."""
    text = path.read_text()
    if INDEX_START in text:
        head, rest = text.split(INDEX_START, 1)
        text = head.rstrip("\n") + rest.split(INDEX_END, 1)[1]
    titles = re.findall(r"^## (.+)$", text, flags=re.M)
    groups: dict[str, list[str]] = {}
    for title in titles:
        topic = next((t for t, keys in TOPICS if any(k in title for k in keys)), "Other")
        groups.setdefault(topic, []).append(title)
    lines = [INDEX_START, "", INTRO, ""]
    for topic in [*(t for t, _ in TOPICS), "Other"]:
        if topic in groups:
            links = "; ".join(f"[{t}](#{_slug(t)})" for t in groups[topic])
            lines.append(f"- **{topic}**: {links}")
    lines += ["", INDEX_END]
    title, _, body = text.partition("\n")
    path.write_text(title + "\n\n" + "\n".join(lines) + "\n\n" + body.lstrip("\n"))
    return path
