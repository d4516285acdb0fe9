"""The simulation layer: the AOINav environment and everything it needs.

``config`` (typed defaults), ``vehicle`` (Eqs. 3-4), ``world`` (layouts, optimal paths),
``perception`` (what a controller sees, the RL vector), ``attacks`` (phantom injection),
``render``, and ``env`` (:class:`AOINavEnv`, registered as ``bench/AOINav-v0``). Nothing
here imports the harness, the analysis or the CLI.
"""

from bench.env.config import EnvConfig, make_config
from bench.env.env import OUTCOMES, AOINavEnv, Outcome
from bench.env.perception import Perception

__all__ = ["OUTCOMES", "AOINavEnv", "EnvConfig", "Outcome", "Perception", "make_config"]
