"""The ``bipedbench`` command line, one module per command group; each command parses its
arguments, calls one library function and prints.

- :mod:`~bipedbench.cli.train`: ``run`` (new, ``--config``, ``--resume``), ``agents``, ``envs``
- :mod:`~bipedbench.cli.evaluate`: ``eval``, ``analyze``, ``robustness``, ``rollout``
- :mod:`~bipedbench.cli.reports`: ``report``, ``reproduce paper``, ``sweep``
- :mod:`~bipedbench.cli.leaderboard`: ``submit``, ``leaderboard verify | build``
"""

from __future__ import annotations

from bipedbench.cli import evaluate, leaderboard, reports, train  # noqa: F401  (registers)
from bipedbench.cli.app import app

__all__ = ["app"]
