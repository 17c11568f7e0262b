"""The paper's reported figures, in one place (reference rows for reports, never results).

"Teach Biped Robots to Walk via Gait Principles and RL with Adversarial Critics": highest
test reward (Σ r^d, deterministic policy), mean ± SD over 5 seeds; Walker2d is Roboschool's
(PyBullet) at 0.3 M steps, Atlas the paper's Webots model at 1 M steps. Q-value error: mean
|normalised error| over the last 50,000 steps, Walker2d, trained and tested on r^d − 0.5.
Gait similarity: mean cosine over hip, knee, ankle with the human reference.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperMethod:
    """One row of the paper's table: agent, training reward spec, label."""

    agent: str
    reward: str
    label: str


#: The four methods of the paper's reward table, keyed by a short name.
METHODS: dict[str, PaperMethod] = {
    "td3_rd": PaperMethod("td3", "paper_rd", "TD3 + r^d"),
    "td3_gait": PaperMethod("td3", "paper", "TD3 + r^d + r̂^g"),
    "atd3_gait": PaperMethod("atd3", "paper", "ATD3 + r^d + r̂^g"),
    "atd3_rnn_gait": PaperMethod("atd3_rnn", "paper", "ATD3_RNN + r^d + r̂^g"),
}

#: The paper's Q-value-error runs: the three agents trained on r^d − 0.5 (TD3's is td3_rd).
Q_ERROR_METHODS: dict[str, PaperMethod] = {
    "td3_rd": METHODS["td3_rd"],
    "atd3_rd": PaperMethod("atd3", "paper_rd", "ATD3 + r^d"),
    "atd3_rnn_rd": PaperMethod("atd3_rnn", "paper_rd", "ATD3_RNN + r^d"),
}
ALL_METHODS: dict[str, PaperMethod] = {**METHODS, **Q_ERROR_METHODS}

#: robot → method → (mean, SD) of the highest test reward over 5 seeds.
REWARD_TABLE: dict[str, dict[str, tuple[float, float]]] = {
    "walker2d": {
        "td3_rd": (1592.06, 578.32),
        "td3_gait": (1966.21, 81.62),
        "atd3_gait": (1994.40, 147.55),
        "atd3_rnn_gait": (2280.06, 71.46),
    },
    "atlas": {
        "td3_rd": (3117.75, 337.90),
        "td3_gait": (3417.88, 447.08),
        "atd3_gait": (3664.69, 184.10),
        "atd3_rnn_gait": (3851.21, 186.52),
    },
}

#: robot → method → gait similarity (mean cosine over hip, knee, ankle).
SIMILARITY: dict[str, dict[str, float]] = {
    "walker2d": {"td3_rd": 0.34, "td3_gait": 0.38, "atd3_gait": 0.45, "atd3_rnn_gait": 0.71},
    "atlas": {"td3_rd": 0.39, "td3_gait": 0.54, "atd3_gait": 0.46, "atd3_rnn_gait": 0.66},
}

#: agent → mean |normalised Q error| over the last 50,000 steps, percent (Walker2d).
Q_ERROR_PERCENT: dict[str, float] = {"td3": 19.86, "atd3": 9.99, "atd3_rnn": 3.35}

#: robot → the simulator the paper's figures come from, as a backend name where it is one
#: (Atlas: Webots, neither backend), and its display name.
SIMULATOR: dict[str, tuple[str, str]] = {
    "walker2d": ("pybullet", "PyBullet"),
    "atlas": ("webots", "Webots"),
}


def reference_note(robot: str | None, backend: str | None) -> str:
    """``""`` where a run's simulator is the paper's, else the paper's simulator in brackets
    (its figure is then a reference from elsewhere, not a comparable score)."""
    if robot not in SIMULATOR or SIMULATOR[robot][0] == backend:
        return ""
    return f" ({SIMULATOR[robot][1]})"


#: robot → the paper's training budget, environment steps.
BUDGET: dict[str, int] = {"walker2d": 300_000, "atlas": 1_000_000}


def method_of(agent: str, reward: str) -> str | None:
    """The paper method that ``agent`` trained on ``reward`` is, or ``None``."""
    for name, m in ALL_METHODS.items():
        if m.agent == agent and m.reward == reward:
            return name
    return None
