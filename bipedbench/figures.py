"""matplotlib for every figure bipedbench draws (reports, the robustness heat map, the
leaderboard's figures, the rollout strip, the benchmarks): headless, one way to save."""

from __future__ import annotations

from pathlib import Path
from typing import Any

DPI = 110


def pyplot() -> Any:
    """matplotlib's pyplot on the Agg backend (files only, no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: str | Path, tight: bool = True) -> Path:
    """Writes ``fig`` to ``path`` (PNG at :data:`DPI`) and closes it."""
    if tight:
        fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=DPI)
    pyplot().close(fig)
    return path
