"""The plant-rate path of :meth:`TruckSim.step <truck_env.core.sim.TruckSim.step>`.

With a base controller (Contract 2) a control step is n plant steps, one product each: the
controller is called at every plant instant on that instant's reading (and, if it asks for
it, the road preview ahead of the front axle), its forces are checked, the residual added and
saturated; with unilateral tyres each step's road input is the effective road of
:mod:`truck_env.physics.tyre_contact`. A compiled loop takes the whole step where one applies
(:func:`loop_step`: the controller's own, or without a controller, with unilateral tyres or
imperfect sensors, the core's plant loop). Without a controller, sensor errors and unilateral
tyres the step is one fused product instead (:func:`control_product`); the single env has its
own N = 1 version (:mod:`truck_env.core.sim_one`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..physics.params import N_WHEELS
from ..physics.plant import N_BODY, N_DOF, N_JET, N_STATE
from ..physics.sensors import I_ACTUATOR
from ..physics.tyre_contact import effective_road_m
from .checks import MAX_FORCE_SQ, checked_forces, non_finite_forces
from .contact import contact_outputs
from .fused import N_SIG
from .lean import narrow_product
from .plant_loop import linear_road, run_plant
from .refill import preview_heights

if TYPE_CHECKING:
    from .sim import TruckSim


def control_product(sim: TruckSim, a: np.ndarray, ext: np.ndarray) -> np.ndarray:
    """Without a controller, sensor errors and unilateral tyres: the whole control step as
    one product ``[x | a | ext] @ W`` with the control map (:mod:`truck_env.core.fused`), the
    narrow one's row completed (lean)."""
    if sim.lean and not sim.per_truck:  # many rows: over threads
        out = narrow_product(sim.out[:, :sim.s], a, ext[:, :sim._col_now], sim._w_ctrl)
    else:
        inp = np.concatenate((sim.out[:, :sim.s], a, ext[:, :sim._col_now] if sim.lean
                              else ext), axis=1)
        out = apply_map(inp, sim._w_ctrl)
    if sim.lean:
        applied = out[:, N_STATE:N_STATE + N_WHEELS] if sim.lagged else a * sim.lim
        if not sim.road_linear:  # the road input of the step's last plant step
            road = ext[:, sim._sl_road_ext]
        else:
            wl = (sim.n_sub - 1) / sim.n_sub
            road = (1.0 - wl) * ext[:, sim._sl_road0_ext] + wl * ext[:, sim._sl_road_ext]
        out = sim.completer.complete(out, applied, ext[:, -1 - N_SIG:-1], road, None,
                                     sim.static_tyre)
    return out


def apply_map(inp: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``inp`` (N, n_in) times a map shared by the trucks (n_in, n_out) or one per truck
    (N, n_in, n_out)."""
    if w.ndim == 2:
        return inp @ w
    return np.matmul(inp[:, None, :], w)[:, 0, :]


def substeps(sim: TruckSim, a: np.ndarray, ext: np.ndarray) -> np.ndarray:
    """n plant steps with the base controller called at each (Contract 2), each seeing
    the reading of its plant instant (the sensors' or the true measurement), or the whole
    step in a compiled loop (:func:`loop_step`, the only way without a controller: the
    action is then the force itself)."""
    s, lim = sim.s, sim.lim
    ctrl, sensors = sim.controller, sim.sensors
    scale = lim if ctrl is None else sim.actuator.residual_scale * lim
    residual = scale * a
    if sim.linear_loop:  # the whole step in a compiled loop (the controller's or the core's)
        return loop_step(sim, residual, ext)
    w = ext[:, :N_JET]
    # [sig | 1] measured at the end of each plant step: the start value, held over the
    # control step, then the next value at its end (what the observation reports)
    tail_now = ext[:, sim._col_now:sim._col_now + N_SIG + 1]
    tail_next = ext[:, -1 - N_SIG:]
    out = sim.out
    meas = out[:, sim._sl_meas] if sensors is None else sim.seen
    last = sim.n_sub - 1
    # the whole control step's previews in one pass: one road lookup instead of n
    previews = controller_previews(sim) if sim._ctrl_preview.size else None
    # unilateral tyres: each truck's static tyre deflection δ0 [m], once per control step
    reach = sim.static_tyre / sim._kt if sim.unilateral else None
    for j in range(sim.n_sub):
        tail = tail_next if j == last else tail_now
        sig = tail[:, :N_SIG]
        base = ctrl.compute(meas) if previews is None else ctrl.compute(meas, previews[:, j])
        if getattr(base, "shape", None) != sim._zero_base.shape or base.dtype.kind != "f":
            base = checked_forces(base, sim.n)
        # NaN and ±inf make the sum of squares non-finite: one product per plant step
        if not np.vdot(base, base) <= MAX_FORCE_SQ:
            raise non_finite_forces(base, f"at plant step {j} of env step {sim.t}")
        u = np.add(base, residual)
        np.minimum(u, lim, out=u)
        np.maximum(u, -lim, out=u)
        if sim.road_linear:  # z_k + (j/n)(z_{k+1} − z_k), as fused.linear_road_fold
            wj = j / sim.n_sub  # (the same operations as loop_step's plant_rate_road)
            road = (1.0 - wj) * ext[:, sim._sl_road0_ext] + wj * ext[:, sim._sl_road_ext]
        else:
            road = ext[:, N_JET + N_WHEELS * j:N_JET + N_WHEELS * (j + 1)]
        if sim.unilateral:  # the road at which a lifted wheel's linear tyre carries nothing
            true_road = road
            road = effective_road_m(out[:, N_BODY:N_DOF], road, reach)
        if sim.lean:  # the narrow map has no rows for the pass-through base and tail
            inp = np.concatenate((out[:, :s], u, w, road), axis=1)
        else:
            inp = np.concatenate((out[:, :s], u, base, w, road, tail), axis=1)
        out = apply_map(inp, sim._w_plant)
        if sim.lean:
            applied = out[:, N_STATE:N_STATE + N_WHEELS] if sim.lagged else u
            meas = np.concatenate((out[:, s:], applied, sig), axis=1)
        else:
            meas = out[:, sim._sl_meas]
        if sensors is not None:
            meas = sensors.read(meas)
    if sensors is not None:
        sim.seen = meas
    if sim.lean:
        out = sim.completer.complete(out, applied, sig, road, base, sim.static_tyre)
    if sim.unilateral:
        contact_outputs(sim, out, true_road, road)
    return out


def loop_step(sim: TruckSim, residual: np.ndarray, ext: np.ndarray) -> np.ndarray:
    """A control step wholly in a compiled loop: the controller's ``run_linear_loop``
    (Contract 2), or without a controller the core's plant loop (:mod:`.plant_loop`): (N, n_out).
    With the wide plant map the loop yields the whole output row (the single env's hot path
    with a looped base controller), with the narrow one (lean) [x⁺ | linear meas], which
    the completer fills in as on the plain path; with unilateral tyres the loop feeds the
    effective road and the outputs are then rewritten from the true one
    (:mod:`truck_env.core.contact`)."""
    w_plant = sim._w_plant if sim._w_plant.ndim == 3 else sim._w_plant[None]
    out = np.empty((sim.n, w_plant.shape[2]))
    road = plant_rate_road(sim, ext)
    # unilateral tyres: each truck's static tyre deflection δ0 [m], and the road fed last
    reach = sim.static_tyre / sim._kt if sim.unilateral else _NO_REACH
    fed = np.empty((sim.n, N_WHEELS)) if sim.unilateral else _NO_REACH
    x, meas = sim.out[:, :sim.s], sim.out[:, sim._sl_meas]
    w, tail = ext[:, :N_JET], ext[:, -1 - N_SIG:]
    sensing = None  # with sensors: the loop reads them, starting from the last reading
    if sim.sensors is not None:
        sensing = sim.sensors.loop_args(sim.n_sub, ext[:, sim._col_now:sim._col_now + N_SIG])
        meas = sim.seen
    if sim.controller is None:  # the action is the force: the core's own plant loop
        run_plant(x, meas, residual, w, road, w_plant, sim._loop_rows, sim.n_sub, sim.lim,
                  I_ACTUATOR.start, tail, out, reach, fed, sensing)
        base = sim._zero_base
    elif sensing is not None:
        base = sim.controller.run_linear_loop(w_plant, sim._loop_rows, meas, x, residual, w,
                                              road, sim.n_sub, sim.lim, tail, out, reach, fed,
                                              sensing=sensing)
    else:
        base = sim.controller.run_linear_loop(w_plant, sim._loop_rows, meas, x, residual, w,
                                              road, sim.n_sub, sim.lim, tail, out, reach, fed)
    if sensing is not None:
        sim.seen = sensing[0].seen  # the last instant's reading
    # a controller's forces (without one the base force is the zero row): NaN and ±inf make
    # the sum of squares non-finite: the last call's forces, or an earlier call's that were
    # not finite or beyond the bound (the loop keeps those)
    if sim.controller is not None and not np.vdot(base, base) <= MAX_FORCE_SQ:
        raise non_finite_forces(base, f"at env step {sim.t}")
    true_road = road[:, -N_WHEELS:]
    if sim.lean:  # the last plant step's applied force: its command saturated, as the loop,
        # or with servo lag the lag states
        applied = out[:, N_STATE:N_STATE + N_WHEELS] if sim.lagged else \
            np.minimum(np.maximum(base + residual, -sim.lim), sim.lim)
        out = sim.completer.complete(out, applied, ext[:, -1 - N_SIG:-1],
                                     fed if sim.unilateral else true_road, base,
                                     sim.static_tyre)
    if sim.unilateral:
        contact_outputs(sim, out, true_road, fed)
    return out


def plant_rate_road(sim: TruckSim, ext: np.ndarray) -> np.ndarray:
    """(N, 6·n) the road at each plant step of this control step [m]: the exact samples, or
    with ``road_sampling="control_linear"`` the line from z_k to z_{k+1}
    (:func:`truck_env.core.plant_loop.linear_road`: the same operations as :func:`substeps`,
    so the loop and the plant-rate path see the same bits)."""
    n_road = N_WHEELS * sim.n_sub
    if not sim.road_linear:
        return ext[:, N_JET:N_JET + n_road]
    # a column view like the exact road's, so that the loops compile once for either
    # (numba specialises on the memory layout)
    road = np.empty((sim.n, n_road + 1))[:, :n_road]
    linear_road(ext[:, sim._sl_road0_ext], ext[:, sim._sl_road_ext], sim.n_sub, road)
    return road


_NO_REACH = np.zeros((0, N_WHEELS))
"""run_linear_loop's ``reach`` and ``fed`` for bilateral tyres (numba takes no None)."""


def _loop_owner(controller: object) -> type | None:
    """The class of ``controller`` that defines ``run_linear_loop`` (Contract 2), or None."""
    return next((c for c in type(controller).__mro__ if "run_linear_loop" in c.__dict__),
                None)


def loops_its_own_law(controller: object) -> bool:
    """Whether ``controller`` offers ``run_linear_loop`` (Contract 2) for its own law: a
    subclass that overrides ``compute`` below the class that defines the loop does not (the
    loop would run the parent's law)."""
    owner = _loop_owner(controller)
    if owner is None:
        return False
    mro = type(controller).__mro__
    law = next((c for c in mro if "compute" in c.__dict__), owner)
    return mro.index(law) >= mro.index(owner)


def loop_reads_sensors(controller: object) -> bool:
    """Whether the class that defines ``controller``'s ``run_linear_loop`` declares
    ``loop_reads_sensors = True`` (its loop takes ``sensing=``): a subclass that overrides
    the loop with Contract 2's plain signature does not inherit the flag."""
    owner = _loop_owner(controller)
    return owner is not None and bool(owner.__dict__.get("loop_reads_sensors", False))


def loop_rows(sim: TruckSim) -> np.ndarray:
    """First rows of u, w and the road in the plant map (for ``run_linear_loop``): the wide
    map's, or the narrow one's [x | u | w | road] (lean: no base rows); then the row of the
    applied forces a law reads: the command u, or with servo lag the lag states in x."""
    lay = sim.lay_p
    w0 = lay.base_in.start if sim.lean else lay.w.start
    applied = N_STATE if sim.lagged else lay.u.start
    return np.array([lay.u.start, w0, w0 + N_JET, applied], dtype=np.int64)


def controller_previews(sim: TruckSim) -> np.ndarray:
    """(N, n, 1 + 2P) [speed, left heights, right heights] [m/s, m] at the distances of
    ``controller.preview_distances_m`` ahead of the front axle where each plant step j < n of
    this control step samples the road (distance 0 = the front wheels' coming road input)."""
    idx = np.arange(sim.n)
    j = np.arange(sim.n_sub)
    t = sim.k.astype(float)[:, None] * sim.control_dt + j * sim.dt  # (N, n) [s]
    front = sim.start_m[:, None] + sim.speed[:, None] * t
    roads = [sp.road if sp is not None else None for sp in sim.specs]
    heights = preview_heights(sim.bank, roads, idx, front[..., None] + sim._ctrl_preview)
    speed = np.broadcast_to(sim.speed[:, None, None], (sim.n, sim.n_sub, 1))
    return np.concatenate((speed, heights), axis=2)
