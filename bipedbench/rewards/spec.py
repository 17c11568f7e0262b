"""Named training-reward specs for the CLI and configs (``--reward paper``, ``rd+rs+rn``, …).

A spec is ``default``, ``paper``, ``all`` or terms joined by ``+``: ``rd`` (the environment's
reward, required), ``offset`` (−0.5 per step) and the gait terms ``rs, rn, rlhs, rcg, rgs``.
Any gait term brings the offset with it — the paper trains with −0.5 + r^d + r^g, and its
ablation adds the gait terms to that — so ``rd+rs`` means −0.5 + r^d + r^s. ``rd+offset`` is
r^d − 0.5 alone (the paper's Q-value-error runs). Order, case and spaces do not matter.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from bipedbench.rewards.gait import TERMS, GaitRewardParams, GaitRewardShaper, check_terms
from bipedbench.rewards.shaping import DefaultReward, RewardShaper

OFFSET = -0.5
"""The paper's per-step offset, part of every spec with a gait term."""

NAMED_SPECS: dict[str, str] = {
    "default": "rd",
    "paper": "rd+rs+rn+rlhs+rcg",
    "all": "rd+rs+rn+rlhs+rcg+rgs",
}
"""Named specs → their explicit form. ``paper`` is the ablation's best, r^d + r̂^g."""

ABLATION: tuple[str, ...] = (
    "rd",
    "rd+rs",
    "rd+rs+rn",
    "rd+rs+rn+rlhs",
    "rd+rs+rn+rlhs+rcg",
    "rd+rs+rn+rlhs+rcg+rgs",
)
"""The paper's ablation sequence (its Fig. of gait-reward combinations), each a valid spec."""

_HELP = ", ".join(NAMED_SPECS) + " or terms joined by '+' from rd, offset, " + ", ".join(TERMS)


@dataclass(frozen=True)
class RewardSpec:
    """A training reward: r^d + ``offset`` + the gait ``terms`` (canonical order)."""

    terms: tuple[str, ...] = ()
    offset: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "terms", check_terms(self.terms))

    @property
    def is_default(self) -> bool:
        """True for plain r^d (no offset, no gait term)."""
        return not self.terms and self.offset == 0.0

    def __str__(self) -> str:
        """The explicit form, e.g. ``rd+rs+rn``; parses back to an equal spec."""
        parts = ["rd"]
        if self.offset != 0.0 and not self.terms:
            parts.append("offset")
        return "+".join([*parts, *self.terms])


def parse_reward_spec(text: str) -> RewardSpec:
    """Parses ``default``, ``paper``, ``all`` or an explicit ``rd+…`` list; bad input raises
    ``ValueError`` naming what is wrong."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"empty reward spec; use one of {_HELP}")
    text = text.strip().lower()
    tokens = [token.strip() for token in NAMED_SPECS.get(text, text).split("+")]
    if "" in tokens:
        raise ValueError(f"empty term in reward spec {text!r}; use one of {_HELP}")
    unknown = [token for token in tokens if token not in ("rd", "offset", *TERMS)]
    if unknown:
        raise ValueError(f"unknown reward term(s) {unknown} in {text!r}; use one of {_HELP}")
    repeated = sorted({token for token in tokens if tokens.count(token) > 1})
    if repeated:
        raise ValueError(f"repeated reward term(s) {repeated} in {text!r}")
    if "rd" not in tokens:
        raise ValueError(f"reward spec {text!r} lacks rd: the training reward always has r^d")
    terms = tuple(token for token in tokens if token in TERMS)
    offset = OFFSET if terms or "offset" in tokens else 0.0
    return RewardSpec(terms=terms, offset=offset)


def make_shaper(spec: RewardSpec | str, **params: Any) -> RewardShaper:
    """The shaper for ``spec``; ``params`` are :class:`GaitRewardParams` fields (checked even
    for ``default``, which gives :class:`DefaultReward`)."""
    if isinstance(spec, str):
        spec = parse_reward_spec(spec)
    gait_params = GaitRewardParams(**params)
    if spec.is_default:
        return DefaultReward()
    return GaitRewardShaper(terms=spec.terms, params=gait_params, offset=spec.offset)
