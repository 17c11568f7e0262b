"""bipedbench: biped walking with RL on PyBullet and MuJoCo.

Importing the package registers the Gymnasium envs ``bipedbench/<Robot>-<backend>-v0``.
"""

from bipedbench.envs import BipedEnv, env_id, register_envs, registered_env_ids

__version__ = "0.1.0"
__all__ = ["BipedEnv", "__version__", "env_id", "registered_env_ids"]

register_envs()
