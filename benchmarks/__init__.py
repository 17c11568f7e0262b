"""bipedbench's benchmarks: what a user runs to check a claim (index: README.md). Run them
from the repository root as modules, e.g. ``python -m benchmarks.perf.env_throughput``."""
