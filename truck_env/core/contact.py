"""The outputs of a control step with unilateral tyres (``tyre_contact="unilateral"``).

The plant-rate path (:mod:`truck_env.core.sim_plant`) feeds the linear map the effective road
of :mod:`truck_env.physics.tyre_contact`, so the map's tyre loads, road column and the limit
margins built from them describe that effective road. :func:`contact_outputs` rewrites them
from the true road: each tyre's load ``max(0, F0 − k_t (z_w − z_r))`` at the end of the step,
the road the wheels are over, the wheel-lift margins (``min_tyre_force_n − load``; the
``wheel_lift`` termination is off with this option) and the load-transfer margins of the
rollover check, which a wheel in the air does change (a truck with all six wheels in the air
has no load to transfer: no rollover by load transfer, the roll-angle check still applies).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..physics.plant import N_BODY, N_DOF
from ..physics.tyre_contact import tyre_loads_n
from .fused import _LEFT, _RIGHT, MARGIN_LIFT, MARGIN_TRANSFER

if TYPE_CHECKING:
    from .sim import TruckSim


def contact_outputs(sim: TruckSim, out: np.ndarray, road_m: np.ndarray,
                    effective_m: np.ndarray) -> None:
    """Rewrite, in place, the tyre loads, road and their margins in the fused outputs ``out``
    (N, ·) of a step whose last plant step was over the true road ``road_m`` (N, 6) [m] and
    fed the effective road ``effective_m``; only the trucks with a wheel off the road or a
    load < 0 are touched (the others' outputs are already the true ones, bit for bit)."""
    rows = np.flatnonzero((effective_m != road_m).any(axis=1)
                          | (out[:, sim._sl_tyre] < 0.0).any(axis=1))
    if not rows.size:
        return
    o = out[rows]
    tyre = tyre_loads_n(sim.static_tyre[rows], sim._kt, o[:, N_BODY:N_DOF], road_m[rows], True)
    o[:, sim._sl_tyre] = tyre
    o[:, sim._sl_road] = road_m[rows]
    margin = o[:, sim._sl_margin]  # a view of o: written through
    margin[:, MARGIN_LIFT] = sim.limits.min_tyre_force_n - tyre
    left = tyre[:, _LEFT].sum(axis=1)
    right = tyre[:, _RIGHT].sum(axis=1)
    ratio = sim.limits.max_load_transfer_ratio * (left + right)
    transfer = np.stack(((left - right) - ratio, (right - left) - ratio), axis=1)
    # all six wheels in the air: no load to transfer (0/0), so no rollover by load transfer
    # (the roll-angle check still applies); inside the limit by the static load's margin
    airborne = (left + right) <= 0.0
    transfer[airborne] = -sim.limits.max_load_transfer_ratio * sim.static_tyre[rows][
        airborne].sum(axis=1, keepdims=True)
    margin[:, MARGIN_TRANSFER] = transfer
    out[rows] = o
