"""``python -m bipedbench.cli``: the command line (run sets start their runs this way)."""

from bipedbench.cli import app

app()
