"""aoi-bench: AGV navigation under Adversarial Obstacle Injection (AOI).

Importing this package registers the Gymnasium environment ``bench/AOINav-v0``.
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

ENV_ID = "bench/AOINav-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="bench.env.env:AOINavEnv", max_episode_steps=None)
