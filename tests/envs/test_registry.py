"""Registries reject duplicates and name what exists when a lookup fails."""

from __future__ import annotations

import pytest

from bipedbench.backends import BACKENDS
from bipedbench.registry import Registry
from bipedbench.robots.registry import ROBOTS


def test_duplicates_are_rejected():
    reg: Registry[int] = Registry("widget")
    reg.register("a", 1)
    with pytest.raises(ValueError, match="widget 'a' is already registered"):
        reg.register("a", 2)
    assert reg.get("a") == 1


def test_unknown_name_lists_known_ones():
    reg: Registry[int] = Registry("widget")
    reg.register("b", 1)
    reg.register("a", 2)
    with pytest.raises(ValueError, match=r"unknown widget 'c'; registered: a, b"):
        reg.get("c")
    assert reg.names() == ["a", "b"] and "a" in reg and len(reg) == 2


def test_empty_name_is_rejected():
    with pytest.raises(ValueError, match="non-empty"):
        Registry("widget").register("", 1)


def test_builtin_names():
    assert {"mujoco", "pybullet"} <= set(BACKENDS.names())
    assert "walker2d" in ROBOTS
