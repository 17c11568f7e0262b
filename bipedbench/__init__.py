"""bipedbench: biped walking with RL on PyBullet and MuJoCo.

Importing the package registers the Gymnasium envs ``bipedbench/<Robot>-<backend>-<version>``
and builds nothing: each id's model is built by ``gymnasium.make``, and ``BipedEnv`` is
imported when first named (``bipedbench.BipedEnv``).
The folders are the layers (the README's architecture table): ``robots/``, ``envs/``,
``rollouts/``, ``training/``, ``analysis/``, ``experiments/``, ``leaderboard/``, ``cli/``, and
``bipedbench.backends`` / ``bipedbench.agents``.
"""

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from typing import Any

from bipedbench.env_ids import env_id, register_envs, registered_env_ids

__version__ = "0.1.0"
__all__ = ["BipedEnv", "__version__", "env_id", "registered_env_ids"]


def __getattr__(name: str) -> Any:
    if name == "BipedEnv":  # the env stack, imported when first named
        from bipedbench.envs.biped_env import BipedEnv

        return BipedEnv
    raise AttributeError(f"module 'bipedbench' has no attribute {name!r}")


#: The release that stops importing the old flat module names (:data:`MOVED`).
MOVED_REMOVED_IN = "0.3.0"
#: Modules of the flat layout before the folders (0.1.0 of round 3): the old names import
#: the new modules, with a DeprecationWarning, so code written against them keeps working.
MOVED = {
    "bipedbench.task": "bipedbench.envs.task",
    "bipedbench.perturbations": "bipedbench.envs.perturbations",
    "bipedbench.wrappers": "bipedbench.envs.wrappers",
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
        warnings.warn(
            f"{spec.name} is now {MOVED[spec.name]}; the old name stops importing in "
            f"bipedbench {MOVED_REMOVED_IN}",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module):
        pass


sys.meta_path.append(_MovedModules())
register_envs()
