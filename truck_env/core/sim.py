"""Batched simulation core: N trucks stepped together with array operations, no Gymnasium.

The single env is this core at N = 1; the vector env is this core at N = num_envs, so the two
give the same trajectories by construction. The core composes the physics modules and holds
no physics of its own:

* plant + actuator lag + sensors + tyre loads + reward features + limit margins: ONE fused
  matrix product per control step (:mod:`truck_env.core.fused`), or one per plant step when a base
  controller runs at the plant rate (Contract 2); from ``LEAN_MIN_ENVS`` trucks on only the
  state and linear-measurement columns, :mod:`truck_env.core.lean` completing the row;
* road heights under the wheels (:mod:`truck_env.physics.roads`) on the plant-step grid, the flow
  and pose profiles and the jet's generalised force (:mod:`truck_env.physics.spray`) on the
  control-step grid, precomputed for all trucks together (:mod:`truck_env.core.refill`) in chunks of
  ``chunk_steps`` control steps (default :func:`truck_env.core.steps.auto_chunk_steps`). Memory,
  float64: the chunk ``chunk_steps·N·(6n + 17)`` (+ 31 with noise, + 2P with preview), 48 · 4096 ·
  77 · 8 B ≈ 121 MB at N = 4096, n = 10; the random roads' grids ``N·2·n_points``, ≈ 150 MB at
  N = 4096 for ``paper_random`` (2,340 points per track). Gridded roads are sampled by
  uniform-grid index arithmetic (``RoadBank.plant_grid``). Opt-in
  ``road_sampling="control_linear"``: the road is sampled at the control-step boundaries
  only and taken linear in time in between, folded exactly into the control map
  (``fused.linear_road_fold``; 2 samples per wheel and step instead of n, a smaller product);
  with a base controller the plant-rate samples are interpolated from the same two;
* reward terms, limit margins and the scaled reading from the output rows in one compiled
  pass (:func:`truck_env.core.one_row.finish_rows`), termination codes from the margins;
* with a base controller, imperfect sensors or unilateral tyres, n plant-rate products per
  control step (:mod:`truck_env.core.sim_plant`), or the controller's own compiled loop over
  them (Contract 2's ``run_linear_loop``, or without a controller, with unilateral tyres or
  imperfect sensors, the core's :mod:`truck_env.core.plant_loop`; ``TruckSim.linear_loop``);
  resets in :mod:`truck_env.core.sim_reset`, refills in :mod:`truck_env.core.sim_fill`, info
  dicts in :mod:`truck_env.core.sim_info`;
* the single env (N = 1, wide product) steps through :mod:`truck_env.core.sim_one`: the same maps
  with one 1-D product and the small derived quantities in compiled calls (not with sensor
  errors, a controller that reads the road preview, or unilateral tyres without a compiled
  loop: the batched path).

Time grid: control step k covers t ∈ [kT, (k+1)T); plant sub-step j samples the road at
t = kT + j·dt (default; ``control_linear``: (1 − j/n)·z(kT) + (j/n)·z((k+1)T));
flow, pose and jet force are sampled at t = kT and held over the control step
(zero-order hold at the control rate). Values reported after the step are at t = (k+1)T,
including the measured flow, jet force and pose (the next step's held values); the road
height reported with them is the sample held over the last plant step (the input the plant
saw). A base controller sees, after each plant step, the held values, and at the end of the
control step the new ones, exactly what the observation then reports.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..physics.actuator import ActuatorParams
from ..physics.params import N_WHEELS, TruckParams
from ..physics.plant import N_JET
from ..physics.sensor_errors import IDEAL, SensorErrors
from ..physics.sensors import MEAS_SCALE, N_MEAS
from ..physics.tyre_contact import check_tyre_contact
from ..physics.validation import check_int
from .checks import non_finite_state
from .fused import N_SIG, ROAD_SAMPLINGS, Layout, OutputSpec, PlantMaps
from .lean import LEAN_MIN_ENVS, LeanCompleter, narrow_maps
from .observation import ObservationConfig
from .one_row import finish_rows
from .parts import run_split
from .refill import JetPlan, RoadBank
from .reward import REWARD_TERMS, RewardWeights
from .sensor_chain import SensorChain
from .sim_fill import fill_many, preview, signals
from .sim_info import info_batch, info_row
from .sim_one import OneTruck
from .sim_plant import (
    control_product,
    loop_reads_sensors,
    loop_rows,
    loops_its_own_law,
    substeps,
)
from .sim_reset import reset_trucks
from .spec import EpisodeSpec
from .steps import (
    MAX_CHUNK_STEPS,
    chunk_steps_for,
    plant_steps_per_control,
)
from .termination import TERMINATIONS, TerminationLimits, codes_from_margins

__all__ = ["TruckSim"]


class TruckSim:
    """N trucks, one episode spec each, advanced one control step at a time.

    After :meth:`reset_trucks` or :meth:`step`, ``out`` (N, ·) holds the fused outputs (a
    fresh array every step, never written afterwards), ``obs`` the observations, ``terms``
    the reward terms and reward, ``code`` the termination codes. ``single=True`` (the single
    env, N = 1) adds the fast path :mod:`truck_env.core.sim_one` (``self.one``).
    """

    def __init__(self, params: TruckParams, n_envs: int, control_dt_s: float,
                 actuator: ActuatorParams, reward: RewardWeights, limits: TerminationLimits,
                 obs_config: ObservationConfig, controller: Any = None,
                 per_truck_plant: bool = False, chunk_steps: int | None = None,
                 max_episode_steps: int | None = None, lean: bool | None = None,
                 road_sampling: str = "plant", single: bool = False,
                 sensors: SensorErrors = IDEAL, max_delay_steps: int = 0,
                 lag_states: bool = False, tyre_contact: str = "bilateral") -> None:
        self.params, self.n = params, int(n_envs)
        self.dt = params.sim.plant_dt_s
        self.n_sub = plant_steps_per_control(control_dt_s, self.dt)
        self.control_dt = self.n_sub * self.dt
        if road_sampling not in ROAD_SAMPLINGS:
            raise ValueError(f"road_sampling = {road_sampling!r}; allowed: {ROAD_SAMPLINGS}")
        self.road_sampling = road_sampling
        self.road_linear = road_sampling == "control_linear"
        # road samples per wheel in a control step's input: every plant step, or 2 boundaries
        self.n_road = 2 if self.road_linear else self.n_sub
        self.actuator, self.limits, self.obs_config = actuator, limits, obs_config
        self.controller = controller
        self.max_episode_steps = max_episode_steps
        if chunk_steps is not None:
            check_int("", "chunk_steps", chunk_steps, 1, MAX_CHUNK_STEPS)
        self.lim = actuator.force_limit_n
        self.spec = OutputSpec(self.lim, params.vehicle.stroke_limit_m, reward, limits)
        self.lagged = actuator.has_lag or lag_states  # the 24-state layout (lag per truck)
        self.nominal = self._build([1.0], [actuator.lag_s]).truck(0)
        n, s = self.n, self.nominal.n_states
        self.s = s
        self.lay_c, self.lay_p, self.lay_r = (Layout(s, self.n_road, with_now=True),
                                              Layout(s, 1, True), Layout(s, 1))
        self.k_chunk = chunk_steps_for(chunk_steps, self.n, self._floats_per_step(
            single and self.n == 1, controller is not None, obs_config.n_preview))
        self._neg_w = -reward.weights  # reward = Σ neg_w · term (one_row.row_terms)
        # unilateral tyres: a wheel may leave the road, so a lifted wheel ends nothing
        self.unilateral = check_tyre_contact(tyre_contact) == "unilateral"
        self._kt = np.asarray(params.vehicle.tyre_stiffness_n_per_m, dtype=float)
        self._enabled = np.array([c in limits.enabled and not (self.unilateral and
                                                               c == "wheel_lift")
                                  for c in TERMINATIONS[1:]])
        self.per_truck = False
        # a compiled loop: a controller's own, or the core's (no controller, not fused)
        own_law = loops_its_own_law(controller) and not getattr(controller,
                                                                "preview_distances_m", ())
        exact = sensors.ideal and not max_delay_steps
        reads = exact or loop_reads_sensors(controller)
        self._linear_loop = ((own_law and reads)
                             or (controller is None and (self.unilateral or not exact)))
        self.lean = self.n >= LEAN_MIN_ENVS if lean is None else bool(lean)
        self.completer = LeanCompleter(self.lay_c, self.spec, self._kt)
        self._col_now = N_JET + N_WHEELS * self.n_road  # ext column of [sig(k) | 1]
        self._w_ctrl, self._w_plant = self._narrow(self.nominal)
        self.static_tyre = np.repeat(self._static(self.nominal)[None], n, axis=0)
        if per_truck_plant:
            self._make_per_truck()
        # chunked, precomputed inputs, slot-major (one slab per step):
        # [w(k) | road (n samples) | sig(k) | 1 | sig(k+1) | 1], sig = jet, flow, pose
        k = self.k_chunk
        self.ext_buf = np.zeros((k, n, self.lay_c.n_in - self.lay_c.ext.start))
        self.ext_buf[..., self._col_now + N_SIG] = 1.0
        self.ext_buf[..., -1] = 1.0
        n_prev = obs_config.n_preview
        self.prev_buf = np.zeros((k, n, 2 * n_prev)) if n_prev else None
        # sensors with errors: one reading per plant instant for every consumer; without them
        # the true measurement is the reading (and the fused and single-truck paths apply)
        self.sensors = (SensorChain(n, sensors, max_delay_steps)
                        if not sensors.ideal or max_delay_steps > 0 else None)
        self.seen = np.zeros((n, N_MEAS))  # the latest reading (sensors only)
        self._zero_base = np.zeros((n, N_WHEELS))
        self._ctrl_preview = np.asarray(getattr(controller, "preview_distances_m", ()) or (),
                                        dtype=float)
        self.p = 0  # slot of the step about to run, shared by all trucks
        self.out = np.zeros((n, self.lay_c.n_out))
        self.terms = np.zeros((n, len(REWARD_TERMS) + 1))
        self._top = np.zeros(n)  # each row's largest limit margin (finish_rows)
        self.code = np.zeros(n, dtype=np.int64)
        self.n_clipped = np.zeros(n, dtype=np.int64)
        self.t = 0  # control steps since construction (shared clock)
        self.k0 = np.zeros(n, dtype=np.int64)  # value of t at each truck's reset
        self.n_steps = np.ones(n, dtype=np.int64)
        self.specs: list[EpisodeSpec | None] = [None] * n
        self._arms: list[np.ndarray | None] = [None] * n
        self.bank = RoadBank(n)
        self._jet_plan: JetPlan | None = None
        vehicle = params.vehicle
        self._offsets = np.array([x - vehicle.front_axle_m for x in vehicle.wheel_x_m])
        self._gridded = np.zeros(n, dtype=bool)
        self.start_m = np.zeros(n)
        self.speed = np.zeros(n)
        self.obs = np.zeros((n, obs_config.size), dtype=np.float32)
        self._col_base = N_MEAS
        self._col_prev = N_MEAS + (N_WHEELS if obs_config.include_base_force else 0)
        # precomputed slices and views of the hot path
        lay = self.lay_c
        self._sl_meas, self._sl_feat, self._sl_margin = lay.meas, lay.feat, lay.margin
        self._sl_tyre, self._sl_road, self._sl_base = lay.tyre, lay.road_last, lay.base
        last = lay.road(self.n_road - 1).start - lay.ext.start
        self._sl_road_ext = slice(last, last + N_WHEELS)
        self._sl_road0_ext = slice(N_JET, N_JET + N_WHEELS)
        self._any_code = False
        self._any_clipped = False
        self._make_views()
        # the single env's fast path (truck_env.core.sim_one): N = 1 with the wide product
        # (unilateral tyres only through a compiled loop, the controller's or the core's,
        # which handles the contact)
        fast = self.sensors is None and not self._ctrl_preview.size and \
            (not self.unilateral or self._linear_loop)
        self._loop_rows = loop_rows(self)
        self.one = OneTruck(self) if single and self.n == 1 and not self.lean and fast else None
        self._last_terms: list[float] = [0.0] * (len(REWARD_TERMS) + 1)

    def _floats_per_step(self, single: bool, controlled: bool, n_preview: int) -> int:
        """Floats per truck and control step of the chunk's buffers (steps.chunk_steps_for):
        the inputs and preview, and the single env's per-slot products (truck_env.core.sim_one)."""
        lay = self.lay_c
        n = lay.n_in - lay.ext.start + 2 * n_preview
        if single:
            n += lay.n_out + N_MEAS if not controlled else self.n_sub * lay.n_out
        return n

    _VIEWS = ("_obs_meas", "_obs_base", "_obs_prev", "_obs_scaled", "_obs_rows")

    def _make_views(self) -> None:
        """Views of the observation buffer the hot path writes into (rebuilt after pickling,
        which would turn views into copies)."""
        self._obs_meas = self.obs[:, :N_MEAS]
        self._obs_base = (self.obs[:, N_MEAS:N_MEAS + N_WHEELS]
                          if self.obs_config.include_base_force else None)
        self._obs_prev = self.obs[:, self._col_prev:] if self.obs_config.n_preview else None
        scaled = self.obs[:, :N_MEAS + N_WHEELS * (self._obs_base is not None)]
        self._obs_scaled = scaled[0]
        # the batched step's scaled reading and base force (none: the sensors' reading)
        self._obs_rows = scaled if self.sensors is None else self.obs[:, :0]

    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in self._VIEWS}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._make_views()

    def _build(self, mass_scales: list[float], lags_s: list[float]) -> PlantMaps:
        return PlantMaps.build_many(self.params, self.n_sub, self.spec, mass_scales, lags_s,
                                    self.road_sampling, lagged=self.lagged)

    def _narrow(self, maps: PlantMaps) -> tuple[np.ndarray, np.ndarray]:
        """The maps the hot path multiplies by: all columns, or [x⁺ | linear meas] (lean)."""
        if not self.lean:
            return maps.w_control, maps.w_plant
        return narrow_maps(maps.w_control, maps.w_plant, self.lay_p,
                           self.s + N_WHEELS + self._col_now)

    def _static(self, maps: PlantMaps) -> np.ndarray:
        """Static tyre loads [N]: the constant row of the tyre columns."""
        return maps.w_control[..., -1, self.lay_c.tyre]

    def _make_per_truck(self) -> None:
        """Mass randomisation: from now on every truck has its own matrices."""
        if not self.per_truck:
            # the control map only without a base controller (the only path that reads it)
            if self.controller is None:
                self._w_ctrl = np.repeat(self._w_ctrl[None], self.n, axis=0)
            self._w_plant = np.repeat(self._w_plant[None], self.n, axis=0)
            self.per_truck = True

    # ------------------------------------------------------------------------------ resets

    def reset_trucks(self, idx: np.ndarray, specs: list[EpisodeSpec]) -> None:
        """Start new episodes for trucks ``idx`` at rest in the static equilibrium for the road
        under the wheels and the initial jet (:func:`truck_env.core.sim_reset.reset_trucks`)."""
        reset_trucks(self, idx, specs)

    def _signals(self, idx: np.ndarray, t_s: np.ndarray, everyone: bool = False
                 ) -> np.ndarray:
        return signals(self, idx, t_s, everyone)

    def _preview(self, idx: np.ndarray, t_s: np.ndarray) -> np.ndarray:
        return preview(self, idx, t_s)

    def _fill_many(self, idx: np.ndarray, slot0: int, k_start: np.ndarray) -> None:
        """Precompute trucks' inputs for steps k_start… into slots slot0… (sim_fill)."""
        fill_many(self, idx, slot0, k_start)

    # -------------------------------------------------------------------------------- step

    def step(self, action: np.ndarray, clipped: bool = True) -> None:
        """Advance every truck one control step. ``action`` (N, 6) must be finite (the
        caller checks); ``clipped=False`` promises it is already inside [-1, 1].

        Hot path: one fused product and a handful of array operations, whatever N; Python
        loops over trucks only in refills of noise and in resets.
        """
        if self.p == self.k_chunk:
            self._fill_many(np.arange(self.n), 0, self.k)
            self.p = 0
        p = self.p
        a = action
        if clipped:
            np.sum(np.abs(a) > 1.0, axis=1, out=self.n_clipped)
            a = np.clip(a, -1.0, 1.0)
        elif self._any_clipped:
            self.n_clipped[:] = 0
        self._any_clipped = clipped
        ext = self.ext_buf[p]
        if self.controller is None and self.sensors is None and not self.unilateral:
            out = control_product(self, a, ext)
        else:
            out = substeps(self, a, ext)
        self.out = out
        # the reward terms, each row's largest margin and (exact sensors) the scaled reading
        # and base force, in one pass over the rows
        run_split(finish_rows, self.n, out, self._sl_feat.start, self._neg_w,
                  self._sl_margin.start, self.terms, self._top, self._sl_meas.start,
                  MEAS_SCALE, self._obs_rows, self._sl_base.start, self.lim)
        if not self._top.max() < 0.0:  # a crossed limit, or NaN
            self._codes(out[:, self._sl_margin])
            self._any_code = True
        elif self._any_code:
            self.code[:] = 0
            self._any_code = False
        self.t += 1
        self.p = p + 1
        if self.sensors is not None:
            np.divide(self.seen, MEAS_SCALE, out=self._obs_meas)
            if self._obs_base is not None:
                np.divide(out[:, self._sl_base], self.lim, out=self._obs_base)
        if self.prev_buf is not None:
            np.divide(self.prev_buf[p], self.obs_config.preview_scale_m, out=self._obs_prev)

    def _codes(self, margin: np.ndarray) -> None:
        """Termination codes from the limit margins (called only if some margin >= 0 or is
        NaN: a non-finite state makes its margins or its reward non-finite,
        NonFiniteError)."""
        # (the single env checks its reward itself: its sim.terms are written at resets)
        finite = np.isfinite(margin).all(axis=1) & np.isfinite(self.terms[:, -1])
        if not finite.all():
            raise non_finite_state(np.flatnonzero(~finite), f"at env step {self.t}")
        codes_from_margins(margin, self._enabled, self.code)

    # ------------------------------------------------------------------------------ status

    @property
    def x(self) -> np.ndarray:
        return self.out[:, :self.s]

    @property
    def meas(self) -> np.ndarray:
        return self.out[:, self._sl_meas]

    @property
    def tyre(self) -> np.ndarray:
        return self.out[:, self._sl_tyre]

    @property
    def road_last(self) -> np.ndarray:
        return self.out[:, self._sl_road]

    @property
    def base(self) -> np.ndarray:
        return self.out[:, self._sl_base]

    @property
    def linear_loop(self) -> bool:
        """Whether a compiled loop takes the control steps: the controller's (Contract 2's
        ``run_linear_loop``; with sensor errors only one that reads them) or, without a
        controller, the core's plant loop (:mod:`truck_env.core.plant_loop`, with unilateral
        tyres or sensor errors); decided at construction, with the map width and fast
        paths."""
        return self._linear_loop

    @property
    def k(self) -> np.ndarray:
        """Control steps since each truck's reset."""
        return self.t - self.k0

    @property
    def reward(self) -> np.ndarray:
        return self.terms[:, -1]

    @property
    def terminated(self) -> np.ndarray:
        return self.code > 0

    @property
    def truncated(self) -> np.ndarray:
        k = self.k
        trunc = k >= self.n_steps
        if self.max_episode_steps is not None:
            trunc |= k >= self.max_episode_steps
        return trunc & (self.code == 0)

    # -------------------------------------------------------------------------------- info

    def info_batch(self) -> dict[str, Any]:
        """Contract 4 for every truck: arrays (N, ...) in SI units, all fresh copies."""
        return info_batch(self)

    def info_one(self, i: int = 0) -> dict[str, Any]:
        """Contract 4 for truck i: Python floats and (6,)/(4,) arrays (fresh copies)."""
        return info_row(self, i)
