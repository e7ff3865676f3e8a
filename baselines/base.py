"""The plant-rate controller interface (architecture Contract 2) and the passive controller.

A controller is batched over ``n_envs`` trucks: ``compute(meas)`` takes the measurement
matrix (n_envs, N_MEAS) of :mod:`truck_env.physics.sensors` (SI) and returns the desired actuator
forces (n_envs, 6) [N]. It is called once every ``dt_s``. Internal states can be cleared per
truck (``reset(mask)``) and read/written as one (n_envs, n_state) array (``get_state`` /
``set_state``), which the linearisation in :mod:`baselines.closed_loop` and the tests use.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from truck_env.core.plant_loop import run_plant
from truck_env.core.sensor_chain import LoopSensors
from truck_env.physics.params import N_WHEELS, TruckParams
from truck_env.physics.sensors import I_ACTUATOR, N_MEAS
from truck_env.physics.validation import check_int, check_real


def check_common(params: TruckParams, dt_s: float, n_envs: int) -> None:
    """Validate the arguments every controller takes; raise naming the bad one."""
    if not isinstance(params, TruckParams):
        raise TypeError(f"params must be a TruckParams, got {type(params).__name__}")
    check_real("", "dt_s", dt_s, 0.0, 0.1, lo_open=True)
    check_int("", "n_envs", n_envs, 1, MAX_ENVS)


MAX_ENVS = 10**7
"""Most trucks one controller is built for (its states are (n_envs, ·) arrays)."""


class Controller:
    """Base class: holds the common arguments and checks the shapes of meas and mask."""

    name: str = "controller"
    n_state: int = 0
    """Number of internal states per truck."""
    meas_used_during_call_only: bool = True
    """``compute`` keeps no reference to ``meas`` (so the env may reuse its rows; Contract 2).
    A subclass that keeps it must set False."""

    def __init__(self, params: TruckParams, dt_s: float, n_envs: int = 1) -> None:
        check_common(params, dt_s, n_envs)
        self.params = params
        self.dt_s = float(dt_s)
        self.n_envs = int(n_envs)
        self._meas_shape = (self.n_envs, N_MEAS)

    def _check_meas(self, meas: np.ndarray) -> None:
        if getattr(meas, "shape", None) != self._meas_shape:
            raise ValueError(f"{self.name}: meas must have shape {self._meas_shape} "
                             f"(n_envs, N_MEAS), got {getattr(meas, 'shape', type(meas))}")

    def _check_mask(self, mask: np.ndarray | None) -> np.ndarray | None:
        if mask is None:
            return None
        m = np.asarray(mask)
        if m.dtype != bool or m.shape != (self.n_envs,):
            raise ValueError(f"{self.name}: mask must be a bool array of shape "
                             f"({self.n_envs},), got dtype {m.dtype} shape {m.shape}")
        return m

    def reset(self, mask: np.ndarray | None = None) -> None:
        """Zero the internal states of all trucks, or of those where ``mask`` is True."""
        self._check_mask(mask)

    def compute(self, meas: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def get_state(self) -> np.ndarray:
        """Internal states, a copy (n_envs, n_state)."""
        return np.zeros((self.n_envs, 0))

    def set_state(self, state: np.ndarray) -> None:
        """Overwrite the internal states with ``state`` (n_envs, n_state)."""
        self._check_state(state)

    def _check_state(self, state: np.ndarray) -> np.ndarray:
        s = np.asarray(state, dtype=float)
        if s.shape != (self.n_envs, self.n_state):
            raise ValueError(f"{self.name}: state must have shape ({self.n_envs}, "
                             f"{self.n_state}), got {s.shape}")
        return s


class PassiveController(Controller):
    """Passive hydro-pneumatic suspension: zero actuator force, no state."""

    name = "passive"

    def __init__(self, params: TruckParams, dt_s: float, n_envs: int = 1) -> None:
        super().__init__(params, dt_s, n_envs)
        self._zeros = np.zeros((self.n_envs, N_WHEELS))

    def compute(self, meas: np.ndarray) -> np.ndarray:
        self._check_meas(meas)
        return self._zeros.copy()

    loop_reads_sensors = True
    """Contract 2: ``run_linear_loop`` takes ``sensing`` (it reads nothing itself)."""

    def run_linear_loop(self, plant_map: np.ndarray, rows: np.ndarray, meas: np.ndarray,
                        x: np.ndarray, residual: np.ndarray, w: np.ndarray, road: np.ndarray,
                        n_sub: int, limit_n: float, tail: np.ndarray, out: np.ndarray,
                        reach: np.ndarray, fed: np.ndarray,
                        sensing: LoopSensors | None = None) -> np.ndarray:
        """A whole control step with zero force in the core's compiled plant loop (Contract
        2's optional ``run_linear_loop``, :func:`truck_env.core.plant_loop.run_plant`, which
        also reads the sensors); returns the forces (zero)."""
        run_plant(x, meas, residual, w, road, plant_map, rows, n_sub, float(limit_n),
                  I_ACTUATOR.start, tail, out, reach, fed, sensing)
        return self._zeros


BLAS_SERIAL_MNK = 65536 * 4
"""Largest m·n·k of a matrix product that OpenBLAS runs on one thread (its SMP threshold,
``interface/gemm.c``: 65536 × GEMM_MULTITHREAD_THRESHOLD = 4). Above it OpenBLAS wakes its
threads, which on a loaded 2-core machine made a (4096×31)·(31×6) product ~40× slower
(7 ms instead of 0.17 ms, measured here; the switch was seen between 4.7e5 and 7.6e5)."""


def matmul_rows(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``a (n, k) @ b (k, m)`` into ``out (n, m)``, in row blocks that stay single-threaded.

    Same numbers as ``a @ b`` (each output row is its own dot products); ``out`` may be any
    view BLAS accepts (e.g. the transpose of a C-contiguous (m, n) buffer).
    """
    n, k = a.shape
    m = b.shape[1]
    rows = max(1, BLAS_SERIAL_MNK // max(1, k * m))
    if n <= rows:
        return a @ b if out is None else np.matmul(a, b, out=out)
    if out is None:
        out = np.empty((n, m), dtype=np.result_type(a, b))
    for i in range(0, n, rows):
        np.matmul(a[i:i + rows], b, out=out[i:i + rows])
    return out


class PoseCache:
    """Cache of a pose-dependent quantity ``fn(pose (…, 4)) -> array`` [rad in, any out].

    Recomputed only when the measured boom/monitor angles change (they are held most of the
    time), so the per-call cost is one comparison: of Python lists for a single truck
    (~10× cheaper than ``np.array_equal`` on 4 numbers), else of the (4, n) transpose of the
    poses with a stored contiguous copy into a preallocated bool buffer (the (n, 4) layout's
    inner loop of 4 is ~2× slower).
    """

    _SMALL = 16

    def __init__(self, fn: Callable[[np.ndarray], np.ndarray]) -> None:
        self._fn = fn
        self._key: Any = None
        self._eq: np.ndarray | None = None
        self._value: np.ndarray | None = None

    def __call__(self, pose: np.ndarray) -> np.ndarray:
        if pose.size <= self._SMALL:
            key = pose.tolist()
            if key != self._key:
                self._key = key
                self._value = self._fn(np.array(pose, dtype=float))
            return self._value  # type: ignore[return-value]
        pt = pose.T
        key, eq = self._key, self._eq
        if not (isinstance(key, np.ndarray) and key.shape == pt.shape
                and np.equal(pt, key, out=eq).all()):
            self._key = np.array(pt, dtype=float)  # contiguous (4, n) copy
            self._eq = np.empty(pt.shape, dtype=bool)
            self._value = self._fn(np.array(pose, dtype=float))
        return self._value  # type: ignore[return-value]
