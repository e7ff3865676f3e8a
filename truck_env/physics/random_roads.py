"""Seeded random roads: ISO 8608 (spectral synthesis) and filtered white noise.

Random roads are generated once, in the distance domain, on a spatial grid of spacing
``dx_m`` covering ``[-lead_in_m, length_m]`` (negative distances so that the rear wheels are on
the road when the front axle is at 0), cached, and evaluated by linear interpolation.
Asking for a distance outside the grid raises. Their two tracks come from one seed:
``tracks="independent"``, ``"identical"`` or ``"correlated"`` with
right = ρ·left + sqrt(1−ρ²)·independent (same PSD, correlation coefficient ρ); the left track
depends only on the seed and the spectrum, not on the track mode. They follow the road
protocol of :mod:`truck_env.physics.roads`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.signal import lfilter

from .roads import _check_choice
from .validation import _set_range, check_int

ISO8608_N0_CPM = 0.1
"""Reference spatial frequency n0 of ISO 8608 [cycle/m]."""

ISO8608_GD_N0_M3: dict[str, float] = {
    c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")
}
"""ISO 8608 classes A–H: geometric-mean displacement PSD Gd(n0) [m^3] (A 16e-6 ... H 262144e-6;
each class is 4× the previous)."""

WHITE_NOISE_CUTOFF_CPM = 0.011
"""Lower cut-off n00 of the classic filtered-white-noise road model [cycle/m]."""

TRACK_MODES = ("independent", "identical", "correlated")
MAX_GRID_POINTS = 50_000_000
"""Guard against accidental multi-GB grids (length_m / dx_m too large)."""



@dataclass(frozen=True, kw_only=True)
class _GriddedRandomRoad:
    """Common part of the seeded random roads: grid, track pairing, caching, evaluation."""

    length_m: float = 200.0
    """Road generated up to this distance [m]."""
    dx_m: float = 0.02
    """Grid spacing [m]: Nyquist 25 cycle/m, i.e. 5 samples per 0.1 m wavelength (10 cycle/m)."""
    lead_in_m: float = 10.0
    """Road also generated back to −lead_in_m [m]: covers the rear axle (a+c = 6.35 m for
    Table 1) when the front axle is at 0, with margin."""
    seed: int = 0
    tracks: str = "independent"
    """"independent", "identical" or "correlated" (then with ``correlation``)."""
    correlation: float = 0.0
    """ρ in [0, 1] between the tracks for ``tracks="correlated"``; must stay 0 otherwise."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _set_range(self, "length_m", 0.0, 1e7, lo_open=True)
        _set_range(self, "dx_m", 0.0, self._max_dx_m(), lo_open=True)
        _set_range(self, "lead_in_m", 0.0, 1e4)
        check_int(owner, "seed", self.seed, 0, 2**63 - 1)
        _check_choice(owner, "tracks", self.tracks, TRACK_MODES)
        if self.tracks == "correlated":
            _set_range(self, "correlation", 0.0, 1.0)
        elif self.correlation != 0.0:
            raise ValueError(f"{owner}.correlation = {self.correlation!r} is only used with "
                             f"tracks='correlated' (got tracks={self.tracks!r}); allowed: 0.0")
        n = self.n_points
        if n > MAX_GRID_POINTS:
            raise ValueError(f"{owner}: (length_m + lead_in_m)/dx_m gives {n} grid points; "
                             f"allowed at most {MAX_GRID_POINTS}")

    def _max_dx_m(self) -> float:
        return 0.05

    def _track(self, rng: np.random.Generator) -> np.ndarray:
        """One track's (n_points,) grid heights [m] from ``rng``; each subclass defines it."""
        raise NotImplementedError(f"{type(self).__name__} must define _track")

    @property
    def n_points(self) -> int:
        """Number of grid points covering [−lead_in_m, length_m]."""
        return math.ceil((self.length_m + self.lead_in_m) / self.dx_m - 1e-9) + 1

    @property
    def distance_range_m(self) -> tuple[float, float]:
        """Smallest and largest distance the road is defined at [m]."""
        return -self.lead_in_m, -self.lead_in_m + (self.n_points - 1) * self.dx_m

    @property
    def rho(self) -> float:
        """Correlation coefficient between the tracks implied by ``tracks``."""
        return {"independent": 0.0, "identical": 1.0}.get(self.tracks, float(self.correlation))

    @cached_property
    def _tracks_m(self) -> np.ndarray:
        """(2, n_points) [left; right] grid heights [m], contiguous per track, read-only."""
        seq_left, seq_other = np.random.SeedSequence(int(self.seed)).spawn(2)
        left = self._track(np.random.default_rng(seq_left))
        rho = self.rho
        if rho == 1.0:
            right = left
        else:
            other = self._track(np.random.default_rng(seq_other))
            # right = ρ·left + sqrt(1−ρ²)·independent: same PSD, correlation coefficient ρ.
            right = rho * left + math.sqrt(1.0 - rho * rho) * other
        z = np.stack([left, right])
        z.flags.writeable = False
        return z

    @property
    def grid_heights_m(self) -> np.ndarray:
        """(n_points, 2) [left, right] heights on the grid [m] (read-only, generated once)."""
        return self._tracks_m.T

    @property
    def grid_distance_m(self) -> np.ndarray:
        """(n_points,) grid distances [m]."""
        return -self.lead_in_m + self.dx_m * np.arange(self.n_points)

    def heights_m(self, distance_m: np.ndarray) -> np.ndarray:
        """[left, right] heights [m] at ``distance_m`` [m], linear between grid points."""
        d = np.asarray(distance_m, dtype=float)
        lo, hi = self.distance_range_m
        if d.size and not (d.min() >= lo and d.max() <= hi):  # NaN fails the test too
            raise ValueError(
                f"{type(self).__name__}.heights_m: distance_m in [{d.min()!r}, {d.max()!r}] m "
                f"is outside the generated road [{lo!r}, {hi!r}] m; increase length_m "
                f"or lead_in_m")
        u = (d - lo) / self.dx_m
        i = np.minimum(u.astype(np.intp), self.n_points - 2)  # u >= 0: truncation = floor
        f = u - i
        out = np.empty((*d.shape, 2))
        for k, track in enumerate(self._tracks_m):  # take() on a contiguous track: 2x faster
            out[..., k] = track.take(i) * (1.0 - f) + track.take(i + 1) * f
        return out


@dataclass(frozen=True, kw_only=True)
class ISO8608Road(_GriddedRandomRoad):
    """ISO 8608 random road of class A–H by spectral synthesis (sum of harmonics).

    Gd(n) = Gd(n0)·(n/n0)^(−w), n0 = 0.1 cycle/m, w = ``waviness`` (2 per ISO 8608), one-sided
    [m^3]. The grid (n_points, period L = n_points·dx_m) carries harmonics at n_k = k/L for
    every n_k in [min_frequency_cpm, max_frequency_cpm] (default 0.01–10 cycle/m; the lowest
    line present is max(min_frequency_cpm, 1/L)), each with the deterministic amplitude
    A_k = sqrt(2·Gd(n_k)·Δn), Δn = 1/L, and a seeded random phase uniform in [0, 2π),
    summed exactly by one inverse FFT.

    Random phases rather than random (Rayleigh) amplitudes: every realisation then has exactly
    the class PSD at every line and exactly the class rms over the band, so roads of one class
    differ only in phase, tests can be tight, and with hundreds of lines the heights are still
    Gaussian to a good approximation (central limit theorem). Correlated right tracks
    (ρ·left + sqrt(1−ρ²)·independent) have random line amplitudes with the class PSD in
    expectation. ``gd_n0_m3``, when given, replaces the class value (roads between classes).
    """

    roughness_class: str = "C"
    gd_n0_m3: float | None = None
    waviness: float = 2.0
    min_frequency_cpm: float = 0.01
    max_frequency_cpm: float = 10.0

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        _check_choice(owner, "roughness_class", self.roughness_class,
                      tuple(ISO8608_GD_N0_M3))
        if self.gd_n0_m3 is not None:
            _set_range(self, "gd_n0_m3", 0.0, 1.0)
        _set_range(self, "waviness", 1.0, 4.0)
        nyquist_cpm = 0.5 / self.dx_m
        _set_range(self, "max_frequency_cpm", 0.0, nyquist_cpm,
                     lo_open=True, hi_open=True)
        _set_range(self, "min_frequency_cpm", 0.0,
                     self.max_frequency_cpm, lo_open=True, hi_open=True)

    def _max_dx_m(self) -> float:
        return 0.5  # the real limit is max_frequency_cpm < 0.5/dx_m, checked above

    @property
    def gd_n0_effective_m3(self) -> float:
        """Gd(n0) used [m^3]: ``gd_n0_m3`` if given, else the class value."""
        if self.gd_n0_m3 is not None:
            return float(self.gd_n0_m3)
        return ISO8608_GD_N0_M3[self.roughness_class]

    def psd_m3(self, frequency_cpm: np.ndarray) -> np.ndarray:
        """Target one-sided displacement PSD Gd(n) [m^3] at spatial frequencies [cycle/m]."""
        n = np.asarray(frequency_cpm, dtype=float)
        return self.gd_n0_effective_m3 * (n / ISO8608_N0_CPM) ** (-self.waviness)

    @property
    def line_frequencies_cpm(self) -> np.ndarray:
        """Spatial frequencies of the synthesised harmonics [cycle/m]."""
        n = self.n_points
        k = np.arange(1, (n + 1) // 2)  # strictly below Nyquist
        freq = k / (n * self.dx_m)
        return freq[(freq >= self.min_frequency_cpm) & (freq <= self.max_frequency_cpm)]

    def _track(self, rng: np.random.Generator) -> np.ndarray:
        n = self.n_points
        freq = self.line_frequencies_cpm
        k = np.rint(freq * n * self.dx_m).astype(np.intp)
        amp = np.sqrt(2.0 * self.psd_m3(freq) / (n * self.dx_m))
        phase = rng.uniform(0.0, 2 * math.pi, size=freq.size)
        spec = np.zeros(n // 2 + 1, dtype=complex)
        # irfft(X)[j] = sum_k A_k cos(2π k j/n + φ_k) for X_k = (n/2)·A_k·e^{iφ_k}, 0 < k < n/2.
        spec[k] = 0.5 * n * amp * np.exp(1j * phase)
        return np.fft.irfft(spec, n)


@dataclass(frozen=True, kw_only=True)
class WhiteNoiseRoad(_GriddedRandomRoad):
    """The paper's "random white noise" road (Fig. 4): the classic filtered-white-noise model.

    White noise w(x) shaped in the distance domain by a first-order filter with lower cut-off
    n00 = ``cutoff_frequency_cpm`` (0.011 cycle/m):  dz/dx = −2π·n00·z + q·w(x). This is an
    Ornstein–Uhlenbeck process with one-sided PSD

        G(n) = Gd(n0)·n0² / (n² + n00²)   [m^3],  n0 = 0.1 cycle/m,

    i.e. ISO 8608's w = 2 slope above n00 and flat below, and variance
    σ² = ∫0^∞ G dn = π·Gd(n0)·n0² / (2·n00). It is generated by the exact discretisation on
    the grid, z_{k+1} = e^{−2π·n00·dx}·z_k + σ·sqrt(1 − e^{−4π·n00·dx})·ε_k, ε_k ~ N(0, 1),
    started in the stationary distribution z_0 ~ N(0, σ²): Gaussian, seeded, independent of
    any time step (in time at speed v it is the familiar ż = −2π·n00·v·z + 2π·n0·sqrt(Gd·v)·w).

    Roughness: ISO 8608 ``roughness_class`` (default "C", an average road: σ ≈ 19 mm; the
    paper gives no amplitude), or ``gd_n0_m3``, or the rms elevation ``rms_m`` (at most one of
    the last two; either replaces the class). ``dx_m`` ≤ 0.05 m keeps the grid's Nyquist
    frequency at or above 10 cycle/m.
    """

    roughness_class: str = "C"
    gd_n0_m3: float | None = None
    rms_m: float | None = None
    cutoff_frequency_cpm: float = WHITE_NOISE_CUTOFF_CPM

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = type(self).__name__
        _check_choice(owner, "roughness_class", self.roughness_class,
                      tuple(ISO8608_GD_N0_M3))
        if self.gd_n0_m3 is not None and self.rms_m is not None:
            raise ValueError(f"{owner}: give at most one of gd_n0_m3 = {self.gd_n0_m3!r} and "
                             f"rms_m = {self.rms_m!r}")
        if self.gd_n0_m3 is not None:
            _set_range(self, "gd_n0_m3", 0.0, 1.0)
        if self.rms_m is not None:
            _set_range(self, "rms_m", 0.0, 1.0)
        _set_range(self, "cutoff_frequency_cpm", 0.0, 1.0,
                     lo_open=True)

    @property
    def gd_n0_effective_m3(self) -> float:
        """Gd(n0) of the PSD [m^3] (from the class, ``gd_n0_m3`` or ``rms_m``)."""
        if self.rms_m is not None:
            return (2.0 * self.cutoff_frequency_cpm * self.rms_m**2
                    / (math.pi * ISO8608_N0_CPM**2))
        if self.gd_n0_m3 is not None:
            return float(self.gd_n0_m3)
        return ISO8608_GD_N0_M3[self.roughness_class]

    @property
    def rms_effective_m(self) -> float:
        """Stationary rms elevation σ = sqrt(π·Gd(n0)·n0²/(2·n00)) [m]."""
        return math.sqrt(math.pi * self.gd_n0_effective_m3 * ISO8608_N0_CPM**2
                         / (2.0 * self.cutoff_frequency_cpm))

    def psd_m3(self, frequency_cpm: np.ndarray) -> np.ndarray:
        """One-sided PSD of the filter output G(n) = Gd(n0)·n0²/(n² + n00²) [m^3]."""
        n = np.asarray(frequency_cpm, dtype=float)
        return (self.gd_n0_effective_m3 * ISO8608_N0_CPM**2
                / (n**2 + self.cutoff_frequency_cpm**2))

    def _track(self, rng: np.random.Generator) -> np.ndarray:
        sigma = self.rms_effective_m
        decay = math.exp(-2 * math.pi * self.cutoff_frequency_cpm * self.dx_m)
        eps = rng.standard_normal(self.n_points)
        z0 = sigma * eps[0]
        gain = sigma * math.sqrt(1.0 - decay * decay)
        rest = lfilter([gain], [1.0, -decay], eps[1:], zi=[decay * z0])[0]
        return np.concatenate([[z0], rest])


__all__ = ["ISO8608_GD_N0_M3", "ISO8608_N0_CPM", "MAX_GRID_POINTS", "TRACK_MODES",
           "WHITE_NOISE_CUTOFF_CPM", "ISO8608Road", "WhiteNoiseRoad"]
