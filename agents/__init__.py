"""SB3 agents for FireTruckAttitude-v0: residual on a baseline (MADRC by default) or from scratch.

Importing this package loads neither torch nor SB3. ``load_pretrained(name=None)`` returns a
shipped agent as a numpy policy (SB3's ``predict``, ``env_kwargs``, ``metadata``) and
``load_policy(path)`` any exported one: both need only numpy. Training, ``load_agent`` (the
SB3 model, e.g. to fine-tune) and exporting need the ``[rl]`` extra.
"""

from .agent import ResidualAgent, load_agent, load_checkpoint
from .numpy_policy import NumpyPolicy, ObsNormalizer, load_policy
from .registry import (
    DEFAULT_PRETRAINED,
    PRETRAINED_DIR,
    PRETRAINED_STEM,
    available_pretrained,
    load_pretrained,
    pretrained_available,
)
from .seeds import HELD_OUT_ROAD_SEEDS, VALIDATION_ROAD_SEEDS

__all__ = ["DEFAULT_PRETRAINED", "HELD_OUT_ROAD_SEEDS", "PRETRAINED_DIR", "PRETRAINED_STEM",
           "VALIDATION_ROAD_SEEDS", "NumpyPolicy", "ObsNormalizer", "ResidualAgent",
           "available_pretrained", "load_agent", "load_checkpoint", "load_policy",
           "load_pretrained", "pretrained_available"]
