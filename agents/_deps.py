"""The optional training stack (torch + Stable-Baselines3): one clear error when it is missing.

Inference of a saved agent needs only numpy (:mod:`agents.numpy_policy`); training, SB3
checkpoints and fine-tuning need the ``[rl]`` extra.
"""

from __future__ import annotations

import importlib
from types import ModuleType

RL_INSTALL_HINT = ('install the training extra: pip install -e ".[rl]" (after a CPU torch: '
                   "pip install torch==2.13.0 on this project's machines, or pip install torch "
                   "--index-url https://download.pytorch.org/whl/cpu on one that sees only the "
                   "public index)")


def require_rl(what: str) -> ModuleType:
    """Import and return ``stable_baselines3`` (and torch), or raise an ImportError that says
    what needed them and how to install them. ``what``: the feature, e.g. ``"training"``."""
    try:
        importlib.import_module("torch")
        return importlib.import_module("stable_baselines3")
    except ImportError as exc:
        raise ImportError(f"{what} needs torch and stable-baselines3 ({exc}); "
                          f"{RL_INSTALL_HINT}") from exc


def require_module(name: str, what: str) -> ModuleType:
    """Import ``name`` (an ``[rl]`` dependency such as ``yaml``) or raise with the same hint."""
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        raise ImportError(f"{what} needs {name} ({exc}); {RL_INSTALL_HINT}") from exc
