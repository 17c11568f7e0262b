"""The one place where ``--reward`` text becomes a :class:`RewardShaper`."""

from __future__ import annotations

from bipedbench.rewards.shaping import RewardShaper
from bipedbench.rewards.spec import make_shaper, parse_reward_spec


def make_reward_shaper(spec: str) -> RewardShaper:
    """Resolves a reward spec (``default``, ``paper``, ``all``, ``rd+rs+rn``, …) into a
    fresh shaper; an unknown or malformed spec raises ``ValueError``."""
    return make_shaper(parse_reward_spec(spec))
