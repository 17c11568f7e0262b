"""Experiments: parity with Roboschool, learning anchors, gait terms, pushes, Atlas stability."""
