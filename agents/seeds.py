"""Road seeds: the one place that fixes which seeds are held out and which ones training draws.

Every road (and every domain-randomised draw) of an episode is generated from the generator
seeded by ``env.reset(seed=...)``. Training never lets an episode run on a continued generator:
:class:`agents.envs.TrainingRoadSeeds` reseeds every reset with a seed drawn from
``[TRAIN_SEED_LOW, TRAIN_SEED_HIGH)``, a range disjoint from every held-out seed below.

* :data:`HELD_OUT_ROAD_SEEDS`: the test set on which the bar is reported (and which the evaluation
  harness' small seeds 0, 1, 2, ... belong to). Never used to train or to select a model.
* :data:`VALIDATION_ROAD_SEEDS`: used by the periodic evaluation during training to pick the
  best model; disjoint from both the test set and the training range.
"""

from __future__ import annotations

import numpy as np

HELD_OUT_ROAD_SEEDS: tuple[int, ...] = tuple(range(16))
"""Test road seeds for the bar (Table 2 case). Do not change: the reported numbers use them."""

VALIDATION_ROAD_SEEDS: tuple[int, ...] = tuple(range(500_000, 500_016))
"""Road seeds of the periodic evaluation during training (model selection)."""

RESERVED_SEED_HIGH = 1_000_000
"""Every seed below this is reserved for evaluation; training never uses it."""

TRAIN_SEED_LOW = RESERVED_SEED_HIGH
TRAIN_SEED_HIGH = 2**31 - 1
"""Training road seeds are drawn uniformly from ``[TRAIN_SEED_LOW, TRAIN_SEED_HIGH)``."""


def is_training_seed(seed: int) -> bool:
    """True if ``seed`` lies in the training range (hence is no held-out or validation seed)."""
    return TRAIN_SEED_LOW <= int(seed) < TRAIN_SEED_HIGH


def draw_training_seed(rng: np.random.Generator) -> int:
    """One training road seed from ``rng`` (always in the training range)."""
    return int(rng.integers(TRAIN_SEED_LOW, TRAIN_SEED_HIGH))


def _check_disjoint() -> None:
    held, val = set(HELD_OUT_ROAD_SEEDS), set(VALIDATION_ROAD_SEEDS)
    if held & val or any(is_training_seed(s) for s in held | val):
        raise RuntimeError("agents.seeds: held-out, validation and training seeds overlap")


_check_disjoint()
