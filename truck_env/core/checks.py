"""Run-time checks of what enters a running simulation: actions and a base controller's forces.

Everything set at construction is validated there (ranges, :mod:`truck_env.physics.params`); what
arrives at every step is checked here, cheaply:

* actions: real numbers of the right shape (:func:`as_real_array`; ``float`` arrays pass at the
  cost of one attribute test, lists and ints are converted, bools, complex numbers, strings
  and objects are refused);
* a base controller's desired forces (Contract 2): an array of real numbers of shape
  (n_envs, 6) (:func:`checked_forces`) and finite — at every plant step, as
  Σ U² ≤ :data:`MAX_DESIRED_FORCE_N`² over the trucks (one product per plant step in the
  vector env; in the single env only when a force is outside the limit, which a non-finite
  one always is);
* the plant state: a non-finite state reaches the reward features and the limit margins
  that every step computes anyway, so it is caught there.

A failed run-time check raises :class:`NonFiniteError` (a ``ValueError``): nothing runs on
in NaN. The step was not completed; reset the env before stepping it again.
"""

from __future__ import annotations

from typing import Any

import numpy as np

MAX_DESIRED_FORCE_N = 1e30
"""Largest |desired force| a base controller may return [N]: any finite force above the limit
saturates (Contract 2), but 1e30 N is no force a controller means, and the bound keeps the
float32 observation of the base forces (÷ force_limit_n) finite."""
MAX_FORCE_SQ = MAX_DESIRED_FORCE_N**2


class NonFiniteError(ValueError):
    """A base controller returned non-finite forces, or the state became non-finite."""


def as_real_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float64 array (no copy if it is one) when it holds real numbers only;
    TypeError naming ``name`` for bools, complex numbers, strings, None and other objects."""
    arr = value
    if not isinstance(value, np.ndarray):
        if isinstance(value, str | bytes) or value is None:
            raise TypeError(f"{name} must be real numbers, got {value!r}")
        try:
            arr = np.asarray(value, dtype=object)
        except (TypeError, ValueError) as exc:  # ragged nesting
            raise TypeError(f"{name} must be an array of real numbers, got {value!r}") from exc
        flat = arr.ravel().tolist()
        if not all(isinstance(v, int | float | np.integer | np.floating)
                   and not isinstance(v, bool | np.bool_) for v in flat):
            raise TypeError(f"{name} must hold real numbers only (not bool, complex, str or "
                            f"None), got {value!r}")
        return np.array(flat, dtype=np.float64).reshape(arr.shape)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be an array of real numbers, got dtype {arr.dtype} "
                        f"({value!r})")
    return arr.astype(np.float64, copy=False)  # float32 · Python float stays float32


def checked_forces(forces: Any, n_envs: int) -> np.ndarray:
    """A base controller's output that is not a float (n_envs, 6) array: converted if it holds
    real numbers of that shape, else TypeError / ValueError naming ``base_controller``."""
    try:
        arr = as_real_array("base_controller.compute(meas)", forces)
    except TypeError as exc:
        raise TypeError(f"base_controller: {exc} (Contract 2: desired forces (n_envs, 6) "
                        "[N])") from exc
    if arr.shape != (n_envs, 6):
        raise ValueError(f"base_controller.compute(meas) returned shape {arr.shape}; expected "
                         f"({n_envs}, 6) (Contract 2: one row of 6 desired forces per truck)")
    return arr


def non_finite_forces(forces: np.ndarray, where: str) -> NonFiniteError:
    """The error for forces that failed the finiteness test (trucks and values named)."""
    f = np.asarray(forces, dtype=float).reshape(-1, 6)
    bad = np.flatnonzero(~(np.isfinite(f) & (np.abs(f) <= MAX_DESIRED_FORCE_N)).all(axis=1))
    return NonFiniteError(
        f"base_controller returned non-finite desired forces (or beyond ±"
        f"{MAX_DESIRED_FORCE_N:g} N) {where}, truck(s) {bad[:8].tolist()}: "
        f"{f[bad[:2]].tolist()}; Contract 2 requires finite forces [N]. The step was not "
        "completed: reset the env")


def non_finite_state(trucks: np.ndarray, where: str) -> NonFiniteError:
    """The error for a state that became non-finite."""
    return NonFiniteError(f"the plant state became non-finite {where}, truck(s) "
                          f"{np.asarray(trucks)[:8].tolist()}. The step was not completed: "
                          "reset the env")


__all__ = ["MAX_DESIRED_FORCE_N", "NonFiniteError", "as_real_array", "checked_forces",
           "non_finite_forces", "non_finite_state"]
