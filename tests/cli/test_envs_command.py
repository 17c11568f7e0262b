"""``bipedbench envs`` lists every registered env."""

from __future__ import annotations

from typer.testing import CliRunner

import bipedbench
from bipedbench.cli import app


def test_envs_lists_every_registered_id():
    result = CliRunner().invoke(app, ["envs"])
    assert result.exit_code == 0, result.output
    for env_id in bipedbench.registered_env_ids():
        assert env_id in result.output
