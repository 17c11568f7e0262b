"""Named training-reward specs for the CLI and configs (``--reward paper``, ``rd+rs+rn``, …).

A spec is a name (:data:`NAMED_SPECS`) or terms joined by ``+``: ``rd`` (the environment's
reward, required), ``offset`` (−0.5 per step) and the gait terms ``rs, rn, rlhs, rcg, rgs``.
Any gait term brings the offset with it — the paper trains with −0.5 + r^d + r^g, and its
ablation adds the gait terms to that — so ``rd+rs`` means −0.5 + r^d + r^s. ``rd+offset`` is
r^d − 0.5 alone: the paper's "TD3 + r^d" baseline as the authors' code trains it (every run of
hzm2016/SAC-AWMP trains on the reward minus 0.5), named ``paper_rd``, and the paper's
Q-value-error runs. ``rs_whole`` is r^s as the authors' code computes it: −2.0 on *every*
step of the over-long double-support run (≈ −202 in all), not on its last step only; it
replaces ``rs`` (``paper_authors`` = ``paper`` with it). Order, case and spaces do not
matter.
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
    "paper_rd": "rd+offset",
    "paper_authors": "rd+rs_whole+rn+rlhs+rcg",
    "all": "rd+rs+rn+rlhs+rcg+rgs",
}
"""Named specs → their explicit form. ``paper`` is the ablation's best, r^d + r̂^g (what
``bipedbench run`` trains a robot on by default); ``paper_rd`` is the paper's r^d baseline
(r^d − 0.5); ``paper_authors`` is ``paper`` with the authors' r^s."""
RS_WHOLE = "rs_whole"
"""The token for the authors' r^s (every step of the double-support run)."""

ABLATION: tuple[str, ...] = (
    "rd",
    "rd+rs",
    "rd+rs+rn",
    "rd+rs+rn+rlhs",
    "rd+rs+rn+rlhs+rcg",
    "rd+rs+rn+rlhs+rcg+rgs",
)
"""The paper's ablation sequence (its Fig. of gait-reward combinations), each a valid spec."""

_TOKENS = ("rd", "offset", *TERMS, RS_WHOLE)
_HELP = ", ".join(NAMED_SPECS) + " or terms joined by '+' from " + ", ".join(_TOKENS)
REWARD_SPEC_HELP = (
    "; ".join(f"{name} = {form}" for name, form in NAMED_SPECS.items())
    + "; or terms joined by + from "
    + ", ".join(_TOKENS)
)
"""Every named spec with its explicit form, and the tokens (for ``--help`` texts)."""


@dataclass(frozen=True)
class RewardSpec:
    """A training reward: r^d + ``offset`` + the gait ``terms`` (canonical order);
    ``rs_whole_run``: r^s on every step of the double-support run (the authors' code)."""

    terms: tuple[str, ...] = ()
    offset: float = 0.0
    rs_whole_run: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "terms", check_terms(self.terms))
        if self.rs_whole_run and "rs" not in self.terms:
            raise ValueError("rs_whole_run needs the rs term")

    @property
    def is_default(self) -> bool:
        """True for plain r^d (no offset, no gait term)."""
        return not self.terms and self.offset == 0.0

    @property
    def has_gait_terms(self) -> bool:
        """Whether the spec needs foot contacts and joint angles (bipedbench envs)."""
        return bool(self.terms)

    def __str__(self) -> str:
        """The explicit form, e.g. ``rd+rs+rn``; parses back to an equal spec."""
        parts = ["rd"]
        if self.offset != 0.0 and not self.terms:
            parts.append("offset")
        terms = [RS_WHOLE if t == "rs" and self.rs_whole_run else t for t in self.terms]
        return "+".join([*parts, *terms])


def parse_reward_spec(text: str) -> RewardSpec:
    """Parses ``default``, ``paper``, ``all`` or an explicit ``rd+…`` list; bad input raises
    ``ValueError`` naming what is wrong."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError(f"empty reward spec; use one of {_HELP}")
    text = text.strip().lower()
    tokens = [token.strip() for token in NAMED_SPECS.get(text, text).split("+")]
    if "" in tokens:
        raise ValueError(f"empty term in reward spec {text!r}; use one of {_HELP}")
    unknown = [token for token in tokens if token not in _TOKENS]
    if unknown:
        raise ValueError(f"unknown reward term(s) {unknown} in {text!r}; use one of {_HELP}")
    repeated = sorted({token for token in tokens if tokens.count(token) > 1})
    if repeated:
        raise ValueError(f"repeated reward term(s) {repeated} in {text!r}")
    if "rs" in tokens and RS_WHOLE in tokens:
        raise ValueError(f"{text!r}: rs and {RS_WHOLE} are two forms of r^s; give one")
    if "rd" not in tokens:
        raise ValueError(f"reward spec {text!r} lacks rd: the training reward always has r^d")
    whole = RS_WHOLE in tokens
    tokens = ["rs" if token == RS_WHOLE else token for token in tokens]
    terms = tuple(token for token in tokens if token in TERMS)
    offset = OFFSET if terms or "offset" in tokens else 0.0
    return RewardSpec(terms=terms, offset=offset, rs_whole_run=whole)


def make_shaper(spec: RewardSpec | str, **params: Any) -> RewardShaper:
    """The shaper for ``spec``; ``params`` are :class:`GaitRewardParams` fields (checked even
    for ``default``, which gives :class:`DefaultReward`)."""
    if isinstance(spec, str):
        spec = parse_reward_spec(spec)
    if spec.rs_whole_run:
        params = {**params, "double_support_whole_run": True}
    gait_params = GaitRewardParams(**params)
    if spec.is_default:
        return DefaultReward()
    return GaitRewardShaper(terms=spec.terms, params=gait_params, offset=spec.offset)
