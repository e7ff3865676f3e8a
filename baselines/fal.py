"""Han's fal function (eq 34 with errata 18): a power law with a linear zone around zero.

    fal(e, τ, δ) = |e|^τ · sign(e)     if |e| ≥ δ
                 = e · δ^(τ − 1)        if |e| < δ

τ is the exponent, δ the linear-zone half-width in the units of e. The linear slope
δ^(τ−1) = δ^τ / δ makes fal continuous at |e| = δ (some public ADRC code writes e/δ^(1−τ)
with the wrong power and gets a jump there). fal is odd and, for τ > 0, strictly increasing.

Both cases are one expression, used by both backends::

    fal(e, τ, δ) = e · max(|e|, δ)^(τ − 1)

:func:`fal` works on numpy arrays (batched controllers; τ = 1, ½, ¼, ¾ use sqrt instead of the
~20× slower power), :func:`fal_float` on Python floats (the reference of the single-truck
backend, which inlines the same expression, see :mod:`baselines.adrc_floats`).
"""

from __future__ import annotations

from math import sqrt

import numpy as np


def zone_slope(tau: float | np.ndarray, delta: float | np.ndarray) -> float | np.ndarray:
    """Slope δ^(τ−1) of fal inside its linear zone [unit^(τ−1)]."""
    return np.power(delta, np.subtract(tau, 1.0))


def fal(e: np.ndarray, tau: float, delta: float | np.ndarray,
        out: np.ndarray | None = None) -> np.ndarray:
    """fal on arrays; scalar exponent ``tau`` > 0, ``delta`` > 0 broadcasts against ``e``.

    ``out`` (same shape as ``e``, not ``e`` itself): write the result there without
    temporaries (the batched controllers' hot path); otherwise a new array.
    """
    e = np.asarray(e, dtype=float)
    if tau == 1.0:  # linear fal (LADRC): identity whatever δ
        if out is None:
            return e
        np.copyto(out, e)
        return out
    if out is None:  # δ may broadcast e to a larger shape
        a = np.maximum(np.abs(e), delta)
    else:
        a = np.maximum(np.abs(e, out=out), delta, out=out)
    if tau == 0.5:
        return np.divide(e, np.sqrt(a, out=a), out=a)
    if tau == 0.75:
        return np.divide(e, np.sqrt(np.sqrt(a, out=a), out=a), out=a)
    if tau == 0.25:
        r = np.sqrt(np.sqrt(a, out=a), out=a)
        return np.divide(e, r * r * r, out=a)
    return np.multiply(e, np.power(a, tau - 1.0, out=a), out=a)


def fal_float(e: float, tau: float, delta: float) -> float:
    """fal on one Python float (same expression and special cases as :func:`fal`)."""
    if tau == 1.0:
        return e
    a = abs(e)
    if a < delta:
        a = delta
    if tau == 0.5:
        return e / sqrt(a)
    if tau == 0.75:
        return e / sqrt(sqrt(a))
    if tau == 0.25:
        r = sqrt(sqrt(a))
        return e / (r * r * r)
    return e * a ** (tau - 1.0)
