"""A control step with a base controller folded into one linear map, while that is exact.

Inside each control step the base controller runs at the plant rate (Contract 2). Most of the
time the ADRC family is exactly linear: its fal functions are linear inside their zones
(|argument| ≤ δ) and no force saturates. Then the n plant steps and n controller calls of a
control step compose into ONE affine map of::

    q = [x | z | meas₀ (the used entries) | r | E₀ … E_{n−1}]

(plant state, controller state, the measurement the first call reads, the residual force [N]
held over the step, and each plant step's exogenous input E_j = [w | road_j | sig_j | 1] of the
plant map), whose outputs are the usual output row (:mod:`truck_env.core.fused`), the controller's
next state and *validity margins*: every fal argument over its δ and every force over the
limit, at every plant step. The step is taken from the map when all margins are within ±1;
otherwise the caller runs the exact plant-rate path from the same start. Both give the same
numbers up to floating-point rounding (the map sums in another order).

A controller offers this by ``zone_linear_model(meas) -> ZoneLinearModel`` (optional in
Contract 2; ``baselines`` implements it for the passive suspension and the ADRC family).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..physics.params import N_WHEELS
from ..physics.plant import N_JET
from ..physics.sensors import N_MEAS
from .fused import N_SIG, Layout

N_EXO = N_JET + N_WHEELS + N_SIG + 1
"""Exogenous rows of the plant map per plant step: [w (3) | road (6) | sig (6) | 1]."""


@dataclass(frozen=True)
class ZoneLinearModel:
    """One controller call as a linear map, exact while every zone argument is within ±1::

        z⁺ = az z + am meas,   U = kz z + km meas,   g = gz z + gm meas,   |g| ≤ 1

    (z the controller state (n_z,), meas (N_MEAS,) SI, U the desired forces [N], g the fal
    arguments over their δ), valid at the measured pose ``pose`` [rad] only."""

    az: np.ndarray
    am: np.ndarray
    kz: np.ndarray
    km: np.ndarray
    gz: np.ndarray
    gm: np.ndarray
    pose: tuple[float, ...]

    def __post_init__(self) -> None:
        n_z = self.az.shape[0]
        shapes = {"az": (n_z, n_z), "am": (n_z, N_MEAS), "kz": (N_WHEELS, n_z),
                  "km": (N_WHEELS, N_MEAS), "gz": (self.gz.shape[0], n_z),
                  "gm": (self.gz.shape[0], N_MEAS)}
        for name, shape in shapes.items():
            if getattr(self, name).shape != shape:
                raise ValueError(f"ZoneLinearModel.{name} has shape "
                                 f"{getattr(self, name).shape}; expected {shape}")

    @property
    def n_z(self) -> int:
        return int(self.az.shape[0])


@dataclass(frozen=True)
class FoldedLoop:
    """The folded control step: ``out = q_core @ core + E @ exo`` (see the module docstring).

    Input ``q_core = [x (s) | z (n_z) | meas₀[meas_used] | r (6)]``; output columns
    ``[row (n_out) | z⁺ (n_z) | margins]``."""

    core: np.ndarray
    exo: np.ndarray
    meas_used: np.ndarray
    s: int
    n_z: int
    n_out: int

    @property
    def margins(self) -> slice:
        return slice(self.n_out + self.n_z, self.core.shape[1])

    @property
    def z_next(self) -> slice:
        return slice(self.n_out, self.n_out + self.n_z)


def fold_closed_loop(w_plant: np.ndarray, lay: Layout, model: ZoneLinearModel, n_sub: int,
                     force_limit_n: float) -> FoldedLoop:
    """Compose ``n_sub`` plant steps of the plant map ``w_plant`` (layout ``lay``: inputs
    [x | u | base | w | road | sig | 1]) with the controller ``model`` and a residual added to
    its forces; margins |g| and |U/limit| of every plant step."""
    s, n_z = lay.s, model.n_z
    n_out = w_plant.shape[1]
    d_core = s + n_z + N_MEAS + N_WHEELS
    d = d_core + N_EXO * n_sub
    eye = np.eye(d)
    x = eye[:s]                                   # (s, d): each quantity as rows over q
    z = eye[s:s + n_z]
    meas = eye[s + n_z:s + n_z + N_MEAS]
    r = eye[s + n_z + N_MEAS:d_core]
    wt = w_plant.T                                # (n_out, n_in)
    margins = []
    row = np.zeros((n_out, d))
    for j in range(n_sub):
        base = model.kz @ z + model.km @ meas     # desired forces of call j
        margins.append(model.gz @ z + model.gm @ meas)
        z = model.az @ z + model.am @ meas
        u = base + r
        margins.append(u / force_limit_n)
        exo = eye[d_core + N_EXO * j:d_core + N_EXO * (j + 1)]
        row = wt @ np.vstack((x, u, base, exo))
        x, meas = row[:s], row[lay.meas]
    full = np.vstack([row, z, *margins]).T        # (d, n_cols)
    core = full[:d_core]
    meas_rows = core[s + n_z:s + n_z + N_MEAS]
    used = np.flatnonzero(np.abs(meas_rows).max(axis=1) > 0.0)
    keep = np.r_[0:s + n_z, s + n_z + used, s + n_z + N_MEAS:d_core]
    return FoldedLoop(core=np.ascontiguousarray(core[keep]),
                      exo=np.ascontiguousarray(full[d_core:]), meas_used=used, s=s, n_z=n_z,
                      n_out=n_out)


__all__ = ["N_EXO", "FoldedLoop", "ZoneLinearModel", "fold_closed_loop"]
