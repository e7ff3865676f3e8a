"""Scripted baseline controllers: passive, (M)ADRC, conventional ADRC, LADRC, LQR,
preview-LQR; and the clairvoyant reference ``OracleLQController`` (not causal).

Each registered one is a plant-rate :class:`Controller` (``make_controller``) and, wrapped in
:class:`ControllerPolicy`, an SB3-style policy. See :mod:`baselines.registry` for the list.
Importing the package registers the names with the env (:mod:`truck_env.controllers`), which
accepts them as ``base_controller``.
"""

from .adrc import ADRCController, adrc_step, allocation_matrix, design_inertias, input_matrix
from .base import Controller, PassiveController
from .fal import fal, fal_float
from .gains import LinearADRCGains, LQRGains, NonlinearADRCGains, PassiveGains
from .lqr import LQRController
from .oracle_lq import OracleLQController, OracleLQGains, OraclePlan
from .policy import ControllerPolicy
from .preview_lqr import PreviewLQRController, PreviewLQRGains
from .registry import (
    CONTROLLERS,
    GAINS,
    PREVIEW_CONTROLLERS,
    default_gains,
    make_controller,
    register_all,
)

register_all()

__all__ = [
    "CONTROLLERS",
    "GAINS",
    "PREVIEW_CONTROLLERS",
    "ADRCController",
    "Controller",
    "ControllerPolicy",
    "LQRController",
    "LQRGains",
    "LinearADRCGains",
    "NonlinearADRCGains",
    "OracleLQController",
    "OracleLQGains",
    "OraclePlan",
    "PassiveController",
    "PassiveGains",
    "PreviewLQRController",
    "PreviewLQRGains",
    "adrc_step",
    "allocation_matrix",
    "default_gains",
    "design_inertias",
    "fal",
    "fal_float",
    "input_matrix",
    "make_controller",
]
