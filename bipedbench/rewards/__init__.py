"""Rewards, computed in core from the typed state: ``default.py`` (Roboschool's r^d, the env's
reward and its terms), ``gait.py`` (the paper's gait reward r̂^g, offline and streaming),
``spec.py`` (the ``--reward`` specs: which terms a training run adds) and ``shaping.py`` (the
contract between a reward shaper and the trainer)."""
