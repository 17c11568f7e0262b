"""The one place where ``--reward`` text becomes a :class:`RewardShaper`."""

from __future__ import annotations

import importlib.util

from bipedbench.rewards.shaping import DefaultReward, RewardShaper


def make_reward_shaper(spec: str) -> RewardShaper:
    """Resolves a reward spec such as ``default`` into a fresh shaper.

    Uses ``bipedbench.rewards.spec`` (``parse_reward_spec`` + ``make_shaper``) when the
    package has it; without it only ``default`` (the environment's reward r^d) exists.
    Raises ``ValueError`` for an unknown or malformed spec.
    """
    if importlib.util.find_spec("bipedbench.rewards.spec") is not None:
        from bipedbench.rewards.spec import make_shaper, parse_reward_spec

        return make_shaper(parse_reward_spec(spec))
    if spec.strip() == "default":
        return DefaultReward()
    raise ValueError(
        f"unknown reward {spec!r}: only 'default' is available in this install "
        "(bipedbench.rewards.spec is missing)"
    )
