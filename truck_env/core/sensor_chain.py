"""The batched core's sensors: one measured value per plant instant, for every consumer.

:class:`SensorChain` turns the true measurement rows (N, 31) of each plant instant into the
measured ones (:mod:`truck_env.physics.sensor_errors`): per truck a bias drawn at reset, noise from
the truck's episode generator, a delay line, quantisation. Each plant instant is read exactly
once: by :meth:`SensorChain.read` on the plant-rate path, or inside a compiled loop
(:meth:`SensorChain.take` hands it the noise, :func:`sense_block` reads); the core hands that
one reading to the base controller and, at the end of a control step, to the observation
(which is therefore the reading the controller gets first in the next control step).

Determinism: each truck's draws come from its own generator in a fixed order (bias, then the
noise of its plant instants in time order), in blocks whose boundaries do not change the
values, so a truck's readings do not depend on the other trucks (single = vector env).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ..physics.params import N_WHEELS
from ..physics.sensor_errors import SensorErrors, quantize
from ..physics.sensors import N_LINEAR, N_MEAS

NOISE_BUDGET_FLOATS = 8_000_000
"""Noise samples kept ahead for all trucks together (64 MB of float64)."""
_NO_QUANTIZATION = np.zeros(0)
"""``_read``'s resolutions without quantisation (numba takes no None)."""


class SensorArgs(NamedTuple):
    """A compiled loop's sensor arrays (:meth:`SensorChain.loop_args`; numba takes the
    named tuple as it is)."""

    noise: np.ndarray
    """The noise rows of the step's plant instants (n, N, 31)."""
    bias: np.ndarray
    """(N, 31) [SI]."""
    std: np.ndarray
    """Noise standard deviations (N, 31) [SI]."""
    line: np.ndarray
    """The delay line (N, L, 31), written by the loop."""
    delay: np.ndarray
    """Delays (N,) [plant steps]."""
    q: np.ndarray
    """Resolutions (31,), or (0,) without quantisation."""
    seen: np.ndarray
    """The last instant's reading (N, 31), written by the loop."""
    sig_now: np.ndarray
    """The signals held until the step's last instant (N, 6) [jet force, flow, pose]."""


LoopSensors = tuple[SensorArgs, int]
"""SensorArgs and the line's newest slot before the step."""
NO_SENSORS: LoopSensors = (SensorArgs(np.zeros((0, 0, N_MEAS)), np.zeros((0, N_MEAS)),
                                      np.zeros((0, N_MEAS)), np.zeros((0, 0, N_MEAS)),
                                      np.zeros(0, dtype=np.intp), np.zeros(0),
                                      np.zeros((0, N_MEAS)),
                                      np.zeros((0, N_MEAS - N_LINEAR - N_WHEELS))), 0)
"""Exact sensors: empty arrays of the same types (one compiled loop for both)."""


class SensorChain:
    """Measured rows for N trucks; per-truck error scales and delays set at each reset."""

    def __init__(self, n_envs: int, errors: SensorErrors, max_delay_steps: int,
                 block: int | None = None) -> None:
        self.n, self.errors = int(n_envs), errors
        zero = np.zeros(N_MEAS)
        self._noise_std0 = zero if errors.noise_std is None else np.asarray(errors.noise_std)
        self._bias_std0 = zero if errors.bias_std is None else np.asarray(errors.bias_std)
        self._q = None if errors.quantization is None else np.asarray(errors.quantization)
        self.noise_std = np.zeros((self.n, N_MEAS))
        self.bias = np.zeros((self.n, N_MEAS))
        self.delay = np.zeros(self.n, dtype=np.intp)
        self.length = max(max_delay_steps, errors.delay_steps) + 1
        self.line = np.zeros((self.n, self.length, N_MEAS))  # true + bias + noise, unrounded
        self.head = 0  # slot of the newest reading, shared by all trucks
        self.block = block or max(1, min(10_000, NOISE_BUDGET_FLOATS // (self.n * N_MEAS)))
        self.noise = np.zeros((self.block, self.n, N_MEAS))
        self.pos = 0  # next noise row, shared
        self.rngs: list[np.random.Generator | None] = [None] * self.n

    def reset(self, i: int, rng: np.random.Generator, true_row: np.ndarray,
              noise_scale: float = 1.0, bias_scale: float = 1.0,
              delay_steps: int | None = None) -> np.ndarray:
        """Start truck ``i``'s episode (bias drawn now, the delay line full of the resting
        reading); returns its first reading."""
        delay = self.errors.delay_steps if delay_steps is None else int(delay_steps)
        if not 0 <= delay < self.length:
            raise ValueError(f"sensor delay_steps = {delay} outside [0, {self.length - 1}] "
                             "(the env's largest delay)")
        self.rngs[i] = rng
        self.noise_std[i] = noise_scale * self._noise_std0
        self.bias[i] = bias_scale * self._bias_std0 * rng.standard_normal(N_MEAS)
        self.delay[i] = delay
        first = rng.standard_normal(N_MEAS)  # the reset instant's noise, then the future's
        self.noise[self.pos:, i] = rng.standard_normal((self.block - self.pos, N_MEAS))
        reading = true_row + self.bias[i] + self.noise_std[i] * first
        self.line[i] = reading
        return self._round(reading)

    def _refill(self) -> None:
        """The next block of every truck's noise, from its own generator."""
        for i, rng in enumerate(self.rngs):
            if rng is not None:
                self.noise[:, i] = rng.standard_normal((self.block, N_MEAS))
        self.pos = 0

    def take(self, n: int) -> tuple[np.ndarray, int]:
        """For a compiled loop that does n reads itself (:func:`sense_block`): the noise rows
        (n, N, 31) those reads would use and the delay line's newest slot before them; the
        chain then stands where n reads leave it (the loop writes the samples into
        ``line``)."""
        parts, need = [], n
        while need:
            if self.pos == self.block:
                self._refill()
            k = min(need, self.block - self.pos)
            part = self.noise[self.pos:self.pos + k]
            need -= k
            self.pos += k
            parts.append(part.copy() if need else part)  # a refill would overwrite it
        head = self.head
        self.head = (self.head + n) % self.length
        return (parts[0] if len(parts) == 1 else np.concatenate(parts)), head

    def loop_args(self, n: int, sig_now: np.ndarray) -> LoopSensors:
        """The arrays a compiled loop of n plant instants reads and writes (:class:`SensorArgs`;
        :meth:`take`), the signals ``sig_now`` (N, 6) held until the step's last instant."""
        noise, head = self.take(n)
        args = SensorArgs(noise, self.bias, self.noise_std, self.line, self.delay,
                          _NO_QUANTIZATION if self._q is None else self._q,
                          np.empty((self.n, N_MEAS)), np.ascontiguousarray(sig_now, dtype=float))
        return args, head

    def read(self, true_rows: np.ndarray) -> np.ndarray:
        """(N, 31) measured rows of the plant instant whose true rows are given."""
        if self.pos == self.block:
            self._refill()
        self.head = (self.head + 1) % self.length
        out = np.empty_like(true_rows, dtype=float)
        _read(true_rows, self.bias, self.noise_std, self.noise[self.pos], self.line, self.head,
              self.delay, _NO_QUANTIZATION if self._q is None else self._q, out)
        self.pos += 1
        return out

    def _round(self, values: np.ndarray) -> np.ndarray:
        return values if self._q is None else quantize(values, self._q)


@numba.njit(cache=True)
def _read(true_rows: np.ndarray, bias: np.ndarray, std: np.ndarray, noise: np.ndarray,
          line: np.ndarray, head: int, delay: np.ndarray, q: np.ndarray,
          out: np.ndarray) -> None:
    """:meth:`SensorChain.read` in one compiled pass (numpy's was ~15 calls, ~40 µs at
    N = 1): each truck's sample true + bias + std·noise into ``line`` at slot ``head``, its
    reading :func:`_delayed`; the same operations, the same bits."""
    for i in range(true_rows.shape[0]):
        for a in range(true_rows.shape[1]):
            line[i, head, a] = (true_rows[i, a] + bias[i, a]) + std[i, a] * noise[i, a]
        for a in range(true_rows.shape[1]):
            out[i, a] = _delayed(line, i, head, delay, q, a)


@numba.njit(cache=True, inline="always")
def _delayed(line: np.ndarray, i: int, head: int, delay: np.ndarray, q: np.ndarray,
             a: int) -> float:
    """Truck i's reading of channel a: the line's sample ``delay[i]`` slots older than
    ``head``, rounded to the resolution ``q[a]`` (``q`` empty: none) as
    :func:`truck_env.physics.sensor_errors.quantize` (round half to even)."""
    v = line[i, (head - delay[i]) % line.shape[1], a]
    if q.shape[0] > 0 and q[a] > 0.0:
        v = np.rint(v / q[a]) * q[a]
    return v


@numba.njit(cache=True)
def sense_block(i0: int, nb: int, src: np.ndarray, s: int, app: np.ndarray, a0: int,
                sig: np.ndarray, noise: np.ndarray, bias: np.ndarray, std: np.ndarray,
                line: np.ndarray, head: int, delay: np.ndarray, q: np.ndarray,
                reading: np.ndarray) -> None:
    """One plant instant's readings of the trucks i0 … i0+nb−1 of a compiled loop's block
    (:meth:`SensorChain.read`'s operations, the chain's arrays; ``noise`` this instant's
    (N, 31) row of :meth:`SensorChain.take`): the true row is the linear measurement (the 19
    rows from s of ``src``, truck last), the applied forces (the 6 rows from a0 of ``app``)
    and the signals, the first 6 columns of ``sig`` (N, ≥ 6) [jet force, flow, pose]; its
    sample goes to slot ``head``, the reading (31, nb) at the truck's delay to
    ``reading``."""
    for t in range(nb):
        i = i0 + t
        for a in range(N_LINEAR):
            line[i, head, a] = (src[s + a, t] + bias[i, a]) + std[i, a] * noise[i, a]
        for a in range(N_WHEELS):
            k = N_LINEAR + a
            line[i, head, k] = (app[a0 + a, t] + bias[i, k]) + std[i, k] * noise[i, k]
        for a in range(N_MEAS - N_LINEAR - N_WHEELS):
            k = N_LINEAR + N_WHEELS + a
            line[i, head, k] = (sig[i, a] + bias[i, k]) + std[i, k] * noise[i, k]
        for a in range(N_MEAS):
            reading[a, t] = _delayed(line, i, head, delay, q, a)


@numba.njit(cache=True)
def sense_last(i0: int, nb: int, res: np.ndarray, inp: np.ndarray, s: int,
               rows: np.ndarray, tail: np.ndarray, sens: SensorArgs, head0: int,
               reading: np.ndarray) -> None:
    """:func:`sense_block` for the step's last plant instant of a compiled loop's block: the
    true row from the output rows ``res`` (truck last), the applied forces the lag states in
    them (``rows[3]`` a row of x) or, without lag, the input rows ``inp``' u; the reading
    also into ``sens.seen`` (the env's last reading)."""
    n = sens.noise.shape[0]
    app = res if rows[3] != rows[0] else inp
    sense_block(i0, nb, res, s, app, rows[3], tail, sens.noise[n - 1], sens.bias, sens.std,
                sens.line, (head0 + n) % sens.line.shape[1], sens.delay, sens.q, reading)
    for t in range(nb):
        for a in range(N_MEAS):
            sens.seen[i0 + t, a] = reading[a, t]
