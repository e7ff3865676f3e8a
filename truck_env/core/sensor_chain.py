"""The batched core's sensors: one measured value per plant instant, for every consumer.

:class:`SensorChain` turns the true measurement rows (N, 31) of each plant instant into the
measured ones (:mod:`truck_env.physics.sensor_errors`): per truck a bias drawn at reset, noise from
the truck's episode generator, a delay line, quantisation. It is called exactly once per plant
instant; the core hands that one reading to the base controller and, at the end of a control
step, to the observation (which is therefore the reading the controller gets first in the next
control step).

Determinism: each truck's draws come from its own generator in a fixed order (bias, then the
noise of its plant instants in time order), in blocks whose boundaries do not change the
values, so a truck's readings do not depend on the other trucks (single = vector env).
"""

from __future__ import annotations

import numba
import numpy as np

from ..physics.sensor_errors import SensorErrors, quantize
from ..physics.sensors import N_MEAS

NOISE_BUDGET_FLOATS = 8_000_000
"""Noise samples kept ahead for all trucks together (64 MB of float64)."""
_NO_QUANTIZATION = np.zeros(0)
"""``_read``'s resolutions without quantisation (numba takes no None)."""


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

    def read(self, true_rows: np.ndarray) -> np.ndarray:
        """(N, 31) measured rows of the plant instant whose true rows are given."""
        if self.pos == self.block:
            for i, rng in enumerate(self.rngs):
                if rng is not None:
                    self.noise[:, i] = rng.standard_normal((self.block, N_MEAS))
            self.pos = 0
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
    reading the slot ``delay`` older, rounded to the resolutions ``q`` (empty: none) as
    :func:`truck_env.physics.sensor_errors.quantize` (round half to even); the same
    operations, the same bits."""
    length = line.shape[1]
    for i in range(true_rows.shape[0]):
        slot = (head - delay[i]) % length
        for a in range(true_rows.shape[1]):
            line[i, head, a] = (true_rows[i, a] + bias[i, a]) + std[i, a] * noise[i, a]
        for a in range(true_rows.shape[1]):
            v = line[i, slot, a]
            if q.shape[0] > 0 and q[a] > 0.0:
                v = np.rint(v / q[a]) * q[a]
            out[i, a] = v
