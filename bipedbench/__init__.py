"""bipedbench: biped walking with RL on PyBullet and MuJoCo.

Importing the package registers the Gymnasium envs ``bipedbench/<Robot>-<backend>-<version>``.
The folders are the layers (the README's architecture table): ``robots/``, ``envs/``,
``rollouts/``, ``training/``, ``analysis/``, ``experiments/``, ``leaderboard/``, ``cli/``, and
``bipedbench.backends`` / ``bipedbench.agents``.
"""

import importlib
import importlib.abc
import importlib.util
import sys

from bipedbench.envs import BipedEnv, env_id, register_envs, registered_env_ids

__version__ = "0.1.0"
__all__ = ["BipedEnv", "__version__", "env_id", "registered_env_ids"]

#: Modules of the flat layout before the folders (0.1.0 of round 3): the old names import
#: the new modules, so code written against them keeps working.
MOVED = {
    "bipedbench.task": "bipedbench.envs.task",
    "bipedbench.perturbations": "bipedbench.envs.perturbations",
    "bipedbench.wrappers": "bipedbench.envs.wrappers",
    "bipedbench.roboschool_parity": "bipedbench.envs.roboschool_parity",
    "bipedbench.rollout": "bipedbench.rollouts.rollout",
    "bipedbench.rerun_log": "bipedbench.rollouts.rerun_log",
    "bipedbench.rollout_plot": "bipedbench.rollouts.rollout_plot",
    "bipedbench.video": "bipedbench.rollouts.video",
    "bipedbench.recording": "bipedbench.experiments.recording",
    "bipedbench.reproduce": "bipedbench.experiments.reproduce",
    "bipedbench.run_analysis": "bipedbench.experiments.run_analysis",
    "bipedbench.report": "bipedbench.experiments.report",
    "bipedbench.robustness": "bipedbench.experiments.robustness",
    "bipedbench.paper": "bipedbench.experiments.paper",
}


class _MovedModules(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports an old module name (:data:`MOVED`) as the module it moved to (the same module
    object under both names)."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname in MOVED:
            return importlib.util.spec_from_loader(fullname, self)
        return None

    def create_module(self, spec):
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module):
        pass


sys.meta_path.append(_MovedModules())
register_envs()
