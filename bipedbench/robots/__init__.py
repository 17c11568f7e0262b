"""Robots: one simulator-independent description per robot (``description.py`` defines
the format), with the robot's task constants beside it. ``registry.ROBOTS`` names them."""
