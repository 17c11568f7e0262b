"""Gymnasium wrappers: the paper's gait reward for any RL library.

``GaitReward(env, spec="paper")`` turns a bipedbench env's reward r^d into a training reward
spec (``bipedbench.rewards.spec``: ``paper``, ``paper_rd``, ``rd+rs+rn``, …), so Stable-
Baselines3, CleanRL or any library trains on it unchanged; ``gym.make(id, reward="paper")``
applies it for you.

**The sparse terms.** The gait reward scores a whole gait once it has ended (r^lhs, r^cg,
r^gs) and counts gaits up to 500 steps ahead (r^n); bipedbench's own trainer writes these
back into the transitions of the gait in its replay buffer. A library that has already
stored those transitions cannot be rewritten, so this wrapper **pays every correction at
the step where it becomes known**: the reward of step t is the shaper's reward for step t
plus the sum of all corrections issued at t (for earlier steps of the episode), and the
corrections issued at the episode's end are added to its last step. The episode's total
training reward is therefore the same as bipedbench's trainer's, but credit arrives later
(at the closing heel strike of a gait instead of spread over the gait). ``info`` carries
``training_reward_delayed`` (the part of this step's reward that belongs to earlier steps)
and ``gait_<term>`` (each gait term's contribution at this step). r^s's double-support rule
ends the episode (``terminated``) as in bipedbench's trainer. The env's own ``reward_<term>``
infos stay r^d, so evaluation on Σ r^d is unchanged.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from bipedbench.rewards.shaping import RewardShaper
from bipedbench.rewards.spec import make_shaper, parse_reward_spec


class GaitReward(gym.Wrapper):
    """A training reward spec on a bipedbench env, corrections paid when known (module doc).

    Args:
        env: a bipedbench env (its ``info`` must carry ``foot_contacts`` and
            ``joint_angles`` when the spec has gait terms).
        spec: a reward spec (``paper``, ``paper_rd``, ``paper_authors``, ``rd+rs+rn``, …).
    """

    def __init__(self, env: gym.Env, spec: str = "paper") -> None:
        super().__init__(env)
        self.reward_spec = parse_reward_spec(spec)
        self.shaper: RewardShaper = make_shaper(self.reward_spec)
        self._checked = not self.reward_spec.has_gait_terms

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        if not self._checked:
            missing = [k for k in ("foot_contacts", "joint_angles") if k not in info]
            if missing:
                raise ValueError(
                    f"reward {self.reward_spec} has gait terms, which need info[{missing[0]!r}] "
                    "(bipedbench's robot envs report it)"
                )
            self._checked = True
        self.shaper.reset()
        return obs, info

    def step(self, action: Any):
        obs, env_reward, terminated, truncated, info = self.env.step(action)
        shaped = self.shaper.step(float(env_reward), info)
        delayed = float(np.sum(shaped.corrections[1]))
        terminated = bool(terminated) or shaped.terminate
        if terminated or truncated:
            delayed += float(np.sum(self.shaper.end_episode()[1]))
        info = dict(info)
        info["training_reward_delayed"] = delayed
        for name, value in shaped.terms.items():
            info[f"gait_{name}"] = value
        return obs, shaped.reward + delayed, terminated, truncated, info
