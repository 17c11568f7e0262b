"""The robot registry: name → the versions of that robot's task.

An env id ``bipedbench/<Robot>-<backend>-<version>`` names one :class:`RobotModel`: a
description, the task constants and the backends' simulator settings. A version never
changes once released (a change gets a new version), so ``RobotSpec.versions`` only grows.
Env kwargs (e.g. ``joint_ranges`` of Walker2d v1) are the version builder's arguments.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from bipedbench.registry import Registry
from bipedbench.robots.model import RobotModel


@dataclass(frozen=True)
class RobotSpec:
    """A robot and every released version of its task.

    Attributes:
        env_name: the name used in env ids (``Walker2d`` → ``bipedbench/Walker2d-mujoco-v1``).
        versions: version (``"v0"``, ``"v1"``…) → builder taking the version's env kwargs.
    """

    env_name: str
    versions: Mapping[str, Callable[..., RobotModel]]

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
            build = self.versions[version]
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
        return tuple(inspect.signature(self.versions[version]).parameters)


ROBOTS: Registry[RobotSpec] = Registry("robot")


def _register_builtin() -> None:
    from bipedbench.robots.atlas import atlas_v0, atlas_v1
    from bipedbench.robots.atlas_v2 import atlas_v2
    from bipedbench.robots.walker2d import walker2d_v0, walker2d_v1, walker2d_v2

    versions = {"v0": walker2d_v0, "v1": walker2d_v1, "v2": walker2d_v2}
    ROBOTS.register("walker2d", RobotSpec("Walker2d", versions))
    ROBOTS.register("atlas", RobotSpec("Atlas", {"v0": atlas_v0, "v1": atlas_v1, "v2": atlas_v2}))


_register_builtin()
