"""Agent registry: built-ins, third-party agents via the `bipedbench.agents` entry points."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from bipedbench import agents
from bipedbench.agents import AgentRegistryError, agent_registry, get_agent, make_agent
from bipedbench.cli import app

TINY_AGENT = '''
"""A tiny third-party agent: a fixed linear policy, updates do nothing."""
from dataclasses import dataclass

import numpy as np
import torch


@dataclass
class TinyConfig:
    gain: float = 0.5
    """Policy gain."""


class TinyAgent:
    """Tiny test agent."""

    config_class = TinyConfig

    def __init__(self, obs_dim, act_dim, config, device):
        self.config, self.window, self.act_dim = config, 1, act_dim
        self.calls = torch.zeros(())

    def act(self, obs_window):
        return np.clip(np.full(self.act_dim, self.config.gain * float(obs_window[-1][0])), -1, 1)

    def update(self, batch):
        self.calls += 1
        return {"critic_loss": batch.reward.mean()}

    def state_dict(self):
        return {"calls": self.calls}

    def load_state_dict(self, state):
        self.calls = state["calls"]
'''


def install_plugin(
    root: Path, dist: str, entry_points: dict[str, str], source: str = TINY_AGENT
) -> None:
    """A minimal installed distribution (module + dist-info) under ``root``."""
    (root / f"{dist}_mod.py").write_text(source)
    info = root / f"{dist}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    lines = "\n".join(f"{name} = {target}" for name, target in entry_points.items())
    (info / "entry_points.txt").write_text(f"[bipedbench.agents]\n{lines}\n")


@pytest.fixture
def plugin_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    monkeypatch.syspath_prepend(str(tmp_path))
    agents.reset_agent_registry()
    yield tmp_path
    agents.reset_agent_registry()
    for name in [m for m in sys.modules if m.endswith("_mod") and m.startswith("tiny")]:
        del sys.modules[name]


def test_builtin_agents_are_registered() -> None:
    assert {"td3", "atd3", "atd3_rnn"} <= set(agent_registry().names())
    assert get_agent("atd3_rnn").config_class().window == 2


def test_unknown_agent_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match=r"unknown agent 'sac'; registered: .*atd3.*td3"):
        get_agent("sac")


def test_entry_point_agent_is_loaded_and_listed(plugin_path: Path) -> None:
    install_plugin(plugin_path, "tinyplugin", {"tiny": "tinyplugin_mod:TinyAgent"})
    cls = get_agent("tiny")
    agent = make_agent("tiny", 3, 1, cls.config_class(gain=1.0), "cpu")
    assert agent.act([[0.25, 0.0, 0.0]]).tolist() == [0.25]
    result = CliRunner().invoke(app, ["agents"])
    assert result.exit_code == 0, result.output
    assert "tiny" in result.output and "tinyplugin_mod" in result.output
    result = CliRunner().invoke(app, ["agents", "tiny"])
    assert result.exit_code == 0 and "--gain" in result.output and "Policy gain" in result.output
    result = CliRunner().invoke(app, ["run", "--help"], terminal_width=200)
    assert result.exit_code == 0 and "tiny: --gain" in result.output, result.output


def test_a_broken_plugin_does_not_break_run_help(plugin_path: Path) -> None:
    install_plugin(plugin_path, "tinybroken", {"tinyb": "tinybroken_mod:Missing"})
    result = CliRunner().invoke(app, ["run", "--help"], terminal_width=200)
    assert result.exit_code == 0, result.output
    text = " ".join(result.output.split())
    assert "plugin agents not listed: cannot load entry point tinyb" in text
    assert "td3: --actor-lr" in text


def test_entry_point_agent_trains_through_the_cli(plugin_path: Path, tmp_path: Path) -> None:
    install_plugin(plugin_path, "tinyplugin", {"tiny": "tinyplugin_mod:TinyAgent"})
    out = tmp_path / "run"
    args = ["run", "--env", "Pendulum-v1", "--agent", "tiny", "--gain", "0.1", "--steps", "600"]
    args += ["--start-steps", "200", "--eval-every", "300", "--eval-episodes", "1", "--out"]
    result = CliRunner().invoke(app, [*args, str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert (out / "best_policy.pt").exists()
    assert '"gain": 0.1' in (out / "config.json").read_text()


def test_duplicate_entry_point_name_is_an_error(plugin_path: Path) -> None:
    install_plugin(plugin_path, "tinydup", {"td3": "tinydup_mod:TinyAgent"})
    with pytest.raises(AgentRegistryError, match=r"duplicate agent name 'td3'.*tinydup"):
        agent_registry()
    result = CliRunner().invoke(app, ["agents"])
    assert result.exit_code != 0 and "duplicate agent name 'td3'" in result.output


def test_two_plugins_with_the_same_name_are_an_error(plugin_path: Path) -> None:
    install_plugin(plugin_path, "tinya", {"tiny": "tinya_mod:TinyAgent"})
    install_plugin(plugin_path, "tinyb", {"tiny": "tinyb_mod:TinyAgent"})
    with pytest.raises(AgentRegistryError, match="duplicate agent name 'tiny'"):
        agent_registry()


def test_broken_entry_point_is_an_error(plugin_path: Path) -> None:
    install_plugin(plugin_path, "tinybroken", {"broken": "tinybroken_mod:NoSuchClass"})
    with pytest.raises(AgentRegistryError, match=r"cannot load entry point broken.*tinybroken"):
        agent_registry()


def test_entry_point_must_be_an_agent_class(plugin_path: Path) -> None:
    install_plugin(plugin_path, "tinybad", {"bad": "tinybad_mod:TinyConfig"})
    with pytest.raises(AgentRegistryError, match="config_class"):
        agent_registry()


BROKEN = {
    "no default": (
        ("    gain: float = 0.5\n", "    gain: float\n"),
        "config field 'gain' needs a default",
    ),
    "unsupported type": (
        ("    gain: float = 0.5\n", "    gain: object = None\n"),
        "config field 'gain' has type",
    ),
    "update returns floats": (
        ('return {"critic_loss": batch.reward.mean()}', 'return {"critic_loss": 1.0}'),
        "update() metric 'critic_loss' must be a 0-d tensor, got float",
    ),
    "numpy in state_dict": (
        ('return {"calls": self.calls}', 'return {"calls": np.zeros(3)}'),
        "state_dict() holds a numpy.ndarray at calls",
    ),
    "bad window": (
        ("self.config, self.window, self.act_dim = config, 1, act_dim",
         "self.config, self.window, self.act_dim = config, 0, act_dim"),
        "`window` must be an int ≥ 1",
    ),
    "act_batch disagrees with act": (
        ("    def update(self, batch):\n",
         "    def act_batch(self, windows):\n        return np.zeros((len(windows), self.act_dim))"
         "\n\n    def update(self, batch):\n"),
        "act_batch(windows) must equal act() of each window",
    ),
}  # fmt: skip


@pytest.mark.parametrize("case", list(BROKEN))
def test_plugin_contract_is_checked_before_anything_runs(
    case: str, plugin_path: Path, tmp_path: Path
) -> None:
    """Each broken rule: one line naming the agent and the rule; no run directory."""
    (old, new), message = BROKEN[case]
    assert old in TINY_AGENT
    dist = "tiny" + case.replace(" ", "").replace("_", "")[:10]
    install_plugin(
        plugin_path, dist, {"tinyx": f"{dist}_mod:TinyAgent"}, TINY_AGENT.replace(old, new)
    )
    out = tmp_path / "run"
    args = ["run", "--env", "Pendulum-v1", "--agent", "tinyx", "--steps", "600"]
    args += ["--start-steps", "200", "--no-progress", "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 1, result.output
    assert message in result.output and "tinyx" in result.output, result.output
    assert "Traceback" not in result.output
    assert not out.exists()
