"""SB3 agents for FireTruckAttitude-v0: residual on a baseline (MADRC by default) or from scratch.

Importing this package loads neither torch nor SB3; they are imported when an agent is loaded
or trained. ``load_pretrained()`` returns the shipped residual agent as a policy with the
baselines' ``predict`` interface and the ``env_kwargs`` to build its env with.
"""

from .agent import (
                    PRETRAINED_DIR,
                    PRETRAINED_STEM,
                    ResidualAgent,
                    load_agent,
                    load_pretrained,
                    pretrained_available,
)
from .seeds import HELD_OUT_ROAD_SEEDS, VALIDATION_ROAD_SEEDS

__all__ = ["HELD_OUT_ROAD_SEEDS", "PRETRAINED_DIR", "PRETRAINED_STEM", "VALIDATION_ROAD_SEEDS",
           "ResidualAgent", "load_agent", "load_pretrained", "pretrained_available"]
