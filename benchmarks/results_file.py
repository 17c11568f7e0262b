"""``benchmarks/RESULTS.md``: each benchmark owns one marked section and replaces only it."""

from __future__ import annotations

from pathlib import Path

RESULTS = Path(__file__).with_name("RESULTS.md")


def update_results(section: str, start: str, end: str, path: Path = RESULTS) -> Path:
    """Puts ``section`` (which begins with ``start`` and ends with ``end``) into ``path``,
    replacing the old section between the same markers, or, for a new section, inserting
    it first under the title (the file lists the newest results first)."""
    text = path.read_text() if path.exists() else "# Benchmark results\n"
    if start in text:
        head, rest = text.split(start, 1)
        text = head + section + rest.split(end, 1)[1]
    else:
        title, _, body = text.partition("\n")
        text = title + "\n\n" + section + "\n" + body
    path.write_text(text)
    return path
