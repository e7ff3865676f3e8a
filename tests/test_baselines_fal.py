"""fal (eq 34, errata 18): odd, continuous at the zone edge, monotone, linear in its zone."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from baselines.fal import fal, fal_float, zone_slope

TAUS = (0.25, 0.3, 0.5, 0.75, 1.0, 1.5)
DELTAS = (1e-4, 2e-3, 0.5)


@pytest.mark.parametrize("tau", TAUS)
@pytest.mark.parametrize("delta", DELTAS)
def test_fal_is_odd(tau: float, delta: float) -> None:
    e = np.linspace(-5 * delta, 5 * delta, 2001)
    np.testing.assert_array_equal(fal(-e, tau, delta), -fal(e, tau, delta))


@pytest.mark.parametrize("tau", TAUS)
@pytest.mark.parametrize("delta", DELTAS)
def test_fal_continuous_at_zone_edge(tau: float, delta: float) -> None:
    """Left and right limits at |e| = δ agree (both equal δ^τ)."""
    inside = np.nextafter(delta, 0.0)
    for edge in (delta, -delta):
        s = np.sign(edge)
        left, right = fal(np.array([s * inside]), tau, delta)[0], fal(np.array([edge]),
                                                                       tau, delta)[0]
        assert right == pytest.approx(s * delta**tau, rel=1e-12)
        assert left == pytest.approx(right, rel=1e-12)


@pytest.mark.parametrize("tau", TAUS)
@pytest.mark.parametrize("delta", DELTAS)
def test_fal_strictly_increasing(tau: float, delta: float) -> None:
    e = np.linspace(-20 * delta, 20 * delta, 4001)
    assert np.all(np.diff(fal(e, tau, delta)) > 0)


@pytest.mark.parametrize("tau", TAUS)
def test_fal_linear_inside_zone_power_law_outside(tau: float) -> None:
    delta = 2e-3
    e_in = np.linspace(-0.999 * delta, 0.999 * delta, 101)
    np.testing.assert_allclose(fal(e_in, tau, delta), e_in * delta ** (tau - 1), rtol=1e-12)
    e_out = np.concatenate([np.linspace(-1.0, -delta, 50), np.linspace(delta, 1.0, 50)])
    np.testing.assert_allclose(fal(e_out, tau, delta), np.sign(e_out) * np.abs(e_out) ** tau,
                               rtol=1e-12)
    assert zone_slope(tau, delta) == pytest.approx(delta ** (tau - 1))


def test_fal_per_channel_delta_broadcasts() -> None:
    delta = np.array([[1e-3], [1e-2], [1e-1]])
    e = np.full((3, 4), 5e-3)
    out = fal(e, 0.5, delta)
    assert out[0, 0] == pytest.approx(5e-3**0.5)  # outside zone of channel 0
    assert out[1, 0] == pytest.approx(5e-3 * 1e-2**-0.5)  # inside zone of channel 1


@settings(max_examples=300, deadline=None)
@given(e=st.floats(-10, 10, allow_nan=False), tau=st.sampled_from(TAUS),
       delta=st.sampled_from(DELTAS))
def test_float_and_array_backends_agree(e: float, tau: float, delta: float) -> None:
    assert fal_float(e, tau, delta) == pytest.approx(float(fal(np.array([e]), tau, delta)[0]),
                                                     rel=1e-12, abs=1e-300)
