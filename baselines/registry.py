"""Names of the baseline controllers and their factory (architecture Contract 2).

=============  =====================================================================  =========
name           what it is                                                             gains
=============  =====================================================================  =========
passive        zero actuator force (hydro-pneumatic passive suspension)               Passive…
adrc           nonlinear ADRC per channel, jet left to the ESO (eqs 33–35, no F_l·H)  Nonlinear…
madrc          the same plus the known jet term F_l·H in ESO and law (eqs 33, 35)     Nonlinear…
conventional   ADRC designed on the suspension model without boom and spray:          Nonlinear…
               chassis mass m_a1 instead of m_b in B (eq 29), no jet term
ladrc          linear ADRC (bandwidth parameterisation, Gao 2003), no jet term        Linear…
lmadrc         linear ADRC with the known jet term                                    Linear…
lqr            discrete LQR with integral action, state from the sensors              LQRGains
lqr_ff         lqr plus static jet feedforward from the measured jet force and pose   LQRGains
preview_lqr    lqr_ff plus road-preview feedforward from the same Riccati solution:   Preview…
               a preview ahead of the front axle and the wheelbase preview
=============  =====================================================================  =========

``preview_lqr`` (also in :data:`PREVIEW_CONTROLLERS`) needs the road ahead, which the env
passes as ``compute(meas, preview)`` to a controller that sets ``preview_distances_m``
(Contract 2, :mod:`baselines.preview_lqr`).

No registered controller reads hidden simulator state (the LQR's full state is reconstructed
exactly from the strokes and the IMU, see :mod:`baselines.lqr`). The clairvoyant reference
``baselines.oracle_lq.OracleLQController`` reads the episode's future from the env and is not
registered: it is built and attached to an env explicitly (its name says oracle).
"""

from __future__ import annotations

from functools import partial
from typing import Any

from truck_env.controllers import register_controller
from truck_env.physics.params import TruckParams

from .adrc import ADRCController
from .base import Controller, PassiveController, check_common
from .gains import LinearADRCGains, LQRGains, NonlinearADRCGains, PassiveGains
from .lqr import LQRController
from .preview_lqr import PreviewLQRController, PreviewLQRGains

CONTROLLERS: tuple[str, ...] = ("passive", "adrc", "madrc", "conventional", "ladrc",
                                "lmadrc", "lqr", "lqr_ff", "preview_lqr")
"""Every name :func:`make_controller` accepts."""

PREVIEW_CONTROLLERS: tuple[str, ...] = ("preview_lqr",)
"""The names among them that also read the env's road preview (Contract 2)."""

GAINS: dict[str, type] = {
    "passive": PassiveGains,
    "adrc": NonlinearADRCGains,
    "madrc": NonlinearADRCGains,
    "conventional": NonlinearADRCGains,
    "ladrc": LinearADRCGains,
    "lmadrc": LinearADRCGains,
    "lqr": LQRGains,
    "lqr_ff": LQRGains,
    "preview_lqr": PreviewLQRGains,
}
"""The gain dataclass of each controller (its fields are the accepted ``**gains``)."""


def default_gains(name: str) -> Any:
    """The nominal gains of controller ``name``."""
    _check_name(name)
    return GAINS[name]()


def _check_name(name: str) -> None:
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller name {name!r}; allowed: {CONTROLLERS}")


def make_controller(name: str, params: TruckParams, dt_s: float, n_envs: int = 1,
                    **gains: Any) -> Controller:
    """Build controller ``name`` for ``n_envs`` trucks called every ``dt_s`` [s].

    ``gains`` override fields of the controller's gain dataclass (:data:`GAINS`); unknown
    names raise ``TypeError``, out-of-range values ``ValueError``.
    """
    _check_name(name)
    check_common(params, dt_s, n_envs)
    g = GAINS[name].from_overrides(**gains)
    if name == "passive":
        return PassiveController(params, dt_s, n_envs)
    if name in ("adrc", "madrc", "conventional", "ladrc", "lmadrc"):
        return ADRCController(params, dt_s, n_envs, gains=g,
                              jet_model=name in ("madrc", "lmadrc"),
                              design="conventional" if name == "conventional" else "plant",
                              name=name)
    if name == "preview_lqr":
        return PreviewLQRController(params, dt_s, n_envs, gains=g, name=name)
    return LQRController(params, dt_s, n_envs, gains=g, feedforward=name == "lqr_ff",
                         name=name)


def register_all() -> None:
    """Register every :data:`CONTROLLERS` name with truck_env (:mod:`truck_env.controllers`),
    so that the env accepts it as ``base_controller``; ``baselines/__init__.py`` calls it, and
    the ``truck_env.controllers`` entry point imports ``baselines`` when truck_env meets a name
    it does not know yet."""
    for name in CONTROLLERS:
        register_controller(name, partial(make_controller, name))
