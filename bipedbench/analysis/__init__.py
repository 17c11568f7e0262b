"""Analyses of rollouts and runs: pure functions over recorded data, no CLI code."""
