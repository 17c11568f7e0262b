"""The robot registry: name → the versions of that robot's task.

An env id ``bipedbench/<Robot>-<backend>-<version>`` names one :class:`RobotModel`: a
description, the task constants and the backends' simulator settings. A version never
changes once released (a change gets a new version), so ``RobotSpec.versions`` only grows.
Env kwargs (e.g. ``joint_ranges`` of Walker2d v1) are the version builder's arguments.

A version's builder may be named as ``"module:function"``: it is imported when the version is
first built, so listing the robots and their versions (the env ids) imports no robot module.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from bipedbench.registry import Registry

if TYPE_CHECKING:
    from bipedbench.robots.model import RobotModel

Builder = Callable[..., "RobotModel"]


@dataclass(frozen=True)
class RobotSpec:
    """A robot and every released version of its task.

    Attributes:
        env_name: the name used in env ids (``Walker2d`` → ``bipedbench/Walker2d-mujoco-v1``).
        versions: version (``"v0"``, ``"v1"``…) → builder taking the version's env kwargs, or
            its ``"module:function"`` name (imported on first use).
        max_episode_steps: every version's episode length (its task's ``max_episode_steps``;
            a test checks they agree), so that registering the ids builds no model.
    """

    env_name: str
    versions: Mapping[str, Builder | str]
    max_episode_steps: int = 1000

    def builder(self, version: str) -> Builder:
        """The builder of ``version`` (imported if it was given by name)."""
        build = self.versions[version]
        if isinstance(build, str):
            module, name = build.split(":")
            build = getattr(importlib.import_module(module), name)
        return build

    @property
    def latest(self) -> str:
        """The newest version, which new runs use unless told otherwise."""
        return max(self.versions, key=lambda v: int(v.lstrip("v")))

    def model(self, version: str | None = None, **kwargs: Any) -> RobotModel:
        """Version ``version`` (default: the latest) built with env kwargs ``kwargs``.

        Unknown versions and kwargs raise ``ValueError`` naming what exists.
        """
        version = version or self.latest
        try:
            build = self.builder(version)
        except KeyError:
            known = ", ".join(sorted(self.versions))
            raise ValueError(
                f"{self.env_name} has no version {version!r}; known: {known}"
            ) from None
        accepted = self.kwargs(version)
        unknown = sorted(set(kwargs) - set(accepted))
        if unknown:
            raise ValueError(
                f"{self.env_name}-{version} takes no env kwarg(s) {unknown}; "
                f"accepted: {', '.join(accepted) or 'none'}"
            )
        return build(**kwargs)

    def kwargs(self, version: str) -> tuple[str, ...]:
        """Names of the env kwargs that ``version`` accepts."""
        return tuple(inspect.signature(self.builder(version)).parameters)


ROBOTS: Registry[RobotSpec] = Registry("robot")


def _register_builtin() -> None:
    walker = "bipedbench.robots.walker2d:walker2d_"
    atlas = "bipedbench.robots.atlas:atlas_"
    versions = {v: walker + v for v in ("v0", "v1", "v2")}
    ROBOTS.register("walker2d", RobotSpec("Walker2d", versions))
    atlas_versions = {
        "v0": atlas + "v0",
        "v1": atlas + "v1",
        "v2": "bipedbench.robots.atlas_v2:atlas_v2",
    }
    ROBOTS.register("atlas", RobotSpec("Atlas", atlas_versions))


_register_builtin()
