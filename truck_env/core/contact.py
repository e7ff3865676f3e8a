"""The outputs of a control step with unilateral tyres (``tyre_contact="unilateral"``).

The plant-rate path (:mod:`truck_env.core.sim_plant`) feeds the linear map the effective road
of :mod:`truck_env.physics.tyre_contact`, so the map's tyre loads, road column and the limit
margins built from them describe that effective road. :func:`contact_outputs` rewrites them
from the true road: each tyre's load ``max(0, F0 − k_t (z_w − z_r))`` at the end of the step,
the road the wheels are over, the wheel-lift margins (``min_tyre_force_n − load``; the
``wheel_lift`` termination is off with this option) and the load-transfer margins of the
rollover check, which a wheel in the air does change (a truck with all six wheels in the air
has no load to transfer: no rollover by load transfer, the roll-angle check still applies).
One compiled pass over the trucks (a numpy version cost 7.5 µs a step at N = 1 with every
wheel on the road and 47 µs with one lifted).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np

from ..physics.params import N_WHEELS
from ..physics.plant import N_BODY
from .fused import MARGIN_LIFT, MARGIN_TRANSFER

if TYPE_CHECKING:
    from .sim import TruckSim


def contact_outputs(sim: TruckSim, out: np.ndarray, road_m: np.ndarray,
                    effective_m: np.ndarray) -> None:
    """Rewrite, in place, the tyre loads, road and their margins in the fused outputs ``out``
    (N, ·) of a step whose last plant step was over the true road ``road_m`` (N, 6) [m] and
    fed the effective road ``effective_m``; only the trucks with a wheel off the road or a
    load < 0 are touched (the others' outputs are already the true ones, bit for bit)."""
    lim = sim.limits
    _rewrite(out, road_m, effective_m, sim.static_tyre, sim._kt, sim._sl_tyre.start,
             sim._sl_road.start, sim._sl_margin.start, lim.min_tyre_force_n,
             lim.max_load_transfer_ratio)


@numba.njit(cache=True)
def _rewrite(out: np.ndarray, road: np.ndarray, fed: np.ndarray, static: np.ndarray,
             kt: np.ndarray, c_tyre: int, c_road: int, c_margin: int, min_load: float,
             ratio: float) -> None:
    """:func:`contact_outputs` on arrays: ``static`` (N, 6) static loads [N], ``kt`` (6,)
    [N/m], ``c_*`` the column starts of the loads, the road and the margins in ``out``."""
    c_lift = c_margin + MARGIN_LIFT.start
    c_transfer = c_margin + MARGIN_TRANSFER.start
    for i in range(out.shape[0]):
        touched = False
        for a in range(N_WHEELS):
            if fed[i, a] != road[i, a] or out[i, c_tyre + a] < 0.0:
                touched = True
        if not touched:
            continue
        left = 0.0
        right = 0.0
        for a in range(N_WHEELS):
            load = static[i, a] - kt[a] * (out[i, N_BODY + a] - road[i, a])
            if load < 0.0:  # no tension; NaN stays NaN (the env's check raises on it)
                load = 0.0
            out[i, c_tyre + a] = load
            out[i, c_road + a] = road[i, a]
            out[i, c_lift + a] = min_load - load
            if a % 2 == 0:  # wheels 0, 2, 4 on the left
                left += load
            else:
                right += load
        total = left + right
        if total <= 0.0:  # all six wheels in the air: no load to transfer (0/0), so inside
            # the limit by the static load's margin
            s = 0.0
            for a in range(N_WHEELS):
                s += static[i, a]
            out[i, c_transfer] = out[i, c_transfer + 1] = -ratio * s
        else:
            limit = ratio * total
            out[i, c_transfer] = (left - right) - limit
            out[i, c_transfer + 1] = (right - left) - limit
