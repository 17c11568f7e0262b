"""Experiments on trained runs and their reports: ``reproduce.py`` (the paper's table and
sweeps as resumable run sets), ``run_analysis.py`` (a run's gait analysis), ``report.py``
(reward tables, curves), ``robustness.py`` (perturbation suites on both simulators),
``recording.py`` (a run's rollouts written to files) and ``paper.py`` (the paper's numbers)."""
