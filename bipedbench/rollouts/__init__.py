"""Rollouts of a policy and what is made of them: ``rollout.py`` (deterministic recorded
episodes, the built-in policies), ``rerun_log.py`` (rerun ``.rrd`` recordings),
``rollout_plot.py`` (a matplotlib strip) and ``video.py`` (GIF / MP4)."""
