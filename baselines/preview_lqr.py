"""``preview_lqr``: LQR + jet feedforward (``lqr_ff``) + road-preview feedforward, causal.

It uses only what a truck can measure: its sensors (Contract 1), the measured jet force and
pose (the static jet feedforward of :mod:`baselines.lqr`), a road preview of
``preview_length_m`` ahead of the front axle (e.g. a lidar) and, with ``wheelbase_preview``,
the front track's heights remembered until the middle and rear axles reach them, (a+b)/v and
(a+c)/v later.

**The law** (preview control, Tomizuka 1975; the same Riccati solution as ``lqr``). On the
augmented model z⁺ = A z + B u + E r_k of :func:`baselines.lqr.lqr_gain` (z = [x, ∫ attitude],
E = [B_r; 0] the road heights under the six wheels r_k), with P the DARE solution and
G = R + BᵀPB, the optimal control given the road r_k … r_{k+N} (and zero beyond) is

    u_k = −K z_k − Σ_{j=0..N} K_j r_{k+j},     K_j = G⁻¹ Bᵀ (A − BK)ᵀʲ P E.

K_j decays with the closed loop (≈ 1e-9 of its peak after ~2 s at 1 ms); it is cut at
:data:`GAIN_CUTOFF`. The jet feedforward stays lqr_ff's static one (the future jet is unknown).

**The road samples** (the env's preview interface: ``preview_distances_m`` ahead of the front
axle, then ``compute(meas, preview)``, preview (n, 1 + 2P) = [speed, left heights, right
heights], sampled for the front-axle position of the coming plant step). Wheel w at step
k + j meets the road at ρ = v·j·dt − o_w relative to the front axle now (o_w = 0, a+b, a+c).
A shift register per track keeps one sample per call, the farthest previewed height
(ρ = L): lag ℓ holds the road at L − ℓ·v·dt, so wheel w at k + j needs lag
ℓ = (L + o_w)/(v·dt) − j (linear between the two neighbouring lags, 2.8 mm apart at
10 km/h). At the first call after a reset the register is filled from the whole preview grid
(interpolated); what lies behind the front axle then is unknown and taken as zero, as is the
road beyond the preview. Without ``wheelbase_preview`` only lags with ρ ≥ 0 are used. The
register assumes the speed constant over (L + a + c)/v; when the measured speed changes it is
refilled from the preview grid (history lost). Below :data:`MIN_SPEED_M_S` the front wheels'
current heights are taken as held (the static sum of the front gains).

With ``preview_length_m = 0`` and no wheelbase preview it requests no preview and *is*
``lqr_ff`` (same forces to rounding; ``tests/test_preview_lqr.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from truck_env.physics.params import N_WHEELS, TruckParams
from truck_env.physics.plant import N_BODY, N_STATE, discretise
from truck_env.physics.sensors import I_ATTITUDE, I_JET_FORCE, I_POSE

from .gains import LQRGains, _scalar
from .lqr import LQRController

GAIN_CUTOFF = 1e-10
"""Preview gains K_j below this fraction of their largest entry are dropped [-]."""
MIN_SPEED_M_S = 0.01
"""Below this speed [m/s] the register would span > 600 m per second of delay: the front
wheels' current heights are taken as held instead."""
MAX_PREVIEW_M = 50.0


@dataclass(frozen=True)
class PreviewLQRGains(LQRGains):
    """lqr's weights (the LQR fields) plus the preview: its length, sample spacing and whether
    the middle and rear axles use the front track's remembered heights."""

    preview_length_m: float = 2.0
    """How far ahead of the front axle the road is measured [m]; 0 = none."""
    preview_spacing_m: float = 0.02
    """Spacing of the preview samples [m] (the random roads' grid step); must divide the
    length."""
    wheelbase_preview: bool = True
    """Middle and rear axles use the heights the front axle crossed (a+b)/v, (a+c)/v before."""

    def __post_init__(self) -> None:
        super().__post_init__()
        o = type(self).__name__
        object.__setattr__(self, "preview_length_m",
                           _scalar(o, "preview_length_m", self.preview_length_m, 0.0,
                                   MAX_PREVIEW_M, lo_open=False))
        object.__setattr__(self, "preview_spacing_m",
                           _scalar(o, "preview_spacing_m", self.preview_spacing_m, 0.0, 1.0))
        if not isinstance(self.wheelbase_preview, bool):
            raise TypeError(f"{o}.wheelbase_preview must be a bool, got "
                            f"{self.wheelbase_preview!r}")
        ratio = self.preview_length_m / self.preview_spacing_m
        if abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
            raise ValueError(f"{o}.preview_length_m = {self.preview_length_m!r} must be a whole "
                             f"multiple of preview_spacing_m = {self.preview_spacing_m!r}")

    @property
    def preview_distances_m(self) -> tuple[float, ...]:
        """Distances ahead of the front axle the controller asks for [m] (() = no preview)."""
        if self.preview_length_m == 0.0:
            return (0.0,) if self.wheelbase_preview else ()
        n = round(self.preview_length_m / self.preview_spacing_m)
        return tuple(self.preview_spacing_m * i for i in range(n + 1))


def preview_gains(params: TruckParams, dt_s: float, gains: LQRGains) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """(K_j (J, 6, 6) [N/m] for j = 0 … J−1 until they fall below GAIN_CUTOFF, K (6, 21)):
    the road-preview gains on the six wheels' road heights and the state gain, from the DARE
    of :func:`baselines.lqr.lqr_gain` (same augmented model and weights)."""
    plant = discretise(params, dt_s)
    n = N_STATE + N_BODY
    a = np.zeros((n, n))
    a[:N_STATE, :N_STATE] = plant.Ad
    a[N_STATE:, :N_BODY] = dt_s * np.eye(N_BODY)
    a[N_STATE:, N_STATE:] = np.eye(N_BODY)
    b = np.zeros((n, N_WHEELS))
    b[:N_STATE] = plant.Bd[:, :N_WHEELS]
    e = np.zeros((n, N_WHEELS))
    e[:N_STATE] = plant.Bd[:, N_WHEELS:2 * N_WHEELS]
    scales = np.concatenate([gains.attitude_scale, [gains.wheel_scale_m] * N_WHEELS,
                             gains.rate_scale, [gains.wheel_rate_scale_m_s] * N_WHEELS,
                             gains.integral_scale])
    q = np.diag(1.0 / scales**2)
    r = np.eye(N_WHEELS) / gains.force_scale_n**2
    p = solve_discrete_are(a, b, q, r)
    g_inv_bt = np.linalg.solve(r + b.T @ p @ b, b.T)
    k = g_inv_bt @ p @ a
    acl_t = (a - b @ k).T
    m = p @ e
    out = []
    peak = 0.0
    while True:
        kj = g_inv_bt @ m
        size = float(np.max(np.abs(kj)))
        peak = max(peak, size)
        if size < GAIN_CUTOFF * peak:
            break
        out.append(kj)
        m = acl_t @ m
    return np.array(out), k


@dataclass(frozen=True)
class _SpeedGains:
    """Feedforward on the register at one speed: u_ff = Σ over windows and both tracks t of
    register lags [lo, hi) of track t ``@ h[t]``, ``h`` of shape (2, hi − lo, 6) (laid out
    for two matrix products per window: einsum over the ~3,000 lags at 10 km/h was 4× slower)."""

    windows: tuple[tuple[int, int, np.ndarray], ...]
    n_lags: int
    n_fill: int  # lags filled from the preview grid at a (re)start


class PreviewLQRController(LQRController):
    """lqr_ff plus the road-preview feedforward (module docstring)."""

    def __init__(self, params: TruckParams, dt_s: float, n_envs: int = 1, *,
                 gains: PreviewLQRGains, name: str = "preview_lqr") -> None:
        if not isinstance(gains, PreviewLQRGains):
            raise TypeError(f"gains must be PreviewLQRGains, got {type(gains).__name__}")
        self._uses_preview = False
        super().__init__(params, dt_s, n_envs, gains=gains, feedforward=True, name=name)
        distances = gains.preview_distances_m
        self._uses_preview = bool(distances)
        if not self._uses_preview:
            return
        self.preview_distances_m: tuple[float, ...] = distances
        self._d = np.asarray(distances)
        self._p = len(distances)
        self._kj, _ = preview_gains(params, self.dt_s, gains)
        v = params.vehicle
        self._offsets = np.array([v.front_axle_m - x for x in v.wheel_x_m])  # 0, a+b, a+c
        self._static_front = self._kj[:, :, :2].sum(axis=0)  # (6, 2): held front heights
        self._by_speed: dict[float, _SpeedGains] = {}
        self._n_reg = 0
        self._reg = np.zeros((self.n_envs, 2, 0))
        self._pos = 0
        self._speed = np.full(self.n_envs, np.nan)
        self._groups: list[tuple[_SpeedGains, slice | np.ndarray, float, np.ndarray]] = []
        self._slow = np.zeros(0, dtype=np.intp)
        self.reset()

    # --------------------------------------------------------------- register and gains

    def _gains_at(self, speed: float) -> _SpeedGains:
        """The register gains at ``speed`` [m/s] (cached)."""
        got = self._by_speed.get(speed)
        if got is not None:
            return got
        step = speed * self.dt_s  # road travelled per call [m]
        length = float(self.gains.preview_length_m)
        n_j = self._kj.shape[0]
        lags, cols, wheels, js = [], [], [], []
        for w in range(N_WHEELS):
            lag = (length + self._offsets[w]) / step - np.arange(n_j)
            top = lag.max() if self.gains.wheelbase_preview else length / step
            ok = (lag >= 0.0) & (lag <= top + 1e-9)
            lags.append(lag[ok])
            js.append(np.flatnonzero(ok))
            wheels.append(np.full(ok.sum(), w))
            cols.append(np.full(ok.sum(), w % 2))  # left track for wheels 0, 2, 4
        lag, j, w, track = (np.concatenate(v) for v in (lags, js, wheels, cols))
        lo_i = np.floor(lag).astype(np.int64)
        frac = lag - lo_i
        n_lags = int(lo_i.max(initial=0)) + 2
        h = np.zeros((N_WHEELS, 2, n_lags))
        kw = self._kj[j, :, w]  # (m, 6): column w of K_j, one per (wheel, j)
        np.add.at(h, (slice(None), track, lo_i), (kw * (1.0 - frac)[:, None]).T)
        np.add.at(h, (slice(None), track, lo_i + 1), (kw * frac[:, None]).T)
        used = np.flatnonzero(np.any(h != 0.0, axis=(0, 1)))
        windows: list[tuple[int, int, np.ndarray]] = []
        if used.size:  # contiguous runs of used lags (one per axle, merged if they touch)
            breaks = np.flatnonzero(np.diff(used) > 1)
            starts = np.r_[used[0], used[breaks + 1]]
            stops = np.r_[used[breaks], used[-1]] + 1
            windows = [(int(a), int(b), np.ascontiguousarray(h[:, :, a:b].transpose(1, 2, 0)))
                       for a, b in zip(starts, stops, strict=True)]
        got = _SpeedGains(tuple(windows), n_lags, math.ceil(length / step) + 1)
        self._by_speed[speed] = got
        self._grow(max(n_lags, got.n_fill + 1))
        return got

    def _grow(self, n: int) -> None:
        """Make the register hold at least ``n`` lags (doubled ring: lag ℓ at pos + ℓ)."""
        if n <= self._n_reg:
            return
        new = np.zeros((self.n_envs, 2, 2 * n))
        old = self._window(0, self._n_reg)
        new[:, :, :self._n_reg] = old
        new[:, :, n:n + self._n_reg] = old
        self._reg, self._n_reg, self._pos = new, n, 0

    def _window(self, lo: int, hi: int) -> np.ndarray:
        return self._reg[:, :, self._pos + lo:self._pos + hi]

    def _push(self, far: np.ndarray) -> None:
        """Write the farthest previewed heights (n, 2) as the new lag 0."""
        self._pos = (self._pos - 1) % self._n_reg
        self._reg[:, :, self._pos] = far
        self._reg[:, :, self._pos + self._n_reg] = far

    def _fill(self, i: int, preview_row: np.ndarray, sg: _SpeedGains, step: float) -> None:
        """Restart truck i's register from the preview grid; everything else unknown (0)."""
        self._reg[i] = 0.0
        lag = np.arange(sg.n_fill)
        rho = np.clip(self.gains.preview_length_m - lag * step, 0.0, None)
        p = self._p
        for t in range(2):
            vals = np.interp(rho, self._d, preview_row[1 + t * p:1 + (t + 1) * p])
            idx = (self._pos + lag) % self._n_reg  # and its mirror one ring length on
            self._reg[i, t, idx] = vals
            self._reg[i, t, idx + self._n_reg] = vals

    def reset(self, mask: np.ndarray | None = None) -> None:
        super().reset(mask)
        if not getattr(self, "_uses_preview", False):
            return
        m = self._check_mask(mask)
        self._speed[slice(None) if m is None else m] = np.nan  # refill at the next call

    # ---------------------------------------------------------------------------- control

    def road_feedforward(self, preview: np.ndarray) -> np.ndarray:
        """(n, 6) [N]: −Σ_j K_j r_{k+j} from the register after taking in ``preview``."""
        p = self._p
        speed = preview[:, 0]
        steady = np.array_equal(speed, self._speed)  # False after a reset (NaN)
        if not steady:  # group the trucks by speed again (the register may grow first)
            slow = speed < MIN_SPEED_M_S
            groups = [(v, np.flatnonzero(speed == v)) for v in np.unique(speed[~slow]).tolist()]
            for v, _ in groups:
                self._gains_at(v)
            self._groups = [(self._by_speed[v], slice(None) if len(rows) == self.n_envs
                             else rows, v, rows) for v, rows in groups]
            self._slow = np.flatnonzero(slow)
        if self._n_reg:
            self._push(preview[:, [p, 2 * p]])
        u = np.zeros((self.n_envs, N_WHEELS))
        for sg, sel, v, rows in self._groups:
            if not steady:
                restart = ~(speed[rows] == self._speed[rows])  # NaN compares unequal
                for i in rows[restart].tolist():
                    self._fill(i, preview[i], sg, v * self.dt_s)
            for lo, hi, h in sg.windows:
                win = self._window(lo, hi)[sel]
                u[sel] -= win[:, 0] @ h[0] + win[:, 1] @ h[1]
        if self._slow.size:
            u[self._slow] = -preview[self._slow][:, [1, 1 + p]] @ self._static_front.T
        if not steady:
            self._speed = speed.copy()
        return u

    def compute(self, meas: np.ndarray, preview: np.ndarray | None = None) -> np.ndarray:
        """Desired forces (n, 6) [N]: lqr_ff's law plus the road feedforward, then the
        integrators advance unless a force exceeds the anti-windup limit."""
        if not self._uses_preview:
            return super().compute(meas)
        self._check_meas(meas)
        want = (self.n_envs, 1 + 2 * self._p)
        if preview is None or getattr(preview, "shape", None) != want:
            raise ValueError(f"{self.name}: needs the road preview of shape {want} "
                             f"(speed, left, right heights at preview_distances_m), got "
                             f"{getattr(preview, 'shape', preview)}; the env passes it as "
                             "compute(meas, preview)")
        u = meas @ self._kx_meas + self._xi @ self._kxi
        u += meas[:, I_JET_FORCE, None] * self._ff(meas[:, I_POSE])
        u += self.road_feedforward(np.asarray(preview, dtype=float))
        lim = self.gains.anti_windup_limit_n
        step = np.multiply(meas[:, I_ATTITUDE], self.dt_s)
        step[np.abs(u).max(axis=1) > lim] = 0.0  # conditional integration, as lqr
        self._xi += step
        return u
